// The paper's Method 2: per candidate, the hand-only checks (and the reach test) of every grasp
// of both arms first, no IK; then a double loop over the two lists with IK, right grasp
// outside. The answer is the first candidate with a feasible pair: Method 2 tries every pair,
// so it finds a solution wherever Exhaustive does, at Exhaustive's first candidate.
#include "search_core.h"

namespace dualasm::search_detail {
namespace {

constexpr ArmStage kOrder[] = {kGrasps,        kTableHand,    kTableReach,
                               kAssemblyReach, kAssemblyHand, kPreassemblyHand,
                               kTableIk,       kAssemblyIk,   kPreassemblyIk};

class Method2 final : public SearchStrategy {
 public:
  bool first_solution_only() const override { return true; }

  bool run_candidate(SearchCore& core, Worker& w, Cand& k,
                     std::vector<AssemblySolution>& out) const override {
    std::array<std::vector<int>, 2> list;
    for (int a = 0; a < 2; ++a) {
      const int n = static_cast<int>(k.eval[a].size());
      for (int g = 0; g < n; ++g) {
        if (core.abandon(k, w)) return false;
        if (hand_only(core, w, k, a, g)) list[a].push_back(g);
      }
      if (list[a].empty()) return true;
    }
    for (int gr : list[0]) {
      if (core.abandon(k, w)) return false;
      if (!ik(core, w, k, 0, gr)) continue;
      for (int gl : list[1]) {
        if (core.abandon(k, w)) return false;
        if (!ik(core, w, k, 1, gl)) continue;
        AssemblySolution s;
        if (core.pair_ok(w, k, gr, gl, &s)) {
          out.push_back(std::move(s));
          return true;
        }
        if (core.stopping()) return false;
      }
    }
    return true;
  }

  void funnel(const SearchCore& core, const Counters& sum,
              std::vector<FunnelStage>& out) const override {
    core.push_arm_stages(sum, std::begin(kOrder), std::end(kOrder), out);
    core.push_pair_stages(sum, 0, kPairStageCount, out);
  }

 private:
  /// The hand-only checks and the reach test of one grasp, no IK.
  static bool hand_only(SearchCore& core, Worker& w, Cand& k, int arm, int g) {
    SearchCore::count_grasp(k, arm);
    return core.table_hand(w, k, arm, g) && core.table_reach(k, arm, g) &&
           core.asm_reach(k, arm, g) && core.asm_hand(w, k, arm, g) &&
           core.preasm_hand(w, k, arm, g);
  }
  /// IK for a grasp that passed hand_only.
  static bool ik(SearchCore& core, Worker& w, Cand& k, int arm, int g) {
    return core.table_ik(w, k, arm, g) && core.asm_ik(w, k, arm, g) && core.preasm_ik(w, k, arm, g);
  }
};

}  // namespace

std::unique_ptr<SearchStrategy> make_method2() { return std::make_unique<Method2>(); }

}  // namespace dualasm::search_detail
