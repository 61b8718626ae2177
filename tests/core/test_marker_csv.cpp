// Marker stream files (CSV): every malformed input is refused with its exact file:line:column
// message, and writing then reading gives back bit-identical values.
#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <limits>
#include <random>

#include "base/atomic_file.hpp"
#include "base/error.hpp"
#include "core/marker_csv.hpp"
#include "core_test_support.hpp"

using namespace mimic;

namespace {

const std::string kHead =
    "# mimic markers v1\n"
    "# dims: 2\n"
    "# markers: a,b\n"
    "# bones: a-b\n"
    "# fps: 15\n"
    "time,label,a.x,a.y,a.conf,b.x,b.y,b.conf\n";  // line 6; rows start on line 7

const std::string kGood = kHead +
                          "0,wave,1,2,1,3,4,0.5\n"
                          "0.5,wave,1.5,-2.5,1,,,\n";

// The error line parsing `text` gives, or "no error".
std::string error_of(const std::string& text) {
  try {
    parse_marker_csv(text, "t.csv");
  } catch (const ParseError& e) {
    return e.what();
  }
  return "no error";
}

std::string row_error(const std::string& row) { return error_of(kHead + row + "\n"); }

std::uint64_t bits(double v) { return std::bit_cast<std::uint64_t>(v); }

}  // namespace

TEST(IoMarkerCsv, ReadsAValidFile) {
  MarkerFile f = parse_marker_csv(kGood, "t.csv");
  EXPECT_EQ(f.header.layout, Layout({"a", "b"}, 2, {{0, 1}}));
  EXPECT_EQ(f.header.fps, 15.0);
  EXPECT_EQ(f.header.frames, 0u);
  ASSERT_EQ(f.frames.size(), 2u);
  EXPECT_EQ(f.frames[0].label, "wave");
  EXPECT_EQ(f.frames[0].markers[1].p[1], 4.0);
  EXPECT_EQ(f.frames[0].markers[1].confidence, 0.5);
  EXPECT_TRUE(f.frames[0].markers[1].visible);
  EXPECT_EQ(f.frames[1].time, 0.5);
  EXPECT_EQ(f.frames[1].markers[0].p[1], -2.5);
  EXPECT_FALSE(f.frames[1].markers[1].visible);
  EXPECT_TRUE(std::isnan(f.frames[1].markers[1].p[0]));
  EXPECT_EQ(f.frames[1].missing(), 1u);
}

TEST(IoMarkerCsv, AcceptsCrlfCommentsBlankLinesMetadataAndNan) {
  std::string text =
      "\xef\xbb\xbf# mimic markers v1\r\n"
      "# a free comment without a key\r\n"
      "# dims: 3\r\n"
      "# markers: p, q\r\n"
      "# bones: p - q\r\n"
      "# subject:  7 \r\n"
      "# frames: 2\r\n"
      "\r\n"
      "time,label,p.x,p.y,p.z,p.conf,q.x,q.y,q.z,q.conf\r\n"
      "0,,1,2,3,1,,,,\r\n"
      "# a comment between rows\r\n"
      "0,,nan,NaN,,0,4,5,6,0\r\n";
  MarkerFile f = parse_marker_csv(text, "t.csv");
  EXPECT_EQ(f.header.layout, Layout({"p", "q"}, 3, {{0, 1}}));
  EXPECT_EQ(f.header.fps, 0.0);
  EXPECT_EQ(f.header.frames, 2u);
  EXPECT_EQ(f.header.get("subject"), std::optional<std::string>("7"));
  EXPECT_EQ(f.header.get("nothing"), std::nullopt);
  ASSERT_EQ(f.frames.size(), 2u);
  EXPECT_EQ(f.frames[0].markers[0].p[2], 3.0);
  EXPECT_FALSE(f.frames[1].markers[0].visible);
  EXPECT_EQ(f.frames[1].markers[1].p[2], 6.0);
}

TEST(IoMarkerCsv, RefusesEmptyTruncatedAndBinaryFiles) {
  EXPECT_EQ(error_of(""), "t.csv:1:1: empty file, expected the first line '# mimic markers v1'");
  // Cut in the middle of the last row, and cut right after a complete row's last byte.
  EXPECT_EQ(error_of(kHead + "0,wave,1,2"),
            "t.csv:7:11: the last line ends without a newline (truncated file?)");
  EXPECT_EQ(error_of(kHead + "0,wave,1,2,1,3,4,0.5"),
            "t.csv:7:21: the last line ends without a newline (truncated file?)");
  EXPECT_EQ(error_of("# mimic mar"),
            "t.csv:1:12: the last line ends without a newline (truncated file?)");
  EXPECT_EQ(error_of(std::string("\x7f"
                                 "ELF\x02\x01\x01\0\0\n",
                                 10)),
            "t.csv:1:1: expected the first line to be '# mimic markers v1' (is this a mimic "
            "marker file?), found '\\x7fELF\\x02\\x01\\x01\\x00\\x00'");
  EXPECT_EQ(error_of("# mimic markers v2\n"),
            "t.csv:1:18: expected the first line to be '# mimic markers v1' (is this a mimic "
            "marker file?), found '# mimic markers v2'");
  EXPECT_EQ(error_of(kHead + std::string("0,wave,1,2,1,3\0,4,0.5\n", 22)),
            "t.csv:7:15: unexpected control byte 0x00 (binary data?)");
  EXPECT_EQ(error_of(kHead + "0,wave,1,2,1,3,4,\xff\xfe\n"),
            "t.csv:7:18: expected a number for 'b.conf', found '\\xff\\xfe'");
}

TEST(IoMarkerCsv, RefusesWrongFieldCounts) {
  EXPECT_EQ(row_error("0,wave,1,2,1,3,4"),
            "t.csv:7:17: expected 8 fields (time, label, then 2 coordinates and a confidence for "
            "each of 2 markers), found 7");
  EXPECT_EQ(row_error("0,wave,1,2,1,3,4,1,9"),
            "t.csv:7:20: expected 8 fields (time, label, then 2 coordinates and a confidence for "
            "each of 2 markers), found 9");
  EXPECT_EQ(row_error("0;wave;1;2;1;3;4;1"),
            "t.csv:7:19: expected 8 fields (time, label, then 2 coordinates and a confidence for "
            "each of 2 markers), found 1");
}

TEST(IoMarkerCsv, RefusesBadNumbers) {
  EXPECT_EQ(row_error("0,wave,1,abc,1,3,4,1"),
            "t.csv:7:10: expected a number for 'a.y', found 'abc'");
  EXPECT_EQ(row_error("0,wave,1, 2,1,3,4,1"),
            "t.csv:7:10: expected a number for 'a.y', found ' 2'");
  EXPECT_EQ(row_error("0,wave,1,2,1,0x10,4,1"),
            "t.csv:7:14: expected a number for 'b.x', found '0x10'");
  EXPECT_EQ(row_error("0,wave,inf,2,1,3,4,1"),
            "t.csv:7:8: 'a.x' value 'inf' is beyond the limit |value| <= 10000000");
  EXPECT_EQ(row_error("0,wave,1,-infinity,1,3,4,1"),
            "t.csv:7:10: 'a.y' value '-infinity' is beyond the limit |value| <= 10000000");
  EXPECT_EQ(row_error("0,wave,1,2,1,1e400,4,1"),
            "t.csv:7:14: 'b.x' value '1e400' is beyond the limit |value| <= 10000000");
  EXPECT_EQ(row_error("0,wave,1,2,1,3,-10000000.5,1"),
            "t.csv:7:16: 'b.y' value -10000000.5 is beyond the limit |value| <= 10000000");
  EXPECT_EQ(error_of(kHead + "0,wave,1,2,1,3,10000000,1\n").substr(0, 8), "no error");
  EXPECT_EQ(row_error("0,wave,1,2,1.5,3,4,1"),
            "t.csv:7:12: confidence 1.5 of marker 'a' is outside [0, 1]");
  EXPECT_EQ(row_error("0,wave,1,2,-0.1,3,4,1"),
            "t.csv:7:12: confidence -0.1 of marker 'a' is outside [0, 1]");
  EXPECT_EQ(row_error("0,wave,1,2,inf,3,4,1"),
            "t.csv:7:12: confidence 'inf' of marker 'a' is outside [0, 1]");
}

TEST(IoMarkerCsv, RefusesBadTimesAndLabels) {
  EXPECT_EQ(row_error(",wave,1,2,1,3,4,1"),
            "t.csv:7:1: expected the time in seconds, found an empty field");
  EXPECT_EQ(row_error("nan,wave,1,2,1,3,4,1"), "t.csv:7:1: time 'nan' is not finite");
  EXPECT_EQ(row_error("inf,wave,1,2,1,3,4,1"), "t.csv:7:1: time 'inf' is not finite");
  EXPECT_EQ(row_error("-1,wave,1,2,1,3,4,1"),
            "t.csv:7:1: time -1 is outside [0, 1000000000] seconds");
  EXPECT_EQ(row_error("2e9,wave,1,2,1,3,4,1"),
            "t.csv:7:1: time 2000000000 is outside [0, 1000000000] seconds");
  EXPECT_EQ(row_error("1s,wave,1,2,1,3,4,1"),
            "t.csv:7:1: expected the time in seconds, found '1s'");
  EXPECT_EQ(error_of(kHead + "0.5,wave,1,2,1,3,4,1\n0.25,wave,1,2,1,3,4,1\n"),
            "t.csv:8:1: time 0.25 is before the previous row's 0.5 (times must not decrease)");
  EXPECT_EQ(error_of(kHead + "0.5,w,1,2,1,3,4,1\n0.5,w,1,2,1,3,4,1\n").substr(0, 8), "no error");
  EXPECT_EQ(row_error("0,high wave,1,2,1,3,4,1"),
            "t.csv:7:3: expected a label made of [A-Za-z0-9_.:+-], found 'high wave'");
  EXPECT_EQ(row_error("0,\"wave\",1,2,1,3,4,1"),
            "t.csv:7:3: expected a label made of [A-Za-z0-9_.:+-], found '\"wave\"'");
  // Issue 17: terminal escapes and text that is not UTF-8 are no label either.
  EXPECT_EQ(row_error("0,wa\x1b[31mve,1,2,1,3,4,1"),
            "t.csv:7:5: unexpected control byte 0x1b (binary data?)");
  EXPECT_EQ(row_error("0,caf\xe9,1,2,1,3,4,1"),
            "t.csv:7:3: expected a label made of [A-Za-z0-9_.:+-], found 'caf\\xe9'");
}

TEST(IoMarkerCsv, RefusesHalfMissingMarkers) {
  EXPECT_EQ(row_error("0,wave,1,,1,3,4,1"),
            "t.csv:7:10: marker 'a' has x but no y (a marker is either complete or missing)");
  EXPECT_EQ(row_error("0,wave,nan,2,1,3,4,1"),
            "t.csv:7:8: marker 'a' has y but no x (a marker is either complete or missing)");
  EXPECT_EQ(row_error("0,wave,1,2,,3,4,1"),
            "t.csv:7:12: expected the confidence of marker 'a', a number in [0, 1], found ''");
  EXPECT_EQ(row_error("0,wave,,,0.5,3,4,1"),
            "t.csv:7:10: marker 'a' has no coordinates but confidence 0.5 (a missing marker has "
            "empty fields)");
  EXPECT_EQ(error_of(kHead + "0,wave,,,0,3,4,1\n").substr(0, 8), "no error");
}

TEST(IoMarkerCsv, RefusesHeadersThatContradictTheRows) {
  // The column line names markers the header does not have.
  EXPECT_EQ(error_of("# mimic markers v1\n# dims: 2\n# markers: a,b\n"
                     "time,label,a.x,a.y,a.conf,c.x,c.y,c.conf\n0,,1,2,1,3,4,1\n"),
            "t.csv:4:27: expected column 'b.x' (from the header's dims and markers), found 'c.x'");
  // dims 3 in the header, 2D columns.
  EXPECT_EQ(error_of("# mimic markers v1\n# dims: 3\n# markers: a\n"
                     "time,label,a.x,a.y,a.conf\n0,,1,2,1\n"),
            "t.csv:4:20: expected column 'a.z' (from the header's dims and markers), found "
            "'a.conf'");
  // One marker in the header, two in the columns.
  EXPECT_EQ(error_of("# mimic markers v1\n# dims: 2\n# markers: a\n"
                     "time,label,a.x,a.y,a.conf,b.x,b.y,b.conf\n0,,1,2,1,3,4,1\n"),
            "t.csv:4:27: unexpected column 'b.x': the header's 1 markers give 5 columns");
  // Columns cut short.
  EXPECT_EQ(error_of("# mimic markers v1\n# dims: 2\n# markers: a,b\ntime,label,a.x,a.y\n"),
            "t.csv:4:19: expected column 'a.conf' (from the header's dims and markers), the line "
            "ended");
  // No column line at all: the first row is taken for it.
  EXPECT_EQ(error_of("# mimic markers v1\n# dims: 2\n# markers: a\n0,,1,2,1\n"),
            "t.csv:4:1: expected column 'time' (every marker file's column line starts "
            "'time,label'), found '0'");
  // The header declares more frames than there are rows, or fewer.
  EXPECT_EQ(error_of("# mimic markers v1\n# dims: 2\n# markers: a\n# frames: 3\n"
                     "time,label,a.x,a.y,a.conf\n0,,1,2,1\n1,,1,2,1\n"),
            "t.csv:8:1: the file ends after 2 rows but the header declares 'frames: 3' (line 4; "
            "truncated file?)");
  EXPECT_EQ(error_of("# mimic markers v1\n# dims: 2\n# markers: a\n# frames: 1\n"
                     "time,label,a.x,a.y,a.conf\n0,,1,2,1\n1,,1,2,1\n"),
            "t.csv:7:1: one row more than the header's 'frames: 1' (line 4)");
}

TEST(IoMarkerCsv, RefusesBadHeaders) {
  const std::string m = "# mimic markers v1\n";
  const std::string cols = "time,label,a.x,a.y,a.conf\n0,,1,2,1\n";
  EXPECT_EQ(error_of(m + "# markers: a\n" + cols),
            "t.csv:3:1: expected '# dims: 2' or '# dims: 3' in the header before this line");
  EXPECT_EQ(error_of(m + "# dims: 2\n" + cols),
            "t.csv:3:1: expected '# markers: name,name,...' in the header before this line");
  EXPECT_EQ(error_of(m + "# dims: 4\n"), "t.csv:2:9: expected dims 2 or 3, found '4'");
  EXPECT_EQ(error_of(m + "# dims: 2\n# dims: 2\n"), "t.csv:3:3: header field 'dims' given twice");
  EXPECT_EQ(error_of(m + "# dims: 2\n# who: x\n# who: y\n"),
            "t.csv:4:3: header field 'who' given twice");
  EXPECT_EQ(error_of(m + "# fps: -15\n"),
            "t.csv:2:8: expected fps, a number in (0, 1000000], found '-15'");
  EXPECT_EQ(error_of(m + "# fps: nan\n"),
            "t.csv:2:8: expected fps, a number in (0, 1000000], found 'nan'");
  EXPECT_EQ(error_of(m + "# frames: 2.5\n"),
            "t.csv:2:11: expected frames, a whole number from 1 to 1000000000, found '2.5'");
  EXPECT_EQ(error_of(m + "# dims: 2\n# markers: a,b c\n" + cols),
            "t.csv:3:14: expected a marker name made of [A-Za-z0-9_.], found 'b c'");
  EXPECT_EQ(error_of(m + "# dims: 2\n# markers: a,b,a\n" + cols),
            "t.csv:3:16: marker 'a' appears twice");
  EXPECT_EQ(error_of(m + "# dims: 2\n# markers: a\n# bones: a-b\n" + cols),
            "t.csv:4:10: expected a bone 'name-name' joining two of the header's markers, found "
            "'a-b'");
  EXPECT_EQ(error_of(m + "# dims: 2\n# markers: a\n# bones: a-a\n" + cols),
            "t.csv:4:10: bone 'a-a' joins a marker to itself");
  EXPECT_EQ(error_of(m + "# dims: 2\n# markers: a\n"),
            "t.csv:4:1: the file ends in the header; expected the column line 'time,label,...'");
  EXPECT_EQ(error_of(m + "# dims: 2\n# markers: a\ntime,label,a.x,a.y,a.conf\n# only comments\n"),
            "t.csv:6:1: the file ends before the first data row (a marker file holds at least one "
            "frame)");
}

TEST(IoMarkerCsv, ErrorsCarryTheirPlace) {
  try {
    parse_marker_csv(kHead + "0,wave,1,abc,1,3,4,1\n", "t.csv");
    FAIL() << "no error";
  } catch (const ParseError& e) {
    EXPECT_EQ(e.file(), "t.csv");
    EXPECT_EQ(e.line(), 7u);
    EXPECT_EQ(e.column(), 10u);
    EXPECT_EQ(e.message(), "expected a number for 'a.y', found 'abc'");
  }
}

TEST(IoMarkerCsv, IncrementalParserMatchesTheWholeFileReader) {
  MarkerCsvParser p("stream");
  std::size_t rows = 0;
  std::size_t start = 0;
  while (start < kGood.size()) {
    std::size_t nl = kGood.find('\n', start);
    EXPECT_EQ(p.header_complete(), p.line_number() >= 6);
    if (p.line(std::string_view(kGood).substr(start, nl - start))) ++rows;
    start = nl + 1;
  }
  EXPECT_NO_THROW(p.finish(true));
  EXPECT_EQ(rows, 2u);
  EXPECT_EQ(p.frames(), 2u);
  EXPECT_EQ(p.line_number(), 8u);
  EXPECT_EQ(p.header(), parse_marker_csv(kGood, "t.csv").header);
  try {
    p.finish(false);
    FAIL() << "no error";
  } catch (const ParseError& e) {
    EXPECT_STREQ(e.what(), "stream:8:23: the last line ends without a newline (truncated file?)");
  }
  MarkerCsvParser empty("stream");
  EXPECT_THROW(empty.finish(true), ParseError);
}

TEST(IoMarkerCsv, RoundTripIsBitExact) {
  Layout l({"head", "r.hand", "foot"}, 3, {{0, 1}, {0, 2}});
  MarkerFile f;
  f.header.layout = l;
  f.header.fps = 29.97;
  f.header.meta = {{"subject", "3"}, {"source", "synthetic, with: colons"}};
  const double denorm = std::numeric_limits<double>::denorm_min();
  const double values[] = {-0.0,
                           0.0,
                           denorm,
                           -denorm,
                           std::numeric_limits<double>::min() / 3,  // subnormal
                           0.1,
                           1.0 / 3.0,
                           -2.0 / 3.0,
                           1234567.8901234567,  // 17 significant digits
                           9999999.999999998,
                           -kMarkerCsvMaxCoordinate,
                           kMarkerCsvMaxCoordinate,
                           std::nextafter(1.0, 0.0),
                           6.02214076e-23,
                           123.0};
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-1e7, 1e7), c(0, 1);
  double t = 0;
  for (int j = 0; j < 40; ++j) {
    Frame fr(l.size());
    fr.time = t;
    t = std::nextafter(t + (j % 3 == 0 ? 0.0 : 1.0 / 30.0), 1e9);
    fr.label = j < 20 ? "M1" : "M2+M5";
    for (std::size_t k = 0; k < l.size(); ++k) {
      if ((j + int(k)) % 7 == 3) continue;  // missing
      Marker m;
      m.visible = true;
      for (int d = 0; d < 3; ++d)
        m.p[std::size_t(d)] =
            j < 5 ? values[(std::size_t(j) * 3 + k * 3 + std::size_t(d)) % 15] : u(rng);
      m.confidence = j % 5 == 0 ? (j % 2 ? 1.0 : 0.0) : c(rng);
      fr.markers[k] = m;
    }
    f.frames.push_back(fr);
  }
  f.frames[1].time = denorm;  // subnormal time
  const std::string text = marker_csv(f);
  MarkerFile back = parse_marker_csv(text, "rt.csv");
  EXPECT_EQ(back.header.layout, l);
  EXPECT_EQ(bits(back.header.fps), bits(29.97));
  EXPECT_EQ(back.header.frames, 40u);
  EXPECT_EQ(back.header.meta, f.header.meta);
  ASSERT_EQ(back.frames.size(), f.frames.size());
  std::size_t missing = 0;
  for (std::size_t j = 0; j < f.frames.size(); ++j) {
    const Frame& a = f.frames[j];
    const Frame& b = back.frames[j];
    EXPECT_EQ(bits(a.time), bits(b.time)) << j;
    EXPECT_EQ(a.label, b.label);
    for (std::size_t k = 0; k < l.size(); ++k) {
      ASSERT_EQ(a.markers[k].visible, b.markers[k].visible) << j << " " << k;
      if (!a.markers[k].visible) {
        ++missing;
        continue;
      }
      for (std::size_t d = 0; d < 3; ++d)
        EXPECT_EQ(bits(a.markers[k].p[d]), bits(b.markers[k].p[d])) << j << " " << k << " " << d;
      EXPECT_EQ(bits(a.markers[k].confidence), bits(b.markers[k].confidence));
    }
  }
  EXPECT_GT(missing, 10u);
  // Negative zero really went through as "-0", and a second write is byte-identical.
  EXPECT_NE(text.find(",-0,"), std::string::npos);
  EXPECT_EQ(marker_csv(back), text);
}

TEST(IoMarkerCsv, WriterRefusesWhatTheReaderWould) {
  Layout l({"a"}, 2);
  MarkerFile f;
  f.header.layout = l;
  Frame fr(1);
  fr.markers[0] = Marker::at(1, 2);
  f.frames = {fr};
  EXPECT_NO_THROW(marker_csv(f));
  auto refuses = [&](auto change) {
    MarkerFile g = f;
    change(g);
    EXPECT_THROW(marker_csv(g), Error);
  };
  refuses([](MarkerFile& g) { g.frames[0].markers[0].p[0] = 2e7; });
  refuses([](MarkerFile& g) { g.frames[0].markers[0].p[1] = kNaN; });
  refuses([](MarkerFile& g) { g.frames[0].markers[0].confidence = 1.5; });
  refuses([](MarkerFile& g) { g.frames[0].label = "a,b"; });
  refuses([](MarkerFile& g) { g.frames[0].time = -1; });
  refuses([](MarkerFile& g) { g.frames[0].markers.clear(); });
  refuses([](MarkerFile& g) { g.frames.clear(); });
  refuses([](MarkerFile& g) { g.header.fps = -3; });
  refuses([](MarkerFile& g) { g.header.meta = {{"dims", "3"}}; });
  refuses([](MarkerFile& g) { g.header.meta = {{"bad key", "x"}}; });
  refuses([](MarkerFile& g) { g.header.meta = {{"k", "two\nlines"}}; });
  refuses([](MarkerFile& g) {
    g.frames.push_back(g.frames[0]);
    g.frames[0].time = 1;
  });
  // Streaming pieces: a header then rows parse back through the incremental parser.
  std::string s = marker_csv_header(f.header) + marker_csv_row(l, fr) + marker_csv_row(l, fr);
  EXPECT_EQ(parse_marker_csv(s, "s").frames.size(), 2u);
}

TEST(IoMarkerCsv, WritesAndReadsFiles) {
  namespace fs = std::filesystem;
  const fs::path dir = core_test::fresh_dir("io", "csv");
  MarkerFile f = parse_marker_csv(kGood, "t.csv");
  const std::string path = (dir / "m.csv").string();
  write_marker_file(path, f);
  MarkerFile back = read_marker_file(path);
  EXPECT_EQ(back.frames.size(), 2u);
  EXPECT_EQ(back.header.frames, 2u);
  try {
    read_marker_file((dir / "absent.csv").string());
    FAIL() << "no error";
  } catch (const ParseError&) {
    FAIL() << "a file that cannot be opened is not a parse error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("absent.csv: cannot open"), std::string::npos);
  }
  try {
    read_marker_file(dir.string());
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(e.what(), dir.string() +
                            ": is a directory, not a marker file (mimic reads regular files only)");
  }
  write_file_atomically(path, kHead + "0,wave,1,abc,1,3,4,1\n");
  try {
    read_marker_file(path);
    FAIL() << "no error";
  } catch (const ParseError& e) {
    EXPECT_EQ(e.what(), path + ":7:10: expected a number for 'a.y', found 'abc'");
  }
  fs::remove_all(dir);
}

// Random damage to a valid file: only ParseError comes out (deterministic seed, bounded).
TEST(IoMarkerCsv, RandomDamageGivesOnlyParseErrors) {
  Layout l({"a", "b", "c"}, 2, {{0, 1}});
  MarkerFile f;
  f.header.layout = l;
  f.header.fps = 15;
  for (int j = 0; j < 12; ++j) {
    Frame fr(3);
    fr.time = j / 15.0;
    fr.label = "x";
    for (std::size_t k = 0; k < 3; ++k)
      if ((j + int(k)) % 4) fr.markers[k] = Marker::at(j * 1.25 + double(k), -3.5 * j, 0.75);
    f.frames.push_back(fr);
  }
  const std::string good = marker_csv(f);
  ASSERT_NO_THROW(parse_marker_csv(good, "g"));
  std::mt19937 rng(12345);
  std::size_t refused = 0, accepted = 0;
  auto attempt = [&](const std::string& text) {
    try {
      MarkerFile m = parse_marker_csv(text, "f");
      ++accepted;
      EXPECT_FALSE(m.frames.empty());
    } catch (const ParseError& e) {
      ++refused;
      EXPECT_EQ(std::string(e.what()).find('\n'), std::string::npos);
      EXPECT_EQ(std::string(e.what()).rfind("f:", 0), 0u);
    } catch (const std::exception& e) {
      ADD_FAILURE() << "not a ParseError: " << e.what();
    }
  };
  // Every truncation.
  for (std::size_t n = 0; n < good.size(); ++n) attempt(good.substr(0, n));
  // Random byte flips, insertions and deletions.
  const char alphabet[] = "0123456789.,-+eE#: \r\nnaifx\t\x00\xff";
  for (int i = 0; i < 3000; ++i) {
    std::string t = good;
    int edits = 1 + int(rng() % 4);
    for (int e = 0; e < edits && !t.empty(); ++e) {
      std::size_t pos = rng() % t.size();
      char c = rng() % 2 ? alphabet[rng() % (sizeof alphabet - 1)] : char(rng() % 256);
      switch (rng() % 3) {
        case 0:
          t[pos] = c;
          break;
        case 1:
          t.insert(t.begin() + std::ptrdiff_t(pos), c);
          break;
        default:
          t.erase(pos, 1);
      }
    }
    attempt(t);
  }
  // Pure random bytes.
  for (int i = 0; i < 300; ++i) {
    std::string t(rng() % 200, '\0');
    for (char& ch : t) ch = char(rng() % 256);
    attempt(t);
  }
  EXPECT_GT(refused, 3000u);
  EXPECT_GT(accepted, 0u);  // some edits keep the file valid (e.g. a digit for a digit)
}
