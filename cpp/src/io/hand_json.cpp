#include "dualasm/io/hand_json.h"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "dualasm/collision/triangle_mesh.h"
#include "dualasm/core/errors.h"

namespace fs = std::filesystem;
using json = nlohmann::json;

namespace dualasm {
namespace {

/// A value as the file spells it, for messages: "wide", 2, {"length":0.03}.
std::string shown(const json& value) {
  return value.dump(-1, ' ', false, json::error_handler_t::replace);
}

/// Checks and reads one hand.json; every message starts with `hand file "PATH"`.
class HandJsonReader {
 public:
  explicit HandJsonReader(std::string path)
      : path_(std::move(path)), where_("hand file \"" + path_ + "\"") {}

  HandDescription read() {
    const json desc = parse();
    for (const char* key : {"name", "max_width", "pad", "pieces"})
      if (!desc.contains(key)) fail(std::string(" has no \"") + key + "\"");
    if (desc.contains("unit") && desc["unit"] != "m")
      fail(": \"unit\" must be \"m\", got " + shown(desc["unit"]));
    const json& pad = desc["pad"];
    if (!pad.is_object() || !pad.contains("length") || !pad.contains("width"))
      fail(": \"pad\" must be {\"length\": m, \"width\": m}, got " + shown(pad));

    HandDescription d;
    d.name = text(desc["name"], "\"name\"");
    d.max_width = number(desc["max_width"], "\"max_width\"");
    d.min_width = desc.contains("min_width") ? number(desc["min_width"], "\"min_width\"") : 0.0;
    d.pad_length = number(pad["length"], "\"pad.length\"");
    d.pad_width = number(pad["width"], "\"pad.width\"");
    d.pieces = pieces(desc["pieces"]);
    d.source = path_;
    d.json = desc.dump(-1, ' ', false, json::error_handler_t::replace);
    check(d);
    return d;
  }

 private:
  [[noreturn]] void fail(const std::string& what) const { throw HandError(where_ + what); }

  json parse() const {
    if (path_.find('\0') != std::string::npos) fail(": the path contains a NUL byte");
    std::error_code ec;
    const fs::file_status st = fs::status(path_, ec);
    if (!fs::exists(st)) fail(" does not exist");
    if (!fs::is_regular_file(st)) fail(" is not readable JSON: not a regular file");
    std::ifstream in(path_, std::ios::binary);
    std::stringstream text;
    text << in.rdbuf();
    if (!in) fail(" is not readable JSON: the file cannot be read");
    json desc;
    try {
      desc = json::parse(text.str());
    } catch (const json::exception& e) {
      fail(std::string(" is not readable JSON: ") + e.what());
    }
    if (!desc.is_object()) fail(std::string(" must hold a JSON object, got ") + desc.type_name());
    return desc;
  }

  std::vector<HandPiece> pieces(const json& entries) const {
    if (!entries.is_array() || entries.empty()) fail(": \"pieces\" must be a non-empty list");
    std::map<std::string, TriangleMesh> loaded;  // a mesh named by two pieces is read once
    std::vector<HandPiece> out;
    for (std::size_t i = 0; i < entries.size(); ++i) {
      const json& p = entries[i];
      const std::string field = "pieces[" + std::to_string(i) + "]";
      if (!p.is_object()) fail(": " + field + " must be an object, got " + shown(p));
      for (const char* key : {"name", "mesh", "moves"})
        if (!p.contains(key)) fail(": " + field + " has no \"" + key + "\"");
      const std::string mesh = text(p["mesh"], field + ".mesh");
      const std::string mesh_path = (fs::path(path_).parent_path() / mesh).string();
      std::error_code ec;
      if (!fs::is_regular_file(mesh_path, ec)) fail(": " + field + ".mesh not found: " + mesh_path);
      auto it = loaded.find(mesh_path);
      if (it == loaded.end()) it = loaded.emplace(mesh_path, load_mesh(mesh_path, 1.0)).first;
      const json rot = p.value("rotate_z_180", json(false));
      if (!rot.is_boolean()) fail(": " + field + ".rotate_z_180 must be true or false");
      HandPiece piece;
      piece.name = text(p["name"], field + ".name");
      piece.mesh = it->second;
      piece.moves = moves(p["moves"], field);
      piece.rotate_z_180 = rot.get<bool>();
      piece.mesh_path = mesh_path;
      out.push_back(std::move(piece));
    }
    return out;
  }

  /// The checks Python's Hand makes however it was built, with this file's name.
  void check(const HandDescription& d) const {
    for (auto [value, what] : {std::pair{d.max_width, "max_width"},
                               {d.min_width, "min_width"},
                               {d.pad_length, "pad_length"},
                               {d.pad_width, "pad_width"}})
      if (!std::isfinite(value))
        fail(std::string(": ") + what + " must be finite, got " + num(value));
    if (!(0.0 <= d.min_width && d.min_width < d.max_width))
      fail(": need 0 <= min_width < max_width (m), got " + num(d.min_width) + ", " +
           num(d.max_width));
    if (d.pad_length <= 0.0 || d.pad_width <= 0.0)
      fail(": pad length and width must be positive (m), got " + num(d.pad_length) + ", " +
           num(d.pad_width));
    // Past this, a unit mistake rather than a hand (as Python's MAX_HAND_SIZE).
    constexpr double kMaxHandSize = 2.0;  // m
    for (auto [value, what] : {std::pair{d.max_width, "max_width"},
                               {d.pad_length, "pad_length"},
                               {d.pad_width, "pad_width"}})
      if (value > kMaxHandSize)
        fail(std::string(": ") + what + " is " + num(value) +
             " m, more than 2 m: a size in mm? (hand.json sizes are in m)");
    std::set<std::string> names;
    json listed = json::array();
    for (const auto& p : d.pieces) {
      names.insert(p.name);
      listed.push_back(p.name);
    }
    if (names.size() != d.pieces.size())
      fail(": piece names must be distinct, got " + shown(listed));
  }

  double number(const json& value, const std::string& what) const {
    if (!value.is_number()) fail(": " + what + " must be a number (m), got " + shown(value));
    return value.get<double>();
  }

  std::string text(const json& value, const std::string& what) const {
    if (!value.is_string() || value.get_ref<const std::string&>().empty())
      fail(": " + what + " must be a non-empty string, got " + shown(value));
    return value.get<std::string>();
  }

  int moves(const json& value, const std::string& field) const {
    // 1.0 is 1, as in Python; true is not.
    if (value.is_number()) {
      const double m = value.get<double>();
      if (m == -1.0 || m == 0.0 || m == 1.0) return static_cast<int>(m);
    }
    fail(": " + field + ": moves must be -1, 0 or 1, got " + shown(value));
  }

  static std::string num(double v) {
    return std::isfinite(v) ? json(v).dump() : (std::isnan(v) ? "nan" : v > 0 ? "inf" : "-inf");
  }

  std::string path_, where_;
};

}  // namespace

HandDescription read_hand_json(const std::string& path) { return HandJsonReader(path).read(); }

}  // namespace dualasm
