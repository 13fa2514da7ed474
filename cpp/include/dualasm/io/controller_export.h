#pragma once
// A plan's trajectory for a robot controller: ROS trajectory_msgs/JointTrajectory per arm
// controller and for both arms, and the gripper commands as timed events. Built from the arrays a
// plan holds, so a C++ cell controller needs no Python; `dualasm export --format ros` writes the
// same structure through write_ros_export.
//
// Velocities are central differences within each segment and 0 at its ends (every segment starts
// and stops at rest). A gripper event is sent at t = 0 and whenever a jaw starts moving, to the
// width it reaches. Times are the plan's, from its first sample.
#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

namespace dualasm {

/// N: the effort a gripper command asks for (the 2F-85's rated grip force is 20..235 N).
inline constexpr double kGripperEffort = 100.0;
/// m: a jaw width change above this between two samples means the jaw moves.
inline constexpr double kJawMotionTol = 1e-9;

/// One trajectory_msgs/JointTrajectoryPoint (accelerations and effort left empty).
struct JointTrajectoryPoint {
  std::vector<double> positions;   ///< rad, in joint_names order
  std::vector<double> velocities;  ///< rad/s
  double time_from_start = 0.0;    ///< s
};

/// One trajectory_msgs/JointTrajectory (header stamp zero: "start now").
struct JointTrajectory {
  std::vector<std::string> joint_names;
  std::vector<JointTrajectoryPoint> points;
};

/// A control_msgs/GripperCommand at a time.
struct GripperEvent {
  double time_from_start = 0.0;        ///< s
  double position = 0.0;               ///< m, the jaw width to reach
  double max_effort = kGripperEffort;  ///< N
};

/// Everything a controller needs from a plan.
struct ControllerExport {
  JointTrajectory right_arm;                          ///< the six RARM joints
  JointTrajectory left_arm;                           ///< the six LARM joints
  JointTrajectory both_arms;                          ///< all twelve, [right 6, left 6]
  std::array<std::vector<GripperEvent>, 2> grippers;  ///< [right, left], in time order
};

/// A builtin_interfaces/Duration: whole seconds and nanoseconds in [0, 1e9).
struct RosDuration {
  std::int64_t sec = 0;
  std::int64_t nanosec = 0;
};

/// Builds the export from a plan's arrays: `times` (T,) s, non-decreasing, T ≥ 1; `q` (T, 12) rad
/// [right 6, left 6]; `segments` index spans [start, end] with 0 ≤ start ≤ end < T (empty: one
/// span over the whole trajectory); `gripper_widths` (T, 2) m [right, left]; `joint_names` the 12
/// names in q's order. Throws InputError naming the argument on a wrong size, a non-finite value,
/// decreasing times, a span out of range or an empty name.
ControllerExport build_controller_export(const Eigen::VectorXd& times, const Eigen::MatrixXd& q,
                                         const std::vector<std::pair<int, int>>& segments,
                                         const Eigen::MatrixXd& gripper_widths,
                                         const std::vector<std::string>& joint_names);

/// seconds rounded to the nearest nanosecond (ties to even). InputError if not finite.
RosDuration ros_duration(double seconds);

/// The shortest decimal that reads back as x bit for bit and that YAML reads as a float
/// (Python's repr, with ".0" in a one-digit mantissa: "1.0e-05"). InputError if not finite.
std::string yaml_double(double x);

/// The export's files, in order: right_arm.yaml, left_arm.yaml, both_arms.yaml (JointTrajectory
/// YAML for `ros2 topic pub` or a FollowJointTrajectory goal) and grippers.yaml (per arm,
/// time_from_start + GripperCommand). Name → text.
std::vector<std::pair<std::string, std::string>> ros_export_files(const ControllerExport& e);

/// Writes ros_export_files into `folder` (created with its parents): into a temporary folder
/// inside it first, then each file renamed into place, so a crash leaves no half-written file.
/// Throws InputError if `folder` exists and is not a folder. Returns name → path.
std::vector<std::pair<std::string, std::filesystem::path>> write_ros_export(
    const ControllerExport& e, const std::filesystem::path& folder);

}  // namespace dualasm
