#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <mutex>
#include <thread>

#include "dualasm/core/errors.h"
#include "dualasm/planning/joint_path.h"
#include "dualasm/planning/motion_planner.h"

using namespace dualasm;

namespace {

/// Analytic obstacles in the joint space (real checks, not canned answers): 12-D balls.
struct Ball {
  Vector12 centre;
  double radius;
};

class BallValidator : public StateValidator {
 public:
  explicit BallValidator(std::vector<Ball> balls, double shell_inner = 0.0)
      : balls_(std::move(balls)), shell_inner_(shell_inner) {}
  bool is_valid(const Vector12& q) const override {
    checks_.fetch_add(1, std::memory_order_relaxed);
    for (const auto& b : balls_) {
      const double d = (q - b.centre).norm();
      if (d < b.radius && d >= shell_inner_) return false;
    }
    return true;
  }
  std::vector<CollisionPair> describe_collision(const Vector12& q) const override {
    std::vector<CollisionPair> out;
    for (std::size_t i = 0; i < balls_.size(); ++i) {
      const double d = (q - balls_[i].centre).norm();
      if (d < balls_[i].radius && d >= shell_inner_)
        out.emplace_back("robot", "ball" + std::to_string(i));
    }
    return out;
  }
  long checks() const { return checks_.load(); }

 private:
  std::vector<Ball> balls_;
  double shell_inner_;
  mutable std::atomic<long> checks_{0};
};

Vector12 unit(int i, double v) {
  Vector12 q = Vector12::Zero();
  q[i] = v;
  return q;
}

const Vector12 kLower = Vector12::Constant(-1.5);
const Vector12 kUpper = Vector12::Constant(1.5);

/// Start and goal on either side of a ball that blocks the straight line between them.
struct Problem {
  BallValidator validator{{{Vector12::Zero(), 0.6}, {unit(1, 0.9), 0.3}}};
  Vector12 start = unit(0, -1.0);
  Vector12 goal = unit(0, 1.0);
};

/// Independent sweep: states at most `resolution` apart in every joint, recomputed here.
bool sweep_valid(const StateValidator& v, const JointPath& path, double resolution) {
  for (std::size_t s = 0; s + 1 < path.size(); ++s) {
    const Vector12 d = path[s + 1] - path[s];
    const int n = std::max(1, static_cast<int>(std::ceil(d.cwiseAbs().maxCoeff() / resolution)));
    for (int i = 0; i <= n; ++i)
      if (!v.is_valid(path[s] + d * (static_cast<double>(i) / n))) return false;
  }
  return true;
}

/// Records every queried state in order (single-threaded planners query in a fixed order).
class RecordingValidator : public StateValidator {
 public:
  explicit RecordingValidator(const StateValidator& inner) : inner_(inner) {}
  bool is_valid(const Vector12& q) const override {
    std::lock_guard<std::mutex> lock(mutex_);
    log.push_back(q);
    return inner_.is_valid(q);
  }
  mutable std::vector<Vector12> log;

 private:
  const StateValidator& inner_;
  mutable std::mutex mutex_;
};

}  // namespace

TEST(MotionPlanner, StraightLineOfTheReferenceProblemCollides) {
  Problem p;
  EXPECT_FALSE(check_path(p.validator, {p.start, p.goal}, 0.02).valid);
}

TEST(MotionPlanner, EveryPlannerReturnsAValidShorterPath) {
  Problem p;
  const MotionPlanner planner(kLower, kUpper, p.validator);
  for (auto type : {PlannerType::Rrt, PlannerType::RrtConnect, PlannerType::BiTrrt,
                    PlannerType::RrtStar, PlannerType::Prm}) {
    MotionPlannerOptions o;
    o.planner = type;
    const double budget = type == PlannerType::RrtStar ? 0.5 : 5.0;
    o.seed = 3;
    const MotionPlanResult r = planner.plan(p.start, p.goal, o, Termination(budget));
    ASSERT_EQ(r.status, Status::Success) << to_string(type) << ": " << r.message;
    EXPECT_EQ(r.path.front(), p.start);
    EXPECT_EQ(r.path.back(), p.goal);
    EXPECT_EQ(r.raw_path.front(), p.start);
    EXPECT_EQ(r.raw_path.back(), p.goal);
    EXPECT_TRUE(sweep_valid(p.validator, r.raw_path, o.resolution)) << to_string(type);
    EXPECT_TRUE(sweep_valid(p.validator, r.path, o.resolution)) << to_string(type);
    EXPECT_LE(r.length, r.raw_length + 1e-12) << to_string(type);
    EXPECT_NEAR(r.length, path_length(r.path), 1e-12);
    EXPECT_GT(r.validity_checks, 0);
    EXPECT_LE(r.total_time, budget + 0.2);
  }
}

TEST(MotionPlanner, RrtWithThePaperSettingsSolvesNearlyAlways) {
  // Seeded, so the statistic is reproducible (OMPL's style: success over N seeded runs).
  Problem p;
  const MotionPlanner planner(kLower, kUpper, p.validator);
  int solved = 0;
  double shorter = 0;
  for (std::uint64_t seed = 0; seed < 20; ++seed) {
    MotionPlannerOptions o;
    o.seed = seed;
    const MotionPlanResult r = planner.plan(p.start, p.goal, o, Termination(5.0));
    if (r.status != Status::Success) continue;
    ++solved;
    shorter += r.length / r.raw_length;
  }
  EXPECT_GE(solved, 19);
  EXPECT_LT(shorter / solved, 0.9);
}

TEST(MotionPlanner, SameSeedGivesTheSamePathBitForBit) {
  Problem p;
  const MotionPlanner planner(kLower, kUpper, p.validator);
  for (auto type :
       {PlannerType::Rrt, PlannerType::RrtConnect, PlannerType::BiTrrt, PlannerType::RrtStar}) {
    MotionPlannerOptions o;
    o.planner = type;
    o.seed = 42;
    // Wall time only as a cap the work fits in, even on a loaded machine.
    const double budget = 120.0;
    if (type == PlannerType::RrtStar) o.max_iterations = 2000;  // anytime: bound by iterations
    const MotionPlanResult a = planner.plan(p.start, p.goal, o, Termination(budget));
    const MotionPlanResult b = planner.plan(p.start, p.goal, o, Termination(budget));
    ASSERT_EQ(a.status, Status::Success) << to_string(type) << ": " << a.message;
    ASSERT_FALSE(a.simplification_cut_short || b.simplification_cut_short) << to_string(type);
    ASSERT_EQ(a.raw_path.size(), b.raw_path.size()) << to_string(type);
    ASSERT_EQ(a.path.size(), b.path.size()) << to_string(type);
    for (std::size_t i = 0; i < a.raw_path.size(); ++i)
      EXPECT_EQ(a.raw_path[i], b.raw_path[i]) << to_string(type);
    for (std::size_t i = 0; i < a.path.size(); ++i)
      EXPECT_EQ(a.path[i], b.path[i]) << to_string(type);
    o.seed = 43;
    const MotionPlanResult c = planner.plan(p.start, p.goal, o, Termination(budget));
    ASSERT_EQ(c.status, Status::Success);
    EXPECT_NE(a.raw_path, c.raw_path) << to_string(type) << ": the seed has no effect";
  }
}

TEST(MotionPlanner, StartInCollisionNamesThePair) {
  Problem p;
  const MotionPlanner planner(kLower, kUpper, p.validator);
  const MotionPlanResult r = planner.plan(Vector12::Zero(), p.goal);
  EXPECT_EQ(r.status, Status::InvalidStart);
  ASSERT_EQ(r.colliding_pairs.size(), 1u);
  EXPECT_EQ(r.colliding_pairs[0], CollisionPair("robot", "ball0"));
  EXPECT_NE(r.message.find("robot – ball0"), std::string::npos) << r.message;
  const MotionPlanResult g = planner.plan(p.start, Vector12::Zero());
  EXPECT_EQ(g.status, Status::InvalidGoal);
  EXPECT_FALSE(g.colliding_pairs.empty());
}

TEST(MotionPlanner, OutOfLimitsNamesTheJoint) {
  Problem p;
  const MotionPlanner planner(kLower, kUpper, p.validator);
  const MotionPlanResult r = planner.plan(unit(7, 2.0), p.goal);
  EXPECT_EQ(r.status, Status::InvalidStart);
  EXPECT_NE(r.message.find("LARM_JOINT1"), std::string::npos) << r.message;
  EXPECT_EQ(planner.plan(p.start, unit(0, -3.0)).status, Status::InvalidGoal);
}

TEST(MotionPlanner, EnclosedGoalTimesOutWithinTheLimit) {
  // Valid inside radius 0.2 around the goal, invalid in the shell 0.2..0.35: unreachable.
  const Vector12 goal = unit(0, 0.8);
  BallValidator validator({{goal, 0.35}}, 0.2);
  const MotionPlanner planner(kLower, kUpper, validator);
  for (auto type : {PlannerType::Rrt, PlannerType::RrtConnect}) {
    MotionPlannerOptions o;
    o.planner = type;
    const double budget = 0.5;
    const auto t0 = std::chrono::steady_clock::now();
    const MotionPlanResult r = planner.plan(unit(0, -0.8), goal, o, Termination(budget));
    const double wall =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    EXPECT_EQ(r.status, Status::Timeout) << to_string(type);
    EXPECT_TRUE(r.path.empty());
    EXPECT_LE(wall, budget + 0.1) << to_string(type);
    EXPECT_GE(wall, budget - 0.01);
  }
}

TEST(MotionPlanner, StopFunctionCancelsPromptly) {
  const Vector12 goal = unit(0, 0.8);
  BallValidator validator({{goal, 0.35}}, 0.2);
  const MotionPlanner planner(kLower, kUpper, validator);
  const auto t0 = std::chrono::steady_clock::now();
  const Termination stop(
      10.0, [&] { return std::chrono::steady_clock::now() - t0 > std::chrono::milliseconds(100); });
  const MotionPlanResult r = planner.plan(unit(0, -0.8), goal, {}, stop);
  EXPECT_EQ(r.status, Status::Cancelled);
  EXPECT_LT(r.total_time, 0.3);
}

TEST(MotionPlanner, CancelFromAnotherThreadEndsThePlan) {
  const Vector12 goal = unit(0, 0.8);
  BallValidator validator({{goal, 0.35}}, 0.2);
  const MotionPlanner planner(kLower, kUpper, validator);
  const Termination termination;  // no budget: only cancel() ends this unreachable goal
  std::thread canceller([termination] {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    termination.cancel();
  });
  const MotionPlanResult r = planner.plan(unit(0, -0.8), goal, {}, termination);
  canceller.join();
  EXPECT_EQ(r.status, Status::Cancelled) << r.message;
  EXPECT_TRUE(r.path.empty());
  EXPECT_EQ(termination.reason(), Status::Cancelled);
}

TEST(MotionPlanner, IterationLimitEndsTheSearch) {
  const Vector12 goal = unit(0, 0.8);
  BallValidator validator({{goal, 0.35}}, 0.2);
  const MotionPlanner planner(kLower, kUpper, validator);
  MotionPlannerOptions o;
  o.max_iterations = 200;
  const MotionPlanResult r = planner.plan(unit(0, -0.8), goal, o, Termination());
  EXPECT_EQ(r.status, Status::Timeout);
  EXPECT_NE(r.message.find("200 iterations"), std::string::npos) << r.message;
}

TEST(MotionPlanner, BadOptionsAreInputErrors) {
  Problem p;
  const MotionPlanner planner(kLower, kUpper, p.validator);
  MotionPlannerOptions o;
  // A spent budget is no input error: the query times out at once.
  EXPECT_EQ(planner.plan(p.start, p.goal, o, Termination(0.0)).status, Status::Timeout);
  o.resolution = -1;
  EXPECT_THROW(planner.plan(p.start, p.goal, o), InputError);
  o = {};
  o.goal_bias = 1.5;
  EXPECT_THROW(planner.plan(p.start, p.goal, o), InputError);
  Vector12 nan_q = p.start;
  nan_q[3] = std::nan("");
  EXPECT_THROW(planner.plan(nan_q, p.goal), InputError);
  EXPECT_THROW(planner_from_string("rrt-connect"), InputError);
  EXPECT_THROW(MotionPlanner(kUpper, kLower, p.validator), InputError);
}

TEST(MotionPlanner, SimplifyNeverLengthensAndKeepsValidity) {
  Problem p;
  const MotionPlanner planner(kLower, kUpper, p.validator);
  // A valid detour around the ball: up in q1, across, down.
  JointPath detour = {p.start, p.start + unit(2, 1.0), p.goal + unit(2, 1.0), p.goal};
  ASSERT_TRUE(check_path(p.validator, detour, 0.02).valid);
  MotionPlannerOptions o;
  const JointPath s = planner.simplify(detour, o, Termination(1.0));
  EXPECT_LE(path_length(s), path_length(detour));
  EXPECT_TRUE(sweep_valid(p.validator, s, o.resolution));
  EXPECT_EQ(s.front(), p.start);
  EXPECT_EQ(s.back(), p.goal);
}

TEST(JointPath, CheckPathAndDensify) {
  Problem p;
  const JointPath line = {p.start, p.goal};
  const PathCheck c = check_path(p.validator, line, 0.02);
  EXPECT_FALSE(c.valid);
  EXPECT_EQ(c.segment, 0);
  EXPECT_NEAR(c.fraction, 0.2, 0.02);  // the ball of radius 0.6 begins at q0 = -0.6
  const JointPath dense = densify(line, 0.02);
  EXPECT_EQ(dense.size(), 101u);
  EXPECT_NEAR(path_length(dense), 2.0, 1e-12);
  EXPECT_EQ(segment_steps(p.start, p.goal, 0.02), 100);
}

TEST(MotionPlanner, ReturnedPathIsDenselyCheckedExactlyOnce) {
  Problem p;
  const RecordingValidator recorder(p.validator);
  const MotionPlanner planner(kLower, kUpper, recorder);
  MotionPlannerOptions o;
  o.seed = 7;
  const MotionPlanResult r = planner.plan(p.start, p.goal, o);
  ASSERT_EQ(r.status, Status::Success) << r.message;
  // The states a dense check of the returned path visits, in its order.
  const RecordingValidator dense(p.validator);
  ASSERT_TRUE(check_path(dense, r.path, o.resolution).valid);
  const auto& log = recorder.log;
  const std::size_t n = dense.log.size();
  ASSERT_GE(log.size(), n);
  // The planner's last queries are that dense check at the configured resolution ...
  EXPECT_TRUE(std::equal(dense.log.begin(), dense.log.end(), log.end() - n));
  // ... and it was not run twice in a row.
  if (log.size() >= 2 * n)
    EXPECT_FALSE(std::equal(dense.log.begin(), dense.log.end(), log.end() - 2 * n));
  EXPECT_EQ(r.validity_checks, static_cast<long>(log.size()));
}

namespace {

/// A wall 8 mrad thick at q0 = 0 below q1 = 0.5: steps of 5 mrad cannot cross it, steps of
/// 20 mrad mostly jump it.
class ThinWallValidator : public StateValidator {
 public:
  bool is_valid(const Vector12& q) const override {
    return !(std::abs(q[0]) < 0.004 && q[1] < 0.5);
  }
};

}  // namespace

TEST(MotionPlanner, CoarseShortcutsCheckFewerStatesAndStayValidAtTheResolution) {
  Problem p;
  const JointPath detour = {p.start, p.start + unit(2, 1.0), p.goal + unit(2, 1.0), p.goal};
  MotionPlannerOptions o;
  o.resolution = 0.005;
  o.seed = 3;
  const auto checks_of = [&](double shortcut_resolution, JointPath& out) {
    const BallValidator v({{Vector12::Zero(), 0.6}, {unit(1, 0.9), 0.3}});
    const MotionPlanner planner(kLower, kUpper, v);
    MotionPlannerOptions oo = o;
    oo.shortcut_resolution = shortcut_resolution;
    out = planner.simplify(detour, oo, Termination(5.0));
    return v.checks();
  };
  JointPath coarse, fine;
  const long coarse_checks = checks_of(0.02, coarse), fine_checks = checks_of(0.005, fine);
  EXPECT_LT(coarse_checks * 2, fine_checks);
  EXPECT_TRUE(sweep_valid(p.validator, coarse, 0.005));
  EXPECT_TRUE(sweep_valid(p.validator, fine, 0.005));
  EXPECT_LE(path_length(coarse), path_length(detour));
}

TEST(MotionPlanner, ShortcutsThatJumpAThinWallAreRedoneAtTheResolution) {
  const ThinWallValidator wall;
  const MotionPlanner planner(kLower, kUpper, wall);
  const Vector12 start = unit(0, -1.0), goal = unit(0, 1.0);
  const JointPath detour = {start, start + unit(1, 1.0), goal + unit(1, 1.0), goal};
  ASSERT_TRUE(sweep_valid(wall, detour, 0.005));
  MotionPlannerOptions o;
  o.seed = 1;
  o.resolution = 0.02;  // shortcuts at 20 mrad alone: the trap is real
  const JointPath jumped = planner.simplify(detour, o, Termination(5.0));
  EXPECT_FALSE(sweep_valid(wall, jumped, 0.005));
  o.resolution = 0.005;  // pre-checked at 20 mrad, then at 5 mrad
  o.shortcut_resolution = 0.02;
  const JointPath kept = planner.simplify(detour, o, Termination(5.0));
  EXPECT_TRUE(sweep_valid(wall, kept, 0.005));
  EXPECT_LT(path_length(kept), path_length(detour));
}

TEST(MotionPlanner, ShortcutResolutionMustBePositive) {
  Problem p;
  const MotionPlanner planner(kLower, kUpper, p.validator);
  MotionPlannerOptions o;
  o.shortcut_resolution = 0.0;
  EXPECT_THROW(planner.plan(p.start, p.goal, o), InputError);
  o.shortcut_resolution = std::nan("");
  EXPECT_THROW(planner.plan(p.start, p.goal, o), InputError);
}
