#pragma once
// OFF files read without assimp: Debian's assimp 5.2 clamps a face index that is out of
// range (a wrong triangle, silently) and allocates for the header's counts before it reads a
// vertex (a 60-byte file claiming 10^66 vertices took 2.6 GB). Internal to the mesh loader.
#include <array>
#include <string>
#include <vector>

namespace dualasm::off {

/// Whether `path` names an OFF file (by its extension, as assimp chooses its importer).
bool is_off(const std::string& path);

/// The triangle corners (3 per triangle, polygons fanned) of an ASCII OFF file (OFF, COFF,
/// NOFF, CNOFF, STOFF headers; colours and normals after the coordinates are ignored), in
/// file coordinates. Throws MeshError naming the file and line on counts that cannot fit in
/// the file, a truncated file, a value that is not a number, or a face index out of range.
std::vector<std::array<double, 3>> read_corners(const std::string& path);

}  // namespace dualasm::off
