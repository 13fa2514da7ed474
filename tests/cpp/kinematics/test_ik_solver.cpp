#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <random>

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
      IkOptions o;
      o.timeout = 1.0;  // the attempt budget decides, not a loaded machine's clock
      const IkResult r = ik.solve(T, nullptr, o, *ws);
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

TEST_F(IkSolverTest, UnreachableFailsWithinBudget) {
  const IkSolver ik(*model_, Arm::Right, 2000);
  auto ws = ik.make_workspace();
  Eigen::Isometry3d far = Eigen::Isometry3d::Identity();
  far.translation() << 0.3, -0.2, 0.1;
  far.linear() = Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX()).toRotationMatrix();
  // Near the arm but with the hand pointing back into the body: reachable position, odd pose.
  for (const auto& T : {far, Eigen::Isometry3d(Eigen::Translation3d(2.0, 0, 0))}) {
    IkOptions o;
    o.timeout = 0.01;
    o.max_attempts = 100000;
    const auto t0 = std::chrono::steady_clock::now();
    const IkResult r = ik.solve(T, nullptr, o, *ws);
    const double dt = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (!r.ok) EXPECT_LT(dt, o.timeout + 0.005);
  }
  IkOptions o;
  EXPECT_FALSE(ik.solve(Eigen::Isometry3d(Eigen::Translation3d(2.0, 0, 0)), nullptr, o, *ws).ok);
}

TEST_F(IkSolverTest, SameSeedSameAnswerAndBatchIndependentOfWorkers) {
  const IkSolver ik(*model_, Arm::Left, 2000);
  std::mt19937 rng(5);
  std::vector<Eigen::Isometry3d> targets;
  for (int k = 0; k < 64; ++k) targets.push_back(model_->fk(Arm::Left, random_q(Arm::Left, rng)));
  IkOptions o;
  o.seed = 42;
  o.timeout = 1.0;  // answers depend on the seed alone unless the budget runs out
  const auto a = ik.solve_batch(targets, nullptr, o, 1);
  const auto b = ik.solve_batch(targets, nullptr, o, 2);
  for (std::size_t i = 0; i < targets.size(); ++i) {
    ASSERT_EQ(a[i].ok, b[i].ok);
    EXPECT_EQ(a[i].q, b[i].q);
  }
}
