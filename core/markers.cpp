#include "core/markers.hpp"

#include <algorithm>
#include <cmath>

#include "base/error.hpp"
#include "core/marker_csv.hpp"

namespace mimic {

bool Layout::valid_name(std::string_view name) {
  if (name.empty()) return false;
  return std::all_of(name.begin(), name.end(), [](char c) {
    return (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_' ||
           c == '.';
  });
}

Layout::Layout(std::vector<std::string> names, int dims, std::vector<Bone> bones)
    : names_(std::move(names)), dims_(dims), bones_(std::move(bones)) {
  if (dims_ != 2 && dims_ != 3)
    throw Error("layout: dims must be 2 or 3, not " + std::to_string(dims_));
  if (names_.empty()) throw Error("layout: no markers");
  for (std::size_t i = 0; i < names_.size(); ++i) {
    if (!valid_name(names_[i]))
      throw Error("layout: marker name '" + printable_excerpt(names_[i]) +
                  "' is not made of [A-Za-z0-9_.]");
    for (std::size_t j = 0; j < i; ++j)
      if (names_[j] == names_[i])
        throw Error("layout: marker name '" + names_[i] + "' appears twice");
  }
  for (const Bone& b : bones_) {
    if (b.a >= names_.size() || b.b >= names_.size())
      throw Error("layout: bone " + std::to_string(b.a) + "-" + std::to_string(b.b) +
                  " names a marker out of range");
    if (b.a == b.b) throw Error("layout: bone joins marker '" + names_[b.a] + "' to itself");
  }
}

std::optional<std::size_t> Layout::index_of(std::string_view name) const {
  for (std::size_t i = 0; i < names_.size(); ++i)
    if (names_[i] == name) return i;
  return std::nullopt;
}

std::string Layout::names_string() const {
  std::string s;
  for (std::size_t i = 0; i < names_.size(); ++i) {
    if (i) s += ',';
    s += names_[i];
  }
  return s;
}

std::string Layout::bones_string() const {
  std::string s;
  for (std::size_t i = 0; i < bones_.size(); ++i) {
    if (i) s += ',';
    s += names_[bones_[i].a] + "-" + names_[bones_[i].b];
  }
  return s;
}

namespace {
std::vector<std::string> split(std::string_view s, char sep) {
  std::vector<std::string> out;
  if (s.empty()) return out;
  std::size_t start = 0;
  for (;;) {
    std::size_t pos = s.find(sep, start);
    out.emplace_back(s.substr(start, pos == std::string_view::npos ? s.npos : pos - start));
    if (pos == std::string_view::npos) break;
    start = pos + 1;
  }
  return out;
}
}  // namespace

Layout Layout::from_strings(std::string_view names, int dims, std::string_view bones) {
  std::vector<std::string> n = split(names, ',');
  Layout tmp(n, dims);  // validates names and dims
  std::vector<Bone> b;
  for (const std::string& tok : split(bones, ',')) {
    std::size_t dash = tok.find('-');
    if (dash == std::string::npos)
      throw Error("layout: bone '" + printable_excerpt(tok) + "' is not of the form name-name");
    auto a = tmp.index_of(std::string_view(tok).substr(0, dash));
    auto c = tmp.index_of(std::string_view(tok).substr(dash + 1));
    if (!a || !c)
      throw Error("layout: bone '" + printable_excerpt(tok) + "' names a marker not in the layout");
    b.push_back({*a, *c});
  }
  return Layout(std::move(n), dims, std::move(b));
}

std::size_t Frame::missing() const {
  return std::size_t(
      std::count_if(markers.begin(), markers.end(), [](const Marker& m) { return !m.visible; }));
}

Sequence Sequence::from_frames(const Layout& layout, std::span<const Frame> frames,
                               std::string label) {
  Sequence s;
  s.label = std::move(label);
  const auto dims = std::size_t(layout.dims());
  s.X.resize(Eigen::Index(layout.rows()), Eigen::Index(frames.size()));
  for (std::size_t j = 0; j < frames.size(); ++j) {
    const Frame& f = frames[j];
    if (f.markers.size() != layout.size())
      throw Error("sequence: frame " + std::to_string(j) + " has " +
                  std::to_string(f.markers.size()) + " markers, the layout " +
                  std::to_string(layout.size()));
    for (std::size_t k = 0; k < layout.size(); ++k) {
      const Marker& m = f.markers[k];
      for (std::size_t d = 0; d < dims; ++d) {
        if (!m.visible || !std::isfinite(m.p[d]))
          throw Error("sequence: marker '" + layout.names()[k] + "' missing in frame " +
                      std::to_string(j));
        s.X(Eigen::Index(k * dims + d), Eigen::Index(j)) = m.p[d];
      }
    }
  }
  if (!frames.empty()) {
    s.t_begin = frames.front().time;
    s.t_end = frames.back().time;
  }
  return s;
}

Frame Sequence::frame(const Layout& layout, std::size_t j, double time) const {
  Frame f(layout.size());
  f.time = time;
  f.label = label;
  const auto dims = std::size_t(layout.dims());
  for (std::size_t k = 0; k < layout.size(); ++k) {
    Marker& m = f.markers[k];
    m.visible = true;
    m.confidence = 1.0;
    for (std::size_t d = 0; d < dims; ++d) m.p[d] = X(Eigen::Index(k * dims + d), Eigen::Index(j));
  }
  return f;
}

}  // namespace mimic
