#pragma once
// Assembly-pose search (the paper, sections 2.2-2.4): for candidate assembly poses of part A,
// find one grasp per part and IK for both arms at pre-grasp, grasp, pre-assembly and assembly,
// all collision free. Method 1 and Method 2 are the paper's two search orders; Exhaustive
// ("Method 3") finds every feasible (candidate, right grasp, left grasp) and ranks them.
//
// Exhaustive does the same checks in a cheaper order, with the same answers: everything that
// does not depend on the candidate once per search (per grasp: the table hand checks, table IK,
// the hand vs the other part at assembly and pre-assembly, which move rigidly together; per
// grasp pair: hands vs hands; per search: the two parts vs each other), the workspace test
// (reach sphere, wrist bound) before IK, and per candidate the pose-only pair tests and the
// pair's full states at the table (cached per grasp pair) before the assembly IK of the
// grasps in a surviving pair. Its funnel lists the stages in that order.
//
// Inside, each method is a strategy (cpp/src/assembly/search_method1.cpp, search_method2.cpp,
// search_exhaustive.cpp) over one shared core (search_core.h: the candidate loop, the stages
// with their caches, the pair checks and the score).
//
// The search is immutable after construction and reentrant: search() may be called from
// several threads. Every cached value (IK per arm, grasp and pose; hand checks; full-state
// checks) is a pure function of its key, so the answer for a seed does not depend on the
// number of workers or on their timing (a termination that fires aside).
#include <Eigen/Geometry>
#include <array>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "dualasm/assembly/assembly_collision.h"
#include "dualasm/assembly/assembly_problem.h"
#include "dualasm/core/status.h"
#include "dualasm/core/termination.h"
#include "dualasm/kinematics/ik_solver.h"
#include "dualasm/planning/straight_line.h"

namespace dualasm {

enum class SearchMethod { Method1, Method2, Exhaustive };
/// "method1" | "method2" | "exhaustive"; anything else throws InputError.
SearchMethod search_method_from_string(const std::string& name);
const char* to_string(SearchMethod method);

/// Weights of the solution score (each term is in [0, 1]; higher is better).
struct ScoreWeights {
  double grasp = 1.0;           ///< mean of the two grasp scores
  double joint_margin = 1.0;    ///< smallest normalised distance to a joint limit, both arms
  double manipulability = 1.0;  ///< smallest inverse condition number of the arm Jacobians
  double separation = 0.5;      ///< distance between the TCPs at assembly / 0.2 m, capped at 1
};

/// The straight TCP segments of the motion a solution must allow (issue 15): each arm follows
/// each line in one IK branch from its keyframe, IK seeded with the previous sample, no joint
/// changing more than max_joint_step between samples `step` apart (plan_straight_line without
/// collision checks: collisions stay the motion's job). The segments, as the motion plans them:
/// approach (pre-grasp → grasp), lift (from the approach's end, straight up by lift_height),
/// insert (pre-assembly → assembly, from the pre-assembly solution) and retreat (from the
/// insert's end, back along each TCP's −z by retreat_distance).
struct StraightLineCheck {
  bool enabled = true;
  /// m between IK samples and rad a joint may change between them (more is a jump): the
  /// motion's own line settings (StraightLineOptions), so that the search predicts its lines.
  double step = StraightLineOptions{}.step;
  double max_joint_step = StraightLineOptions{}.max_joint_step;
  double lift_height = 0.05;      ///< m; 0 = no lift segment
  double retreat_distance = 0.0;  ///< m; 0 = no retreat segment (the motion does not release)
  /// Only the hand that inserted (holding B) retreats, as the cycle's retreat_insert does;
  /// false: both hands, as the motion's release option does.
  bool retreat_inserting_only = false;
};

struct SearchOptions {
  SearchMethod method = SearchMethod::Exhaustive;
  std::uint64_t seed = 0;  ///< IK restarts; every IK target gets a seed derived from it
  int workers = 1;         ///< threads over candidates
  /// Exhaustive: stop once the first candidates (in order) hold this many solutions, and
  /// return the best max_solutions of them; 0 = all. Method 1 / 2 return one solution.
  int max_solutions = 0;
  /// IK per target; max_attempts is the budget (results do not depend on timing). 7 attempts =
  /// the seed and the 6 nearest seed-table entries: on the sample assemblies 64 attempts find
  /// no more assembly-pose solutions, and failures (most targets) cost 3x less than with 24.
  IkOptions ik = [] {
    IkOptions o;
    o.max_attempts = 7;
    return o;
  }();
  /// Indices into AssemblyProblem::candidates to try, in this order; empty = all, in order.
  std::vector<int> candidate_order;
  bool side_constraint = true;  ///< the paper's side constraint on candidates
  bool symmetry_filter = true;  ///< the paper's symmetry prefilter on grasp pairs
  /// Reject unreachable TCP poses before IK: the TCP beyond the IK solver's reach radius, or
  /// the wrist (the last arm joint's origin, fixed in the TCP frame) beyond the sum of the
  /// arm's link offsets from the first arm joint (exact bounds: no reachable pose is lost).
  bool workspace_test = true;
  /// Record why each stage rejects (FunnelStage::reasons); off only saves the bookkeeping.
  bool reasons = true;
  /// The last stage, "straight_lines": the solution's straight segments (StraightLineCheck).
  StraightLineCheck lines;
  /// m: at assembly, the hands are checked against each other with the hand holding B
  /// opened by this much past its grasp width (the cycle's release; 0: at the grasp width).
  double release_opening = 0.0;
  ScoreWeights weights;
};

/// One feasible assembly: candidate, grasps and the eight arm configurations.
struct AssemblySolution {
  int candidate = -1;  ///< index into AssemblyProblem::candidates
  Arm arm_for_A = Arm::Right;
  Eigen::Isometry3d T_world_A = Eigen::Isometry3d::Identity();  ///< at assembly
  Eigen::Isometry3d T_world_B = Eigen::Isometry3d::Identity();  ///< at assembly
  /// Per arm, indexed by arm_index {right, left}: the part held (part_index), its grasp id.
  std::array<int, 2> part = {0, 1};
  std::array<int, 2> grasp = {-1, -1};
  /// Joint values (rad) per arm {right, left}.
  std::array<Vector6, 2> q_pregrasp, q_grasp, q_preassembly, q_assembly;
  double score = 0.0;
  /// The score terms before weighting: grasp, joint margin, manipulability, separation.
  std::array<double, 4> score_terms = {0, 0, 0, 0};
};

/// How many candidates one filter stage examined and let through. A candidate is an
/// orientation (stage "candidates", "side"), an (orientation, grasp) of one arm, or an
/// (orientation, right grasp, left grasp) pair (arm "both").
struct FunnelStage {
  /// Why candidates were rejected, e.g. "fingers below the table top at grasp", and how many.
  using Reason = std::pair<std::string, std::int64_t>;
  std::string name;
  std::string arm;  ///< "right", "left", or "both" for orientation and pair stages
  std::int64_t tested = 0;
  std::int64_t passed = 0;
  /// The rejections by reason, most frequent first (ties by name); they sum to at most
  /// tested − passed (all of it when every rejection of the stage knows its reason). Hand
  /// checks name the hand piece that touched first (fingers, palm, ...: hand_piece_labels) and
  /// what it touched (the table, its own part, the other part, the other hand) and where
  /// (grasp, pre-grasp, assembly, pre-assembly); reach and IK stages the pose.
  std::vector<Reason> reasons;
};

struct CandidateStat {
  int candidate = 0;  ///< index into AssemblyProblem::candidates
  Arm arm_for_A = Arm::Right;
  int pairs = 0;  ///< feasible (right grasp, left grasp) pairs found
};

struct SearchResult {
  /// Success: at least one solution, every candidate it promised to look at examined.
  /// Infeasible: all examined, none feasible (the funnel shows where they died). Timeout /
  /// Cancelled: the termination fired; the solutions found so far are returned.
  Status status = Status::Infeasible;
  SearchMethod method = SearchMethod::Exhaustive;
  std::vector<AssemblySolution> solutions;  ///< best score first (Method 1 / 2: just one)
  /// The filter stages in the order the method applies them. Counts cover the candidates up
  /// to the last one the answer depends on, so they are the same for 1 and N workers.
  std::vector<FunnelStage> funnel;
  /// Per candidate examined: distinct (right, left) grasp pairs found feasible there. Method 1
  /// and 2 stop at the first, Exhaustive finds them all.
  std::vector<CandidateStat> pairs_per_candidate;
  int candidates_examined = 0;
  /// Seconds: wall time, and thread time summed over workers in each kind of work (these do
  /// depend on the machine and the number of workers).
  double wall_time = 0.0;
  double time_hand = 0.0, time_ik = 0.0, time_state = 0.0;
  std::int64_t ik_calls = 0;  ///< IK solves actually run (cache misses); timing dependent
};

/// The IK seed the search gives one target: a pure function of the search seed, the arm
/// (arm_index), the part (part_index), the grasp id, the candidate (index into candidates, −1
/// for the table poses) and the pose (0 pre-grasp, 1 grasp, 2 assembly, 3 pre-assembly).
/// IK seeds (q): pre-grasp from q_home, grasp from the pre-grasp answer, assembly from q_home,
/// pre-assembly from the assembly answer (the arm holding A keeps its assembly answer).
std::uint64_t assembly_ik_seed(std::uint64_t seed, int arm, int part, int grasp, int candidate,
                               int pose);

// WristBound and arm_wrist_bound (the workspace test) live in kinematics/ik_solver.h.

class AssemblySearch {
 public:
  /// Keeps references: `model`, both IK solvers and `collision` must outlive the search.
  /// `problem` is validated and copied.
  AssemblySearch(const RobotModel& model, const IkSolver& ik_right, const IkSolver& ik_left,
                 const AssemblyCollision& collision, AssemblyProblem problem);

  const AssemblyProblem& problem() const { return problem_; }

  /// Run one search until done or until `termination` fires (Status::Timeout /
  /// Status::Cancelled, with the solutions so far). Infeasible is a status, not an exception.
  /// Only the calling thread (worker 0) polls `termination` itself (a binding's stop check
  /// may need the main thread); the other workers read its deadline and a shared stop flag.
  SearchResult search(const SearchOptions& options,
                      const Termination& termination = Termination()) const;

  /// Score terms of a configuration set (see ScoreWeights), for tests and re-ranking.
  std::array<double, 4> score_terms(const AssemblySolution& s) const;

 private:
  const RobotModel* model_;
  std::array<const IkSolver*, 2> ik_;
  const AssemblyCollision* collision_;
  AssemblyProblem problem_;

  std::array<WristBound, 2> wrist_;

 public:
  const WristBound& wrist_bound(Arm arm) const { return wrist_[arm_index(arm)]; }
};

}  // namespace dualasm
