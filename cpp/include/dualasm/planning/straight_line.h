#pragma once
// Straight TCP lines for both arms at once (approach, lift, insertion): the TCP poses are
// interpolated (translation linearly, orientation by slerp), each is solved by IK seeded with the
// previous solution, joint jumps are rejected and every motion between waypoints is
// collision-checked at a joint resolution.
#include <array>
#include <string>
#include <vector>

#include "dualasm/core/status.h"
#include "dualasm/core/termination.h"
#include "dualasm/core/types.h"
#include "dualasm/kinematics/ik_solver.h"
#include "dualasm/planning/joint_path.h"
#include "dualasm/planning/state_validator.h"

namespace dualasm {

struct StraightLineOptions {
  double step = 0.005;           ///< m, TCP travel between IK waypoints
  double rotation_step = 0.05;   ///< rad, TCP rotation between IK waypoints
  double max_joint_step = 0.15;  ///< rad, a larger change of any joint between waypoints is a jump
  double resolution = 0.02;      ///< rad, collision-check resolution between waypoints
  double line_tolerance = 1e-3;  ///< m, largest TCP distance from the line at checked states
  IkOptions ik;  ///< per waypoint (its max_attempts; the line's termination stops it early)
};

struct StraightLineResult {
  /// Success, InvalidStart, Infeasible, or Timeout / Cancelled when the termination fired.
  Status status = Status::Infeasible;
  std::string message;
  std::vector<CollisionPair> colliding_pairs;  ///< at the first invalid state, if any
  JointPath path;               ///< IK waypoints q12 (rad), from q_start to the last pose
  double max_line_error = 0.0;  ///< m, largest TCP deviation from the line at checked states
  /// What stopped an Infeasible line, for callers that count reasons (the message says the
  /// same in words): Ik (no IK solution), JointJump, Collision, OffLine (the TCP left the
  /// line); None otherwise.
  enum class Failure { None, Ik, JointJump, Collision, OffLine } failure = Failure::None;
  int failed_arm = -1;  ///< arm_index of the arm whose IK or jump failed, −1 otherwise
  double time = 0.0;    ///< s
  long validity_checks = 0;
};

/// Moves the TCP of each arm from its pose at q_start to T_world_tcp_goal[arm_index(arm)] along
/// the straight line between them (world frame; an arm whose goal equals its start pose holds
/// still). `ik` = {right solver, left solver}, both on the same model. Failures (IK, jump,
/// collision, leaving the line) return Infeasible with a message naming the arm and the
/// fraction of the line where it happened; a start in collision returns InvalidStart. The line
/// (its IK included) stops with Timeout / Cancelled once `termination` fires.
StraightLineResult plan_straight_line(const std::array<const IkSolver*, 2>& ik,
                                      const StateValidator& validator, const Vector12& q_start,
                                      const std::array<Eigen::Isometry3d, 2>& T_world_tcp_goal,
                                      const StraightLineOptions& options = {},
                                      const Termination& termination = Termination());

/// The same with a displacement (m, world frame) of each TCP at fixed orientation.
StraightLineResult plan_straight_line(const std::array<const IkSolver*, 2>& ik,
                                      const StateValidator& validator, const Vector12& q_start,
                                      const std::array<Eigen::Vector3d, 2>& displacement,
                                      const StraightLineOptions& options = {},
                                      const Termination& termination = Termination());

}  // namespace dualasm
