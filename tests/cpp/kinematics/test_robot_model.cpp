#include <gtest/gtest.h>

#include <filesystem>
#include <kdl/chainfksolverpos_recursive.hpp>
#include <random>

#include "dualasm/core/errors.h"
#include "dualasm/kinematics/robot_model.h"

using namespace dualasm;

namespace {

const std::string kReference = DUALASM_SHARED_DIR "/reference/nextage/urdf/NextageOpen.urdf";
const std::string kProject = DUALASM_SOURCE_DIR "/urdf/nextage_open_2f85.urdf";

RobotModelOptions reference_options() {
  RobotModelOptions o;
  o.tip_links = {"RARM_JOINT5_Link", "LARM_JOINT5_Link"};
  o.package_dirs = {DUALASM_SHARED_DIR "/reference/nextage"};
  return o;
}

// A planar two-arm toy: analytic FK is easy to write down.
std::string toy_urdf(const std::string& limit = "lower=\"-3\" upper=\"3\"") {
  std::string arms;
  for (const std::string side : {"R", "L"}) {
    const std::string y = side == "R" ? "-0.2" : "0.2";
    std::string parent = "base";
    for (int j = 0; j < 6; ++j) {
      const std::string link = side + std::to_string(j);
      const std::string xyz = j == 0 ? "0 " + y + " 0" : "0.1 0 0";
      arms += "<link name=\"" + link + "\"/><joint name=\"" + side + "J" + std::to_string(j) +
              "\" type=\"revolute\"><parent link=\"" + parent + "\"/><child link=\"" + link +
              "\"/><origin xyz=\"" + xyz + "\"/><axis xyz=\"0 0 1\"/><limit " + limit +
              " velocity=\"1\" effort=\"1\"/></joint>";
      parent = link;
    }
    arms += "<link name=\"" + side + "TCP\"/><joint name=\"" + side +
            "T\" type=\"fixed\"><parent link=\"" + parent + "\"/><child link=\"" + side +
            "TCP\"/><origin xyz=\"0.1 0 0\"/></joint>";
  }
  return "<robot name=\"toy\"><link name=\"base\"/>" + arms + "</robot>";
}

RobotModelOptions toy_options() {
  RobotModelOptions o;
  o.base_link = "base";
  o.tip_links = {"RTCP", "LTCP"};
  return o;
}

}  // namespace

TEST(RobotModel, PlanarToyMatchesAnalyticFk) {
  const auto m = RobotModel::from_urdf_string(toy_urdf(), toy_options(), "toy");
  Vector6 q;
  q << 0.1, -0.2, 0.3, 0.4, -0.5, 0.6;
  double angle = 0, x = 0, y = -0.2;
  for (int j = 0; j < 6; ++j) {
    angle += q[j];
    x += 0.1 * std::cos(angle);
    y += 0.1 * std::sin(angle);
  }
  const Eigen::Isometry3d T = m.fk(Arm::Right, q);
  EXPECT_NEAR(T.translation().x(), x, 1e-12);
  EXPECT_NEAR(T.translation().y(), y, 1e-12);
  EXPECT_NEAR(Eigen::AngleAxisd(T.linear()).angle(), std::abs(std::remainder(angle, 2 * M_PI)),
              1e-12);
}

TEST(RobotModel, LinkPosesAgreeWithFkAndChain) {
  const auto m = RobotModel::from_urdf_string(toy_urdf(), toy_options(), "toy");
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-3, 3);
  std::vector<Eigen::Isometry3d> poses;
  for (int k = 0; k < 100; ++k) {
    Vector12 q12;
    for (int i = 0; i < 12; ++i) q12[i] = u(rng);
    m.link_poses(q12, poses);
    for (Arm arm : {Arm::Right, Arm::Left}) {
      const Eigen::Isometry3d a = poses[m.link_index(m.tip_link(arm))];
      const Eigen::Isometry3d b = m.fk(arm, q12.segment<6>(arm_offset(arm)));
      EXPECT_LT((a.matrix() - b.matrix()).cwiseAbs().maxCoeff(), 1e-12);
    }
  }
}

TEST(RobotModel, InvertedLimitIsRejectedWithJointName) {
  try {
    RobotModel::from_urdf_string(toy_urdf("lower=\"1\" upper=\"-1\""), toy_options(), "toy.urdf");
    FAIL() << "expected UrdfError";
  } catch (const UrdfError& e) {
    EXPECT_NE(std::string(e.what()).find("toy.urdf"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("inverted"), std::string::npos) << e.what();
  }
}

TEST(RobotModel, MalformedXmlNamesTheSource) {
  try {
    RobotModel::from_urdf_string("<robot name='x'><link name='a'>", toy_options(), "broken.urdf");
    FAIL() << "expected UrdfError";
  } catch (const UrdfError& e) {
    EXPECT_NE(std::string(e.what()).find("broken.urdf"), std::string::npos) << e.what();
  }
}

TEST(RobotModel, UnknownTipLinkSuggestsNames) {
  auto o = toy_options();
  o.tip_links = {"RTCP", "ltcp"};
  try {
    RobotModel::from_urdf_string(toy_urdf(), o, "toy");
    FAIL() << "expected UrdfError";
  } catch (const UrdfError& e) {
    EXPECT_NE(std::string(e.what()).find("LTCP"), std::string::npos) << e.what();
  }
}

TEST(RobotModel, MissingFileIsAnError) {
  EXPECT_THROW(RobotModel::from_urdf_file("/nonexistent/robot.urdf"), UrdfError);
}

TEST(RobotModel, ReferenceNextageLoadsWithPackageMeshes) {
  if (!std::filesystem::exists(kReference)) GTEST_SKIP() << "../shared/reference is absent";
  const auto m = RobotModel::from_urdf_file(kReference, reference_options());
  EXPECT_EQ(m.joint_names(Arm::Right).front(), "RARM_JOINT0");
  EXPECT_EQ(m.joint_names(Arm::Left).back(), "LARM_JOINT5");
  const auto& waist = m.links()[m.link_index("WAIST")];
  ASSERT_EQ(waist.collision.size(), 1u);
  EXPECT_TRUE(std::filesystem::exists(waist.collision[0].mesh_path));
}

TEST(RobotModel, ProjectModelHasReferenceFlangeKinematics) {
  if (!std::filesystem::exists(kReference)) GTEST_SKIP() << "../shared/reference is absent";
  if (!std::filesystem::exists(kProject)) GTEST_SKIP() << "project URDF not generated";
  const auto ref = RobotModel::from_urdf_file(kReference, reference_options());
  const auto own = RobotModel::from_urdf_file(kProject);
  std::mt19937 rng(7);
  std::vector<Eigen::Isometry3d> a, b;
  for (int k = 0; k < 1000; ++k) {
    Vector12 q;
    for (Arm arm : {Arm::Right, Arm::Left})
      for (int i = 0; i < 6; ++i) {
        std::uniform_real_distribution<double> u(ref.lower_limits(arm)[i],
                                                 ref.upper_limits(arm)[i]);
        q[arm_offset(arm) + i] = u(rng);
      }
    for (const char* link : {"RARM_JOINT5_Link", "LARM_JOINT5_Link"}) {
      const Eigen::Isometry3d Ta = ref.link_pose(link, q), Tb = own.link_pose(link, q);
      ASSERT_LT((Ta.matrix() - Tb.matrix()).cwiseAbs().maxCoeff(), 1e-9) << link;
    }
  }
}

namespace {

Eigen::Isometry3d offset(double x, double y, double z, double yaw) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() << x, y, z;
  T.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  return T;
}

Eigen::Isometry3d chain_fk(const KDL::Chain& chain, const Vector6& q) {
  KDL::ChainFkSolverPos_recursive fk(chain);
  KDL::JntArray jq(6);
  for (int i = 0; i < 6; ++i) jq(i) = q[i];
  KDL::Frame F;
  fk.JntToCart(jq, F);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  for (int r = 0; r < 3; ++r) {
    T.translation()[r] = F.p[r];
    for (int c = 0; c < 3; ++c) T.linear()(r, c) = F.M(r, c);
  }
  return T;
}

}  // namespace

// The toy's RTCP/LTCP sit 0.1 m along x of the last links: a model whose tips are those links
// with that offset as T_tip_tcp (and a yaw on top) must put its TCP where the URDF's own
// fixed TCP joint does, in FK, the KDL chain and link_poses alike.
TEST(RobotModel, TcpOffsetBelowTheTipMatchesTheUrdfsOwnTcp) {
  const auto own = RobotModel::from_urdf_string(toy_urdf(), toy_options(), "toy");
  auto o = toy_options();
  o.tip_links = {"R5", "L5"};
  o.T_tip_tcp = {offset(0.1, 0, 0, 0.3), offset(0.1, 0, 0, 0.3)};
  const auto m = RobotModel::from_urdf_string(toy_urdf(), o, "toy");
  EXPECT_EQ(m.tip_link(Arm::Right), "R5");
  EXPECT_EQ(m.tcp_link(Arm::Right), "R5_tcp");
  EXPECT_EQ(m.tcp_link(Arm::Left), "L5_tcp");
  EXPECT_EQ(m.links().size(), own.links().size() + 2);
  EXPECT_EQ(m.link_arm(m.link_index("L5_tcp")), arm_index(Arm::Left));
  EXPECT_TRUE(m.links()[m.link_index("R5_tcp")].collision.empty());
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-3, 3);
  std::vector<Eigen::Isometry3d> poses;
  const Eigen::Isometry3d yaw = offset(0, 0, 0, 0.3);
  for (int k = 0; k < 50; ++k) {
    Vector12 q12;
    for (int i = 0; i < 12; ++i) q12[i] = u(rng);
    m.link_poses(q12, poses);
    for (Arm arm : {Arm::Right, Arm::Left}) {
      const Vector6 q = q12.segment<6>(arm_offset(arm));
      const Eigen::Isometry3d want = own.fk(arm, q) * yaw;
      const auto near = [&](const Eigen::Isometry3d& T) {
        return (T.matrix() - want.matrix()).cwiseAbs().maxCoeff();
      };
      EXPECT_LT(near(m.fk(arm, q)), 1e-12);
      EXPECT_LT(near(chain_fk(m.chain(arm), q)), 1e-12);
      EXPECT_LT(near(poses[m.link_index(m.tcp_link(arm))]), 1e-12);
    }
  }
}

TEST(RobotModel, IdentityTcpOffsetAddsNoLink) {
  const auto own = RobotModel::from_urdf_string(toy_urdf(), toy_options(), "toy");
  EXPECT_EQ(own.tcp_link(Arm::Right), "RTCP");
  EXPECT_TRUE(own.T_tip_tcp(Arm::Left).matrix().isIdentity(0.0));
}

TEST(RobotModel, TcpOffsetThatIsNotRigidIsAnInputError) {
  for (int bad = 0; bad < 2; ++bad) {
    auto o = toy_options();
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    if (bad == 0) T.linear() *= 2.0;                   // scaled
    if (bad == 1) T.translation().x() = std::nan("");  // not finite
    o.T_tip_tcp[1] = T;
    try {
      RobotModel::from_urdf_string(toy_urdf(), o, "toy");
      FAIL() << "expected InputError";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("left arm (tcp)"), std::string::npos) << e.what();
    }
  }
}

// The public description ends at the flanges; with the project model's flange → TCP offset
// as T_tip_tcp its TCP is the project model's RARM_TCP / LARM_TCP.
TEST(RobotModel, ReferenceNextageWithTcpOffsetHasTheProjectTcp) {
  if (!std::filesystem::exists(kReference)) GTEST_SKIP() << "../shared/reference is absent";
  const auto own = RobotModel::from_urdf_file(kProject);
  auto o = reference_options();
  const Vector12 zero = Vector12::Zero();
  for (Arm arm : {Arm::Right, Arm::Left}) {
    const std::string flange = arm == Arm::Right ? "RARM_JOINT5_Link" : "LARM_JOINT5_Link";
    o.T_tip_tcp[arm_index(arm)] =
        own.link_pose(flange, zero).inverse() * own.link_pose(own.tcp_link(arm), zero);
  }
  const auto ref = RobotModel::from_urdf_file(kReference, o);
  std::mt19937 rng(11);
  for (int k = 0; k < 200; ++k)
    for (Arm arm : {Arm::Right, Arm::Left}) {
      Vector6 q;
      for (int i = 0; i < 6; ++i)
        q[i] = std::uniform_real_distribution<double>(ref.lower_limits(arm)[i],
                                                      ref.upper_limits(arm)[i])(rng);
      const Eigen::Isometry3d a = ref.fk(arm, q), b = own.fk(arm, q);
      ASSERT_LT((a.matrix() - b.matrix()).cwiseAbs().maxCoeff(), 1e-9);
    }
}
