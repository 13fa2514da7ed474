#pragma once
// A small z-buffer rasterizer: flat-shaded triangle meshes drawn to RGB on the CPU, no GL and
// no display. Meant for pictures of a scene of a few thousand triangles in a few ms.
#include <Eigen/Geometry>
#include <cstdint>
#include <memory>
#include <mutex>
#include <vector>

#include "dualasm/collision/triangle_mesh.h"

namespace dualasm {

/// A pinhole camera in the OpenGL convention: it looks along its −z, +y is up in the image.
struct RasterCamera {
  Eigen::Isometry3d T_world_camera = Eigen::Isometry3d::Identity();
  double yfov = 0.66;   ///< vertical field of view, rad, in (0, π)
  double znear = 0.05;  ///< m, > 0: geometry nearer than this is clipped away
  double zfar = 20.0;   ///< m, > znear: geometry farther than this is not drawn
};

/// The look. Mesh colours and light intensities are linear; `gamma` encodes the lit colour.
struct RasterStyle {
  Eigen::Vector3d background{0.97, 0.98, 1.0};  ///< RGB 0..1, written as it is (no gamma)
  double ambient = 0.28;                        ///< light reaching every face
  /// Towards the key light in the camera frame (the light moves with the camera).
  Eigen::Vector3d key_direction_camera{-0.41, -0.57, 0.71};
  double key_intensity = 0.75;
  Eigen::Vector3d fill_direction_world{0.0, 0.0, 1.0};  ///< towards the fill light, world frame
  double fill_intensity = 0.4;
  double gamma = 2.2;  ///< output = lit^(1/gamma); 1 leaves the colour linear
  /// Silhouette and crease samples are multiplied by (1 − edge_darkening); 0 draws no edges.
  double edge_darkening = 0.4;
  double crease_degrees = 40.0;  ///< faces meeting at a larger angle draw a crease line
};

/// An RGB image: `rgb` is row-major, row 0 at the top, 3 bytes a pixel.
struct RasterImage {
  int width = 0;
  int height = 0;
  std::vector<std::uint8_t> rgb;
};

/// Meshes added once, then drawn at any poses and camera. Both sides of every face are drawn
/// (open meshes look right) and lit with the normal that faces the camera. render() may be
/// called from several threads; calls on one Rasterizer run one at a time (shared buffers).
class Rasterizer {
 public:
  /// Throws InputError on a non-finite or negative setting or a zero light direction.
  explicit Rasterizer(const RasterStyle& style = RasterStyle());
  ~Rasterizer();
  Rasterizer(const Rasterizer&) = delete;
  Rasterizer& operator=(const Rasterizer&) = delete;

  /// Adds a mesh (in its own frame, m) drawn in `rgb` (0..1); returns its index. Throws
  /// MeshError on a bad mesh, InputError on a colour outside 0..1.
  std::size_t add_mesh(const TriangleMesh& mesh, const Eigen::Vector3d& rgb);
  std::size_t size() const { return meshes_.size(); }
  const RasterStyle& style() const { return style_; }

  /// Draws mesh i at T_world_mesh[i] (one pose per mesh) seen by `camera` into a width ×
  /// height image, antialiased by a supersampling × supersampling box filter. Meshes outside
  /// the view cost only a bounds test. Throws InputError on a pose count that is not size(),
  /// sizes outside 1..8192, supersampling outside 1..4 or a bad camera.
  RasterImage render(const std::vector<Eigen::Isometry3d>& T_world_mesh, const RasterCamera& camera,
                     int width, int height, int supersampling = 2) const;

 private:
  struct Mesh {
    TriangleMesh mesh;
    Eigen::Vector3d rgb;
    Eigen::Vector3d center;  ///< bounding sphere, mesh frame
    double radius = 0.0;
  };
  struct Frame;  ///< per-frame buffers (rasterizer.cpp), kept so a frame allocates nothing

  /// Shades the faces of mesh `index` and queues its projected, near-clipped triangles for an
  /// sw × sh sample image.
  void project_mesh(std::size_t index, const Eigen::Isometry3d& T_camera_mesh,
                    const RasterCamera& camera, const Eigen::Vector3d& fill_camera, int sw,
                    int sh) const;

  RasterStyle style_;
  std::vector<Mesh> meshes_;
  mutable std::mutex mutex_;  ///< guards *frame_
  std::unique_ptr<Frame> frame_;
};

}  // namespace dualasm
