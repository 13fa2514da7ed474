// Regression tests for issue 14: URDF joint limits and <collision> elements that used to crash
// the IK seed table or silently drop collision shapes.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>

#include "dualasm/core/errors.h"
#include "dualasm/core/xml_depth.h"
#include "dualasm/kinematics/ik_solver.h"
#include "dualasm/kinematics/robot_model.h"

using namespace dualasm;
namespace fs = std::filesystem;

namespace {

/// What to change in the toy robot: one right-arm joint's type and <limit>, and extra
/// <collision> elements on one right-arm link.
struct ToySpec {
  std::string joint = "RJ2";  ///< the joint that gets `type` and `limit`
  std::string type = "revolute";
  std::string limit = "lower=\"-3\" upper=\"3\"";
  std::string link = "R3";  ///< the link that gets `collisions`
  std::string collisions;   ///< raw XML placed inside <link name="R3">
};

/// Base link and two 6-joint spatial arms (axes z y y x y x), each ending in a TCP link.
/// Every arm link carries one 0.03 m sphere, R3 also `spec.collisions`.
std::string toy_urdf(const ToySpec& spec = {}) {
  const char* axes[6] = {"0 0 1", "0 1 0", "0 1 0", "1 0 0", "0 1 0", "1 0 0"};
  std::string xml = "<robot name=\"toy\"><link name=\"base\"/>";
  for (const std::string side : {"R", "L"}) {
    const std::string y = side == "R" ? "-0.3" : "0.3";
    std::string parent = "base";
    for (int j = 0; j < 6; ++j) {
      const std::string link = side + std::to_string(j);
      const std::string joint = side + "J" + std::to_string(j);
      const std::string xyz = j == 0 ? "0 " + y + " 0.2" : "0.12 0 0.02";
      const bool special = joint == spec.joint;
      const std::string type = special ? spec.type : "revolute";
      const std::string limit = special ? spec.limit : "lower=\"-3\" upper=\"3\"";
      xml += "<link name=\"" + link +
             "\"><collision><geometry><sphere radius=\"0.03\"/></geometry></collision>" +
             (link == spec.link ? spec.collisions : "") + "</link>";
      xml += "<joint name=\"" + joint + "\" type=\"" + type + "\"><parent link=\"" + parent +
             "\"/><child link=\"" + link + "\"/><origin xyz=\"" + xyz + "\"/><axis xyz=\"" +
             axes[j] + "\"/>";
      if (!limit.empty()) xml += "<limit " + limit + " velocity=\"1\" effort=\"1\"/>";
      xml += "</joint>";
      parent = link;
    }
    xml += "<link name=\"" + side + "TCP\"/><joint name=\"" + side +
           "T\" type=\"fixed\"><parent link=\"" + parent + "\"/><child link=\"" + side +
           "TCP\"/><origin xyz=\"0.1 0 0\"/></joint>";
  }
  return xml + "</robot>";
}

RobotModelOptions toy_options() {
  RobotModelOptions o;
  o.base_link = "base";
  o.tip_links = {"RTCP", "LTCP"};
  return o;
}

/// Writes the URDF to a fresh temp file named after the running test and returns its path.
std::string write_urdf(const std::string& xml, const std::string& tag = "") {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  const fs::path dir = fs::path(::testing::TempDir()) / "dualasm_urdf_hardening";
  fs::create_directories(dir);
  const fs::path path =
      dir / (std::string(info->test_suite_name()) + "." + info->name() + tag + ".urdf");
  std::ofstream(path) << xml;
  return path.string();
}

RobotModel load(const ToySpec& spec, const std::string& tag = "") {
  return RobotModel::from_urdf_file(write_urdf(toy_urdf(spec), tag), toy_options());
}

/// The UrdfError message of loading `spec`, or "" (with a test failure) when it loads.
std::string load_error(const ToySpec& spec, const std::string& tag = "") {
  try {
    load(spec, tag);
  } catch (const UrdfError& e) {
    return e.what();
  }
  ADD_FAILURE() << "expected a UrdfError for " << spec.joint << " " << spec.limit << " "
                << spec.collisions;
  return "";
}

#define EXPECT_MENTIONS(message, text)               \
  EXPECT_NE((message).find(text), std::string::npos) \
      << "missing \"" << (text) << "\" in: " << (message)

ToySpec with_collision(const std::string& xml) {
  ToySpec s;
  s.collisions = xml;
  return s;
}

const std::string kGoodBox =
    "<collision name=\"after\"><origin xyz=\"0.05 0 0\"/>"
    "<geometry><box size=\"0.1 0.04 0.02\"/></geometry></collision>";

}  // namespace

// ---------------------------------------------------------------------------------------------
// Item 1: joint limits.

TEST(UrdfLimits, OverflowingSpanIsRejectedAtLoadNamingJointAndValues) {
  for (const std::string type : {"revolute", "prismatic"}) {
    ToySpec s;
    s.type = type;
    s.limit = "lower=\"-1e308\" upper=\"1e308\"";
    const std::string msg = load_error(s, type);
    EXPECT_MENTIONS(msg, "RJ2");
    EXPECT_MENTIONS(msg, "1e+308");
    EXPECT_MENTIONS(msg, ".urdf");
  }
}

TEST(UrdfLimits, NonFiniteLimitTextIsAUrdfError) {
  for (const std::string limit : {"lower=\"-inf\" upper=\"1\"", "lower=\"nan\" upper=\"1\"",
                                  "lower=\"-1e400\" upper=\"1\""}) {
    ToySpec s;
    s.limit = limit;
    EXPECT_THROW(load(s), UrdfError) << limit;
  }
}

TEST(UrdfLimits, InvertedLimitNamesJointAndValues) {
  ToySpec s;
  s.limit = "lower=\"2\" upper=\"-2\"";
  const std::string msg = load_error(s);
  EXPECT_MENTIONS(msg, "RJ2");
  EXPECT_MENTIONS(msg, "inverted");
}

// ±30 m gave std::bad_alloc, ±1e3 m a std::length_error (vector max_size), when the seed grid
// was sized from the span of the table's TCP positions.
TEST(UrdfLimits, HugePrismaticSpansBuildABoundedSeedTable) {
  for (const std::string limit : {"lower=\"-30\" upper=\"30\"", "lower=\"-1e3\" upper=\"1e3\"",
                                  "lower=\"-1e300\" upper=\"1e300\""}) {
    SCOPED_TRACE(limit);
    ToySpec s;
    s.type = "prismatic";
    s.limit = limit;
    const RobotModel m = load(s);
    std::unique_ptr<IkSolver> ik;
    ASSERT_NO_THROW(ik = std::make_unique<IkSolver>(m, Arm::Right, 5000));
    ASSERT_EQ(ik->table_size(), 5000);
    for (int i = 0; i < ik->table_size(); ++i)
      ASSERT_TRUE(m.within_limits(Arm::Right, ik->table_q(i))) << i;
    // A target near the home pose is still solved from a nearby seed.
    auto ws = ik->make_workspace();
    Vector6 q;
    q << 0.3, -0.4, 0.5, 0.2, -0.3, 0.1;
    const Eigen::Isometry3d T = m.fk(Arm::Right, q);
    const Vector6 seed = q + Vector6::Constant(0.05);
    const IkResult r = ik->solve(T, &seed, IkOptions{}, *ws);
    EXPECT_TRUE(r.ok);
    for (const int i : ik->nearest_seeds(T, 6)) EXPECT_LT(i, ik->table_size());
  }
}

// Revolute limits far beyond a turn: the seed table samples a 4π window inside them, so the
// table stays useful (FK is 2π-periodic) and the solver finds targets without a seed.
TEST(UrdfLimits, HugeRevoluteSpansSeedWithinAFullTurnEachSide) {
  for (const std::string limit :
       {"lower=\"-1e6\" upper=\"1e6\"", "lower=\"-1e300\" upper=\"1e300\"",
        "lower=\"100\" upper=\"1e300\""}) {
    SCOPED_TRACE(limit);
    ToySpec s;
    s.limit = limit;
    const RobotModel m = load(s);
    const IkSolver ik(m, Arm::Right, 5000);
    const double lo = m.lower_limits(Arm::Right)[2], hi = m.upper_limits(Arm::Right)[2];
    const double centre = std::min(std::max(0.0, lo), hi);
    for (int i = 0; i < ik.table_size(); ++i) {
      const double q2 = ik.table_q(i)[2];
      ASSERT_GE(q2, std::max(lo, centre - 2 * M_PI)) << i;
      ASSERT_LE(q2, std::min(hi, centre + 2 * M_PI)) << i;
      ASSERT_TRUE(m.within_limits(Arm::Right, ik.table_q(i))) << i;
    }
    auto ws = ik.make_workspace();
    std::mt19937 rng(5);
    std::uniform_real_distribution<double> u(-2.5, 2.5);
    int solved = 0;
    for (int k = 0; k < 40; ++k) {
      Vector6 q;
      for (int i = 0; i < 6; ++i) q[i] = u(rng);
      q[2] += centre;
      const Eigen::Isometry3d T = m.fk(Arm::Right, q);
      IkOptions o;
      o.max_attempts = 200;
      const IkResult r = ik.solve(T, nullptr, o, *ws);
      if (!r.ok) continue;
      ++solved;
      EXPECT_TRUE(m.within_limits(Arm::Right, r.q));
      EXPECT_LT((m.fk(Arm::Right, r.q).translation() - T.translation()).norm(), 1e-5);
    }
    EXPECT_GE(solved, 30);
  }
}

TEST(UrdfLimits, ContinuousArmJointUsesPlusMinusPi) {
  ToySpec s;
  s.type = "continuous";
  s.limit = "";
  const RobotModel m = load(s);
  EXPECT_DOUBLE_EQ(m.lower_limits(Arm::Right)[2], -M_PI);
  EXPECT_DOUBLE_EQ(m.upper_limits(Arm::Right)[2], M_PI);
  EXPECT_NO_THROW(IkSolver(m, Arm::Right, 1000));
}

TEST(UrdfLimits, FarAndNonFiniteTargetsFindNoSeedsOutsideTheGrid) {
  const RobotModel m = load({});
  const IkSolver ik(m, Arm::Right, 2000);
  for (const double x : {1e12, -1e12, 1e300, std::nan("")}) {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.translation() << x, 0.0, 0.0;
    for (const int i : ik.nearest_seeds(T, 6)) {
      EXPECT_GE(i, 0);
      EXPECT_LT(i, ik.table_size());
    }
  }
}

// ---------------------------------------------------------------------------------------------
// Item 2: <collision> elements. urdfdom stops reading a link's collisions at the first one it
// cannot parse, keeps the earlier ones and reports only to the console.

TEST(UrdfCollision, ValidCollisionsAreAllKeptInOrder) {
  const RobotModel m = load(
      with_collision("<collision name=\"cyl\"><origin xyz=\"0 0 0.1\" rpy=\"0 1.5707963 0\"/>"
                     "<geometry><cylinder radius=\"0.02\" length=\"0.2\"/></geometry></collision>" +
                     kGoodBox));
  const auto& c = m.links()[m.link_index("R3")].collision;
  ASSERT_EQ(c.size(), 3u);
  EXPECT_EQ(c[0].kind, LinkGeometry::Kind::Sphere);
  EXPECT_EQ(c[1].kind, LinkGeometry::Kind::Cylinder);
  EXPECT_DOUBLE_EQ(c[1].radius, 0.02);
  EXPECT_DOUBLE_EQ(c[1].length, 0.2);
  EXPECT_EQ(c[2].kind, LinkGeometry::Kind::Box);
  EXPECT_TRUE(c[2].box_size.isApprox(Eigen::Vector3d(0.1, 0.04, 0.02)));
  EXPECT_TRUE(c[2].T_link_geom.translation().isApprox(Eigen::Vector3d(0.05, 0, 0)));
}

struct BadCollision {
  const char* what;
  std::string xml;
  std::string bad_value;  ///< must appear in the message
};

TEST(UrdfCollision, MalformedCollisionIsAUrdfErrorNamingFileLinkIndexAndValue) {
  const std::vector<BadCollision> cases = {
      {"nan box size",
       "<collision name=\"bad\"><geometry><box size=\"nan 0.1 0.1\"/></geometry>"
       "</collision>",
       "nan 0.1 0.1"},
      {"inf box size",
       "<collision name=\"bad\"><geometry><box size=\"0.1 inf 0.1\"/></geometry>"
       "</collision>",
       "0.1 inf 0.1"},
      {"overflowing box size",
       "<collision name=\"bad\"><geometry><box size=\"1e400 0.1 0.1\"/></geometry></collision>",
       "1e400"},
      {"two-component box size",
       "<collision name=\"bad\"><geometry><box size=\"0.1 0.1\"/></geometry></collision>",
       "0.1 0.1"},
      {"negative box size",
       "<collision name=\"bad\"><geometry><box size=\"0.1 -0.2 0.1\"/></geometry></collision>",
       "-0.2"},
      {"nan origin xyz",
       "<collision name=\"bad\"><origin xyz=\"nan 0 0\"/><geometry><box size=\"0.1 0.1 0.1\"/>"
       "</geometry></collision>",
       "nan 0 0"},
      {"inf origin rpy",
       "<collision name=\"bad\"><origin xyz=\"0 0 0\" rpy=\"0 inf 0\"/><geometry><sphere "
       "radius=\"0.1\"/></geometry></collision>",
       "0 inf 0"},
      {"nan mesh scale",
       "<collision name=\"bad\"><geometry><mesh filename=\"part.stl\" scale=\"nan 1 1\"/>"
       "</geometry></collision>",
       "nan 1 1"},
      {"zero mesh scale",
       "<collision name=\"bad\"><geometry><mesh filename=\"part.stl\" scale=\"1 0 1\"/>"
       "</geometry></collision>",
       "1 0 1"},
      {"empty geometry", "<collision name=\"bad\"><geometry></geometry></collision>", "<geometry>"},
      {"no geometry", "<collision name=\"bad\"></collision>", "<geometry>"},
      {"unknown shape",
       "<collision name=\"bad\"><geometry><capsule radius=\"0.1\" length=\"0.2\"/></geometry>"
       "</collision>",
       "capsule"},
      {"negative cylinder radius",
       "<collision name=\"bad\"><geometry><cylinder radius=\"-0.02\" length=\"0.2\"/></geometry>"
       "</collision>",
       "-0.02"},
      {"negative cylinder length",
       "<collision name=\"bad\"><geometry><cylinder radius=\"0.02\" length=\"-0.2\"/></geometry>"
       "</collision>",
       "-0.2"},
      {"nan cylinder radius",
       "<collision name=\"bad\"><geometry><cylinder radius=\"nan\" length=\"0.2\"/></geometry>"
       "</collision>",
       "nan"},
      {"inf sphere radius",
       "<collision name=\"bad\"><geometry><sphere radius=\"inf\"/></geometry></collision>", "inf"},
      {"negative sphere radius",
       "<collision name=\"bad\"><geometry><sphere radius=\"-1\"/></geometry></collision>", "-1"},
      {"box without size", "<collision name=\"bad\"><geometry><box/></geometry></collision>",
       "size"},
  };
  int k = 0;
  for (const auto& c : cases) {
    SCOPED_TRACE(c.what);
    // The bad element is the second of three on R3 (after R3's own sphere, before kGoodBox).
    const std::string msg = load_error(with_collision(c.xml + kGoodBox), std::to_string(k++));
    EXPECT_MENTIONS(msg, ".urdf");
    EXPECT_MENTIONS(msg, "\"R3\"");
    EXPECT_MENTIONS(msg, "<collision> 2");
    EXPECT_MENTIONS(msg, "\"bad\"");
    EXPECT_MENTIONS(msg, c.bad_value);
  }
}

TEST(UrdfCollision, UnnamedCollisionIsNamedByIndex) {
  const std::string msg = load_error(with_collision(
      kGoodBox + "<collision><geometry><box size=\"0.1 nan 0.1\"/></geometry></collision>"));
  EXPECT_MENTIONS(msg, "\"R3\"");
  EXPECT_MENTIONS(msg, "<collision> 3");
  EXPECT_MENTIONS(msg, "0.1 nan 0.1");
}

TEST(UrdfCollision, ZeroSizedShapesAreAccepted) {
  const RobotModel m =
      load(with_collision("<collision><geometry><box size=\"0 0.1 0.1\"/></geometry></collision>"
                          "<collision><geometry><sphere radius=\"0\"/></geometry></collision>"));
  EXPECT_EQ(m.links()[m.link_index("R3")].collision.size(), 3u);
}

// Whatever urdfdom drops that the XML check lets through (here: a tab-separated size, which
// urdfdom 3 splits on spaces only) is still an error, never a silently shorter shape list.
TEST(UrdfCollision, ShapesUrdfdomDropsAreNeverLostSilently) {
  try {
    const RobotModel m = load(with_collision(
        "<collision><geometry><box size=\"0.1\t0.1\t0.1\"/></geometry></collision>" + kGoodBox));
    EXPECT_EQ(m.links()[m.link_index("R3")].collision.size(), 3u);
  } catch (const UrdfError& e) {
    const std::string msg = e.what();
    EXPECT_MENTIONS(msg, "\"R3\"");
    EXPECT_MENTIONS(msg, "<collision> 2");
  }
}

// ---------------------------------------------------------------------------------------------
// Item 3: 60,000 nested unknown elements overflowed the stack in TinyXML (SIGSEGV).

namespace {
std::string with_nested_unknown(int n) {
  std::string xml = toy_urdf();
  std::string nest;
  for (int i = 0; i < n; ++i) nest += "<unknown_thing>";
  for (int i = 0; i < n; ++i) nest += "</unknown_thing>";
  const std::string head = "<robot name=\"toy\">";
  return xml.insert(xml.find(head) + head.size(), nest);
}

std::string urdf_error(const std::string& xml, const std::string& tag = "") {
  try {
    RobotModel::from_urdf_file(write_urdf(xml, tag), toy_options());
  } catch (const UrdfError& e) {
    return e.what();
  }
  ADD_FAILURE() << "expected a UrdfError";
  return "";
}
}  // namespace

TEST(UrdfNesting, DeeplyNestedElementsAreAUrdfErrorNamingFileAndDepth) {
  const std::string msg = urdf_error(with_nested_unknown(60000));
  EXPECT_MENTIONS(msg, "UrdfNesting.DeeplyNestedElementsAreAUrdfErrorNamingFileAndDepth.urdf");
  EXPECT_MENTIONS(msg, "nested 60001 deep");  // <robot> and 60,000 unknown elements
  EXPECT_MENTIONS(msg, std::to_string(kMaxXmlDepth));
  // From a string too, before urdfdom and the <collision> check parse it.
  EXPECT_THROW(RobotModel::from_urdf_string(with_nested_unknown(60000), toy_options()), UrdfError);
}

TEST(UrdfNesting, NestingUpToTheLimitStillLoads) {
  const int n = static_cast<int>(kMaxXmlDepth) - 1;
  EXPECT_NO_THROW(RobotModel::from_urdf_string(with_nested_unknown(n), toy_options()));
  EXPECT_MENTIONS(urdf_error(with_nested_unknown(n + 1)),
                  "nested " + std::to_string(kMaxXmlDepth + 1) + " deep");
}

// ---------------------------------------------------------------------------------------------
// Item 6: a link with two parents was accepted; links were duplicated, every state invalid.

TEST(UrdfTree, LinkWithTwoParentsIsAUrdfErrorNamingLinkAndBothJoints) {
  std::string xml = toy_urdf();
  const std::string extra =
      "<joint name=\"SECOND_PARENT\" type=\"fixed\"><parent link=\"L2\"/>"
      "<child link=\"R4\"/></joint>";
  xml.insert(xml.rfind("</robot>"), extra);
  const std::string msg = urdf_error(xml);
  EXPECT_MENTIONS(msg, "\"R4\" has two parents");
  EXPECT_MENTIONS(msg, "\"RJ4\"");
  EXPECT_MENTIONS(msg, "\"SECOND_PARENT\"");
  EXPECT_MENTIONS(msg, "\"R3\"");
  EXPECT_MENTIONS(msg, "\"L2\"");
  EXPECT_MENTIONS(msg, ".urdf");
}

// urdfdom builds printf format strings from the file's text ("Unable to parse component [" +
// value + "] ..."): '%' conversions there read garbage through console_bridge (SIGSEGV, found
// by fuzzing). The file is now parsed with urdfdom's logging off and is a plain UrdfError.
TEST(UrdfText, PercentConversionsInValuesAreAUrdfErrorNotACrash) {
  ToySpec s;
  s.collisions =
      "<collision><geometry><box size=\"%s%s%s%s%n%n 0.05 0.05\"/></geometry></collision>";
  EXPECT_MENTIONS(load_error(s), "R3");
  // A '%' elsewhere (a link name) in an otherwise valid robot still loads.
  std::string xml = toy_urdf();
  const std::string from = "<link name=\"base\"/>";
  xml.replace(xml.find(from), from.size(),
              "<link name=\"base\"/><link name=\"100%\"/>"
              "<joint name=\"pct\" type=\"fixed\"><parent "
              "link=\"base\"/><child link=\"100%\"/></joint>");
  EXPECT_NO_THROW(RobotModel::from_urdf_file(write_urdf(xml, "_name"), toy_options()));
}

// ---------------------------------------------------------------------------------------------
// Issue 15: <visual> elements, checked like <collision>; a missing visual mesh is recorded.

TEST(UrdfVisual, ShapesOriginsAndColoursAreRead) {
  ToySpec s;
  s.collisions =
      "<visual name=\"shell\"><origin xyz=\"0.01 0.02 0.03\" rpy=\"0.1 0.2 0.3\"/>"
      "<geometry><box size=\"0.1 0.2 0.3\"/></geometry>"
      "<material name=\"red\"><color rgba=\"1 0 0 0.5\"/></material></visual>"
      "<visual><geometry><cylinder radius=\"0.02\" length=\"0.1\"/></geometry>"
      "<material name=\"grey\"/></visual>"
      "<visual><geometry><sphere radius=\"0.04\"/></geometry></visual>";
  std::string xml = toy_urdf(s);
  xml.insert(xml.find("<link name=\"base\"/>"),
             "<material name=\"grey\"><color rgba=\"0.5 0.5 0.5 1\"/></material>");
  const RobotModel m = RobotModel::from_urdf_file(write_urdf(xml), toy_options());
  const auto& v = m.links()[m.link_index("R3")].visual;
  ASSERT_EQ(v.size(), 3u);
  EXPECT_EQ(v[0].name, "shell");
  EXPECT_EQ(v[0].geometry.kind, LinkGeometry::Kind::Box);
  EXPECT_TRUE(v[0].geometry.box_size.isApprox(Eigen::Vector3d(0.1, 0.2, 0.3)));
  // URDF rpy: R = Rz(yaw) Ry(pitch) Rx(roll), fixed axes.
  const Eigen::Matrix3d R = (Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ()) *
                             Eigen::AngleAxisd(0.2, Eigen::Vector3d::UnitY()) *
                             Eigen::AngleAxisd(0.1, Eigen::Vector3d::UnitX()))
                                .toRotationMatrix();
  EXPECT_TRUE(v[0].geometry.T_link_geom.linear().isApprox(R, 1e-12));
  EXPECT_TRUE(v[0].geometry.T_link_geom.translation().isApprox(Eigen::Vector3d(0.01, 0.02, 0.03)));
  EXPECT_TRUE(v[0].has_color);
  EXPECT_TRUE(v[0].rgba.isApprox(Eigen::Vector4d(1, 0, 0, 0.5)));
  EXPECT_EQ(v[1].geometry.kind, LinkGeometry::Kind::Cylinder);
  EXPECT_DOUBLE_EQ(v[1].geometry.radius, 0.02);
  EXPECT_DOUBLE_EQ(v[1].geometry.length, 0.1);
  EXPECT_EQ(v[1].material, "grey");
  EXPECT_TRUE(v[1].has_color);  // from the robot-level material of that name
  EXPECT_TRUE(v[1].rgba.isApprox(Eigen::Vector4d(0.5, 0.5, 0.5, 1)));
  EXPECT_EQ(v[2].geometry.kind, LinkGeometry::Kind::Sphere);
  EXPECT_FALSE(v[2].has_color);
  // The collision geometry is untouched: the toy's one sphere.
  EXPECT_EQ(m.links()[m.link_index("R3")].collision.size(), 1u);
  EXPECT_TRUE(m.links()[m.link_index("R2")].visual.empty());
}

TEST(UrdfVisual, MalformedVisualNamesFileLinkAndField) {
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"<visual><geometry><box size=\"0.1 nan 0.1\"/></geometry></visual>", "size"},
      {"<visual><geometry><box size=\"0.1 -0.1 0.1\"/></geometry></visual>", "negative"},
      {"<visual><geometry><sphere radius=\"-1\"/></geometry></visual>", "radius"},
      {"<visual><geometry/></visual>", "empty <geometry>"},
      {"<visual><origin xyz=\"0 0 inf\"/><geometry><sphere radius=\"1\"/></geometry></visual>",
       "xyz"},
      {"<visual><geometry><mesh filename=\"a.stl\" scale=\"1 0 1\"/></geometry></visual>",
       "zero component"},
      {"<visual><geometry><capsule radius=\"1\" length=\"1\"/></geometry></visual>",
       "unsupported geometry"},
      {"<visual><geometry><sphere radius=\"0.1\"/></geometry><material name=\"m\">"
       "<color rgba=\"1 0 0\"/></material></visual>",
       "rgba"},
      {"<visual><geometry><sphere radius=\"0.1\"/></geometry><material name=\"m\">"
       "<color rgba=\"2 0 0 1\"/></material></visual>",
       "outside [0, 1]"},
      {"<visual><geometry><sphere radius=\"0.1\"/></geometry><material/></visual>",
       "<material> has no name"},
  };
  int k = 0;
  for (const auto& [xml, field] : cases) {
    SCOPED_TRACE(xml);
    ToySpec s;
    s.collisions = xml;
    const std::string msg = load_error(s, std::to_string(k++));
    EXPECT_MENTIONS(msg, "\"R3\"");
    EXPECT_MENTIONS(msg, "<visual> 1 of 1");
    EXPECT_MENTIONS(msg, field);
    EXPECT_MENTIONS(msg, ".urdf");
  }
}

TEST(UrdfVisual, RobotLevelColourOutOfRangeIsAUrdfError) {
  std::string xml = toy_urdf();
  xml.insert(xml.find("<link name=\"base\"/>"),
             "<material name=\"glow\"><color rgba=\"0.5 0.5 1.5 1\"/></material>");
  const std::string msg = urdf_error(xml);
  EXPECT_MENTIONS(msg, "\"glow\"");
  EXPECT_MENTIONS(msg, "outside [0, 1]");
}

TEST(UrdfVisual, MissingVisualMeshIsRecordedNotThrown) {
  ToySpec s;
  s.collisions =
      "<visual><geometry><mesh filename=\"package://nowhere/shell.stl\"/></geometry></visual>"
      "<visual><geometry><mesh filename=\"missing.stl\" scale=\"2 2 2\"/></geometry></visual>";
  const RobotModel m = load(s);
  const auto& v = m.links()[m.link_index("R3")].visual;
  ASSERT_EQ(v.size(), 2u);
  for (const auto& vis : v) {
    EXPECT_EQ(vis.geometry.kind, LinkGeometry::Kind::Mesh);
    EXPECT_TRUE(vis.geometry.mesh_path.empty());
    EXPECT_MENTIONS(vis.mesh_error, "\"R3\" <visual>");
  }
  EXPECT_EQ(v[0].mesh_uri, "package://nowhere/shell.stl");
  EXPECT_MENTIONS(v[0].mesh_error, "package_dirs");
  EXPECT_MENTIONS(v[1].mesh_error, "missing.stl");
  EXPECT_TRUE(v[1].geometry.mesh_scale.isApprox(Eigen::Vector3d(2, 2, 2)));
  // The same mesh as a <collision> still fails the load: collisions are needed to plan.
  ToySpec c;
  c.collisions = "<collision><geometry><mesh filename=\"missing.stl\"/></geometry></collision>";
  EXPECT_MENTIONS(load_error(c, "_collision"), "missing.stl");
}
