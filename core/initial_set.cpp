#include "core/initial_set.hpp"

#include <algorithm>
#include <filesystem>
#include <system_error>

#include "base/error.hpp"

namespace mimic {

namespace fs = std::filesystem;

std::vector<MarkerFile> read_initial_recordings(const std::string& path) {
  std::error_code ec;
  const fs::file_status st = fs::status(path, ec);
  if (ec || !fs::exists(st)) throw Error(path + ": no such file or folder");
  std::vector<std::string> files;
  if (fs::is_directory(st)) {
    for (const auto& e : fs::directory_iterator(path, ec))
      if (e.path().extension() == ".csv") files.push_back(e.path().string());
    if (ec) throw Error(path + ": " + ec.message());
    std::sort(files.begin(), files.end());
    if (files.empty()) throw Error(path + ": the folder has no .csv marker file");
  } else {
    files.push_back(path);
  }
  std::vector<MarkerFile> out;
  for (const std::string& f : files) {
    out.push_back(read_marker_file(f));
    const Layout& a = out.front().header.layout;
    const Layout& b = out.back().header.layout;
    if (a.names_string() != b.names_string() || a.dims() != b.dims())
      throw Error(f + ": markers " + b.names_string() + " (" + std::to_string(b.dims()) +
                  " D), but " + files.front() + " has " + a.names_string() + " (" +
                  std::to_string(a.dims()) + " D)");
  }
  return out;
}

InitialSet initial_set(const std::vector<MarkerFile>& recordings, const Layout& layout,
                       const PrepareConfig& prepare, const std::vector<LabelRange>& ranges) {
  SegmentConfig config;
  config.mode = SegmentMode::labels;
  config.ranges = ranges;
  config.prepare = prepare;
  InitialSet set;
  for (const MarkerFile& r : recordings) {
    const Layout& l = r.header.layout;
    if (l.names_string() != layout.names_string() || l.dims() != layout.dims())
      throw Error("the initial set has markers " + l.names_string() + " (" +
                  std::to_string(l.dims()) + " D), the stream " + layout.names_string() + " (" +
                  std::to_string(layout.dims()) + " D)");
    Segmenter seg(layout, config);
    auto take = [&](std::vector<SegmentResult>&& results) {
      for (SegmentResult& s : results) {
        ++set.segments;
        if (s.ok())
          set.sequences.push_back(std::move(*s.sequence));
        else
          ++set.dropped;
      }
    };
    for (const Frame& f : r.frames) take(seg.push(f));
    take(seg.flush());
  }
  if (set.sequences.empty())
    throw Error("the off-line start needs labelled behaviours, and the initial set has none (" +
                std::to_string(set.segments) + " labelled runs, " + std::to_string(set.dropped) +
                " refused)");
  return set;
}

}  // namespace mimic
