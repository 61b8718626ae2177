// The capture benchmark's scenes (docs/benchmarks.md, "Capture benchmark"): real human motion
// from MSR Action3D (W. Li, Z. Zhang, Z. Liu, "Action Recognition Based on A Bag of 3D Points",
// CVPR workshops 2010) drawn as marker videos with the ground truth of every marker in every
// frame.
//
// The look is deliberately unlike humanoidsrc (core/humanoid.hpp) and shares none of its drawing
// code: a person in clothes (tapered limbs with cylindrical shading, a torso, a head with hair,
// hands and feet), 13 markers (shaded balls with a highlight, or flat printed stickers) on a
// room (textured wall and floor), drawn by this file's own anti-aliased signed-distance
// rasteriser. The marker colours are hard on purpose: pairs of hues 10-15 degrees apart, one pale
// low-saturation marker, and the two knees in one colour.
//
// Conditions (each can be switched on alone, or all at once):
//   clutter      rectangles, stripes, speckle texture and still discs in the markers' hues;
//   distractors  round blobs in marker colours that come, wander and go;
//   lighting     gain drift within +-20 %, a drifting colour cast, a light gradient;
//   noise        camera noise (sigma 3-5 levels, brighter pixels noisier);
//   blur         motion blur: exposure 60 % of the frame interval, so it grows with speed;
//   occlusion    body parts drawn in depth order hide markers (off: markers on top of the body);
//   jumps        camera bumps of 60-90 px between two frames;
//   drops        dropped frames (2-4 at a time);
//   shake        a hand-held camera's jitter.
// MJPG and H.264 are applied outside core (the benchmark tool and element tests encode the frames
// with GStreamer).
//
// Truth: every marker's centre (continuous pixel coordinates: pixel (i, j) covers [i, i+1) x [j,
// j+1)) at the middle of the exposure, its radius, the fraction of its disc that is seen (not
// covered by anything nearer, inside the frame) and visibility: seen > 0.5 ("a marker more than
// half covered is not visible"). Everything is deterministic for a seed; frames can be rendered in
// any order.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <opencv2/core.hpp>
#include <string>
#include <string_view>
#include <vector>

#include "core/marker_profile.hpp"
#include "core/markers.hpp"

namespace mimic::capture {

inline constexpr std::size_t kMarkerCount = 13;

// One marker of the suit: the MSR joint it sits on (0-based file order) and its colour.
struct SuitMarker {
  std::string_view name;
  int joint;
  double hue, sat, val;  // degrees, [0, 1], [0, 1]
};
const std::array<SuitMarker, kMarkerCount>& suit();
// The 13 markers with their 12 bones (head-neck, neck-l_shoulder, ...).
const Layout& layout();
// The profile a careful user writes from the suit's true colours: per marker an HSV window
// around its colour (hue windows kept apart), sizes at frame-height 480, the layout's bones, no
// positions.
MarkerProfile suit_profile();

class Take;
// suit_profile() with what a careful user measures on the take's first frame: every marker's size
// and its position (markers hidden there get the position they have, the sizes at frame-height
// 480).
MarkerProfile take_profile(const Take& take);

struct Conditions {
  bool clutter = false;
  bool distractors = false;
  bool lighting = false;
  bool noise = false;
  bool blur = false;
  bool occlusion = false;
  bool jumps = false;
  bool drops = false;
  bool shake = false;
  static Conditions none() { return {}; }
  static Conditions all() { return {true, true, true, true, true, true, true, true, true}; }
  // "clutter+noise", "all", "none".
  std::string name() const;
  // Parses a name (a '+'-list of the names above, "all" or "none"); throws mimic::Error.
  static Conditions parse(std::string_view name);
};

struct TakeSpec {
  int subject = 1;           // MSR subject 1..10
  std::vector<int> actions;  // MSR actions performed one after another (first clean repetition)
  std::uint64_t seed = 1;
  Conditions conditions;
  int width = 640, height = 480;
  double fps = 30;
  std::size_t max_frames = 0;  // 0 = the whole take
  std::string name() const;    // "s02-a10-a12-a17-seed2001"
};

struct MarkerTruth {
  double x = 0, y = 0;   // where the marker is, also when hidden (may be outside the frame)
  double radius = 0;     // px
  double seen = 0;       // fraction of the disc seen
  bool visible = false;  // seen > 0.5
};

struct DistractorTruth {
  double x = 0, y = 0, radius = 0;
  std::size_t colour_of = 0;  // drawn in the colour of this marker
};

struct FrameTruth {
  std::size_t index = 0;
  double time = 0;  // seconds from the start of the take
  std::vector<MarkerTruth> markers;
  std::vector<DistractorTruth> distractors;
  bool bump = false;       // the camera was bumped (60-90 px) just before this frame
  int dropped_before = 0;  // frames dropped just before this one
  double max_move = 0;     // largest move of a marker since the previous frame, px
  // The camera's shift (bumps and shake): a still point of the room drawn at (x, y) in the take's
  // first frame is drawn at (x + camera_x - first camera_x, ...) here.
  double camera_x = 0, camera_y = 0;
  // As a mimic::Frame of the layout: visible markers at their centres, the others missing.
  Frame frame() const;
};

class Take {
 public:
  // Reads the take's MSR skeleton files from `msr_dir`; throws mimic::Error naming what is
  // missing.
  Take(TakeSpec spec, const std::string& msr_dir);
  ~Take();
  Take(Take&&) noexcept;
  Take& operator=(Take&&) noexcept;

  const TakeSpec& spec() const;
  std::size_t frames() const;
  // Renders frame i (8-bit BGR, width x height) and returns its truth.
  FrameTruth render(std::size_t i, cv::Mat& bgr) const;
  // The truth alone (cheap).
  FrameTruth truth(std::size_t i) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// The benchmark's takes. Development takes use the MSR training subjects 1, 3, 5, 7, 9 and seeds
// 1000 + n; held-out takes the test subjects 2, 4, 6, 8, 10 and seeds 2000 + n. Each take
// performs three actions of one subject, one of them with limbs crossing the body (hand clap,
// side boxing, tennis swing, golf swing, draw x, bend, pick up and throw). Throws mimic::Error
// when the data folder cannot be read.
enum class Split { Development, HeldOut };
std::vector<TakeSpec> benchmark_takes(const std::string& msr_dir, Split split, int per_subject,
                                      const Conditions& conditions);

}  // namespace mimic::capture
