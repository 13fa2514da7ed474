#include "ply.h"

#include <algorithm>
#include <cerrno>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "dualasm/core/errors.h"

namespace dualasm::ply {

namespace {

std::size_t type_size(const std::string& type) {
  if (type == "char" || type == "uchar" || type == "int8" || type == "uint8") return 1;
  if (type == "short" || type == "ushort" || type == "int16" || type == "uint16") return 2;
  if (type == "double" || type == "float64") return 8;
  return 4;  // int, uint, float and their sized names
}

[[noreturn]] void fail(const std::string& path, const std::string& why) {
  throw MeshError("mesh file \"" + path + "\": " + why);
}

/// Bytes an element takes at least: 2 a value in ASCII ("0 "), the fixed sizes in binary.
unsigned long long min_bytes(const Element& e, bool binary) {
  unsigned long long each = 0;
  for (const Property& p : e.properties)
    each += binary ? type_size(p.count_type.empty() ? p.type : p.count_type) : 2;
  return std::max<unsigned long long>(each, 1);
}

unsigned long long parse_count(const std::string& path, const std::string& element,
                               const std::string& number) {
  errno = 0;
  char* end = nullptr;
  const unsigned long long count = std::strtoull(number.c_str(), &end, 10);
  if (number.empty() || *end != '\0' || errno == ERANGE || number[0] == '-')
    fail(path, "PLY header: element \"" + element + "\" has count \"" + number +
                   "\", not a whole number");
  return count;
}

void check_counts(const std::string& path, const Header& h) {
  const bool binary = h.format != "ascii";
  const unsigned long long size = std::filesystem::file_size(path);
  const unsigned long long body = size - std::min(h.body_offset, size);
  unsigned long long need = 0;
  for (const Element& e : h.elements) {
    const unsigned long long each = min_bytes(e, binary);
    need = e.count > (~0ULL - need) / each ? ~0ULL : need + e.count * each;
  }
  if (need > body)
    fail(path, "its PLY header declares elements needing at least " + std::to_string(need) +
                   " bytes, but the file has " + std::to_string(body) +
                   " after the header (a truncated file or a wrong count)");
}

/// Reads the values of the body: binary in the header's byte order, or ASCII tokens.
class Reader {
 public:
  Reader(const std::string& path, const Header& h)
      : path_(path),
        in_(path, std::ios::binary),
        ascii_(h.format == "ascii"),
        swap_(h.format == "binary_big_endian") {
    in_.seekg(static_cast<std::streamoff>(h.body_offset));
  }

  double value(const std::string& type) {
    if (ascii_) return token();
    unsigned char b[8];
    const std::size_t n = type_size(type);
    if (!in_.read(reinterpret_cast<char*>(b), static_cast<std::streamsize>(n))) truncated();
    if (swap_) std::reverse(b, b + n);
    if (type == "float" || type == "float32") return as<float>(b);
    if (type == "double" || type == "float64") return as<double>(b);
    if (type == "char" || type == "int8") return as<std::int8_t>(b);
    if (type == "uchar" || type == "uint8") return as<std::uint8_t>(b);
    if (type == "short" || type == "int16") return as<std::int16_t>(b);
    if (type == "ushort" || type == "uint16") return as<std::uint16_t>(b);
    if (type == "uint" || type == "uint32") return as<std::uint32_t>(b);
    return as<std::int32_t>(b);
  }

 private:
  template <typename T>
  static double as(const unsigned char* b) {
    T v;
    std::memcpy(&v, b, sizeof v);
    return static_cast<double>(v);
  }
  [[noreturn]] void truncated() const {
    fail(path_, "the PLY data ends before the header's elements do (truncated file)");
  }

  double token() {
    std::string word;
    if (!(in_ >> word)) truncated();
    char* end = nullptr;
    const double x = std::strtod(word.c_str(), &end);
    if (end == word.c_str() || *end != '\0')
      fail(path_, "the PLY data holds \"" + word.substr(0, 40) + "\" where a number belongs");
    return x;
  }

  std::string path_;
  std::ifstream in_;
  bool ascii_;
  bool swap_;
};

}  // namespace

bool read_header(const std::string& path, Header& header) {
  std::ifstream in(path, std::ios::binary);
  std::string line;
  if (!std::getline(in, line) || (line.rfind("ply", 0) != 0 && line.rfind("PLY", 0) != 0))
    return false;
  header = Header{};
  for (int lines = 0; lines < 100000 && std::getline(in, line); ++lines) {
    std::istringstream words(line);
    std::string key;
    words >> key;
    if (key == "format") {
      words >> header.format;
    } else if (key == "element") {
      Element e;
      std::string number;
      words >> e.name >> number;
      e.count = parse_count(path, e.name, number);
      header.elements.push_back(e);
    } else if (key == "property" && !header.elements.empty()) {
      Property p;
      words >> p.type;
      if (p.type == "list") words >> p.count_type >> p.type;
      words >> p.name;
      header.elements.back().properties.push_back(p);
    } else if (key == "end_header") {
      if (header.format != "ascii" && header.format != "binary_little_endian" &&
          header.format != "binary_big_endian")
        fail(path, "PLY header: format \"" + header.format.substr(0, 40) +
                       "\" is not ascii, binary_little_endian or binary_big_endian");
      header.body_offset = static_cast<unsigned long long>(in.tellg());
      check_counts(path, header);
      return true;
    }
  }
  fail(path, "the PLY header has no end_header line");
}

std::vector<std::array<double, 3>> read_corners(const std::string& path, const Header& header) {
  Reader r(path, header);
  std::vector<std::array<double, 3>> vertices, corners;
  for (const Element& e : header.elements) {
    const bool is_vertex = e.name == "vertex", is_face = e.name == "face";
    int ix = -1, iy = -1, iz = -1, iface = -1;
    for (std::size_t k = 0; k < e.properties.size(); ++k) {
      const std::string& n = e.properties[k].name;
      if (n == "x") ix = static_cast<int>(k);
      if (n == "y") iy = static_cast<int>(k);
      if (n == "z") iz = static_cast<int>(k);
      if (n == "vertex_indices" || n == "vertex_index") iface = static_cast<int>(k);
    }
    if (is_vertex && (ix < 0 || iy < 0 || iz < 0))
      fail(path, "the PLY vertex element has no x, y and z properties");
    std::vector<double> polygon;
    for (unsigned long long i = 0; i < e.count; ++i) {
      std::array<double, 3> v{};
      for (std::size_t k = 0; k < e.properties.size(); ++k) {
        const Property& p = e.properties[k];
        if (p.count_type.empty()) {
          const double x = r.value(p.type);
          if (static_cast<int>(k) == ix) v[0] = x;
          if (static_cast<int>(k) == iy) v[1] = x;
          if (static_cast<int>(k) == iz) v[2] = x;
          continue;
        }
        const double n = r.value(p.count_type);
        if (!(n >= 0 && n <= 1e6)) fail(path, "a PLY list of " + std::to_string(n) + " items");
        polygon.assign(static_cast<std::size_t>(n), 0.0);
        for (double& x : polygon) x = r.value(p.type);
        if (!is_face || static_cast<int>(k) != iface) continue;
        for (double idx : polygon)
          if (!(idx >= 0 && idx < static_cast<double>(vertices.size())))
            fail(path, "PLY face " + std::to_string(i) + " indexes vertex " +
                           std::to_string(static_cast<long long>(idx)) + ", out of range [0, " +
                           std::to_string(vertices.size()) + ")");
        for (std::size_t c = 2; c < polygon.size(); ++c)  // a polygon as a triangle fan
          for (double idx : {polygon[0], polygon[c - 1], polygon[c]})
            corners.push_back(vertices[static_cast<std::size_t>(idx)]);
      }
      if (is_vertex) vertices.push_back(v);
    }
  }
  return corners;
}

}  // namespace dualasm::ply
