// Proposes a marker profile from one frame of the figure at rest (`mimic markers suggest`).
#pragma once

#include <opencv2/core.hpp>
#include <vector>

#include "core/marker_profile.hpp"

namespace mimic {

struct SuggestOptions {
  double min_saturation = 0.45;  // a marker pixel is at least this saturated ...
  double min_value = 0.3;        // ... and this bright
  int min_area = 12;             // blob area limits, pixels
  int max_area = 20000;
  double min_roundness = 0.5;  // area / area of the bounding circle
};

struct SuggestedMarker {
  double x = 0, y = 0;  // centroid, continuous pixel coordinates
  double radius = 0;    // sqrt(area / pi)
  int area = 0;
  double hue = 0;  // mean hue of the blob, degrees
};

struct Suggestion {
  MarkerProfile profile;                 // markers named marker1..N, top to bottom
  std::vector<SuggestedMarker> markers;  // the same order
  int hue_clusters = 0;
};

// `bgr` is an 8-bit 3-channel BGR image. Saturated pixels are grouped by hue (peaks of the
// circular hue histogram); each group's connected, roughly round blobs become markers sharing
// the group's HSV window. Throws mimic::Error when nothing usable is found.
Suggestion suggest_profile(const cv::Mat& bgr, const SuggestOptions& options = {});

}  // namespace mimic
