// Regression tests for issue 14: COLLADA files that crashed the loader (20,000 nested nodes:
// SIGSEGV in assimp) or became a made-up part (no geometry: a mesh built from the node tree).
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <functional>
#include <string>

#include "dualasm/collision/triangle_mesh.h"
#include "dualasm/core/errors.h"
#include "dualasm/core/xml_depth.h"

using namespace dualasm;
namespace fs = std::filesystem;

namespace {

const char* kTriangle =
    "<library_geometries><geometry id=\"g\"><mesh>"
    "<source id=\"p\"><float_array id=\"pa\" count=\"9\">0 0 0 1 0 0 0 1 0</float_array>"
    "<technique_common><accessor source=\"#pa\" count=\"3\" stride=\"3\">"
    "<param name=\"X\" type=\"float\"/><param name=\"Y\" type=\"float\"/>"
    "<param name=\"Z\" type=\"float\"/></accessor></technique_common></source>"
    "<vertices id=\"v\"><input semantic=\"POSITION\" source=\"#p\"/></vertices>"
    "%PRIMITIVE%</mesh></geometry></library_geometries>";

/// A COLLADA document: `nodes` nested <node> elements, the innermost instancing the geometry
/// (a triangle, or `primitive` instead of it) unless `geometry` is false. With `siblings`,
/// each nested node also gets that many leaf children (a skeleton-like tree).
std::string collada(int nodes, bool geometry, int siblings = 0,
                    const std::string& primitive =
                        "<triangles count=\"1\"><input semantic=\"VERTEX\" source=\"#v\" "
                        "offset=\"0\"/><p>0 1 2</p></triangles>") {
  std::string xml =
      "<?xml version=\"1.0\" encoding=\"utf-8\"?>\n"
      "<COLLADA xmlns=\"http://www.collada.org/2005/11/COLLADASchema\" version=\"1.4.1\">"
      "<asset><unit meter=\"1\"/><up_axis>Y_UP</up_axis></asset>";  // Y_UP: no axis swap
  if (geometry) {
    std::string g = kTriangle;
    g.replace(g.find("%PRIMITIVE%"), 11, primitive);
    xml += g;
  }
  xml += "<library_visual_scenes><visual_scene id=\"s\">";
  for (int i = 0; i < nodes; ++i) {
    xml += "<node id=\"n" + std::to_string(i) + "\" name=\"n" + std::to_string(i) +
           "\"><translate>0 0 0.1</translate>";
    for (int k = 0; k < siblings; ++k)
      xml += "<node id=\"s" + std::to_string(i) + "_" + std::to_string(k) +
             "\"><translate>0.1 0 0</translate></node>";
  }
  if (geometry) xml += "<instance_geometry url=\"#g\"/>";
  for (int i = 0; i < nodes; ++i) xml += "</node>";
  xml +=
      "</visual_scene></library_visual_scenes>"
      "<scene><instance_visual_scene url=\"#s\"/></scene></COLLADA>\n";
  return xml;
}

std::string write(const std::string& text, const std::string& name) {
  const fs::path dir = fs::path(::testing::TempDir()) / "dualasm_mesh_hardening";
  fs::create_directories(dir);
  const fs::path path = dir / name;
  std::ofstream(path, std::ios::binary) << text;
  return path.string();
}

std::string mesh_error(const std::string& path) {
  try {
    load_mesh(path);
  } catch (const MeshError& e) {
    return e.what();
  }
  ADD_FAILURE() << "expected a MeshError for " << path;
  return "";
}

#define EXPECT_MENTIONS(message, text)               \
  EXPECT_NE((message).find(text), std::string::npos) \
      << "missing \"" << (text) << "\" in: " << (message)

}  // namespace

TEST(MeshHardening, ColladaTriangleLoads) {
  const auto m = load_mesh(write(collada(3, true), "triangle.dae"));
  EXPECT_EQ(m.faces.rows(), 1);
  EXPECT_EQ(m.vertices.rows(), 3);
  EXPECT_NEAR(m.vertices.col(2).maxCoeff(), 0.3, 1e-6);  // three nested 0.1 m (assimp: float)
}

// Item 1: 20,000 nested <node> elements overflowed the stack inside assimp (SIGSEGV).
TEST(MeshHardening, DeeplyNestedColladaIsAMeshErrorNamingFileAndDepth) {
  const std::string path = write(collada(20000, true), "deep.dae");
  const std::string msg = mesh_error(path);
  EXPECT_MENTIONS(msg, path);
  EXPECT_MENTIONS(msg, "nested 20004 deep");  // COLLADA, library, scene, 20,000 nodes, instance
  EXPECT_MENTIONS(msg, std::to_string(kMaxXmlDepth));
  // The same file under another extension: assimp finds COLLADA by content, so does the check.
  EXPECT_MENTIONS(mesh_error(write(collada(20000, true), "deep.xml")), "nested 20004 deep");
}

TEST(MeshHardening, NestingUpToTheLimitStillLoads) {
  const int nodes = static_cast<int>(kMaxXmlDepth) - 4;  // total depth exactly kMaxXmlDepth
  const auto m = load_mesh(write(collada(nodes, true), "at_limit.dae"));
  EXPECT_EQ(m.faces.rows(), 1);
  EXPECT_NEAR(m.vertices.col(2).maxCoeff(), 0.1 * nodes, 1e-2);  // float sums
  EXPECT_MENTIONS(mesh_error(write(collada(nodes + 1, true), "over_limit.dae")),
                  "nested " + std::to_string(kMaxXmlDepth + 1) + " deep");
}

// Item 5: a COLLADA file with no geometry became a 21-vertex part built from its node tree.
TEST(MeshHardening, ColladaWithoutGeometryHasNoTriangles) {
  for (const int siblings : {0, 2}) {
    const std::string path =
        write(collada(6, false, siblings), "nogeom" + std::to_string(siblings) + ".dae");
    const std::string msg = mesh_error(path);
    EXPECT_MENTIONS(msg, path);
    EXPECT_MENTIONS(msg, "has no triangles");
  }
}

TEST(MeshHardening, ColladaWithOnlyLinesHasNoTriangles) {
  const std::string lines =
      "<lines count=\"1\"><input semantic=\"VERTEX\" source=\"#v\" offset=\"0\"/>"
      "<p>0 1</p></lines>";
  const std::string path = write(collada(2, true, 0, lines), "lines.dae");
  const std::string msg = mesh_error(path);
  EXPECT_MENTIONS(msg, path);
  EXPECT_MENTIONS(msg, "has no triangles");
}

// A PLY header declaring 10^11 vertices made assimp reserve gigabytes (out of memory).
TEST(MeshHardening, PlyCountsBeyondTheFileAreAMeshError) {
  const std::string header =
      "ply\nformat ascii 1.0\nelement vertex 99999999999\nproperty float x\nproperty float y\n"
      "property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n";
  const std::string path = write(header + "0 0 0\n3 0 0 0\n", "huge_count.ply");
  const std::string msg = mesh_error(path);
  EXPECT_MENTIONS(msg, path);
  EXPECT_MENTIONS(msg, "PLY header declares elements needing");
  // Binary: 3 floats a vertex, so 1,000 vertices need 12,000 bytes the file does not have.
  const std::string binary =
      "ply\nformat binary_little_endian 1.0\nelement vertex 1000\nproperty float x\n"
      "property float y\nproperty float z\nend_header\n" +
      std::string(24, '\0');
  EXPECT_MENTIONS(mesh_error(write(binary, "short_binary.ply")), "at least 12000 bytes");
  EXPECT_MENTIONS(
      mesh_error(write("ply\nformat ascii 1.0\nelement vertex -3\nend_header\n", "negative.ply")),
      "not a whole number");
}

// assimp's OFF reader allocates for the header's counts first: "333...3 1 0" (66 digits) in a
// 90-byte file took 2.6 GB (libFuzzer's out-of-memory). The counts must fit in the file.
TEST(MeshHardening, OffCountsBeyondTheFileAreAMeshError) {
  const std::string huge = "\n" + std::string(66, '3') + " 1 0\n\x03 0 0\n1 0 0\n0 1 0\n 7\n";
  std::string msg = mesh_error(write(huge, "huge_count.off"));
  EXPECT_MENTIONS(msg, "huge_count.off");
  EXPECT_MENTIONS(msg, "OFF header");
  msg = mesh_error(write("OFF\n# a comment\n99999999 1 0\n0 0 0\n3 0 0 0\n", "many.OFF"));
  EXPECT_MENTIONS(msg, "99999999 vertices and 1 faces cannot fit");
  const auto m = load_mesh(write("OFF\n3 1 0\n0 0 0\n0.1 0 0\n0 0.1 0\n3 0 1 2\n", "tri.off"));
  EXPECT_EQ(m.faces.rows(), 1);
}

TEST(MeshHardening, AsciiPlyWithTrueCountsLoads) {
  const std::string ply =
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
      "property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n"
      "0 0 0\n0.1 0 0\n0 0.1 0\n3 0 1 2\n";
  const auto m = load_mesh(write(ply, "triangle.ply"));
  EXPECT_EQ(m.faces.rows(), 1);
  EXPECT_EQ(m.vertices.rows(), 3);
}

// Found by the bad-input sweep (tests/python/_sweep.py): assimp hung on an ASCII PLY cut in
// its vertex lines and aborted (ai_assert in TriangulateProcess) on one cut in its faces.
TEST(MeshHardening, TruncatedAsciiPlyIsAMeshError) {
  const std::string ply =
      "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\n"
      "property float z\nelement face 2\nproperty list uchar int vertex_indices\nend_header\n"
      "0 0 0\n0.1 0 0\n0 0.1 0\n0 0 0.1\n3 0 1 2\n3 0 1 3\n";
  const std::size_t body = ply.find("end_header\n") + 11;
  for (const std::size_t cut : {body + 3, body + 20, ply.size() - 4}) {
    const std::string msg = mesh_error(write(ply.substr(0, cut), "cut.ply"));
    EXPECT_MENTIONS(msg, "cut.ply");
  }
  EXPECT_EQ(load_mesh(write(ply, "whole.ply")).faces.rows(), 2);
}

// assimp clamped an OFF face index past the vertices: a wrong triangle, silently.
TEST(MeshHardening, OffFaceIndexOutOfRangeIsAMeshError) {
  EXPECT_MENTIONS(mesh_error(write("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n", "oor.off")),
                  "face index 7 is not a whole number below 3");
  EXPECT_MENTIONS(mesh_error(write("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 -1\n", "neg.off")),
                  "face index -1");
}

TEST(MeshHardening, OnlyZeroAreaTrianglesIsAMeshError) {
  EXPECT_MENTIONS(mesh_error(write("v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n", "line.obj")),
                  "have zero area");
}
