#include "base/container.hpp"

#include <cmath>
#include <cstdio>

#include "base/crc32.hpp"
#include "base/error.hpp"

namespace mimic {

namespace {

template <typename T>
T load(std::string_view b, std::size_t at) {
  T v;
  std::memcpy(&v, b.data() + at, sizeof(T));
  return v;
}

bool printable_tag(std::string_view t) {
  for (char c : t)
    if (c < 0x20 || c > 0x7e) return false;
  return true;
}

std::string shown_tag(std::string_view t) {
  if (printable_tag(t)) return "'" + std::string(t) + "'";
  std::string s = "0x";
  char buf[4];
  for (unsigned char c : t) {
    std::snprintf(buf, sizeof buf, "%02x", unsigned(c));
    s += buf;
  }
  return s;
}

}  // namespace

// ---------------------------------------------------------------------------------------------

FieldReader::FieldReader(std::string_view bytes, std::size_t begin, std::size_t end,
                         std::string name, std::string what, std::string where)
    : bytes_(bytes),
      pos_(begin),
      end_(end),
      name_(std::move(name)),
      what_(std::move(what)),
      where_(std::move(where)) {}

void FieldReader::fail(const std::string& message) const {
  throw Error(name_ + ": damaged " + what_ + ": " + message + " (" + where_ + "at byte " +
              std::to_string(pos_) + ")");
}

void FieldReader::need(std::uint64_t n) const {
  if (n > end_ - pos_) fail("field runs past the end of the data");
}

void FieldReader::expect_end() const {
  if (pos_ != end_) fail("unexpected bytes after the last field");
}

double FieldReader::finite(const char* what) {
  const double v = f64();
  if (!std::isfinite(v)) {
    pos_ -= sizeof(double);
    fail(std::string(what) + " is not a finite number");
  }
  return v;
}

bool FieldReader::flag(const char* what) {
  const auto v = u8();
  if (v > 1) fail(std::string(what) + " is " + std::to_string(v) + ", not 0 or 1");
  return v == 1;
}

void FieldReader::out_of_range(const char* what, std::int64_t v, std::int64_t lo,
                               std::int64_t hi) const {
  fail(std::string(what) + " is " + std::to_string(v) + ", outside [" + std::to_string(lo) + ", " +
       std::to_string(hi) + "]");
}

void FieldReader::too_many(const char* what, std::uint64_t v, std::uint64_t max) const {
  fail(std::string(what) + " is " + std::to_string(v) + ", more than the limit " +
       std::to_string(max));
}

std::size_t FieldReader::items(std::uint64_t max, std::size_t min_item_bytes, const char* what) {
  const std::uint64_t n = count<std::uint64_t>(max, what);
  if (min_item_bytes && n > remaining() / min_item_bytes)
    fail(std::string(what) + " is " + std::to_string(n) + ", more than the " +
         std::to_string(remaining()) + " bytes left can hold");
  return std::size_t(n);
}

std::string FieldReader::str(std::size_t max, const char* what) {
  const std::uint64_t n = u64();
  if (n > max)
    fail(std::string(what) + " is " + std::to_string(n) + " bytes long, more than the limit " +
         std::to_string(max));
  need(n);
  std::string s(bytes_.substr(pos_, n));
  pos_ += n;
  return s;
}

void FieldReader::doubles(double* out, std::uint64_t n) {
  if (n > remaining() / sizeof(double)) fail("values run past the end of the data");
  if (n) std::memcpy(out, bytes_.data() + pos_, n * sizeof(double));
  pos_ += std::size_t(n) * sizeof(double);
}

// ---------------------------------------------------------------------------------------------

ContainerWriter::ContainerWriter(std::string_view magic, CheckpointId checkpoint) {
  if (magic.size() != 8) throw Error("container magic must be 8 characters");
  w_.out.append(magic);
  w_.u32(kContainerVersion);
  w_.u32(0);
  w_.u64(0);  // total length, patched by finish()
  w_.u64(checkpoint.generation);
  w_.u64(checkpoint.lineage);
}

FieldWriter& ContainerWriter::record(std::string_view tag, std::uint16_t version, bool optional) {
  if (tag.size() != 4 || !printable_tag(tag)) throw Error("record tag must be 4 ASCII characters");
  end_record();
  w_.out.append(tag);
  w_.u16(version);
  w_.u16(optional ? 1 : 0);
  record_start_ = w_.out.size();
  w_.u64(0);  // length, patched by end_record()
  in_record_ = true;
  return w_;
}

void ContainerWriter::end_record() {
  if (!in_record_) return;
  const std::uint64_t n = w_.out.size() - record_start_ - 8;
  std::memcpy(w_.out.data() + record_start_, &n, 8);
  in_record_ = false;
}

std::string ContainerWriter::finish() {
  end_record();
  const std::uint64_t total = w_.out.size() + 4;
  std::memcpy(w_.out.data() + 16, &total, 8);
  w_.u32(crc32(w_.out));
  return std::move(w_.out);
}

// ---------------------------------------------------------------------------------------------

void Container::fail(const std::string& message) const { throw Error(name_ + ": " + message); }

std::optional<CheckpointId> Container::peek(std::string_view b, std::string_view magic) {
  if (b.size() < kContainerHeader || b.substr(0, 8) != magic ||
      load<std::uint32_t>(b, 8) != kContainerVersion)
    return std::nullopt;
  return CheckpointId{load<std::uint64_t>(b, 24), load<std::uint64_t>(b, 32)};
}

Container Container::parse(std::string_view b, std::string_view magic, std::string what,
                           std::string name, const std::vector<std::string_view>& known_tags,
                           std::string_view legacy_tag) {
  Container c;
  c.bytes_ = b;
  c.what_ = std::move(what);
  c.name_ = std::move(name);
  const std::string& w = c.what_;
  if (b.size() < 8 || b.substr(0, 8) != magic)
    c.fail("not a mimic " + w + " (it does not start with " + std::string(magic) + ")");
  if (b.size() < kContainerHeaderV1 + 4)
    c.fail("truncated " + w + " (" + std::to_string(b.size()) + " bytes, shorter than a header)");
  c.version_ = load<std::uint32_t>(b, 8);
  const bool legacy = c.version_ == 1 && !legacy_tag.empty();
  if (!legacy && c.version_ != kContainerVersion)
    c.fail(w + " format version " + std::to_string(c.version_) +
           " is not supported (this mimic reads version " + (legacy_tag.empty() ? "" : "1 and ") +
           std::to_string(kContainerVersion) + "; a newer mimic wrote it?)");
  const std::size_t header = legacy ? kContainerHeaderV1 : kContainerHeader;
  if (b.size() < header + 4)
    c.fail("truncated " + w + " (" + std::to_string(b.size()) + " bytes, shorter than a header)");
  const auto total = load<std::uint64_t>(b, 16);
  if (total != b.size())
    c.fail(total > b.size() ? "truncated " + w + " (" + std::to_string(b.size()) + " of " +
                                  std::to_string(total) + " bytes)"
                            : w + " has " + std::to_string(b.size() - total) +
                                  " unexpected bytes after its end");
  const auto stored = load<std::uint32_t>(b, b.size() - 4);
  const std::uint32_t actual = crc32(b.substr(0, b.size() - 4));
  if (stored != actual) {
    char buf[96];
    std::snprintf(buf, sizeof buf, "integrity check failed (CRC-32 %08x, file says %08x): damaged",
                  actual, stored);
    c.fail(buf);
  }
  const std::size_t end = b.size() - 4;
  if (legacy) {
    c.records_.push_back({std::string(legacy_tag), 1, false, header, end});
    return c;
  }
  if (load<std::uint32_t>(b, 12) != 0) c.fail("damaged " + w + ": reserved header field is not 0");
  c.checkpoint_ = {load<std::uint64_t>(b, 24), load<std::uint64_t>(b, 32)};
  std::size_t pos = header;
  while (pos < end) {
    if (end - pos < kRecordHeader)
      c.fail("damaged " + w + ": record header runs past the end of the data (at byte " +
             std::to_string(pos) + ")");
    Record r;
    r.tag = std::string(b.substr(pos, 4));
    r.version = load<std::uint16_t>(b, pos + 4);
    const auto flags = load<std::uint16_t>(b, pos + 6);
    const auto len = load<std::uint64_t>(b, pos + 8);
    const std::string at = " (at byte " + std::to_string(pos) + ")";
    if (flags > 1)
      c.fail("damaged " + w + ": record " + shown_tag(r.tag) + " has unknown flags" + at);
    r.optional = flags & 1;
    if (len > end - pos - kRecordHeader)
      c.fail("damaged " + w + ": record " + shown_tag(r.tag) + " runs past the end of the data" +
             at);
    r.begin = pos + kRecordHeader;
    r.end = r.begin + std::size_t(len);
    pos = r.end;
    if (c.find(r.tag))
      c.fail("damaged " + w + ": record " + shown_tag(r.tag) + " appears twice" + at);
    bool known = false;
    for (std::string_view k : known_tags) known = known || k == r.tag;
    if (!known) {
      if (r.optional) continue;
      c.fail(w + " has a record " + shown_tag(r.tag) +
             " this mimic does not know (written by a newer mimic?)" + at);
    }
    c.records_.push_back(std::move(r));
  }
  return c;
}

const Container::Record* Container::find(std::string_view tag) const {
  for (const Record& r : records_)
    if (r.tag == tag) return &r;
  return nullptr;
}

FieldReader Container::reader(const Record& r) const {
  return FieldReader(bytes_, r.begin, r.end, name_, what_, "record '" + r.tag + "', ");
}

std::optional<FieldReader> Container::reader(std::string_view tag) const {
  if (const Record* r = find(tag)) return reader(*r);
  return std::nullopt;
}

FieldReader Container::require(std::string_view tag) const {
  const Record* r = find(tag);
  if (!r) fail("damaged " + what_ + ": the record '" + std::string(tag) + "' is missing");
  return reader(*r);
}

}  // namespace mimic
