#pragma once
// The collision scene: a table, parts at poses, the robot's links posed by FK, a hand on each TCP
// and parts held by the hands, with an allowed-collision matrix. Queries are const and thread-safe
// (each call poses the shared, immutable geometry on its own stack), so worker threads and a
// motion planner's validity checker may call them concurrently. Set-up calls (set_table,
// add_object, allow, ...) must not run concurrently with queries.
//
// Semantics (issue 3, item 5). Two bodies collide when their solids overlap, touching included.
// FCL tests mesh surfaces only, so a body fully inside a closed mesh would be missed; the scene
// closes that gap: when the surfaces do not meet, one vertex of each mesh (the centre of each
// primitive) is tested against the other mesh by ray parity (CollisionMesh::contains), gated by
// its bounding box. A piece fully inside a part, or a small part fully inside a finger, is
// therefore reported. Open meshes have no inside: only their surface counts (and a warning is
// issued when they are loaded). Primitives (box, sphere, cylinder, the table) are solids in FCL.
//
// Pairs checked by is_valid: arm links vs links of the other arm, of the body and of their own arm
// (except adjacent or rigidly joined links); hands vs everything but their own mount link; all
// moving bodies vs the table and free parts; held parts vs everything except the hand holding
// them. Body links vs the table and free parts are static and not re-checked per state.
#include <Eigen/Geometry>
#include <array>
#include <cstdint>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "dualasm/collision/collision_mesh.h"
#include "dualasm/collision/hand_model.h"
#include "dualasm/collision/triangle_mesh.h"
#include "dualasm/core/types.h"
#include "dualasm/kinematics/robot_model.h"

namespace dualasm {

/// A scene object held by a hand: it moves with the TCP at T_tcp_obj.
struct HeldPart {
  std::string object;
  Eigen::Isometry3d T_tcp_obj = Eigen::Isometry3d::Identity();
};

/// Per-query state of both hands, indexed by arm_index (0 right, 1 left).
struct HeldParts {
  std::array<std::optional<HeldPart>, 2> part;
  /// Jaw width per hand, m; NaN means the hand's max_width (fully open).
  std::array<double, 2> jaw_width = {std::numeric_limits<double>::quiet_NaN(),
                                     std::numeric_limits<double>::quiet_NaN()};
};

/// What a hand-only query hit first (CollisionScene::hand_contacts), for reporting why.
struct HandContact {
  bool hit = false;
  int piece = -1;    ///< HandModel piece index that touched; −1: the part the hand holds
  std::string body;  ///< the static body touched: "table" or an object name
};

/// What a hand-vs-hand query hit first (CollisionScene::hand_pair_contacts).
struct HandPairContact {
  bool hit = false;
  /// Per hand {right, left}: the HandModel piece index that touched; −1: its held part.
  std::array<int, 2> piece = {-1, -1};
};

/// The closest pair of a state and their distance (m); 0 when they collide.
struct Clearance {
  double distance = std::numeric_limits<double>::infinity();
  std::string a, b;
};

struct CollisionSceneOptions {
  /// Test containment when surfaces do not meet (see the semantics above). Off = FCL's
  /// surface-only answer, as python-fcl gives.
  bool containment = true;
};

class CollisionScene {
 public:
  /// `robot` may be null (a scene for hand-only queries); `hand` may be null (bare flanges).
  /// The robot's link collision geometry (URDF boxes, cylinders, spheres, meshes) is loaded once
  /// through MeshCache::global(); a bad mesh throws MeshError naming the link.
  CollisionScene(std::shared_ptr<const RobotModel> robot, std::shared_ptr<const HandModel> hand,
                 const CollisionSceneOptions& options = {});
  ~CollisionScene();
  CollisionScene(CollisionScene&&) noexcept;
  CollisionScene& operator=(CollisionScene&&) noexcept;

  const RobotModel* robot() const;
  const HandModel* hand() const;
  const CollisionSceneOptions& options() const;
  void set_options(const CollisionSceneOptions& options);

  // ------------------------------------------------------------------ set-up
  /// A box table named "table" whose top face is at z = top_height (world, m), with extent
  /// size = (sx, sy) m centred at center = (cx, cy) m, `thickness` m deep. Replaces a previous
  /// table. Throws InputError on non-positive or non-finite sizes.
  void set_table(double top_height, const Eigen::Vector2d& size, const Eigen::Vector2d& center,
                 double thickness = 0.05);
  void remove_table();
  /// A part (mesh in its own frame, m) at T_world_obj. The name must be new and differ from link
  /// and hand names. Its BVH comes from MeshCache::global(). Throws MeshError on a bad mesh.
  void add_object(const std::string& name, const TriangleMesh& mesh,
                  const Eigen::Isometry3d& T_world_obj);
  void set_object_pose(const std::string& name, const Eigen::Isometry3d& T_world_obj);
  Eigen::Isometry3d object_pose(const std::string& name) const;
  void remove_object(const std::string& name);
  /// The object's shared collision mesh (for diagnostics and BVH sharing checks).
  std::shared_ptr<const CollisionMesh> object_mesh(const std::string& name) const;
  /// Allow (never report) collisions between two bodies: link names, "right_hand",
  /// "left_hand", "table" or object names. Throws InputError on an unknown name.
  void allow(const std::string& a, const std::string& b);
  bool allowed(const std::string& a, const std::string& b) const;
  /// Every body name: links with geometry, hands, the table, objects.
  std::vector<std::string> body_names() const;
  /// Name of the hand body on an arm: "right_hand" / "left_hand".
  static std::string hand_name(Arm arm);
  /// Meshes of the robot's links and of the hand that are not clean (open, degenerate
  /// triangles), as (body name, what is wrong): reported so callers can warn, never fixed.
  std::vector<std::pair<std::string, std::string>> mesh_warnings() const;

  // ------------------------------------------------------------------ hand-only queries
  /// For each T_world_tcp (m), whether the hand of `arm` at `jaw_width` (m) — and the part it
  /// holds, if `held` is given — collides with any of the static bodies named in `against`
  /// ("table", object names). No robot, no IK: the arm only selects the hand's row of the
  /// allowed-collision matrix. Answer i depends only on pose i (not on `workers`).
  std::vector<std::uint8_t> check_hand(Arm arm, double jaw_width,
                                       const std::vector<Eigen::Isometry3d>& T_world_tcp,
                                       const std::vector<std::string>& against,
                                       const std::optional<HeldPart>& held = std::nullopt,
                                       int workers = 1) const;
  /// check_hand that also says, per pose, what touched first: the piece (pieces in check
  /// order: fingers first, then the held part; bodies in `against` order, the table first) and
  /// the body. Same cost as check_hand.
  std::vector<HandContact> hand_contacts(Arm arm, double jaw_width,
                                         const std::vector<Eigen::Isometry3d>& T_world_tcp,
                                         const std::vector<std::string>& against,
                                         const std::optional<HeldPart>& held = std::nullopt,
                                         int workers = 1) const;
  /// For each i, whether the right hand at T_right[i] collides with the left hand at T_left[i]
  /// (world frame, m), each at its jaw width and with the parts of `held`, if any.
  std::vector<std::uint8_t> check_hand_pairs(double jaw_width_right,
                                             const std::vector<Eigen::Isometry3d>& T_right,
                                             double jaw_width_left,
                                             const std::vector<Eigen::Isometry3d>& T_left,
                                             const HeldParts& held = {}, int workers = 1) const;
  /// check_hand_pairs that also says, per pose pair, which piece of each hand touched first.
  std::vector<HandPairContact> hand_pair_contacts(double jaw_width_right,
                                                  const std::vector<Eigen::Isometry3d>& T_right,
                                                  double jaw_width_left,
                                                  const std::vector<Eigen::Isometry3d>& T_left,
                                                  const HeldParts& held = {},
                                                  int workers = 1) const;

  // ------------------------------------------------------------------ full-state queries
  /// Whether q12 = [RARM_JOINT0..5, LARM_JOINT0..5] (rad) is free of collisions with the hands
  /// and held parts of `held`. Stops at the first collision. Requires a robot.
  bool is_valid(const Vector12& q12, const HeldParts& held = {}) const;
  /// is_valid for each row of Q (N, 12), rad; answer i does not depend on `workers`.
  std::vector<std::uint8_t> is_valid_batch(const Eigen::Ref<const Eigen::MatrixXd>& Q,
                                           const HeldParts& held = {}, int workers = 1) const;
  /// Every colliding body pair of the state (each pair once, in check order).
  std::vector<std::pair<std::string, std::string>> colliding_pairs(
      const Vector12& q12, const HeldParts& held = {}) const;
  /// colliding_pairs for each row of Q (N, 12) rad with held[i] its hands' state (held has N
  /// entries, or one used for every row): a trajectory checked sample by sample in one call.
  /// Answer i does not depend on `workers`.
  std::vector<std::vector<std::pair<std::string, std::string>>> colliding_pairs_batch(
      const Eigen::Ref<const Eigen::MatrixXd>& Q, const std::vector<HeldParts>& held,
      int workers = 1) const;
  /// The smallest distance (m) between any checked pair, and which pair.
  Clearance min_distance(const Vector12& q12, const HeldParts& held = {}) const;
  /// Whether every hand and held part keeps at least `clearance` m from every object that is
  /// not held (a pair the matrix allows excepted). Not a validity check (is_valid is): it
  /// costs a distance query only where bounding spheres come within `clearance`.
  bool hands_clear(const Vector12& q12, const HeldParts& held, double clearance) const;

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace dualasm
