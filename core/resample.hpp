// Turning a run of frames into a behaviour sequence X_i (paper section 4.1): fill short gaps per
// marker, resample to q frames by time, optionally normalise for bodies of different sizes.
// seqbuffer and the `mimic eval` commands both call prepare(), so a sequence is made the same way
// in a pipeline and in an evaluation.
#pragma once

#include <cstddef>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "core/markers.hpp"

namespace mimic {

enum class Normalisation {
  none,            // coordinates as they come (pixels, metres)
  root,            // translate so that the root marker is at the origin
  root_scale,      // translate as `root`, then divide by the body length
  centroid_scale,  // translate so that the centroid of all markers is at the origin, then divide
                   // by their spread (median over the frames of the RMS distance to the centroid)
};
const char* to_string(Normalisation mode);  // "none", "root", "root-scale", "centroid-scale"

enum class RootReference {
  frame,  // subtract each frame's own root position (removes all travel of the body)
  first,  // subtract the root position of the sequence's first frame (keeps travel)
};
const char* to_string(RootReference reference);  // "frame", "first"

struct NormaliseConfig {
  Normalisation mode = Normalisation::none;
  std::string root;                                // root marker name (root, root_scale)
  RootReference reference = RootReference::frame;  // the root's (or centroid's) frame or the first
  // Body length = distance between these two markers, median over the q resampled frames
  // (root_scale).
  std::string scale_a, scale_b;
  bool operator==(const NormaliseConfig&) const = default;
};

struct PrepareConfig {
  std::size_t frames = 16;  // q, at least 2
  double max_gap = 0.2;  // seconds; longer gaps of a marker make the segment unusable (inf: none)
  double max_missing = 0.2;  // largest fraction of missing marker samples, 0..1
  NormaliseConfig normalise;
};

// Why a segment did not become a sequence.
enum class DropReason {
  none,
  too_few_frames,  // fewer than 2 frames, or no time between first and last
  too_short,       // span below min-duration (segmenter)
  missing,         // missing fraction above max-missing
  gap,             // a marker missing for longer than max-gap (or in the whole segment)
  unlabelled,      // no label and drop-unlabelled (segmenter)
  degenerate,      // normalisation impossible: body length zero or not finite
  partial,         // cut short by the end of the stream and emit-partial is off (segmenter)
};
inline constexpr std::size_t kDropReasons = 8;
const char* to_string(DropReason reason);

// How normalise() moved and scaled a sequence, so that it can be undone (denormalise()): frame j's
// coordinates became (x - origin.col(j)) / scale. Identity (scale 1, no origin) for
// Normalisation::none. lda-synth uses it to learn and play in the stream's coordinates (pixels)
// while ipca compares prepared sequences (docs/architecture.md, "Coordinates").
struct NormaliseTransform {
  double scale = 1.0;
  Eigen::MatrixXd origin;  // dims x q, one origin per frame; empty: no translation
  bool identity() const { return scale == 1.0 && origin.size() == 0; }
};

struct Prepared {
  std::optional<Sequence> sequence;
  NormaliseTransform transform;  // how the sequence was normalised
  DropReason reason = DropReason::none;
  std::string message;            // why it was dropped; empty when kept
  double missing_fraction = 0.0;  // missing marker samples / (frames * markers), before filling
  bool ok() const { return sequence.has_value(); }
};

// Checks a configuration against a layout: q >= 2, max_gap >= 0 (inf allowed), max_missing in [0,
// 1], marker names present for the chosen normalisation. Throws mimic::Error naming the field.
void validate(const Layout& layout, const PrepareConfig& config);

// Fraction of marker samples (frame, marker) that are not visible.
double missing_fraction(const Layout& layout, std::span<const Frame> frames);

// Fills every marker's missing samples by linear interpolation in time between its neighbouring
// sightings, or by holding the first/last sighting at the segment's edges. A gap is measured as
// the time between the sightings around it (at an edge: from the edge to the sighting). Returns
// nullopt, with *why set, when a gap is longer than max_gap or a marker is never seen.
// Frame times must increase strictly (throws mimic::Error otherwise).
std::optional<std::vector<Frame>> fill_gaps(const Layout& layout, std::span<const Frame> frames,
                                            double max_gap, std::string* why = nullptr);

// Resamples complete frames (all markers visible) to q frames at q equally spaced times from the
// first frame's time to the last's, by linear interpolation between the frames around each time
// (on timestamps, not frame indices). Throws mimic::Error on fewer than 2 frames, q < 2, times not
// strictly increasing or a missing marker.
Sequence resample(const Layout& layout, std::span<const Frame> frames, std::size_t q,
                  std::string label = {});

// Normalises X in place. Returns false, with *why set, when the body length is zero or not finite.
// Throws mimic::Error when a named marker is not in the layout.
// When `transform` is given it receives how to undo the normalisation.
bool normalise(const Layout& layout, Sequence& seq, const NormaliseConfig& config,
               std::string* why = nullptr, NormaliseTransform* transform = nullptr);

// Undoes a normalisation: X's coordinates of frame j become x * scale + origin.col(j). Throws
// mimic::Error when the shapes do not fit (rows of the layout, origin dims x X's columns).
void denormalise(const Layout& layout, Eigen::MatrixXd& X, const NormaliseTransform& transform);

// The whole recipe: missing fraction check, gap filling, resampling, normalisation. Data problems
// come back as a reason (never thrown); a bad configuration throws mimic::Error.
Prepared prepare(const Layout& layout, std::span<const Frame> frames, const PrepareConfig& config,
                 std::string label = {});

// prepare() for callers that want an exception: throws mimic::Error "<reason>: <message>".
Sequence prepare_or_throw(const Layout& layout, std::span<const Frame> frames,
                          const PrepareConfig& config, std::string label = {});

}  // namespace mimic
