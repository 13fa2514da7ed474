#include "dualasm/planning/straight_line.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <memory>
#include <sstream>

#include "dualasm/core/errors.h"

namespace dualasm {
namespace {

using Clock = std::chrono::steady_clock;

std::string pairs_text(const std::vector<CollisionPair>& pairs) {
  std::string s;
  for (const auto& p : pairs) s += (s.empty() ? "" : ", ") + p.first + " – " + p.second;
  return s;
}

/// Distance (m) of point p from the segment a–b.
double distance_to_segment(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                           const Eigen::Vector3d& b) {
  const Eigen::Vector3d d = b - a;
  const double len2 = d.squaredNorm();
  const double t = len2 > 0 ? std::clamp((p - a).dot(d) / len2, 0.0, 1.0) : 0.0;
  return (a + t * d - p).norm();
}

void check_options(const StraightLineOptions& o) {
  const auto positive = [](double v, const char* name, const char* unit) {
    if (!(v > 0) || !std::isfinite(v))
      throw InputError(std::string(name) + " must be a finite number > 0 " + unit + ", got " +
                       std::to_string(v));
  };
  positive(o.step, "step", "m");
  positive(o.rotation_step, "rotation_step", "rad");
  positive(o.max_joint_step, "max_joint_step", "rad");
  check_resolution(o.resolution, "resolution");
  positive(o.line_tolerance, "line_tolerance", "m");
}

}  // namespace

StraightLineResult plan_straight_line(const std::array<const IkSolver*, 2>& ik,
                                      const StateValidator& validator, const Vector12& q_start,
                                      const std::array<Eigen::Isometry3d, 2>& T_goal,
                                      const StraightLineOptions& o,
                                      const Termination& termination) {
  const auto t0 = Clock::now();
  check_options(o);
  require_finite(q_start, "q_start");
  if (!ik[0] || !ik[1] || ik[0]->arm() != Arm::Right || ik[1]->arm() != Arm::Left)
    throw InputError("plan_straight_line needs {right IK solver, left IK solver}");
  const RobotModel& model = ik[0]->model();

  StraightLineResult r;
  const auto finish = [&](Status status, std::string message) {
    r.status = status;
    r.message = std::move(message);
    r.time = std::chrono::duration<double>(Clock::now() - t0).count();
    return r;
  };

  std::array<Eigen::Isometry3d, 2> T_start;
  std::array<Eigen::Quaterniond, 2> rot_start, rot_goal;
  int steps = 1;
  for (Arm arm : {Arm::Right, Arm::Left}) {
    const int a = arm_index(arm);
    T_start[a] = model.fk(arm, q_start.segment<kArmDof>(arm_offset(arm)));
    rot_start[a] = Eigen::Quaterniond(T_start[a].linear());
    rot_goal[a] = Eigen::Quaterniond(T_goal[a].linear());
    const double travel = (T_goal[a].translation() - T_start[a].translation()).norm();
    const double turn = rot_start[a].angularDistance(rot_goal[a]);
    steps = std::max({steps, static_cast<int>(std::ceil(travel / o.step)),
                      static_cast<int>(std::ceil(turn / o.rotation_step))});
  }

  ++r.validity_checks;
  if (!validator.is_valid(q_start)) {
    r.colliding_pairs = validator.describe_collision(q_start);
    return finish(Status::InvalidStart,
                  "straight line starts in collision" +
                      (r.colliding_pairs.empty() ? "" : ": " + pairs_text(r.colliding_pairs)));
  }

  std::array<std::unique_ptr<IkWorkspace>, 2> ws = {ik[0]->make_workspace(),
                                                    ik[1]->make_workspace()};
  r.path.push_back(q_start);
  Vector12 q_prev = q_start;
  const auto stopped = [&](double s) {
    const Status why = termination.reason();
    std::ostringstream m;
    m << (why == Status::Cancelled ? "cancelled" : "out of time") << " at " << 100.0 * s
      << " % of the straight line";
    return finish(why, m.str());
  };
  for (int k = 1; k <= steps; ++k) {
    if (termination.should_stop()) return stopped(static_cast<double>(k - 1) / steps);
    const double s = static_cast<double>(k) / steps;
    Vector12 q = q_prev;
    for (Arm arm : {Arm::Right, Arm::Left}) {
      const int a = arm_index(arm);
      const int off = arm_offset(arm);
      if (T_goal[a].isApprox(T_start[a], 1e-12)) continue;  // this arm holds still
      Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
      T.translation() = (1 - s) * T_start[a].translation() + s * T_goal[a].translation();
      T.linear() = rot_start[a].slerp(s, rot_goal[a]).toRotationMatrix();
      const Vector6 seed = q_prev.segment<kArmDof>(off);
      // The waypoint's IK: its attempt budget, stopped early by the line's termination.
      IkResult sol = ik[a]->solve_from(T, seed, o.ik, *ws[a]);
      if (!sol.ok) sol = ik[a]->solve(T, &seed, o.ik, *ws[a], termination);
      if (!sol.ok && termination.should_stop()) return stopped(s);
      std::ostringstream where;
      where << to_string(arm) << " arm at " << 100.0 * s << " % of the line";
      if (!sol.ok) {
        r.failure = StraightLineResult::Failure::Ik;
        r.failed_arm = a;
        return finish(Status::Infeasible, "no IK solution for the " + where.str() + " (" +
                                              std::to_string(sol.position_error) + " m off)");
      }
      const Vector6 jump = (sol.q - seed).cwiseAbs();
      Eigen::Index j;
      if (jump.maxCoeff(&j) > o.max_joint_step) {
        std::ostringstream m;
        r.failure = StraightLineResult::Failure::JointJump;
        r.failed_arm = a;
        m << "joint jump of " << jump[j] << " rad at " << model.joint_names(arm)[j] << " on the "
          << where.str() << " (max_joint_step " << o.max_joint_step << " rad)";
        return finish(Status::Infeasible, m.str());
      }
      q.segment<kArmDof>(off) = sol.q;
    }
    // The joint-space motion between waypoints: collisions, and how far the TCPs leave the line.
    const int n = segment_steps(q_prev, q, o.resolution);
    for (int i = 1; i <= n; ++i) {
      const double t = static_cast<double>(i) / n;
      const Vector12 qi = i == n ? q : Vector12(q_prev + t * (q - q_prev));
      for (Arm arm : {Arm::Right, Arm::Left}) {
        const int a = arm_index(arm);
        const Eigen::Vector3d p = model.fk(arm, qi.segment<kArmDof>(arm_offset(arm))).translation();
        r.max_line_error =
            std::max(r.max_line_error,
                     distance_to_segment(p, T_start[a].translation(), T_goal[a].translation()));
      }
      ++r.validity_checks;
      if (!validator.is_valid(qi)) {
        r.colliding_pairs = validator.describe_collision(qi);
        r.failure = StraightLineResult::Failure::Collision;
        std::ostringstream m;
        m << "collision at " << 100.0 * (k - 1 + t) / steps << " % of the straight line"
          << (r.colliding_pairs.empty() ? "" : ": " + pairs_text(r.colliding_pairs));
        return finish(Status::Infeasible, m.str());
      }
    }
    if (r.max_line_error > o.line_tolerance) {
      r.failure = StraightLineResult::Failure::OffLine;
      std::ostringstream m;
      m << "the TCP leaves the straight line by " << r.max_line_error << " m (line_tolerance "
        << o.line_tolerance << " m) at " << 100.0 * s << " % of the line";
      return finish(Status::Infeasible, m.str());
    }
    r.path.push_back(q);
    q_prev = q;
  }
  return finish(Status::Success, "");
}

StraightLineResult plan_straight_line(const std::array<const IkSolver*, 2>& ik,
                                      const StateValidator& validator, const Vector12& q_start,
                                      const std::array<Eigen::Vector3d, 2>& displacement,
                                      const StraightLineOptions& options,
                                      const Termination& termination) {
  require_finite(q_start, "q_start");
  if (!ik[0] || !ik[1]) throw InputError("plan_straight_line needs two IK solvers");
  std::array<Eigen::Isometry3d, 2> goal;
  for (Arm arm : {Arm::Right, Arm::Left}) {
    const int a = arm_index(arm);
    require_finite(displacement[a], std::string("displacement of the ") + to_string(arm) + " arm");
    goal[a] = ik[a]->model().fk(arm, q_start.segment<kArmDof>(arm_offset(arm)));
    goal[a].translation() += displacement[a];
  }
  return plan_straight_line(ik, validator, q_start, goal, options, termination);
}

}  // namespace dualasm
