#include <gtest/gtest.h>

#include <array>
#include <cmath>

#include "dualasm/core/errors.h"
#include "dualasm/render/rasterizer.h"

using namespace dualasm;

namespace {

constexpr int kSize = 200;  // square images; yfov 90° makes the focal length kSize / 2 px

/// A square of side 2·half in the plane z = z (camera frame), centred at (cx, cy); two
/// triangles wound towards +z, or away when `flipped`.
TriangleMesh square(double half, double z, double cx = 0, double cy = 0, bool flipped = false) {
  TriangleMesh m;
  m.vertices.resize(4, 3);
  m.vertices << cx - half, cy - half, z, cx + half, cy - half, z, cx + half, cy + half, z,
      cx - half, cy + half, z;
  m.faces.resize(2, 3);
  if (flipped)
    m.faces << 0, 2, 1, 0, 3, 2;
  else
    m.faces << 0, 1, 2, 0, 2, 3;
  return m;
}

/// A flat look: every face is exactly its colour (ambient 1, no lights, linear, no lines).
RasterStyle flat_style() {
  RasterStyle s;
  s.background = {1.0, 1.0, 1.0};
  s.ambient = 1.0;
  s.key_intensity = 0.0;
  s.fill_intensity = 0.0;
  s.gamma = 1.0;
  s.edge_darkening = 0.0;
  return s;
}

RasterCamera wide_camera() {
  RasterCamera c;
  c.yfov = M_PI / 2;
  return c;
}

std::array<int, 3> pixel(const RasterImage& im, int x, int y) {
  const auto* p = im.rgb.data() + 3 * (std::size_t(y) * im.width + x);
  return {p[0], p[1], p[2]};
}

/// Pixels within 40 of `rgb` (bytes) in every channel: covered more than about half.
int count_near(const RasterImage& im, std::array<int, 3> rgb) {
  int n = 0;
  for (int y = 0; y < im.height; ++y)
    for (int x = 0; x < im.width; ++x) {
      const auto p = pixel(im, x, y);
      n += std::abs(p[0] - rgb[0]) < 40 && std::abs(p[1] - rgb[1]) < 40 &&
           std::abs(p[2] - rgb[2]) < 40;
    }
  return n;
}

std::vector<Eigen::Isometry3d> identity_poses(std::size_t n) {
  return std::vector<Eigen::Isometry3d>(n, Eigen::Isometry3d::Identity());
}

const std::array<int, 3> kRed = {204, 51, 51}, kBlue = {51, 51, 204};

}  // namespace

TEST(Rasterizer, SquareCoversItsProjectedArea) {
  for (bool flipped : {false, true}) {  // open mesh: its back is drawn the same
    Rasterizer r(flat_style());
    r.add_mesh(square(0.5, -2.0, 0, 0, flipped), {0.8, 0.2, 0.2});
    const RasterImage im = r.render(identity_poses(1), wide_camera(), kSize, kSize, 3);
    // Half side 0.5 m at 2 m with a focal length of 100 px: 50 × 50 px.
    EXPECT_NEAR(count_near(im, kRed), 2500, 100) << "flipped " << flipped;
    EXPECT_EQ(pixel(im, kSize / 2, kSize / 2), kRed);
    EXPECT_EQ(pixel(im, kSize / 2 + 30, kSize / 2), (std::array<int, 3>{255, 255, 255}));
  }
}

TEST(Rasterizer, ImageAxesFollowTheOpenGLCamera) {
  Rasterizer r(flat_style());
  r.add_mesh(square(0.2, -2.0, 1.0, 1.0), {0.8, 0.2, 0.2});  // camera +x, +y: right, up
  const RasterImage im = r.render(identity_poses(1), wide_camera(), kSize, kSize, 2);
  EXPECT_EQ(pixel(im, 150, 50), kRed);  // x = 100 + 100·1/2, row = 100 − 100·1/2
  EXPECT_NEAR(count_near(im, kRed), 400, 60);
}

TEST(Rasterizer, TheNearerMeshOccludesWhateverTheOrder) {
  for (bool near_first : {true, false}) {
    Rasterizer r(flat_style());
    const TriangleMesh near = square(0.3, -2.0), far = square(0.6, -3.0);
    if (near_first) {
      r.add_mesh(near, {0.8, 0.2, 0.2});
      r.add_mesh(far, {0.2, 0.2, 0.8});
    } else {
      r.add_mesh(far, {0.2, 0.2, 0.8});
      r.add_mesh(near, {0.8, 0.2, 0.2});
    }
    const RasterImage im = r.render(identity_poses(2), wide_camera(), kSize, kSize, 2);
    EXPECT_EQ(pixel(im, 100, 100), kRed);
    EXPECT_EQ(pixel(im, 100 + 17, 100), kBlue);  // far square: half 20 px, near: 15 px
    EXPECT_NEAR(count_near(im, kRed), 900, 80);
    EXPECT_NEAR(count_near(im, kBlue), 1600 - 900, 100);
  }
}

TEST(Rasterizer, AFloorPassingBehindTheCameraIsClippedCleanly) {
  // A 20 m floor 1 m below the camera, from 10 m behind it to 10 m in front: its far edge is
  // 10 px below the centre row; every row below that must be floor, every row above empty.
  TriangleMesh floor;
  floor.vertices.resize(4, 3);
  floor.vertices << -10, -1, 10, 10, -1, 10, 10, -1, -10, -10, -1, -10;
  floor.faces.resize(2, 3);
  floor.faces << 0, 1, 2, 0, 2, 3;
  Rasterizer r(flat_style());
  r.add_mesh(floor, {0.2, 0.2, 0.8});
  const RasterImage im = r.render(identity_poses(1), wide_camera(), kSize, kSize, 2);
  int wrong = 0;
  for (int y = 0; y < kSize; ++y)
    for (int x = 0; x < kSize; ++x) {
      if (y > 98 && y < 112) continue;  // the horizon and the floor's far edge
      wrong += pixel(im, x, y) != (y < 100 ? std::array<int, 3>{255, 255, 255} : kBlue);
    }
  EXPECT_EQ(wrong, 0);
}

TEST(Rasterizer, SharedEdgesLeaveNoGaps) {
  // A fan of thin triangles around the view axis: no background sample may show inside it.
  TriangleMesh fan;
  const int n = 97;
  fan.vertices.resize(n + 1, 3);
  fan.faces.resize(n, 3);
  fan.vertices.row(n) << 0.013, -0.007, -2;
  for (int k = 0; k < n; ++k) {
    const double a = 2 * M_PI * k / n;
    fan.vertices.row(k) << std::cos(a), std::sin(a), -2;
    fan.faces.row(k) << n, k, (k + 1) % n;
  }
  Rasterizer r(flat_style());
  r.add_mesh(fan, {0.2, 0.2, 0.8});
  const RasterImage im = r.render(identity_poses(1), wide_camera(), kSize, kSize, 1);
  int holes = 0;
  for (int y = 60; y < 140; ++y)
    for (int x = 60; x < 140; ++x)
      if (std::hypot(x + 0.5 - 100, y + 0.5 - 100) < 45) holes += pixel(im, x, y) != kBlue;
  EXPECT_EQ(holes, 0);
}

TEST(Rasterizer, EmptyOrFarAwayScenesAreBackground) {
  RasterStyle s = flat_style();
  s.background = {0.2, 0.4, 0.6};
  Rasterizer empty(s);
  const RasterImage im = empty.render({}, wide_camera(), 64, 48, 2);
  ASSERT_EQ(im.rgb.size(), std::size_t(64 * 48 * 3));
  for (int y = 0; y < 48; ++y)
    for (int x = 0; x < 64; ++x) EXPECT_EQ(pixel(im, x, y), (std::array<int, 3>{51, 102, 153}));

  Rasterizer hidden(s);
  hidden.add_mesh(square(0.5, -2.0), {0.8, 0.2, 0.2});
  Eigen::Isometry3d far = Eigen::Isometry3d::Identity();
  far.translation().setConstant(1e4);
  EXPECT_EQ(hidden.render({far}, wide_camera(), 64, 48, 2).rgb, im.rgb);
}

TEST(Rasterizer, LightingFollowsTheCameraFacingNormal) {
  RasterStyle s = flat_style();
  s.ambient = 0.5;
  s.key_intensity = 0.5;
  s.key_direction_camera = {0, 0, 1};  // from the camera: a face towards it is fully lit
  for (bool flipped : {false, true}) {
    Rasterizer r(s);
    r.add_mesh(square(0.5, -2.0, 0, 0, flipped), {0.8, 0.2, 0.2});
    const RasterImage im = r.render(identity_poses(1), wide_camera(), kSize, kSize, 1);
    EXPECT_EQ(pixel(im, 100, 100), kRed);
  }
}

TEST(Rasterizer, SilhouettesAreDarkerAndRenderingIsDeterministic) {
  RasterStyle s = flat_style();
  s.edge_darkening = 0.5;
  Rasterizer r(s);
  r.add_mesh(square(0.5, -2.0), {0.8, 0.2, 0.2});
  const RasterImage a = r.render(identity_poses(1), wide_camera(), kSize, kSize, 2);
  EXPECT_LT(pixel(a, 75, 100)[0], pixel(a, 100, 100)[0]);  // the left border, x = 100 − 25
  EXPECT_EQ(a.rgb, r.render(identity_poses(1), wide_camera(), kSize, kSize, 2).rgb);
}

TEST(Rasterizer, BadInputThrowsInputError) {
  Rasterizer r;
  r.add_mesh(square(0.5, -2.0), {0.8, 0.2, 0.2});
  const auto poses = identity_poses(1);
  const RasterCamera cam = wide_camera();
  EXPECT_THROW(r.render(poses, cam, 0, 10), InputError);
  EXPECT_THROW(r.render(poses, cam, 10, 9000), InputError);
  EXPECT_THROW(r.render(poses, cam, 10, 10, 5), InputError);
  EXPECT_THROW(r.render(identity_poses(2), cam, 10, 10), InputError);
  RasterCamera bad = cam;
  bad.yfov = 4.0;
  EXPECT_THROW(r.render(poses, bad, 10, 10), InputError);
  bad = cam;
  bad.znear = 0;
  EXPECT_THROW(r.render(poses, bad, 10, 10), InputError);
  EXPECT_THROW(r.add_mesh(square(0.5, -2.0), {1.5, 0, 0}), InputError);
  EXPECT_THROW(r.add_mesh(TriangleMesh{}, {0.5, 0.5, 0.5}), MeshError);
  RasterStyle style;
  style.edge_darkening = 2;
  EXPECT_THROW(Rasterizer{style}, InputError);
}
