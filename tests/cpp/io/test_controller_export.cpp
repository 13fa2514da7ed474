// The controller export: velocities and gripper events against hand-computed values, the YAML
// number format against its round trip, bad sizes rejected naming the argument, and the files
// written into a folder.
#include <gtest/gtest.h>
#include <unistd.h>

#include <charconv>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <sstream>
#include <string>

#include "dualasm/core/errors.h"
#include "dualasm/io/controller_export.h"

using namespace dualasm;

namespace {

std::vector<std::string> joint_names() {
  std::vector<std::string> names;
  for (const char* arm : {"RARM", "LARM"})
    for (int i = 0; i < 6; ++i) names.push_back(std::string(arm) + "_JOINT" + std::to_string(i));
  return names;
}

/// T samples at uneven times; q linear in t with slope (c + 1) * 0.1 rad/s per column c.
struct Linear {
  Eigen::VectorXd t;
  Eigen::MatrixXd q, w;
  explicit Linear(int T) : t(T), q(T, 12), w(Eigen::MatrixXd::Constant(T, 2, 0.085)) {
    for (int i = 0; i < T; ++i) t[i] = 2.0 + 0.5 * i + 0.01 * i * i;  // starts at 2 s
    for (int i = 0; i < T; ++i)
      for (int c = 0; c < 12; ++c) q(i, c) = -0.3 + (c + 1) * 0.1 * t[i];
  }
};

void expect_input_error(const std::function<void()>& f, const std::string& needle) {
  try {
    f();
    ADD_FAILURE() << "no InputError for " << needle;
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos)
        << "expected \"" << needle << "\" in " << e.what();
  }
}

}  // namespace

TEST(ControllerExport, LinearMotionHasConstantVelocityInsideSegmentsAndRestsAtTheirEnds) {
  const Linear p(9);
  const auto e = build_controller_export(p.t, p.q, {{0, 4}, {4, 8}}, p.w, joint_names());
  ASSERT_EQ(e.both_arms.points.size(), 9u);
  EXPECT_EQ(e.right_arm.joint_names.front(), "RARM_JOINT0");
  EXPECT_EQ(e.left_arm.joint_names.front(), "LARM_JOINT0");
  EXPECT_EQ(e.both_arms.joint_names.size(), 12u);
  for (int i = 0; i < 9; ++i) {
    const auto& pt = e.both_arms.points[i];
    EXPECT_DOUBLE_EQ(pt.time_from_start, p.t[i] - 2.0);
    const bool rest = i == 0 || i == 4 || i == 8;
    for (int c = 0; c < 12; ++c) {
      EXPECT_EQ(pt.positions[c], p.q(i, c));
      EXPECT_NEAR(pt.velocities[c], rest ? 0.0 : (c + 1) * 0.1, 1e-12) << i << " " << c;
    }
    for (int c = 0; c < 6; ++c) {
      EXPECT_EQ(e.right_arm.points[i].velocities[c], pt.velocities[c]);
      EXPECT_EQ(e.left_arm.points[i].positions[c], pt.positions[6 + c]);
    }
  }
}

TEST(ControllerExport, NoSegmentsMeansOneSpan) {
  const Linear p(5);
  const auto e = build_controller_export(p.t, p.q, {}, p.w, joint_names());
  EXPECT_EQ(e.right_arm.points[0].velocities[0], 0.0);
  EXPECT_NEAR(e.right_arm.points[2].velocities[0], 0.1, 1e-12);
  EXPECT_EQ(e.right_arm.points[4].velocities[0], 0.0);
}

TEST(ControllerExport, AJawClosingGivesOneEventAtItsStartWithTheFinalWidth) {
  Linear p(10);
  for (int i = 0; i < 10; ++i) p.w(i, 1) = i <= 3 ? 0.085 : i >= 6 ? 0.02 : 0.085 - 0.02 * (i - 3);
  p.w(9, 0) = 0.05;  // the right jaw moves in the last step only
  const auto e = build_controller_export(p.t, p.q, {}, p.w, joint_names());
  ASSERT_EQ(e.grippers[1].size(), 2u);
  EXPECT_EQ(e.grippers[1][0].time_from_start, 0.0);
  EXPECT_EQ(e.grippers[1][0].position, 0.085);
  EXPECT_EQ(e.grippers[1][1].time_from_start, p.t[3] - p.t[0]);
  EXPECT_EQ(e.grippers[1][1].position, 0.02);
  EXPECT_EQ(e.grippers[1][1].max_effort, kGripperEffort);
  ASSERT_EQ(e.grippers[0].size(), 2u);
  EXPECT_EQ(e.grippers[0][1].time_from_start, p.t[8] - p.t[0]);
  EXPECT_EQ(e.grippers[0][1].position, 0.05);
}

TEST(ControllerExport, BadInputNamesTheArgument) {
  const Linear p(4);
  const auto names = joint_names();
  expect_input_error([&] { build_controller_export(p.t, p.q.leftCols(11), {}, p.w, names); },
                     "q has shape (4, 11)");
  expect_input_error([&] { build_controller_export(p.t, p.q.topRows(3), {}, p.w, names); },
                     "expected (4, 12)");
  expect_input_error([&] { build_controller_export(p.t, p.q, {}, p.w.leftCols(1), names); },
                     "gripper_widths has shape (4, 1)");
  expect_input_error(
      [&] {
        build_controller_export(p.t, p.q, {}, p.w, {names.begin(), names.end() - 1});
      },
      "joint_names has 11 names");
  expect_input_error(
      [&] {
        build_controller_export(p.t, p.q, {{0, 4}}, p.w, names);
      },
      "segments has span [0, 4]");
  expect_input_error([&] { build_controller_export(Eigen::VectorXd(0), p.q, {}, p.w, names); },
                     "times is empty");
  Eigen::MatrixXd q = p.q;
  q(2, 5) = std::numeric_limits<double>::quiet_NaN();
  expect_input_error([&] { build_controller_export(p.t, q, {}, p.w, names); }, "q has non-finite");
  Eigen::VectorXd t = p.t;
  t[2] = t[0];
  expect_input_error([&] { build_controller_export(t, p.q, {}, p.w, names); }, "times decrease");
}

TEST(ControllerExport, YamlDoublesReadBackExactlyAndLookLikeFloats) {
  EXPECT_EQ(yaml_double(1.0), "1.0");
  EXPECT_EQ(yaml_double(-0.0), "-0.0");
  EXPECT_EQ(yaml_double(0.1), "0.1");
  EXPECT_EQ(yaml_double(100.0), "100.0");
  EXPECT_EQ(yaml_double(0.0001), "0.0001");
  EXPECT_EQ(yaml_double(1e-5), "1.0e-05");  // YAML 1.1 reads "1e-05" as a string
  EXPECT_EQ(yaml_double(-1.5e-7), "-1.5e-07");
  EXPECT_EQ(yaml_double(1e16), "1.0e+16");
  EXPECT_EQ(yaml_double(123456789012345.6), "123456789012345.6");
  EXPECT_EQ(yaml_double(1e300), "1.0e+300");
  EXPECT_THROW(yaml_double(std::numeric_limits<double>::infinity()), InputError);
  // Round trip: every text parses back to the same bits (a fixed pseudo-random sweep).
  std::uint64_t s = 0x9E3779B97F4A7C15ull;
  for (int k = 0; k < 20000; ++k) {
    s ^= s << 13, s ^= s >> 7, s ^= s << 17;
    double x;
    std::memcpy(&x, &s, sizeof x);
    if (!std::isfinite(x)) continue;
    const std::string text = yaml_double(x);
    double back = 0;
    std::from_chars(text.data(), text.data() + text.size(), back);
    ASSERT_EQ(std::memcmp(&x, &back, sizeof x), 0) << text;
    ASSERT_NE(text.find('.'), std::string::npos) << text;
  }
}

TEST(ControllerExport, DurationsRoundToNanoseconds) {
  EXPECT_EQ(ros_duration(0.0).sec, 0);
  EXPECT_EQ(ros_duration(2.5).sec, 2);
  EXPECT_EQ(ros_duration(2.5).nanosec, 500'000'000);
  EXPECT_EQ(ros_duration(1.9999999999).sec, 2);
  EXPECT_EQ(ros_duration(1.9999999999).nanosec, 0);
  EXPECT_EQ(ros_duration(-0.25).sec, -1);
  EXPECT_EQ(ros_duration(-0.25).nanosec, 750'000'000);
}

TEST(ControllerExport, WritesTheFourFilesIntoAFolder) {
  const Linear p(3);
  const auto e = build_controller_export(p.t, p.q, {}, p.w, joint_names());
  const auto dir = std::filesystem::temp_directory_path() /
                   ("dualasm_export_" + std::to_string(::getpid())) / "ros";
  std::filesystem::remove_all(dir.parent_path());
  const auto written = write_ros_export(e, dir);
  ASSERT_EQ(written.size(), 4u);
  int entries = 0;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) ++entries, (void)entry;
  EXPECT_EQ(entries, 4);  // no temporary folder left behind
  std::ifstream f(dir / "right_arm.yaml");
  std::stringstream text;
  text << f.rdbuf();
  EXPECT_NE(text.str().find("joint_names: [\"RARM_JOINT0\", "), std::string::npos);
  EXPECT_NE(text.str().find("  - positions: ["), std::string::npos);
  EXPECT_NE(text.str().find("      sec: 0\n      nanosec: 510000000\n"), std::string::npos)
      << text.str();  // the second point, 0.51 s after the first
  // A file where the folder should be.
  std::ofstream(dir.parent_path() / "file") << "x";
  expect_input_error([&] { write_ros_export(e, dir.parent_path() / "file"); }, "is not a folder");
  std::filesystem::remove_all(dir.parent_path());
}
