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
#include "../../tests/cpp/collision/bvh_fixtures.h"
#include "dualasm/collision/collision_mesh.h"

using namespace dualasm;
using namespace dualasm::bvh_fixtures;
using Clock = std::chrono::steady_clock;

namespace {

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
    const double ref =
        median_seconds(repeats, [&] { sink += fcl_default_bvh(m)->getNumBVs() & 1; });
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
  const auto piece_ref = fcl_default_bvh(piece);
  int disagreements = 0;
  for (const int rings : {33, 72}) {
    const TriangleMesh part = sphere(0.03, rings, rings, rng, 2e-4);
    const CollisionMesh part_m(part);
    const auto part_ref = fcl_default_bvh(part);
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
