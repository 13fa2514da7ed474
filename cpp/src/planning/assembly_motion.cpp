#include "dualasm/planning/assembly_motion.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <deque>
#include <functional>
#include <future>
#include <memory>
#include <optional>
#include <string>

#include "dualasm/core/errors.h"
#include "dualasm/kinematics/robot_model.h"
#include "dualasm/planning/scene_validator.h"

namespace dualasm {
namespace {

using Clock = std::chrono::steady_clock;

constexpr SegmentName kAllSegments[] = {
    SegmentName::ToPregrasp,    SegmentName::Approach,     SegmentName::Close,
    SegmentName::Lift,          SegmentName::Transfer,     SegmentName::Insert,
    SegmentName::Release,       SegmentName::Retreat,      SegmentName::ReleaseInsert,
    SegmentName::RetreatInsert, SegmentName::ToPreplace,   SegmentName::PlaceDown,
    SegmentName::PlaceRelease,  SegmentName::PlaceRetreat, SegmentName::ToHome};

Arm arm_of(int index) { return index == 0 ? Arm::Right : Arm::Left; }

/// The segments whose validator comes from `validators` for these options and cycle.
bool needs_validator(SegmentName s, const AssemblyMotionOptions& o, const AssemblyCycle& c) {
  switch (s) {
    case SegmentName::Close:
    case SegmentName::Release:
    case SegmentName::ReleaseInsert:
    case SegmentName::PlaceRelease:
    case SegmentName::PlaceRetreat:  // the place candidate's
      return false;
    case SegmentName::Retreat:
      return o.release;
    case SegmentName::RetreatInsert:
      return c.release;
    case SegmentName::ToPreplace:
    case SegmentName::PlaceDown:
      return c.release && c.place;
    case SegmentName::ToHome:
      return c.release && c.home && !c.place;
    default:
      return true;
  }
}

void check_cycle(const AssemblyCycle& c, const AssemblyMotionOptions& o) {
  if ((c.place || c.home) && !c.release)
    throw InputError("cycle.place and cycle.home need cycle.release (the inserting hand lets go)");
  if (c.release && o.release)
    throw InputError("give options.release (both hands open) or cycle.release, not both");
  if (c.release_width && (!(*c.release_width >= 0) || !std::isfinite(*c.release_width)))
    throw InputError("cycle.release_width must be a jaw width >= 0 m, got " +
                     std::to_string(*c.release_width));
  if (!c.place) return;
  if (c.place_candidates.empty())
    throw InputError("cycle.place needs at least one place candidate (T_world_product)");
  for (std::size_t i = 0; i < c.place_candidates.size(); ++i) {
    const PlaceCandidate& pc = c.place_candidates[i];
    const std::string where = "cycle.place_candidates[" + std::to_string(i) + "]";
    if (!pc.T_world_product.matrix().allFinite())
      throw InputError(where + ".T_world_product must be finite");
    if (pc.placed == nullptr) throw InputError(where + ".placed (its validator) is missing");
  }
  if (!c.T_tcp_product.matrix().allFinite()) throw InputError("cycle.T_tcp_product must be finite");
  if (!(c.preplace_height >= 0) || !std::isfinite(c.preplace_height))
    throw InputError("cycle.preplace_height must be >= 0 m, got " +
                     std::to_string(c.preplace_height));
}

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
  check_cycle(p.cycle, o);
  for (SegmentName s : kAllSegments) {
    if (!needs_validator(s, o, p.cycle)) continue;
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
  if (o.workers < 1) throw InputError("workers must be ≥ 1, got " + std::to_string(o.workers));
  if (!(o.retreat_distance >= 0) || !std::isfinite(o.retreat_distance))
    throw InputError("retreat_distance must be ≥ 0 m, got " + std::to_string(o.retreat_distance));
  check_resolution(o.resolution, "resolution");
  if (!(o.clearance >= 0) || !std::isfinite(o.clearance))
    throw InputError("clearance must be a finite distance >= 0 m, got " +
                     std::to_string(o.clearance));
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

  /// A 12-D plan from a to b; the k-th such segment plans with seed + k. Only queued here:
  /// a 12-D segment ends at its goal whatever its path, so the sequence goes on from b and
  /// everything kinematic (lines, place poses) is known before a 12-D plan is spent on it;
  /// with workers > 1 the queued plans run on threads meanwhile. resolve() collects them.
  bool plan(SegmentName name, const Vector12& a, const Vector12& b, const Eigen::Vector2d& width,
            const std::array<std::string, 2>& held, const StateValidator* own = nullptr) {
    const StateValidator& v = own ? *own : validator(name);
    MotionPlannerOptions po = planner_;
    Pending j;
    j.plan = plans_++;
    po.seed = planner_.seed + j.plan;
    MotionSegment placeholder = segment(name, SegmentKind::Plan, Status::Success, "", width, held);
    placeholder.path = {a, b};  // what the segments after it start from
    segments_.push_back(std::move(placeholder));
    j.index = segments_.size() - 1;
    j.job = [=, this, &v](const Termination& t) {
      return plan_segment(name, a, b, width, held, v, po, t);
    };
    pending_.push_back(std::move(j));
    top_up(o_.workers);
    return true;
  }

  /// Plans the queued 12-D segments, in order, and puts them in place. False when one failed:
  /// the segments then end with it, the ones queued after it are dropped, and the seeds go on
  /// after it, as if planned one after the other.
  bool resolve() {
    while (!pending_.empty()) {
      Pending j = std::move(pending_.front());
      pending_.pop_front();
      const bool inline_job = !j.running.valid();
      top_up(inline_job ? o_.workers - 1 : o_.workers);
      MotionSegment s = inline_job ? j.job(termination_) : j.running.get();
      const bool ok = s.status == Status::Success;
      segments_[j.index] = std::move(s);
      if (ok) continue;
      drop_pending(j.index + 1);
      segments_.resize(j.index + 1);
      plans_ = j.plan + 1;
      return false;
    }
    return true;
  }

  /// Straight TCP lines from a to the goal poses.
  bool line(SegmentName name, const Vector12& a, const std::array<Eigen::Isometry3d, 2>& goal,
            const Eigen::Vector2d& width, const std::array<std::string, 2>& held,
            const StateValidator* own = nullptr) {
    return add(line_segment(name, a, goal, width, held, own), own ? own : &validator(name));
  }

  /// The same line, not yet added (add_line() adds it).
  MotionSegment line_segment(SegmentName name, const Vector12& a,
                             const std::array<Eigen::Isometry3d, 2>& goal,
                             const Eigen::Vector2d& width, const std::array<std::string, 2>& held,
                             const StateValidator* own = nullptr) const {
    const StateValidator& v = own ? *own : validator(name);
    const StraightLineResult r = plan_straight_line(p_.ik, v, a, goal, line_, termination_);
    MotionSegment s = segment(name, SegmentKind::Line, r.status, r.message, width, held);
    s.colliding_pairs = r.colliding_pairs;
    s.path = r.path;
    s.raw_length = s.length = path_length(r.path);
    s.planning_time = r.time;
    return s;
  }
  bool add_line(MotionSegment s) {
    const StateValidator& v = validator(s.name);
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
  const AssemblyMotionProblem& problem() const { return p_; }
  const AssemblyMotionOptions& options() const { return o_; }
  const Termination& termination() const { return termination_; }
  const StateValidator& validator(SegmentName name) const { return *p_.validators.at(name); }

  /// Where to roll back to when an attempt (one place candidate) fails; the 12-D segments it
  /// queued are dropped (their seeds stay spent).
  std::size_t mark() const { return segments_.size(); }
  void rollback(std::size_t mark) {
    drop_pending(mark);
    segments_.resize(mark);
  }
  /// A failed segment that was never planned (nothing to plan it from).
  void fail(SegmentName name, Status status, std::string message) {
    segments_.push_back(
        segment(name, SegmentKind::Plan, status, std::move(message), Eigen::Vector2d::Zero(), {}));
    segments_.back().gripper.resize(0, 2);
  }
  MotionSegment& back() { return segments_.back(); }
  const std::vector<MotionSegment>& segments() const { return segments_; }
  void push(MotionSegment s) { segments_.push_back(std::move(s)); }

  AssemblyMotionResult finish(Clock::time_point t0, AssemblyMotionResult r = {}) && {
    drop_plans_before_kinematic_failure();
    resolve();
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

  /// A 12-D segment planned from a to b with validator v (not yet timed).
  MotionSegment planned(SegmentName name, const Vector12& a, const Vector12& b,
                        const Eigen::Vector2d& width, const std::array<std::string, 2>& held,
                        const StateValidator& v, const MotionPlannerOptions& po,
                        const Termination& t) const {
    const MotionPlanResult r =
        MotionPlanner(model_, v).plan(a, b, po, t.within(o_.segment_time_budget));
    MotionSegment s = segment(name, SegmentKind::Plan, r.status, r.message, width, held);
    s.colliding_pairs = r.colliding_pairs;
    s.path = r.path;
    s.raw_length = r.raw_length;
    s.length = r.length;
    s.planning_time = r.total_time;
    return s;
  }

  /// A 12-D segment from a to b, timed, its timed samples re-checked. The timed samples graze
  /// a part between the planner's checked states (a collision thinner than their spacing):
  /// planned again `clearance` off the parts, where the start and goal allow it. Only then:
  /// the distance queries cost several times the checks. Const: it runs on worker threads.
  MotionSegment plan_segment(SegmentName name, const Vector12& a, const Vector12& b,
                             const Eigen::Vector2d& width, const std::array<std::string, 2>& held,
                             const StateValidator& plain, const MotionPlannerOptions& po,
                             const Termination& t) const {
    MotionSegment s = planned(name, a, b, width, held, plain, po, t);
    if (s.status != Status::Success) return finished(std::move(s), &plain);
    PathCheck check = time_and_check(s, plain);
    if (check.valid) return finished(std::move(s), &plain);
    const auto* scene_v = dynamic_cast<const SceneValidator*>(&plain);
    std::optional<ClearanceValidator> clear;
    if (o_.clearance > 0 && scene_v) clear.emplace(*scene_v, o_.clearance);
    if (!clear || !clear->is_valid(a) || !clear->is_valid(b) || t.should_stop())
      return grazed(std::move(s), plain, check);
    const double first_time = s.planning_time;
    s = planned(name, a, b, width, held, *clear, po, t);
    s.planning_time += first_time;
    if (s.status != Status::Success) return finished(std::move(s), &plain);
    check = time_and_check(s, plain);
    return check.valid ? finished(std::move(s), &plain) : grazed(std::move(s), plain, check);
  }

  /// Times the segment (its spline checked against v) and re-checks what a dense re-check of
  /// the trajectory visits: every timed sample, and the motion between them at half the
  /// resolution. Invalid: the first state found that fails.
  PathCheck time_and_check(MotionSegment& s, const StateValidator& v) const {
    SplineCheck check;
    check.validator = &v;
    check.resolution = o_.resolution;
    s.timing = time_parameterize(to_rows(s.path), timing_, check);
    JointPath samples(static_cast<std::size_t>(s.timing.q.rows()));
    for (Eigen::Index k = 0; k < s.timing.q.rows(); ++k) samples[k] = s.timing.q.row(k).transpose();
    return check_path(v, samples, o_.resolution / 2);
  }

  /// A planned segment whose timed samples collide: a failed segment naming the bodies.
  MotionSegment grazed(MotionSegment s, const StateValidator& v, const PathCheck& check) const {
    s.status = Status::Infeasible;
    s.message = "the timed motion collides between the planner's checked states";
    s.colliding_pairs = v.describe_collision(check.q);
    s.timing = TimedPath{};
    return finished(std::move(s), &v);
  }

  /// A queued 12-D segment: its job, and once launched on a thread its result to come.
  struct Pending {
    std::size_t index = 0;   ///< in segments_ (a placeholder until resolved)
    std::uint64_t plan = 0;  ///< its seed offset
    std::function<MotionSegment(const Termination&)> job;
    std::shared_ptr<std::atomic<bool>> dropped;  ///< set: the job's termination fires
    std::future<MotionSegment> running;
  };

  /// Keeps up to `n` queued segments planning on threads (none with one worker).
  void top_up(int n) {
    if (o_.workers <= 1) return;
    int running = 0;
    for (Pending& j : pending_) {
      if (j.running.valid()) {
        ++running;
        continue;
      }
      if (running >= n) return;
      j.dropped = std::make_shared<std::atomic<bool>>(false);
      const Termination t = termination_.with_stop([flag = j.dropped] { return flag->load(); });
      j.running = std::async(std::launch::async, [job = j.job, t] { return job(t); });
      ++running;
    }
  }

  /// Drops the queued segments at index `from` on (those running are stopped and waited for).
  void drop_pending(std::size_t from) {
    for (Pending& j : pending_)
      if (j.index >= from && j.running.valid()) j.dropped->store(true);
    for (Pending& j : pending_)
      if (j.index >= from && j.running.valid()) j.running.wait();
    pending_.erase(std::remove_if(pending_.begin(), pending_.end(),
                                  [from](const Pending& j) { return j.index >= from; }),
                   pending_.end());
  }

  /// A failed kinematic segment (a line, no place pose) ends the motion there: the 12-D
  /// segments queued before it are not planned (they cannot make it succeed), and the motion
  /// reports it alone after what was resolved before them.
  void drop_plans_before_kinematic_failure() {
    if (pending_.empty()) return;
    const auto failed =
        std::find_if(segments_.begin(), segments_.end(),
                     [](const MotionSegment& s) { return s.status != Status::Success; });
    // A line cut short by the termination says nothing about the path: the plans go first.
    if (failed == segments_.end() || failed->status == Status::Timeout ||
        failed->status == Status::Cancelled)
      return;
    const std::size_t first = pending_.front().index;
    if (static_cast<std::size_t>(failed - segments_.begin()) < first) return;
    drop_pending(first);
    failed->message += " (the 12-D segments before it were not planned)";
    segments_.erase(segments_.begin() + static_cast<std::ptrdiff_t>(first), failed);
  }

  /// A solved segment timed (its spline checked against the segment's validator), with its
  /// jaw widths per sample.
  MotionSegment finished(MotionSegment s, const StateValidator* v) const {
    if (s.status == Status::Success) {
      if (s.timing.t.size() == 0) {  // not yet timed (plan_segment times its segments itself)
        SplineCheck check;
        check.validator = v;
        check.resolution = o_.resolution;
        s.timing = time_parameterize(to_rows(s.path), timing_, check);
      }
      s.gripper = s.width.transpose().replicate(s.timing.t.size(), 1);
    } else {
      s.gripper.resize(0, 2);
    }
    return s;
  }

  bool add(MotionSegment s, const StateValidator* v) {
    segments_.push_back(finished(std::move(s), v));
    return segments_.back().status == Status::Success;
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
  std::deque<Pending> pending_;  ///< queued 12-D segments, in order
};

/// The jaws and parts of the cycle's phases: (right, left) widths and held part names.
struct CycleState {
  Eigen::Vector2d width;
  std::array<std::string, 2> held;
};

/// IK of one arm for T_world_tcp near the arm's joints in q; the other arm keeps q_other.
std::optional<Vector12> arm_ik(const IkSolver& ik, const Eigen::Isometry3d& T_world_tcp,
                               const Vector12& q, const Vector12& q_other) {
  const int a = arm_index(ik.arm());
  const Vector6 seed = q.segment<kArmDof>(a * kArmDof);
  IkOptions io;
  const IkResult r = ik.solve(T_world_tcp, &seed, io, *ik.make_workspace());
  if (!r.ok) return std::nullopt;
  Vector12 out = q_other;
  out.segment<kArmDof>(a * kArmDof) = r.q;
  return out;
}

/// `arm`'s TCP moved by d along its own -z; the other TCP stays.
std::array<Eigen::Isometry3d, 2> backed_off(const RobotModel& model, const Vector12& q, Arm arm,
                                            double d) {
  std::array<Eigen::Isometry3d, 2> T = tcp_poses(model, q);
  Eigen::Isometry3d& Ta = T[static_cast<std::size_t>(arm_index(arm))];
  Ta.translation() -= d * Ta.linear().col(2);
  return T;
}

/// How one place candidate went.
enum class PlaceOutcome { Planned, Unreachable, Colliding, SegmentFailed };

/// One place candidate: to_preplace, place_down, place_release, place_retreat[, to_home].
/// A failed segment leaves the segments as far as they got (a failed place_down line alone,
/// as it is tried before to_preplace); a pose out of reach or in collision adds none.
PlaceOutcome try_place(Sequence& seq, const PlaceCandidate& pc, const CycleState& carry) {
  const AssemblyMotionProblem& p = seq.problem();
  const AssemblyCycle& c = p.cycle;
  const int pa = 1 - arm_index(c.insert_arm);
  const IkSolver& ik = *p.ik[static_cast<std::size_t>(pa)];
  const Vector12 q0 = seq.last_q();
  const Eigen::Isometry3d T_place = pc.T_world_product * c.T_tcp_product.inverse();
  Eigen::Isometry3d T_pre = T_place;
  T_pre.translation().z() += c.preplace_height;
  // The inserting arm goes home on the way to the pre-place pose.
  const auto q_place = arm_ik(ik, T_place, q0, p.keyframes.q_home);
  const auto q_pre = q_place ? arm_ik(ik, T_pre, *q_place, *q_place) : std::nullopt;
  if (!q_place || !q_pre) return PlaceOutcome::Unreachable;
  if (!seq.validator(SegmentName::PlaceDown).is_valid(*q_place) || !pc.placed->is_valid(*q_place))
    return PlaceOutcome::Colliding;
  CycleState open = carry;
  open.width = p.keyframes.gripper_open;  // the inserting hand, far off by now, opens fully too
  open.held = {};
  const double back = seq.options().retreat_distance;
  // place_down starts at the pre-place pose whatever the path there: a candidate whose line
  // fails is dropped before its 12-D plan.
  MotionSegment down = seq.line_segment(SegmentName::PlaceDown, *q_pre,
                                        tcp_poses(seq.model(), *q_place), carry.width, carry.held);
  if (down.status != Status::Success) {
    seq.add_line(std::move(down));
    return PlaceOutcome::SegmentFailed;
  }
  if (!seq.plan(SegmentName::ToPreplace, q0, *q_pre, carry.width, carry.held) ||
      !seq.add_line(std::move(down)))
    return PlaceOutcome::SegmentFailed;
  const Vector12 q_down = seq.last_q();
  seq.gripper(SegmentName::PlaceRelease, q_down, carry.width, open.width, open.held);
  if (!seq.line(SegmentName::PlaceRetreat, q_down,
                backed_off(seq.model(), q_down, arm_of(pa), back), open.width, open.held,
                pc.placed))
    return PlaceOutcome::SegmentFailed;
  if (c.home && !seq.plan(SegmentName::ToHome, seq.last_q(), p.keyframes.q_home, open.width,
                          open.held, pc.placed))
    return PlaceOutcome::SegmentFailed;
  return PlaceOutcome::Planned;
}

/// The product's pose where place_down (planned after segment `start`) really ended (FK).
Eigen::Isometry3d placed_pose(const Sequence& seq, std::size_t start) {
  const AssemblyCycle& c = seq.problem().cycle;
  const std::size_t pa = static_cast<std::size_t>(1 - arm_index(c.insert_arm));
  for (std::size_t i = start; i < seq.segments().size(); ++i)
    if (seq.segments()[i].name == SegmentName::PlaceDown)
      return tcp_poses(seq.model(), seq.segments()[i].path.back())[pa] * c.T_tcp_product;
  return Eigen::Isometry3d::Identity();
}

/// The place candidates in order until one plans; none: the last attempt's failure stays, or
/// one failed to_preplace segment when no candidate got as far as planning.
void place(Sequence& seq, const CycleState& carry, AssemblyMotionResult& out) {
  const auto& cands = seq.problem().cycle.place_candidates;
  std::size_t unreachable = 0, colliding = 0;
  std::optional<std::size_t> last_planned;
  std::vector<MotionSegment> last_failure;
  const std::size_t start = seq.mark();
  for (std::size_t i = 0; i < cands.size(); ++i) {
    if (seq.termination().should_stop()) break;
    // try_place only queues its 12-D segments: a failure it reports is a line's.
    PlaceOutcome got = try_place(seq, cands[i], carry);
    std::size_t kept_from = seq.mark() - 1;                // a failed line: kept alone
    if (got == PlaceOutcome::Planned && !seq.resolve()) {  // a 12-D segment failed
      if (seq.mark() <= start) return;  // one before the cycle: the motion ends there
      got = PlaceOutcome::SegmentFailed;
      kept_from = start;
    }
    if (got == PlaceOutcome::Planned) {
      out.place_index = i;
      out.T_world_product_placed = placed_pose(seq, start);
      return;
    }
    if (got == PlaceOutcome::SegmentFailed) {  // kept in case no candidate plans
      last_planned = i;
      seq.back().message = "place candidate " + std::to_string(i) + ": " + seq.back().message;
      last_failure.assign(seq.segments().begin() + static_cast<std::ptrdiff_t>(kept_from),
                          seq.segments().end());
    }
    unreachable += got == PlaceOutcome::Unreachable ? 1 : 0;
    colliding += got == PlaceOutcome::Colliding ? 1 : 0;
    seq.rollback(start);
  }
  const std::string counts =
      std::to_string(cands.size()) + " place candidates: " + std::to_string(unreachable) +
      " out of the placing arm's reach, " + std::to_string(colliding) + " in collision";
  if (last_planned) {
    for (MotionSegment& s : last_failure) seq.push(std::move(s));
    seq.back().message += " (" + counts + ")";
    return;
  }
  const Status st =
      seq.termination().should_stop() ? seq.termination().reason() : Status::Infeasible;
  seq.fail(SegmentName::ToPreplace, st, "no place pose planned of " + counts);
}

/// After the insertion: release_insert, retreat_insert, then place (or home holding it).
void cycle(Sequence& seq, AssemblyMotionResult& out) {
  const AssemblyMotionProblem& p = seq.problem();
  const AssemblyCycle& c = p.cycle;
  const int ia = arm_index(c.insert_arm);
  const Vector12 q_end = seq.last_q();
  CycleState carry{p.keyframes.gripper_closed, p.keyframes.parts};
  carry.width[ia] = c.release_width ? *c.release_width : p.keyframes.gripper_open[ia];
  carry.held[static_cast<std::size_t>(ia)].clear();
  seq.gripper(SegmentName::ReleaseInsert, q_end, p.keyframes.gripper_closed, carry.width,
              carry.held);
  if (!seq.line(SegmentName::RetreatInsert, q_end,
                backed_off(seq.model(), q_end, c.insert_arm, seq.options().retreat_distance),
                carry.width, carry.held))
    return;
  if (c.place) return place(seq, carry, out);
  if (c.home)
    seq.plan(SegmentName::ToHome, seq.last_q(), p.keyframes.q_home, carry.width, carry.held);
}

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
    case SegmentName::ReleaseInsert:
      return "release_insert";
    case SegmentName::RetreatInsert:
      return "retreat_insert";
    case SegmentName::ToPreplace:
      return "to_preplace";
    case SegmentName::PlaceDown:
      return "place_down";
    case SegmentName::PlaceRelease:
      return "place_release";
    case SegmentName::PlaceRetreat:
      return "place_retreat";
    case SegmentName::ToHome:
      return "to_home";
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
      !(options.release || problem.cycle.release))
    return std::move(seq).finish(t0);
  if (problem.cycle.release) {
    AssemblyMotionResult r;
    cycle(seq, r);
    return std::move(seq).finish(t0, std::move(r));
  }
  const Vector12 q_end = seq.last_q();
  seq.gripper(SegmentName::Release, q_end, closed, open, nothing);
  std::array<Eigen::Isometry3d, 2> T_back = tcp_poses(model, q_end);
  for (auto& T : T_back) T.translation() -= options.retreat_distance * T.linear().col(2);
  seq.line(SegmentName::Retreat, q_end, T_back, open, nothing);
  return std::move(seq).finish(t0);
}

}  // namespace dualasm
