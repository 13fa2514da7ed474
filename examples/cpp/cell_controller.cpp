// A cell controller's view of dualasm, without Python: load the bundled Nextage (URDF + SRDF)
// and 2F-85 (hand.json), build the collision scene (table, hands), solve IK for two key TCP
// poses (both hands above the parts' table positions, pointing down), plan a collision-free
// 12-D motion from the initial pose (the SRDF's group state "initial") to them and time it
// (TOPP-RA within the URDF velocity limits), then build its controller export (ROS
// JointTrajectory per arm and both, dualasm/io/controller_export.h). Prints what it did; exits
// non-zero if anything fails.
#include <dualasm/collision/collision_scene.h>
#include <dualasm/collision/hand_model.h>
#include <dualasm/io/controller_export.h>
#include <dualasm/io/hand_json.h>
#include <dualasm/io/srdf.h>
#include <dualasm/kinematics/ik_solver.h>
#include <dualasm/kinematics/robot_model.h>
#include <dualasm/planning/motion_planner.h>
#include <dualasm/planning/scene_validator.h>
#include <dualasm/planning/time_parameterization.h>

#include <cmath>
#include <cstdio>
#include <memory>
#include <string>

using namespace dualasm;

namespace {

const std::string kData = DUALASM_DATA_DIR;

// TCP +z (approach) along world -z, the jaw closing along world y turned by `yaw` about z.
// (yaw 0 puts JOINT5 beyond its limit for Nextage; pi/2 closes the jaw along world x.)
Eigen::Isometry3d pointing_down(double x, double y, double z, double yaw) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix() *
               Eigen::Vector3d(1, -1, -1).asDiagonal();
  T.translation() << x, y, z;
  return T;
}

}  // namespace

int main() {
  const std::string urdf = kData + "/urdf/nextage_open_2f85.urdf";
  auto robot = std::make_shared<const RobotModel>(RobotModel::from_urdf_file(urdf));
  // The hand as its hand.json describes it, and the robot's semantic description: link pairs
  // that never need checking and the named initial pose.
  const HandDescription hand = read_hand_json(kData + "/meshes/robotiq_2f85/hand.json");
  const Srdf srdf = read_srdf_file(kData + "/urdf/nextage_open_2f85.srdf", *robot);
  CollisionScene scene(robot, std::make_shared<const HandModel>(hand));
  for (const DisabledCollision& pair : srdf.disabled_collisions)
    scene.allow(pair.link1, pair.link2);
  scene.set_table(-0.19, {0.8, 1.4}, {0.55, 0.0});

  // Key poses: 8 cm above where the sample parts lie, hands pointing down.
  const Vector12 q_home = initial_pose(*robot, &srdf);
  Vector12 q_goal;
  for (Arm arm : {Arm::Right, Arm::Left}) {
    const IkSolver ik(*robot, arm);
    auto ws = ik.make_workspace();
    const double y = arm == Arm::Right ? -0.18 : 0.18;
    const Vector6 seed = q_home.segment<6>(arm_offset(arm));
    const IkResult r = ik.solve(pointing_down(0.40, y, -0.07, M_PI / 2), &seed, IkOptions{}, *ws);
    if (!r.ok) {
      std::fprintf(stderr, "no IK for the %s key pose\n", to_string(arm));
      return 1;
    }
    q_goal.segment<6>(arm_offset(arm)) = r.q;
    std::printf("IK %-5s: %d attempt(s), error %.1e m\n", to_string(arm), r.attempts,
                r.position_error);
  }

  const SceneValidator validator(scene);
  if (!validator.is_valid(q_home) || !validator.is_valid(q_goal)) {
    std::fprintf(stderr, "home or goal is in collision\n");
    return 1;
  }
  const MotionPlanner planner(*robot, validator);
  MotionPlannerOptions options;
  options.planner = PlannerType::RrtConnect;
  options.resolution = 0.005;
  options.seed = 1;
  const MotionPlanResult plan = planner.plan(q_home, q_goal, options);
  std::printf("12-D plan: %s, %zu waypoints, %.2f -> %.2f rad after shortcutting, %.1f ms\n",
              to_string(plan.status), plan.path.size(), plan.raw_length, plan.length,
              1e3 * plan.total_time);
  if (plan.status != Status::Success) return 1;

  // Time the path for the controller: samples every 10 ms within the URDF velocity limits and
  // 2 rad/s² (the spline through the waypoints is re-checked against the scene here).
  Eigen::MatrixXd waypoints(static_cast<Eigen::Index>(plan.path.size()), kDualDof);
  for (std::size_t i = 0; i < plan.path.size(); ++i) waypoints.row(i) = plan.path[i].transpose();
  TimeParameterizationOptions timing;
  timing.velocity_limits.resize(kDualDof);
  timing.velocity_limits << robot->velocity_limits(Arm::Right), robot->velocity_limits(Arm::Left);
  timing.acceleration_limits = Eigen::VectorXd::Constant(kDualDof, 2.0);
  const TimedPath trajectory = time_optimal_trajectory(waypoints, timing);
  long invalid = 0;
  for (Eigen::Index k = 0; k < trajectory.q.rows(); ++k)
    invalid += !validator.is_valid(trajectory.q.row(k).transpose());
  std::printf("timing: %s, %.2f s, %td samples every %.0f ms, %ld in collision\n",
              to_string(trajectory.status), trajectory.duration(), trajectory.t.size(),
              1e3 * timing.dt * trajectory.slowdown, invalid);
  if (trajectory.status != Status::Success || invalid != 0) return 1;

  // What a ROS controller takes: JointTrajectory per arm and for both, grippers held open.
  std::vector<std::string> names = robot->joint_names(Arm::Right);
  for (const auto& n : robot->joint_names(Arm::Left)) names.push_back(n);
  const Eigen::MatrixXd widths = Eigen::MatrixXd::Constant(trajectory.t.size(), 2, 0.085);
  const ControllerExport out =
      build_controller_export(trajectory.t, trajectory.q, {}, widths, names);
  std::printf(
      "export: right_arm %zu, left_arm %zu, both_arms %zu points; %zu + %zu gripper events\n",
      out.right_arm.points.size(), out.left_arm.points.size(), out.both_arms.points.size(),
      out.grippers[0].size(), out.grippers[1].size());
  return 0;
}
