#include "core/preparation.hpp"

#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "base/error.hpp"
#include "base/numbers.hpp"

namespace mimic {

namespace {

std::string num(double v) { return general_text(v); }

bool uses_markers(Normalisation m) {
  return m == Normalisation::root || m == Normalisation::root_scale;
}

}  // namespace

NormaliseConfig auto_normalise(const Layout& layout) {
  // Chosen by leave-one-subject-out on MSR Action3D's training subjects over root-scale (hip
  // centre, hip-head length): 90.9% against 89.5% (docs/evaluation.md). It needs no marker names.
  NormaliseConfig n;
  n.reference = RootReference::first;
  n.mode = layout.size() >= 2 ? Normalisation::centroid_scale : Normalisation::none;
  return n;
}

PrepareConfig default_preparation(const Layout& layout) {
  PrepareConfig p;
  p.frames = kDefaultFrames;
  p.max_gap = kDefaultMaxGap;
  p.max_missing = kDefaultMaxMissing;
  p.normalise = auto_normalise(layout);
  return p;
}

bool same_preparation(const PrepareConfig& a, const PrepareConfig& b) {
  return preparation_differences(a, b).empty();
}

std::vector<std::pair<std::string, std::string>> seqbuffer_properties(const PrepareConfig& p) {
  const NormaliseConfig& n = p.normalise;
  const bool markers = uses_markers(n.mode);
  const bool scale = n.mode == Normalisation::root_scale;
  return {{"frames", std::to_string(p.frames)},
          {"normalise", to_string(n.mode)},
          {"root-marker", markers ? n.root : std::string()},
          {"root-reference", to_string(n.reference)},
          {"scale-markers", scale ? n.scale_a + "," + n.scale_b : std::string()},
          {"max-gap", num(p.max_gap)},
          {"max-missing", num(p.max_missing)}};
}

PrepareConfig preparation_from_properties(
    const std::vector<std::pair<std::string, std::string>>& properties, const Layout& layout) {
  PrepareConfig p = default_preparation(layout);
  NormaliseConfig& n = p.normalise;
  auto number = [](const std::string& name, const std::string& v) {
    if (v == "inf" || v == "infinity") return std::numeric_limits<double>::infinity();
    const std::optional<double> x = number_from_text(v);
    if (!x || !std::isfinite(*x)) throw Error(name + ": '" + v + "' is not a number");
    return *x;
  };
  std::string mode = "auto", root, reference, scale;
  bool have_reference = false;
  for (const auto& [name, value] : properties) {
    if (name == "frames") {
      const double f = number(name, value);
      if (f < 2 || f != std::floor(f) || f > 1e6)
        throw Error("frames: must be a whole number >= 2, not '" + value + "'");
      p.frames = std::size_t(f);
    } else if (name == "normalise") {
      mode = value;
    } else if (name == "root-marker") {
      root = value;
    } else if (name == "root-reference") {
      if (value != "frame" && value != "first")
        throw Error("root-reference: '" + value + "' is not frame or first");
      reference = value;
      have_reference = true;
    } else if (name == "scale-markers") {
      scale = value;
    } else if (name == "max-gap") {
      p.max_gap = number(name, value);
    } else if (name == "max-missing") {
      p.max_missing = number(name, value);
    } else {
      throw Error("'" + name +
                  "' is not a property of the preparation (frames, normalise, "
                  "root-marker, root-reference, scale-markers, max-gap, max-missing)");
    }
  }
  if (mode == "auto") {
    n = auto_normalise(layout);
  } else {
    n = NormaliseConfig{};
    if (mode == "none") {
      n.mode = Normalisation::none;
    } else if (mode == "root") {
      n.mode = Normalisation::root;
    } else if (mode == "root-scale") {
      n.mode = Normalisation::root_scale;
    } else if (mode == "centroid-scale") {
      n.mode = Normalisation::centroid_scale;
    } else {
      throw Error("normalise: '" + mode +
                  "' is not one of auto, none, root, root-scale, centroid-scale");
    }
    n.root = root;
    if (n.mode == Normalisation::root_scale) {
      const auto comma = scale.find(',');
      if (comma == std::string::npos)
        throw Error("scale-markers: root-scale needs two markers \"a,b\", not '" + scale + "'");
      n.scale_a = scale.substr(0, comma);
      n.scale_b = scale.substr(comma + 1);
    }
    n.reference = auto_normalise(layout).reference;
  }
  if (have_reference)
    n.reference = reference == "first" ? RootReference::first : RootReference::frame;
  validate(layout, p);
  return p;
}

std::vector<std::string> preparation_differences(const PrepareConfig& model,
                                                 const PrepareConfig& stream) {
  std::vector<std::string> out;
  const auto m = seqbuffer_properties(model), s = seqbuffer_properties(stream);
  const NormaliseConfig &mn = model.normalise, &sn = stream.normalise;
  for (std::size_t i = 0; i < m.size(); ++i) {
    const std::string& property = m[i].first;
    if (property == "max-gap" || property == "max-missing") continue;  // not the sequences' form
    // Fields that the normalisation mode does not use do not matter.
    if (property == "root-marker" && !(uses_markers(mn.mode) && mn.mode == sn.mode)) continue;
    if (property == "scale-markers" &&
        !(mn.mode == Normalisation::root_scale && mn.mode == sn.mode))
      continue;
    if (property == "root-reference" && (mn.mode == Normalisation::none || mn.mode != sn.mode))
      continue;
    if (m[i].second == s[i].second) continue;
    auto shown = [](const std::string& v) { return v.empty() ? std::string("(unset)") : v; };
    out.push_back(property + ": the model was trained with " + shown(m[i].second) +
                  ", the stream has " + shown(s[i].second) + ": set seqbuffer " + property + "=" +
                  m[i].second);
  }
  return out;
}

std::string describe(const PrepareConfig& p) {
  const NormaliseConfig& n = p.normalise;
  std::string s = "q " + std::to_string(p.frames) + ", " + to_string(n.mode);
  const char* ref = n.reference == RootReference::first ? "first frame" : "every frame";
  if (n.mode == Normalisation::root)
    s += " (root " + n.root + ", " + ref + ")";
  else if (n.mode == Normalisation::root_scale)
    s += " (root " + n.root + ", " + ref + "; length " + n.scale_a + "-" + n.scale_b + ")";
  else if (n.mode == Normalisation::centroid_scale)
    s += std::string(" (") + ref + ")";
  s += ", max-gap " + num(p.max_gap) + " s, max-missing " + num(100 * p.max_missing) + "%";
  return s;
}

}  // namespace mimic
