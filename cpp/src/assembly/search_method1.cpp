// The paper's Method 1: per candidate, the right grasps in order, each through its whole chain
// (table hand checks, table IK, assembly hand checks, assembly IK, pre-assembly); the first
// right grasp that passes is the candidate's one right-arm choice, and the left grasps are
// tried against it. The answer is the first candidate with a feasible pair.
#include "search_core.h"

namespace dualasm::search_detail {
namespace {

constexpr ArmStage kOrder[] = {kGrasps,     kTableHand,       kTableReach,
                               kTableIk,    kAssemblyHand,    kAssemblyReach,
                               kAssemblyIk, kPreassemblyHand, kPreassemblyIk};

class Method1 final : public SearchStrategy {
 public:
  bool first_solution_only() const override { return true; }

  bool run_candidate(SearchCore& core, Worker& w, Cand& k,
                     std::vector<AssemblySolution>& out) const override {
    const int nr = static_cast<int>(k.eval[0].size());
    const int nl = static_cast<int>(k.eval[1].size());
    for (int gr = 0; gr < nr; ++gr) {
      if (core.abandon(k, w)) return false;
      if (!chain(core, w, k, 0, gr)) continue;
      // One right-arm choice per candidate (the paper): the left arm against it.
      for (int gl = 0; gl < nl; ++gl) {
        if (core.abandon(k, w)) return false;
        if (!chain(core, w, k, 1, gl)) continue;
        AssemblySolution s;
        if (core.pair_ok(w, k, gr, gl, &s)) {
          out.push_back(std::move(s));
          return true;
        }
        if (core.stopping()) return false;
      }
      return true;
    }
    return true;
  }

  void funnel(const SearchCore& core, const Counters& sum,
              std::vector<FunnelStage>& out) const override {
    core.push_arm_stages(sum, std::begin(kOrder), std::end(kOrder), out);
    core.push_pair_stages(sum, 0, kPairStageCount, out);
  }

 private:
  /// The paper's chain for one arm, in its order; stops at the first failure.
  static bool chain(SearchCore& core, Worker& w, Cand& k, int arm, int g) {
    SearchCore::count_grasp(k, arm);
    return core.table_hand(w, k, arm, g) && core.table_reach(k, arm, g) &&
           core.table_ik(w, k, arm, g) && core.asm_hand(w, k, arm, g) &&
           core.asm_reach(k, arm, g) && core.asm_ik(w, k, arm, g) &&
           core.preasm_hand(w, k, arm, g) && core.preasm_ik(w, k, arm, g);
  }
};

}  // namespace

std::unique_ptr<SearchStrategy> make_method1() { return std::make_unique<Method1>(); }

}  // namespace dualasm::search_detail
