#include "dualasm/assembly/scene_assembly_collision.h"

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

namespace dualasm {
namespace {

// Added to the bounding radii (m) so rounding never turns a touching pair into a miss.
constexpr double kSlack = 1e-6;

const char* origin_name(int part) { return part == 0 ? "part_A@origin" : "part_B@origin"; }

void add_table(CollisionScene& s, const std::optional<TableBox>& table) {
  if (table) s.set_table(table->top_height, table->size, table->center, table->thickness);
}

}  // namespace

const char* SceneAssemblyCollision::part_name(int part) { return part == 0 ? "part_A" : "part_B"; }

SceneAssemblyCollision::SceneAssemblyCollision(
    std::shared_ptr<const RobotModel> robot, std::shared_ptr<const HandModel> hand,
    const std::array<TriangleMesh, 2>& parts, const std::array<Eigen::Isometry3d, 2>& T_world_table,
    const std::optional<TableBox>& table,
    const std::vector<std::pair<std::string, std::string>>& allowed)
    : hands_(nullptr, hand),
      air_(robot, hand),
      on_table_(robot, hand),
      apart_(robot, hand),
      hand_(hand),
      has_table_(table) {
  add_table(hands_, table);
  for (CollisionScene* s : {&air_, &on_table_, &apart_}) add_table(*s, table);
  for (int p = 0; p < 2; ++p) {
    hands_.add_object(part_name(p), parts[p], T_world_table[p]);
    hands_.add_object(origin_name(p), parts[p], Eigen::Isometry3d::Identity());
    for (CollisionScene* s : {&air_, &on_table_, &apart_})
      s->add_object(part_name(p), parts[p], T_world_table[p]);
    if (table) on_table_.allow(part_name(p), "table");
  }
  apart_.allow(part_name(0), part_name(1));
  for (const auto& [a, b] : allowed)
    for (CollisionScene* s : {&air_, &on_table_, &apart_}) s->allow(a, b);
  if (table) table_top_ = table->top_height;
  // Piece i sits at Trans(0, moves·width/2, 0)·(RotZ(π)) in the TCP frame: its bounding sphere
  // stays within |c_i| + |moves|·max_width/2 + r_i of the TCP for every width.
  for (std::size_t i = 0; i < hand->size(); ++i) {
    const auto& m = *hand->piece_mesh(i);
    hand_radius_ =
        std::max(hand_radius_, m.sphere_center().norm() +
                                   std::abs(hand->piece(i).moves) * 0.5 * hand->max_width() +
                                   m.sphere_radius());
  }
  hand_radius_ += kSlack;
  for (int p = 0; p < 2; ++p) {
    const auto& V = parts[p].vertices;
    const Eigen::Vector3d lo = V.colwise().minCoeff().transpose();
    const Eigen::Vector3d hi = V.colwise().maxCoeff().transpose();
    part_center_[p] = 0.5 * (lo + hi);
    part_radius_[p] = (V.rowwise() - part_center_[p].transpose()).rowwise().norm().maxCoeff();
    part_radius_[p] += kSlack;
  }
}

bool SceneAssemblyCollision::hand_collides(Arm arm, const Eigen::Isometry3d& T_world_tcp,
                                           double width, const HandObstacles& obstacles) const {
  return hand_hit(arm, T_world_tcp, width, obstacles).hit();
}

HandHit SceneAssemblyCollision::hand_hit(Arm arm, const Eigen::Isometry3d& T_world_tcp,
                                         double width, const HandObstacles& obstacles) const {
  HandHit h;
  const Eigen::Vector3d& tcp = T_world_tcp.translation();
  if (obstacles.table && has_table_ && tcp.z() - hand_radius_ <= table_top_) {
    const HandContact c = hands_.hand_contacts(arm, width, {T_world_tcp}, {"table"})[0];
    if (c.hit) return {HandObstacle::Table, c.piece, -1};
  }
  for (int p = 0; p < 2; ++p) {
    const Eigen::Isometry3d* T_world_part = obstacles.parts[p];
    if (!T_world_part) continue;
    // Asked in the part's frame: the copy at the origin stands for the part at any pose.
    const Eigen::Isometry3d T_part_tcp = T_world_part->inverse() * T_world_tcp;
    const double reach = hand_radius_ + part_radius_[p];
    if ((T_part_tcp.translation() - part_center_[p]).squaredNorm() > reach * reach) continue;
    const HandContact c = hands_.hand_contacts(arm, width, {T_part_tcp}, {origin_name(p)})[0];
    if (c.hit) return {p == 0 ? HandObstacle::PartA : HandObstacle::PartB, c.piece, -1};
  }
  return h;
}

bool SceneAssemblyCollision::hands_collide(const Eigen::Isometry3d& T_world_right,
                                           double width_right,
                                           const Eigen::Isometry3d& T_world_left,
                                           double width_left) const {
  return hands_hit(T_world_right, width_right, T_world_left, width_left).hit();
}

HandHit SceneAssemblyCollision::hands_hit(const Eigen::Isometry3d& T_world_right,
                                          double width_right, const Eigen::Isometry3d& T_world_left,
                                          double width_left) const {
  const double reach = 2.0 * hand_radius_;
  if ((T_world_right.translation() - T_world_left.translation()).squaredNorm() > reach * reach)
    return {};
  const HandPairContact c =
      hands_.hand_pair_contacts(width_right, {T_world_right}, width_left, {T_world_left})[0];
  if (!c.hit) return {};
  return {HandObstacle::OtherHand, c.piece[0], c.piece[1]};
}

std::vector<std::string> SceneAssemblyCollision::hand_piece_labels() const {
  std::vector<std::string> out;
  for (std::size_t i = 0; i < hand_->size(); ++i)
    out.push_back(hand_->piece(i).moves != 0 ? "fingers" : hand_->piece(i).name);
  return out;
}

bool SceneAssemblyCollision::parts_collide(const Eigen::Isometry3d& T_A_B) const {
  Eigen::Isometry3d T_tcp = Eigen::Isometry3d::Identity();
  T_tcp.translation() = Eigen::Vector3d(0.0, 0.0, 5.0);
  // World = B's frame (B's copy at the origin); A at T_B_A, held by a hand far away.
  const HeldPart held{origin_name(0), T_tcp.inverse() * T_A_B.inverse()};
  return hands_.check_hand(Arm::Right, 0.0, {T_tcp}, {origin_name(1)}, held)[0] != 0;
}

bool SceneAssemblyCollision::state_valid_parts_apart(
    const Vector12& q12, const std::array<ArmHolding, 2>& holding) const {
  HeldParts held;
  for (int a = 0; a < 2; ++a) {
    held.jaw_width[a] = holding[a].width;
    if (holding[a].part >= 0)
      held.part[a] = HeldPart{part_name(holding[a].part), holding[a].T_tcp_part};
  }
  return apart_.is_valid(q12, held);
}

bool SceneAssemblyCollision::state_valid(const Vector12& q12,
                                         const std::array<ArmHolding, 2>& holding,
                                         bool held_on_table) const {
  HeldParts held;
  for (int a = 0; a < 2; ++a) {
    held.jaw_width[a] = holding[a].width;
    if (holding[a].part >= 0)
      held.part[a] = HeldPart{part_name(holding[a].part), holding[a].T_tcp_part};
  }
  return state_scene(held_on_table).is_valid(q12, held);
}

}  // namespace dualasm
