// The hand.json reader: the bundled Robotiq 2F-85 read to its values, and every bad input the
// reader rejects rejected with a HandError naming the file and the field.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "dualasm/collision/hand_model.h"
#include "dualasm/core/errors.h"
#include "dualasm/io/hand_json.h"

using namespace dualasm;
namespace fs = std::filesystem;

namespace {

const std::string kHandDir = std::string(DUALASM_SOURCE_DIR) + "/meshes/robotiq_2f85";

/// A hand.json in a fresh folder, its meshes named by absolute path unless the text says else.
class HandJsonTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ =
        fs::temp_directory_path() /
        ("dualasm_hand_json_" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()) +
         "_" + ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  std::string write(const std::string& text, const std::string& name = "hand.json") {
    const std::string path = (dir_ / name).string();
    std::ofstream(path) << text;
    return path;
  }

  /// The bundled hand's fields with `pieces` and `extra` (",\"key\": value" pairs) spliced in.
  std::string hand(const std::string& extra = "", const std::string& pieces = "") {
    const std::string palm =
        "{\"name\": \"palm\", \"mesh\": \"" + kHandDir + "/palm.stl\", \"moves\": 0}";
    const std::string finger =
        "{\"name\": \"finger\", \"mesh\": \"" + kHandDir + "/finger.stl\", \"moves\": 1}";
    return "{\"name\": \"h\", \"max_width\": 0.085, \"pad\": {\"length\": 0.03, \"width\": 0.02}, "
           "\"pieces\": [" +
           (pieces.empty() ? palm + ", " + finger : pieces) + "]" + extra + "}";
  }

  /// Reading `path` throws HandError whose message names the file and holds `needle`.
  static void expect_hand_error(const std::string& path, const std::string& needle) {
    try {
      read_hand_json(path);
      ADD_FAILURE() << "no error for " << needle;
    } catch (const HandError& e) {
      const std::string msg = e.what();
      EXPECT_NE(msg.find("hand file \"" + path + "\""), std::string::npos) << msg;
      EXPECT_NE(msg.find(needle), std::string::npos) << "expected \"" << needle << "\" in " << msg;
    }
  }

  fs::path dir_;
};

TEST(HandJson, BundledRobotiq2f85) {
  const HandDescription d = read_hand_json(kHandDir + "/hand.json");
  EXPECT_EQ(d.name, "robotiq_2f85");
  EXPECT_DOUBLE_EQ(d.max_width, 0.085);
  EXPECT_DOUBLE_EQ(d.min_width, 0.0);
  EXPECT_DOUBLE_EQ(d.pad_length, 0.0375);
  EXPECT_DOUBLE_EQ(d.pad_width, 0.022);
  ASSERT_EQ(d.pieces.size(), 4u);
  const char* names[] = {"coupling", "palm", "finger_pos", "finger_neg"};
  const int moves[] = {0, 0, 1, -1};
  for (int i = 0; i < 4; ++i) {
    EXPECT_EQ(d.pieces[i].name, names[i]);
    EXPECT_EQ(d.pieces[i].moves, moves[i]);
    EXPECT_EQ(d.pieces[i].rotate_z_180, i == 3);
    EXPECT_GT(d.pieces[i].mesh.faces.rows(), 0);
  }
  // Both fingers name finger.stl: the same mesh, read once.
  EXPECT_EQ(fs::path(d.pieces[2].mesh_path).filename(), "finger.stl");
  EXPECT_EQ(d.pieces[2].mesh_path, d.pieces[3].mesh_path);
  EXPECT_TRUE(d.pieces[2].mesh.vertices == d.pieces[3].mesh.vertices);
  EXPECT_EQ(d.source, kHandDir + "/hand.json");
  EXPECT_NE(d.json.find("\"mount_to_tcp\":0.14147"), std::string::npos);  // kept, unread
}

TEST(HandJson, FeedsTheCollisionModel) {
  const HandModel model(read_hand_json(kHandDir + "/hand.json"));
  EXPECT_EQ(model.name(), "robotiq_2f85");
  EXPECT_DOUBLE_EQ(model.max_width(), 0.085);
  ASSERT_EQ(model.size(), 4u);
  // finger_neg at w = 0.04: turned about z, then 2 cm towards -y.
  const Eigen::Isometry3d T = model.piece_pose(3, 0.04);
  EXPECT_NEAR(T.translation().y(), -0.02, 1e-15);
  EXPECT_NEAR(T.linear()(0, 0), -1.0, 1e-15);
  EXPECT_NEAR(T.linear()(1, 1), -1.0, 1e-15);
}

TEST_F(HandJsonTest, OptionalFieldsAndIntegralMoves) {
  const std::string pieces = "{\"name\": \"p\", \"mesh\": \"" + kHandDir +
                             "/palm.stl\", \"moves\": 0.0}, {\"name\": \"f\", \"mesh\": \"" +
                             kHandDir + "/finger.stl\", \"moves\": -1.0, \"rotate_z_180\": true}";
  const HandDescription d =
      read_hand_json(write(hand(",\"unit\": \"m\", \"min_width\": 0.01", pieces)));
  EXPECT_DOUBLE_EQ(d.min_width, 0.01);
  EXPECT_EQ(d.pieces[1].moves, -1);
  EXPECT_TRUE(d.pieces[1].rotate_z_180);
}

TEST_F(HandJsonTest, RelativeMeshPathsResolveAgainstTheFile) {
  fs::copy_file(kHandDir + "/palm.stl", dir_ / "palm.stl");
  const std::string path =
      write(hand("", "{\"name\": \"p\", \"mesh\": \"palm.stl\", \"moves\": 0}"));
  EXPECT_EQ(read_hand_json(path).pieces[0].mesh_path, (dir_ / "palm.stl").string());
}

TEST_F(HandJsonTest, FileErrors) {
  expect_hand_error((dir_ / "none.json").string(), "does not exist");
  expect_hand_error(write("{not json"), "is not readable JSON");
  expect_hand_error(write("[]"), "must hold a JSON object, got array");
  expect_hand_error(dir_.string(), "not a regular file");
}

TEST_F(HandJsonTest, MissingAndMistypedFields) {
  for (const char* key : {"name", "max_width", "pad", "pieces"}) {
    std::string text = hand();
    const std::string quoted = std::string("\"") + key + "\":";
    text.replace(text.find(quoted), quoted.size(), std::string("\"x_") + key + "\":");
    expect_hand_error(write(text), std::string("has no \"") + key + "\"");
  }
  expect_hand_error(write(hand(",\"unit\": \"mm\"")), "\"unit\" must be \"m\", got \"mm\"");
  std::string text = hand();
  text.replace(text.find("\"width\": 0.02"), 13, "\"depth\": 0.02");
  expect_hand_error(write(text), "\"pad\" must be {\"length\": m, \"width\": m}");
  text = hand();
  text.replace(text.find("0.085"), 5, "\"wide\"");
  expect_hand_error(write(text), "\"max_width\" must be a number (m), got \"wide\"");
  text = hand();
  text.replace(text.find("0.085"), 5, "true");
  expect_hand_error(write(text), "\"max_width\" must be a number (m), got true");
  text = hand();
  text.replace(text.find("\"h\""), 3, "\"\"");
  expect_hand_error(write(text), "\"name\" must be a non-empty string");
}

TEST_F(HandJsonTest, ValueErrors) {
  expect_hand_error(write(hand(",\"min_width\": 0.09")),
                    "need 0 <= min_width < max_width (m), got 0.09, 0.085");
  std::string text = hand();
  text.replace(text.find("0.085"), 5, "-0.01");
  expect_hand_error(write(text), "need 0 <= min_width < max_width");
  text = hand();
  text.replace(text.find("\"length\": 0.03"), 14, "\"length\": 0");
  expect_hand_error(write(text), "pad length and width must be positive (m), got 0.0, 0.02");
  text = hand();
  text.replace(text.find("0.085"), 5, "1e999");
  expect_hand_error(write(text), "");  // out of double range: unreadable or not finite
}

TEST_F(HandJsonTest, PieceErrors) {
  const std::string palm = "{\"name\": \"palm\", \"mesh\": \"" + kHandDir + "/palm.stl\"";
  expect_hand_error(write(hand("", " ")), "\"pieces\" must be a non-empty list");  // [ ]
  expect_hand_error(write(hand("", "3")), "pieces[0] must be an object, got 3");
  expect_hand_error(write(hand("", palm + "}")), "pieces[0] has no \"moves\"");
  expect_hand_error(write(hand("", palm + ", \"moves\": 2}")),
                    "pieces[0]: moves must be -1, 0 or 1, got 2");
  expect_hand_error(write(hand("", palm + ", \"moves\": true}")),
                    "moves must be -1, 0 or 1, got true");
  expect_hand_error(write(hand("", palm + ", \"moves\": 0.5}")),
                    "moves must be -1, 0 or 1, got 0.5");
  expect_hand_error(write(hand("", palm + ", \"moves\": 0, \"rotate_z_180\": \"yes\"}")),
                    "pieces[0].rotate_z_180 must be true or false");
  expect_hand_error(
      write(hand("", "{\"name\": \"\", \"mesh\": \"" + kHandDir + "/palm.stl\", \"moves\": 0}")),
      "pieces[0].name must be a non-empty string");
  expect_hand_error(write(hand("", "{\"name\": \"a\", \"mesh\": \"nothing.stl\", \"moves\": 0}")),
                    "pieces[0].mesh not found: " + (dir_ / "nothing.stl").string());
  expect_hand_error(write(hand("", palm + ", \"moves\": 0}, " + palm + ", \"moves\": 0}")),
                    "piece names must be distinct, got [\"palm\",\"palm\"]");
}

TEST_F(HandJsonTest, UnloadableMeshIsAMeshError) {
  write("solid nothing\nendsolid nothing\n", "empty.stl");
  const std::string path =
      write(hand("", "{\"name\": \"a\", \"mesh\": \"empty.stl\", \"moves\": 0}"));
  EXPECT_THROW(read_hand_json(path), MeshError);
}

}  // namespace
