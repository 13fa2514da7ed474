#include "dualasm/collision/hand_model.h"

#include <cmath>
#include <sstream>

#include "dualasm/core/errors.h"
#include "dualasm/io/hand_json.h"

namespace dualasm {

HandModel::HandModel(std::string name, std::vector<HandPiece> pieces, double max_width)
    : name_(std::move(name)), pieces_(std::move(pieces)), max_width_(max_width) {
  if (pieces_.empty()) throw InputError("hand \"" + name_ + "\" has no pieces");
  if (!std::isfinite(max_width_) || max_width_ <= 0.0) {
    std::ostringstream msg;
    msg << "hand \"" << name_ << "\" max_width must be a positive length in m, got " << max_width_;
    throw InputError(msg.str());
  }
  for (const auto& p : pieces_) {
    if (p.moves < -1 || p.moves > 1)
      throw InputError("hand \"" + name_ + "\" piece \"" + p.name + "\": moves must be -1, 0 or " +
                       "+1, got " + std::to_string(p.moves));
    meshes_.push_back(
        MeshCache::global().get(p.mesh, "hand \"" + name_ + "\" piece \"" + p.name + "\""));
  }
}

HandModel::HandModel(const HandDescription& description)
    : HandModel(description.name, description.pieces, description.max_width) {}

Eigen::Isometry3d HandModel::piece_pose(std::size_t i, double width) const {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  const int m = pieces_[i].moves;
  if (pieces_[i].rotate_z_180)
    T.linear() = Eigen::Vector3d(-1.0, -1.0, 1.0).asDiagonal();  // 180° about z
  T.translation().y() = 0.5 * m * width;
  return T;
}

void HandModel::check_width(double width, const std::string& what) const {
  if (!std::isfinite(width) || width < 0.0 || width > max_width_ + 1e-12) {
    std::ostringstream msg;
    msg << what << " = " << width << " m is outside [0, " << max_width_ << "] m, the jaw range of "
        << "hand \"" << name_ << "\"";
    throw InputError(msg.str());
  }
}

}  // namespace dualasm
