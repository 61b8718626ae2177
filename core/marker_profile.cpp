#include "core/marker_profile.hpp"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <set>
#include <sstream>

#include "base/atomic_file.hpp"
#include "base/error.hpp"
#include "base/numbers.hpp"
#include "base/read_file.hpp"
#include "core/humanoid.hpp"
#include "core/marker_csv.hpp"  // printable_excerpt
#include "core/markers.hpp"
#include "core/yaml_file.hpp"

namespace mimic {

namespace {
constexpr FileKind kMarkerProfileFileKind{"a marker profile", 1u << 20};
}  // namespace

namespace {

double wrap360(double h) {
  h = std::fmod(h, 360.0);
  return h < 0 ? h + 360.0 : h;
}

[[noreturn]] void fail(const std::string& file, const YAML::Node& n, const std::string& msg) {
  const YAML::Mark m = n.Mark();
  const bool known = m.line >= 0;
  throw ParseError(file, known ? std::size_t(m.line + 1) : 0, known ? std::size_t(m.column + 1) : 0,
                   msg);
}

double number(const std::string& file, const YAML::Node& n, const std::string& what) {
  const std::optional<double> v = yaml_number(n);
  if (!v || !std::isfinite(*v))
    fail(file, n, what + ": expected a finite number, found " + yaml_found(n));
  return *v;
}

std::array<double, 2> pair(const std::string& file, const YAML::Node& n, const std::string& what,
                           double lo, double hi) {
  if (!n.IsSequence() || n.size() != 2) fail(file, n, what + ": expected [lo, hi]");
  std::array<double, 2> p{number(file, n[0], what), number(file, n[1], what)};
  for (int i = 0; i < 2; ++i)
    if (p[i] < lo || p[i] > hi) {
      fail(file, n[i],
           what + ": " + general_text(p[i]) + " is outside [" + general_text(lo) + ", " +
               general_text(hi) + "]");
    }
  return p;
}

void check_keys(const std::string& file, const YAML::Node& map,
                std::initializer_list<const char*> allowed, const std::string& where) {
  for (const auto& kv : map) {
    // A list or mapping as a key ({[a]: 1}) is valid YAML but no name: as<std::string> would throw
    // yaml-cpp's conversion error, which names neither the file nor the place.
    if (!kv.first.IsScalar())
      fail(file, kv.first, where + ": a key must be a name, not a list or a mapping");
    const std::string key = kv.first.as<std::string>();
    if (std::none_of(allowed.begin(), allowed.end(), [&](const char* a) { return key == a; })) {
      std::string list;
      for (const char* a : allowed) list += std::string(list.empty() ? "" : ", ") + a;
      fail(file, kv.first,
           where + ": unknown key '" + printable_excerpt(key) + "' (expected one of " + list + ")");
    }
  }
}

}  // namespace

double HsvRange::h_width() const {
  const double span = h_lo <= h_hi ? h_hi - h_lo : 360.0 - h_lo + h_hi;
  return span / 2;
}

double HsvRange::h_centre() const { return wrap360(h_lo + h_width()); }

bool HsvRange::contains(double h, double s, double v) const {
  if (s < s_lo || s > s_hi || v < v_lo || v > v_hi) return false;
  if (h_lo <= h_hi) return h >= h_lo && h <= h_hi;
  return h >= h_lo || h <= h_hi;
}

void rgb_to_hsv(double r, double g, double b, double& h, double& s, double& v) {
  const double mx = std::max({r, g, b}), mn = std::min({r, g, b});
  v = mx / 255.0;
  const double d = mx - mn;
  s = mx > 0 ? d / mx : 0.0;
  if (d <= 0) {
    h = 0;
    return;
  }
  if (mx == r)
    h = 60.0 * (g - b) / d;
  else if (mx == g)
    h = 60.0 * (b - r) / d + 120.0;
  else
    h = 60.0 * (r - g) / d + 240.0;
  h = wrap360(h);
}

void hsv_to_rgb(double h, double s, double v, double& r, double& g, double& b) {
  h = wrap360(h) / 60.0;
  const int i = int(std::floor(h)) % 6;
  const double f = h - std::floor(h);
  const double p = v * (1 - s), q = v * (1 - s * f), t = v * (1 - s * (1 - f));
  double rr = 0, gg = 0, bb = 0;
  switch (i) {
    case 0:
      rr = v, gg = t, bb = p;
      break;
    case 1:
      rr = q, gg = v, bb = p;
      break;
    case 2:
      rr = p, gg = v, bb = t;
      break;
    case 3:
      rr = p, gg = q, bb = v;
      break;
    case 4:
      rr = t, gg = p, bb = v;
      break;
    default:
      rr = v, gg = p, bb = q;
      break;
  }
  r = rr * 255, g = gg * 255, b = bb * 255;
}

HsvRange range_from_reference(double r, double g, double b, double t) {
  double h, s, v;
  rgb_to_hsv(r, g, b, h, s, v);
  HsvRange out;
  const double hw = std::min(179.0, 90.0 * t);
  out.h_lo = wrap360(h - hw);
  out.h_hi = wrap360(h + hw);
  out.s_lo = std::clamp(s - 1.5 * t, 0.0, 1.0);
  out.s_hi = std::clamp(s + 1.5 * t, 0.0, 1.0);
  out.v_lo = std::clamp(v - 2.5 * t, 0.0, 1.0);
  out.v_hi = std::clamp(v + 2.5 * t, 0.0, 1.0);
  return out;
}

bool parse_hex_colour(std::string_view text, std::array<int, 3>& rgb) {
  if (text.size() != 7 || text[0] != '#') return false;
  for (int i = 0; i < 3; ++i) {
    int v = 0;
    for (int j = 0; j < 2; ++j) {
      const char c = text[std::size_t(1 + 2 * i + j)];
      int d;
      if (c >= '0' && c <= '9')
        d = c - '0';
      else if (c >= 'a' && c <= 'f')
        d = c - 'a' + 10;
      else if (c >= 'A' && c <= 'F')
        d = c - 'A' + 10;
      else
        return false;
      v = v * 16 + d;
    }
    rgb[std::size_t(i)] = v;
  }
  return true;
}

std::vector<std::string> MarkerProfile::names() const {
  std::vector<std::string> n;
  for (const auto& m : markers) n.push_back(m.name);
  return n;
}

MarkerProfile MarkerProfile::parse(std::string_view text, const std::string& file) {
  const YAML::Node root = load_yaml(text, file);  // duplicate keys refused
  if (!root.IsMap()) fail(file, root, "a marker profile is a map with a 'markers' list");
  MarkerProfile p;
  check_keys(file, root, {"markers", "bones", "adapt", "frame-height"}, "profile");
  if (root["frame-height"]) {
    p.frame_height = number(file, root["frame-height"], "frame-height");
    if (p.frame_height < 16 || p.frame_height > 10000)
      fail(file, root["frame-height"], "frame-height: must be in [16, 10000] px");
  }
  if (root["adapt"]) {
    p.adapt = number(file, root["adapt"], "adapt");
    if (p.adapt < 0 || p.adapt > 1) fail(file, root["adapt"], "adapt: must be in [0, 1]");
  }
  const YAML::Node list = root["markers"];
  if (!list) fail(file, root, "profile: missing 'markers'");
  if (!list.IsSequence() || list.size() == 0)
    fail(file, list, "markers: expected a non-empty list of markers");
  std::set<std::string> seen;
  for (const YAML::Node& n : list) {
    if (!n.IsMap()) fail(file, n, "marker: expected a map with name, hsv or color, size");
    check_keys(file, n, {"name", "hsv", "colour", "color", "tolerance", "size", "position"},
               "marker");
    MarkerSpec m;
    if (!n["name"] || !n["name"].IsScalar()) fail(file, n, "marker: missing 'name'");
    m.name = n["name"].Scalar();
    if (!Layout::valid_name(m.name))
      fail(file, n["name"],
           "marker name '" + printable_excerpt(m.name) + "' is not made of [A-Za-z0-9_.]");
    if (!seen.insert(m.name).second)
      fail(file, n["name"], "marker name '" + m.name + "' appears twice");
    const std::string where = "marker '" + m.name + "'";
    if (n["colour"] && n["color"])
      fail(file, n["color"], where + ": 'color' and 'colour' are one key, give it once");
    // `color` is accepted as a spelling of `colour`.
    const char* colour_key = n["color"] ? "color" : "colour";
    if (n["color"]) {
      const YAML::Mark mk = n["color"].Mark();
      p.warnings.push_back(file + ":" + std::to_string(mk.line + 1) + ":" +
                           std::to_string(mk.column + 1) + ": " + where +
                           ": 'color' read as 'colour' (the key mimic writes)");
    }
    if (n["hsv"] && n[colour_key])
      fail(file, n, where + ": give either 'hsv' or 'colour', not both");
    if (n["hsv"]) {
      const YAML::Node h = n["hsv"];
      if (!h.IsMap()) fail(file, h, where + ": hsv: expected {h: [lo,hi], s: [lo,hi], v: [lo,hi]}");
      check_keys(file, h, {"h", "s", "v"}, where + ": hsv");
      for (const char* k : {"h", "s", "v"})
        if (!h[k]) fail(file, h, where + ": hsv: missing '" + k + "'");
      auto hh = pair(file, h["h"], where + ": hsv.h", 0, 360);
      auto ss = pair(file, h["s"], where + ": hsv.s", 0, 1);
      auto vv = pair(file, h["v"], where + ": hsv.v", 0, 1);
      if (ss[0] > ss[1]) fail(file, h["s"], where + ": hsv.s: lo is above hi");
      if (vv[0] > vv[1]) fail(file, h["v"], where + ": hsv.v: lo is above hi");
      m.hsv = {wrap360(hh[0]), hh[1] >= 360 ? 360.0 : hh[1], ss[0], ss[1], vv[0], vv[1]};
      if (n["tolerance"]) fail(file, n["tolerance"], where + ": 'tolerance' goes with 'colour'");
    } else if (n[colour_key]) {
      const YAML::Node c = n[colour_key];
      std::array<int, 3> rgb{};
      if (!c.IsScalar() || !parse_hex_colour(c.Scalar(), rgb))
        fail(file, c, where + ": " + colour_key + ": expected \"#RRGGBB\"");
      m.colour = c.Scalar();
      m.tolerance = 0.2;
      if (n["tolerance"]) {
        m.tolerance = number(file, n["tolerance"], where + ": tolerance");
        if (m.tolerance <= 0 || m.tolerance > 1)
          fail(file, n["tolerance"], where + ": tolerance: must be in (0, 1]");
      }
      m.hsv = range_from_reference(rgb[0], rgb[1], rgb[2], m.tolerance);
    } else {
      fail(file, n, where + ": needs 'hsv' or 'colour'");
    }
    if (n["size"]) {
      m.size = number(file, n["size"], where + ": size");
      if (m.size < 1 || m.size > 200)
        fail(file, n["size"], where + ": size: must be in [1, 200] px");
    }
    if (n["position"]) {
      auto pos = pair(file, n["position"], where + ": position", 0, 1);
      m.position = pos;
    }
    p.markers.push_back(std::move(m));
  }
  if (p.markers.size() > 250) fail(file, list, "markers: at most 250 markers");
  if (const YAML::Node bones = root["bones"]) {
    if (!bones.IsSequence()) fail(file, bones, "bones: expected a list of [name, name] pairs");
    std::set<std::pair<std::size_t, std::size_t>> given;
    for (const YAML::Node& b : bones) {
      if (!b.IsSequence() || b.size() != 2 || !b[0].IsScalar() || !b[1].IsScalar())
        fail(file, b, "bone: expected [name, name]");
      std::size_t end[2];
      for (int e = 0; e < 2; ++e) {
        const std::string& nm = b[e].Scalar();
        auto it = std::find_if(p.markers.begin(), p.markers.end(),
                               [&](const MarkerSpec& m) { return m.name == nm; });
        if (it == p.markers.end())
          fail(file, b[e], "bone end '" + nm + "' is not one of the markers");
        end[e] = std::size_t(it - p.markers.begin());
      }
      if (end[0] == end[1])
        fail(file, b, "bone joins marker '" + p.markers[end[0]].name + "' to itself");
      if (!given.insert({std::min(end[0], end[1]), std::max(end[0], end[1])}).second)
        fail(file, b,
             "bone " + p.markers[end[0]].name + "-" + p.markers[end[1]].name + " given twice");
      p.bones.push_back(Bone{end[0], end[1]});
    }
  }
  for (const WindowOverlap& o : window_overlaps(p.markers)) {
    const YAML::Mark mk = list[o.b].Mark();
    p.warnings.push_back(file + ":" + std::to_string(mk.line + 1) + ":" +
                         std::to_string(mk.column + 1) + ": " + describe(o, p.markers));
  }
  return p;
}

namespace {

// A hue window as one or two intervals of [0, 360].
std::vector<std::array<double, 2>> hue_intervals(const HsvRange& r) {
  if (r.h_lo <= r.h_hi) return {{r.h_lo, r.h_hi}};
  return {{r.h_lo, 360.0}, {0.0, r.h_hi}};
}

}  // namespace

std::vector<WindowOverlap> window_overlaps(const std::vector<MarkerSpec>& markers) {
  std::vector<WindowOverlap> out;
  for (std::size_t a = 0; a < markers.size(); ++a)
    for (std::size_t b = a + 1; b < markers.size(); ++b) {
      const HsvRange& x = markers[a].hsv;
      const HsvRange& y = markers[b].hsv;
      if (x == y) continue;  // one colour shared on purpose
      const double s0 = std::max(x.s_lo, y.s_lo), s1 = std::min(x.s_hi, y.s_hi);
      const double v0 = std::max(x.v_lo, y.v_lo), v1 = std::min(x.v_hi, y.v_hi);
      if (s0 >= s1 || v0 >= v1) continue;
      // The widest common hue interval.
      double h0 = 0, h1 = -1;
      for (const auto& i : hue_intervals(x))
        for (const auto& j : hue_intervals(y)) {
          const double lo = std::max(i[0], j[0]), hi = std::min(i[1], j[1]);
          if (hi > lo && hi - lo > h1 - h0) h0 = lo, h1 = hi;
        }
      if (h1 <= h0) continue;
      WindowOverlap o;
      o.a = a;
      o.b = b;
      o.common = {h0, h1, s0, s1, v0, v1};
      out.push_back(o);
    }
  return out;
}

std::string describe(const WindowOverlap& o, const std::vector<MarkerSpec>& markers) {
  const auto range = [](double lo, double hi, int digits) {
    return general_text(lo, digits) + ".." + general_text(hi, digits);
  };
  const std::string common = "hue " + range(o.common.h_lo, o.common.h_hi, 4) + ", saturation " +
                             range(o.common.s_lo, o.common.s_hi, 3) + ", value " +
                             range(o.common.v_lo, o.common.v_hi, 3);
  return "markers '" + markers[o.a].name + "' and '" + markers[o.b].name +
         "' have overlapping colour windows (" + common +
         "): a pixel in both goes to the closer colour, and either marker may lose pixels";
}

Layout MarkerProfile::layout() const { return Layout(names(), 2, bones); }

MarkerProfile default_marker_profile() {
  // The humanoid figure's table is the one source of the colours and bones; the sizes and rest
  // positions are those of the standard body in a 640x480 frame (sizes scale with the frame
  // height).
  constexpr int kW = 640, kH = 480;
  const humanoid::Body body = humanoid::Body::standard(kW, kH);
  const humanoid::Skeleton rest = humanoid::pose_skeleton(body, humanoid::Pose{});
  MarkerProfile p;
  p.frame_height = kH;
  for (std::size_t k = 0; k < humanoid::kMarkerCount; ++k) {
    const auto& m = humanoid::kMarkers[k];
    MarkerSpec s;
    s.name = std::string(m.name);
    double h, sat, v;
    rgb_to_hsv(m.bgr[2], m.bgr[1], m.bgr[0], h, sat, v);
    // The hues are 360/11 degrees apart: +-14 degrees keeps neighbours apart.
    s.hsv = {wrap360(h - 14), wrap360(h + 14), 0.45, 1.0, 0.3, 1.0};
    if (s.hsv.h_hi == 0) s.hsv.h_hi = 360;
    s.size = body.marker_radius;
    s.position = std::array<double, 2>{std::round(rest.markers[k].x / kW * 1000) / 1000,
                                       std::round(rest.markers[k].y / kH * 1000) / 1000};
    p.markers.push_back(std::move(s));
  }
  // The figure's bones, so that what is tracked draws as a stick figure and markertrack keeps
  // identities by the figure's geometry.
  p.bones = humanoid::layout().bones();
  return p;
}

MarkerProfile MarkerProfile::load(const std::string& path) {
  return parse(read_file(path, kMarkerProfileFileKind), path);
}

std::string MarkerProfile::to_yaml() const {
  std::ostringstream o;
  o.precision(6);
  o << "# mimic marker profile (docs/formats.md, \"Marker profiles\")\n";
  o << "adapt: " << adapt << "\n";
  if (frame_height > 0) o << "frame-height: " << frame_height << "\n";
  o << "markers:\n";
  // A name YAML would read as null is quoted so that it reads back as a name.
  auto name = [](const std::string& n) {
    return n == "null" || n == "Null" || n == "NULL" ? "\"" + n + "\"" : n;
  };
  for (const auto& m : markers) {
    o << "  - name: " << name(m.name) << "\n";
    if (!m.colour.empty()) {
      o << "    colour: \"" << m.colour << "\"\n";
      o << "    tolerance: " << m.tolerance << "\n";
    } else {
      o << "    hsv: {h: [" << m.hsv.h_lo << ", " << m.hsv.h_hi << "], s: [" << m.hsv.s_lo << ", "
        << m.hsv.s_hi << "], v: [" << m.hsv.v_lo << ", " << m.hsv.v_hi << "]}\n";
    }
    o << "    size: " << m.size << "\n";
    if (m.position) o << "    position: [" << (*m.position)[0] << ", " << (*m.position)[1] << "]\n";
  }
  if (!bones.empty()) {
    o << "bones: [";
    for (std::size_t i = 0; i < bones.size(); ++i)
      o << (i ? ", " : "") << "[" << name(markers[bones[i].a].name) << ", "
        << name(markers[bones[i].b].name) << "]";
    o << "]\n";
  }
  return o.str();
}

}  // namespace mimic
