// The marker CSV reader (core/marker_csv.hpp): a whole file, and the same bytes fed line by line
// to the streaming parser markerparse uses. Both must agree: the same frames or the same error.
#include <vector>

#include "core/marker_csv.hpp"
#include "fuzz.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace mimic;
  const std::string_view text = fuzz::bytes(data, size);
  MarkerFile whole;
  std::string whole_error;
  try {
    whole = parse_marker_csv(text, "f.csv");
  } catch (const Error& e) {
    whole_error = e.what();
  }
  MarkerCsvParser p("f.csv");
  std::size_t frames = 0;
  std::string stream_error;
  try {
    std::size_t start = 0;
    bool ended = true;
    while (start < text.size()) {
      std::size_t nl = text.find('\n', start);
      if (nl == std::string_view::npos) {
        ended = false;
        nl = text.size();
      }
      if (!ended) {
        // markerparse reports an unterminated last line as a truncation, like the whole reader.
        std::string_view last = text.substr(start);
        std::size_t len = last.size();
        if (len && last.back() == '\r') --len;
        throw ParseError("f.csv", p.line_number() + 1, len + 1,
                         "the last line ends without a newline (truncated file?)");
      }
      if (auto f = p.line(text.substr(start, nl - start))) {
        if (whole_error.empty() &&
            (frames >= whole.frames.size() || !(whole.frames[frames].time == f->time) ||
             whole.frames[frames].label != f->label))
          fuzz::violated("the streaming parser and the whole-file reader disagree on a frame");
        ++frames;
      }
      start = nl + 1;
    }
    p.finish(ended);
  } catch (const Error& e) {
    stream_error = e.what();
  }
  if (stream_error != whole_error)
    fuzz::violated("the streaming parser and the whole-file reader disagree:",
                   "'" + stream_error + "' vs '" + whole_error + "'");
  if (whole_error.empty()) {
    if (frames != whole.frames.size()) fuzz::violated("frame counts differ");
    // What was read is written back and reads back the same.
    std::string again;
    if (!fuzz::accepts([&] { again = marker_csv(whole); }))
      fuzz::violated("a file that was read cannot be written");
    const MarkerFile back = parse_marker_csv(again, "again.csv");
    if (back.frames.size() != whole.frames.size() || !(back.header.layout == whole.header.layout))
      fuzz::violated("a written file reads back differently");
  }
  return 0;
}
