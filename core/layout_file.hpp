// Layout files (YAML, docs/formats.md): a marker layout on its own, e.g. the 20 joints of MSR
// Action3D.
//
//   dims: 2
//   markers: [head, neck, ...]
//   bones: [[head, neck], [neck, rshoulder], ...]
//   rest:                      # optional: the figure standing at rest, facing the camera
//     head: [0, -0.93]
//     neck: [0, -0.82]
//     ...
#pragma once

#include <array>
#include <string>
#include <vector>

#include "base/read_file.hpp"
#include "core/markers.hpp"

namespace mimic {

// Throws mimic::ParseError naming file:line:column.
inline constexpr FileKind kLayoutFileKind{"a layout file", 1u << 20};

// Where each marker sits on the figure standing at rest, as a camera in front of it sees it: per
// marker of the layout, in the layout's order, [x, y] with x to the image's right (so a figure
// facing the camera has its left side at larger x) and y down, in any unit and from any origin
// (registration fits scale, position and a small rotation; core/marker_register.hpp). Empty: the
// layout has none.
using RestPose = std::vector<std::array<double, 2>>;

// A layout file's whole content.
struct LayoutFile {
  Layout layout;
  RestPose rest;  // empty, or one point per marker
  bool operator==(const LayoutFile&) const = default;
};

LayoutFile read_layout_with_rest(const std::string& path);
LayoutFile parse_layout_with_rest(const std::string& text, const std::string& source_name);
// The layout alone (a rest pose in the file is checked, then dropped).
Layout read_layout_file(const std::string& path);
Layout parse_layout_yaml(const std::string& text, const std::string& source_name);
// `rest` empty or one point per marker (else mimic::Error).
std::string layout_yaml(const Layout& layout, const RestPose& rest = {});
void write_layout_file(const std::string& path, const Layout& layout,
                       const RestPose& rest = {});  // atomic

}  // namespace mimic
