// Marker profiles: which colours markertrack looks for (docs/formats.md, "Marker profiles").
//
//   markers:
//     - {name: head, hsv: {h: [350, 10], s: [0.5, 1], v: [0.3, 1]}, size: 6}
//     - {name: lhand, colour: "#20C040", tolerance: 0.2, size: 5, position: [0.3, 0.6]}
//   bones: [[head, lhand]]  # optional: the figure's bones (by marker name)
//   adapt: 0.05          # optional: rate of the lighting adaptation, 0 turns it off
//
// Hue is in degrees [0, 360) (a range with lo > hi wraps through 0), saturation and value in [0,
// 1]. `color` is read as a spelling of `colour`, with a warning.
#pragma once

#include <array>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/markers.hpp"

namespace mimic {

struct HsvRange {
  double h_lo = 0, h_hi = 360;  // degrees; h_lo > h_hi wraps through 0
  double s_lo = 0, s_hi = 1;
  double v_lo = 0, v_hi = 1;
  bool operator==(const HsvRange&) const = default;
  // Half-width of the hue window, degrees, and its centre (both respect the wrap).
  double h_width() const;
  double h_centre() const;
  bool contains(double h, double s, double v) const;
};

struct MarkerSpec {
  std::string name;
  HsvRange hsv;          // what the detector uses (a reference colour is turned into a range)
  std::string colour;    // "#RRGGBB" when given as a reference colour, else empty
  double tolerance = 0;  // scalar tolerance of a reference colour (0 when given as a range)
  double size = 6;       // expected radius, pixels
  std::optional<std::array<double, 2>> position;  // optional rest position, fraction of frame
};

struct MarkerProfile {
  std::vector<MarkerSpec> markers;
  std::vector<Bone> bones;  // the figure's bones, by index into markers
  double adapt = 0.05;      // lighting adaptation rate; 0 = off
  // Frame height at which the sizes were measured; 0 = sizes are absolute pixels. When set,
  // sizes scale with the height of the frames being tracked.
  double frame_height = 0;

  // What parsing found doubtful but accepted, one line each ("file:line:column: what"): the
  // spelling `color`, colour windows of different markers that overlap. Not written back.
  std::vector<std::string> warnings;

  std::vector<std::string> names() const;
  // The profile's markers and bones as a 2D layout.
  Layout layout() const;
  // Parses YAML text; `file` names the source in errors (ParseError file:line:column).
  static MarkerProfile parse(std::string_view text, const std::string& file = "<profile>");
  static MarkerProfile load(const std::string& path);
  std::string to_yaml() const;
};

// Pairs of markers whose HSV windows overlap without being identical (identical windows are one
// colour shared on purpose): a pixel in both goes to the better fit, so either may lose pixels.
struct WindowOverlap {
  std::size_t a = 0, b = 0;  // marker indices, a < b
  HsvRange common;           // the overlap (hue, saturation and value ranges)
};
std::vector<WindowOverlap> window_overlaps(const std::vector<MarkerSpec>& markers);
// "markers 'a' and 'b' have overlapping colour windows (hue 20..25, s 0.5..1, v 0.3..1)".
std::string describe(const WindowOverlap& o, const std::vector<MarkerSpec>& markers);

// The markers of the humanoid figure (core/humanoid.hpp), the profile markertrack uses when
// none is given; shipped as pipelines/profiles/humanoid-markers.yaml.
MarkerProfile default_marker_profile();

// Conversions shared by the detector and `mimic markers suggest`. r, g, b in [0, 255];
// h in degrees [0, 360), s and v in [0, 1].
void rgb_to_hsv(double r, double g, double b, double& h, double& s, double& v);
void hsv_to_rgb(double h, double s, double v, double& r, double& g, double& b);
// The HSV window a reference colour with a scalar tolerance t stands for: hue +-90t degrees,
// saturation +-1.5t, value +-2.5t (clamped to [0, 1]).
HsvRange range_from_reference(double r, double g, double b, double tolerance);
// "#RRGGBB" -> r, g, b; false when malformed.
bool parse_hex_colour(std::string_view text, std::array<int, 3>& rgb);

}  // namespace mimic
