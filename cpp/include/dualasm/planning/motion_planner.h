#pragma once
// The 12-D dual-arm motion planner: both arms as one OMPL RealVectorStateSpace(12) problem
// ([RARM_JOINT0..5, LARM_JOINT0..5], bounds from the URDF limits), planned by an OMPL planner
// chosen by name (the paper's RRT with goal bias 0.3 by default), shortcut 500 times (the
// paper), optionally vertex-reduced and B-spline smoothed, and re-checked densely.
//
// OMPL is an implementation detail: no OMPL header is included here.
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "dualasm/core/status.h"
#include "dualasm/core/termination.h"
#include "dualasm/core/types.h"
#include "dualasm/planning/joint_path.h"
#include "dualasm/planning/state_validator.h"

namespace dualasm {

class RobotModel;

/// Planners by name: "rrt", "rrtconnect", "bitrrt", "rrtstar", "prm".
enum class PlannerType { Rrt, RrtConnect, BiTrrt, RrtStar, Prm };
/// Name → PlannerType; unknown names throw InputError listing the known ones.
PlannerType planner_from_string(const std::string& name);
const char* to_string(PlannerType type);

struct MotionPlannerOptions {
  PlannerType planner = PlannerType::Rrt;
  /// Same seed, same inputs → the same path, bit for bit (for rrt, rrtconnect, bitrrt; for
  /// rrtstar and prm only with max_iterations, since they otherwise use the whole time).
  std::uint64_t seed = 0;
  /// rad, longest tree extension (12-D Euclidean). 0: OMPL's automatic choice, 20 % of the
  /// space's extent (2.77 rad for Nextage's limits), for every planner. The paper does not give
  /// its "norm"; short extensions (e.g. 0.2 rad) make the goal-biased RRT stall for good in a
  /// local minimum: the tree node nearest to the goal is blocked towards it, and uniform samples
  /// in the 12-D joint box almost never refine the tree there (bench/motion.py).
  double range = 0.0;
  /// Probability of sampling the goal (rrt, rrtstar).
  double goal_bias = 0.3;
  /// rad, largest joint change between two states checked along a motion.
  double resolution = 0.02;
  /// Random shortcut attempts after planning (the paper: 500); 0 disables.
  int shortcut_attempts = 500;
  /// rad, the spacing shortcuts are checked at while shortcutting when it is coarser than
  /// `resolution`: the shortened path is then re-checked at `resolution` and, only if it fails
  /// there (a collision thinner than this spacing), shortcut again at `resolution`. A fine
  /// `resolution` thus costs one dense check instead of hundreds of dense shortcut checks.
  double shortcut_resolution = 0.02;
  /// Longest shortcut tried, as a fraction of the path length (OMPL's rangeRatio, 0..1].
  double shortcut_range_ratio = 0.33;
  /// Then OMPL's vertex reduction (attempts = number of states) and B-spline smoothing.
  bool reduce_vertices = false;
  bool smooth = false;
  int smooth_steps = 5;
  /// Planner iterations (termination-condition evaluations) before giving up; 0 = unlimited.
  long max_iterations = 0;
};

/// s, the budget of a motion query when the caller gives no termination.
inline constexpr double kDefaultMotionBudget = 5.0;

struct MotionPlanResult {
  /// Success, Timeout (budget or max_iterations), Cancelled, InvalidStart, InvalidGoal or
  /// Infeasible (OMPL gave up, or the path failed the dense re-check).
  Status status = Status::Timeout;
  std::string message;                         ///< why, for anything but Success
  std::vector<CollisionPair> colliding_pairs;  ///< for InvalidStart / InvalidGoal
  JointPath raw_path;                          ///< the planner's path (rad)
  JointPath path;                              ///< after simplification (rad); empty unless Success
  double raw_length = 0.0;                     ///< rad, 12-D
  double length = 0.0;                         ///< rad, 12-D
  double planning_time = 0.0;                  ///< s, to the first solution
  double simplification_time = 0.0;            ///< s
  double total_time = 0.0;                     ///< s, everything including set-up and checks
  bool simplification_cut_short = false;       ///< the termination ended simplification early
  long validity_checks = 0;                    ///< calls to the validator
};

/// Plans 12-D motions against one validator. Holds the bounds and a reference to the validator
/// (which must outlive the planner); plan() builds fresh OMPL objects per call, so it is
/// const and thread safe when the validator is.
class MotionPlanner {
 public:
  /// Bounds from the model's joint limits [right 6, left 6] (rad).
  MotionPlanner(const RobotModel& model, const StateValidator& validator);
  /// Explicit bounds (rad); throws InputError unless lower < upper and both are finite.
  MotionPlanner(const Vector12& lower, const Vector12& upper, const StateValidator& validator);

  const Vector12& lower() const { return lower_; }
  const Vector12& upper() const { return upper_; }
  const StateValidator& validator() const { return *validator_; }

  /// A path from start to goal (q12, rad) before `termination` fires (it covers planning,
  /// simplification and the final check; OMPL's own termination condition is built from it
  /// and max_iterations). Bad options (non-finite values, resolution ≤ 0, goal_bias outside
  /// [0, 1]) throw InputError; everything else is a status (Timeout / Cancelled when the
  /// termination fires before a checked path exists).
  MotionPlanResult plan(const Vector12& start, const Vector12& goal,
                        const MotionPlannerOptions& options = {},
                        const Termination& termination = Termination(kDefaultMotionBudget)) const;

  /// Shortcut / reduce / smooth an existing valid path until `termination` fires, with the
  /// options' seed, resolution and simplification settings; never longer than `path`, and
  /// `path` itself when the result cannot be checked in time.
  JointPath simplify(const JointPath& path, const MotionPlannerOptions& options,
                     const Termination& termination) const;

 private:
  Vector12 lower_, upper_;
  const StateValidator* validator_;
};

}  // namespace dualasm
