#include "off.h"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "dualasm/core/errors.h"

namespace dualasm::off {

namespace {

bool all_digits(const std::string& word) {
  return !word.empty() && std::all_of(word.begin(), word.end(),
                                      [](unsigned char c) { return std::isdigit(c) != 0; });
}

/// The lines of an OFF file with comments and blank lines dropped, counted for messages.
class Lines {
 public:
  explicit Lines(const std::string& path) : path_(path), in_(path, std::ios::binary) {}

  /// The words of the next line that has any; fails at the end of the file.
  std::vector<std::string> next(const char* what) {
    std::string line;
    while (std::getline(in_, line)) {
      ++number_;
      std::istringstream ws(line.substr(0, line.find('#')));
      std::vector<std::string> words;
      for (std::string w; ws >> w;) words.push_back(w);
      if (!words.empty()) return words;
    }
    fail(std::string("the file ends before ") + what + " (truncated file)");
  }

  [[noreturn]] void fail(const std::string& why) const {
    throw MeshError("mesh file \"" + path_ + "\": OFF line " + std::to_string(number_) + ": " +
                    why);
  }

  double number(const std::string& word) const {
    errno = 0;
    char* end = nullptr;
    const double x = std::strtod(word.c_str(), &end);
    if (end == word.c_str() || *end != '\0' || errno == ERANGE)
      fail("\"" + word.substr(0, 40) + "\" is not a number");
    return x;
  }

  /// A header count: a whole number (as a double: exact below 2^53, huge ones stay huge).
  double count(const std::string& word, const char* what) const {
    if (!all_digits(word))
      fail(std::string("OFF header: the ") + what + " count \"" + word.substr(0, 40) +
           "\" is not a whole number");
    return word.size() > 15 ? 1e300 : std::strtod(word.c_str(), nullptr);
  }

  /// A whole number in [0, limit).
  unsigned long long index(const std::string& word, unsigned long long limit,
                           const std::string& what) const {
    const bool digits = all_digits(word);
    const unsigned long long v = digits && word.size() < 19 ? std::stoull(word) : ~0ULL;
    if (!digits || v >= limit)
      fail(what + " " + word.substr(0, 40) + " is not a whole number below " +
           std::to_string(limit));
    return v;
  }

 private:
  std::string path_;
  std::ifstream in_;
  long number_ = 0;
};

bool is_header_keyword(const std::string& w) {
  return w.find("OFF") != std::string::npos ||
         (!w.empty() && std::isalpha(static_cast<unsigned char>(w[0])));
}

}  // namespace

bool is_off(const std::string& path) {
  const std::string ext = std::filesystem::path(path).extension().string();
  return ext.size() == 4 && std::tolower(ext[1]) == 'o' && std::tolower(ext[2]) == 'f' &&
         std::tolower(ext[3]) == 'f';
}

std::vector<std::array<double, 3>> read_corners(const std::string& path) {
  Lines lines(path);
  std::vector<std::string> head = lines.next("the header");
  if (is_header_keyword(head[0])) {
    const std::string& key = head[0];
    if (key.size() < 3 || key.compare(key.size() - 3, 3, "OFF") != 0 ||
        key.find_first_of("n4") != std::string::npos || (head.size() > 1 && head[1] == "BINARY"))
      lines.fail("header \"" + key.substr(0, 40) + "\" is not a 3-D ASCII OFF header");
    head.erase(head.begin());
    if (head.empty()) head = lines.next("the counts");
  }
  if (head.size() < 2) lines.fail("expected the vertex and face counts");
  const double size = static_cast<double>(std::filesystem::file_size(path));
  const double nv_d = lines.count(head[0], "vertex"), nf_d = lines.count(head[1], "face");
  // Each vertex needs at least "0 0 0\n" (6 bytes), each face "3 0 0 0\n" (8).
  if (6.0 * nv_d + 8.0 * nf_d > size)
    lines.fail("OFF header: " + head[0].substr(0, 40) + " vertices and " + head[1].substr(0, 40) +
               " faces cannot fit in the file's " + std::to_string(static_cast<long long>(size)) +
               " bytes (a truncated file or a wrong count)");
  const auto nv = static_cast<unsigned long long>(nv_d), nf = static_cast<unsigned long long>(nf_d);
  std::vector<std::array<double, 3>> vertices(nv), corners;
  for (auto& v : vertices) {
    const std::vector<std::string> w = lines.next("its vertices end");
    if (w.size() < 3) lines.fail("a vertex needs x, y and z");
    for (int k = 0; k < 3; ++k) v[static_cast<std::size_t>(k)] = lines.number(w[k]);
  }
  corners.reserve(3 * nf);
  for (unsigned long long f = 0; f < nf; ++f) {
    const std::vector<std::string> w = lines.next("its faces end");
    const unsigned long long n = lines.index(w[0], w.size(), "the face's corner count");
    if (n < 3) lines.fail("a face of " + w[0] + " corners");
    std::vector<unsigned long long> idx(n);
    for (std::size_t k = 0; k < n; ++k) idx[k] = lines.index(w[k + 1], nv, "face index");
    for (std::size_t c = 2; c < n; ++c)  // a polygon as a triangle fan
      for (unsigned long long i : {idx[0], idx[c - 1], idx[c]}) corners.push_back(vertices[i]);
  }
  return corners;
}

}  // namespace dualasm::off
