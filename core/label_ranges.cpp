#include "core/label_ranges.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <sstream>

#include "base/error.hpp"

namespace mimic {

namespace {

std::string shortest(double v) {
  char buf[64];
  auto [end, ec] = std::to_chars(buf, buf + sizeof buf, v);
  return ec == std::errc() ? std::string(buf, end) : std::string("nan");
}

double frame_interval(std::span<const Frame> frames, double fps) {
  if (fps > 0) return 1.0 / fps;
  std::vector<double> d;
  for (std::size_t i = 1; i < frames.size(); ++i)
    if (frames[i].time > frames[i - 1].time) d.push_back(frames[i].time - frames[i - 1].time);
  if (d.empty()) return 1e-3;
  std::nth_element(d.begin(), d.begin() + std::ptrdiff_t(d.size() / 2), d.end());
  return d[d.size() / 2];
}

}  // namespace

std::vector<LabelRange> label_ranges_from_frames(std::span<const Frame> frames, double fps) {
  std::vector<LabelRange> out;
  if (frames.empty()) return out;
  const double half = frame_interval(frames, fps) / 2;
  // Boundary between frame i-1 and frame i.
  const auto between = [&](std::size_t i) {
    return i == 0 ? std::max(0.0, frames[0].time - half)
                  : (frames[i - 1].time + frames[i].time) / 2;
  };
  std::size_t i = 0;
  while (i < frames.size()) {
    if (frames[i].label.empty()) {
      ++i;
      continue;
    }
    std::size_t j = i;
    while (j + 1 < frames.size() && frames[j + 1].label == frames[i].label) ++j;
    LabelRange r;
    r.start = between(i);
    r.end = j + 1 < frames.size() ? between(j + 1) : frames[j].time + half;
    if (!(r.end > r.start)) r.end = r.start + 1e-3;  // frames at one time
    r.label = frames[i].label;
    out.push_back(std::move(r));
    i = j + 1;
  }
  return out;
}

std::string label_ranges_text(std::span<const LabelRange> ranges, const std::string& comment) {
  std::ostringstream s;
  if (!comment.empty()) {
    std::istringstream in(comment);
    for (std::string line; std::getline(in, line);) s << "# " << line << "\n";
  }
  s << "start,end,label\n";
  double prev_end = 0;
  for (std::size_t i = 0; i < ranges.size(); ++i) {
    const LabelRange& r = ranges[i];
    const std::string where = "range " + std::to_string(i + 1) + ": ";
    if (!std::isfinite(r.start) || !std::isfinite(r.end) || r.start < 0)
      throw Error(where + "times must be finite and >= 0");
    if (!(r.end > r.start)) throw Error(where + "end is not after start");
    if (i > 0 && r.start < prev_end) throw Error(where + "overlaps the range before it");
    if (r.label.empty() || r.label.find_first_of(",\n\r") != std::string::npos ||
        r.label != std::string(r.label.c_str()))
      throw Error(where + "label '" + r.label + "' cannot be written (empty, or with ',')");
    s << shortest(r.start) << ',' << shortest(r.end) << ',' << r.label << "\n";
    prev_end = r.end;
  }
  return s.str();
}

}  // namespace mimic
