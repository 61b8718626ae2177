// Scoring a tracker against the capture benchmark's truth (core/capture_scene.hpp), the way
// docs/benchmarks.md ("Capture benchmark") counts:
//   - a visible marker is FOUND when it is reported within max(2.5 px, 0.75 x its radius) of its
//     true centre; its error is that distance;
//   - a report farther than that is a SWAP when it lies within that distance of another marker
//     of the figure (visible or not), else it is INVENTED (a distractor, clutter, nothing);
//   - a hidden marker (more than half covered, or outside the frame) that is reported anyway is
//     INVENTED too, counted apart as "hidden reported";
//   - a REAPPEARANCE is a marker visible in a frame after being hidden in the previous one, or
//     visible in a frame that follows a camera bump or dropped frames: it is met when the marker
//     is found in that very frame.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "core/capture_scene.hpp"
#include "core/markers.hpp"

namespace mimic::capture {

struct Score {
  long frames = 0;
  long visible = 0, found = 0;
  long swaps = 0, wrong = 0;  // reports of a visible marker at another marker / nowhere
  long hidden = 0, hidden_reported = 0;
  long reappear = 0, reappear_found = 0;
  std::vector<float> errors;  // of the found markers, px

  double found_rate() const { return visible ? double(found) / double(visible) : 1.0; }
  double hidden_rate() const { return hidden ? double(hidden_reported) / double(hidden) : 0.0; }
  double reappear_rate() const {
    return reappear ? double(reappear_found) / double(reappear) : 1.0;
  }
  long invented() const { return wrong + hidden_reported; }
  double mean_error() const;
  double percentile(double q) const;  // of the errors, q in [0, 1]
  void add(const Score& other);
  std::string summary() const;  // one line
};

// The item-2 targets of issue #12: found >= 99.5 %, mean <= 0.3 px, p99 <= 1.5 px, no swaps,
// hidden reported <= 0.1 % of hidden cases, every reappearance met.
struct Targets {
  double found = 0.995, mean = 0.3, p99 = 1.5, hidden = 0.001, reappear = 1.0;
  long swaps = 0;
  // The targets missed, empty when every one is met ("found 99.1 % < 99.5 %; ...").
  std::string missed(const Score& s) const;
};

// Scores one take frame by frame; keeps what it needs from the previous frame.
class Scorer {
 public:
  // `found` in layout order (visible markers with coordinates in pixels of the frame).
  void frame(const FrameTruth& truth, const Frame& found);
  const Score& score() const { return score_; }

 private:
  Score score_;
  std::vector<char> was_visible_;
};

}  // namespace mimic::capture
