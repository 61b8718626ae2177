// Scoring markertrack's results against the humanoid figure's ground truth (shared by the core
// and element tests).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

#include "core/markers.hpp"

namespace track_test {

struct Score {
  long visible = 0, found = 0, hidden = 0, hidden_reported = 0, swaps = 0;
  double err_sum = 0, err_max = 0;
  double mean_error() const { return found ? err_sum / double(found) : 0; }
  double found_rate() const { return visible ? double(found) / double(visible) : 1; }
  std::string str() const {
    char b[256];
    std::snprintf(b, sizeof b,
                  "visible %ld found %.3f%% mean error %.3f px (max %.2f), hidden %ld reported "
                  "%ld, swaps %ld",
                  visible, 100 * found_rate(), mean_error(), err_max, hidden, hidden_reported,
                  swaps);
    return b;
  }
};

// `scale` maps truth coordinates into the frame the results are in (videoscale). A marker
// reported farther than swap_px from its own truth counts as an identity swap / wrong blob.
inline void compare(const mimic::Frame& truth, const mimic::Frame& found, Score& s,
                    double swap_px = 4.0, double sx = 1.0, double sy = 1.0) {
  for (std::size_t k = 0; k < truth.markers.size(); ++k) {
    const mimic::Marker& t = truth.markers[k];
    const mimic::Marker r = k < found.markers.size() ? found.markers[k] : mimic::Marker{};
    if (!t.visible) {
      ++s.hidden;
      if (r.visible) ++s.hidden_reported;
      continue;
    }
    ++s.visible;
    if (!r.visible) continue;
    const double e = std::hypot(r.p[0] - t.p[0] * sx, r.p[1] - t.p[1] * sy);
    if (e > swap_px) {
      ++s.swaps;
      continue;
    }
    ++s.found;
    s.err_sum += e;
    s.err_max = std::max(s.err_max, e);
  }
}

}  // namespace track_test
