#include "dualasm/assembly/assembly_search.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <limits>
#include <memory>
#include <mutex>

#include "dualasm/core/errors.h"
#include "dualasm/core/parallel.h"

namespace dualasm {
namespace {

using Clock = std::chrono::steady_clock;

// ---------------------------------------------------------------------------------- stages
enum ArmStage {
  kGrasps,
  kTableHand,
  kTableReach,
  kTableIk,
  kAssemblyReach,
  kAssemblyHand,
  kPreassemblyHand,
  kAssemblyIk,
  kPreassemblyIk,
  kArmStageCount
};
constexpr const char* kArmStageNames[kArmStageCount] = {
    "grasps",        "table_hand",       "table_reach", "table_ik",      "assembly_reach",
    "assembly_hand", "preassembly_hand", "assembly_ik", "preassembly_ik"};

enum PairStage { kPairs, kSymmetry, kHandVsHand, kStateAssembly, kStateTable, kPairStageCount };
constexpr const char* kPairStageNames[kPairStageCount] = {"pairs", "symmetry", "hand_vs_hand",
                                                          "state_assembly", "state_table"};

// Order in which each method applies the per-arm stages (for the reported funnel).
constexpr ArmStage kMethod1Order[] = {kGrasps,     kTableHand,       kTableReach,
                                      kTableIk,    kAssemblyHand,    kAssemblyReach,
                                      kAssemblyIk, kPreassemblyHand, kPreassemblyIk};
constexpr ArmStage kMethod2Order[] = {kGrasps,        kTableHand,    kTableReach,
                                      kAssemblyReach, kAssemblyHand, kPreassemblyHand,
                                      kTableIk,       kAssemblyIk,   kPreassemblyIk};
// Exhaustive: the per-grasp stages before the pair stages, the assembly IK after them.
constexpr ArmStage kExhaustiveArmOrder[] = {
    kGrasps, kTableHand, kTableReach, kTableIk, kAssemblyReach, kAssemblyHand, kPreassemblyHand};
constexpr ArmStage kExhaustiveIkOrder[] = {kAssemblyIk, kPreassemblyIk};

struct Count {
  std::int64_t tested = 0, passed = 0;
  void add(bool ok) {
    ++tested;
    passed += ok ? 1 : 0;
  }
};

/// Funnel counts of one candidate (summed over a prefix of candidates at the end).
struct Counters {
  Count side;
  std::array<std::array<Count, kArmStageCount>, 2> arm{};  // [arm_index][stage]
  std::array<Count, kPairStageCount> pair{};
  std::int64_t solutions = 0;
  void operator+=(const Counters& o) {
    side.tested += o.side.tested;
    side.passed += o.side.passed;
    for (int a = 0; a < 2; ++a)
      for (int s = 0; s < kArmStageCount; ++s) {
        arm[a][s].tested += o.arm[a][s].tested;
        arm[a][s].passed += o.arm[a][s].passed;
      }
    for (int s = 0; s < kPairStageCount; ++s) {
      pair[s].tested += o.pair[s].tested;
      pair[s].passed += o.pair[s].passed;
    }
    solutions += o.solutions;
  }
};

// ---------------------------------------------------------------------------------- seeds
std::uint64_t splitmix(std::uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}
/// A seed for one IK target: a pure function of the search seed and the target's key.
std::uint64_t key_seed(std::uint64_t seed, int arm, int part, int grasp, int candidate, int what) {
  std::uint64_t h = splitmix(seed);
  for (std::uint64_t v : {std::uint64_t(arm), std::uint64_t(part), std::uint64_t(grasp),
                          std::uint64_t(candidate + 1), std::uint64_t(what)})
    h = splitmix(h ^ v);
  return h;
}

// ---------------------------------------------------------------------------------- caches
/// Orientation-independent work per (arm, part, grasp), computed once and shared by threads.
struct TableEntry {
  std::once_flag hand_once, ik_once, other_once;
  bool hand_ok = false, ik_ok = false;
  /// The hand vs the other part at assembly / pre-assembly: both parts move rigidly with the
  /// candidate, so this is asked once, in A's frame.
  bool asm_other_ok = false, preasm_other_ok = false;
  Vector6 q_pregrasp = Vector6::Zero(), q_grasp = Vector6::Zero();
};

/// Per-thread state: IK scratch and time accounting.
struct Worker {
  std::array<std::unique_ptr<IkWorkspace>, 2> ws;
  double t_hand = 0, t_ik = 0, t_state = 0;
  std::int64_t ik_calls = 0;
};

/// Per (candidate, arm, grasp) results; −1 = not evaluated yet in this candidate.
struct GraspEval {
  std::int8_t table_hand = -1, table_reach = -1, table_ik = -1;
  std::int8_t asm_reach = -1, asm_hand = -1, preasm_hand = -1, asm_ik = -1, preasm_ik = -1;
  Vector6 q_asm = Vector6::Zero(), q_preasm = Vector6::Zero();
};

template <class F>
auto timed(double& acc, F&& f) {
  const auto t0 = Clock::now();
  auto r = f();
  acc += std::chrono::duration<double>(Clock::now() - t0).count();
  return r;
}

double normalised_joint_margin(const RobotModel& model, Arm arm, const Vector6& q) {
  const Vector6& lo = model.lower_limits(arm);
  const Vector6& hi = model.upper_limits(arm);
  double m = 1.0;
  for (int j = 0; j < kArmDof; ++j) {
    const double half = 0.5 * (hi[j] - lo[j]);
    if (half <= 0) continue;
    m = std::min(m, std::min(q[j] - lo[j], hi[j] - q[j]) / half);
  }
  return std::max(0.0, m);
}

/// σ_min / σ_max of the Jacobian, angular rows scaled by 0.3 m to match the linear ones.
double inverse_condition(IkWorkspace& ws, const Vector6& q) {
  ws.q_kdl.data = q;
  ws.jac.JntToJac(ws.q_kdl, ws.J);
  Eigen::Matrix<double, 6, 6> J = ws.J.data;
  J.bottomRows<3>() *= 0.3;
  const Eigen::JacobiSVD<Eigen::Matrix<double, 6, 6>> svd(J);
  const auto& s = svd.singularValues();
  return s[0] > 0 ? s[5] / s[0] : 0.0;
}

// ---------------------------------------------------------------------------------- one run
class Run {
 public:
  Run(const AssemblySearch& search, const RobotModel& model, std::array<const IkSolver*, 2> ik,
      const AssemblyCollision& col, const SearchOptions& opt, const Termination& termination)
      : p_(search.problem()),
        model_(model),
        ik_(ik),
        col_(col),
        opt_(opt),
        term_(termination),
        wrist_{search.wrist_bound(Arm::Right), search.wrist_bound(Arm::Left)} {
    start_ = Clock::now();
    if (opt.candidate_order.empty()) {
      order_.resize(p_.candidates.size());
      for (std::size_t i = 0; i < order_.size(); ++i) order_[i] = static_cast<int>(i);
    } else {
      order_ = opt.candidate_order;
    }
    const int nc = static_cast<int>(order_.size());
    const int na = static_cast<int>(p_.arm_for_A.size());
    total_ = nc * na;
    for (int arm = 0; arm < 2; ++arm)
      for (int part = 0; part < 2; ++part)
        table_[arm][part] = std::make_unique<TableEntry[]>(p_.grasps[part].size());
    for (int a = 0; a < na; ++a) {
      const std::size_t n = p_.grasps[0].size() * p_.grasps[1].size();
      pair_table_[a] = std::make_unique<std::atomic<std::int8_t>[]>(n);
      hands_table_[a] = std::make_unique<std::atomic<std::int8_t>[]>(n);
      for (std::size_t i = 0; i < n; ++i) {
        pair_table_[a][i].store(-1);
        hands_table_[a][i].store(-1);
      }
    }
    rel_ = candidate_poses(p_, Eigen::Isometry3d::Identity());
    counters_.resize(total_);
    solutions_.resize(total_);
    done_.assign(total_, 0);
    limit_.store(total_);
  }

  SearchResult run() {
    const int workers = std::max(1, std::min(opt_.workers, std::max(1, total_)));
    std::vector<Worker> w(workers);
    for (auto& wk : w)
      for (int a = 0; a < 2; ++a) wk.ws[a] = ik_[a]->make_workspace();
    const auto parallel = [&](auto&& body) {
      for_each_worker(workers, [&](int i) { body(w[i], i == 0); });
    };
    if (opt_.method == SearchMethod::Exhaustive) {
      for (Arm a : p_.arm_for_A)
        for (int arm = 0; arm < 2; ++arm) {
          const int part = (arm == arm_index(a)) ? 0 : 1;
          for (int g = 0; g < static_cast<int>(p_.grasps[part].size()); ++g)
            items_.push_back({arm, part, g});
        }
      parallel([&](Worker& wk, bool main_thread) { warm_up(wk, main_thread); });
    }
    parallel([&](Worker& wk, bool main_thread) { loop(wk, main_thread); });
    return collect(w);
  }

 private:
  // ------------------------------------------------------------------ scheduling
  bool stopping() const { return stop_.load(std::memory_order_relaxed); }

  /// Only the calling thread asks the termination itself: its stop check may need that
  /// thread (a binding's Ctrl-C check); the others read the deadline. The first reason wins.
  void poll(bool main_thread) {
    if (stopping()) return;
    const Status why = main_thread                        ? term_.reason()
                       : Clock::now() >= term_.deadline() ? Status::Timeout
                                                          : Status::Success;
    if (why == Status::Success) return;
    int none = static_cast<int>(Status::Success);
    reason_.compare_exchange_strong(none, static_cast<int>(why));
    stop_.store(true);
  }

  void loop(Worker& w, bool main_thread) {
    for (;;) {
      poll(main_thread);
      if (stopping()) return;
      const int c = next_.fetch_add(1);
      if (c >= total_ || c > limit_.load()) return;
      const bool complete = candidate(w, c, main_thread);
      if (complete) finish(c);
    }
  }

  /// Marks candidate c complete and moves the stop limit when the answer is known.
  void finish(int c) {
    std::lock_guard<std::mutex> lock(mu_);
    done_[c] = 1;
    if (opt_.method != SearchMethod::Exhaustive) {
      if (!solutions_[c].empty() && c < limit_.load()) limit_.store(c);
      return;
    }
    while (prefix_ < total_ && done_[prefix_]) {
      found_ += static_cast<std::int64_t>(solutions_[prefix_].size());
      ++prefix_;
      if (opt_.max_solutions > 0 && found_ >= opt_.max_solutions) {
        limit_.store(std::min(limit_.load(), prefix_ - 1));
        break;
      }
    }
  }

  /// Whether the rest of candidate c can be abandoned (its result is not needed).
  bool abandon(int c) const { return stopping() || c > limit_.load(); }

  // ------------------------------------------------------------------ per-candidate data
  struct Cand {
    int index = 0, orientation = 0;
    Arm arm_for_A = Arm::Right;
    std::array<int, 2> part{};  // part held by arm {right, left}
    CandidatePoses poses;
    std::array<std::vector<GraspEval>, 2> eval;
    Counters* cnt = nullptr;
  };

  const PartGrasp& grasp(const Cand& k, int arm, int g) const { return p_.grasps[k.part[arm]][g]; }
  Eigen::Isometry3d tcp_asm(const Cand& k, int arm, int g) const {
    return k.poses.T_world_assembly[k.part[arm]] * grasp(k, arm, g).T_part_tcp;
  }
  Eigen::Isometry3d tcp_preasm(const Cand& k, int arm, int g) const {
    return k.poses.T_world_preassembly[k.part[arm]] * grasp(k, arm, g).T_part_tcp;
  }
  bool reachable(int arm, const Eigen::Isometry3d& T) const {
    if (!opt_.workspace_test) return true;
    if ((T.translation() - ik_[arm]->shoulder()).norm() > ik_[arm]->reach_radius()) return false;
    return wrist_[arm].admits(T);
  }
  Vector6 home(int arm) const { return p_.q_home.segment<6>(6 * arm); }

  IkResult solve(Worker& w, int arm, const Eigen::Isometry3d& T, const Vector6& seed_q,
                 std::uint64_t seed) {
    IkOptions o = opt_.ik;
    o.seed = seed;
    ++w.ik_calls;
    return timed(w.t_ik, [&] { return ik_[arm]->solve(T, &seed_q, o, *w.ws[arm]); });
  }

  // ------------------------------------------------------------------ per-grasp table work
  // What does not depend on the candidate, once per (arm, part, grasp) for the whole search.
  Eigen::Isometry3d tcp_on_table(int part, int g) const {
    return p_.T_world_table[part] * p_.grasps[part][g].T_part_tcp;
  }

  /// Hand at grasp (jaw holding) and pre-grasp (jaw open) vs the table and the parts there.
  const TableEntry& table_hand_entry(Worker& w, int arm, int part, int g) {
    TableEntry& t = table_[arm][part][g];
    std::call_once(t.hand_once, [&] {
      const PartGrasp& gr = p_.grasps[part][g];
      const Eigen::Isometry3d T = tcp_on_table(part, g);
      HandObstacles at_grasp;  // fingers on the part: not against the part itself
      at_grasp.table = true;
      at_grasp.parts[other_index(part)] = &p_.T_world_table[other_index(part)];
      HandObstacles at_pre = at_grasp;
      at_pre.parts[part] = &p_.T_world_table[part];
      t.hand_ok = timed(w.t_hand, [&] {
        return !col_.hand_collides(Arm(arm), T, gr.width, at_grasp) &&
               !col_.hand_collides(Arm(arm), pregrasp_pose(T, p_.approach_distance), p_.open_width,
                                   at_pre);
      });
    });
    return t;
  }

  bool table_reachable(int arm, int part, int g) const {
    const Eigen::Isometry3d T = tcp_on_table(part, g);
    return reachable(arm, T) && reachable(arm, pregrasp_pose(T, p_.approach_distance));
  }

  /// IK at pre-grasp (seeded from home) and grasp (seeded from the pre-grasp solution).
  const TableEntry& table_ik_entry(Worker& w, int arm, int part, int g) {
    TableEntry& t = table_[arm][part][g];
    std::call_once(t.ik_once, [&] {
      const Eigen::Isometry3d T = tcp_on_table(part, g);
      const IkResult pre = solve(w, arm, pregrasp_pose(T, p_.approach_distance), home(arm),
                                 key_seed(opt_.seed, arm, part, g, -1, 0));
      if (!pre.ok) return;
      const IkResult gr = solve(w, arm, T, pre.q, key_seed(opt_.seed, arm, part, g, -1, 1));
      if (!gr.ok) return;
      t.ik_ok = true;
      t.q_pregrasp = pre.q;
      t.q_grasp = gr.q;
    });
    return t;
  }

  /// The hand vs the other part at assembly and pre-assembly: both parts move rigidly with
  /// the candidate, so this is asked once, in A's frame (rel_).
  const TableEntry& other_part_entry(Worker& w, int arm, int part, int g) {
    const int o = other_index(part);
    TableEntry& t = table_[arm][part][g];
    std::call_once(t.other_once, [&] {
      const PartGrasp& gr = p_.grasps[part][g];
      HandObstacles at_asm, at_pre;
      at_asm.parts[o] = &rel_.T_world_assembly[o];
      at_pre.parts[o] = &rel_.T_world_preassembly[o];
      timed(w.t_hand, [&] {
        t.asm_other_ok = !col_.hand_collides(Arm(arm), rel_.T_world_assembly[part] * gr.T_part_tcp,
                                             gr.width, at_asm);
        t.preasm_other_ok = !col_.hand_collides(
            Arm(arm), rel_.T_world_preassembly[part] * gr.T_part_tcp, gr.width, at_pre);
        return 0;
      });
    });
    return t;
  }

  /// Exhaustive: all the per-grasp table work of the search first, spread over the workers
  /// (the same entries the candidates would compute lazily: a grasp gets table IK iff its
  /// table hand check and reach test pass), so that no worker waits on another's call_once.
  void warm_up(Worker& w, bool main_thread) {
    for (;;) {
      poll(main_thread);
      if (stopping()) return;
      const int i = next_item_.fetch_add(1);
      if (i >= static_cast<int>(items_.size())) return;
      const auto [arm, part, g] = items_[static_cast<std::size_t>(i)];
      if (!table_hand_entry(w, arm, part, g).hand_ok) continue;
      other_part_entry(w, arm, part, g);
      if (table_reachable(arm, part, g)) table_ik_entry(w, arm, part, g);
    }
  }

  // ------------------------------------------------------------------ per-arm stages
  // Each stage is evaluated at most once per (candidate, arm, grasp) and counted then.
  template <class Check>
  static bool once(std::int8_t& memo, Cand& k, int arm, ArmStage stage, Check&& check) {
    if (memo < 0) {
      const bool ok = check();
      memo = ok;
      k.cnt->arm[arm][stage].add(ok);
    }
    return memo > 0;
  }

  bool table_hand(Worker& w, Cand& k, int arm, int g) {
    return once(k.eval[arm][g].table_hand, k, arm, kTableHand,
                [&] { return table_hand_entry(w, arm, k.part[arm], g).hand_ok; });
  }

  bool table_reach(Cand& k, int arm, int g) {
    return once(k.eval[arm][g].table_reach, k, arm, kTableReach,
                [&] { return table_reachable(arm, k.part[arm], g); });
  }

  /// Call after table_reach passed.
  bool table_ik(Worker& w, Cand& k, int arm, int g) {
    return once(k.eval[arm][g].table_ik, k, arm, kTableIk,
                [&] { return table_ik_entry(w, arm, k.part[arm], g).ik_ok; });
  }

  bool asm_reach(Cand& k, int arm, int g) {
    return once(k.eval[arm][g].asm_reach, k, arm, kAssemblyReach, [&] {
      return reachable(arm, tcp_asm(k, arm, g)) && reachable(arm, tcp_preasm(k, arm, g));
    });
  }

  bool hand_vs_table(Worker& w, int arm, const Eigen::Isometry3d& T, double width) const {
    HandObstacles obs;
    obs.table = true;
    return timed(w.t_hand, [&] { return col_.hand_collides(Arm(arm), T, width, obs); });
  }

  bool asm_hand(Worker& w, Cand& k, int arm, int g) {
    return once(k.eval[arm][g].asm_hand, k, arm, kAssemblyHand, [&] {
      return other_part_entry(w, arm, k.part[arm], g).asm_other_ok &&
             !hand_vs_table(w, arm, tcp_asm(k, arm, g), grasp(k, arm, g).width);
    });
  }

  bool preasm_hand(Worker& w, Cand& k, int arm, int g) {
    return once(k.eval[arm][g].preasm_hand, k, arm, kPreassemblyHand, [&] {
      return other_part_entry(w, arm, k.part[arm], g).preasm_other_ok &&
             !hand_vs_table(w, arm, tcp_preasm(k, arm, g), grasp(k, arm, g).width);
    });
  }

  bool asm_ik(Worker& w, Cand& k, int arm, int g) {
    GraspEval& e = k.eval[arm][g];
    return once(e.asm_ik, k, arm, kAssemblyIk, [&] {
      const IkResult r = solve(w, arm, tcp_asm(k, arm, g), home(arm),
                               key_seed(opt_.seed, arm, k.part[arm], g, k.orientation, 2));
      if (r.ok) e.q_asm = r.q;
      return r.ok;
    });
  }

  bool preasm_ik(Worker& w, Cand& k, int arm, int g) {
    GraspEval& e = k.eval[arm][g];
    return once(e.preasm_ik, k, arm, kPreassemblyIk, [&] {
      if (k.part[arm] == part_index(Part::A)) {
        e.q_preasm = e.q_asm;  // A does not move between pre-assembly and assembly
        return true;
      }
      const IkResult r = solve(w, arm, tcp_preasm(k, arm, g), e.q_asm,
                               key_seed(opt_.seed, arm, k.part[arm], g, k.orientation, 3));
      if (r.ok) e.q_preasm = r.q;
      return r.ok;
    });
  }

  static int other_index(int part) { return 1 - part; }

  // The paper's Method 1 chain for one arm, in its order; skip on the first failure.
  bool chain_method1(Worker& w, Cand& k, int arm, int g) {
    k.cnt->arm[arm][kGrasps].add(true);
    return table_hand(w, k, arm, g) && table_reach(k, arm, g) && table_ik(w, k, arm, g) &&
           asm_hand(w, k, arm, g) && asm_reach(k, arm, g) && asm_ik(w, k, arm, g) &&
           preasm_hand(w, k, arm, g) && preasm_ik(w, k, arm, g);
  }
  // Method 2 / Exhaustive: the hand-only checks (and the reach test), no IK.
  bool chain_hand_only(Worker& w, Cand& k, int arm, int g) {
    k.cnt->arm[arm][kGrasps].add(true);
    return table_hand(w, k, arm, g) && table_reach(k, arm, g) && asm_reach(k, arm, g) &&
           asm_hand(w, k, arm, g) && preasm_hand(w, k, arm, g);
  }
  // Method 2: IK for a grasp that passed chain_hand_only.
  bool chain_ik(Worker& w, Cand& k, int arm, int g) {
    return table_ik(w, k, arm, g) && asm_ik(w, k, arm, g) && preasm_ik(w, k, arm, g);
  }
  // Exhaustive, per grasp: what is shared by all candidates first (table hand checks and
  // table IK, cached per grasp for the whole search), then the candidate's hand checks.
  bool chain_exhaustive(Worker& w, Cand& k, int arm, int g) {
    k.cnt->arm[arm][kGrasps].add(true);
    return table_hand(w, k, arm, g) && table_reach(k, arm, g) && table_ik(w, k, arm, g) &&
           asm_reach(k, arm, g) && asm_hand(w, k, arm, g) && preasm_hand(w, k, arm, g);
  }
  // Exhaustive: the assembly IK of a grasp (after its pair passed the pose-only pair tests).
  bool chain_asm_ik(Worker& w, Cand& k, int arm, int g) {
    return asm_ik(w, k, arm, g) && preasm_ik(w, k, arm, g);
  }
  // Whether the assembly IK of a grasp is known to have failed in this candidate.
  static bool asm_ik_failed(const GraspEval& e) { return e.asm_ik == 0 || e.preasm_ik == 0; }

  // ------------------------------------------------------------------ pair stage
  /// Both arms' chains passed: the pair checks. Fills `sol` when feasible.
  bool pair_ok(Worker& w, Cand& k, int gr, int gl, AssemblySolution* sol) {
    return pair_poses_ok(w, k, gr, gl) && pair_states_ok(w, k, gr, gl, sol);
  }

  /// The pair tests that need only the TCP poses (no IK): symmetry, hand vs hand.
  bool pair_poses_ok(Worker& w, Cand& k, int gr, int gl) {
    Counters& c = *k.cnt;
    c.pair[kPairs].add(true);
    const std::array<int, 2> g = {gr, gl};
    if (opt_.symmetry_filter) {
      const bool ok = symmetry_ok(tcp_asm(k, 0, gr).translation(), tcp_asm(k, 1, gl).translation(),
                                  p_.symmetry_margin);
      c.pair[kSymmetry].add(ok);
      if (!ok) return false;
    }
    // Hands vs hands: the relative pose of the hands does not depend on the candidate, so it
    // is asked once per grasp pair, in A's frame.
    auto& slot = hands_table_[assignment(k)][pair_slot(k, g)];
    std::int8_t v = slot.load();
    if (v < 0) {
      std::array<Eigen::Isometry3d, 2> Ra, Rp;
      for (int a = 0; a < 2; ++a) {
        Ra[a] = rel_.T_world_assembly[k.part[a]] * grasp(k, a, g[a]).T_part_tcp;
        Rp[a] = rel_.T_world_preassembly[k.part[a]] * grasp(k, a, g[a]).T_part_tcp;
      }
      const double wr = grasp(k, 0, gr).width, wl = grasp(k, 1, gl).width;
      const bool ok = timed(w.t_hand, [&] {
        return !col_.hands_collide(Ra[0], wr, Ra[1], wl) &&
               !col_.hands_collide(Rp[0], wr, Rp[1], wl);
      });
      v = ok ? 1 : 0;
      slot.store(v);
    }
    c.pair[kHandVsHand].add(v > 0);
    return v > 0;
  }

  /// Whether the two parts are apart at {assembly, pre-assembly} (asked once per search).
  const std::array<bool, 2>& parts_apart() {
    std::call_once(apart_once_, [&] {
      const Eigen::Isometry3d& A = rel_.T_world_assembly[0];  // identity
      parts_apart_[0] = !col_.parts_collide(A.inverse() * rel_.T_world_assembly[1]);
      parts_apart_[1] =
          !col_.parts_collide(rel_.T_world_preassembly[0].inverse() * rel_.T_world_preassembly[1]);
    });
    return parts_apart_;
  }

  /// Index of the candidate's arm assignment in AssemblyProblem::arm_for_A.
  int assignment(const Cand& k) const { return k.arm_for_A == p_.arm_for_A[0] ? 0 : 1; }
  /// Slot of the grasp pair g = {right, left} in the per-assignment pair tables.
  std::size_t pair_slot(const Cand& k, const std::array<int, 2>& g) const {
    const int gA = g[k.part[0] == 0 ? 0 : 1], gB = g[k.part[0] == 0 ? 1 : 0];
    return static_cast<std::size_t>(gA) * p_.grasps[1].size() + gB;
  }

  /// The full-state pair tests (both arms' IK passed, pair_poses_ok too). Fills `sol`.
  bool pair_states_ok(Worker& w, Cand& k, int gr, int gl, AssemblySolution* sol) {
    Counters& c = *k.cnt;
    const std::array<int, 2> g = {gr, gl};
    std::array<ArmHolding, 2> hold;
    for (int a = 0; a < 2; ++a) {
      hold[a].part = k.part[a];
      hold[a].T_tcp_part = grasp(k, a, g[a]).T_part_tcp.inverse();
      hold[a].width = grasp(k, a, g[a]).width;
    }
    const GraspEval& er = k.eval[0][gr];
    const GraspEval& el = k.eval[1][gl];
    {
      // Pre-assembly first (cheaper: the parts are apart). The two held parts keep their
      // relative pose (T_A_B, or B retreated) in every candidate: it is tested once
      // (parts_apart), and left out of the per-candidate checks.
      Vector12 qa, qp;
      qa << er.q_asm, el.q_asm;
      qp << er.q_preasm, el.q_preasm;
      const std::array<bool, 2>& apart = parts_apart();
      const bool ok =
          apart[0] && apart[1] && timed(w.t_state, [&] {
            return col_.state_valid_parts_apart(qp, hold) && col_.state_valid_parts_apart(qa, hold);
          });
      c.pair[kStateAssembly].add(ok);
      if (!ok) return false;
    }
    const TableEntry& tr = table_[0][k.part[0]][gr];
    const TableEntry& tl = table_[1][k.part[1]][gl];
    {
      auto& slot = pair_table_[assignment(k)][pair_slot(k, g)];
      std::int8_t v = slot.load();
      if (v < 0) {
        Vector12 qg, qpre;
        qg << tr.q_grasp, tl.q_grasp;
        qpre << tr.q_pregrasp, tl.q_pregrasp;
        std::array<ArmHolding, 2> empty;
        empty[0].width = empty[1].width = p_.open_width;
        const bool ok = timed(w.t_state, [&] {
          return col_.state_valid(qg, hold, true) && col_.state_valid(qpre, empty, false);
        });
        v = ok ? 1 : 0;
        slot.store(v);
      }
      c.pair[kStateTable].add(v > 0);
      if (v == 0) return false;
    }
    if (sol) {
      sol->candidate = k.orientation;
      sol->arm_for_A = k.arm_for_A;
      sol->T_world_A = k.poses.T_world_assembly[0];
      sol->T_world_B = k.poses.T_world_assembly[1];
      sol->part = k.part;
      sol->grasp = g;
      sol->q_pregrasp = {tr.q_pregrasp, tl.q_pregrasp};
      sol->q_grasp = {tr.q_grasp, tl.q_grasp};
      sol->q_preassembly = {er.q_preasm, el.q_preasm};
      sol->q_assembly = {er.q_asm, el.q_asm};
      sol->score_terms = terms(w, *sol);
      const ScoreWeights& sw = opt_.weights;
      sol->score = sw.grasp * sol->score_terms[0] + sw.joint_margin * sol->score_terms[1] +
                   sw.manipulability * sol->score_terms[2] + sw.separation * sol->score_terms[3];
    }
    return true;
  }

 public:
  std::array<double, 4> terms(Worker& w, const AssemblySolution& s) const {
    std::array<double, 4> t{};
    t[0] = 0.5 * (p_.grasps[s.part[0]][s.grasp[0]].score + p_.grasps[s.part[1]][s.grasp[1]].score);
    t[0] = std::clamp(t[0], 0.0, 1.0);
    double margin = 1.0, cond = 1.0;
    for (int a = 0; a < 2; ++a) {
      margin = std::min({margin, normalised_joint_margin(model_, Arm(a), s.q_assembly[a]),
                         normalised_joint_margin(model_, Arm(a), s.q_preassembly[a])});
      cond = std::min(cond, inverse_condition(*w.ws[a], s.q_assembly[a]));
    }
    t[1] = margin;
    t[2] = cond;
    const Eigen::Vector3d pr = (s.part[0] == 0 ? s.T_world_A : s.T_world_B) *
                               p_.grasps[s.part[0]][s.grasp[0]].T_part_tcp.translation();
    const Eigen::Vector3d pl = (s.part[1] == 0 ? s.T_world_A : s.T_world_B) *
                               p_.grasps[s.part[1]][s.grasp[1]].T_part_tcp.translation();
    t[3] = std::min(1.0, (pr - pl).norm() / 0.2);
    return t;
  }

 private:
  // ------------------------------------------------------------------ one candidate
  /// Runs candidate c; false when it was abandoned (its result is not needed).
  bool candidate(Worker& w, int c, bool main_thread) {
    const int na = static_cast<int>(p_.arm_for_A.size());
    Cand k;
    k.index = c;
    k.orientation = order_[c / na];
    k.arm_for_A = p_.arm_for_A[c % na];
    k.part = k.arm_for_A == Arm::Right ? std::array<int, 2>{0, 1} : std::array<int, 2>{1, 0};
    k.poses = candidate_poses(p_, p_.candidates[k.orientation]);
    k.cnt = &counters_[c];
    Counters& cnt = *k.cnt;
    std::vector<AssemblySolution>& out = solutions_[c];

    if (opt_.side_constraint) {
      bool ok = true;
      for (int a = 0; a < 2; ++a) {
        const int part = k.part[a];
        ok =
            ok && side_ok(Arm(a), k.poses.T_world_assembly[part] * p_.center[part], p_.side_margin);
      }
      cnt.side.add(ok);
      if (!ok) return true;
    }
    for (int a = 0; a < 2; ++a) k.eval[a].assign(p_.grasps[k.part[a]].size(), GraspEval{});
    const int nr = static_cast<int>(k.eval[0].size());
    const int nl = static_cast<int>(k.eval[1].size());
    int ticks = 0;
    const auto check_abandon = [&] {
      if (++ticks % 64 == 0) poll(main_thread);
      return abandon(c);
    };

    if (opt_.method == SearchMethod::Method1) {
      for (int gr = 0; gr < nr; ++gr) {
        if (check_abandon()) return false;
        if (!chain_method1(w, k, 0, gr)) continue;
        // One right-arm choice per candidate (the paper): the left arm against it.
        for (int gl = 0; gl < nl; ++gl) {
          if (check_abandon()) return false;
          if (!chain_method1(w, k, 1, gl)) continue;
          AssemblySolution s;
          if (pair_ok(w, k, gr, gl, &s)) {
            out.push_back(std::move(s));
            cnt.solutions = 1;
            return true;
          }
        }
        return true;
      }
      return true;
    }

    if (opt_.method == SearchMethod::Exhaustive) {
      const bool complete = exhaustive(w, k, check_abandon, out);
      cnt.solutions = static_cast<std::int64_t>(out.size());
      return complete;
    }

    // Method 2: hand-only lists first, then a double loop with IK.
    std::array<std::vector<int>, 2> list;
    for (int a = 0; a < 2; ++a) {
      const int n = a == 0 ? nr : nl;
      for (int g = 0; g < n; ++g) {
        if (check_abandon()) return false;
        if (chain_hand_only(w, k, a, g)) list[a].push_back(g);
      }
      if (list[a].empty()) return true;
    }
    for (int gr : list[0]) {
      if (check_abandon()) return false;
      if (!chain_ik(w, k, 0, gr)) continue;
      for (int gl : list[1]) {
        if (check_abandon()) return false;
        if (!chain_ik(w, k, 1, gl)) continue;
        AssemblySolution s;
        if (pair_ok(w, k, gr, gl, &s)) {
          out.push_back(std::move(s));
          cnt.solutions = 1;
          return true;
        }
      }
    }
    return true;
  }

  /// Exhaustive ("Method 3") on candidate k, after the side constraint: the same feasible set
  /// as IK for every listed grasp and then every pair, in a cheaper order. Per arm, each grasp
  /// runs chain_exhaustive (table work is cached per grasp across candidates, so after the
  /// first candidates it only costs the candidate's hand checks). Then each (right, left)
  /// pair of the lists gets the pose-only tests (symmetry, hands vs hands: no IK) first, and
  /// only a grasp in a pair that passes them gets its assembly / pre-assembly IK (once per
  /// candidate); a pair whose grasp's IK already failed here is not examined again.
  template <class Abandon>
  bool exhaustive(Worker& w, Cand& k, const Abandon& check_abandon,
                  std::vector<AssemblySolution>& out) {
    std::array<std::vector<int>, 2> list;
    for (int a = 0; a < 2; ++a) {
      const int n = static_cast<int>(k.eval[a].size());
      for (int g = 0; g < n; ++g) {
        if (check_abandon()) return false;
        if (chain_exhaustive(w, k, a, g)) list[a].push_back(g);
      }
      if (list[a].empty()) return true;
    }
    for (int gr : list[0])
      for (int gl : list[1]) {
        if (check_abandon()) return false;
        if (asm_ik_failed(k.eval[0][gr])) break;
        if (asm_ik_failed(k.eval[1][gl])) continue;
        if (!pair_poses_ok(w, k, gr, gl)) continue;
        if (!chain_asm_ik(w, k, 0, gr)) break;
        if (!chain_asm_ik(w, k, 1, gl)) continue;
        AssemblySolution s;
        if (pair_states_ok(w, k, gr, gl, &s)) out.push_back(std::move(s));
      }
    return true;
  }

  // ------------------------------------------------------------------ result
  SearchResult collect(const std::vector<Worker>& w) {
    SearchResult r;
    r.method = opt_.method;
    const int last = std::min(total_ - 1, limit_.load());
    // Candidates the answer depends on: 0..last, those completed (all of them unless stopped).
    Counters sum;
    std::vector<AssemblySolution> sols;
    int examined = 0;
    for (int c = 0; c <= last; ++c) {
      if (!done_[c]) continue;
      ++examined;
      sum += counters_[c];
      for (auto& s : solutions_[c]) sols.push_back(std::move(s));
      const int na = static_cast<int>(p_.arm_for_A.size());
      r.pairs_per_candidate.push_back(
          {order_[c / na], p_.arm_for_A[c % na], static_cast<int>(counters_[c].solutions)});
    }
    r.candidates_examined = examined;
    if (opt_.method != SearchMethod::Exhaustive && sols.size() > 1) sols.resize(1);
    std::stable_sort(
        sols.begin(), sols.end(),
        [](const AssemblySolution& a, const AssemblySolution& b) { return a.score > b.score; });
    if (opt_.max_solutions > 0 && static_cast<int>(sols.size()) > opt_.max_solutions)
      sols.resize(opt_.max_solutions);
    r.solutions = std::move(sols);

    const auto push = [&](const std::string& name, const std::string& arm, const Count& c) {
      r.funnel.push_back({name, arm, c.tested, c.passed});
    };
    Count cand;
    cand.tested = cand.passed = examined;
    push("candidates", "both", cand);
    if (opt_.side_constraint) push("side", "both", sum.side);
    const auto push_pairs = [&](int from, int to) {
      for (int s = from; s < to; ++s) {
        if (s == kSymmetry && !opt_.symmetry_filter) continue;
        push(kPairStageNames[s], "both", sum.pair[s]);
      }
    };
    const auto push_arms = [&](const ArmStage* first, const ArmStage* last) {
      for (int a = 0; a < 2; ++a)
        for (const ArmStage* st = first; st != last; ++st)
          push(kArmStageNames[*st], to_string(Arm(a)), sum.arm[a][*st]);
    };
    if (opt_.method == SearchMethod::Exhaustive) {
      push_arms(std::begin(kExhaustiveArmOrder), std::end(kExhaustiveArmOrder));
      push_pairs(kPairs, kStateAssembly);
      push_arms(std::begin(kExhaustiveIkOrder), std::end(kExhaustiveIkOrder));
      push_pairs(kStateAssembly, kPairStageCount);
    } else {
      const ArmStage* order = opt_.method == SearchMethod::Method1 ? kMethod1Order : kMethod2Order;
      push_arms(order, order + kArmStageCount);
      push_pairs(0, kPairStageCount);
    }
    Count solved;
    solved.tested = solved.passed = sum.solutions;
    push("solutions", "both", solved);

    for (const auto& wk : w) {
      r.time_hand += wk.t_hand;
      r.time_ik += wk.t_ik;
      r.time_state += wk.t_state;
      r.ik_calls += wk.ik_calls;
    }
    r.wall_time = std::chrono::duration<double>(Clock::now() - start_).count();
    if (stop_.load())
      r.status = static_cast<Status>(reason_.load());
    else
      r.status = r.solutions.empty() ? Status::Infeasible : Status::Success;
    return r;
  }

  const AssemblyProblem& p_;
  const RobotModel& model_;
  std::array<const IkSolver*, 2> ik_;
  const AssemblyCollision& col_;
  const SearchOptions& opt_;
  const Termination& term_;
  std::array<WristBound, 2> wrist_;
  std::vector<int> order_;  // candidate indices in the order tried
  int total_ = 0;
  std::array<std::array<std::unique_ptr<TableEntry[]>, 2>, 2> table_;       // [arm][part][grasp]
  std::array<std::unique_ptr<std::atomic<std::int8_t>[]>, 2> pair_table_;   // [assignment]
  std::array<std::unique_ptr<std::atomic<std::int8_t>[]>, 2> hands_table_;  // [assignment]
  CandidatePoses rel_;  // the part poses in A's frame (the candidate T_world_A = identity)
  std::once_flag apart_once_;
  std::array<bool, 2> parts_apart_ = {false, false};
  std::vector<Counters> counters_;
  std::vector<std::vector<AssemblySolution>> solutions_;
  std::vector<char> done_;
  std::mutex mu_;
  int prefix_ = 0;
  std::int64_t found_ = 0;
  std::atomic<int> next_{0};
  std::vector<std::array<int, 3>> items_;  // warm_up's (arm, part, grasp) work items
  std::atomic<int> next_item_{0};
  std::atomic<int> limit_{0};
  std::atomic<bool> stop_{false};
  std::atomic<int> reason_{static_cast<int>(Status::Success)};  // why stop_ was set
  Clock::time_point start_;
};

}  // namespace

/// The wrist bound of an arm: the origin of its last joint's link is fixed in the TCP frame,
/// and lies at most the sum of the link offsets on the path down from the first joint's link
/// away from that link's origin (a revolute joint turns its child about the child's origin).
WristBound arm_wrist_bound(const RobotModel& model, Arm arm) {
  WristBound b;
  b.radius = std::numeric_limits<double>::infinity();
  const auto& links = model.links();
  int first = -1, last = -1;
  for (std::size_t l = 0; l < links.size(); ++l) {
    if (links[l].q_index == arm_offset(arm)) first = static_cast<int>(l);
    if (links[l].q_index == arm_offset(arm) + kArmDof - 1) last = static_cast<int>(l);
  }
  if (first < 0 || last < 0) return b;
  double sum = 0.0;
  int l = last;
  for (; l >= 0 && l != first; l = links[static_cast<std::size_t>(l)].parent) {
    const LinkInfo& li = links[static_cast<std::size_t>(l)];
    if (li.joint_type == JointType::Prismatic) return b;
    sum += li.T_parent_joint.translation().norm();
  }
  if (l != first) return b;
  // The tip must be a fixed descendant of the last joint's link.
  const int tip = model.link_index(model.tip_link(arm));
  int t = tip;
  for (; t >= 0 && t != last; t = links[static_cast<std::size_t>(t)].parent)
    if (links[static_cast<std::size_t>(t)].joint_type != JointType::Fixed) return b;
  if (t != last) return b;
  const Vector12 q12 = Vector12::Zero();
  const Eigen::Isometry3d T_tip = model.link_pose(links[static_cast<std::size_t>(tip)].name, q12);
  const Eigen::Isometry3d T_last = model.link_pose(links[static_cast<std::size_t>(last)].name, q12);
  b.p_tcp_wrist = (T_tip.inverse() * T_last).translation();
  b.shoulder = model.link_pose(links[static_cast<std::size_t>(first)].name, q12).translation();
  b.radius = sum + 1e-3;  // IK answers are within its tolerance (≪ 1 mm) of the target
  return b;
}

std::uint64_t assembly_ik_seed(std::uint64_t seed, int arm, int part, int grasp, int candidate,
                               int pose) {
  return key_seed(seed, arm, part, grasp, candidate, pose);
}

SearchMethod search_method_from_string(const std::string& name) {
  if (name == "method1") return SearchMethod::Method1;
  if (name == "method2") return SearchMethod::Method2;
  if (name == "exhaustive" || name == "method3") return SearchMethod::Exhaustive;
  throw InputError("method must be \"method1\", \"method2\" or \"exhaustive\", got \"" + name +
                   "\"");
}

const char* to_string(SearchMethod m) {
  switch (m) {
    case SearchMethod::Method1:
      return "method1";
    case SearchMethod::Method2:
      return "method2";
    default:
      return "exhaustive";
  }
}

AssemblySearch::AssemblySearch(const RobotModel& model, const IkSolver& ik_right,
                               const IkSolver& ik_left, const AssemblyCollision& collision,
                               AssemblyProblem problem)
    : model_(&model),
      ik_{&ik_right, &ik_left},
      collision_(&collision),
      problem_(std::move(problem)) {
  if (ik_right.arm() != Arm::Right || ik_left.arm() != Arm::Left)
    throw InputError("AssemblySearch needs the right arm's IK solver first, then the left's");
  problem_.validate();
  for (int a = 0; a < 2; ++a) wrist_[a] = arm_wrist_bound(model, Arm(a));
}

SearchResult AssemblySearch::search(const SearchOptions& options,
                                    const Termination& termination) const {
  if (options.workers < 1)
    throw InputError("workers must be ≥ 1, got " + std::to_string(options.workers));
  if (options.max_solutions < 0)
    throw InputError("max_solutions must be ≥ 0 (0 = all), got " +
                     std::to_string(options.max_solutions));
  if (options.ik.max_attempts < 1) throw InputError("ik.max_attempts must be ≥ 1");
  const int n = static_cast<int>(problem_.candidates.size());
  for (std::size_t i = 0; i < options.candidate_order.size(); ++i) {
    const int c = options.candidate_order[i];
    if (c < 0 || c >= n)
      throw InputError("candidate_order[" + std::to_string(i) + "] = " + std::to_string(c) +
                       " is not a candidate index (0.." + std::to_string(n - 1) + ")");
  }
  Run run(*this, *model_, ik_, *collision_, options, termination);
  return run.run();
}

std::array<double, 4> AssemblySearch::score_terms(const AssemblySolution& s) const {
  SearchOptions o;
  const Termination never;
  Run run(*this, *model_, ik_, *collision_, o, never);
  Worker w;
  for (int a = 0; a < 2; ++a) w.ws[a] = ik_[a]->make_workspace();
  return run.terms(w, s);
}

}  // namespace dualasm
