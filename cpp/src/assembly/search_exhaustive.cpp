// Exhaustive ("Method 3"): every feasible (candidate, right grasp, left grasp), ranked by
// score. The same feasible set as IK for every listed grasp and then every pair, in a cheaper
// order:
// - prepare(): all the per-grasp table work of the search first, spread over the workers (the
//   entries the candidates would compute lazily: a grasp gets table IK iff its table hand
//   check and reach test pass), so that no worker waits on another's call_once;
// - per candidate and arm, each grasp's chain (the table work is cached, so after the first
//   candidates it only costs the candidate's hand checks and reach test);
// - then each (right, left) pair of the lists gets the pose-only tests (symmetry, hands vs
//   hands: no IK) first, then the full states at pre-grasp and grasp (candidate independent:
//   asked once per grasp pair for the whole search), and only a grasp in a pair that passes
//   them gets its assembly and pre-assembly IK (once per candidate), then the pair its full
//   states there; a pair whose grasp's IK already failed here is not examined again. The
//   pairs that fail at the table (a third of those that reach it on the bundled tasks) so
//   cost neither IK nor full-state checks at the assembly.
#include "search_core.h"

namespace dualasm::search_detail {
namespace {

// The per-grasp stages before the pair stages, the assembly IK after them.
constexpr ArmStage kArmOrder[] = {kGrasps,        kTableHand,    kTableReach,     kTableIk,
                                  kAssemblyReach, kAssemblyHand, kPreassemblyHand};
constexpr ArmStage kIkOrder[] = {kAssemblyIk, kPreassemblyIk};

class Exhaustive final : public SearchStrategy {
 public:
  bool first_solution_only() const override { return false; }

  void prepare(SearchCore& core, Worker& w) const override {
    std::array<int, 3> item;
    for (;;) {
      core.poll(w);
      if (core.stopping() || !core.next_item(item)) return;
      const auto [arm, part, g] = item;
      if (!core.table_hand_entry(w, arm, part, g).hand_ok) continue;
      core.other_part_entry(w, arm, part, g);
      if (core.table_unreachable(arm, part, g) == kPass) core.table_ik_entry(w, arm, part, g);
    }
  }

  bool run_candidate(SearchCore& core, Worker& w, Cand& k,
                     std::vector<AssemblySolution>& out) const override {
    std::array<std::vector<int>, 2> list;
    for (int a = 0; a < 2; ++a) {
      const int n = static_cast<int>(k.eval[a].size());
      for (int g = 0; g < n; ++g) {
        if (core.abandon(k, w)) return false;
        if (chain(core, w, k, a, g)) list[a].push_back(g);
      }
      if (list[a].empty()) return true;
    }
    for (int gr : list[0])
      for (int gl : list[1]) {
        if (core.abandon(k, w)) return false;
        if (SearchCore::asm_ik_failed(k.eval[0][gr])) break;
        if (SearchCore::asm_ik_failed(k.eval[1][gl])) continue;
        if (!core.pair_poses_ok(w, k, gr, gl) || !core.pair_table_ok(w, k, gr, gl)) continue;
        if (!asm_chain(core, w, k, 0, gr)) break;
        if (!asm_chain(core, w, k, 1, gl)) continue;
        if (!core.pair_assembly_ok(w, k, gr, gl)) continue;
        if (!core.pair_lines_ok(w, k, gr, gl)) {
          if (core.stopping()) return false;
          continue;
        }
        out.emplace_back();
        core.fill_solution(w, k, gr, gl, out.back());
      }
    return true;
  }

  void funnel(const SearchCore& core, const Counters& sum,
              std::vector<FunnelStage>& out) const override {
    core.push_arm_stages(sum, std::begin(kArmOrder), std::end(kArmOrder), out);
    core.push_pair_stages(sum, kPairs, kStateAssembly, out);
    core.push_pair_stages(sum, kStateTable, kStraightLines, out);
    core.push_arm_stages(sum, std::begin(kIkOrder), std::end(kIkOrder), out);
    core.push_pair_stages(sum, kStateAssembly, kStateTable, out);
    core.push_pair_stages(sum, kStraightLines, kPairStageCount, out);
  }

 private:
  /// Per grasp: what all candidates share first (table hand checks and table IK, cached for
  /// the whole search), then the candidate's reach test and hand checks.
  static bool chain(SearchCore& core, Worker& w, Cand& k, int arm, int g) {
    SearchCore::count_grasp(k, arm);
    return core.table_hand(w, k, arm, g) && core.table_reach(k, arm, g) &&
           core.table_ik(w, k, arm, g) && core.asm_reach(k, arm, g) &&
           core.asm_hand(w, k, arm, g) && core.preasm_hand(w, k, arm, g);
  }
  /// The assembly IK of a grasp, after its pair passed the pose-only pair tests.
  static bool asm_chain(SearchCore& core, Worker& w, Cand& k, int arm, int g) {
    return core.asm_ik(w, k, arm, g) && core.preasm_ik(w, k, arm, g);
  }
};

}  // namespace

std::unique_ptr<SearchStrategy> make_exhaustive() { return std::make_unique<Exhaustive>(); }

}  // namespace dualasm::search_detail
