// Regression tests for issue 14, item 8: plan_motion(resolution=1e-9, time_limit=1) ran for
// hours and ignored Ctrl-C; 1e-7 took 50 s. Absurd resolutions are rejected, and every long
// loop (motion checks, shortcutting, the final path check) honours the time limit and the
// interrupt.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <climits>
#include <cmath>
#include <string>

#include "dualasm/core/errors.h"
#include "dualasm/planning/joint_path.h"
#include "dualasm/planning/motion_planner.h"

using namespace dualasm;
using Clock = std::chrono::steady_clock;

namespace {

Vector12 unit(int i, double v) {
  Vector12 q = Vector12::Zero();
  q[i] = v;
  return q;
}

const Vector12 kLower = Vector12::Constant(-1.5);
const Vector12 kUpper = Vector12::Constant(1.5);

/// A 12-D ball obstacle (optionally a shell) with a realistic cost per check (~10 µs, the
/// order of a slow collision query), so that one motion at 1e-5 rad takes about a second.
class SlowBall : public StateValidator {
 public:
  SlowBall(Vector12 centre, double radius, double inner = 0.0)
      : c_(centre), r_(radius), inner_(inner) {}
  bool is_valid(const Vector12& q) const override {
    checks.fetch_add(1, std::memory_order_relaxed);
    const auto until = Clock::now() + std::chrono::microseconds(10);
    while (Clock::now() < until) {
    }
    const double d = (q - c_).norm();
    return !(d < r_ && d >= inner_);
  }
  mutable std::atomic<long> checks{0};

 private:
  Vector12 c_;
  double r_, inner_;
};

double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

std::string input_error(const std::function<void()>& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  ADD_FAILURE() << "expected an InputError";
  return "";
}

}  // namespace

TEST(MotionBudget, AbsurdResolutionIsAnInputErrorNamingIt) {
  SlowBall v(Vector12::Zero(), 0.5);
  const MotionPlanner planner(kLower, kUpper, v);
  for (const double res : {1e-9, 1e-7, 9.9e-6, 0.0, -0.02, 1.5, double(INFINITY), double(NAN)}) {
    MotionPlannerOptions o;
    o.resolution = res;
    const auto t0 = Clock::now();
    const std::string msg =
        input_error([&] { planner.plan(unit(0, -1), unit(0, 1), o, Termination(1.0)); });
    EXPECT_NE(msg.find("resolution"), std::string::npos) << msg;
    EXPECT_NE(msg.find("[1e-05, 1]"), std::string::npos) << msg;
    EXPECT_LT(seconds_since(t0), 0.05) << res;  // at once, before any planning
    EXPECT_THROW(planner.simplify({unit(0, -1), unit(1, 1), unit(0, 1)}, o, Termination(1.0)),
                 InputError);
  }
  EXPECT_EQ(v.checks.load(), 0);
  EXPECT_THROW(check_resolution(1e-9), InputError);
  EXPECT_NO_THROW(check_resolution(kMinResolution));
  EXPECT_NO_THROW(check_resolution(kMaxResolution));
}

TEST(MotionBudget, SegmentStepsNeverOverflow) {
  EXPECT_EQ(segment_steps(unit(0, -1), unit(0, 1), 1e-300), INT_MAX);
  EXPECT_EQ(segment_steps(unit(0, -1e300), unit(0, 1e300), 1e-5), INT_MAX);
  EXPECT_EQ(segment_steps(unit(0, 0), unit(0, NAN), 0.02), 1);
  EXPECT_EQ(segment_steps(unit(0, 0), unit(0, 1), 0.25), 4);
}

TEST(MotionBudget, TimeLimitHoldsAtTheFinestResolution) {
  // An unreachable goal (inside a shell): the plan can only time out. Each motion at 1e-5 rad
  // is up to 277,000 checks (about a second here): they must stop at the deadline.
  const Vector12 goal = unit(0, 0.8);
  SlowBall v(goal, 0.35, 0.2);
  const MotionPlanner planner(kLower, kUpper, v);
  for (auto type : {PlannerType::Rrt, PlannerType::RrtConnect}) {
    MotionPlannerOptions o;
    o.planner = type;
    o.resolution = kMinResolution;
    const double budget = 0.5;
    const auto t0 = Clock::now();
    const MotionPlanResult r = planner.plan(unit(0, -0.8), goal, o, Termination(budget));
    const double wall = seconds_since(t0);
    EXPECT_EQ(r.status, Status::Timeout) << to_string(type) << ": " << r.message;
    EXPECT_TRUE(r.path.empty());
    EXPECT_LT(wall, budget + 0.3) << to_string(type);
  }
}

TEST(MotionBudget, SolvableProblemAtTheFinestResolutionEndsWithinTheLimit) {
  // A ball between start and goal; the path, when one is returned, passed the dense check.
  SlowBall v(Vector12::Zero(), 0.6);
  const MotionPlanner planner(kLower, kUpper, v);
  MotionPlannerOptions o;
  o.resolution = kMinResolution;
  const double budget = 0.5;
  const auto t0 = Clock::now();
  const MotionPlanResult r = planner.plan(unit(0, -1), unit(0, 1), o, Termination(budget));
  const double wall = seconds_since(t0);
  EXPECT_LT(wall, budget + 0.3);
  EXPECT_TRUE(r.status == Status::Success || r.status == Status::Timeout)
      << to_string(r.status) << ": " << r.message;
  if (r.status == Status::Success) {
    const SlowBall fresh(Vector12::Zero(), 0.6);
    EXPECT_TRUE(check_path(fresh, r.path, kMinResolution).valid);
  } else {
    EXPECT_TRUE(r.path.empty());
  }
}

TEST(MotionBudget, StopFunctionStopsALongMotionCheck) {
  const Vector12 goal = unit(0, 0.8);
  SlowBall v(goal, 0.35, 0.2);
  const MotionPlanner planner(kLower, kUpper, v);
  MotionPlannerOptions o;
  o.resolution = kMinResolution;
  const auto t0 = Clock::now();
  const Termination stop(30.0, [&] { return Clock::now() - t0 > std::chrono::milliseconds(100); });
  const MotionPlanResult r = planner.plan(unit(0, -0.8), goal, o, stop);
  EXPECT_EQ(r.status, Status::Cancelled) << r.message;
  EXPECT_LT(seconds_since(t0), 0.4);
}

TEST(MotionBudget, SimplifyHonoursItsTerminationAtTheFinestResolution) {
  SlowBall v(unit(5, 1.4), 0.01);  // out of the way: every shortcut is valid but long to check
  const MotionPlanner planner(kLower, kUpper, v);
  JointPath path;
  for (int i = 0; i <= 20; ++i) path.push_back(unit(i % 2 ? 1 : 2, 1.2) + unit(0, -1 + 0.1 * i));
  MotionPlannerOptions o;
  o.resolution = kMinResolution;
  const auto t0 = Clock::now();
  const JointPath out = planner.simplify(path, o, Termination(0.3));
  EXPECT_LT(seconds_since(t0), 0.3 + 0.3);
  EXPECT_LE(path_length(out), path_length(path) + 1e-9);
}
