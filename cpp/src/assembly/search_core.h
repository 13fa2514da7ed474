#pragma once
// Private to the assembly search (not installed). One search run is a SearchCore — the
// candidate loop and its stop rules, the per-(orientation, grasp) stages with their caches,
// the pair checks and the score — driven by one SearchStrategy per method, which decides the
// order of the stages within a candidate (search_method1.cpp, search_method2.cpp,
// search_exhaustive.cpp), in the way an OMPL Planner works over its ProblemDefinition.
//
// Every stage is evaluated at most once per (candidate, arm, grasp) and counted when it is,
// so a strategy's funnel is the count of what it asked. Cached values shared by candidates are
// pure functions of their key (see assembly_search.h), whichever worker computes them.
#include <array>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <utility>
#include <vector>

#include "dualasm/assembly/assembly_collision.h"
#include "dualasm/assembly/assembly_search.h"

namespace dualasm::search_detail {

using Clock = std::chrono::steady_clock;

// ---------------------------------------------------------------------------------- stages
/// Per-arm stages of one (candidate, grasp).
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
/// Stages of one (candidate, right grasp, left grasp).
enum PairStage {
  kPairs,
  kSymmetry,
  kHandVsHand,
  kStateAssembly,
  kStateTable,
  kStraightLines,
  kPairStageCount
};
/// The straight segments StraightLineCheck follows, in the motion's order.
enum LineSegment { kApproach, kLift, kInsert, kRetreat, kLineSegmentCount };
/// How a straight segment failed (StraightLineResult::Failure without collisions).
enum LineFailure { kLineIk, kLineJump, kLineOff, kLineFailureCount };

/// Why a stage rejected, as a small code (0: passed, or no reason known). Codes below
/// kContactBase are fixed (reach, IK, state checks, prefilters); above it they encode a hand
/// contact (SearchCore::contact_why / pair_why), decoded by SearchCore::reason_name.
using Why = std::uint16_t;
/// The poses a per-grasp reason is about.
enum Pose { kAtGrasp, kAtPregrasp, kAtAssembly, kAtPreassembly, kInserting, kPoseCount };
constexpr Why kPass = 0;
constexpr Why kReachBase = 1;                             // + 2·pose + (wrist ? 1 : 0)
constexpr Why kIkBase = kReachBase + 2 * kPoseCount;      // + pose
constexpr Why kStateBase = kIkBase + kPoseCount;          // + pose: the full state collides
constexpr Why kPartsTouchBase = kStateBase + kPoseCount;  // + pose (assembly, pre-assembly)
constexpr Why kSideBase = kPartsTouchBase + kPoseCount;   // + arm whose part is beyond y = 0
constexpr Why kSymmetryWhy = kSideBase + 2;
constexpr Why kLineBase = kSymmetryWhy + 1;  // + (segment·2 + arm)·kLineFailureCount + failure
constexpr Why kContactBase = kLineBase + kLineSegmentCount * 2 * kLineFailureCount;

struct Count {
  std::int64_t tested = 0, passed = 0;
  /// Rejections by reason (code, count), in first-seen order; made deterministic when summed.
  std::vector<std::pair<Why, std::int64_t>> why;
  void add(bool ok, Why reason = kPass) {
    ++tested;
    passed += ok ? 1 : 0;
    if (!ok && reason != kPass) note(reason, 1);
  }
  void note(Why reason, std::int64_t n) {
    for (auto& [r, c] : why)
      if (r == reason) {
        c += n;
        return;
      }
    why.emplace_back(reason, n);
  }
  void operator+=(const Count& o) {
    tested += o.tested;
    passed += o.passed;
    for (const auto& [r, c] : o.why) note(r, c);
  }
};

/// Funnel counts of one candidate (summed over a prefix of candidates at the end).
struct Counters {
  Count side;
  std::array<std::array<Count, kArmStageCount>, 2> arm{};  // [arm_index][stage]
  std::array<Count, kPairStageCount> pair{};
  std::int64_t solutions = 0;
  void operator+=(const Counters& o);
};

/// Orientation-independent work per (arm, part, grasp), computed once and shared by threads.
struct TableEntry {
  std::once_flag hand_once, ik_once, other_once;
  bool hand_ok = false, ik_ok = false;
  Why hand_why = kPass, ik_why = kPass, asm_other_why = kPass, preasm_other_why = kPass;
  /// The hand vs the other part at assembly / pre-assembly: both parts move rigidly with the
  /// candidate, so this is asked once, in A's frame.
  bool asm_other_ok = false, preasm_other_ok = false;
  Vector6 q_pregrasp = Vector6::Zero(), q_grasp = Vector6::Zero();
  /// Approach and lift lines (StraightLineCheck) from q_pregrasp; line_state −1 not yet
  /// known, 1 passed, 0 failed with line_why, 2 stopped by the termination.
  std::mutex line_mu;
  std::int8_t line_state = -1;
  Why line_why = kPass;
};

/// Per-thread state: IK scratch and time accounting.
struct Worker {
  std::array<std::unique_ptr<IkWorkspace>, 2> ws;
  double t_hand = 0, t_ik = 0, t_state = 0;
  std::int64_t ik_calls = 0;
  bool main_thread = false;  ///< worker 0, the calling thread: the one that polls termination
};

/// Per (candidate, arm, grasp) results; −1 = not evaluated yet in this candidate.
struct GraspEval {
  std::int8_t table_hand = -1, table_reach = -1, table_ik = -1;
  std::int8_t asm_reach = -1, asm_hand = -1, preasm_hand = -1, asm_ik = -1, preasm_ik = -1;
  std::int8_t lines = -1;  ///< insert and retreat lines: as TableEntry::line_state
  Why lines_why = kPass;
  Vector6 q_asm = Vector6::Zero(), q_preasm = Vector6::Zero();
};

/// One candidate: an orientation with an arm assignment.
struct Cand {
  int index = 0;        ///< position in the run's candidate sequence
  int orientation = 0;  ///< index into AssemblyProblem::candidates
  Arm arm_for_A = Arm::Right;
  std::array<int, 2> part{};  ///< part held by arm {right, left}
  CandidatePoses poses;
  std::array<std::vector<GraspEval>, 2> eval;  ///< [arm][grasp]
  Counters* cnt = nullptr;
  bool reasons = true;  ///< SearchOptions::reasons
  int ticks = 0;        ///< SearchCore::abandon calls, to poll the termination now and then
};

class SearchCore;

/// One search method: the order of the stages within a candidate (after the side constraint)
/// and the funnel it reports. Stateless: all state of a run lives in the SearchCore.
class SearchStrategy {
 public:
  virtual ~SearchStrategy() = default;
  /// Method 1 / 2: the answer is the first candidate (in order) with a solution, one solution.
  /// Exhaustive: every solution of the candidates, up to SearchOptions::max_solutions.
  virtual bool first_solution_only() const = 0;
  /// Work shared by all candidates, run by every worker before the candidates (default none).
  virtual void prepare(SearchCore& core, Worker& w) const {
    (void)core;
    (void)w;
  }
  /// Candidate k: its solutions into `out`; false when abandoned (core.abandon(k) said so).
  virtual bool run_candidate(SearchCore& core, Worker& w, Cand& k,
                             std::vector<AssemblySolution>& out) const = 0;
  /// Appends the per-arm and pair stages of the funnel, in the order the method applies them.
  virtual void funnel(const SearchCore& core, const Counters& sum,
                      std::vector<FunnelStage>& out) const = 0;
};

std::unique_ptr<SearchStrategy> make_method1();
std::unique_ptr<SearchStrategy> make_method2();
std::unique_ptr<SearchStrategy> make_exhaustive();

/// The seed of one IK target (assembly_ik_seed).
std::uint64_t key_seed(std::uint64_t seed, int arm, int part, int grasp, int candidate, int what);

class SearchCore {
 public:
  SearchCore(const AssemblySearch& search, const RobotModel& model,
             std::array<const IkSolver*, 2> ik, const AssemblyCollision& col,
             const SearchOptions& opt, const Termination& termination,
             const SearchStrategy& strategy);

  SearchResult run();

  const AssemblyProblem& problem() const { return p_; }
  const SearchOptions& options() const { return opt_; }
  Worker make_worker() const;

  // ------------------------------------------------------------------ scheduling
  /// Whether the rest of candidate k can be abandoned (stopped, or its result not needed);
  /// polls the termination every 64 calls.
  bool abandon(Cand& k, const Worker& w);
  bool stopping() const { return stop_.load(std::memory_order_relaxed); }
  void poll(const Worker& w);

  // ------------------------------------------------------------------ per-grasp table work
  /// (arm, part, grasp) work items for a strategy's prepare(): every grasp of every arm
  /// assignment. Items are handed out once each across workers.
  bool next_item(std::array<int, 3>& item);
  const TableEntry& table_hand_entry(Worker& w, int arm, int part, int g);
  const TableEntry& table_ik_entry(Worker& w, int arm, int part, int g);
  const TableEntry& other_part_entry(Worker& w, int arm, int part, int g);
  /// The hand of `part`'s grasp vs the other part `o` at poses along the insertion (A
  /// still, B between pre-assembly and assembly): kPass, or what touched.
  Why inserting_other_why(int arm, int part, const PartGrasp& grasp, int o) const;
  /// kPass, or why the grasp's table pose or its pre-grasp is out of reach.
  Why table_unreachable(int arm, int part, int g) const;

  // ------------------------------------------------------------------ per-(candidate, grasp)
  // Each evaluated at most once per (candidate, arm, grasp) and counted then.
  bool table_hand(Worker& w, Cand& k, int arm, int g);
  bool table_reach(Cand& k, int arm, int g);
  bool table_ik(Worker& w, Cand& k, int arm, int g);  ///< after table_reach passed
  bool asm_reach(Cand& k, int arm, int g);
  bool asm_hand(Worker& w, Cand& k, int arm, int g);
  bool preasm_hand(Worker& w, Cand& k, int arm, int g);
  bool asm_ik(Worker& w, Cand& k, int arm, int g);
  bool preasm_ik(Worker& w, Cand& k, int arm, int g);  ///< after asm_ik passed
  /// Counts one (candidate, grasp) entering a method's per-arm chain.
  static void count_grasp(Cand& k, int arm) { k.cnt->arm[arm][kGrasps].add(true); }
  /// Whether the assembly IK of a grasp is known to have failed in this candidate.
  static bool asm_ik_failed(const GraspEval& e) { return e.asm_ik == 0 || e.preasm_ik == 0; }

  // ------------------------------------------------------------------ pairs
  /// Both arms' chains passed: all pair checks (poses, then full states at assembly, then at
  /// the table). Fills `sol` when feasible.
  bool pair_ok(Worker& w, Cand& k, int gr, int gl, AssemblySolution* sol) {
    if (!pair_poses_ok(w, k, gr, gl) || !pair_assembly_ok(w, k, gr, gl) ||
        !pair_table_ok(w, k, gr, gl) || !pair_lines_ok(w, k, gr, gl))
      return false;
    fill_solution(w, k, gr, gl, *sol);
    return true;
  }
  /// The pair tests that need only the TCP poses (no IK): symmetry, hand vs hand.
  bool pair_poses_ok(Worker& w, Cand& k, int gr, int gl);
  /// The full states at pre-grasp and grasp (both arms' table IK passed): the same for every
  /// candidate, so asked once per grasp pair and arm assignment.
  bool pair_table_ok(Worker& w, Cand& k, int gr, int gl);
  /// The full states at pre-assembly and assembly (both arms' assembly IK passed).
  bool pair_assembly_ok(Worker& w, Cand& k, int gr, int gl);
  /// The straight segments of both arms (SearchOptions::lines), the pair's last stage; false
  /// also when the termination stopped a line (then stopping() is true).
  bool pair_lines_ok(Worker& w, Cand& k, int gr, int gl);
  /// The solution of a pair that passed every check, with its score.
  void fill_solution(Worker& w, const Cand& k, int gr, int gl, AssemblySolution& sol) const;

  /// Score terms of a solution (see ScoreWeights).
  std::array<double, 4> terms(Worker& w, const AssemblySolution& s) const;

  // ------------------------------------------------------------------ funnel helpers
  /// Appends the per-arm stages `order` for both arms (right, then left).
  void push_arm_stages(const Counters& sum, const ArmStage* first, const ArmStage* last,
                       std::vector<FunnelStage>& out) const;
  /// The text of a reason code ("fingers below the table top at grasp", ...).
  std::string reason_name(Why why) const;
  /// The code of a hand contact at `pose` by `arm`, holding `part`; kPass when none.
  Why contact_why(const HandHit& h, int part, Pose pose) const;
  /// The code of a hands-vs-hands contact at `pose` (assembly / pre-assembly).
  Why pair_why(const HandHit& h, Pose pose) const;
  /// Appends the pair stages [from, to) (symmetry only when the filter is on).
  void push_pair_stages(const Counters& sum, int from, int to, std::vector<FunnelStage>& out) const;

 private:
  bool run_one(Worker& w, int c);
  void loop(Worker& w);
  void finish(int c);
  SearchResult collect(const std::vector<Worker>& w);

  const PartGrasp& grasp(const Cand& k, int arm, int g) const { return p_.grasps[k.part[arm]][g]; }
  Eigen::Isometry3d tcp_asm(const Cand& k, int arm, int g) const;
  Eigen::Isometry3d tcp_preasm(const Cand& k, int arm, int g) const;
  Eigen::Isometry3d tcp_on_table(int part, int g) const;
  /// kPass, or why the TCP pose T at `pose` is certainly out of reach (the workspace test).
  Why unreachable(int arm, const Eigen::Isometry3d& T, Pose pose) const;
  Vector6 home(int arm) const { return p_.q_home.segment<6>(6 * arm); }
  IkResult solve(Worker& w, int arm, const Eigen::Isometry3d& T, const Vector6& seed_q,
                 std::uint64_t seed) const;
  Why hand_vs_table(Worker& w, int arm, const Eigen::Isometry3d& T, double width, Pose pose) const;
  /// One straight line of `arm` from q_start to T_goal: kPass, its reason, or −1 if stopped;
  /// q_end gets where it ended.
  int line_why(Worker& w, int arm, const Vector6& q_start, const Eigen::Isometry3d& T_goal,
               LineSegment segment, Vector6& q_end);
  int table_lines(Worker& w, int arm, int part, int g);
  int candidate_lines(Worker& w, Cand& k, int arm, int g);
  void mark_stopped(Status why);
  std::vector<FunnelStage::Reason> reasons(const Count& c) const;
  std::array<ArmHolding, 2> holding(const Cand& k, int gr, int gl) const;
  const std::array<bool, 2>& parts_apart();
  int assignment(const Cand& k) const { return k.arm_for_A == p_.arm_for_A[0] ? 0 : 1; }
  std::size_t pair_slot(const Cand& k, const std::array<int, 2>& g) const;

  const AssemblyProblem& p_;
  const RobotModel& model_;
  std::array<const IkSolver*, 2> ik_;
  const AssemblyCollision& col_;
  const SearchOptions& opt_;
  const Termination& term_;
  const SearchStrategy& strategy_;
  std::array<WristBound, 2> wrist_;
  std::vector<int> order_;  // candidate indices in the order tried
  int total_ = 0;
  std::array<std::array<std::unique_ptr<TableEntry[]>, 2>, 2> table_;       // [arm][part][grasp]
  std::array<std::unique_ptr<std::atomic<std::int8_t>[]>, 2> pair_table_;   // [assignment]
  std::array<std::unique_ptr<std::atomic<std::int8_t>[]>, 2> hands_table_;  // [assignment]
  // Why a pair table slot failed, written before its slot (same index).
  std::array<std::unique_ptr<Why[]>, 2> pair_why_, hands_why_;
  std::array<Why, 2> apart_why_ = {kPass, kPass};
  std::vector<int> piece_label_;     // hand piece → index into labels_
  std::vector<std::string> labels_;  // piece labels, then "hand" (unknown piece)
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
  std::vector<std::array<int, 3>> items_;  // next_item's (arm, part, grasp) work items
  std::atomic<int> next_item_{0};
  std::atomic<int> limit_{0};
  std::atomic<bool> stop_{false};
  std::atomic<int> reason_{static_cast<int>(Status::Success)};  // why stop_ was set
  Clock::time_point start_;
};

}  // namespace dualasm::search_detail
