#include <gtest/gtest.h>

#include <filesystem>
#include <limits>

#include "dualasm/core/errors.h"
#include "dualasm/planning/straight_line.h"

using namespace dualasm;

namespace {

const std::string kUrdf = DUALASM_SOURCE_DIR "/urdf/nextage_open_2f85.urdf";

/// A real check on the robot: spheres at the link origins against an axis-aligned box.
class LinkSpheresVsBox : public StateValidator {
 public:
  LinkSpheresVsBox(const RobotModel& model, Eigen::Vector3d lo, Eigen::Vector3d hi, double radius)
      : model_(model), lo_(lo), hi_(hi), radius_(radius) {}
  bool is_valid(const Vector12& q) const override { return describe_collision(q).empty(); }
  std::vector<CollisionPair> describe_collision(const Vector12& q) const override {
    std::vector<Eigen::Isometry3d> poses;
    model_.link_poses(q, poses);
    std::vector<CollisionPair> out;
    for (std::size_t i = 0; i < poses.size(); ++i) {
      if (model_.link_arm(static_cast<int>(i)) < 0) continue;
      const Eigen::Vector3d p = poses[i].translation();
      const Eigen::Vector3d c = p.cwiseMax(lo_).cwiseMin(hi_);
      if ((p - c).norm() < radius_) out.emplace_back(model_.links()[i].name, "box");
    }
    return out;
  }

 private:
  const RobotModel& model_;
  Eigen::Vector3d lo_, hi_;
  double radius_;
};

Vector12 initial_pose() {
  const double d[12] = {-0.6, 0, -100, 15.2, 9.4, 3.2, 0.6, 0, -100, -15.2, 9.4, -3.2};
  Vector12 q;
  for (int i = 0; i < 12; ++i) q[i] = d[i] * M_PI / 180.0;
  return q;
}

class StraightLineTest : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!std::filesystem::exists(kUrdf)) GTEST_SKIP() << "project URDF missing";
    model_ = std::make_unique<RobotModel>(RobotModel::from_urdf_file(kUrdf));
    right_ = std::make_unique<IkSolver>(*model_, Arm::Right, 5000);
    left_ = std::make_unique<IkSolver>(*model_, Arm::Left, 5000);
  }
  std::array<const IkSolver*, 2> ik() const { return {right_.get(), left_.get()}; }
  std::unique_ptr<RobotModel> model_;
  std::unique_ptr<IkSolver> right_, left_;
};

}  // namespace

TEST_F(StraightLineTest, BothTcpsStayOnTheirLines) {
  const LinkSpheresVsBox free_space(*model_, Eigen::Vector3d(5, 5, 5), Eigen::Vector3d(6, 6, 6),
                                    0.01);
  const Vector12 q0 = initial_pose();
  const std::array<Eigen::Vector3d, 2> d = {Eigen::Vector3d(0.05, 0, -0.08),
                                            Eigen::Vector3d(0, 0, 0.1)};
  StraightLineOptions o;
  const StraightLineResult r = plan_straight_line(ik(), free_space, q0, d, o);
  ASSERT_EQ(r.status, Status::Success) << r.message;
  EXPECT_EQ(r.path.front(), q0);
  EXPECT_LE(r.max_line_error, o.line_tolerance);
  for (Arm arm : {Arm::Right, Arm::Left}) {
    const int a = arm_index(arm), off = arm_offset(arm);
    const Eigen::Isometry3d T0 = model_->fk(arm, q0.segment<6>(off));
    const Eigen::Vector3d p0 = T0.translation(), p1 = p0 + d[a];
    const Eigen::Isometry3d Tend = model_->fk(arm, r.path.back().segment<6>(off));
    EXPECT_LT((Tend.translation() - p1).norm(), 1e-5) << to_string(arm);
    // Dense independent check: 10 states per segment, distance to the line, fixed orientation.
    for (std::size_t s = 0; s + 1 < r.path.size(); ++s) {
      const Vector12 dq = r.path[s + 1] - r.path[s];
      EXPECT_LE(dq.cwiseAbs().maxCoeff(), o.max_joint_step);
      for (int i = 0; i <= 10; ++i) {
        const Vector12 q = r.path[s] + dq * (i / 10.0);
        const Eigen::Isometry3d T = model_->fk(arm, q.segment<6>(off));
        const Eigen::Vector3d u = (p1 - p0).normalized();
        const Eigen::Vector3d e = (T.translation() - p0) - u.dot(T.translation() - p0) * u;
        EXPECT_LT(e.norm(), o.line_tolerance) << to_string(arm);
        EXPECT_LT(Eigen::AngleAxisd(T.linear() * T0.linear().transpose()).angle(), 1e-3);
      }
    }
  }
}

TEST_F(StraightLineTest, HoldingArmDoesNotMove) {
  const LinkSpheresVsBox free_space(*model_, Eigen::Vector3d(5, 5, 5), Eigen::Vector3d(6, 6, 6),
                                    0.01);
  const Vector12 q0 = initial_pose();
  const StraightLineResult r = plan_straight_line(
      ik(), free_space, q0, {Eigen::Vector3d::Zero(), Eigen::Vector3d(0.0, 0.0, 0.05)});
  ASSERT_EQ(r.status, Status::Success) << r.message;
  for (const auto& q : r.path) EXPECT_EQ(q.head<6>(), q0.head<6>());
}

TEST_F(StraightLineTest, CollisionOnTheLineIsInfeasibleAndNamed) {
  const Vector12 q0 = initial_pose();
  const Eigen::Vector3d p = model_->fk(Arm::Left, q0.tail<6>()).translation();
  // A box 5 cm above the left TCP: lifting it by 10 cm hits the box.
  const LinkSpheresVsBox box(*model_, p + Eigen::Vector3d(-0.1, -0.1, 0.05),
                             p + Eigen::Vector3d(0.1, 0.1, 0.07), 0.005);
  ASSERT_TRUE(box.is_valid(q0));
  const StraightLineResult r =
      plan_straight_line(ik(), box, q0, {Eigen::Vector3d::Zero(), Eigen::Vector3d(0, 0, 0.1)});
  EXPECT_EQ(r.status, Status::Infeasible);
  ASSERT_FALSE(r.colliding_pairs.empty());
  EXPECT_EQ(r.colliding_pairs[0].second, "box");
  EXPECT_NE(r.message.find("LARM_TCP"), std::string::npos) << r.message;
}

TEST_F(StraightLineTest, UnreachableLineIsInfeasible) {
  const LinkSpheresVsBox free_space(*model_, Eigen::Vector3d(5, 5, 5), Eigen::Vector3d(6, 6, 6),
                                    0.01);
  const StraightLineResult r = plan_straight_line(
      ik(), free_space, initial_pose(), {Eigen::Vector3d(2.0, 0, 0), Eigen::Vector3d::Zero()});
  EXPECT_EQ(r.status, Status::Infeasible);
  EXPECT_NE(r.message.find("right arm"), std::string::npos) << r.message;
}

TEST_F(StraightLineTest, BadOptionsAreInputErrors) {
  const LinkSpheresVsBox free_space(*model_, Eigen::Vector3d(5, 5, 5), Eigen::Vector3d(6, 6, 6),
                                    0.01);
  StraightLineOptions o;
  o.step = 0;
  EXPECT_THROW(plan_straight_line(ik(), free_space, initial_pose(),
                                  {Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()}, o),
               InputError);
  EXPECT_THROW(plan_straight_line({left_.get(), right_.get()}, free_space, initial_pose(),
                                  {Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()}),
               InputError);
}

TEST_F(StraightLineTest, TerminationStopsTheLine) {
  const LinkSpheresVsBox free_space(*model_, Eigen::Vector3d(5, 5, 5), Eigen::Vector3d(6, 6, 6),
                                    0.01);
  const std::array<Eigen::Vector3d, 2> d = {Eigen::Vector3d(0, 0, 0.1), Eigen::Vector3d::Zero()};
  const Termination cancelled;
  cancelled.cancel();
  const StraightLineResult c =
      plan_straight_line(ik(), free_space, initial_pose(), d, {}, cancelled);
  EXPECT_EQ(c.status, Status::Cancelled) << c.message;
  EXPECT_EQ(c.path.size(), 1u);  // the start only: no waypoint was solved
  const StraightLineResult t =
      plan_straight_line(ik(), free_space, initial_pose(), d, {}, Termination(0.0));
  EXPECT_EQ(t.status, Status::Timeout) << t.message;
  // A line stopped half way by a stop function: fewer waypoints than the whole line.
  const StraightLineResult whole = plan_straight_line(ik(), free_space, initial_pose(), d);
  ASSERT_EQ(whole.status, Status::Success) << whole.message;
  int polls = 0;
  const Termination half(std::numeric_limits<double>::infinity(),
                         [&] { return ++polls > static_cast<int>(whole.path.size()) / 2; });
  const StraightLineResult h = plan_straight_line(ik(), free_space, initial_pose(), d, {}, half);
  EXPECT_EQ(h.status, Status::Cancelled) << h.message;
  EXPECT_LT(h.path.size(), whole.path.size());
}
