#pragma once
// The whole motion of an assembly-search solution, segment by segment: home → pre-grasp (12-D
// plan, grippers open) → grasp (straight TCP lines along the approach axes) → close (parts
// attached) → lift (lines) → pre-assembly (12-D plan, both parts held) → assembly (lines along
// the assembly direction) → optionally release and retreat, or the cycle (AssemblyCycle): the
// inserting hand lets go and backs off, the other hand puts the assembled product down on the
// table and backs off, both arms go home. Each segment is timed from rest to rest
// (time_parameterize, its spline checked against the segment's validator) and the timings are
// joined into one trajectory. Stops at the first failed segment.
#include <array>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "dualasm/core/status.h"
#include "dualasm/core/termination.h"
#include "dualasm/core/types.h"
#include "dualasm/kinematics/ik_solver.h"
#include "dualasm/planning/joint_path.h"
#include "dualasm/planning/motion_planner.h"
#include "dualasm/planning/straight_line.h"
#include "dualasm/planning/time_parameterization.h"

namespace dualasm {

/// The segments of an assembly motion, in order (Python's dualasm.plan.SegmentName).
/// ReleaseInsert .. ToHome are the cycle's (AssemblyCycle).
enum class SegmentName {
  ToPregrasp,
  Approach,
  Close,
  Lift,
  Transfer,
  Insert,
  Release,
  Retreat,
  ReleaseInsert,  ///< the inserting hand opens to its pre-grasp width
  RetreatInsert,  ///< it backs off along its TCP -z (line); the other hand holds the product
  ToPreplace,     ///< 12-D plan: placing hand above the place pose, the other arm home
  PlaceDown,      ///< line straight down until the product rests on the table
  PlaceRelease,   ///< the placing hand opens
  PlaceRetreat,   ///< it backs off along its TCP -z (line)
  ToHome          ///< 12-D plan: both arms home
};
/// "to_pregrasp", "approach", "close", "lift", "transfer", "insert", "release", "retreat",
/// "release_insert", "retreat_insert", "to_preplace", "place_down", "place_release",
/// "place_retreat", "to_home".
const char* to_string(SegmentName name);
/// The inverse of to_string; anything else throws InputError listing the names.
SegmentName segment_name_from_string(const std::string& name);

/// How a segment moves: a 12-D plan, straight TCP lines, or the jaws only (arms at rest).
enum class SegmentKind { Plan, Line, Gripper };
/// "plan", "line", "gripper".
const char* to_string(SegmentKind kind);

/// The key configurations q12 (rad) of a search solution and what the hands take.
struct AssemblyKeyframes {
  Vector12 q_home = Vector12::Zero();
  Vector12 q_pregrasp = Vector12::Zero();     ///< hands above the parts
  Vector12 q_grasp = Vector12::Zero();        ///< reached by lines from q_pregrasp
  std::optional<Vector12> q_lift;             ///< none: straight up by lift_height
  Vector12 q_preassembly = Vector12::Zero();  ///< parts apart on the assembly axis
  Vector12 q_assembly = Vector12::Zero();     ///< reached by lines from q_preassembly
  /// (right, left) names of the parts taken; "" = that hand takes nothing.
  std::array<std::string, 2> parts;
  Eigen::Vector2d gripper_open{0.085, 0.085};  ///< m, (right, left) jaw widths
  Eigen::Vector2d gripper_closed{0.02, 0.02};  ///< m
};

/// A pose the product may be put down at, and the validator once it rests there.
struct PlaceCandidate {
  /// The product (the placing hand's part, with the other part assembled in it) resting on the
  /// table, world frame (m).
  Eigen::Isometry3d T_world_product = Eigen::Isometry3d::Identity();
  /// Validity once the product rests there, both hands open (place_retreat, to_home). Not
  /// owned: it must outlive the call.
  const StateValidator* placed = nullptr;
};

/// What follows the insertion in a full cycle (all off: the motion ends at insert).
struct AssemblyCycle {
  bool release = false;  ///< the inserting hand opens and backs off (needed by place and home)
  bool place = false;    ///< the other hand puts the product down (false: it ends holding it)
  bool home = false;     ///< both arms go home at the end
  Arm insert_arm = Arm::Left;  ///< the hand holding the part that moved along the direction
  /// m, how far the inserting hand opens at release_insert (none: its gripper_open; less
  /// when the open fingers would hit the other hand); fully open at place_release.
  std::optional<double> release_width;
  /// The product in the placing hand's TCP frame (the placing hand's part frame, m).
  Eigen::Isometry3d T_tcp_product = Eigen::Isometry3d::Identity();
  /// Tried in order (most wanted first); the first whose whole place motion plans is used.
  std::vector<PlaceCandidate> place_candidates;
  double preplace_height = 0.05;  ///< m, the placing TCP starts this far above its place pose
};

struct AssemblyMotionProblem {
  /// {right, left} IK solvers on one model (its limits bound the plans and timings).
  std::array<const IkSolver*, 2> ik{};
  AssemblyKeyframes keyframes;
  /// The validator of every moving segment: to_pregrasp, approach, lift, transfer, insert and,
  /// with release, retreat (e.g. SceneValidators with the parts attached from lift on and the
  /// intended contacts allowed); with the cycle: retreat_insert, and with place to_preplace
  /// and place_down (the product held by the placing hand, touching the table allowed while
  /// placing), without place but with home to_home (product held). Not owned: they must
  /// outlive the call.
  std::map<SegmentName, const StateValidator*> validators;
  AssemblyCycle cycle;
};

struct AssemblyMotionOptions {
  /// The 12-D segments' planner; the k-th 12-D segment uses seed + k. Its resolution is
  /// replaced by `resolution`.
  MotionPlannerOptions planner;
  /// The straight lines' settings (step, ...); their resolution is replaced by `resolution`.
  StraightLineOptions line;
  double segment_time_budget = kDefaultMotionBudget;  ///< s per 12-D segment (a child budget)
  double resolution = 0.02;  ///< rad, collision checks of every segment and timed spline
  /// m the 12-D segments keep the hands and held parts off the parts they do not hold, where
  /// start and goal allow (ClearanceValidator; a segment that fails so is planned without).
  /// 0 = none.
  double clearance = 0.0;
  double velocity_scale = 1.0;  ///< times the URDF velocity limits, (0, 1]
  Vector12 acceleration_limits = Vector12::Constant(2.0);  ///< rad/s², > 0
  double dt = 0.01;                                        ///< s, sampling period
  double gripper_time = 0.5;                               ///< s, to close or open the jaws
  double lift_height = 0.05;  ///< m, straight up from the grasp when there is no q_lift
  bool release = false;       ///< open both grippers and retreat at the end (not with the cycle)
  double retreat_distance = 0.05;  ///< m, back along each TCP's -z after release
  /// Threads planning 12-D segments at once: a 12-D segment ends at its goal whatever its
  /// path, so the segments after it are built while it plans. The result is the same for any
  /// number (each segment has its own seed; they are collected in order, and what follows a
  /// failed one is dropped as if never planned). The validators must be thread safe.
  int workers = 1;
};

/// One segment: its waypoints and timing (t from 0) with the jaw widths per sample.
struct MotionSegment {
  SegmentName name = SegmentName::ToPregrasp;
  SegmentKind kind = SegmentKind::Plan;
  Status status = Status::Infeasible;
  std::string message;                              ///< why, for anything but Success
  std::vector<CollisionPair> colliding_pairs;       ///< at the failing state, if named
  JointPath path;                                   ///< waypoints q12 (rad)
  TimedPath timing;                                 ///< empty (no samples) unless Success
  Eigen::Vector2d width = Eigen::Vector2d::Zero();  ///< m, jaws during it (Gripper: at its end)
  Eigen::MatrixXd gripper;                          ///< (M, 2) m per timing sample
  std::array<std::string, 2> held;                  ///< (right, left) parts held; "" = none
  double raw_length = 0.0;                          ///< rad
  double length = 0.0;                              ///< rad
  double planning_time = 0.0;                       ///< s
};

/// A segment's samples [first, last] in the joined trajectory (consecutive ones share one).
struct SegmentSpan {
  SegmentName name;
  Eigen::Index first = 0, last = 0;
};

struct AssemblyMotionResult {
  /// Success when every segment is, else the first failed segment's (Timeout / Cancelled
  /// when the termination fired).
  Status status = Status::Infeasible;
  std::optional<SegmentName> failed_segment;
  std::vector<MotionSegment> segments;
  /// The timed segments joined: t (M,) s, q / qd / qdd (M, 12), gripper (M, 2) m, attached
  /// (M, 2) whether the right / left hand holds its part at each sample.
  TimedPath trajectory;
  Eigen::MatrixXd gripper;
  Eigen::Matrix<bool, Eigen::Dynamic, 2> attached;
  std::vector<SegmentSpan> spans;
  /// With the cycle's place: the index of the place candidate used (none when none planned)
  /// and the product's pose at the end of place_down (world, from FK; m).
  std::optional<std::size_t> place_index;
  Eigen::Isometry3d T_world_product_placed = Eigen::Isometry3d::Identity();
  double planning_time = 0.0;  ///< s, the whole call
};

/// Plans and times the assembly motion of `problem` until `termination` fires (each 12-D
/// segment also within segment_time_budget). Bad input (missing validators or IK solvers,
/// non-finite keyframes or options) throws InputError; everything else is a status.
AssemblyMotionResult plan_assembly_motion(const AssemblyMotionProblem& problem,
                                          const AssemblyMotionOptions& options = {},
                                          const Termination& termination = Termination());

}  // namespace dualasm
