#include "dualasm/core/xml_depth.h"

#include <algorithm>
#include <sstream>

namespace dualasm {

namespace {

constexpr int kEof = std::char_traits<char>::eof();

/// Reads to just past `terminator` (at most 3 characters, e.g. "-->"); false at end of input.
bool skip_past(std::streambuf& in, const char* terminator) {
  const std::size_t n = std::char_traits<char>::length(terminator);
  char window[3] = {0, 0, 0};  // the last n characters read
  std::size_t seen = 0;
  for (int c = in.sbumpc(); c != kEof; c = in.sbumpc()) {
    for (std::size_t k = 0; k + 1 < n; ++k) window[k] = window[k + 1];
    window[n - 1] = static_cast<char>(c);
    if (++seen >= n && std::char_traits<char>::compare(window, terminator, n) == 0) return true;
  }
  return false;
}

/// Skips a quoted value whose opening quote `q` has been read.
bool skip_quoted(std::streambuf& in, int q) {
  for (int c = in.sbumpc(); c != kEof; c = in.sbumpc())
    if (c == q) return true;
  return false;
}

/// After "<!": a comment, a CDATA section or a declaration (DOCTYPE with its internal subset).
bool skip_markup_declaration(std::streambuf& in) {
  if (in.sgetc() == '-') {
    in.sbumpc();
    if (in.sgetc() == '-') {
      in.sbumpc();
      return skip_past(in, "-->");
    }
  } else if (in.sgetc() == '[') {
    return skip_past(in, "]]>");  // <![CDATA[ ... ]]>
  }
  // <!DOCTYPE name [ <!ENTITY ...> <!-- ... --> ... ]> or <!ENTITY ...> inside a subset.
  int brackets = 0;
  for (int c = in.sbumpc(); c != kEof; c = in.sbumpc()) {
    if (c == '"' || c == '\'') {
      if (!skip_quoted(in, c)) return false;
    } else if (c == '[') {
      ++brackets;
    } else if (c == ']') {
      if (brackets > 0) --brackets;
    } else if (c == '<' && brackets > 0) {
      const int n = in.sbumpc();
      if (n == '!') {
        if (!skip_markup_declaration(in)) return false;
      } else if (n == '?') {
        if (!skip_past(in, "?>")) return false;
      }
    } else if (c == '>' && brackets == 0) {
      return true;
    }
  }
  return false;
}

}  // namespace

std::size_t xml_max_depth(std::streambuf& in) {
  std::size_t depth = 0, deepest = 0;
  for (int c = in.sbumpc(); c != kEof; c = in.sbumpc()) {
    if (c != '<') continue;
    const int n = in.sgetc();
    if (n == kEof) break;
    if (n == '!') {
      in.sbumpc();
      if (!skip_markup_declaration(in)) break;
    } else if (n == '?') {
      in.sbumpc();
      if (!skip_past(in, "?>")) break;
    } else if (n == '/') {
      if (depth > 0) --depth;
      if (!skip_past(in, ">")) break;
    } else {
      // A start tag: to its '>', past quoted attribute values; "/>" closes it at once.
      int previous = 0;
      bool closed = false;
      for (int t = in.sbumpc(); t != kEof; t = in.sbumpc()) {
        if (t == '"' || t == '\'') {
          if (!skip_quoted(in, t)) break;
          previous = t;
        } else if (t == '>') {
          closed = true;
          break;
        } else {
          previous = t;
        }
      }
      if (!closed) {
        ++depth;  // an unterminated start tag still opens an element for the parser
        deepest = std::max(deepest, depth);
        break;
      }
      if (previous != '/') {
        ++depth;
        deepest = std::max(deepest, depth);
      }
    }
  }
  return deepest;
}

std::size_t xml_max_depth(const std::string& text) {
  std::stringbuf buf(text, std::ios_base::in);
  return xml_max_depth(buf);
}

bool looks_like_xml(std::streambuf& in) {
  int c = in.sbumpc();
  if (c == 0xEF && in.sbumpc() == 0xBB && in.sbumpc() == 0xBF) c = in.sbumpc();
  for (int i = 0; i < 4096 && (c == ' ' || c == '\t' || c == '\r' || c == '\n'); ++i)
    c = in.sbumpc();
  return c == '<';
}

}  // namespace dualasm
