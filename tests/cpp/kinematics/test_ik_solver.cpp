#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <random>
#include <thread>

#include "dualasm/kinematics/ik_solver.h"

using namespace dualasm;

namespace {

const std::string kProject = DUALASM_SOURCE_DIR "/urdf/nextage_open_2f85.urdf";

class IkSolverTest : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!std::filesystem::exists(kProject)) GTEST_SKIP() << "project URDF not generated";
    model_ = std::make_unique<RobotModel>(RobotModel::from_urdf_file(kProject));
  }
  Vector6 random_q(Arm arm, std::mt19937& rng) const {
    Vector6 q;
    for (int i = 0; i < 6; ++i) {
      std::uniform_real_distribution<double> u(model_->lower_limits(arm)[i],
                                               model_->upper_limits(arm)[i]);
      q[i] = u(rng);
    }
    return q;
  }
  std::unique_ptr<RobotModel> model_;
};

}  // namespace

TEST_F(IkSolverTest, RoundTripWithinToleranceAndLimits) {
  for (Arm arm : {Arm::Right, Arm::Left}) {
    const IkSolver ik(*model_, arm, 5000);
    auto ws = ik.make_workspace();
    std::mt19937 rng(11);
    int solved = 0;
    for (int k = 0; k < 200; ++k) {
      const Eigen::Isometry3d T = model_->fk(arm, random_q(arm, rng));
      const IkResult r = ik.solve(T, nullptr, IkOptions{}, *ws);
      if (!r.ok) continue;
      ++solved;
      EXPECT_TRUE(model_->within_limits(arm, r.q));
      const Eigen::Isometry3d Tr = model_->fk(arm, r.q);
      EXPECT_LT((Tr.translation() - T.translation()).norm(), 1e-5);
      EXPECT_LT(Eigen::AngleAxisd(Tr.linear() * T.linear().transpose()).angle(), 1e-4);
    }
    EXPECT_GE(solved, 196) << to_string(arm);
  }
}

namespace {

/// A target within the arm's wrist bound (so solve() must search) that has no IK: the first
/// of a fixed list of poses around the robot, turned about x or y, that 40 attempts fail on.
/// (A target outside the bound is answered at once.)
Eigen::Isometry3d odd_pose(const RobotModel& model, Arm arm) {
  const IkSolver ik(model, arm, 2000);
  auto ws = ik.make_workspace();
  const WristBound bound = arm_wrist_bound(model, arm);
  IkOptions o;
  o.max_attempts = 40;
  const double side = arm == Arm::Right ? -1.0 : 1.0;
  for (double x : {-0.2, 0.0, 0.2, 0.4})
    for (double z : {-0.25, 0.0, 0.25})
      for (int turn = 0; turn < 4; ++turn) {
        Eigen::Isometry3d T(Eigen::Translation3d(x, side * 0.3, z));
        T.linear() = Eigen::AngleAxisd(M_PI / 2 * (turn + 1), turn % 2 ? Eigen::Vector3d::UnitX()
                                                                       : Eigen::Vector3d::UnitY())
                         .toRotationMatrix();
        if (bound.admits(T) && !ik.solve(T, nullptr, o, *ws).ok) return T;
      }
  ADD_FAILURE() << "no unreachable pose inside the wrist bound in the list";
  return Eigen::Isometry3d::Identity();
}

}  // namespace

TEST_F(IkSolverTest, UnreachableSpendsTheAttemptBudget) {
  const IkSolver ik(*model_, Arm::Right, 2000);
  auto ws = ik.make_workspace();
  IkOptions o;
  o.max_attempts = 40;
  const IkResult odd = ik.solve(odd_pose(*model_, Arm::Right), nullptr, o, *ws);
  ASSERT_FALSE(odd.ok);
  EXPECT_EQ(odd.attempts, o.max_attempts);
  EXPECT_FALSE(odd.stopped);
  // Beyond the reach radius: rejected before any restart, only the caller's seed is tried.
  const Vector6 home = Vector6::Zero();
  const IkResult far = ik.solve(Eigen::Isometry3d(Eigen::Translation3d(2.0, 0, 0)), &home, o, *ws);
  EXPECT_FALSE(far.ok);
  EXPECT_EQ(far.attempts, 1);
}

TEST_F(IkSolverTest, SameAnswerOnABusyMachine) {
  // Issue 14: with a time budget a loaded machine failed targets an idle one solved. The budget
  // is a count of attempts now, so busy-looping threads change nothing, attempts included.
  const IkSolver ik(*model_, Arm::Left, 2000);
  std::mt19937 rng(3);
  std::vector<Eigen::Isometry3d> targets{odd_pose(*model_, Arm::Left)};
  for (int k = 0; k < 40; ++k) targets.push_back(model_->fk(Arm::Left, random_q(Arm::Left, rng)));
  IkOptions o;
  o.seed = 9;
  const auto idle = ik.solve_batch(targets, nullptr, o, 1);
  std::atomic<bool> done{false};
  std::vector<std::thread> hogs;
  const unsigned n_hogs = std::max(2u, std::thread::hardware_concurrency());
  for (unsigned h = 0; h < n_hogs; ++h)
    hogs.emplace_back([&done] {
      volatile unsigned long spin = 0;
      while (!done.load(std::memory_order_relaxed)) spin = spin + 1;
    });
  const auto busy = ik.solve_batch(targets, nullptr, o, 2);
  done = true;
  for (auto& t : hogs) t.join();
  for (std::size_t i = 0; i < targets.size(); ++i) {
    ASSERT_EQ(idle[i].ok, busy[i].ok) << "target " << i;
    EXPECT_EQ(idle[i].q, busy[i].q) << "target " << i;
    EXPECT_EQ(idle[i].attempts, busy[i].attempts) << "target " << i;
    EXPECT_EQ(idle[i].iterations, busy[i].iterations) << "target " << i;
  }
  EXPECT_FALSE(idle[0].ok);  // the unreachable pose spent its whole budget on both runs
  EXPECT_EQ(busy[0].attempts, o.max_attempts);
}

TEST_F(IkSolverTest, TerminationStopsBetweenAttempts) {
  const IkSolver ik(*model_, Arm::Right, 2000);
  auto ws = ik.make_workspace();
  IkOptions o;
  o.max_attempts = 1 << 30;  // hours of work: only the termination can end this
  const Vector6 home = Vector6::Zero();
  // Cancelled before the call: no attempt at all, even from the caller's seed.
  Termination cancelled;
  cancelled.cancel();
  const IkResult r0 = ik.solve(odd_pose(*model_, Arm::Right), &home, o, *ws, cancelled);
  EXPECT_FALSE(r0.ok);
  EXPECT_TRUE(r0.stopped);
  EXPECT_EQ(r0.attempts, 0);
  // Cancelled from another thread while running.
  Termination t;
  std::thread canceller([t] {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    t.cancel();
  });
  const IkResult r1 = ik.solve(odd_pose(*model_, Arm::Right), &home, o, *ws, t);
  canceller.join();
  EXPECT_FALSE(r1.ok);
  EXPECT_TRUE(r1.stopped);
  EXPECT_GE(r1.attempts, 1);
  EXPECT_LT(r1.attempts, o.max_attempts);
  // A time cap works the same way; a batch leaves the targets it did not begin as stopped.
  const std::vector<Eigen::Isometry3d> targets(3, odd_pose(*model_, Arm::Right));
  const auto b = ik.solve_batch(targets, &home, o, 1, nullptr, Termination(0.01));
  for (const auto& r : b) {
    EXPECT_FALSE(r.ok);
    EXPECT_TRUE(r.stopped);
  }
  EXPECT_EQ(b[1].attempts, 0);
  EXPECT_EQ(b[2].attempts, 0);
}

TEST_F(IkSolverTest, SameSeedSameAnswerAndBatchIndependentOfWorkers) {
  const IkSolver ik(*model_, Arm::Left, 2000);
  std::mt19937 rng(5);
  std::vector<Eigen::Isometry3d> targets;
  for (int k = 0; k < 64; ++k) targets.push_back(model_->fk(Arm::Left, random_q(Arm::Left, rng)));
  IkOptions o;
  o.seed = 42;
  const auto a = ik.solve_batch(targets, nullptr, o, 1);
  const auto b = ik.solve_batch(targets, nullptr, o, 2);
  for (std::size_t i = 0; i < targets.size(); ++i) {
    ASSERT_EQ(a[i].ok, b[i].ok);
    EXPECT_EQ(a[i].q, b[i].q);
  }
}

// The wrist bound is exact (every pose the arm reaches lies inside it) and a target outside it
// costs no restart.
TEST_F(IkSolverTest, WristBoundAdmitsEveryReachablePoseAndRejectsTheRestAtOnce) {
  for (Arm arm : {Arm::Right, Arm::Left}) {
    const WristBound bound = arm_wrist_bound(*model_, arm);
    ASSERT_TRUE(std::isfinite(bound.radius));
    std::mt19937 rng(5);
    for (int k = 0; k < 500; ++k)
      EXPECT_TRUE(bound.admits(model_->fk(arm, random_q(arm, rng)))) << to_string(arm) << k;
    // Turned so that its wrist point lies along +x from the TCP, 1 cm beyond the bound.
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = Eigen::Quaterniond::FromTwoVectors(bound.p_tcp_wrist, Eigen::Vector3d::UnitX())
                     .toRotationMatrix();
    T.translation() = bound.shoulder +
                      Eigen::Vector3d::UnitX() * (bound.radius + 0.01 - bound.p_tcp_wrist.norm());
    ASSERT_FALSE(bound.admits(T));
    const IkSolver ik(*model_, arm, 2000);
    auto ws = ik.make_workspace();
    IkOptions o;
    o.max_attempts = 40;
    const IkResult r = ik.solve(T, nullptr, o, *ws);
    EXPECT_FALSE(r.ok);
    EXPECT_LE(r.attempts, 1);
  }
}
