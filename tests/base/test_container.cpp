// The checked container of the state files: header, records, CRC, and the field reader's checks.
#include <gtest/gtest.h>

#include <cstring>

#include "base/container.hpp"
#include "base/crc32.hpp"
#include "base/error.hpp"
#include "base_test_util.hpp"

using mimic::Container;
using mimic::ContainerWriter;
using mimic::FieldReader;
using mimic::test::error_of;

namespace {

std::string sample(mimic::CheckpointId id = {}) {
  ContainerWriter w("MIMICTST", id);
  auto& a = w.record("AAAA", 3);
  a.u64(42);
  a.str("hello");
  a.f64(1.5);
  auto& b = w.record("BBBB", 1, /*optional=*/true);
  b.i64(-7);
  return w.finish();
}

Container parse(const std::string& s, std::vector<std::string_view> known = {"AAAA", "BBBB"}) {
  return Container::parse(s, "MIMICTST", "test file", "t.bin", known);
}

void fix_crc(std::string& s) {
  const std::uint32_t c = mimic::crc32(std::string_view(s).substr(0, s.size() - 4));
  std::memcpy(s.data() + s.size() - 4, &c, 4);
}

}  // namespace

TEST(Container, LayoutIsTheDocumentedOne) {
  const std::string s = sample({7, 0x1122334455667788ull});
  ASSERT_EQ(s.size(), 40u + (16 + 8 + 8 + 5 + 8) + (16 + 8) + 4);
  EXPECT_EQ(s.substr(0, 8), "MIMICTST");
  std::uint32_t v;
  std::uint64_t total, gen, lineage, len;
  std::memcpy(&v, s.data() + 8, 4);
  std::memcpy(&total, s.data() + 16, 8);
  std::memcpy(&gen, s.data() + 24, 8);
  std::memcpy(&lineage, s.data() + 32, 8);
  EXPECT_EQ(v, 2u);
  EXPECT_EQ(total, s.size());
  EXPECT_EQ(gen, 7u);
  EXPECT_EQ(lineage, 0x1122334455667788ull);
  EXPECT_EQ(s.substr(40, 4), "AAAA");
  std::memcpy(&len, s.data() + 48, 8);
  EXPECT_EQ(len, 8u + 8 + 5 + 8);
  std::uint32_t crc;
  std::memcpy(&crc, s.data() + s.size() - 4, 4);
  EXPECT_EQ(crc, mimic::crc32(std::string_view(s).substr(0, s.size() - 4)));
}

TEST(Container, RoundTripsRecordsAndCheckpoint) {
  const std::string s = sample({3, 9});
  const Container c = parse(s);
  EXPECT_EQ(c.checkpoint(), (mimic::CheckpointId{3, 9}));
  EXPECT_EQ(Container::peek(s, "MIMICTST"), (mimic::CheckpointId{3, 9}));
  EXPECT_FALSE(Container::peek(s, "MIMICXXX"));
  ASSERT_EQ(c.records().size(), 2u);
  EXPECT_EQ(c.records()[0].version, 3);
  FieldReader r = c.require("AAAA");
  EXPECT_EQ(r.u64(), 42u);
  EXPECT_EQ(r.str(100, "name"), "hello");
  EXPECT_EQ(r.finite("x"), 1.5);
  r.expect_end();
  FieldReader b = c.require("BBBB");
  EXPECT_EQ(b.i64(), -7);
}

TEST(Container, RefusesDamageInTheDocumentedOrder) {
  const std::string s = sample();
  EXPECT_EQ(error_of([&] { parse("XIMICTST" + s.substr(8)); }),
            "t.bin: not a mimic test file (it does not start with MIMICTST)");
  EXPECT_EQ(error_of([&] { parse(s.substr(0, 20)); }),
            "t.bin: truncated test file (20 bytes, shorter than a header)");
  EXPECT_EQ(error_of([&] { parse(s.substr(0, s.size() - 3)); }),
            "t.bin: truncated test file (" + std::to_string(s.size() - 3) + " of " +
                std::to_string(s.size()) + " bytes)");
  EXPECT_EQ(error_of([&] { parse(s + "zz"); }),
            "t.bin: test file has 2 unexpected bytes after its end");
  std::string v = s;
  v[8] = 9;
  EXPECT_EQ(error_of([&] { parse(v); }),
            "t.bin: test file format version 9 is not supported (this mimic reads version 2; a "
            "newer mimic wrote it?)");
  std::string flipped = s;
  flipped[60] ^= 1;
  EXPECT_NE(error_of([&] { parse(flipped); }).find("t.bin: integrity check failed (CRC-32 "),
            std::string::npos);
}

TEST(Container, RefusesUnknownRequiredRecordsAndSkipsUnknownOptionalOnes) {
  const std::string s = sample();
  // BBBB is optional: a reader that does not know it skips it.
  const Container c = parse(s, {"AAAA"});
  EXPECT_EQ(c.records().size(), 1u);
  EXPECT_EQ(c.find("BBBB"), nullptr);
  // AAAA is required.
  EXPECT_EQ(error_of([&] { parse(s, {"BBBB"}); }),
            "t.bin: test file has a record 'AAAA' this mimic does not know (written by a newer "
            "mimic?) (at byte 40)");
  // The same tag twice.
  ContainerWriter w("MIMICTST");
  w.record("AAAA", 1).u8(1);
  w.record("AAAA", 1).u8(2);
  EXPECT_EQ(error_of([&] { parse(w.finish()); }),
            "t.bin: damaged test file: record 'AAAA' appears twice (at byte 57)");
  EXPECT_EQ(error_of([&] { parse(sample()).require("CCCC"); }),
            "t.bin: damaged test file: the record 'CCCC' is missing");
}

TEST(Container, ARecordLengthPastTheEndIsRefusedEvenWithAValidCrc) {
  std::string s = sample();
  const std::uint64_t huge = 1ull << 40;
  std::memcpy(s.data() + 48, &huge, 8);
  fix_crc(s);
  EXPECT_EQ(error_of([&] { parse(s); }),
            "t.bin: damaged test file: record 'AAAA' runs past the end of the data (at byte 40)");
}

TEST(Container, VersionOneFilesAreReadAsOneLegacyRecord) {
  // mimic 0.1's model file: magic, u32 1, u32 0, u64 length, body, CRC.
  std::string s = "MIMICTST";
  const std::uint32_t one = 1, zero = 0;
  s.append(reinterpret_cast<const char*>(&one), 4);
  s.append(reinterpret_cast<const char*>(&zero), 4);
  const std::uint64_t total = 24 + 3 + 4;
  s.append(reinterpret_cast<const char*>(&total), 8);
  s += "abc";
  s.append(4, '\0');
  fix_crc(s);
  const Container c = Container::parse(s, "MIMICTST", "test file", "t.bin", {"OLD "}, "OLD ");
  ASSERT_EQ(c.records().size(), 1u);
  EXPECT_EQ(c.records()[0].tag, "OLD ");
  EXPECT_EQ(c.records()[0].end - c.records()[0].begin, 3u);
  EXPECT_EQ(c.checkpoint(), mimic::CheckpointId{});
  // Without a legacy tag, version 1 is refused.
  EXPECT_NE(error_of([&] { parse(s); }).find("format version 1 is not supported"),
            std::string::npos);
}

TEST(FieldReader, ChecksRangesBeforeNarrowingAndCountsAgainstTheBytesLeft) {
  ContainerWriter w("MIMICTST");
  auto& f = w.record("AAAA", 1);
  f.i64((std::int64_t(1) << 32) + 8);  // k = 2^32 + 8 would load as 8 if cut to int first
  f.u64(1000000);                      // a count of 1e6 items of 16 bytes each: not in the file
  f.u64(3);
  f.f64(std::numeric_limits<double>::quiet_NaN());
  f.u8(2);
  const std::string s = w.finish();
  const Container c = parse(s, {"AAAA"});
  {
    FieldReader r = c.require("AAAA");
    EXPECT_EQ(error_of([&] { r.integer<int>(1, 1 << 16, "k"); }),
              "t.bin: damaged test file: k is 4294967304, outside [1, 65536] (record 'AAAA', at "
              "byte 64)");
  }
  {
    FieldReader r = c.require("AAAA");
    r.i64();
    EXPECT_NE(error_of([&] {
                r.items(1u << 20, 16, "class count");
              }).find("class count is 1000000, more than the 17 bytes left can hold"),
              std::string::npos);
  }
  {
    FieldReader r = c.require("AAAA");
    r.i64();
    r.u64();
    EXPECT_NE(error_of([&] { r.count(2, "store"); }).find("store is 3, more than the limit 2"),
              std::string::npos);
  }
  {
    FieldReader r = c.require("AAAA");
    r.i64();
    r.u64();
    r.u64();
    EXPECT_NE(error_of([&] { r.finite("forgetting"); }).find("forgetting is not a finite number"),
              std::string::npos);
    r.f64();
    EXPECT_NE(error_of([&] { r.flag("lazy"); }).find("lazy is 2, not 0 or 1"), std::string::npos);
  }
  {
    FieldReader r = c.require("AAAA");
    EXPECT_NE(error_of([&] { r.str(8, "label"); }).find("label is 4294967304 bytes long"),
              std::string::npos);
  }
}
