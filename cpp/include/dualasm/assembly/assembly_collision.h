#pragma once
// The collision questions the assembly search asks, and nothing else. AssemblySearch depends on
// this small interface, not on FCL: SceneAssemblyCollision (scene_assembly_collision.h) answers
// it with dualasm::CollisionScene. Every query is const and must be safe to call from several
// threads at once.
#include <Eigen/Geometry>
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "dualasm/assembly/assembly_problem.h"
#include "dualasm/core/types.h"

namespace dualasm {

/// What a hand-only query is checked against: the table and/or the parts at given poses.
struct HandObstacles {
  bool table = false;
  /// T_world_part of each part {A, B} to include, or null to leave it out.
  std::array<const Eigen::Isometry3d*, 2> parts = {nullptr, nullptr};
};

/// What a rejected hand-only query touched first, for the funnel's reasons.
enum class HandObstacle : std::uint8_t { None, Table, PartA, PartB, OtherHand };

struct HandHit {
  HandObstacle against = HandObstacle::None;  ///< None: no collision
  /// Index into AssemblyCollision::hand_piece_labels() of the piece that touched (for hands
  /// vs hands: the right hand's); −1 when the implementation does not say.
  int piece = -1;
  int other_piece = -1;  ///< hands vs hands: the left hand's piece, as `piece`
  bool hit() const { return against != HandObstacle::None; }
};

/// What each arm holds in a full-state query, indexed by arm_index: {right, left}.
struct ArmHolding {
  int part = -1;  ///< part_index held, or −1 for an empty hand
  Eigen::Isometry3d T_tcp_part = Eigen::Isometry3d::Identity();
  double width = 0.0;  ///< m, jaw width (of the empty hand too)
};

class AssemblyCollision {
 public:
  virtual ~AssemblyCollision() = default;

  /// Whether `arm`'s hand alone (no arm), jaw at `width` (m), with its TCP at T_world_tcp,
  /// touches any of `obstacles`.
  virtual bool hand_collides(Arm arm, const Eigen::Isometry3d& T_world_tcp, double width,
                             const HandObstacles& obstacles) const = 0;

  /// Whether the two hands touch each other: right TCP at T_world_right (jaw width_right, m),
  /// left at T_world_left.
  virtual bool hands_collide(const Eigen::Isometry3d& T_world_right, double width_right,
                             const Eigen::Isometry3d& T_world_left, double width_left) const = 0;

  /// hand_collides that says what was touched first (the table before the parts, A before B).
  /// The default asks hand_collides obstacle by obstacle, and does not name the piece.
  virtual HandHit hand_hit(Arm arm, const Eigen::Isometry3d& T_world_tcp, double width,
                           const HandObstacles& obstacles) const;
  /// hands_collide that says which pieces touched (default: it does not, piece = −1).
  virtual HandHit hands_hit(const Eigen::Isometry3d& T_world_right, double width_right,
                            const Eigen::Isometry3d& T_world_left, double width_left) const {
    HandHit h;
    if (hands_collide(T_world_right, width_right, T_world_left, width_left))
      h.against = HandObstacle::OtherHand;
    return h;
  }
  /// Names of the hand's pieces as the funnel reports them, by HandHit::piece (default none).
  virtual std::vector<std::string> hand_piece_labels() const { return {}; }

  /// Whether the whole robot at q12 (rad) is collision free: links, hands and held parts vs
  /// each other, the body, the table and the parts. `holding` says what each hand holds; a
  /// part that no hand holds lies at its table pose (AssemblyProblem::T_world_table).
  /// `held_on_table`: the held parts still rest on the table (at grasp), so their contact with
  /// the table is allowed.
  virtual bool state_valid(const Vector12& q12, const std::array<ArmHolding, 2>& holding,
                           bool held_on_table) const = 0;

  /// Whether part A and part B touch each other, B at T_A_B in A's frame (parts alone).
  /// The search asks it once for the assembly and the pre-assembly pose (both fixed in A's
  /// frame) instead of testing the two held parts against each other in every full-state
  /// check there. The default answers false and leaves that test to state_valid_parts_apart.
  virtual bool parts_collide(const Eigen::Isometry3d& T_A_B) const {
    (void)T_A_B;
    return false;
  }

  /// state_valid(q12, holding, false) without testing the two held parts against each other
  /// (the caller asked parts_collide for their relative pose). Default: the full check.
  virtual bool state_valid_parts_apart(const Vector12& q12,
                                       const std::array<ArmHolding, 2>& holding) const {
    return state_valid(q12, holding, false);
  }
};

inline HandHit AssemblyCollision::hand_hit(Arm arm, const Eigen::Isometry3d& T_world_tcp,
                                           double width, const HandObstacles& obstacles) const {
  HandHit h;
  if (obstacles.table) {
    HandObstacles only;
    only.table = true;
    if (hand_collides(arm, T_world_tcp, width, only)) h.against = HandObstacle::Table;
  }
  for (int p = 0; p < 2 && !h.hit(); ++p) {
    if (!obstacles.parts[p]) continue;
    HandObstacles only;
    only.parts[p] = obstacles.parts[p];
    if (hand_collides(arm, T_world_tcp, width, only))
      h.against = p == 0 ? HandObstacle::PartA : HandObstacle::PartB;
  }
  return h;
}

}  // namespace dualasm
