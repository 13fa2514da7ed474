// The SRDF reader and the initial pose: the bundled Nextage SRDF read to its values, and bad
// SRDFs rejected with an SrdfError naming the source and the element.
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "dualasm/core/errors.h"
#include "dualasm/core/xml_depth.h"
#include "dualasm/io/srdf.h"
#include "dualasm/kinematics/robot_model.h"

using namespace dualasm;

namespace {

const std::string kUrdfDir = std::string(DUALASM_SOURCE_DIR) + "/urdf";

const RobotModel& nextage() {
  static const RobotModel model = RobotModel::from_urdf_file(kUrdfDir + "/nextage_open_2f85.urdf");
  return model;
}

/// An SRDF with `body` inside <robot>.
std::string srdf(const std::string& body) {
  return "<?xml version=\"1.0\"?>\n<robot name=\"nextage_open_2f85\">\n" + body + "\n</robot>\n";
}

/// A group state giving the 12 arm joints `value`, with `extra` joints appended.
std::string all_arm_joints(const std::string& name, const std::string& value,
                           const std::string& extra = "") {
  std::string s = "<group_state name=\"" + name + "\" group=\"arms\">";
  for (const char* arm : {"RARM", "LARM"})
    for (int i = 0; i < 6; ++i)
      s += "<joint name=\"" + std::string(arm) + "_JOINT" + std::to_string(i) + "\" value=\"" +
           value + "\"/>";
  return s + extra + "</group_state>";
}

/// read_srdf_string(xml) throws SrdfError naming the source "test.srdf" and holding `needle`.
void expect_srdf_error(const std::string& xml, const std::string& needle) {
  try {
    read_srdf_string(xml, nextage(), "test.srdf");
    ADD_FAILURE() << "no error for " << needle;
  } catch (const SrdfError& e) {
    const std::string msg = e.what();
    EXPECT_EQ(msg.rfind("test.srdf: ", 0), 0u) << msg;
    EXPECT_NE(msg.find(needle), std::string::npos) << "expected \"" << needle << "\" in " << msg;
  }
}

TEST(Srdf, BundledNextage) {
  const Srdf s = read_srdf_file(kUrdfDir + "/nextage_open_2f85.srdf", nextage());
  EXPECT_EQ(s.robot_name, "nextage_open_2f85");
  ASSERT_EQ(s.disabled_collisions.size(), 2u);
  EXPECT_EQ(s.disabled_collisions[0].link1, "CHEST_JOINT0_Link");
  EXPECT_EQ(s.disabled_collisions[0].link2, "LARM_JOINT1_Link");
  EXPECT_EQ(s.disabled_collisions[0].reason, "Always");
  EXPECT_EQ(s.disabled_collisions[1].link2, "RARM_JOINT1_Link");
  ASSERT_EQ(s.group_states.size(), 1u);
  ASSERT_NE(s.group_state("initial"), nullptr);
  EXPECT_EQ(s.group_state("initial")->group, "arms");
  EXPECT_EQ(s.group_state("initial")->joints.size(), 12u);
  EXPECT_EQ(s.group_state("home"), nullptr);
}

TEST(Srdf, InitialPoseIsNextagesFactoryPose) {
  // The controller's factory pose in degrees, [right JOINT0..5, left JOINT0..5].
  const double deg[12] = {-0.6, 0, -100, 15.2, 9.4, 3.2, 0.6, 0, -100, -15.2, 9.4, -3.2};
  const Srdf s = read_srdf_file(kUrdfDir + "/nextage_open_2f85.srdf", nextage());
  const Vector12 q = initial_pose(nextage(), &s);
  for (int i = 0; i < 12; ++i) EXPECT_NEAR(q[i], deg[i] * M_PI / 180.0, 1e-15) << i;
  EXPECT_TRUE(initial_pose(nextage()).isZero());  // no SRDF: the URDF's zero
  const Srdf none = read_srdf_string(srdf(""), nextage());
  EXPECT_TRUE(initial_pose(nextage(), &none).isZero());  // an SRDF without "initial"
}

TEST(Srdf, GroupStateOrderAndHeldJoints) {
  // Values go to their joints whatever the file order; a held joint (the chest) is accepted and
  // is not part of q12.
  std::string state = "<group_state name=\"initial\" group=\"arms\">";
  for (int i = 11; i >= 0; --i)
    state += "<joint name=\"" + std::string(i < 6 ? "RARM" : "LARM") + "_JOINT" +
             std::to_string(i % 6) + "\" value=\"" + std::to_string(-0.01 * i) + "\"/>";
  state += "<joint name=\"CHEST_JOINT0\" value=\"0.5\"/></group_state>";
  const Srdf s = read_srdf_string(srdf(state), nextage());
  const Vector12 q = initial_pose(nextage(), &s);
  for (int i = 0; i < 12; ++i) EXPECT_NEAR(q[i], -0.01 * i, 1e-12);  // within every limit
}

TEST(Srdf, MalformedXml) {
  expect_srdf_error("<robot name=\"x\"><disable_collisions link1=\"a\"", "malformed XML");
  expect_srdf_error("", "not a valid SRDF");
  expect_srdf_error("<urdf/>", "the root element is <urdf>, expected <robot>");
  std::string deep;
  for (std::size_t i = 0; i <= kMaxXmlDepth; ++i) deep += "<a>";
  expect_srdf_error("<robot>" + deep, "nested");
}

TEST(Srdf, BadDisabledPairs) {
  expect_srdf_error(srdf("<disable_collisions link1=\"WAIST\"/>"),
                    "<disable_collisions> #0 (line 3) needs link1 and link2");
  expect_srdf_error(srdf("<disable_collisions link1=\"WAIST\" link2=\"RARM_JOINT1_Lnk\"/>"),
                    "#0 (line 3) link2: unknown link \"RARM_JOINT1_Lnk\"");
}

TEST(Srdf, BadGroupStates) {
  expect_srdf_error(srdf("<group_state name=\"a\"/>"),
                    "<group_state> #0 (line 3) needs name and group");
  expect_srdf_error(srdf(all_arm_joints("a", "0") + all_arm_joints("a", "0")),
                    "a second group state named \"a\"");
  expect_srdf_error(srdf(all_arm_joints("a", "0", "<joint name=\"RARM_JOINT9\" value=\"0\"/>")),
                    "group state \"a\" (line 3): the URDF has no joint \"RARM_JOINT9\"");
  expect_srdf_error(srdf(all_arm_joints("a", "0", "<joint value=\"0\"/>")),
                    "a <joint> needs a name");
  expect_srdf_error(srdf(all_arm_joints("a", "0", "<joint name=\"RARM_JOINT0\" value=\"0\"/>")),
                    "joint \"RARM_JOINT0\" is given twice");
  for (const char* bad : {"abc", "1 2", "nan", "inf", "", "1e999"})
    expect_srdf_error(srdf(all_arm_joints("a", bad)),
                      "joint \"RARM_JOINT0\": value must be one finite number (rad or m)");
  expect_srdf_error(srdf("<group_state name=\"a\" group=\"g\"><joint name=\"RARM_JOINT0\"/>"
                         "</group_state>"),
                    "joint \"RARM_JOINT0\" has no value");
}

TEST(Srdf, FixedJointIsRejected) {
  std::string fixed;
  for (const LinkInfo& l : nextage().links())
    if (l.joint_type == JointType::Fixed && !l.joint_name.empty()) fixed = l.joint_name;
  ASSERT_FALSE(fixed.empty());
  expect_srdf_error(srdf(all_arm_joints("a", "0", "<joint name=\"" + fixed + "\" value=\"0\"/>")),
                    "joint \"" + fixed + "\" is fixed in the URDF");
}

TEST(Srdf, InitialPoseNeedsAll12WithinLimits) {
  const Srdf partial = read_srdf_string(
      srdf("<group_state name=\"initial\" group=\"arms\"><joint name=\"RARM_JOINT0\" "
           "value=\"0\"/></group_state>"),
      nextage(), "test.srdf");
  try {
    initial_pose(nextage(), &partial);
    ADD_FAILURE();
  } catch (const SrdfError& e) {
    EXPECT_NE(std::string(e.what()).find("test.srdf: group state \"initial\" gives no value for "
                                         "arm joint \"RARM_JOINT1\""),
              std::string::npos)
        << e.what();
  }
  const Srdf outside = read_srdf_string(srdf(all_arm_joints("initial", "3.0")), nextage());
  EXPECT_THROW(initial_pose(nextage(), &outside), SrdfError);  // JOINT0 limit is 2.84 rad
}

TEST(Srdf, FileErrors) {
  EXPECT_THROW(read_srdf_file(kUrdfDir + "/none.srdf", nextage()), SrdfError);
  EXPECT_THROW(read_srdf_file(kUrdfDir, nextage()), SrdfError);  // a directory
  try {
    read_srdf_file(kUrdfDir + "/none.srdf", nextage());
  } catch (const UrdfError& e) {  // an SrdfError is a UrdfError
    EXPECT_NE(std::string(e.what()).find("none.srdf"), std::string::npos);
  }
}

}  // namespace
