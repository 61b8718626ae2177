// Marker registration without hand work (`mimic markers suggest`, and the studio's API): finds
// the figure's markers in one frame or, better, in a short clip, and proposes a marker profile
// that markertrack uses as it is.
//
// How (docs/elements.md, "Registering markers"):
//  1. Candidates: in every frame, compact colourful blobs (disc-like, of about a marker's size)
//     are found by growing regions of similar colour from local chroma peaks, whatever the colour
//     (also pale, low-saturation ones); big regions, stripes and specks are not candidates.
//  2. From a clip, candidates are followed over time. The camera's own motion is taken out (the
//     median motion of the scene); what stays put is clutter, what comes and goes is a
//     distractor, what moves with the figure and is there most of the time is a marker.
//  3. Colours: the markers' own pixels decide the windows; two markers whose colours differ get
//     windows split between them, markers of indistinguishable colour share one window.
//  4. Names: with a layout, its markers are matched to the candidates through the figure's
//     geometry (bones keep their length while the figure moves and are short, the layout's graph
//     must be respected; left and right by the side of the image the figure's left and right limbs
//     are on, the figure facing the camera unless told otherwise), and the profile carries the
//     layout's bones. With a marker count, the best candidates are kept, named marker1..N top to
//     bottom. With neither, every marker-like candidate is kept.
#pragma once

#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

#include "core/marker_profile.hpp"
#include "core/markers.hpp"

namespace mimic {

struct SuggestOptions {
  double min_saturation = 0.12;  // a marker pixel is at least this saturated ...
  double min_value = 0.2;        // ... and this bright
  double min_radius = 2.5;       // marker radius limits, pixels
  double max_radius = 40;
  std::optional<Layout> layout;  // name the markers after this layout and keep its bones
  std::size_t markers = 0;       // else keep this many markers (0 = every marker-like candidate)
  bool facing_camera = true;     // the figure faces the camera: its right side at smaller x
};

struct SuggestedMarker {
  std::string name;
  double x = 0, y = 0;        // centre in the first frame it was seen, continuous pixel coords
  double radius = 0;          // px
  double hue = 0, sat = 0, val = 0;  // its colour (median of its pixels)
  double presence = 1;        // fraction of the clip's frames it was found in
  double motion = 0;          // its own motion over the clip (camera motion taken out), px
};

// What was seen but not kept, for the report.
struct SuggestRejected {
  double x = 0, y = 0, radius = 0, hue = 0, sat = 0;
  std::string why;  // "still (clutter)", "comes and goes", "not part of the figure", ...
};

struct Suggestion {
  MarkerProfile profile;                 // markers in the order of `markers`
  std::vector<SuggestedMarker> markers;  // the same order
  std::vector<SuggestRejected> rejected;
  int hue_clusters = 0;                  // distinct colour windows in the profile
  std::size_t frames = 0;                // frames looked at
  std::vector<std::string> notes;        // readable remarks (e.g. markers matched by colour)
};

// One frame of the figure (8-bit BGR). Without motion nothing tells clutter from markers, so a
// clip is better. Throws mimic::Error when nothing usable is found, or when a layout or a count
// asks for more markers than were found (the message says how many were found).
Suggestion suggest_profile(const cv::Mat& bgr, const SuggestOptions& options = {});
// A short clip (8-bit BGR frames, e.g. 1-3 s) in which the figure moves.
Suggestion suggest_profile(const std::vector<cv::Mat>& clip, const SuggestOptions& options = {});

}  // namespace mimic
