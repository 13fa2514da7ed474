// The streaming XML depth scan the URDF and mesh loaders run before their recursive parsers.
#include <gtest/gtest.h>

#include <sstream>
#include <string>

#include "dualasm/core/xml_depth.h"

using namespace dualasm;

namespace {
std::string nested(std::size_t n, const std::string& open = "<a>",
                   const std::string& close = "</a>") {
  std::string s;
  for (std::size_t i = 0; i < n; ++i) s += open;
  for (std::size_t i = 0; i < n; ++i) s += close;
  return s;
}
}  // namespace

TEST(XmlDepth, CountsNestedElements) {
  EXPECT_EQ(xml_max_depth(std::string("")), 0u);
  EXPECT_EQ(xml_max_depth(std::string("just text")), 0u);
  EXPECT_EQ(xml_max_depth(std::string("<r/>")), 0u);
  EXPECT_EQ(xml_max_depth(std::string("<r></r>")), 1u);
  EXPECT_EQ(xml_max_depth(std::string("<r><a/><b><c x='1'/></b><d></d></r>")), 2u);
  EXPECT_EQ(xml_max_depth(nested(7)), 7u);
  // Siblings do not add up.
  EXPECT_EQ(xml_max_depth("<r>" + nested(3) + nested(5) + nested(2) + "</r>"), 6u);
}

TEST(XmlDepth, SkipsWhatIsNotAnElement) {
  const std::string prolog =
      "\xEF\xBB\xBF<?xml version=\"1.0\"?>\n"
      "<!DOCTYPE r [ <!ENTITY e \"<a><a><a>\"> <!-- <b><b> --> <!ATTLIST r x CDATA '<c>'> ]>\n"
      "<!-- <x><x><x><x> -- still comment --->";
  const std::string body =
      "<r a=\"<q><q>\" b='/>' c=\">\"><![CDATA[<z><z><z>]]><?pi <p><p> ?><k/>text &lt;</r>";
  EXPECT_EQ(xml_max_depth(prolog + body), 1u);
  EXPECT_EQ(xml_max_depth(std::string("<r><a/><b x=\"1\" /><c\n/></r>")), 1u);
  EXPECT_EQ(xml_max_depth(std::string("<r><!----><![CDATA[]]]]><a></a></r>")), 2u);
}

TEST(XmlDepth, DeepNestingIsMeasuredWithoutRecursion) {
  // Far deeper than any recursive parser survives: the scan keeps O(1) state.
  EXPECT_EQ(xml_max_depth(nested(1'000'000, "<node id=\"n\">", "</node>")), 1'000'000u);
  // Unclosed and malformed text is measured as far as it goes.
  EXPECT_EQ(xml_max_depth(std::string(200'000, '<')), 1u);
  std::string unclosed;
  for (int i = 0; i < 50'000; ++i) unclosed += "<u>";
  EXPECT_EQ(xml_max_depth(unclosed), 50'000u);
  EXPECT_EQ(xml_max_depth(std::string("<r><a x=\"never closed")), 2u);
}

TEST(XmlDepth, LooksLikeXml) {
  const auto check = [](const std::string& text) {
    std::stringbuf buf(text, std::ios_base::in);
    return looks_like_xml(buf);
  };
  EXPECT_TRUE(check("<?xml version='1.0'?><COLLADA/>"));
  EXPECT_TRUE(check("\xEF\xBB\xBF  \n\t<COLLADA>"));
  EXPECT_FALSE(check("solid cube\nfacet normal"));
  EXPECT_FALSE(check("OFF\n8 12 0"));
  EXPECT_FALSE(check(""));
  EXPECT_FALSE(check(std::string(80, '\0')));
}
