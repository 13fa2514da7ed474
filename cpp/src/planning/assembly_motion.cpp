#include "dualasm/planning/assembly_motion.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <string>

#include "dualasm/core/errors.h"
#include "dualasm/kinematics/robot_model.h"

namespace dualasm {
namespace {

using Clock = std::chrono::steady_clock;

constexpr SegmentName kAllSegments[] = {
    SegmentName::ToPregrasp, SegmentName::Approach, SegmentName::Close,   SegmentName::Lift,
    SegmentName::Transfer,   SegmentName::Insert,   SegmentName::Release, SegmentName::Retreat};

Eigen::MatrixXd to_rows(const JointPath& path) {
  Eigen::MatrixXd out(static_cast<Eigen::Index>(path.size()), kDualDof);
  for (std::size_t i = 0; i < path.size(); ++i) out.row(static_cast<Eigen::Index>(i)) = path[i];
  return out;
}

std::array<Eigen::Isometry3d, 2> tcp_poses(const RobotModel& model, const Vector12& q) {
  return {model.fk(Arm::Right, q.head<kArmDof>()), model.fk(Arm::Left, q.tail<kArmDof>())};
}

void check_inputs(const AssemblyMotionProblem& p, const AssemblyMotionOptions& o) {
  if (!p.ik[0] || !p.ik[1] || p.ik[0]->arm() != Arm::Right || p.ik[1]->arm() != Arm::Left)
    throw InputError("the assembly motion needs {right IK solver, left IK solver} on one model");
  const AssemblyKeyframes& k = p.keyframes;
  require_finite(k.q_home, "q_home");
  require_finite(k.q_pregrasp, "q_pregrasp");
  require_finite(k.q_grasp, "q_grasp");
  require_finite(k.q_preassembly, "q_preassembly");
  require_finite(k.q_assembly, "q_assembly");
  if (k.q_lift) require_finite(*k.q_lift, "q_lift");
  if (!k.gripper_open.allFinite() || !k.gripper_closed.allFinite() ||
      (k.gripper_open.array() < 0).any() || (k.gripper_closed.array() < 0).any())
    throw InputError("gripper_open and gripper_closed must be finite jaw widths ≥ 0 m");
  for (SegmentName s : kAllSegments) {
    if (s == SegmentName::Close || s == SegmentName::Release) continue;
    if (s == SegmentName::Retreat && !o.release) continue;
    const auto it = p.validators.find(s);
    if (it == p.validators.end() || it->second == nullptr)
      throw InputError(std::string("validators has none for the segment \"") + to_string(s) + "\"");
  }
  const auto positive = [](double v, const char* name, const char* unit) {
    if (!(v > 0) || !std::isfinite(v))
      throw InputError(std::string(name) + " must be a finite number > 0 " + unit + ", got " +
                       std::to_string(v));
  };
  positive(o.segment_time_budget, "segment_time_budget", "s");
  positive(o.dt, "dt", "s");
  positive(o.gripper_time, "gripper_time", "s");
  positive(o.velocity_scale, "velocity_scale", "(a factor)");
  if (!(o.lift_height >= 0) || !std::isfinite(o.lift_height))
    throw InputError("lift_height must be ≥ 0 m, got " + std::to_string(o.lift_height));
  if (!(o.retreat_distance >= 0) || !std::isfinite(o.retreat_distance))
    throw InputError("retreat_distance must be ≥ 0 m, got " + std::to_string(o.retreat_distance));
  check_resolution(o.resolution, "resolution");
}

/// Builds the segments in order; every step returns false once a segment failed.
class Sequence {
 public:
  Sequence(const AssemblyMotionProblem& p, const AssemblyMotionOptions& o,
           const Termination& termination)
      : p_(p), o_(o), termination_(termination), model_(p.ik[0]->model()) {
    timing_.velocity_limits.resize(kDualDof);
    timing_.velocity_limits << model_.velocity_limits(Arm::Right),
        model_.velocity_limits(Arm::Left);
    timing_.velocity_limits *= o.velocity_scale;
    timing_.acceleration_limits = o.acceleration_limits;
    timing_.dt = o.dt;
    planner_ = o.planner;
    planner_.resolution = o.resolution;
    line_ = o.line;
    line_.resolution = o.resolution;
  }

  /// A 12-D plan from a to b; the k-th such segment plans with seed + k.
  bool plan(SegmentName name, const Vector12& a, const Vector12& b, const Eigen::Vector2d& width,
            const std::array<std::string, 2>& held) {
    const StateValidator& v = validator(name);
    MotionPlannerOptions po = planner_;
    po.seed = planner_.seed + plans_++;
    const MotionPlanResult r =
        MotionPlanner(model_, v).plan(a, b, po, termination_.within(o_.segment_time_budget));
    MotionSegment s = segment(name, SegmentKind::Plan, r.status, r.message, width, held);
    s.colliding_pairs = r.colliding_pairs;
    s.path = r.path;
    s.raw_length = r.raw_length;
    s.length = r.length;
    s.planning_time = r.total_time;
    return add(std::move(s), &v);
  }

  /// Straight TCP lines from a to the goal poses.
  bool line(SegmentName name, const Vector12& a, const std::array<Eigen::Isometry3d, 2>& goal,
            const Eigen::Vector2d& width, const std::array<std::string, 2>& held) {
    const StateValidator& v = validator(name);
    const StraightLineResult r = plan_straight_line(p_.ik, v, a, goal, line_, termination_);
    MotionSegment s = segment(name, SegmentKind::Line, r.status, r.message, width, held);
    s.colliding_pairs = r.colliding_pairs;
    s.path = r.path;
    s.raw_length = s.length = path_length(r.path);
    s.planning_time = r.time;
    return add(std::move(s), &v);
  }

  /// The jaws move from w_from to w_to in gripper_time, the arms at rest at q.
  void gripper(SegmentName name, const Vector12& q, const Eigen::Vector2d& w_from,
               const Eigen::Vector2d& w_to, const std::array<std::string, 2>& held) {
    MotionSegment s = segment(name, SegmentKind::Gripper, Status::Success, "", w_to, held);
    s.path = {q};
    const auto n = std::max<Eigen::Index>(
        2, static_cast<Eigen::Index>(std::ceil(o_.gripper_time / o_.dt)) + 1);
    TimedPath& t = s.timing;
    t.status = Status::Success;
    t.t = Eigen::VectorXd::LinSpaced(n, 0.0, o_.gripper_time);
    t.s = t.t / o_.gripper_time;
    t.q = q.transpose().replicate(n, 1);
    t.qd = Eigen::MatrixXd::Zero(n, kDualDof);
    t.qdd = t.qd;
    s.gripper.resize(n, 2);
    for (Eigen::Index k = 0; k < n; ++k)
      s.gripper.row(k) = (w_from + (w_to - w_from) * t.s[k]).transpose();
    segments_.push_back(std::move(s));
  }

  const Vector12& last_q() const { return segments_.back().path.back(); }
  const RobotModel& model() const { return model_; }

  AssemblyMotionResult finish(Clock::time_point t0) && {
    AssemblyMotionResult r;
    r.status = Status::Success;
    for (const MotionSegment& s : segments_) {
      if (s.status == Status::Success) continue;
      r.status = s.status;
      r.failed_segment = s.name;
      break;
    }
    join(r);
    r.segments = std::move(segments_);
    r.planning_time = std::chrono::duration<double>(Clock::now() - t0).count();
    return r;
  }

 private:
  const StateValidator& validator(SegmentName name) const { return *p_.validators.at(name); }

  static MotionSegment segment(SegmentName name, SegmentKind kind, Status status,
                               std::string message, const Eigen::Vector2d& width,
                               const std::array<std::string, 2>& held) {
    MotionSegment s;
    s.name = name;
    s.kind = kind;
    s.status = status;
    s.message = std::move(message);
    s.width = width;
    s.held = held;
    return s;
  }

  /// Times a solved segment (its spline checked against the segment's validator).
  bool add(MotionSegment s, const StateValidator* v) {
    const bool ok = s.status == Status::Success;
    if (ok) {
      SplineCheck check;
      check.validator = v;
      check.resolution = o_.resolution;
      s.timing = time_parameterize(to_rows(s.path), timing_, check);
      s.gripper = s.width.transpose().replicate(s.timing.t.size(), 1);
    } else {
      s.gripper.resize(0, 2);
    }
    segments_.push_back(std::move(s));
    return ok;
  }

  /// The timed segments one after the other: consecutive ones share their boundary sample
  /// (both at rest), which belongs to the earlier one for `attached`.
  void join(AssemblyMotionResult& r) const {
    std::vector<TimedPath> parts;
    std::vector<const MotionSegment*> timed;
    for (const MotionSegment& s : segments_) {
      if (s.status != Status::Success || s.timing.t.size() == 0) continue;
      parts.push_back(s.timing);
      timed.push_back(&s);
    }
    r.trajectory = concatenate(parts);
    const Eigen::Index M = r.trajectory.t.size();
    r.gripper.resize(M, 2);
    r.attached.setConstant(M, 2, false);
    Eigen::Index start = 0;
    for (std::size_t k = 0; k < timed.size(); ++k) {
      const MotionSegment& s = *timed[k];
      const Eigen::Index n = s.timing.t.size();
      const Eigen::Index skip = k > 0 ? 1 : 0;
      const Eigen::Index end = std::min(start + n - 1, M - 1);
      r.gripper.middleRows(start + skip, n - skip) = s.gripper.bottomRows(n - skip);
      for (int a = 0; a < 2; ++a)
        if (!s.held[a].empty())
          r.attached.col(a).segment(start + skip, end - start - skip + 1).setConstant(true);
      r.spans.push_back({s.name, start, end});
      start = end;
    }
  }

  const AssemblyMotionProblem& p_;
  const AssemblyMotionOptions& o_;
  const Termination& termination_;
  const RobotModel& model_;
  TimeParameterizationOptions timing_;
  MotionPlannerOptions planner_;
  StraightLineOptions line_;
  std::uint64_t plans_ = 0;
  std::vector<MotionSegment> segments_;
};

}  // namespace

const char* to_string(SegmentName name) {
  switch (name) {
    case SegmentName::ToPregrasp:
      return "to_pregrasp";
    case SegmentName::Approach:
      return "approach";
    case SegmentName::Close:
      return "close";
    case SegmentName::Lift:
      return "lift";
    case SegmentName::Transfer:
      return "transfer";
    case SegmentName::Insert:
      return "insert";
    case SegmentName::Release:
      return "release";
    case SegmentName::Retreat:
      return "retreat";
  }
  return "?";
}

SegmentName segment_name_from_string(const std::string& name) {
  std::string known;
  for (SegmentName s : kAllSegments) {
    if (name == to_string(s)) return s;
    known += (known.empty() ? "" : ", ") + std::string(to_string(s));
  }
  throw InputError("unknown segment \"" + name + "\"; expected one of " + known);
}

const char* to_string(SegmentKind kind) {
  switch (kind) {
    case SegmentKind::Plan:
      return "plan";
    case SegmentKind::Line:
      return "line";
    case SegmentKind::Gripper:
      return "gripper";
  }
  return "?";
}

AssemblyMotionResult plan_assembly_motion(const AssemblyMotionProblem& problem,
                                          const AssemblyMotionOptions& options,
                                          const Termination& termination) {
  const auto t0 = Clock::now();
  check_inputs(problem, options);
  const AssemblyKeyframes& k = problem.keyframes;
  const std::array<std::string, 2> nothing, parts = k.parts;
  const Eigen::Vector2d& open = k.gripper_open;
  const Eigen::Vector2d& closed = k.gripper_closed;
  Sequence seq(problem, options, termination);
  const RobotModel& model = seq.model();

  if (!seq.plan(SegmentName::ToPregrasp, k.q_home, k.q_pregrasp, open, nothing) ||
      !seq.line(SegmentName::Approach, k.q_pregrasp, tcp_poses(model, k.q_grasp), open, nothing))
    return std::move(seq).finish(t0);
  const Vector12 q_grasp = seq.last_q();  // where the approach really ended
  seq.gripper(SegmentName::Close, q_grasp, open, closed, parts);
  std::array<Eigen::Isometry3d, 2> T_lift = tcp_poses(model, k.q_lift ? *k.q_lift : q_grasp);
  if (!k.q_lift)
    for (auto& T : T_lift) T.translation().z() += options.lift_height;
  if (!seq.line(SegmentName::Lift, q_grasp, T_lift, closed, parts) ||
      !seq.plan(SegmentName::Transfer, seq.last_q(), k.q_preassembly, closed, parts) ||
      !seq.line(SegmentName::Insert, k.q_preassembly, tcp_poses(model, k.q_assembly), closed,
                parts) ||
      !options.release)
    return std::move(seq).finish(t0);
  const Vector12 q_end = seq.last_q();
  seq.gripper(SegmentName::Release, q_end, closed, open, nothing);
  std::array<Eigen::Isometry3d, 2> T_back = tcp_poses(model, q_end);
  for (auto& T : T_back) T.translation() -= options.retreat_distance * T.linear().col(2);
  seq.line(SegmentName::Retreat, q_end, T_back, open, nothing);
  return std::move(seq).finish(t0);
}

}  // namespace dualasm
