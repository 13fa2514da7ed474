#include "dualasm/collision/triangle_mesh.h"

#include <assimp/config.h>
#include <assimp/postprocess.h>
#include <assimp/scene.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <assimp/Importer.hpp>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <unordered_map>
#include <vector>

#include "dualasm/core/errors.h"
#include "dualasm/core/xml_depth.h"
#include "off.h"
#include "ply.h"

namespace dualasm {

std::string MeshDiagnostics::summary() const {
  std::ostringstream s;
  const char* sep = "";
  if (degenerate_triangles) {
    s << degenerate_triangles << " degenerate (zero-area) triangle"
      << (degenerate_triangles == 1 ? "" : "s");
    sep = "; ";
  }
  if (boundary_edges) {
    s << sep << "open: " << boundary_edges << " boundary edge" << (boundary_edges == 1 ? "" : "s");
    sep = "; ";
  }
  if (non_manifold_edges)
    s << sep << non_manifold_edges << " non-manifold edge" << (non_manifold_edges == 1 ? "" : "s");
  return s.str().empty() ? "clean" : s.str();
}

void validate_mesh(const TriangleMesh& mesh, const std::string& what) {
  if (mesh.faces.rows() == 0)
    throw MeshError(what + ": the mesh has no triangles (" + std::to_string(mesh.vertices.rows()) +
                    " vertices, 0 faces)");
  for (Eigen::Index i = 0; i < mesh.vertices.rows(); ++i)
    if (!mesh.vertices.row(i).allFinite()) {
      std::ostringstream msg;
      msg << what << ": vertex " << i << " is not finite (" << mesh.vertices(i, 0) << ", "
          << mesh.vertices(i, 1) << ", " << mesh.vertices(i, 2) << ")";
      throw MeshError(msg.str());
    }
  const auto nv = mesh.vertices.rows();
  for (Eigen::Index f = 0; f < mesh.faces.rows(); ++f)
    for (int k = 0; k < 3; ++k) {
      const auto idx = mesh.faces(f, k);
      if (idx < 0 || idx >= nv) {
        std::ostringstream msg;
        msg << what << ": face " << f << " indexes vertex " << idx << ", out of range [0, " << nv
            << ") for a mesh with " << nv << " vertices";
        throw MeshError(msg.str());
      }
    }
}

MeshDiagnostics diagnose_mesh(const TriangleMesh& mesh) {
  MeshDiagnostics d;
  // Zero area relative to the mesh size, so that a mesh in mm and in m are judged alike.
  const double extent =
      (mesh.vertices.colwise().maxCoeff() - mesh.vertices.colwise().minCoeff()).norm();
  const double area_tol = 1e-14 * extent * extent;
  std::unordered_map<std::uint64_t, int> edge_uses;
  edge_uses.reserve(static_cast<std::size_t>(mesh.faces.rows()) * 3);
  for (Eigen::Index f = 0; f < mesh.faces.rows(); ++f) {
    const Eigen::Vector3d a = mesh.vertices.row(mesh.faces(f, 0));
    const Eigen::Vector3d b = mesh.vertices.row(mesh.faces(f, 1));
    const Eigen::Vector3d c = mesh.vertices.row(mesh.faces(f, 2));
    if (0.5 * (b - a).cross(c - a).norm() <= area_tol) ++d.degenerate_triangles;
    for (int k = 0; k < 3; ++k) {
      std::uint64_t i = static_cast<std::uint32_t>(mesh.faces(f, k));
      std::uint64_t j = static_cast<std::uint32_t>(mesh.faces(f, (k + 1) % 3));
      if (i > j) std::swap(i, j);
      if (i != j) ++edge_uses[(i << 32) | j];
    }
  }
  for (const auto& kv : edge_uses) {
    if (kv.second == 1) ++d.boundary_edges;
    if (kv.second > 2) ++d.non_manifold_edges;
  }
  return d;
}

std::uint64_t mesh_hash(const TriangleMesh& mesh) {
  // FNV-1a over the raw bytes of shape, vertices and faces.
  std::uint64_t h = 1469598103934665603ull;
  const auto mix = [&h](const void* data, std::size_t n) {
    const auto* p = static_cast<const unsigned char*>(data);
    for (std::size_t i = 0; i < n; ++i) h = (h ^ p[i]) * 1099511628211ull;
  };
  const std::int64_t sizes[2] = {mesh.vertices.rows(), mesh.faces.rows()};
  mix(sizes, sizeof(sizes));
  mix(mesh.vertices.data(), sizeof(double) * static_cast<std::size_t>(mesh.vertices.size()));
  mix(mesh.faces.data(), sizeof(std::int32_t) * static_cast<std::size_t>(mesh.faces.size()));
  return h;
}

namespace {
struct PositionHash {
  std::size_t operator()(const std::array<double, 3>& p) const {
    std::uint64_t h = 0;
    for (double x : p) {
      std::uint64_t bits;
      if (x == 0.0) x = 0.0;  // -0 and +0 are the same point
      std::memcpy(&bits, &x, sizeof bits);
      h = (h ^ bits) * 0x9E3779B97F4A7C15ull;
    }
    return static_cast<std::size_t>(h ^ (h >> 29));
  }
};

/// The triangle corners of every mesh under the root, in root coordinates. Iterative, with an
/// explicit stack: a node tree is as deep as the file makes it.
void collect(const aiScene& scene, std::vector<std::array<double, 3>>& corners) {
  std::vector<std::pair<const aiNode*, aiMatrix4x4>> stack = {{scene.mRootNode, aiMatrix4x4()}};
  while (!stack.empty()) {
    const aiNode& node = *stack.back().first;
    const aiMatrix4x4 T = stack.back().second * node.mTransformation;
    stack.pop_back();
    for (unsigned m = 0; m < node.mNumMeshes; ++m) {
      const aiMesh& mesh = *scene.mMeshes[node.mMeshes[m]];
      for (unsigned f = 0; f < mesh.mNumFaces; ++f) {
        const aiFace& face = mesh.mFaces[f];
        if (face.mNumIndices != 3) continue;  // points and lines carry no surface
        for (unsigned k = 0; k < 3; ++k) {
          const aiVector3D v = T * mesh.mVertices[face.mIndices[k]];
          corners.push_back({double(v.x), double(v.y), double(v.z)});
        }
      }
    }
    for (unsigned c = node.mNumChildren; c-- > 0;) stack.emplace_back(node.mChildren[c], T);
  }
}

/// An XML mesh file (COLLADA, X3D, AMF, ...) nested deeper than kMaxXmlDepth is rejected before
/// assimp sees it: its XML readers and scene post-processing recurse once per nested element,
/// and 20,000 nested <node> elements overflow the stack (SIGSEGV). A streaming scan measures
/// the depth in O(1) memory; binary and non-XML text formats are not affected.
void check_xml_depth(const std::string& path) {
  std::filebuf sniff;
  if (!sniff.open(path, std::ios::in | std::ios::binary)) return;  // assimp reports it
  const bool xml = looks_like_xml(sniff);
  sniff.close();
  if (!xml) return;
  std::filebuf in;
  if (!in.open(path, std::ios::in | std::ios::binary)) return;
  const std::size_t depth = xml_max_depth(in);
  if (depth > kMaxXmlDepth)
    throw MeshError("mesh file \"" + path + "\": XML elements nested " + std::to_string(depth) +
                    " deep, more than the " + std::to_string(kMaxXmlDepth) +
                    " accepted (deeper nesting would overflow the stack in the importer)");
}
}  // namespace

namespace {
/// A file whose triangles all have zero area (collinear or repeated corners) holds no surface
/// to grasp or collide with: nothing a part or a link can be made of.
void check_has_area(const TriangleMesh& m, const std::string& path) {
  const double extent = (m.vertices.colwise().maxCoeff() - m.vertices.colwise().minCoeff()).norm();
  const double tol = 1e-14 * extent * extent;  // relative, as in diagnose_mesh
  for (Eigen::Index f = 0; f < m.faces.rows(); ++f) {
    const Eigen::Vector3d a = m.vertices.row(m.faces(f, 0)), b = m.vertices.row(m.faces(f, 1)),
                          c = m.vertices.row(m.faces(f, 2));
    if ((b - a).cross(c - a).norm() > tol) return;
  }
  throw MeshError("mesh file \"" + path + "\": all " + std::to_string(m.faces.rows()) +
                  " triangles have zero area (collinear or repeated corners): no surface");
}

std::vector<std::array<double, 3>> read_with_assimp(const std::string& path) {
  Assimp::Importer importer;
  // Without this, a COLLADA (or BVH, MD5, ...) file with no geometry gets a made-up mesh of
  // pyramids along its node tree ("SkeletonMeshBuilder"), and would become a part.
  importer.SetPropertyBool(AI_CONFIG_IMPORT_NO_SKELETON_MESHES, true);
  // Validation first: assimp asserts (aborts the process) in later steps on malformed input.
  const aiScene* scene =
      importer.ReadFile(path, aiProcess_ValidateDataStructure | aiProcess_Triangulate);
  if (!scene || !scene->mRootNode)
    throw MeshError("mesh file \"" + path + "\" cannot be read: " + importer.GetErrorString());
  std::vector<std::array<double, 3>> corners;
  collect(*scene, corners);
  if (corners.empty())
    throw MeshError("mesh file \"" + path + "\" has no triangles (" +
                    std::to_string(scene->mNumMeshes) + " meshes, none with triangle faces)");
  return corners;
}
}  // namespace

TriangleMesh load_mesh(const std::string& path, double unit_scale) {
  if (!std::isfinite(unit_scale) || unit_scale <= 0.0) {
    std::ostringstream msg;
    msg << "unit scale for \"" << path << "\" must be a positive finite number, got " << unit_scale;
    throw InputError(msg.str());
  }
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec))
    throw MeshError("mesh file \"" + path + "\" does not exist");
  check_xml_depth(path);
  std::vector<std::array<double, 3>> corners;
  ply::Header ply_header;
  if (off::is_off(path)) {
    corners = off::read_corners(path);  // see off.h: assimp is not trusted here
  } else if (ply::read_header(path, ply_header)) {
    corners = ply::read_corners(path, ply_header);  // see ply.h: assimp is not trusted here
  } else {
    corners = read_with_assimp(path);
  }
  if (corners.empty())
    throw MeshError("mesh file \"" + path + "\" has no triangles (no triangle faces)");

  // Merge corners at bit-identical positions: an index buffer, not a geometric repair.
  std::unordered_map<std::array<double, 3>, std::int32_t, PositionHash> index;
  index.reserve(corners.size());
  std::vector<std::array<double, 3>> unique;
  TriangleMesh out;
  out.faces.resize(static_cast<Eigen::Index>(corners.size() / 3), 3);
  for (std::size_t i = 0; i < corners.size(); ++i) {
    std::array<double, 3> p = corners[i];
    for (double& x : p)
      if (x == 0.0) x = 0.0;
    auto it = index.emplace(p, static_cast<std::int32_t>(unique.size())).first;
    if (it->second == static_cast<std::int32_t>(unique.size())) unique.push_back(p);
    out.faces(static_cast<Eigen::Index>(i / 3), static_cast<Eigen::Index>(i % 3)) = it->second;
  }
  out.vertices.resize(static_cast<Eigen::Index>(unique.size()), 3);
  for (std::size_t i = 0; i < unique.size(); ++i)
    for (int k = 0; k < 3; ++k)
      out.vertices(static_cast<Eigen::Index>(i), k) =
          unique[i][static_cast<std::size_t>(k)] * unit_scale;
  validate_mesh(out, "mesh file \"" + path + "\"");
  check_has_area(out, path);
  return out;
}

}  // namespace dualasm
