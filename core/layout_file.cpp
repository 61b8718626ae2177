#include "core/layout_file.hpp"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <optional>

#include "base/atomic_file.hpp"
#include "base/error.hpp"
#include "core/marker_csv.hpp"
#include "core/yaml_file.hpp"

namespace mimic {

namespace {

[[noreturn]] void fail_at(const std::string& src, const YAML::Mark& m, const std::string& msg) {
  if (m.is_null()) throw ParseError(src, 1, 1, msg);
  throw ParseError(src, std::size_t(m.line) + 1, std::size_t(m.column) + 1, msg);
}

std::string shown(const std::string& s) { return printable_excerpt(s); }

std::string kind(const YAML::Node& n) {
  if (n.IsMap()) return "a map";
  if (n.IsSequence()) return "a list";
  if (n.IsNull()) return "nothing";
  return "'" + shown(n.Scalar()) + "'";
}

}  // namespace

LayoutFile parse_layout_with_rest(const std::string& text, const std::string& src) {
  if (text.size() > kLayoutFileKind.max_bytes)
    throw ParseError(
        src, 0, 0,
        "layout file larger than " + std::to_string(kLayoutFileKind.max_bytes) + " bytes");
  const YAML::Node root = load_yaml(text, src);
  const std::string shape = "expected a map with 'dims', 'markers' and 'bones'";
  const std::string keys = "'dims', 'markers', 'bones' or 'rest'";
  if (!root.IsDefined() || root.IsNull())
    throw ParseError(src, 1, 1, "empty layout file, " + shape);
  if (!root.IsMap()) fail_at(src, root.Mark(), shape + ", found " + kind(root));

  std::optional<YAML::Node> dims_o, markers_o, bones_o, rest_o;
  for (const auto& kv : root) {
    const YAML::Node k = kv.first;
    if (!k.IsScalar()) fail_at(src, k.Mark(), "expected a key " + keys);
    const std::string& key = k.Scalar();
    std::optional<YAML::Node>* slot = key == "dims"      ? &dims_o
                                      : key == "markers" ? &markers_o
                                      : key == "bones"   ? &bones_o
                                      : key == "rest"    ? &rest_o
                                                         : nullptr;
    if (!slot) fail_at(src, k.Mark(), "unknown key '" + shown(key) + "', expected " + keys);
    slot->emplace(kv.second);
  }
  if (!dims_o) fail_at(src, root.Mark(), "missing 'dims: 2' or 'dims: 3'");
  if (!markers_o) fail_at(src, root.Mark(), "missing 'markers: [name, ...]'");
  const YAML::Node& dims_n = *dims_o;
  const YAML::Node& markers_n = *markers_o;

  int dims = 0;
  if (dims_n.IsScalar() && dims_n.Scalar() == "2") dims = 2;
  if (dims_n.IsScalar() && dims_n.Scalar() == "3") dims = 3;
  if (!dims) fail_at(src, dims_n.Mark(), "expected dims 2 or 3, found " + kind(dims_n));

  if (!markers_n.IsSequence() || markers_n.size() == 0)
    fail_at(src, markers_n.Mark(),
            "expected 'markers' to be a list of names, found " + kind(markers_n));
  std::vector<std::string> names;
  for (const YAML::Node& n : markers_n) {
    if (!n.IsScalar() || !Layout::valid_name(n.Scalar()))
      fail_at(src, n.Mark(), "expected a marker name made of [A-Za-z0-9_.], found " + kind(n));
    if (std::find(names.begin(), names.end(), n.Scalar()) != names.end())
      fail_at(src, n.Mark(), "marker '" + n.Scalar() + "' appears twice");
    names.push_back(n.Scalar());
  }

  std::vector<Bone> bones;
  if (bones_o && !bones_o->IsNull()) {
    const YAML::Node& bones_n = *bones_o;
    if (!bones_n.IsSequence())
      fail_at(src, bones_n.Mark(),
              "expected 'bones' to be a list of [name, name] pairs, found " + kind(bones_n));
    for (const YAML::Node& b : bones_n) {
      // (Iterated rather than indexed: YAML::Node::operator[] trips GCC 12's -Wdangling-pointer.)
      std::vector<YAML::Node> pair;
      if (b.IsSequence())
        for (const YAML::Node& e : b) pair.push_back(e);
      if (pair.size() != 2 || !pair[0].IsScalar() || !pair[1].IsScalar())
        fail_at(src, b.Mark(), "expected a bone [name, name], found " + kind(b));
      std::size_t ends[2];
      for (std::size_t e = 0; e < 2; ++e) {
        auto it = std::find(names.begin(), names.end(), pair[e].Scalar());
        if (it == names.end())
          fail_at(src, pair[e].Mark(),
                  "bone end '" + shown(pair[e].Scalar()) + "' is not one of the markers");
        ends[e] = std::size_t(it - names.begin());
      }
      if (ends[0] == ends[1])
        fail_at(src, b.Mark(), "bone joins marker '" + names[ends[0]] + "' to itself");
      bones.push_back({ends[0], ends[1]});
    }
  }

  RestPose rest;
  if (rest_o && !rest_o->IsNull()) {
    const YAML::Node& rest_n = *rest_o;
    if (!rest_n.IsMap())
      fail_at(src, rest_n.Mark(),
              "expected 'rest' to be a map of marker: [x, y], found " + kind(rest_n));
    rest.assign(names.size(), {0, 0});
    std::vector<char> given(names.size(), 0);
    for (const auto& kv : rest_n) {
      const YAML::Node k = kv.first, v = kv.second;
      auto it = k.IsScalar() ? std::find(names.begin(), names.end(), k.Scalar()) : names.end();
      if (it == names.end())
        fail_at(src, k.Mark(),
                "rest position for " + kind(k) + ", which is not one of the markers");
      const std::size_t at = std::size_t(it - names.begin());
      const std::string& name = names[at];
      std::vector<YAML::Node> xy;
      if (v.IsSequence())
        for (const YAML::Node& e : v) xy.push_back(e);
      if (xy.size() != 2)
        fail_at(src, v.Mark(),
                "expected the rest position of '" + name + "' as [x, y], found " + kind(v));
      for (std::size_t e = 0; e < 2; ++e) {
        const std::optional<double> d = yaml_number(xy[e]);
        if (!d || !std::isfinite(*d) || std::abs(*d) > 1e6)
          fail_at(src, xy[e].Mark(),
                  std::string("expected a number within +-1e6 for the rest ") + (e ? "y" : "x") +
                      " of '" + name + "', found " + kind(xy[e]));
        rest[at][e] = *d;
      }
      given[at] = 1;
    }
    for (std::size_t k = 0; k < names.size(); ++k)
      if (!given[k])
        fail_at(src, rest_n.Mark(),
                "the rest pose lacks marker '" + names[k] +
                    "' (give every marker's [x, y], or no rest pose)");
    if (std::all_of(rest.begin(), rest.end(), [&](const auto& p) { return p == rest.front(); }) &&
        names.size() > 1)
      fail_at(src, rest_n.Mark(), "the rest pose puts every marker at one point");
  }
  return {Layout(std::move(names), dims, std::move(bones)), std::move(rest)};
}

Layout parse_layout_yaml(const std::string& text, const std::string& src) {
  return parse_layout_with_rest(text, src).layout;
}

LayoutFile read_layout_with_rest(const std::string& path) {
  return parse_layout_with_rest(read_file(path, kLayoutFileKind), path);
}

Layout read_layout_file(const std::string& path) { return read_layout_with_rest(path).layout; }

namespace {
// Plain YAML scalars that would read back as null.
std::string yaml_name(const std::string& n) {
  return n == "null" || n == "Null" || n == "NULL" ? "'" + n + "'" : n;
}
}  // namespace

std::string layout_yaml(const Layout& layout, const RestPose& rest) {
  if (layout.empty()) throw Error("layout file: the layout has no markers");
  if (!rest.empty() && rest.size() != layout.size())
    throw Error("layout file: the rest pose has " + std::to_string(rest.size()) + " points for " +
                std::to_string(layout.size()) + " markers");
  if (rest.size() > 1 &&
      std::all_of(rest.begin(), rest.end(), [&](const auto& p) { return p == rest.front(); }))
    throw Error("layout file: the rest pose puts every marker at one point");
  std::string s = "dims: " + std::to_string(layout.dims()) + "\nmarkers: [";
  for (std::size_t i = 0; i < layout.size(); ++i) {
    if (i) s += ", ";
    s += yaml_name(layout.names()[i]);
  }
  s += "]\nbones: [";
  for (std::size_t i = 0; i < layout.bones().size(); ++i) {
    const Bone& b = layout.bones()[i];
    if (i) s += ", ";
    s += "[" + yaml_name(layout.names()[b.a]) + ", " + yaml_name(layout.names()[b.b]) + "]";
  }
  s += "]\n";
  if (rest.empty()) return s;
  auto num = [](double v) {
    if (!std::isfinite(v) || std::abs(v) > 1e6)
      throw Error("layout file: a rest coordinate is not a number within +-1e6");
    char buf[32];
    const auto r = std::to_chars(buf, buf + sizeof buf, v);
    return std::string(buf, r.ptr);
  };
  s += "rest:\n";
  for (std::size_t i = 0; i < layout.size(); ++i)
    s += "  " + yaml_name(layout.names()[i]) + ": [" + num(rest[i][0]) + ", " + num(rest[i][1]) +
         "]\n";
  return s;
}

void write_layout_file(const std::string& path, const Layout& layout, const RestPose& rest) {
  write_file_atomically(path, layout_yaml(layout, rest));
}

}  // namespace mimic
