// Marker stream files (CSV, documented in docs/formats.md): reader, incremental parser and writer.
// The same parser serves whole files (read_marker_file) and streams (markerparse feeds it lines).
//
//   # mimic markers v1
//   # dims: 2
//   # markers: head,neck,rhand
//   # bones: head-neck,neck-rhand
//   # fps: 15
//   # frames: 2
//   # subject: 3                      (any other "key: value" is kept as metadata)
//   time,label,head.x,head.y,head.conf,neck.x,neck.y,neck.conf,rhand.x,rhand.y,rhand.conf
//   0,wave,120,80,1,158,82,0.5,,,
//   0.0666666666666667,wave,121,80,1,158,83,1,140,75,0.25
//
// Limits (anything outside is refused with file:line:column): coordinates finite with
// |value| <= kMarkerCsvMaxCoordinate, confidence in [0, 1], time finite in [0, kMarkerCsvMaxTime]
// and non-decreasing, fps in (0, kMarkerCsvMaxFps], at most kMarkerCsvMaxMarkers markers, lines at
// most kMarkerCsvMaxLine bytes, labels at most kMaxLabelBytes (base/text.hpp), metadata values
// at most kMarkerCsvMaxMetaValue.
#pragma once

#include <cstddef>
#include <functional>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "base/read_file.hpp"
#include "core/markers.hpp"

namespace mimic {

inline constexpr double kMarkerCsvMaxCoordinate = 1e7;
inline constexpr double kMarkerCsvMaxTime = 1e9;  // seconds (about 31 years)
inline constexpr double kMarkerCsvMaxFps = 1e6;
inline constexpr std::size_t kMarkerCsvMaxMarkers = 1000;
inline constexpr std::size_t kMarkerCsvMaxFrames = 1000000000;
inline constexpr std::size_t kMarkerCsvMaxLine = 1 << 20;
inline constexpr std::size_t kMarkerCsvMaxMetaValue = 4096;  // bytes of a "# key: value" value
inline constexpr const char* kMarkerCsvMagic = "# mimic markers v1";

// What the commented header of a marker file says.
struct MarkerFileHeader {
  Layout layout;
  double fps = 0.0;        // frames per second; 0 when the file does not say
  std::size_t frames = 0;  // data rows the file declares ("# frames: N"); 0 when it does not say
  // Every other "# key: value" line, in file order (keys [A-Za-z0-9_.-]+, values printable text).
  std::vector<std::pair<std::string, std::string>> meta;

  // The value of a metadata key, if present.
  std::optional<std::string> get(std::string_view key) const;
  bool operator==(const MarkerFileHeader&) const = default;
};

struct MarkerFile {
  MarkerFileHeader header;
  std::vector<Frame> frames;
};

// Labels are empty or made of [A-Za-z0-9_.:+-] (no commas, quotes or spaces: CSV fields are not
// quoted).
bool valid_marker_label(std::string_view label);

// `text` as it is shown in an error message: at most `max` bytes (then "..."), every byte outside
// printable ASCII as \xNN, so a message stays one readable line whatever the input.
std::string printable_excerpt(std::string_view text, std::size_t max = 40);

// Incremental parser: feed it one line at a time (without the newline; a trailing CR is dropped).
// Every error is a mimic::ParseError naming source:line:column and what was expected.
class MarkerCsvParser {
 public:
  explicit MarkerCsvParser(std::string source_name);
  // Returns the frame when the line was a data row; nullopt for header, comment and blank lines.
  std::optional<Frame> line(std::string_view text);
  bool header_complete() const;
  const MarkerFileHeader& header() const;  // valid once header_complete()
  std::size_t line_number() const;         // lines fed so far
  std::size_t frames() const;              // data rows accepted so far
  // End of input. `ended_with_newline` is false when the last line had no newline (a truncated
  // file). Throws on an empty file, a missing header, a file with no rows, a truncated last
  // line, or a row count that contradicts the header's "frames".
  void finish(bool ended_with_newline);

 private:
  enum class State { kMagic, kHeader, kRows };
  [[noreturn]] void fail(std::size_t column, const std::string& message) const;
  void header_line(std::string_view text);
  void columns_line(std::string_view text);
  Frame row(std::string_view text);

  std::string source_;
  std::size_t line_no_ = 0;
  std::size_t frames_ = 0;
  bool header_done_ = false;
  MarkerFileHeader header_;
  State state_ = State::kMagic;
  std::size_t last_length_ = 0;  // bytes of the last line fed (for the truncation column)
  std::size_t frames_line_ = 0;  // line of "# frames: N", 0 when absent
  std::size_t columns_line_ = 0;
  bool have_dims_ = false, have_markers_ = false, have_bones_ = false, have_fps_ = false;
  int dims_ = 0;
  std::string markers_text_, bones_text_;
  std::size_t markers_line_ = 0, markers_column_ = 0;
  std::size_t bones_line_ = 0, bones_column_ = 0;
  double last_time_ = 0.0;
  std::vector<std::string_view> fields_;  // scratch, reused per row
};

// Marker files are streamed line by line (scan_marker_file keeps nothing but the current line):
// up to 16 GiB.
inline constexpr FileKind kMarkerFileKind{"a marker file", std::uint64_t(16) << 30};

// Reads a file line by line in constant memory, handing each frame to `on_frame`; returns the
// header. Throws mimic::ParseError (or mimic::Error when the file cannot be opened or is not a
// regular file) at the first problem.
MarkerFileHeader scan_marker_file(const std::string& path,
                                  const std::function<void(Frame&&)>& on_frame);
// Reads a whole file; throws as scan_marker_file.
MarkerFile read_marker_file(const std::string& path);
// Parses the contents of a whole file, named `source_name` in errors.
MarkerFile parse_marker_csv(std::string_view text, const std::string& source_name);

// Text that round-trips: every double is written with the shortest representation that reads back
// identical (std::to_chars), a missing marker as empty fields. Both end with a newline and throw
// mimic::Error for anything the reader would refuse (a value out of the limits, a bad label, a
// frame whose marker count differs from the layout's).
std::string marker_csv_header(const MarkerFileHeader& header);
std::string marker_csv_row(const Layout& layout, const Frame& frame);
// The whole file; header.frames is replaced by the number of frames. Also checks that times do
// not decrease.
std::string marker_csv(const MarkerFile& file);
// Writes atomically (temp file in the same folder, fsync, rename).
void write_marker_file(const std::string& path, const MarkerFile& file);

}  // namespace mimic
