#pragma once
// Handover-pose search (issue 16, item 1): a part held by one arm (the giving arm) is passed to
// the other (the receiving arm) in the air. Like the assembly-pose search, candidates are part
// poses T_world_part at a point in front of the chest (icosphere orientations × spins); both
// hands hold the one part, so a handover is an assembly of the part with itself at T_A_B = I.
//
// For each candidate and each (giving grasp, receiving grasp) pair, in the order of the checks:
//   orientation-free (once per search, in the part's frame; both hands move rigidly with it):
//     hands vs hands at the handover, both at their grasp widths ("hand_vs_hand"); the
//     receiving hand at its pre-grasp (backed off along its TCP −z, jaw open) vs the part
//     ("pregrasp_part", per receiving grasp) and vs the giving hand ("pregrasp_hands");
//   per candidate: the symmetry prefilter on the two TCPs; per (candidate, grasp) of each arm:
//     the hand vs the table (receiving: at grasp and pre-grasp), the workspace test, IK
//     (giving: at the handover from home; receiving: pre-grasp from home, grasp from there);
//   per (candidate, pair): the whole robot at the handover (both hands on the part, each hand's
//     contact with the part is its grasp's own business), at the receiving pre-grasp (the
//     giving arm holding the part, the receiving hand open and clear of it); per (candidate,
//     grasp) before those: the receiving arm's straight approach from pre-grasp to grasp and
//     the giving arm's straight retreat once it lets go, each in one IK branch.
// Each hand's own contact with the part at its grasp is not re-checked: the grasp planner made
// the grasp, with the pads touching the part by design.
//
// The search is immutable after construction and reentrant; one search runs on the calling
// thread, deterministic for its seed (a termination that fires aside).
#include <Eigen/Geometry>
#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "dualasm/assembly/assembly_problem.h"
#include "dualasm/assembly/assembly_search.h"
#include "dualasm/assembly/scene_assembly_collision.h"
#include "dualasm/collision/collision_scene.h"
#include "dualasm/core/status.h"
#include "dualasm/core/termination.h"
#include "dualasm/kinematics/ik_solver.h"

namespace dualasm {

/// Input of HandoverSearch::search. Grasp ids are indices into giving_grasps /
/// receiving_grasps; giving_ids / receiving_ids say which of them to try, in order (an empty
/// list gives an infeasible result, not an error).
struct HandoverProblem {
  std::vector<PartGrasp> giving_grasps;
  std::vector<PartGrasp> receiving_grasps;
  std::vector<int> giving_ids;
  std::vector<int> receiving_ids;
  Arm giving_arm = Arm::Right;  ///< the other arm receives
  /// Candidate part poses T_world_part at the handover, in the order they are tried.
  std::vector<Eigen::Isometry3d> candidates;
  /// Receiving pre-grasp: its grasp TCP backed off by this along its own −z (m), jaw open.
  double approach_distance = 0.06;
  double open_width = 0.085;  ///< m, receiving jaw width at pre-grasp
  /// Symmetry prefilter: y(right TCP) ≤ y(left TCP) + symmetry_margin (m, world y left).
  double symmetry_margin = 0.05;
  /// Home [right 6, left 6] (rad): the IK seeds.
  Vector12 q_home = Vector12::Zero();

  /// Throws InputError naming the field on a bad id, width, distance or pose.
  void validate() const;
};

struct HandoverOptions {
  std::uint64_t seed = 0;  ///< IK restarts: every target gets a seed derived from it
  /// Stop at the first max_solutions solutions in search order (candidates in order, within
  /// one the giving ids, then the receiving ids in order) and return them best first; 0 = all.
  int max_solutions = 0;
  IkOptions ik = [] {
    IkOptions o;
    o.max_attempts = 7;  // as the assembly search (SearchOptions::ik)
    return o;
  }();
  bool symmetry_filter = true;
  bool workspace_test = true;  ///< reach sphere and wrist bound before IK (exact bounds)
  /// The receiving arm's approach pre-grasp → grasp as one IK branch (the motion's line
  /// settings: 5 mm samples, no joint changing more than 0.15 rad between; kinematics only).
  bool approach_line = true;
  /// m: the giving arm's retreat after it lets go, back along its TCP −z, as one IK branch
  /// (checked as approach_line; 0 = not checked). The cycle's retreat distance by default.
  double retreat_distance = 0.05;
  bool reasons = true;  ///< record why each stage rejects
  /// m: the receiving pre-grasp is also checked at the giving hand's grasp (always) and the
  /// handover with the giving hand opened by this much past its width (it lets go; 0 = no).
  double release_opening = 0.0;
  ScoreWeights weights;  ///< grasp, joint margin, manipulability, separation
};

/// One feasible handover.
struct HandoverSolution {
  int candidate = -1;  ///< index into HandoverProblem::candidates
  Eigen::Isometry3d T_world_part = Eigen::Isometry3d::Identity();
  int giving_grasp = -1;     ///< index into giving_grasps
  int receiving_grasp = -1;  ///< index into receiving_grasps
  /// q12 (rad) with both hands on the part: the giving arm at T_world_part·T_part_tcp of its
  /// grasp, the receiving arm at that of its grasp.
  Vector12 q_handover = Vector12::Zero();
  /// q12 (rad): the giving arm as at the handover, the receiving arm at its pre-grasp.
  Vector12 q_pregrasp = Vector12::Zero();
  double score = 0.0;
  std::array<double, 4> score_terms = {0, 0, 0, 0};  ///< as ScoreWeights' terms
};

struct HandoverResult {
  /// Success (≥ 1 solution, every candidate it promised examined), Infeasible (none, see the
  /// funnel), Timeout / Cancelled (the termination fired; the solutions so far).
  Status status = Status::Infeasible;
  std::vector<HandoverSolution> solutions;  ///< best score first
  /// Stages in the order applied; arm "right" / "left" for per-grasp stages, "both" else.
  std::vector<FunnelStage> funnel;
  int candidates_examined = 0;
  double wall_time = 0.0;                                   ///< s
  double time_ik = 0.0, time_hand = 0.0, time_state = 0.0;  ///< s
  std::int64_t ik_calls = 0;
};

/// The collision questions of a handover, answered with CollisionScene (FCL). One hand-only
/// scene (the table, the part at the origin) and two robot scenes in which each hand holds its
/// own copy of the part ("part_right", "part_left", parked far away when not held): at the
/// handover each copy is allowed to touch the other copy and the other hand (a hand's contact
/// with the part is its grasp's own check); at the receiving pre-grasp nothing is allowed.
class HandoverCollision {
 public:
  /// `part`: mesh in its own frame (m). No table when `table` is empty. `allowed`: body pairs
  /// never reported in the robot scenes. Throws MeshError / InputError.
  HandoverCollision(std::shared_ptr<const RobotModel> robot, std::shared_ptr<const HandModel> hand,
                    const TriangleMesh& part, const std::optional<TableBox>& table,
                    const std::vector<std::pair<std::string, std::string>>& allowed = {});

  /// The hand of `arm` at T_part_tcp (jaw `width`, m) vs the part (in the part's frame).
  HandHit hand_vs_part(Arm arm, const Eigen::Isometry3d& T_part_tcp, double width) const;
  /// The hand of `arm` at T_world_tcp vs the table (none: no hit).
  HandHit hand_vs_table(Arm arm, const Eigen::Isometry3d& T_world_tcp, double width) const;
  /// The right hand at T_right vs the left at T_left (any common frame), widths in m.
  HandHit hands_hit(const Eigen::Isometry3d& T_right, double width_right,
                    const Eigen::Isometry3d& T_left, double width_left) const;
  /// The whole robot at q12 with both hands on the part: each arm's T_tcp_part and width.
  bool handover_valid(const Vector12& q12, const std::array<Eigen::Isometry3d, 2>& T_tcp_part,
                      const std::array<double, 2>& width) const;
  /// The whole robot at q12, `holder` holding the part at T_tcp_part (jaw `width`), the other
  /// hand empty at `other_width`.
  bool held_valid(const Vector12& q12, Arm holder, const Eigen::Isometry3d& T_tcp_part,
                  double width, double other_width) const;
  /// Labels of the hand pieces as the funnel names them ("fingers", "palm", ...).
  const std::vector<std::string>& piece_labels() const { return labels_; }
  /// The scenes, for tests: the hand-only one and the robot scene at the handover / pre-grasp.
  const CollisionScene& hand_scene() const { return hands_; }
  const CollisionScene& robot_scene(bool handover) const { return handover ? both_ : one_; }

 private:
  CollisionScene hands_, both_, one_;
  bool has_table_ = false;
  double table_top_ = 0.0, hand_radius_ = 0.0;
  std::vector<std::string> labels_;
};

class HandoverSearch {
 public:
  /// Keeps references: `model`, both IK solvers and `collision` must outlive the search.
  HandoverSearch(const RobotModel& model, const IkSolver& ik_right, const IkSolver& ik_left,
                 const HandoverCollision& collision);

  /// Run one search until done or until `termination` fires. Validates `problem` (InputError).
  HandoverResult search(const HandoverProblem& problem, const HandoverOptions& options = {},
                        const Termination& termination = Termination()) const;

  const HandoverCollision& collision() const { return *collision_; }

 private:
  const RobotModel* model_;
  std::array<const IkSolver*, 2> ik_;
  const HandoverCollision* collision_;
  std::array<WristBound, 2> wrist_;
};

/// The IK seed of one handover target: a pure function of the search seed, the arm
/// (arm_index), the grasp id, the candidate and the pose (0 handover, 1 pre-grasp).
std::uint64_t handover_ik_seed(std::uint64_t seed, int arm, int grasp, int candidate, int pose);

}  // namespace dualasm
