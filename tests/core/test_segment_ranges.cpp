// Labelled time ranges files: what they accept and the exact errors for what they refuse.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "base/error.hpp"
#include "core/segment.hpp"
#include "core_test_support.hpp"

using namespace mimic;

namespace {

std::string error_of(std::string_view text) {
  try {
    parse_label_ranges(text, "r.csv");
  } catch (const ParseError& e) {
    return e.what();
  }
  return "(no error)";
}

}  // namespace

TEST(SeqRanges, AcceptsHeaderCommentsBlankLinesAndCrlf) {
  auto r = parse_label_ranges(
      "start,end,label\r\n# a comment\r\n\r\n0,1.5,raise right hand\r\n"
      "  2 , 4e0 , M2\r\n4,5,M2",
      "r.csv");
  ASSERT_EQ(r.size(), 3u);
  EXPECT_EQ(r[0].label, "raise right hand");
  EXPECT_EQ(r[0].end, 1.5);
  EXPECT_EQ(r[0].line, 4u);
  EXPECT_EQ(r[1].start, 2.0);
  EXPECT_EQ(r[1].end, 4.0);
  EXPECT_EQ(r[1].label, "M2");
  EXPECT_EQ(r[2].line, 6u);
  // Without a header too.
  EXPECT_EQ(parse_label_ranges("0,1,a\n", "r.csv").size(), 1u);
}

TEST(SeqRanges, ErrorsNameFileLineAndColumn) {
  EXPECT_EQ(error_of("start,end,label\nabc,1,M1\n"),
            "r.csv:2:1: start: expected a time in seconds, found 'abc'");
  EXPECT_EQ(error_of("0,1,M1\n1, 2x,M1\n"),
            "r.csv:2:4: end: expected a time in seconds, found '2x'");
  EXPECT_EQ(error_of("0,,M1\n"), "r.csv:1:3: end: expected a time in seconds, found nothing");
  EXPECT_EQ(error_of("-1,2,M1\n"), "r.csv:1:1: start: expected a finite time >= 0, found '-1'");
  EXPECT_EQ(error_of("0,inf,M1\n"), "r.csv:1:3: end: expected a finite time >= 0, found 'inf'");
  EXPECT_EQ(error_of("2.0,1,M1\n"), "r.csv:1:5: end 1 is not after start 2.0");
  EXPECT_EQ(error_of("0,1\n"), "r.csv:1: expected 3 fields start,end,label, found 2");
  EXPECT_EQ(error_of("0,1,a,b\n"), "r.csv:1:6: unexpected 4th field (a label may not contain ',')");
  EXPECT_EQ(error_of("0,1,  \n"), "r.csv:1:7: label: expected a label, found nothing");
  EXPECT_EQ(error_of("0,2,a\n1.5,3,b\n"),
            "r.csv:2:1: range starts at 1.5 s, before the range on line 1 ends (2 s); ranges "
            "must be in time order and must not overlap");
  EXPECT_EQ(error_of("# nothing\n\nstart,end,label\n"),
            "r.csv: no labelled time ranges in the file");
  EXPECT_EQ(error_of(""), "r.csv: no labelled time ranges in the file");
  // A header anywhere but first is a bad row.
  EXPECT_EQ(error_of("0,1,a\nstart,end,label\n"),
            "r.csv:2:1: start: expected a time in seconds, found 'start'");
}

TEST(SeqRanges, ReadsFilesAndNamesMissingOnes) {
  const std::string path = (core_test::fresh_dir("seq", "ranges") / "seq_ranges_test.csv").string();
  {
    std::ofstream o(path);
    o << "start,end,label\n0,1,M1\n1,x,M2\n";
  }
  try {
    read_label_ranges(path);
    FAIL() << "no error";
  } catch (const ParseError& e) {
    EXPECT_EQ(std::string(e.what()), path + ":3:3: end: expected a time in seconds, found 'x'");
  }
  std::filesystem::remove(path);
  try {
    read_label_ranges(path);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
  }
}
