#include <gtest/gtest.h>

#include <filesystem>
#include <random>

#include "dualasm/collision/collision_scene.h"
#include "dualasm/core/errors.h"

using namespace dualasm;

namespace {

TriangleMesh box_mesh(const Eigen::Vector3d& size, const Eigen::Vector3d& offset = {0, 0, 0}) {
  TriangleMesh m;
  m.vertices.resize(8, 3);
  for (int i = 0; i < 8; ++i)
    m.vertices.row(i) << size.x() * (((i >> 2) & 1) - 0.5) + offset.x(),
        size.y() * (((i >> 1) & 1) - 0.5) + offset.y(), size.z() * ((i & 1) - 0.5) + offset.z();
  m.faces.resize(12, 3);
  m.faces << 0, 1, 3, 0, 3, 2, 4, 6, 7, 4, 7, 5, 0, 4, 5, 0, 5, 1, 2, 3, 7, 2, 7, 6, 0, 2, 6, 0, 6,
      4, 1, 5, 7, 1, 7, 3;
  return m;
}

/// A box "hand": a palm behind the TCP and two 1 cm fingers reaching it.
std::shared_ptr<HandModel> toy_hand() {
  std::vector<HandPiece> pieces;
  pieces.push_back({"palm", box_mesh({0.04, 0.1, 0.04}, {0, 0, -0.08}), 0, false});
  pieces.push_back({"finger_pos", box_mesh({0.02, 0.01, 0.06}, {0, 0.005, -0.03}), 1, false});
  pieces.push_back({"finger_neg", box_mesh({0.02, 0.01, 0.06}, {0, 0.005, -0.03}), -1, true});
  return std::make_shared<HandModel>("toy", std::move(pieces), 0.08);
}

Eigen::Isometry3d at(double x, double y, double z) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() << x, y, z;
  return T;
}

const std::string kUrdf = DUALASM_SOURCE_DIR "/urdf/nextage_open_2f85.urdf";

}  // namespace

TEST(HandModel, PiecePosesFollowTheJaw) {
  const auto hand = toy_hand();
  EXPECT_NEAR(hand->piece_pose(1, 0.06).translation().y(), 0.03, 1e-12);
  const Eigen::Isometry3d T = hand->piece_pose(2, 0.06);
  EXPECT_NEAR(T.translation().y(), -0.03, 1e-12);
  EXPECT_NEAR((T.linear() * Eigen::Vector3d::UnitY()).y(), -1.0, 1e-12);  // rotated about z
  EXPECT_THROW(hand->check_width(0.09), InputError);
}

TEST(CollisionScene, HandVsTableAndContainment) {
  CollisionScene scene(nullptr, toy_hand());
  scene.set_table(0.0, {1.0, 1.0}, {0.0, 0.0});
  scene.add_object("crate", box_mesh({0.5, 0.5, 0.5}), at(2, 0, 0));
  const std::vector<Eigen::Isometry3d> T = {at(0, 0, 0.2), at(0, 0, 0.005), at(2, 0, 0),
                                            at(0, 0, -0.02)};
  const auto r = scene.check_hand(Arm::Right, 0.04, T, {"table", "crate"});
  EXPECT_EQ(r, (std::vector<std::uint8_t>{0, 1, 1, 1}));
  scene.set_options({false});  // surface only: a hand inside the crate is not seen
  EXPECT_EQ(scene.check_hand(Arm::Right, 0.04, {at(2, 0, 0)}, {"crate"})[0], 0);
}

TEST(CollisionScene, HandContactsNameThePieceAndTheBody) {
  CollisionScene scene(nullptr, toy_hand());
  scene.set_table(0.0, {1.0, 1.0}, {0.0, 0.0});
  scene.add_object("crate", box_mesh({0.5, 0.5, 0.5}), at(2, 0, 0));
  // Approach along +x, 15 mm above the table: the fingers reach 10 mm below the TCP (half
  // their 20 mm width), the palm 20 mm: only the palm touches the table.
  Eigen::Isometry3d side = at(0, 0, 0.015);
  side.linear() = Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitY()).toRotationMatrix();
  const std::vector<Eigen::Isometry3d> T = {at(0, 0, 0.2), at(0, 0, 0.005), side, at(2, 0, 0)};
  const auto c = scene.hand_contacts(Arm::Right, 0.04, T, {"crate", "table"});
  ASSERT_EQ(c.size(), T.size());
  EXPECT_FALSE(c[0].hit);
  EXPECT_TRUE(c[1].hit);  // fingers first: they reach furthest
  EXPECT_EQ(c[1].piece, 1);
  EXPECT_EQ(c[1].body, "table");
  EXPECT_TRUE(c[2].hit);
  EXPECT_EQ(c[2].piece, 0);
  EXPECT_EQ(c[2].body, "table");
  EXPECT_TRUE(c[3].hit);  // inside the crate (containment)
  EXPECT_EQ(c[3].body, "crate");
  const auto flags = scene.check_hand(Arm::Right, 0.04, T, {"crate", "table"});
  for (std::size_t i = 0; i < T.size(); ++i) EXPECT_EQ(flags[i] != 0, c[i].hit);
  // Hands vs hands, both approaching down (the toy's fingers end at the TCP, its palm 6 to
  // 10 cm behind): the left one's palm spans z 0.06..0.10 m, the right one's fingers (TCP at
  // 0.05) 0.05..0.11, its palm 0.11..0.15.
  Eigen::Isometry3d left = at(0, 0, 0), right = at(0, 0, 0.05);
  left.linear() = right.linear() =
      Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX()).toRotationMatrix();
  const auto p = scene.hand_pair_contacts(0.04, {right}, 0.04, {left});
  ASSERT_TRUE(p[0].hit);
  EXPECT_EQ(p[0].piece[0], 1);  // a right finger (the palm is clear)
  EXPECT_EQ(p[0].piece[1], 0);  // the left palm, checked first
}

TEST(CollisionScene, HeldPartMovesWithTheHandAndPairsAreSymmetric) {
  CollisionScene scene(nullptr, toy_hand());
  scene.add_object("block", box_mesh({0.1, 0.1, 0.1}), at(0.5, 0, 0));
  scene.add_object("peg", box_mesh({0.02, 0.02, 0.1}), at(0, 5, 0));
  const HeldPart peg{"peg", at(0, 0, 0.1)};
  const std::vector<Eigen::Isometry3d> T = {at(0.5, 0, -0.2)};  // fingers 15 cm from the block
  EXPECT_EQ(scene.check_hand(Arm::Right, 0.04, T, {"block"})[0], 0);
  EXPECT_EQ(scene.check_hand(Arm::Right, 0.04, T, {"block"}, peg)[0], 1);

  std::mt19937 rng(1);
  std::uniform_real_distribution<double> u(-0.1, 0.1);
  std::vector<Eigen::Isometry3d> A, B;
  for (int i = 0; i < 2000; ++i) {
    Eigen::Isometry3d a = at(u(rng), u(rng), u(rng)), b = at(u(rng), u(rng), u(rng));
    a.linear() = Eigen::Quaterniond::UnitRandom().toRotationMatrix();
    b.linear() = Eigen::Quaterniond::UnitRandom().toRotationMatrix();
    A.push_back(a);
    B.push_back(b);
  }
  const auto ab = scene.check_hand_pairs(0.03, A, 0.07, B, {}, 1);
  const auto ba = scene.check_hand_pairs(0.07, B, 0.03, A, {}, 2);
  EXPECT_EQ(ab, ba);
  int hits = 0;
  for (auto h : ab) hits += h;
  EXPECT_GT(hits, 100);
  EXPECT_LT(hits, 1900);
}

TEST(CollisionScene, RobotStatesAreThreadSafeAndNamed) {
  if (!std::filesystem::exists(kUrdf)) GTEST_SKIP() << "project URDF not merged yet";
  RobotModelOptions o;
  o.held_joints = {{"CHEST_JOINT0", 0.0}, {"HEAD_JOINT0", 0.0}, {"HEAD_JOINT1", 0.0}};
  auto robot = std::make_shared<RobotModel>(RobotModel::from_urdf_file(kUrdf, o));
  CollisionScene scene(robot, toy_hand());
  EXPECT_TRUE(scene.allowed("RARM_JOINT0_Link", "CHEST_JOINT0_Link"));  // adjacent
  EXPECT_TRUE(scene.allowed("right_hand", "RARM_JOINT5_Link"));         // the hand's mount
  EXPECT_FALSE(scene.allowed("right_hand", "CHEST_JOINT0_Link"));

  std::mt19937 rng(2);
  Eigen::MatrixXd Q(600, 12);
  for (int i = 0; i < Q.rows(); ++i)
    for (Arm arm : {Arm::Right, Arm::Left})
      for (int j = 0; j < 6; ++j) {
        std::uniform_real_distribution<double> u(robot->lower_limits(arm)[j],
                                                 robot->upper_limits(arm)[j]);
        Q(i, arm_offset(arm) + j) = u(rng);
      }
  const auto serial = scene.is_valid_batch(Q, {}, 1);
  const auto parallel = scene.is_valid_batch(Q, {}, 2);
  EXPECT_EQ(serial, parallel);
  for (int i = 0; i < 60; ++i) {
    const auto pairs = scene.colliding_pairs(Q.row(i).transpose());
    EXPECT_EQ(pairs.empty(), serial[static_cast<std::size_t>(i)] == 1);
    for (const auto& p : pairs) EXPECT_FALSE(scene.allowed(p.first, p.second));
  }

  // The batched report (verify's trajectory check): per row, colliding_pairs with that row's
  // hands, whatever the worker count; one HeldParts may serve every row.
  std::vector<HeldParts> held(static_cast<std::size_t>(Q.rows()));
  for (std::size_t i = 0; i < held.size(); ++i) held[i].jaw_width = {0.01 * (i % 8), 0.08};
  const auto batch1 = scene.colliding_pairs_batch(Q, held, 1);
  const auto batch2 = scene.colliding_pairs_batch(Q, held, 2);
  ASSERT_EQ(batch1.size(), static_cast<std::size_t>(Q.rows()));
  EXPECT_EQ(batch1, batch2);
  for (int i = 0; i < Q.rows(); i += 7)
    EXPECT_EQ(batch1[static_cast<std::size_t>(i)],
              scene.colliding_pairs(Q.row(i).transpose(), held[static_cast<std::size_t>(i)]));
  const auto shared = scene.colliding_pairs_batch(Q, {HeldParts{}}, 2);
  for (int i = 0; i < Q.rows(); ++i)
    EXPECT_EQ(shared[static_cast<std::size_t>(i)].empty(),
              serial[static_cast<std::size_t>(i)] == 1);
  EXPECT_THROW(scene.colliding_pairs_batch(Q, std::vector<HeldParts>(3), 1), InputError);
}
