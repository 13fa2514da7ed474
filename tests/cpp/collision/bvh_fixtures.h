#pragma once
// Meshes, poses and FCL's own BVH build / collide, shared by the BVH tests (test_bvh.cpp) and
// the benchmark against FCL (bench/cpp/bvh_vs_fcl.cpp).
#include <fcl/narrowphase/collision.h>

#include <Eigen/Geometry>
#include <cmath>
#include <memory>
#include <random>
#include <vector>

#include "../../../cpp/src/collision/fcl_types.h"
#include "dualasm/collision/triangle_mesh.h"

namespace dualasm::bvh_fixtures {

/// A UV sphere of radius r with `rings` × `segments` quads (two triangles each), lightly
/// perturbed so that no two meshes are equal.
inline TriangleMesh sphere(double r, int rings, int segments, std::mt19937& rng,
                           double noise = 0.0) {
  std::normal_distribution<double> n(0.0, noise);
  TriangleMesh m;
  const int nv = 2 + (rings - 1) * segments;
  m.vertices.resize(nv, 3);
  m.vertices.row(0) << 0, 0, r;
  m.vertices.row(nv - 1) << 0, 0, -r;
  for (int i = 1; i < rings; ++i)
    for (int j = 0; j < segments; ++j) {
      const double th = M_PI * i / rings, ph = 2 * M_PI * j / segments;
      const double rr = r + (noise > 0 ? n(rng) : 0.0);
      m.vertices.row(1 + (i - 1) * segments + j) << rr * std::sin(th) * std::cos(ph),
          rr * std::sin(th) * std::sin(ph), rr * std::cos(th);
    }
  std::vector<Eigen::Vector3i> f;
  const auto at = [&](int i, int j) { return 1 + (i - 1) * segments + (j % segments); };
  for (int j = 0; j < segments; ++j) {
    f.emplace_back(0, at(1, j), at(1, j + 1));
    f.emplace_back(nv - 1, at(rings - 1, j + 1), at(rings - 1, j));
  }
  for (int i = 1; i + 1 < rings; ++i)
    for (int j = 0; j < segments; ++j) {
      f.emplace_back(at(i, j), at(i + 1, j), at(i + 1, j + 1));
      f.emplace_back(at(i, j), at(i + 1, j + 1), at(i, j + 1));
    }
  m.faces.resize(static_cast<Eigen::Index>(f.size()), 3);
  for (std::size_t k = 0; k < f.size(); ++k) m.faces.row(static_cast<Eigen::Index>(k)) = f[k];
  return m;
}

/// A box of half extents h as 12 triangles.
inline TriangleMesh box(const Eigen::Vector3d& h) {
  TriangleMesh m;
  m.vertices.resize(8, 3);
  for (int i = 0; i < 8; ++i)
    m.vertices.row(i) << (i & 1 ? h.x() : -h.x()), (i & 2 ? h.y() : -h.y()),
        (i & 4 ? h.z() : -h.z());
  m.faces.resize(12, 3);
  m.faces << 0, 2, 1, 1, 2, 3, 4, 5, 6, 5, 7, 6, 0, 1, 4, 1, 5, 4, 2, 6, 3, 3, 6, 7, 0, 4, 2, 2, 4,
      6, 1, 3, 5, 3, 7, 5;
  return m;
}

inline std::shared_ptr<FclBvh> fcl_default_bvh(const TriangleMesh& m) {
  std::vector<fcl::Vector3d> p(static_cast<std::size_t>(m.vertices.rows()));
  for (std::size_t i = 0; i < p.size(); ++i)
    p[i] = m.vertices.row(static_cast<Eigen::Index>(i)).transpose();
  std::vector<fcl::Triangle> t(static_cast<std::size_t>(m.faces.rows()));
  for (std::size_t i = 0; i < t.size(); ++i) {
    const auto r = static_cast<Eigen::Index>(i);
    t[i] = fcl::Triangle(m.faces(r, 0), m.faces(r, 1), m.faces(r, 2));
  }
  auto b = std::make_shared<FclBvh>();
  b->beginModel();
  b->addSubModel(p, t);
  b->endModel();
  return b;
}

inline bool fcl_collide(const FclBvh& a, const Eigen::Isometry3d& Ta, const FclBvh& b,
                        const Eigen::Isometry3d& Tb) {
  fcl::CollisionRequestd req;
  fcl::CollisionResultd res;
  return fcl::collide(&a, Ta, &b, Tb, req, res) > 0;
}

inline Eigen::Isometry3d random_pose(std::mt19937& rng, double spread) {
  std::uniform_real_distribution<double> u(-spread, spread);
  std::normal_distribution<double> g;
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::Quaterniond(g(rng), g(rng), g(rng), g(rng)).normalized().toRotationMatrix();
  T.translation() << u(rng), u(rng), u(rng);
  return T;
}

}  // namespace dualasm::bvh_fixtures
