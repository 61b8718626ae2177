// Bounded readers of the ranges file and the marker CSV: label caps, UTF-8, control characters,
// and files that are not regular files.
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "base/error.hpp"
#include "core/marker_csv.hpp"
#include "core/segment.hpp"
#include "core_test_support.hpp"

namespace fs = std::filesystem;

using core_test::error_of;

namespace {}  // namespace

// A 10 MB label in a ranges file cost 3.2 GB (a copy in every frame).
TEST(IoBounds, RangeLabelsAreShortUtf8TextWithoutControlCharacters) {
  EXPECT_EQ(mimic::parse_label_ranges("0,1,raise right hand\n1,2,gr\xc3\xbc\xc3\x9f"
                                      "en\n",
                                      "r.csv")
                .size(),
            2u);
  EXPECT_EQ(
      error_of([] { mimic::parse_label_ranges("0,1," + std::string(300, 'a') + "\n", "r.csv"); }),
      "r.csv:1:5: label: a label has at most 256 bytes, this one has 300");
  EXPECT_EQ(error_of([] { mimic::parse_label_ranges("0,1,M1\n1,2,wa\x1b[31mve\n", "r.csv"); }),
            "r.csv:2:7: label: a label may not hold control characters (U+001B at byte 3)");
  EXPECT_EQ(error_of([] { mimic::parse_label_ranges("0,1,caf\xe9\n", "r.csv"); }),
            "r.csv:1:8: label: a label must be UTF-8 text; byte 4 is not");
}

TEST(IoBounds, RangesFilesThatAreNotRegularFilesAreRefused) {
  EXPECT_EQ(error_of([] { mimic::read_label_ranges("/dev/zero"); }),
            "/dev/zero: is a character device, not a ranges file (mimic reads regular files only)");
  const std::string d = MIMIC_SOURCE_DIR "/pipelines";
  // It said "no labelled time ranges in the file".
  EXPECT_EQ(error_of([&] { mimic::read_label_ranges(d); }),
            d + ": is a directory, not a ranges file (mimic reads regular files only)");
}

TEST(IoBounds, MarkerCsvLabelsAndMetadataAreCapped) {
  const std::string head =
      "# mimic markers v1\n# dims: 2\n# markers: a\ntime,label,a.x,a.y,a.conf\n";
  EXPECT_EQ(error_of([&] {
              mimic::parse_marker_csv(head + "0," + std::string(257, 'L') + ",1,2,1\n", "t.csv");
            }),
            "t.csv:5:3: a label has at most 256 bytes, this one has 257");
  EXPECT_EQ(error_of([&] {
              mimic::parse_marker_csv("# mimic markers v1\n# note: " + std::string(5000, 'n') +
                                          "\n# dims: 2\n# markers: a\ntime,label,a.x,a.y,a.conf\n"
                                          "0,,1,2,1\n",
                                      "t.csv");
            }),
            "t.csv:2:9: header field 'note' is longer than 4096 bytes");
}

TEST(IoBounds, MarkerFilesAreStreamedAndRefusedWhenNotRegular) {
  const fs::path d = core_test::fresh_dir("bounds", "fifo");
  const std::string fifo = (d / "f.csv").string();
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0644), 0);
  EXPECT_EQ(error_of([&] { mimic::read_marker_file(fifo); }),
            fifo + ": is a FIFO (named pipe), not a marker file (mimic reads regular files only)");
  EXPECT_EQ(error_of([&] { mimic::read_marker_file("/dev/zero"); }),
            "/dev/zero: is a character device, not a marker file (mimic reads regular files only)");
  // The streaming reader gives what the whole-file parser gives, truncation included.
  const std::string text =
      "# mimic markers v1\n# dims: 2\n# markers: a\ntime,label,a.x,a.y,a.conf\n0,M1,1,2,1\n"
      "0.1,M1,1.5,2,1\n";
  std::ofstream(d / "ok.csv") << text;
  std::ofstream(d / "cut.csv") << text.substr(0, text.size() - 3);
  const auto whole = mimic::parse_marker_csv(text, "x");
  std::size_t n = 0;
  const auto header = mimic::scan_marker_file((d / "ok.csv").string(), [&](mimic::Frame&& f) {
    EXPECT_EQ(f.time, whole.frames[n].time);
    ++n;
  });
  EXPECT_EQ(n, 2u);
  EXPECT_EQ(header, whole.header);
  EXPECT_EQ(
      error_of([&] { mimic::read_marker_file((d / "cut.csv").string()); }),
      (d / "cut.csv").string() + ":6:13: the last line ends without a newline (truncated file?)");
  fs::remove_all(d);
}
