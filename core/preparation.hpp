// The one definition of how a run of frames is prepared into a behaviour sequence X_i, shared by
// seqbuffer (its defaults), ipca (the preparation its model records), `mimic eval` and
// `mimic reproduce` (docs/evaluation.md, "Defaults and why"). prepare() itself is
// core/resample.hpp; this file holds the defaults, how normalisation is chosen for a layout, and
// how two preparations are compared (a model refuses a stream prepared differently).
#pragma once

#include <cstddef>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "core/markers.hpp"
#include "core/resample.hpp"

namespace mimic {

// q of the defaults (chosen by leave-one-subject-out on MSR Action3D's training subjects).
inline constexpr std::size_t kDefaultFrames = 16;
// Gap filling of the defaults: every gap of a marker is interpolated (held at the ends); a segment
// with more than this fraction of marker samples missing, or with a marker never seen, is refused
// ("no decision").
inline constexpr double kDefaultMaxGap = std::numeric_limits<double>::infinity();
inline constexpr double kDefaultMaxMissing = 0.5;

// Body-centred, size-normalised coordinates for any layout of two markers or more: the centroid of
// all markers is moved to the origin (the first frame's centroid: the body's travel within a
// sequence is kept) and the coordinates are divided by the markers' spread about their centroid
// (its median over the frames), Normalisation::centroid_scale. None for a single marker.
NormaliseConfig auto_normalise(const Layout& layout);

// The default preparation for a layout: q = kDefaultFrames, the gap limits above, auto_normalise.
PrepareConfig default_preparation(const Layout& layout);

// Two preparations make the same sequences from the same frames (q and normalisation; the gap
// limits only decide which segments are refused, so they are not compared).
bool same_preparation(const PrepareConfig& a, const PrepareConfig& b);

// seqbuffer's properties that produce this preparation, in property order: frames, normalise,
// root-marker, root-reference, scale-markers, max-gap, max-missing (values as gst-launch takes
// them; markers empty when normalise is none or centroid-scale).
std::vector<std::pair<std::string, std::string>> seqbuffer_properties(const PrepareConfig& p);

// The inverse: a preparation from seqbuffer-style properties (any subset of the names above;
// the others keep default_preparation(layout)'s values). normalise=auto resolves with the layout
// (auto_normalise), as seqbuffer does. Throws mimic::Error naming the property on an unknown name
// or value, and when the markers do not fit the layout (validate()).
PrepareConfig preparation_from_properties(
    const std::vector<std::pair<std::string, std::string>>& properties, const Layout& layout);

// What differs between the preparation a model was trained with and a stream's, one readable
// line per seqbuffer property that fixes it: "normalise: the model was trained with root-scale,
// the stream has none: set seqbuffer normalise=root-scale". Empty when same_preparation().
std::vector<std::string> preparation_differences(const PrepareConfig& model,
                                                 const PrepareConfig& stream);

// One line: "q 16, root-scale (root hip_c, first frame; length hip_c-head), max-gap 1 s,
// max-missing 50%".
std::string describe(const PrepareConfig& p);

}  // namespace mimic
