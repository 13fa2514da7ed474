#pragma once
// Element nesting depth of an XML text, measured without building a tree.
//
// The XML parsers under the loaders (TinyXML for URDFs, assimp's COLLADA importer) recurse once
// per nested element, so a file with tens of thousands of nested elements overflows the stack
// and kills the process. The loaders measure the depth first, with this one-pass scanner that
// keeps O(1) state and never recurses, and reject a file nested deeper than kMaxXmlDepth.
#include <cstddef>
#include <streambuf>
#include <string>

namespace dualasm {

/// Deepest element nesting accepted in a URDF or an XML mesh file. Real files stay below 100.
inline constexpr std::size_t kMaxXmlDepth = 1000;

/// Largest element nesting depth in the XML read from `in` (the root element is depth 1).
/// Comments, CDATA sections, processing instructions, the DOCTYPE (with its internal subset),
/// quoted attribute values and empty-element tags are skipped as the XML syntax says; malformed
/// text is measured as far as it goes (the parser reports the syntax error later).
std::size_t xml_max_depth(std::streambuf& in);
std::size_t xml_max_depth(const std::string& text);

/// Whether the bytes read from `in` start like XML: after an optional UTF-8 byte-order mark and
/// white space, a '<'. Reads at most a few kilobytes.
bool looks_like_xml(std::streambuf& in);

}  // namespace dualasm
