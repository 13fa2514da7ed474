// Our BVH (build: bvh_build.cpp; traversal: bvh_collide.cpp) against FCL's own on the same
// meshes and poses: BVH build time, and mesh-mesh collision queries with fcl::collide as the
// baseline, measured in the same run. Prints medians of repeated runs and the ratios; exits 1
// if the two ever disagree (the answers must be FCL's).
//
//   bench_bvh_vs_fcl [--quick]     (built with -DDUALASM_BUILD_TESTS=ON into build/py/bench/)
#include <fcl/narrowphase/collision.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <random>
#include <vector>

#include "../../cpp/src/collision/bvh_collide.h"
#include "dualasm/collision/collision_mesh.h"

using namespace dualasm;
using Clock = std::chrono::steady_clock;

namespace {

/// A lightly perturbed UV sphere: `rings` × `segments` quads, two triangles each.
TriangleMesh sphere(double r, int rings, int segments, std::mt19937& rng, double noise) {
  std::normal_distribution<double> n(0.0, noise);
  TriangleMesh m;
  const int nv = 2 + (rings - 1) * segments;
  m.vertices.resize(nv, 3);
  m.vertices.row(0) << 0, 0, r;
  m.vertices.row(nv - 1) << 0, 0, -r;
  for (int i = 1; i < rings; ++i)
    for (int j = 0; j < segments; ++j) {
      const double th = M_PI * i / rings, ph = 2 * M_PI * j / segments, rr = r + n(rng);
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

/// FCL's own BVHModel<OBBRSS> build (its default split and fitter).
std::shared_ptr<FclBvh> fcl_bvh(const TriangleMesh& m) {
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

bool fcl_collide(const FclBvh& a, const Eigen::Isometry3d& Ta, const FclBvh& b,
                 const Eigen::Isometry3d& Tb) {
  fcl::CollisionRequestd req;
  fcl::CollisionResultd res;
  return fcl::collide(&a, Ta, &b, Tb, req, res) > 0;
}

Eigen::Isometry3d random_pose(std::mt19937& rng, double spread) {
  std::uniform_real_distribution<double> u(-spread, spread);
  std::normal_distribution<double> g;
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::Quaterniond(g(rng), g(rng), g(rng), g(rng)).normalized().toRotationMatrix();
  T.translation() << u(rng), u(rng), u(rng);
  return T;
}

template <class F>
double median_seconds(int repeats, F&& f) {
  std::vector<double> t;
  for (int r = 0; r < repeats; ++r) {
    const auto t0 = Clock::now();
    f();
    t.push_back(std::chrono::duration<double>(Clock::now() - t0).count());
  }
  std::sort(t.begin(), t.end());
  return t[t.size() / 2];
}

volatile int sink = 0;  // keeps the timed work from being optimised away

}  // namespace

int main(int argc, char** argv) {
  const bool quick = argc > 1 && std::strcmp(argv[1], "--quick") == 0;
  const int repeats = quick ? 3 : 9, poses = quick ? 500 : 20000;
  std::mt19937 rng(7);
  std::printf("BVH build and mesh-mesh collision: ours vs FCL's (median of %d runs%s)\n", repeats,
              quick ? ", --quick: sizes too small to mean much" : "");

  std::printf("\n%-26s %12s %12s %8s\n", "build", "ours (ms)", "FCL (ms)", "FCL/ours");
  for (const int rings : {12, 40, 72}) {
    const TriangleMesh m = sphere(0.03, rings, rings, rng, 2e-4);
    const double ours = median_seconds(repeats, [&] { sink += CollisionMesh(m).hash() & 1; });
    const double ref = median_seconds(repeats, [&] { sink += fcl_bvh(m)->getNumBVs() & 1; });
    std::printf("%6ld triangles            %12.3f %12.3f %7.2fx\n",
                static_cast<long>(m.faces.rows()), 1e3 * ours, 1e3 * ref, ref / ours);
  }

  // A hand-piece-sized box and a 2k / 10k-triangle part, at random poses around each other;
  // about half the poses collide. Both sides query the same BVH pair for a fair traversal test,
  // and fcl::collide over FCL-built BVHs is shown too.
  std::printf("\n%-26s %12s %12s %12s %8s\n", "collide (per query)", "ours (us)", "FCL ours-BVH",
              "FCL own-BVH", "FCL/ours");
  const TriangleMesh piece = sphere(0.012, 6, 8, rng, 0.0);
  const CollisionMesh piece_m(piece);
  const auto piece_ref = fcl_bvh(piece);
  int disagreements = 0;
  for (const int rings : {33, 72}) {
    const TriangleMesh part = sphere(0.03, rings, rings, rng, 2e-4);
    const CollisionMesh part_m(part);
    const auto part_ref = fcl_bvh(part);
    std::vector<Eigen::Isometry3d> Ta(poses), Tb(poses);
    for (int i = 0; i < poses; ++i)
      Ta[i] = random_pose(rng, 0.045), Tb[i] = random_pose(rng, 0.005);
    int hits = 0;
    for (int i = 0; i < poses; ++i) {
      const bool ours = bvh_collide(piece_m.fcl(), Ta[i], part_m.fcl(), Tb[i]);
      const bool ref = fcl_collide(*piece_ref, Ta[i], *part_ref, Tb[i]);
      disagreements += ours != ref;
      hits += ref;
    }
    const auto run = [&](auto&& query) {
      return median_seconds(repeats,
                            [&] {
                              int h = 0;
                              for (int i = 0; i < poses; ++i) h += query(i);
                              sink += h;
                            }) /
             poses;
    };
    const double ours =
        run([&](int i) { return bvh_collide(piece_m.fcl(), Ta[i], part_m.fcl(), Tb[i]); });
    const double fcl_on_ours = run(
        [&](int i) { return fcl_collide(*piece_m.fcl().bvh, Ta[i], *part_m.fcl().bvh, Tb[i]); });
    const double fcl_own =
        run([&](int i) { return fcl_collide(*piece_ref, Ta[i], *part_ref, Tb[i]); });
    std::printf("%6ld-tri part, %3d%% hits  %12.3f %12.3f %12.3f %7.2fx\n",
                static_cast<long>(part.faces.rows()), 100 * hits / poses, 1e6 * ours,
                1e6 * fcl_on_ours, 1e6 * fcl_own, fcl_own / ours);
  }
  std::printf("\nanswers differing from fcl::collide: %d\n", disagreements);
  return disagreements == 0 ? 0 : 1;
}
