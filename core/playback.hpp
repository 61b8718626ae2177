// Behaviour synthesis, part 4: playback-ready output. Resampling a sequence to any frame count or
// rate, and chaining behaviours with smooth transitions from and back to the rest pose whose marker
// speed never exceeds a bound. See docs/synthesis.md ("Playback").
//
// A Sequence's frames are taken as evenly spaced between t_begin and t_end (how seqbuffer produces
// them), so frame j of q sits at normalised time j / (q - 1).
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <string>
#include <vector>

#include "core/markers.hpp"

namespace mimic {

enum class Interpolation {
  kLinear,
  // Monotone piecewise-cubic Hermite (Fritsch-Carlson / PCHIP) per coordinate: C1, passes through
  // every frame and never overshoots between two frames, so a resampled motion stays inside the
  // range the markers actually visited (a robot joint is never asked to go past its data).
  kCubic,
};

// Resamples to `frames` frames over the same normalised time, spanning `duration` seconds
// (t_end = t_begin + duration; a negative duration keeps the sequence's own span). frames >= 1;
// a one-frame sequence is held constant. Throws mimic::Error on an empty or non-finite sequence.
Sequence resample(const Sequence& s, std::size_t frames, double duration = -1.0,
                  Interpolation interpolation = Interpolation::kCubic);

// Resamples to `rate` frames per second over `duration` seconds (negative: the sequence's own span;
// a sequence with t_end == t_begin and several frames is given (q - 1) / rate). The frame count is
// round(duration * rate) + 1, and the span is adjusted to (frames - 1) / rate so the rate is exact.
Sequence resample_at_rate(const Sequence& s, double rate, double duration = -1.0,
                          Interpolation interpolation = Interpolation::kCubic);

// Largest marker speed (coordinate units per second) between consecutive frames at `rate`: the
// Euclidean norm over a marker's dims of its frame-to-frame step, times rate.
double max_marker_speed(const Eigen::MatrixXd& X, int dims, double rate);

enum class TransitionProfile {
  kMinimumJerk,  // s(t) = 10t^3 - 15t^4 + 6t^5: zero velocity and acceleration at both ends; peak
                 // speed 1.875 |d| / T
  kCosine,  // s(t) = (1 - cos(pi t)) / 2: zero velocity at both ends; peak speed (pi/2) |d| / T
};

struct ChainOptions {
  double rate = 30.0;      // output frames per second
  double max_speed = 0.0;  // bound on any marker's speed, units per second (required, > 0)
  int dims = 2;            // coordinates per marker (2 or 3), to measure speeds per marker
  TransitionProfile profile = TransitionProfile::kMinimumJerk;
  double min_transition = 0.2;  // seconds; transitions never go faster than this even when short
  double hold_rest = 0.0;       // seconds held at rest before, between and after behaviours
  bool via_rest = true;         // return to rest between behaviours (false: go straight on)
  // Behaviours whose own motion is faster than max_speed at their native span are slowed down
  // (time-stretched) until they respect it. With false such a behaviour is an error.
  bool stretch_to_speed = true;
  Interpolation interpolation = Interpolation::kCubic;
};

struct ChainSegment {
  enum class Kind { kRest, kTransition, kBehaviour };
  Kind kind = Kind::kRest;
  std::string label;       // the behaviour's label for kBehaviour, else empty
  std::size_t first = 0;   // first frame in the chained sequence
  std::size_t frames = 0;  // frame count
  double stretch = 1.0;    // kBehaviour: how much it was slowed down (1 = native speed)
};

struct ChainResult {
  Sequence sequence;  // rows x frames at options.rate, t_begin = 0, label "A>B>C"
  std::vector<ChainSegment> segments;
};

// Plays `behaviours` one after the other at options.rate, each at its own duration
// (t_end - t_begin; a zero span counts (q - 1) / rate), starting and ending at `rest`, with a
// transition (the profile above, timed so no marker exceeds max_speed) wherever a pose would
// otherwise jump. Every frame-to-frame marker step in the result is <= max_speed / rate.
// Throws mimic::Error on a wrong-sized rest pose or behaviour, a non-finite value or bad options.
ChainResult chain(const Eigen::VectorXd& rest, const std::vector<Sequence>& behaviours,
                  const ChainOptions& options);

// A single transition from pose a to pose b at `rate`, excluding a and including b: frames
// k = 1..N of s(k/N), N the smallest count keeping every marker's speed <= max_speed and the
// duration >= min_duration (N = 0 when a == b and min_duration is 0).
Eigen::MatrixXd transition(const Eigen::VectorXd& a, const Eigen::VectorXd& b, double rate,
                           double max_speed, int dims, TransitionProfile profile,
                           double min_duration = 0.0);

}  // namespace mimic
