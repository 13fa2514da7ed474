#include "dualasm/render/rasterizer.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <limits>
#include <string>

#include "dualasm/core/errors.h"

namespace dualasm {
namespace {

// Per sample the face buffer holds a face id (0: nothing drawn, the background) and, in its
// top bit, whether the sample lies on an edge line.
constexpr std::uint32_t kBackground = 0;
constexpr std::uint32_t kEdgeBit = 1u << 31;
constexpr std::uint32_t kMaxFaces = kEdgeBit - 1;
constexpr int kMaxSize = 8192;
constexpr int kMaxSupersampling = 4;

void require(bool ok, const std::string& message) {
  if (!ok) throw InputError(message);
}

std::uint32_t pack_rgb(const Eigen::Vector3d& c) {
  auto byte = [](double v) {
    return static_cast<std::uint32_t>(std::lround(std::clamp(v, 0.0, 1.0) * 255.0));
  };
  return byte(c.x()) | byte(c.y()) << 8 | byte(c.z()) << 16;
}

void check_style(const RasterStyle& s) {
  const std::string hint = " (RasterStyle)";
  require(s.background.allFinite() && s.background.minCoeff() >= 0 && s.background.maxCoeff() <= 1,
          "background must be RGB in 0..1" + hint);
  for (double v : {s.ambient, s.key_intensity, s.fill_intensity})
    require(std::isfinite(v) && v >= 0, "light intensities must be finite and >= 0" + hint);
  require(s.key_direction_camera.allFinite() && s.key_direction_camera.norm() > 0 &&
              s.fill_direction_world.allFinite() && s.fill_direction_world.norm() > 0,
          "light directions must be finite, non-zero 3-vectors" + hint);
  require(std::isfinite(s.gamma) && s.gamma > 0, "gamma must be > 0 (1 = linear)" + hint);
  require(std::isfinite(s.edge_darkening) && s.edge_darkening >= 0 && s.edge_darkening <= 1,
          "edge_darkening must be in 0..1 (0 draws no edges)" + hint);
  require(std::isfinite(s.crease_degrees) && s.crease_degrees >= 0 && s.crease_degrees <= 180,
          "crease_degrees must be in 0..180" + hint);
}

void check_camera(const RasterCamera& c) {
  require(c.T_world_camera.matrix().allFinite(), "camera pose has non-finite entries");
  require(std::isfinite(c.yfov) && c.yfov > 0 && c.yfov < M_PI,
          "camera yfov must be in (0, pi) rad, got " + std::to_string(c.yfov));
  require(std::isfinite(c.znear) && c.znear > 0 && std::isfinite(c.zfar) && c.zfar > c.znear,
          "camera clipping needs 0 < znear < zfar (m), got znear " + std::to_string(c.znear) +
              ", zfar " + std::to_string(c.zfar));
}

/// A vertex in sample coordinates (x right, y down) with 1 / its distance along the view axis,
/// which is linear across a projected triangle (depth is not).
struct ScreenVertex {
  double x, y, inv_depth;
};

/// Where the view maps camera points into the supersampled image.
struct Projection {
  double focal, cx, cy;
  ScreenVertex operator()(const Eigen::Vector3d& p) const {
    const double inv = 1.0 / -p.z();
    return {cx + focal * p.x() * inv, cy - focal * p.y() * inv, inv};
  }
};

/// Edge function of a triangle edge, always from its lexicographically smaller endpoint: the
/// two triangles sharing an edge compute bit-identical values, so no sample on it is missed.
struct Edge {
  double px, py, dx, dy;
  double sign;  ///< the inside of the triangle has sign · E ≥ 0
  double row_term(double y) const { return dx * (y - py); }
  double at(double row, double x) const { return sign * (row - dy * (x - px)); }
};

Edge make_edge(const ScreenVertex& a, const ScreenVertex& b, const ScreenVertex& opposite) {
  const bool ordered = a.x < b.x || (a.x == b.x && a.y < b.y);
  const ScreenVertex& p = ordered ? a : b;
  const ScreenVertex& q = ordered ? b : a;
  Edge e{p.x, p.y, q.x - p.x, q.y - p.y, 1.0};
  e.sign = e.at(e.row_term(opposite.y), opposite.x) >= 0 ? 1.0 : -1.0;
  return e;
}

/// inv_depth = gx · x + gy · y + c0 over the triangle's plane.
struct DepthPlane {
  double gx, gy, c0;
  double at(double x, double y) const { return gx * x + gy * y + c0; }
};

DepthPlane depth_plane(const ScreenVertex& a, const ScreenVertex& b, const ScreenVertex& c,
                       double area) {
  const double bz = b.inv_depth - a.inv_depth, cz = c.inv_depth - a.inv_depth;
  const double gx = (bz * (c.y - a.y) - cz * (b.y - a.y)) / area;
  const double gy = (cz * (b.x - a.x) - bz * (c.x - a.x)) / area;
  return {gx, gy, a.inv_depth - gx * a.x - gy * a.y};
}

/// Depths are stored as the bits of a positive float (inverse depth), which order like the
/// floats themselves: integer compares vectorise where float selects do not.
std::int32_t depth_key(float inv_depth) {
  std::int32_t key;
  std::memcpy(&key, &inv_depth, sizeof key);
  return key;
}

float inv_depth_of(std::int32_t key) {
  float z;
  std::memcpy(&z, &key, sizeof z);
  return z;
}

/// A projected triangle waiting to be drawn, with the sample rows it covers.
struct Triangle {
  ScreenVertex a, b, c;
  std::uint32_t face;
  int row_min, row_max;
};

/// Sample rows [row0, row0 + rows) of the image, `width` samples wide, in band buffers that
/// stay in cache while every triangle crossing them is drawn.
struct Band {
  int width, row0, rows;
  std::int32_t* depth;
  std::uint32_t* face;
};

/// Narrows [lo, hi] to where the row at `row` (an edge's row term) is inside the edge; false
/// when the row misses the triangle.
bool clip_span(const Edge& e, double row, double& lo, double& hi) {
  if (e.dy == 0) return e.sign * row >= 0;
  const double x = e.px + row / e.dy;
  if (e.sign * e.dy > 0)
    hi = std::min(hi, x);
  else
    lo = std::max(lo, x);
  return lo <= hi;
}

/// Depth-tested fill of samples [a, b] of a row, all inside the triangle: branch-free (and the
/// buffers restrict-qualified) so that it vectorises.
void fill_span(std::int32_t* __restrict depth, std::uint32_t* __restrict face, int a, int b,
               float z0, float dz, std::uint32_t id) {
  for (int i = a; i <= b; ++i) {
    const std::int32_t z = depth_key(z0 + dz * float(i)), d = depth[i];
    const bool nearer = z > d;
    depth[i] = nearer ? z : d;
    face[i] = nearer ? id : face[i];
  }
}

/// Z-buffered fill of the part of a triangle in a band (sample centres at +0.5): each row's
/// span comes from the edges, with one sample of slack tested exactly, so big faces cost their
/// area, not their bounding box.
void draw_triangle(const Band& band, const Triangle& t) {
  const ScreenVertex &a = t.a, &b = t.b, &c = t.c;
  const double area = (b.x - a.x) * (c.y - a.y) - (c.x - a.x) * (b.y - a.y);
  const double x_min = std::max(std::min({a.x, b.x, c.x}), 0.0);
  const double x_max = std::min(std::max({a.x, b.x, c.x}), double(band.width));
  const int j0 = std::max(t.row_min, band.row0);
  const int j1 = std::min(t.row_max, band.row0 + band.rows - 1);
  if (j0 > j1) return;
  const std::array<Edge, 3> edges = {make_edge(a, b, c), make_edge(b, c, a), make_edge(c, a, b)};
  const DepthPlane plane = depth_plane(a, b, c, area);
  const float z_lo = float(std::min({a.inv_depth, b.inv_depth, c.inv_depth}));
  const float z_hi = float(std::max({a.inv_depth, b.inv_depth, c.inv_depth}));
  const std::uint32_t id = t.face;
  for (int j = j0; j <= j1; ++j) {
    const double y = j + 0.5;
    const std::array<double, 3> row = {edges[0].row_term(y), edges[1].row_term(y),
                                       edges[2].row_term(y)};
    double lo = x_min, hi = x_max;
    if (!clip_span(edges[0], row[0], lo, hi) || !clip_span(edges[1], row[1], lo, hi) ||
        !clip_span(edges[2], row[2], lo, hi))
      continue;
    // Samples more than one sample inside the analytic span need no test; the rest are
    // tested exactly, so that shared edges stay watertight.
    const int first = int(std::ceil(lo - 0.5)), last = int(std::floor(hi - 0.5));
    const int i0 = std::max(0, first - 1), i1 = std::min(band.width - 1, last + 1);
    const int sure0 = first + 1, sure1 = last - 1;
    const std::size_t offset = std::size_t(j - band.row0) * band.width;
    std::int32_t* depth = band.depth + offset;
    std::uint32_t* face = band.face + offset;
    const float z0 = float(plane.at(0.5, y)), dz = float(plane.gx);
    auto inside = [&](int i) {
      const double x = i + 0.5;
      return edges[0].at(row[0], x) >= 0 && edges[1].at(row[1], x) >= 0 &&
             edges[2].at(row[2], x) >= 0;
    };
    auto plot = [&](int i) {  // clamped: plane values just outside the triangle overshoot
      const std::int32_t z = depth_key(std::min(std::max(z0 + dz * float(i), z_lo), z_hi));
      if (z > depth[i]) {
        depth[i] = z;
        face[i] = id;
      }
    };
    const int a = std::max(i0, sure0), b = std::min(i1, sure1);
    for (int i = i0; i <= std::min(i1, a - 1); ++i)
      if (inside(i)) plot(i);
    fill_span(depth, face, a, b, z0, dz, id);
    for (int i = std::max(i0, std::max(a, b + 1)); i <= i1; ++i)
      if (inside(i)) plot(i);
  }
}

/// Where edge p→q (p inside the near plane, q outside) crosses it. Always interpolated from
/// the inside end, so the two faces sharing a clipped edge get the same point.
Eigen::Vector3d near_crossing(const Eigen::Vector3d& p, const Eigen::Vector3d& q, double znear) {
  const double t = (-znear - p.z()) / (q.z() - p.z());
  Eigen::Vector3d x = p + t * (q - p);
  x.z() = -znear;
  return x;
}

/// The part of a camera-frame triangle in front of the near plane: 0, 3 or 4 vertices.
int clip_near(const std::array<Eigen::Vector3d, 3>& tri, double znear,
              std::array<Eigen::Vector3d, 4>& out) {
  int n = 0;
  for (int k = 0; k < 3; ++k) {
    const Eigen::Vector3d& p = tri[k];
    const Eigen::Vector3d& q = tri[(k + 1) % 3];
    const bool p_in = p.z() <= -znear, q_in = q.z() <= -znear;
    if (p_in) out[n++] = p;
    if (p_in != q_in) out[n++] = p_in ? near_crossing(p, q, znear) : near_crossing(q, p, znear);
  }
  return n;
}

/// True when a sphere (camera frame) lies wholly outside the view frustum.
bool outside_frustum(const Eigen::Vector3d& c, double r, const RasterCamera& cam, double aspect) {
  if (c.z() - r > -cam.znear || -c.z() - r > cam.zfar) return true;
  const double ty = std::tan(cam.yfov / 2), tx = ty * aspect;
  // Side planes through the eye; n · c > r means outside (normals point out, unnormalised).
  const double ny = std::sqrt(1 + ty * ty), nx = std::sqrt(1 + tx * tx);
  return (c.y() + ty * c.z()) / ny > r || (-c.y() + ty * c.z()) / ny > r ||
         (c.x() + tx * c.z()) / nx > r || (-c.x() + tx * c.z()) / nx > r;
}

/// Packed RGB of a face lit with its camera-facing unit normal n (camera frame).
std::uint32_t shade(const Eigen::Vector3d& rgb, const Eigen::Vector3d& n,
                    const Eigen::Vector3d& key, const Eigen::Vector3d& fill, const RasterStyle& s) {
  const double light = s.ambient + s.key_intensity * std::max(0.0, n.dot(key)) +
                       s.fill_intensity * std::max(0.0, n.dot(fill));
  const Eigen::Vector3d lit = (rgb * light).cwiseMin(1.0);
  const double e = 1.0 / s.gamma;
  return pack_rgb({std::pow(lit.x(), e), std::pow(lit.y(), e), std::pow(lit.z(), e)});
}

/// Edge lines: where two neighbouring samples show different faces, the nearer one is marked
/// when the faces belong to different meshes, meet at a crease or are a depth step apart
/// (a mesh in front of another part of itself); next to the background, the drawn one is.
struct EdgeRule {
  const std::vector<std::uint32_t>& mesh;
  const std::vector<Eigen::Vector3f>& normal;
  float cos_crease;

  void apply(std::uint32_t& a, std::int32_t key_a, std::uint32_t& b, std::int32_t key_b) const {
    const std::uint32_t fa = a & ~kEdgeBit, fb = b & ~kEdgeBit;
    if (fa == fb) return;
    if (fa == kBackground || fb == kBackground) {
      (fa == kBackground ? b : a) |= kEdgeBit;
      return;
    }
    const float za = inv_depth_of(key_a), zb = inv_depth_of(key_b);
    const bool a_near = za >= zb;
    const float step = a_near ? za - zb : zb - za;
    if (mesh[fa] != mesh[fb] || normal[fa].dot(normal[fb]) < cos_crease ||
        step > 0.02f * std::max(za, zb))
      (a_near ? a : b) |= kEdgeBit;
  }
};

/// Marks the edge samples of `rows` rows of a band (each neighbour pair looked at once; runs
/// of one face, the common case, are skipped eight samples at a time).
void mark_edges(std::uint32_t* face, const std::int32_t* depth, int sw, int rows,
                const EdgeRule& rule) {
  for (int j = 0; j < rows; ++j) {
    std::uint32_t* row = face + std::size_t(j) * sw;
    const std::int32_t* z = depth + std::size_t(j) * sw;
    const bool has_next = j + 1 < rows;
    auto visit = [&](int i) {
      const std::uint32_t f = row[i] & ~kEdgeBit;
      if (i + 1 < sw && f != (row[i + 1] & ~kEdgeBit))
        rule.apply(row[i], z[i], row[i + 1], z[i + 1]);
      if (has_next && f != (row[i + sw] & ~kEdgeBit))
        rule.apply(row[i], z[i], row[i + sw], z[i + sw]);
    };
    int i = 0;
    for (; i + 8 < sw; i += 8) {
      std::uint32_t diff = 0;
      for (int k = 0; k < 8; ++k) diff |= row[i + k] ^ row[i + k + 1];
      if (has_next)
        for (int k = 0; k < 8; ++k) diff |= row[i + k] ^ row[i + k + sw];
      if ((diff & ~kEdgeBit) == 0) continue;
      for (int k = 0; k < 8; ++k) visit(i + k);
    }
    for (; i < sw; ++i) visit(i);
  }
}

/// RGB bytes spread over 16-bit lanes, so that up to 256 samples add in one integer.
std::uint64_t spread(std::uint32_t rgb) {
  return (rgb & 0xff) | std::uint64_t((rgb >> 8) & 0xff) << 16 |
         std::uint64_t((rgb >> 16) & 0xff) << 32;
}

std::uint32_t darken(std::uint32_t rgb, double factor) {
  auto channel = [&](int shift) {
    return std::uint32_t(std::lround(((rgb >> shift) & 0xff) * factor)) << shift;
  };
  return channel(0) | channel(8) | channel(16);
}

/// Box-filters SS × SS samples per pixel into `pixel_rows` rows of RGB bytes. `lit` holds, per
/// face id, the spread colour then the spread darkened (edge) colour.
template <int SS>
void resolve(const std::uint32_t* face, const std::vector<std::uint64_t>& lit, int width,
             int pixel_rows, std::uint8_t* out) {
  const std::size_t sw = std::size_t(width) * SS;
  // Rounded division by SS² as a multiply: exact for the sums of at most 16 bytes.
  constexpr std::uint32_t n = SS * SS, scale = ((1u << 20) + n - 1) / n;
  auto mean = [&](std::uint64_t lane) { return std::uint8_t(((lane + n / 2) * scale) >> 20); };
  for (int y = 0; y < pixel_rows; ++y) {
    const std::uint32_t* rows = face + std::size_t(y) * SS * sw;
    for (int x = 0; x < width; ++x, out += 3) {
      std::uint64_t sum = 0;
      for (int j = 0; j < SS; ++j)
        for (int i = 0; i < SS; ++i) {
          const std::uint32_t f = rows[j * sw + std::size_t(x) * SS + i];
          sum += lit[2 * std::size_t(f & ~kEdgeBit) + (f >> 31)];
        }
      out[0] = mean(sum & 0xffff);
      out[1] = mean((sum >> 16) & 0xffff);
      out[2] = mean((sum >> 32) & 0xffff);
    }
  }
}

void resolve(int ss, const std::uint32_t* face, const std::vector<std::uint64_t>& lit, int width,
             int pixel_rows, std::uint8_t* out) {
  switch (ss) {
    case 1:
      return resolve<1>(face, lit, width, pixel_rows, out);
    case 2:
      return resolve<2>(face, lit, width, pixel_rows, out);
    case 3:
      return resolve<3>(face, lit, width, pixel_rows, out);
    default:
      return resolve<4>(face, lit, width, pixel_rows, out);
  }
}

constexpr int kBandPixelRows = 16;  // band buffers of 800 px × 2² samples × 16 rows: ~0.4 MB

/// Bands of band_rows sample rows; band b holds rows [b·band_rows − 1, (b+1)·band_rows], one
/// row of apron on each side so that edge lines across band borders are found.
struct Bands {
  int band_rows, count;
  int first_of(const Triangle& t) const { return t.row_min == 0 ? 0 : (t.row_min - 1) / band_rows; }
  int last_of(const Triangle& t) const { return std::min(count - 1, (t.row_max + 1) / band_rows); }
};

}  // namespace

struct Rasterizer::Frame {
  std::vector<std::int32_t> depth;      ///< per band sample: depth_key(inverse depth)
  std::vector<std::uint32_t> face;      ///< per band sample: face id | edge bit (0: background)
  std::vector<std::uint32_t> color;     ///< per face id: packed lit RGB (0: background)
  std::vector<std::uint32_t> mesh;      ///< per face id: mesh index
  std::vector<Eigen::Vector3f> normal;  ///< per face id: camera frame, facing the camera
  std::vector<std::uint64_t> lit;       ///< per face id: spread colour, spread edge colour
  std::vector<Triangle> triangles;      ///< projected, in front of the near plane
  std::vector<std::vector<std::uint32_t>> bins;  ///< per band: the triangles crossing it
  std::vector<Eigen::Vector3d> camera_vertices;  ///< of the mesh being projected
  std::vector<ScreenVertex> screen_vertices;     ///< of the mesh being projected (if in front)
};

Rasterizer::Rasterizer(const RasterStyle& style) : style_(style), frame_(new Frame) {
  check_style(style_);
  style_.key_direction_camera.normalize();
  style_.fill_direction_world.normalize();
}

Rasterizer::~Rasterizer() = default;

std::size_t Rasterizer::add_mesh(const TriangleMesh& mesh, const Eigen::Vector3d& rgb) {
  const std::string what = "rasterizer mesh " + std::to_string(meshes_.size());
  validate_mesh(mesh, what);
  require(rgb.allFinite() && rgb.minCoeff() >= 0 && rgb.maxCoeff() <= 1,
          what + ": colour must be RGB in 0..1");
  Mesh m{mesh, rgb, Eigen::Vector3d::Zero(), 0.0};
  const Eigen::Vector3d lo = mesh.vertices.colwise().minCoeff();
  const Eigen::Vector3d hi = mesh.vertices.colwise().maxCoeff();
  m.center = (lo + hi) / 2;
  m.radius = (mesh.vertices.rowwise() - m.center.transpose()).rowwise().norm().maxCoeff();
  meshes_.push_back(std::move(m));
  return meshes_.size() - 1;
}

namespace {

/// Appends the triangle if it covers any sample of the sw × sh image.
void keep_triangle(const ScreenVertex& a, const ScreenVertex& b, const ScreenVertex& c,
                   std::uint32_t face, int sw, int sh, std::vector<Triangle>& out) {
  const double area = (b.x - a.x) * (c.y - a.y) - (c.x - a.x) * (b.y - a.y);
  if (!(std::abs(area) > 1e-12)) return;  // degenerate on screen (or NaN)
  if (std::max({a.x, b.x, c.x}) < 0 || std::min({a.x, b.x, c.x}) > sw) return;
  const int j0 = std::max(0, int(std::ceil(std::min({a.y, b.y, c.y}) - 0.5)));
  const int j1 = std::min(sh - 1, int(std::floor(std::max({a.y, b.y, c.y}) - 0.5)));
  if (j0 <= j1) out.push_back({a, b, c, face, j0, j1});
}

}  // namespace

void Rasterizer::project_mesh(std::size_t index, const Eigen::Isometry3d& T_camera_mesh,
                              const RasterCamera& camera, const Eigen::Vector3d& fill_camera,
                              int sw, int sh) const {
  const Mesh& m = meshes_[index];
  if (outside_frustum(T_camera_mesh * m.center, m.radius, camera, double(sw) / sh)) return;
  Frame& f = *frame_;
  const auto nv = std::size_t(m.mesh.vertices.rows());
  f.camera_vertices.resize(nv);
  f.screen_vertices.resize(nv);
  const auto& cam = f.camera_vertices;
  const auto& screen = f.screen_vertices;
  const Projection project{0.5 * sh / std::tan(camera.yfov / 2), 0.5 * sw, 0.5 * sh};
  for (std::size_t v = 0; v < nv; ++v) {
    f.camera_vertices[v] = T_camera_mesh * m.mesh.vertices.row(Eigen::Index(v)).transpose();
    if (cam[v].z() <= -camera.znear) f.screen_vertices[v] = project(cam[v]);
  }
  const auto& faces = m.mesh.faces;
  const double z_in = -camera.znear;
  for (Eigen::Index k = 0; k < faces.rows(); ++k) {
    const int ia = faces(k, 0), ib = faces(k, 1), ic = faces(k, 2);
    const int in = int(cam[ia].z() <= z_in) + int(cam[ib].z() <= z_in) + int(cam[ic].z() <= z_in);
    if (in == 0) continue;
    Eigen::Vector3d n = (cam[ib] - cam[ia]).cross(cam[ic] - cam[ia]);
    const double len = n.norm();
    if (!(len > 0)) continue;
    n /= len;
    if (n.dot(cam[ia]) > 0) n = -n;  // the camera is at the origin: face it
    if (f.color.size() >= kMaxFaces) throw InputError("rasterizer: more than 2^31 faces");
    const auto id = std::uint32_t(f.color.size());
    f.color.push_back(shade(m.rgb, n, style_.key_direction_camera, fill_camera, style_));
    f.mesh.push_back(std::uint32_t(index));
    f.normal.push_back(n.cast<float>());
    if (in == 3) {
      keep_triangle(screen[ia], screen[ib], screen[ic], id, sw, sh, f.triangles);
    } else {
      std::array<Eigen::Vector3d, 4> poly;
      const int count = clip_near({cam[ia], cam[ib], cam[ic]}, camera.znear, poly);
      for (int t = 1; t + 1 < count; ++t)
        keep_triangle(project(poly[0]), project(poly[t]), project(poly[t + 1]), id, sw, sh,
                      f.triangles);
    }
  }
}

RasterImage Rasterizer::render(const std::vector<Eigen::Isometry3d>& T_world_mesh,
                               const RasterCamera& camera, int width, int height,
                               int supersampling) const {
  require(T_world_mesh.size() == meshes_.size(),
          "rasterizer: " + std::to_string(T_world_mesh.size()) + " poses for " +
              std::to_string(meshes_.size()) + " meshes: give one T_world_mesh per mesh");
  require(width >= 1 && width <= kMaxSize && height >= 1 && height <= kMaxSize,
          "image size " + std::to_string(width) + " x " + std::to_string(height) +
              " px: width and height must be in 1..8192");
  require(supersampling >= 1 && supersampling <= kMaxSupersampling,
          "supersampling " + std::to_string(supersampling) +
              " must be in 1..4 (samples per pixel side)");
  check_camera(camera);
  for (std::size_t i = 0; i < T_world_mesh.size(); ++i)
    require(T_world_mesh[i].matrix().allFinite(),
            "pose of mesh " + std::to_string(i) + " has non-finite entries");

  std::lock_guard<std::mutex> lock(mutex_);
  Frame& f = *frame_;
  const int ss = supersampling, sw = width * ss, sh = height * ss;
  f.color.assign(1, pack_rgb(style_.background));
  f.mesh.assign(1, std::uint32_t(meshes_.size()));
  f.normal.assign(1, Eigen::Vector3f::Zero());
  f.triangles.clear();
  const Eigen::Isometry3d T_camera_world = camera.T_world_camera.inverse();
  const Eigen::Vector3d fill_camera = T_camera_world.linear() * style_.fill_direction_world;
  for (std::size_t i = 0; i < meshes_.size(); ++i)
    project_mesh(i, T_camera_world * T_world_mesh[i], camera, fill_camera, sw, sh);

  f.lit.resize(2 * f.color.size());
  for (std::size_t k = 0; k < f.color.size(); ++k) {
    f.lit[2 * k] = spread(f.color[k]);
    f.lit[2 * k + 1] = spread(darken(f.color[k], 1.0 - style_.edge_darkening));
  }
  const Bands bands{kBandPixelRows * ss, (height + kBandPixelRows - 1) / kBandPixelRows};
  f.bins.resize(std::size_t(bands.count));
  for (auto& bin : f.bins) bin.clear();
  for (std::size_t t = 0; t < f.triangles.size(); ++t)
    for (int b = bands.first_of(f.triangles[t]); b <= bands.last_of(f.triangles[t]); ++b)
      f.bins[std::size_t(b)].push_back(std::uint32_t(t));

  RasterImage out;
  out.width = width;
  out.height = height;
  out.rgb.resize(std::size_t(width) * height * 3);
  const EdgeRule rule{f.mesh, f.normal, float(std::cos(style_.crease_degrees * M_PI / 180.0))};
  const std::size_t band_samples = std::size_t(bands.band_rows + 2) * sw;
  f.depth.resize(band_samples);
  f.face.resize(band_samples);
  for (int b = 0; b < bands.count; ++b) {
    const Band band{sw, b * bands.band_rows - 1, bands.band_rows + 2, f.depth.data(),
                    f.face.data()};
    std::fill(f.depth.begin(), f.depth.end(), depth_key(float(1.0 / camera.zfar)));
    std::fill(f.face.begin(), f.face.end(), kBackground);
    for (std::uint32_t t : f.bins[std::size_t(b)]) draw_triangle(band, f.triangles[t]);
    // The band's rows inside the image, apron included; pixels of rows [1, 1 + band_rows).
    const int first = std::max(band.row0, 0), last = std::min(band.row0 + band.rows, sh);
    if (style_.edge_darkening > 0)
      mark_edges(f.face.data() + std::size_t(first - band.row0) * sw,
                 f.depth.data() + std::size_t(first - band.row0) * sw, sw, last - first, rule);
    const int pixel_row = b * kBandPixelRows;
    const int pixel_rows = std::min(kBandPixelRows, height - pixel_row);
    resolve(ss, f.face.data() + sw, f.lit, width, pixel_rows,
            out.rgb.data() + std::size_t(pixel_row) * width * 3);
  }
  return out;
}

}  // namespace dualasm
