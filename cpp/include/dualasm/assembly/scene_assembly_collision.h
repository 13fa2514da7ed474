#pragma once
// AssemblyCollision answered by dualasm::CollisionScene (FCL). It owns three scenes built from
// the same shared meshes (one BVH per mesh, MeshCache): a hand-only scene with the table, the
// parts at their table poses and a copy of each part at the origin (hand-vs-part checks for any
// part pose are asked in that part's frame, so queries never move scene objects and stay
// thread-safe), and two robot scenes — parts at the table poses, one of them allowing the held
// parts to touch the table (at grasp). Hand queries first compare bounding spheres (the hand's
// about its TCP, each part's, the table's top plane), so the far-apart poses most assembly
// candidates give cost no scene call; the answers are those of the scenes.
#include <Eigen/Geometry>
#include <array>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "dualasm/assembly/assembly_collision.h"
#include "dualasm/collision/collision_scene.h"

namespace dualasm {

/// A box table: its top face at z = top_height (world, m), extent `size` (x, y) m centred at
/// `center` (x, y) m, `thickness` m deep.
struct TableBox {
  double top_height = 0.0;
  Eigen::Vector2d size = Eigen::Vector2d(1.0, 1.0);
  Eigen::Vector2d center = Eigen::Vector2d::Zero();
  double thickness = 0.05;
};

class SceneAssemblyCollision : public AssemblyCollision {
 public:
  /// `parts` = {mesh of A, mesh of B} in their own frames (m); `T_world_table` their poses on
  /// the table; no table when `table` is empty. `allowed`: body pairs never reported in the
  /// robot scenes (e.g. link boxes that overlap by design). Throws MeshError on a bad mesh,
  /// InputError on an unknown body name.
  SceneAssemblyCollision(std::shared_ptr<const RobotModel> robot,
                         std::shared_ptr<const HandModel> hand,
                         const std::array<TriangleMesh, 2>& parts,
                         const std::array<Eigen::Isometry3d, 2>& T_world_table,
                         const std::optional<TableBox>& table,
                         const std::vector<std::pair<std::string, std::string>>& allowed = {});

  bool hand_collides(Arm arm, const Eigen::Isometry3d& T_world_tcp, double width,
                     const HandObstacles& obstacles) const override;
  bool hands_collide(const Eigen::Isometry3d& T_world_right, double width_right,
                     const Eigen::Isometry3d& T_world_left, double width_left) const override;
  /// Pieces are labelled by hand_piece_labels(): "fingers" for the pieces that move with the
  /// jaw, their own names for the fixed ones (palm, coupling, ...).
  HandHit hand_hit(Arm arm, const Eigen::Isometry3d& T_world_tcp, double width,
                   const HandObstacles& obstacles) const override;
  HandHit hands_hit(const Eigen::Isometry3d& T_world_right, double width_right,
                    const Eigen::Isometry3d& T_world_left, double width_left) const override;
  std::vector<std::string> hand_piece_labels() const override;
  bool state_valid(const Vector12& q12, const std::array<ArmHolding, 2>& holding,
                   bool held_on_table) const override;
  /// Asked in the hand-only scene: A (the copy at the origin) held by a hand 5 m away from
  /// B's copy, so only A's shapes can touch B's.
  bool parts_collide(const Eigen::Isometry3d& T_A_B) const override;
  /// In a third robot scene, like the air one but with the pair part_A / part_B allowed.
  bool state_valid_parts_apart(const Vector12& q12,
                               const std::array<ArmHolding, 2>& holding) const override;

  /// Object names in the robot scenes: "part_A", "part_B" (at their table poses).
  static const char* part_name(int part);
  const CollisionScene& hand_scene() const { return hands_; }
  /// The robot scene; `held_on_table` selects the one allowing held parts on the table.
  const CollisionScene& state_scene(bool held_on_table) const {
    return held_on_table ? on_table_ : air_;
  }
  bool has_table() const { return has_table_; }

 private:
  CollisionScene hands_, air_, on_table_, apart_;
  std::shared_ptr<const HandModel> hand_;
  bool has_table_ = false;
  double table_top_ = 0.0;
  /// Bounding spheres for early outs (exact: they contain every shape the scenes test):
  /// the hand's about its TCP at any jaw width, each part's in its own frame.
  double hand_radius_ = 0.0;
  std::array<Eigen::Vector3d, 2> part_center_;
  std::array<double, 2> part_radius_ = {0.0, 0.0};
};

}  // namespace dualasm
