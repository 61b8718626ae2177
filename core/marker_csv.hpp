// Marker stream files (CSV, documented in docs/formats.md): reader, incremental parser and writer.
// The same parser serves whole files (read_marker_file) and streams (markerparse feeds it lines).
#pragma once

#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/markers.hpp"

namespace mimic {

// What the commented header of a marker file says.
struct MarkerFileHeader {
  Layout layout;
  double fps = 0.0;  // frames per second; 0 when the file does not say
};

struct MarkerFile {
  MarkerFileHeader header;
  std::vector<Frame> frames;
};

// Incremental parser: feed it one line at a time (without the newline). Every error is a
// mimic::ParseError naming source:line:column and what was expected.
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
  // file). Throws on an empty file, a missing header, a file with no rows, or a truncated last
  // line.
  void finish(bool ended_with_newline);

 private:
  struct Impl;
  std::string source_;
  std::size_t line_no_ = 0;
  std::size_t frames_ = 0;
  bool header_done_ = false;
  MarkerFileHeader header_;
  // ... implementation state (columns seen, last time, ...)
};

// Reads a whole file; throws mimic::ParseError (or mimic::Error when it cannot be opened).
MarkerFile read_marker_file(const std::string& path);

// Text that round-trips: every double is written with the shortest representation that reads back
// identical (std::to_chars), a missing marker as empty fields.
std::string marker_csv_header(const MarkerFileHeader& header);
std::string marker_csv_row(const Layout& layout, const Frame& frame);
// Writes atomically (temp file in the same folder, fsync, rename).
void write_marker_file(const std::string& path, const MarkerFile& file);

}  // namespace mimic
