#pragma once
// The hand description file (hand.json) read into one immutable value: jaw range, fingertip pad
// size and the pieces with their meshes loaded. The collision model (HandModel) is built from it
// on demand, so a reader that only needs the geometry (grasp-database lookups) builds no BVH.
//
// Schema (all lengths in m):
//   {"name": str, "unit": "m" (optional), "max_width": m, "min_width": m (optional, 0),
//    "pad": {"length": m, "width": m},
//    "pieces": [{"name": str, "mesh": path relative to the file, "moves": -1 | 0 | 1,
//                "rotate_z_180": bool (optional, false)}, ...]}
// Other fields are kept, unread, in HandDescription::json.
#include <string>
#include <vector>

#include "dualasm/collision/hand_model.h"

namespace dualasm {

/// What a hand.json describes, validated. Piece meshes are in the TCP frame with the jaw closed
/// (origin between the fingertip pads, +z approach palm → fingertips, fingers close along ±y).
struct HandDescription {
  std::string name;
  double max_width = 0.0;         ///< largest jaw opening, m
  double min_width = 0.0;         ///< smallest jaw opening, m (0 ≤ min_width < max_width)
  double pad_length = 0.0;        ///< fingertip pad size along TCP z, m (> 0)
  double pad_width = 0.0;         ///< fingertip pad size along TCP x, m (> 0)
  std::vector<HandPiece> pieces;  ///< ≥ 1, distinct names; mesh_path set
  std::string source;             ///< the file read
  std::string json;               ///< the whole file as compact JSON text (every field)
};

/// Reads a hand.json and the piece meshes it names (each distinct mesh file once, in m).
/// Throws HandError naming the file and the field ("hand file \"P\": pieces[1].moves must be
/// -1, 0 or 1, got 2") on a missing or malformed file, a missing or mistyped field, a unit other
/// than "m", widths not 0 ≤ min_width < max_width, a non-positive pad, no pieces, repeated piece
/// names or a piece mesh that does not exist; MeshError for a mesh file that cannot be loaded.
HandDescription read_hand_json(const std::string& path);

}  // namespace dualasm
