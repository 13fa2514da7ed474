#pragma once
// PLY files read without assimp, which cannot be trusted with them: Debian's assimp 5.2
// misreads the face lists of valid binary PLY files (trimesh's own export of a cube:
// "mIndices[0] is out of range"), reserves memory for a header's counts before reading any
// data, and on a truncated ASCII PLY hangs or aborts (an ai_assert in its triangulation).
// Internal to the mesh loader (triangle_mesh.cpp).
#include <array>
#include <string>
#include <vector>

namespace dualasm::ply {

struct Property {
  std::string name;
  std::string type;        ///< the value type; for a list, the items' type
  std::string count_type;  ///< for a list: the type of its leading count; empty otherwise
};

struct Element {
  std::string name;
  unsigned long long count = 0;
  std::vector<Property> properties;
};

struct Header {
  std::string format;  ///< "ascii", "binary_little_endian" or "binary_big_endian"
  std::vector<Element> elements;
  unsigned long long body_offset = 0;  ///< bytes before the data
};

/// The header of a PLY file, or false when `path` does not start with the PLY magic. Throws
/// MeshError (naming the file) on a count that is not a whole number, or counts that need
/// more bytes than the file has after its header, or no end_header line.
bool read_header(const std::string& path, Header& header);

/// The triangle corners (3 per triangle, polygons fanned) of a PLY's "face" element (binary
/// or ASCII), in file coordinates. Throws MeshError naming the file on a truncated file, a
/// value that is not a number, a face index out of range, or a vertex element without x, y, z.
std::vector<std::array<double, 3>> read_corners(const std::string& path, const Header& header);

}  // namespace dualasm::ply
