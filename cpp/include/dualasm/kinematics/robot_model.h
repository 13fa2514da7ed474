#pragma once
// The immutable robot: links, joints, collision geometry and one KDL chain per arm.
// Per-query scratch (KDL solvers, buffers) lives elsewhere, so threads can share one model.
#include <Eigen/Geometry>
#include <array>
#include <kdl/chain.hpp>
#include <map>
#include <string>
#include <vector>

#include "dualasm/core/types.h"

namespace dualasm {

/// One collision shape of a link, in the link frame. Units: metres.
struct LinkGeometry {
  enum class Kind { Box, Cylinder, Sphere, Mesh };
  Kind kind = Kind::Box;
  Eigen::Isometry3d T_link_geom = Eigen::Isometry3d::Identity();
  Eigen::Vector3d box_size = Eigen::Vector3d::Zero();  ///< full edge lengths (Box)
  double radius = 0.0;                                 ///< Cylinder, Sphere
  double length = 0.0;                                 ///< Cylinder, along its z axis
  std::string mesh_path;                               ///< resolved absolute path (Mesh)
  Eigen::Vector3d mesh_scale = Eigen::Vector3d::Ones();
};

/// One visual shape of a link (what pictures and the viewer draw; never collision-checked).
/// A <visual> that is malformed in the XML is a UrdfError like a bad <collision>; a mesh file
/// that cannot be found is not (visuals are cosmetic): it is recorded in `mesh_error`, and the
/// drawings show the link's collision geometry instead, with a warning.
struct LinkVisual {
  std::string name;       ///< <visual name="...">, empty when unnamed
  LinkGeometry geometry;  ///< shape and T_link_geom (m), as for collision; mesh_path empty on error
  std::string material;   ///< <material name="...">, empty when none
  /// <color rgba="..."> of the material (inline, else the robot-level material of that name),
  /// each component in [0, 1]; has_color false when the URDF gives none (or only a texture).
  bool has_color = false;
  Eigen::Vector4d rgba = Eigen::Vector4d(0, 0, 0, 1);
  std::string mesh_uri;    ///< <mesh filename="..."> as written (Mesh)
  std::string mesh_error;  ///< why the mesh file was not resolved; empty when it was (or no mesh)
};

enum class JointType { Fixed, Revolute, Prismatic };

/// A link and the joint that connects it to its parent (none for the root).
struct LinkInfo {
  std::string name;
  int parent = -1;  ///< index into RobotModel::links(), -1 for the root
  std::string joint_name;
  JointType joint_type = JointType::Fixed;
  Eigen::Isometry3d T_parent_joint = Eigen::Isometry3d::Identity();
  Eigen::Vector3d axis = Eigen::Vector3d::UnitZ();
  /// Index of the joint in the 12-D vector, or -1 when the joint is held at `held_value`.
  int q_index = -1;
  double held_value = 0.0;
  std::vector<LinkGeometry> collision;
  std::vector<LinkVisual> visual;  ///< <visual> elements in file order (may be empty)
};

struct RobotModelOptions {
  std::string base_link = "WAIST";
  /// Tip link of each arm, indexed by arm_index: {right, left}: the TCP itself, or the link
  /// (e.g. the wrist flange) the TCP is fixed to by T_tip_tcp.
  std::array<std::string, 2> tip_links = {"RARM_TCP", "LARM_TCP"};
  /// Fixed offset T_tip_tcp (m, rigid) from each arm's tip link to its TCP (DESIGN: origin
  /// between the pads, +z approach, ±y closing), {right, left}. Identity: the tip is the TCP.
  /// Otherwise the model adds a TCP link below the tip (tcp_link), where chains, FK, IK and the
  /// hands of the collision scene end. Throws InputError when not a finite rigid transform.
  std::array<Eigen::Isometry3d, 2> T_tip_tcp = {Eigen::Isometry3d::Identity(),
                                                Eigen::Isometry3d::Identity()};
  /// Directories searched for package://NAME/... mesh URIs (NAME itself or its parent).
  std::vector<std::string> package_dirs;
  /// Values (rad or m) for movable joints that are not arm joints, e.g. {"CHEST_JOINT0", 0}.
  /// Joints not named here and not in an arm chain are held at 0.
  std::map<std::string, double> held_joints;
};

class RobotModel {
 public:
  /// Parse a URDF file. Throws UrdfError naming the file and element on malformed input. Every
  /// <collision> is checked in the XML (finite numbers; sizes, radii, lengths >= 0; non-zero
  /// mesh scale; one box, cylinder, sphere or mesh): a link gets all its shapes or none load.
  /// Every <visual> is checked the same way, and its <material> <color rgba> must be 4 finite
  /// numbers in [0, 1]; an unresolvable visual mesh is recorded, not thrown (LinkVisual).
  static RobotModel from_urdf_file(const std::string& path, const RobotModelOptions& options = {});
  /// Parse URDF text; `source` names it in error messages, `base_dir` resolves relative meshes.
  static RobotModel from_urdf_string(const std::string& xml, const RobotModelOptions& options,
                                     const std::string& source = "<string>",
                                     const std::string& base_dir = ".");

  const std::string& name() const { return name_; }
  const std::string& source() const { return source_; }
  const std::string& base_link() const { return options_.base_link; }
  const std::string& tip_link(Arm arm) const { return options_.tip_links[arm_index(arm)]; }
  /// The link whose frame is the arm's TCP: tip_link(arm) when T_tip_tcp(arm) is the identity,
  /// else the link the model added below the tip (no geometry), named "<tip>_tcp".
  const std::string& tcp_link(Arm arm) const { return tcp_links_[arm_index(arm)]; }
  /// The fixed offset from tip_link(arm) to tcp_link(arm) (m); identity when they are one.
  const Eigen::Isometry3d& T_tip_tcp(Arm arm) const { return options_.T_tip_tcp[arm_index(arm)]; }

  /// Chain from the base link to the arm's TCP; held joints are folded in as fixed.
  const KDL::Chain& chain(Arm arm) const { return chains_[arm_index(arm)]; }
  const std::vector<std::string>& joint_names(Arm arm) const {
    return joint_names_[arm_index(arm)];
  }
  /// Joint limits (rad or m): finite, lower <= upper, and upper - lower finite (the loader
  /// rejects other <limit>s with a UrdfError); continuous joints get [-pi, pi].
  const Vector6& lower_limits(Arm arm) const { return lower_[arm_index(arm)]; }
  const Vector6& upper_limits(Arm arm) const { return upper_[arm_index(arm)]; }
  const Vector6& velocity_limits(Arm arm) const { return velocity_[arm_index(arm)]; }
  /// Whether q (6 values, rad) lies inside the arm's limits, with slack `tol`.
  bool within_limits(Arm arm, const Vector6& q, double tol = 0.0) const;

  /// T_base_tcp (the tcp_link's pose) for one arm's joint values (rad). Throws InputError on
  /// non-finite q.
  Eigen::Isometry3d fk(Arm arm, const Vector6& q) const;

  const std::vector<LinkInfo>& links() const { return links_; }
  /// Index of a link by name; throws InputError listing close names when unknown.
  int link_index(const std::string& link) const;
  /// Poses T_base_link of every link (in links() order) for q12 = [right 6, left 6] (rad).
  /// Allocation-free when `out` already has links().size() entries.
  void link_poses(const Vector12& q12, std::vector<Eigen::Isometry3d>& out) const;
  Eigen::Isometry3d link_pose(const std::string& link, const Vector12& q12) const;

  /// Which arm a link moves with (-1 for body links fixed to the base).
  int link_arm(int link_index) const { return link_arm_[link_index]; }

 private:
  RobotModel() = default;

  std::string name_, source_;
  RobotModelOptions options_;
  std::vector<LinkInfo> links_;
  std::map<std::string, int> link_by_name_;
  std::vector<int> link_arm_;
  std::array<std::string, 2> tcp_links_;
  std::array<KDL::Chain, 2> chains_;
  std::array<std::vector<std::string>, 2> joint_names_;
  std::array<Vector6, 2> lower_, upper_, velocity_;

  friend class UrdfConverter;
};

}  // namespace dualasm
