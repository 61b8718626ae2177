// Layout files (YAML, docs/formats.md): a marker layout on its own, e.g. the 20 joints of MSR
// Action3D.
//
//   dims: 2
//   markers: [head, neck, ...]
//   bones: [[head, neck], [neck, rshoulder], ...]
#pragma once

#include <string>

#include "base/read_file.hpp"
#include "core/markers.hpp"

namespace mimic {

// Throws mimic::ParseError naming file:line:column.
inline constexpr FileKind kLayoutFileKind{"a layout file", 1u << 20};

Layout read_layout_file(const std::string& path);
Layout parse_layout_yaml(const std::string& text, const std::string& source_name);
std::string layout_yaml(const Layout& layout);
void write_layout_file(const std::string& path, const Layout& layout);  // atomic

}  // namespace mimic
