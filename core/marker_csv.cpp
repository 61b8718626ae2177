#include "core/marker_csv.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <system_error>

#include "base/atomic_file.hpp"
#include "base/error.hpp"
#include "base/numbers.hpp"
#include "base/text.hpp"

namespace mimic {

namespace {

constexpr const char* kTruncated = "the last line ends without a newline (truncated file?)";

bool key_char(char c) {
  return (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_' ||
         c == '.' || c == '-';
}

bool is_control(unsigned char c) { return (c < 0x20 && c != '\t') || c == 0x7f; }

std::string shown(std::string_view s) { return printable_excerpt(s); }

// A number in a message: whole numbers in plain digits (1e7 as 10000000), others shortest.
std::string fmt(double v) {
  if (std::isfinite(v) && v == std::trunc(v) && std::fabs(v) < 1e15) return fixed_text(v, 0);
  return shortest_text(v);
}

std::string exact(double v) {
  char buf[32];
  auto r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}

void append(std::string& out, double v) {
  char buf[32];
  auto r = std::to_chars(buf, buf + sizeof buf, v);
  out.append(buf, r.ptr);
}

enum class Num { kOk, kEmpty, kNaN, kBad, kInf, kRange };

Num parse_number(std::string_view s, double& v) {
  if (s.empty()) return Num::kEmpty;
  const char* end = s.data() + s.size();
  auto r = std::from_chars(s.data(), end, v, std::chars_format::general);
  if (r.ec == std::errc::result_out_of_range && r.ptr == end) return Num::kRange;
  if (r.ec != std::errc() || r.ptr != end) return Num::kBad;
  if (std::isnan(v)) return Num::kNaN;
  if (std::isinf(v)) return Num::kInf;
  return Num::kOk;
}

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t')) s.remove_suffix(1);
  return s;
}

// Splits on ',' into `out`; each field's 1-based column is its offset + 1 in `line`.
void split_fields(std::string_view line, std::vector<std::string_view>& out) {
  out.clear();
  std::size_t start = 0;
  for (;;) {
    std::size_t pos = line.find(',', start);
    if (pos == std::string_view::npos) {
      out.push_back(line.substr(start));
      return;
    }
    out.push_back(line.substr(start, pos - start));
    start = pos + 1;
  }
}

std::size_t column_of(std::string_view line, std::string_view field) {
  return std::size_t(field.data() - line.data()) + 1;
}

const char* coordinate_suffix(std::size_t d) {
  static const char* const s[] = {"x", "y", "z"};
  return s[d];
}

bool reserved_key(std::string_view k) {
  return k == "dims" || k == "markers" || k == "bones" || k == "fps" || k == "frames";
}

}  // namespace

std::string printable_excerpt(std::string_view s, std::size_t max) {
  std::string out;
  const std::size_t n = std::min(s.size(), max);
  for (std::size_t i = 0; i < n; ++i) {
    auto c = static_cast<unsigned char>(s[i]);
    if (c < 0x20 || c >= 0x7f) {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\x%02x", unsigned(c));
      out += buf;
    } else {
      out += char(c);
    }
  }
  if (s.size() > n) out += "...";
  return out;
}

bool valid_marker_label(std::string_view label) {
  return std::all_of(label.begin(), label.end(), [](char c) {
    return (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_' ||
           c == '.' || c == ':' || c == '+' || c == '-';
  });
}

std::optional<std::string> MarkerFileHeader::get(std::string_view key) const {
  for (const auto& [k, v] : meta)
    if (k == key) return v;
  return std::nullopt;
}

// ---------------------------------------------------------------------------------------------
// Parser

MarkerCsvParser::MarkerCsvParser(std::string source_name) : source_(std::move(source_name)) {}

bool MarkerCsvParser::header_complete() const { return header_done_; }
const MarkerFileHeader& MarkerCsvParser::header() const { return header_; }
std::size_t MarkerCsvParser::line_number() const { return line_no_; }
std::size_t MarkerCsvParser::frames() const { return frames_; }

void MarkerCsvParser::fail(std::size_t column, const std::string& message) const {
  throw ParseError(source_, line_no_, column, message);
}

std::optional<Frame> MarkerCsvParser::line(std::string_view text) {
  ++line_no_;
  if (!text.empty() && text.back() == '\r') text.remove_suffix(1);
  last_length_ = text.size();
  if (state_ == State::kMagic) {
    const std::string_view magic = kMarkerCsvMagic;
    if (text.substr(0, 3) == "\xef\xbb\xbf") text.remove_prefix(3);  // a UTF-8 byte order mark
    if (text != magic) {
      std::size_t i = 0;
      while (i < text.size() && i < magic.size() && text[i] == magic[i]) ++i;
      fail(i + 1, std::string("expected the first line to be '") + kMarkerCsvMagic +
                      "' (is this a mimic marker file?), found '" + shown(text) + "'");
    }
    state_ = State::kHeader;
    return std::nullopt;
  }
  if (text.size() > kMarkerCsvMaxLine)
    fail(kMarkerCsvMaxLine + 1,
         "line longer than " + std::to_string(kMarkerCsvMaxLine) + " bytes (binary data?)");
  for (std::size_t i = 0; i < text.size(); ++i) {
    auto c = static_cast<unsigned char>(text[i]);
    if (is_control(c)) {
      char buf[8];
      std::snprintf(buf, sizeof buf, "0x%02x", unsigned(c));
      fail(i + 1, std::string("unexpected control byte ") + buf + " (binary data?)");
    }
  }
  if (trim(text).empty()) return std::nullopt;
  if (state_ == State::kHeader) {
    if (text.front() == '#') {
      header_line(text);
      return std::nullopt;
    }
    columns_line(text);
    return std::nullopt;
  }
  if (text.front() == '#') return std::nullopt;  // comment between rows
  return row(text);
}

void MarkerCsvParser::header_line(std::string_view text) {
  std::size_t i = 1;
  while (i < text.size() && (text[i] == ' ' || text[i] == '\t')) ++i;
  const std::size_t key_begin = i;
  while (i < text.size() && key_char(text[i])) ++i;
  if (i == key_begin || i >= text.size() || text[i] != ':') return;  // a free comment
  const std::string key(text.substr(key_begin, i - key_begin));
  const std::size_t key_col = key_begin + 1;
  ++i;
  while (i < text.size() && (text[i] == ' ' || text[i] == '\t')) ++i;
  const std::size_t value_col = i + 1;
  const std::string_view value = trim(text.substr(i));

  auto once = [&](bool& have) {
    if (have) fail(key_col, "header field '" + key + "' given twice");
    have = true;
  };
  if (key == "dims") {
    once(have_dims_);
    if (value == "2")
      dims_ = 2;
    else if (value == "3")
      dims_ = 3;
    else
      fail(value_col, "expected dims 2 or 3, found '" + shown(value) + "'");
  } else if (key == "markers") {
    once(have_markers_);
    markers_text_ = value;
    markers_line_ = line_no_;
    markers_column_ = value_col;
  } else if (key == "bones") {
    once(have_bones_);
    bones_text_ = value;
    bones_line_ = line_no_;
    bones_column_ = value_col;
  } else if (key == "fps") {
    once(have_fps_);
    double v = 0;
    if (parse_number(value, v) != Num::kOk || !(v > 0) || v > kMarkerCsvMaxFps)
      fail(value_col, "expected fps, a number in (0, " + fmt(kMarkerCsvMaxFps) + "], found '" +
                          shown(value) + "'");
    header_.fps = v;
  } else if (key == "frames") {
    if (frames_line_) fail(key_col, "header field 'frames' given twice");
    std::size_t n = 0;
    auto r = std::from_chars(value.data(), value.data() + value.size(), n);
    if (value.empty() || r.ec != std::errc() || r.ptr != value.data() + value.size() || n == 0 ||
        n > kMarkerCsvMaxFrames)
      fail(value_col, "expected frames, a whole number from 1 to " +
                          std::to_string(kMarkerCsvMaxFrames) + ", found '" + shown(value) + "'");
    header_.frames = n;
    frames_line_ = line_no_;
  } else {
    if (header_.get(key)) fail(key_col, "header field '" + key + "' given twice");
    if (value.size() > kMarkerCsvMaxMetaValue)
      fail(value_col, "header field '" + key + "' is longer than " +
                          std::to_string(kMarkerCsvMaxMetaValue) + " bytes");
    header_.meta.emplace_back(key, std::string(value));
  }
}

void MarkerCsvParser::columns_line(std::string_view text) {
  if (!have_dims_) fail(1, "expected '# dims: 2' or '# dims: 3' in the header before this line");
  if (!have_markers_) fail(1, "expected '# markers: name,name,...' in the header before this line");

  // Markers, with a column for every name so errors point at it.
  auto fail_at = [&](std::size_t line, std::size_t column, const std::string& m) {
    throw ParseError(source_, line, column, m);
  };
  std::vector<std::string> names;
  std::vector<std::string_view> toks;
  split_fields(markers_text_, toks);
  for (std::string_view t : toks) {
    t = trim(t);  // "a, b" is accepted too
    const std::size_t col = markers_column_ + std::size_t(t.data() - markers_text_.data());
    if (!Layout::valid_name(t))
      fail_at(markers_line_, col,
              "expected a marker name made of [A-Za-z0-9_.], found '" + shown(t) + "'");
    if (std::find(names.begin(), names.end(), t) != names.end())
      fail_at(markers_line_, col, "marker '" + std::string(t) + "' appears twice");
    if (names.size() == kMarkerCsvMaxMarkers)
      fail_at(markers_line_, col, "more than " + std::to_string(kMarkerCsvMaxMarkers) + " markers");
    names.emplace_back(t);
  }
  std::vector<Bone> bones;
  if (!bones_text_.empty()) {
    split_fields(bones_text_, toks);
    for (std::string_view t : toks) {
      t = trim(t);
      const std::size_t col = bones_column_ + std::size_t(t.data() - bones_text_.data());
      const std::size_t dash = t.find('-');
      std::optional<std::size_t> a, b;
      if (dash != std::string_view::npos) {
        auto find = [&](std::string_view n) -> std::optional<std::size_t> {
          auto it = std::find(names.begin(), names.end(), n);
          if (it == names.end()) return std::nullopt;
          return std::size_t(it - names.begin());
        };
        a = find(trim(t.substr(0, dash)));
        b = find(trim(t.substr(dash + 1)));
      }
      if (!a || !b)
        fail_at(bones_line_, col,
                "expected a bone 'name-name' joining two of the header's markers, found '" +
                    shown(t) + "'");
      if (*a == *b)
        fail_at(bones_line_, col, "bone '" + std::string(t) + "' joins a marker to itself");
      bones.push_back({*a, *b});
    }
  }
  try {
    header_.layout = Layout(std::move(names), dims_, std::move(bones));
  } catch (const ParseError&) {
    throw;
  } catch (const Error& e) {  // checked above already; kept so nothing but ParseError escapes
    fail_at(markers_line_, markers_column_, e.what());
  }

  // The column line must name exactly the layout's columns.
  const Layout& l = header_.layout;
  std::vector<std::string> expected{"time", "label"};
  for (const std::string& n : l.names()) {
    for (int d = 0; d < dims_; ++d) expected.push_back(n + "." + coordinate_suffix(std::size_t(d)));
    expected.push_back(n + ".conf");
  }
  split_fields(text, fields_);
  for (std::size_t i = 0; i < expected.size(); ++i) {
    const std::string why =
        i < 2 ? std::string(" (every marker file's column line starts 'time,label')")
              : " (from the header's dims and markers)";
    if (i >= fields_.size())
      fail(text.size() + 1, "expected column '" + expected[i] + "'" + why + ", the line ended");
    if (fields_[i] != expected[i])
      fail(column_of(text, fields_[i]),
           "expected column '" + expected[i] + "'" + why + ", found '" + shown(fields_[i]) + "'");
  }
  if (fields_.size() > expected.size())
    fail(column_of(text, fields_[expected.size()]),
         "unexpected column '" + shown(fields_[expected.size()]) + "': the header's " +
             std::to_string(l.size()) + " markers give " + std::to_string(expected.size()) +
             " columns");
  columns_line_ = line_no_;
  header_done_ = true;
  state_ = State::kRows;
}

Frame MarkerCsvParser::row(std::string_view text) {
  const Layout& l = header_.layout;
  const auto dims = std::size_t(l.dims());
  const std::size_t n = 2 + l.size() * (dims + 1);
  split_fields(text, fields_);
  if (fields_.size() != n) {
    const std::string m = "expected " + std::to_string(n) + " fields (time, label, then " +
                          std::to_string(dims) + " coordinates and a confidence for each of " +
                          std::to_string(l.size()) + " markers), found " +
                          std::to_string(fields_.size());
    fail(fields_.size() > n ? column_of(text, fields_[n]) : text.size() + 1, m);
  }
  if (header_.frames && frames_ == header_.frames)
    fail(1, "one row more than the header's 'frames: " + std::to_string(header_.frames) +
                "' (line " + std::to_string(frames_line_) + ")");
  if (frames_ == kMarkerCsvMaxFrames)
    fail(1, "more than " + std::to_string(kMarkerCsvMaxFrames) + " rows");

  Frame f(l.size());
  // Time.
  {
    std::string_view t = fields_[0];
    double v = 0;
    Num r = parse_number(t, v);
    const std::size_t col = column_of(text, t);
    if (r == Num::kEmpty) fail(col, "expected the time in seconds, found an empty field");
    if (r == Num::kBad || r == Num::kRange)
      fail(col, "expected the time in seconds, found '" + shown(t) + "'");
    if (r != Num::kOk) fail(col, "time '" + shown(t) + "' is not finite");
    if (v < 0 || v > kMarkerCsvMaxTime)
      fail(col, "time " + fmt(v) + " is outside [0, " + fmt(kMarkerCsvMaxTime) + "] seconds");
    if (frames_ > 0 && v < last_time_)
      fail(col, "time " + fmt(v) + " is before the previous row's " + fmt(last_time_) +
                    " (times must not decrease)");
    f.time = v;
  }
  // Label.
  if (!valid_marker_label(fields_[1]))
    fail(column_of(text, fields_[1]),
         "expected a label made of [A-Za-z0-9_.:+-], found '" + shown(fields_[1]) + "'");
  if (fields_[1].size() > kMaxLabelBytes)
    fail(column_of(text, fields_[1]), "a label has at most " + std::to_string(kMaxLabelBytes) +
                                          " bytes, this one has " +
                                          std::to_string(fields_[1].size()));
  f.label = std::string(fields_[1]);

  // Markers.
  std::size_t base = 2;
  for (std::size_t k = 0; k < l.size(); ++k, base += dims + 1) {
    const std::string& name = l.names()[k];
    double v[4] = {0, 0, 0, 0};
    bool has[4] = {false, false, false, false};
    for (std::size_t d = 0; d <= dims; ++d) {
      std::string_view s = fields_[base + d];
      const std::size_t col = column_of(text, s);
      // Built only for a message (this loop runs for every field of every row).
      auto what = [&] {
        return "'" + name + "." + (d < dims ? coordinate_suffix(d) : "conf") + "'";
      };
      switch (parse_number(s, v[d])) {
        case Num::kEmpty:
        case Num::kNaN:
          break;
        case Num::kBad:
          fail(col, "expected a number for " + what() + ", found '" + shown(s) + "'");
        case Num::kRange:
        case Num::kInf:
          if (d == dims)
            fail(col, "confidence '" + shown(s) + "' of marker '" + name + "' is outside [0, 1]");
          fail(col, what() + " value '" + shown(s) +
                        "' is beyond the limit |value| <= " + fmt(kMarkerCsvMaxCoordinate));
        case Num::kOk:
          if (d < dims && std::fabs(v[d]) > kMarkerCsvMaxCoordinate)
            fail(col, what() + " value " + fmt(v[d]) +
                          " is beyond the limit |value| <= " + fmt(kMarkerCsvMaxCoordinate));
          has[d] = true;
          break;
      }
    }
    const std::size_t conf_col = column_of(text, fields_[base + dims]);
    const auto coords = std::size_t(std::count(has, has + dims, true));
    if (coords == 0) {
      if (has[dims] && v[dims] != 0)
        fail(conf_col, "marker '" + name + "' has no coordinates but confidence " + fmt(v[dims]) +
                           " (a missing marker has empty fields)");
      continue;  // missing: Marker{} already
    }
    if (coords < dims) {
      const auto absent = std::size_t(std::find(has, has + dims, false) - has);
      const auto present = std::size_t(std::find(has, has + dims, true) - has);
      fail(column_of(text, fields_[base + absent]),
           "marker '" + name + "' has " + coordinate_suffix(present) + " but no " +
               coordinate_suffix(absent) + " (a marker is either complete or missing)");
    }
    if (!has[dims])
      fail(conf_col, "expected the confidence of marker '" + name +
                         "', a number in [0, 1], found '" + shown(fields_[base + dims]) + "'");
    if (!(v[dims] >= 0 && v[dims] <= 1))
      fail(conf_col, "confidence " + fmt(v[dims]) + " of marker '" + name + "' is outside [0, 1]");
    Marker& m = f.markers[k];
    for (std::size_t d = 0; d < dims; ++d) m.p[d] = v[d];
    m.confidence = v[dims];
    m.visible = true;
  }
  last_time_ = f.time;
  ++frames_;
  return f;
}

void MarkerCsvParser::finish(bool ended_with_newline) {
  if (line_no_ == 0)
    throw ParseError(source_, 1, 1,
                     std::string("empty file, expected the first line '") + kMarkerCsvMagic + "'");
  if (!ended_with_newline) fail(last_length_ + 1, kTruncated);
  if (!header_done_)
    throw ParseError(source_, line_no_ + 1, 1,
                     "the file ends in the header; expected the column line 'time,label,...'");
  if (frames_ == 0)
    throw ParseError(source_, line_no_ + 1, 1,
                     "the file ends before the first data row (a marker file holds at least one "
                     "frame)");
  if (header_.frames && frames_ != header_.frames)
    throw ParseError(
        source_, line_no_ + 1, 1,
        "the file ends after " + std::to_string(frames_) +
            " rows but the header declares 'frames: " + std::to_string(header_.frames) +
            "' (line " + std::to_string(frames_line_) + "; truncated file?)");
}

MarkerFile parse_marker_csv(std::string_view text, const std::string& source_name) {
  MarkerCsvParser p(source_name);
  MarkerFile out;
  std::size_t start = 0;
  while (start < text.size()) {
    std::size_t nl = text.find('\n', start);
    if (nl == std::string_view::npos) {
      // An unterminated last line: report the truncation rather than whatever is cut off in it.
      const std::string_view last = text.substr(start);
      std::size_t len = last.size();
      if (len && last.back() == '\r') --len;
      throw ParseError(source_name, p.line_number() + 1, len + 1, kTruncated);
    }
    if (auto f = p.line(text.substr(start, nl - start))) out.frames.push_back(std::move(*f));
    start = nl + 1;
  }
  p.finish(true);
  out.header = p.header();
  return out;
}

MarkerFileHeader scan_marker_file(const std::string& path,
                                  const std::function<void(Frame&&)>& on_frame) {
  LineReader in(path, kMarkerFileKind, kMarkerCsvMaxLine + 1);  // + 1: a CR before the LF
  MarkerCsvParser p(path);
  std::string_view line;
  while (in.next(line)) {
    if (!in.ended_with_newline()) {
      // An unterminated last line: report the truncation rather than whatever is cut off in it.
      std::size_t len = line.size();
      if (len && line.back() == '\r') --len;
      throw ParseError(path, in.line_number(), len + 1, kTruncated);
    }
    if (auto f = p.line(line)) on_frame(std::move(*f));
  }
  p.finish(true);
  return p.header();
}

MarkerFile read_marker_file(const std::string& path) {
  MarkerFile out;
  out.header = scan_marker_file(path, [&](Frame&& f) { out.frames.push_back(std::move(f)); });
  return out;
}

// ---------------------------------------------------------------------------------------------
// Writer

std::string marker_csv_header(const MarkerFileHeader& h) {
  const Layout& l = h.layout;
  if (l.empty()) throw Error("marker file: the header has no layout");
  if (l.size() > kMarkerCsvMaxMarkers)
    throw Error("marker file: more than " + std::to_string(kMarkerCsvMaxMarkers) + " markers");
  if (h.fps != 0 && !(h.fps > 0 && h.fps <= kMarkerCsvMaxFps))
    throw Error("marker file: fps " + fmt(h.fps) + " is outside (0, " + fmt(kMarkerCsvMaxFps) +
                "]");
  if (h.frames > kMarkerCsvMaxFrames)
    throw Error("marker file: more than " + std::to_string(kMarkerCsvMaxFrames) + " frames");
  std::string s = kMarkerCsvMagic;
  s += "\n# dims: " + std::to_string(l.dims());
  s += "\n# markers: " + l.names_string();
  s += "\n# bones: " + l.bones_string();
  if (h.fps != 0) s += "\n# fps: " + exact(h.fps);
  if (h.frames != 0) s += "\n# frames: " + std::to_string(h.frames);
  for (std::size_t i = 0; i < h.meta.size(); ++i) {
    const auto& [k, v] = h.meta[i];
    if (k.empty() || !std::all_of(k.begin(), k.end(), key_char))
      throw Error("marker file: metadata key '" + shown(k) + "' is not made of [A-Za-z0-9_.-]");
    if (reserved_key(k)) throw Error("marker file: metadata key '" + k + "' is reserved");
    for (std::size_t j = 0; j < i; ++j)
      if (h.meta[j].first == k) throw Error("marker file: metadata key '" + k + "' given twice");
    if (std::any_of(v.begin(), v.end(), [](char c) { return is_control((unsigned char)c); }) ||
        trim(v) != v || v.size() > kMarkerCsvMaxMetaValue)
      throw Error("marker file: metadata '" + k +
                  "' must be one line of at most 4096 bytes without leading or trailing blanks");
    s += "\n# " + k + ": " + v;
  }
  s += "\ntime,label";
  for (const std::string& n : l.names()) {
    for (int d = 0; d < l.dims(); ++d) {
      s += ',';
      s += n;
      s += '.';
      s += coordinate_suffix(std::size_t(d));
    }
    s += ',';
    s += n;
    s += ".conf";
  }
  s += '\n';
  return s;
}

std::string marker_csv_row(const Layout& l, const Frame& f) {
  if (f.markers.size() != l.size())
    throw Error("marker file: a frame has " + std::to_string(f.markers.size()) +
                " markers, the layout " + std::to_string(l.size()));
  if (!(f.time >= 0 && f.time <= kMarkerCsvMaxTime))
    throw Error("marker file: time " + fmt(f.time) + " is outside [0, " + fmt(kMarkerCsvMaxTime) +
                "] seconds");
  if (!valid_marker_label(f.label))
    throw Error("marker file: label '" + shown(f.label) +
                "' has a character outside [A-Za-z0-9_.:+-]");
  if (f.label.size() > kMaxLabelBytes)
    throw Error("marker file: a label has at most " + std::to_string(kMaxLabelBytes) + " bytes");
  const auto dims = std::size_t(l.dims());
  std::string s;
  s.reserve(16 + l.size() * (dims + 1) * 12);
  append(s, f.time);
  s += ',';
  s += f.label;
  for (std::size_t k = 0; k < l.size(); ++k) {
    const Marker& m = f.markers[k];
    if (!m.visible) {
      s.append(dims + 1, ',');
      continue;
    }
    for (std::size_t d = 0; d < dims; ++d) {
      if (!(std::fabs(m.p[d]) <= kMarkerCsvMaxCoordinate))
        throw Error("marker file: marker '" + l.names()[k] + "' at time " + fmt(f.time) +
                    " has coordinate " + fmt(m.p[d]) +
                    " (limit |value| <= " + fmt(kMarkerCsvMaxCoordinate) + ")");
      s += ',';
      append(s, m.p[d]);
    }
    if (!(m.confidence >= 0 && m.confidence <= 1))
      throw Error("marker file: marker '" + l.names()[k] + "' at time " + fmt(f.time) +
                  " has confidence " + fmt(m.confidence) + " outside [0, 1]");
    s += ',';
    append(s, m.confidence);
  }
  s += '\n';
  return s;
}

std::string marker_csv(const MarkerFile& file) {
  if (file.frames.empty()) throw Error("marker file: no frames (a marker file holds at least one)");
  MarkerFileHeader h = file.header;
  h.frames = file.frames.size();
  std::string s = marker_csv_header(h);
  for (std::size_t j = 0; j < file.frames.size(); ++j) {
    if (j && file.frames[j].time < file.frames[j - 1].time)
      throw Error("marker file: frame " + std::to_string(j) + " time " + fmt(file.frames[j].time) +
                  " is before the previous frame's " + fmt(file.frames[j - 1].time));
    s += marker_csv_row(h.layout, file.frames[j]);
  }
  return s;
}

void write_marker_file(const std::string& path, const MarkerFile& file) {
  write_file_atomically(path, marker_csv(file));
}

}  // namespace mimic
