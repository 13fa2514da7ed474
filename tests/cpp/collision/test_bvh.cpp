// The collision stage's own BVH (bvh_build.cpp) and traversal (bvh_collide.cpp) against FCL.
#include <fcl/narrowphase/collision.h>
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <random>
#include <vector>

#include "../../../cpp/src/collision/bvh_collide.h"
#include "bvh_fixtures.h"
#include "dualasm/collision/collision_mesh.h"

using namespace dualasm;
using namespace dualasm::bvh_fixtures;

namespace {

/// Triangles below node k.
void collect(const FclBvh& b, int k, std::vector<int>& out) {
  const auto& n = b.getBV(k);
  if (n.first_child < 0) {
    out.push_back(-(n.first_child + 1));
    return;
  }
  collect(b, n.first_child, out);
  collect(b, n.first_child + 1, out);
}

}  // namespace

TEST(Bvh, EveryNodeEnclosesItsTriangles) {
  std::mt19937 rng(1);
  const TriangleMesh mesh = sphere(0.05, 71, 71, rng, 1e-4);  // ~10k triangles
  ASSERT_GT(mesh.faces.rows(), 9000);
  const CollisionMesh cm(mesh);
  const FclBvh& b = *cm.fcl().bvh;
  ASSERT_EQ(b.getNumBVs(), 2 * mesh.faces.rows() - 1);
  const double tol = 1e-12;
  for (int k = 0; k < b.getNumBVs(); ++k) {
    const auto& bv = b.getBV(k).bv;
    const Eigen::Matrix3d& A = bv.obb.axis;
    ASSERT_LT((A.transpose() * A - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff(), 1e-12);
    ASSERT_NEAR(A.determinant(), 1.0, 1e-12);
    ASSERT_EQ(bv.rss.axis, A);
    std::vector<int> tris;
    collect(b, k, tris);
    for (int t : tris)
      for (int c = 0; c < 3; ++c) {
        const Eigen::Vector3d p = mesh.vertices.row(mesh.faces(t, c)).transpose();
        const Eigen::Vector3d q = A.transpose() * (p - bv.obb.To);
        ASSERT_TRUE((q.cwiseAbs().array() <= bv.obb.extent.array() + tol).all())
            << "node " << k << " box misses a vertex of triangle " << t;
        Eigen::Vector3d s = A.transpose() * (p - bv.rss.To);
        s[0] -= std::clamp(s[0], 0.0, bv.rss.l[0]);
        s[1] -= std::clamp(s[1], 0.0, bv.rss.l[1]);
        ASSERT_LE(s.norm(), bv.rss.r + tol)
            << "node " << k << " swept sphere misses a vertex of triangle " << t;
      }
    EXPECT_GE(cm.fcl().radius[static_cast<std::size_t>(k)], bv.obb.extent.norm());
  }
}

TEST(Bvh, TraversalEqualsFclCollide) {
  // A small convex piece (a finger-like box, and a coarse sphere) against a 2k-triangle part,
  // at random poses around it: our traversal over our BVHs answers as fcl::collide does over
  // FCL-built BVHs, and as fcl::collide does over ours.
  std::mt19937 rng(2);
  const TriangleMesh part = sphere(0.03, 33, 32, rng, 2e-4);
  const TriangleMesh pieces[2] = {box({0.01, 0.004, 0.025}), sphere(0.012, 6, 8, rng)};
  const CollisionMesh part_m(part);
  const auto part_ref = fcl_default_bvh(part);
  int hits = 0, n = 0;
  for (const auto& piece : pieces) {
    const CollisionMesh piece_m(piece);
    const auto piece_ref = fcl_default_bvh(piece);
    for (int i = 0; i < 10000; ++i, ++n) {
      const Eigen::Isometry3d Ta = random_pose(rng, 0.045), Tb = random_pose(rng, 0.005);
      const bool ref = fcl_collide(*piece_ref, Ta, *part_ref, Tb);
      ASSERT_EQ(bvh_collide(piece_m.fcl(), Ta, part_m.fcl(), Tb), ref) << "pose " << i;
      ASSERT_EQ(bvh_collide(part_m.fcl(), Tb, piece_m.fcl(), Ta), ref) << "pose " << i;
      ASSERT_EQ(fcl_collide(*piece_m.fcl().bvh, Ta, *part_m.fcl().bvh, Tb), ref) << "pose " << i;
      hits += ref;
    }
  }
  EXPECT_GT(hits, n / 5);
  EXPECT_LT(hits, 4 * n / 5);
}

TEST(Bvh, DegenerateTrianglesStillEnclosed) {
  // Collinear and repeated-vertex triangles take the covariance path and must not break it.
  TriangleMesh m;
  m.vertices.resize(6, 3);
  m.vertices << 0, 0, 0, 1, 0, 0, 2, 0, 0, 0, 1, 0, 0, 1, 0, 0, 0, 1;
  m.faces.resize(4, 3);
  m.faces << 0, 1, 2, 3, 4, 4, 0, 3, 5, 1, 2, 5;
  const CollisionMesh cm(m);
  const FclBvh& b = *cm.fcl().bvh;
  for (int k = 0; k < b.getNumBVs(); ++k) {
    const auto& bv = b.getBV(k).bv;
    std::vector<int> tris;
    collect(b, k, tris);
    for (int t : tris)
      for (int c = 0; c < 3; ++c) {
        const Eigen::Vector3d p = m.vertices.row(m.faces(t, c)).transpose();
        const Eigen::Vector3d q = bv.obb.axis.transpose() * (p - bv.obb.To);
        EXPECT_TRUE(bv.obb.axis.allFinite());
        EXPECT_TRUE((q.cwiseAbs().array() <= bv.obb.extent.array() + 1e-12).all());
      }
  }
}
