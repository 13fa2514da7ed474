#pragma once
// A parallel-jaw hand as rigid convex pieces in the TCP frame, posed by the jaw width.
#include <Eigen/Geometry>
#include <memory>
#include <string>
#include <vector>

#include "dualasm/collision/collision_mesh.h"
#include "dualasm/collision/triangle_mesh.h"

namespace dualasm {

/// One rigid piece of the hand, modelled in the TCP frame with the jaw closed (width 0).
/// TCP frame: origin between the fingertip pads, +z approach (palm → fingertips), fingers
/// close along ±y.
struct HandPiece {
  std::string name;
  TriangleMesh mesh;  ///< TCP frame, m
  /// 0: fixed (palm); +1 / -1: translated by ±width/2 along y with the jaw.
  int moves = 0;
  /// Rotated 180° about z before the translation (one finger mesh used for both sides).
  bool rotate_z_180 = false;
  /// The file the mesh was read from ("" when built in memory); informational.
  std::string mesh_path;
};

struct HandDescription;  // dualasm/io/hand_json.h

class HandModel {
 public:
  /// Throws InputError on no pieces, `moves` outside {-1, 0, 1}, or max_width not > 0; MeshError
  /// naming the piece on a bad mesh.
  HandModel(std::string name, std::vector<HandPiece> pieces, double max_width);
  /// The collision model of a hand description (read_hand_json): its name, pieces, max_width.
  explicit HandModel(const HandDescription& description);

  const std::string& name() const { return name_; }
  double max_width() const { return max_width_; }
  std::size_t size() const { return pieces_.size(); }
  const HandPiece& piece(std::size_t i) const { return pieces_[i]; }
  const std::shared_ptr<const CollisionMesh>& piece_mesh(std::size_t i) const { return meshes_[i]; }

  /// T_tcp_piece of piece i at jaw width `width` (m, the distance between the pads):
  /// Trans(0, moves·width/2, 0) · (RotZ(π) if rotate_z_180).
  Eigen::Isometry3d piece_pose(std::size_t i, double width) const;
  /// Throws InputError unless 0 ≤ width ≤ max_width (finite); `what` names the argument.
  void check_width(double width, const std::string& what = "jaw_width") const;

 private:
  std::string name_;
  std::vector<HandPiece> pieces_;
  std::vector<std::shared_ptr<const CollisionMesh>> meshes_;
  double max_width_ = 0.0;
};

}  // namespace dualasm
