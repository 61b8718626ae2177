// The checked container every mimic state file is written in: the ipca model ("MIMICPCA") and the
// LDA state ("MIMICLDA"). Format: docs/formats.md, "State files (container)".
//
//   bytes  field
//   8      magic, 8 ASCII letters naming the kind of file
//   4      u32 container version: 2 (1 is the model file of mimic 0.1: one body, no records)
//   4      u32 0 (reserved)
//   8      u64 total length of the file in bytes, CRC included
//   8      u64 generation: the checkpoint's number (0: not saved as a checkpoint)
//   8      u64 lineage: a random number shared by the files of one checkpoint series (0: none)
//   ...    records, each: 4 ASCII tag, u16 record version, u16 flags (bit 0: optional, a reader
//          that does not know the tag skips it), u64 length, then length bytes
//   4      u32 CRC-32 (base/crc32.hpp) of every byte before it
//
// All numbers little-endian, doubles IEEE 754 binary64. A reader checks, in this order: magic,
// length, version, CRC, records (known tags, no tag twice, lengths inside the file); then the
// record's own reader checks every field: counts against caps and against the bytes left (so a
// count can never make it allocate more than the file holds), 64-bit values against their range
// before narrowing, doubles finite where the format says so.
#pragma once

#include <bit>
#include <cstdint>
#include <cstring>
#include <limits>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace mimic {

static_assert(std::endian::native == std::endian::little,
              "state files are little-endian; this build assumes a little-endian machine");

inline constexpr std::uint32_t kContainerVersion = 2;
inline constexpr std::size_t kContainerHeaderV1 = 24;
inline constexpr std::size_t kContainerHeader = 40;
inline constexpr std::size_t kRecordHeader = 16;

// Which checkpoint a state file belongs to (see core/checkpoint.hpp).
struct CheckpointId {
  std::uint64_t generation = 0;
  std::uint64_t lineage = 0;
  bool operator==(const CheckpointId&) const = default;
};

// Appends typed fields to a byte string.
class FieldWriter {
 public:
  template <typename T>
  void pod(T v) {
    char b[sizeof(T)];
    std::memcpy(b, &v, sizeof(T));
    out.append(b, sizeof(T));
  }
  void u8(std::uint8_t v) { pod(v); }
  void u16(std::uint16_t v) { pod(v); }
  void u32(std::uint32_t v) { pod(v); }
  void u64(std::uint64_t v) { pod(v); }
  void i64(std::int64_t v) { pod(v); }
  void f64(double v) { pod(v); }
  void flag(bool v) { u8(v ? 1 : 0); }
  void str(std::string_view s) {
    u64(s.size());
    out.append(s);
  }
  void doubles(const double* p, std::size_t n) {
    if (n) out.append(reinterpret_cast<const char*>(p), n * sizeof(double));
  }
  std::string out;
};

// Reads typed fields from a byte range; every failure is one mimic::Error line:
// "NAME: damaged WHAT: MESSAGE (record 'TAG', byte N)".
class FieldReader {
 public:
  FieldReader(std::string_view bytes, std::size_t begin, std::size_t end, std::string name,
              std::string what, std::string where);
  [[noreturn]] void fail(const std::string& message) const;

  std::size_t position() const { return pos_; }
  std::size_t remaining() const { return end_ - pos_; }
  bool at_end() const { return pos_ == end_; }
  void need(std::uint64_t n) const;
  // Fails unless every byte was read.
  void expect_end() const;

  std::uint8_t u8() { return pod<std::uint8_t>(); }
  std::uint16_t u16() { return pod<std::uint16_t>(); }
  std::uint32_t u32() { return pod<std::uint32_t>(); }
  std::uint64_t u64() { return pod<std::uint64_t>(); }
  std::int64_t i64() { return pod<std::int64_t>(); }
  double f64() { return pod<double>(); }
  // A double that must be finite.
  double finite(const char* what);
  bool flag(const char* what);
  // An enumeration stored as u8 code below `count`.
  template <typename E>
  E enumeration(unsigned count, const char* what) {
    const auto v = u8();
    if (v >= count) fail(std::string(what) + " has the unknown code " + std::to_string(v));
    return E(v);
  }
  // An i64 that must be in [lo, hi], checked before it is narrowed to T.
  template <typename T>
  T integer(std::int64_t lo, std::int64_t hi, const char* what) {
    const std::int64_t v = i64();
    if (v < lo || v > hi) out_of_range(what, v, lo, hi);
    return static_cast<T>(v);
  }
  // A u64 that must be at most `max`, checked before it is narrowed to T.
  template <typename T = std::size_t>
  T count(std::uint64_t max, const char* what) {
    const std::uint64_t v = u64();
    if (v > max) too_many(what, v, max);
    return static_cast<T>(v);
  }
  // A count of items of at least `min_item_bytes` each that must still fit in the bytes left (and
  // be at most `max`): it can never make the reader allocate more than the file holds.
  std::size_t items(std::uint64_t max, std::size_t min_item_bytes, const char* what);
  // A u64-length string of at most `max` bytes.
  std::string str(std::size_t max, const char* what);
  // n doubles into `out` (n checked against the bytes left first).
  void doubles(double* out, std::uint64_t n);

 private:
  template <typename T>
  T pod() {
    need(sizeof(T));
    T v;
    std::memcpy(&v, bytes_.data() + pos_, sizeof(T));
    pos_ += sizeof(T);
    return v;
  }
  [[noreturn]] void out_of_range(const char* what, std::int64_t v, std::int64_t lo,
                                 std::int64_t hi) const;
  [[noreturn]] void too_many(const char* what, std::uint64_t v, std::uint64_t max) const;

  std::string_view bytes_;
  std::size_t pos_, end_;
  std::string name_, what_, where_;
};

// Builds a container: records are begun, filled through field(), and ended.
class ContainerWriter {
 public:
  ContainerWriter(std::string_view magic, CheckpointId checkpoint = {});
  // Starts a record; `tag` is 4 ASCII characters. The previous record (if any) is ended.
  FieldWriter& record(std::string_view tag, std::uint16_t version, bool optional = false);
  // The finished file: lengths patched, CRC appended.
  std::string finish();

 private:
  void end_record();
  FieldWriter w_;
  std::size_t record_start_ = 0;
  bool in_record_ = false;
};

// A parsed, checked container.
class Container {
 public:
  struct Record {
    std::string tag;
    std::uint16_t version = 0;
    bool optional = false;
    std::size_t begin = 0, end = 0;  // the record's bytes within the file
  };

  // Checks magic, length, version and CRC, and the record table. `what` names the kind of file in
  // messages ("model file"); `name` is the file's path or another name for it. Known tags: any
  // record whose tag is not listed and not optional is refused ("written by a newer mimic?").
  // Version 1 files (MIMICPCA of mimic 0.1) come back as one record tagged `legacy_tag`.
  static Container parse(std::string_view bytes, std::string_view magic, std::string what,
                         std::string name, const std::vector<std::string_view>& known_tags,
                         std::string_view legacy_tag = {});
  // The header's checkpoint fields, or nullopt when `bytes` does not start like a container of
  // this magic (no CRC check: for choosing between files; parse() checks everything).
  static std::optional<CheckpointId> peek(std::string_view bytes, std::string_view magic);

  std::uint32_t version() const { return version_; }
  const CheckpointId& checkpoint() const { return checkpoint_; }
  const std::vector<Record>& records() const { return records_; }
  const Record* find(std::string_view tag) const;
  // A reader over one record's bytes; fails when the record is absent and `required`.
  FieldReader reader(const Record& r) const;
  std::optional<FieldReader> reader(std::string_view tag) const;
  FieldReader require(std::string_view tag) const;
  [[noreturn]] void fail(const std::string& message) const;

 private:
  std::string_view bytes_;
  std::string what_, name_;
  std::uint32_t version_ = 0;
  CheckpointId checkpoint_;
  std::vector<Record> records_;
};

}  // namespace mimic
