// The detector (core/marker_detect.hpp) on development takes of the capture benchmark
// (core/capture_scene.hpp: MSR Action3D training subjects drawn as marker videos, every condition
// at once), with the profile a careful user writes (capture::take_profile). Each test replays the
// stretch of a take in which a failure was found and checks the reports against the scene's truth.
// Held-out takes are never used here.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <string>

#include "core/capture_scene.hpp"
#include "core/capture_score.hpp"
#include "core/marker_detect.hpp"
#include "core_test_support.hpp"

using namespace mimic;
using namespace mimic::capture;

namespace {

const std::string& kDir = core_test::msr_action3d_dir;

// A development take by name (bench_capture --split dev --per-subject 6 lists them).
TakeSpec dev_take(const std::string& name, const Conditions& c, std::size_t frames) {
  for (TakeSpec s : benchmark_takes(kDir, Split::Development, 6, c))
    if (s.name() == name) {
      s.max_frames = frames;
      return s;
    }
  ADD_FAILURE() << "no development take " << name;
  return {};
}

struct Replay {
  Score score;  // of the frames from `from` on
  // Per layout marker, from `from` on: frames visible, frames found at its own place, frames
  // reported while hidden, frames reported away from its own place.
  std::vector<int> visible, found, hidden_reported, elsewhere;
  // Per frame from `from` on: markers reported at another marker's place (their names).
  std::vector<std::string> swapped;
  std::string first_swaps() const {
    std::string s;
    for (std::size_t i = 0; i < swapped.size() && i < 3; ++i) s += swapped[i] + "; ";
    return s;
  }
};

// Runs the detector over the take from frame `start` (0: the whole take; tracking needs its past,
// a later start acquires the markers afresh there) and scores the frames from `from` on against
// the truth. The detector is told how many frame intervals passed
// since the previous frame (n + 1 after n dropped frames), as a camera's timestamps tell
// markertrack.
Replay replay(const TakeSpec& spec, std::size_t from, std::size_t start = 0) {
  const Take take(spec, kDir);
  MarkerDetector det(take_profile(take));
  const Layout& layout = capture::layout();
  Scorer scorer;
  Replay out;
  out.visible.assign(layout.size(), 0);
  out.found.assign(layout.size(), 0);
  out.hidden_reported.assign(layout.size(), 0);
  out.elsewhere.assign(layout.size(), 0);
  cv::Mat bgr;
  for (std::size_t i = start; i < take.frames(); ++i) {
    const FrameTruth t = take.render(i, bgr);
    const auto& res =
        det.detect(packed_view(PixelFormat::BGR, bgr.data, bgr.cols, bgr.rows, int(bgr.step)),
                   1.0 + t.dropped_before);
    if (i < from) continue;
    Frame f(layout.size());
    for (std::size_t k = 0; k < res.size(); ++k) {
      const auto li = layout.index_of(det.profile().markers[k].name);
      const MarkerTruth& own = t.markers[*li];
      out.visible[*li] += own.visible;
      if (!res[k].visible) continue;
      out.hidden_reported[*li] += !own.visible;
      f.markers[*li] = Marker::at(res[k].x, res[k].y);
      if (std::hypot(res[k].x - own.x, res[k].y - own.y) <= std::max(2.5, 0.75 * own.radius)) {
        out.found[*li] += own.visible;
        continue;
      }
      ++out.elsewhere[*li];
      for (std::size_t j = 0; j < t.markers.size(); ++j)
        if (j != *li && std::hypot(res[k].x - t.markers[j].x, res[k].y - t.markers[j].y) <=
                            std::max(2.5, 0.75 * t.markers[j].radius))
          out.swapped.push_back("frame " + std::to_string(i) + " " + layout.names()[*li] + " at " +
                                layout.names()[j]);
    }
    scorer.frame(t, f);
  }
  out.score = scorer.score();
  return out;
}

// No swaps, and both knees (one colour) found at their own places whenever visible.
void expect_knees_kept(const Replay& r) {
  EXPECT_TRUE(r.swapped.empty()) << r.swapped.size() << " swapped: " << r.first_swaps();
  EXPECT_EQ(r.score.swaps, 0) << r.score.summary();
  for (const char* knee : {"l_knee", "r_knee"}) {
    const std::size_t k = *capture::layout().index_of(knee);
    EXPECT_GT(r.visible[k], 15) << knee;
    EXPECT_EQ(r.found[k], r.visible[k]) << knee << " found at its place";
  }
}

}  // namespace

// DEV s05 (a01 a18 a13, seed 1055), every condition: the camera is bumped by ~60 px before frame
// 46. Half of that jump went into the markers' velocities, so in the next frame both knees (one
// colour, 40 px apart, the bump along the line between them) were predicted 30 px off, each
// nearer the other's blob: they swapped and stayed swapped for the rest of the take (316 swaps).
TEST(TrackCapture, ACameraBumpIsNotTheMarkersVelocity) {
  NEED_CAPTURE_DATA();
  const TakeSpec spec = dev_take("s05-a01-a18-a13-seed1055", Conditions::all(), 62);
  const Take probe(spec, kDir);
  ASSERT_TRUE(probe.truth(46).bump) << "the take's bump moved";
  const Replay r = replay(spec, 40);
  expect_knees_kept(r);
}

// DEV s07 (a19 a02 a01, seed 1073), every condition: the left shoulder passes in front of
// clutter of its own colour (a striped curtain, a poster's edge); its blob ran into it, was
// oversize and given up, and the marker was reported missing in 11 of frames 80-97 while fully
// seen. Its disc is now cut out of the region.
TEST(TrackCapture, AMarkerInFrontOfClutterOfItsColourIsCutOutOfIt) {
  NEED_CAPTURE_DATA();
  const Replay r = replay(dev_take("s07-a19-a02-a01-seed1073", Conditions::all(), 98), 80);
  const std::size_t k = *capture::layout().index_of("l_shoulder");
  EXPECT_GE(r.visible[k], 15);
  EXPECT_GE(r.found[k], r.visible[k] - 1) << "l_shoulder found at its place";
  EXPECT_EQ(r.score.swaps, 0) << r.score.summary();
  EXPECT_EQ(r.score.hidden_reported, 0) << r.score.summary();
}

// DEV s01 (a09 a20 a14, seed 1014), every condition: the right wrist moves over a striped curtain
// of its own colour; whatever probe hits it, the fill runs into the stripes. Without the disc cut
// out of them the wrist was reported on the stripes (frames 82-87) or missing.
TEST(TrackCapture, AMarkerOnStripesOfItsColourIsItsDiscNotTheStripes) {
  NEED_CAPTURE_DATA();
  const Replay r = replay(dev_take("s01-a09-a20-a14-seed1014", Conditions::all(), 89), 80);
  const std::size_t k = *capture::layout().index_of("r_wrist");
  EXPECT_GE(r.visible[k], 8);
  EXPECT_GE(r.found[k], r.visible[k] - 1) << "r_wrist found at its place";
  EXPECT_EQ(r.score.swaps, 0) << r.score.summary();
}

// DEV s01 (a11 a05 a20, seed 1015), dropped frames only: 4 frames are dropped before frame 223
// while the legs cross (the left knee moves 26 px left, the right one 15 px right and 30 px
// down). Expected one frame along their motion, each knee was nearer the other's blob: they
// swapped and stayed swapped for the rest of the take (122 swaps). Told by the timestamps that
// five frame intervals passed, the detector expects them five frames along.
TEST(TrackCapture, DroppedFramesMoveTheMarkersThatManyFramesAlong) {
  NEED_CAPTURE_DATA();
  Conditions c = Conditions::none();
  c.drops = true;
  const TakeSpec spec = dev_take("s01-a11-a05-a20-seed1015", c, 236);
  const Take probe(spec, kDir);
  ASSERT_EQ(probe.truth(223).dropped_before, 4) << "the take's drop moved";
  const Replay r = replay(spec, 215);
  expect_knees_kept(r);
}

// DEV s03 (a12 a02 a04, seed 1035), every condition: the hip is covered by the arms in the take's
// first frames; its blob shrank below what is reported and the hip, lost, took a clutter disc
// of its colour 90 px away (nothing else of its colour was there). It stayed on that disc for the
// rest of the take, reported while hidden in 55 frames. A tracked marker being covered now keeps
// its own shrinking disc (reported missing) instead of looking elsewhere.
TEST(TrackCapture, AMarkerBeingCoveredKeepsItsShrinkingDisc) {
  NEED_CAPTURE_DATA();
  const Replay r = replay(dev_take("s03-a12-a02-a04-seed1035", Conditions::all(), 40), 0);
  const std::size_t k = *capture::layout().index_of("hip");
  EXPECT_GE(r.visible[k], 20);
  EXPECT_GE(r.found[k], r.visible[k] - 2) << "hip found at its place";
  EXPECT_EQ(r.hidden_reported[k], 0) << "hip reported while hidden";
  EXPECT_EQ(r.score.hidden_reported, 0) << r.score.summary();
  EXPECT_EQ(r.score.swaps, 0) << r.score.summary();
}

// DEV s03 (a10 a06 a14, seed 1032), every condition: the hip is covered by a hand while a
// distractor of its colour appears beside it (frames 145-152); the hip took the distractor and
// followed it away, reported while hidden. (Tracking starts at frame 110, 35 frames before.)
TEST(TrackCapture, ACoveredMarkerDoesNotJumpOntoADistractorBesideIt) {
  NEED_CAPTURE_DATA();
  const Replay r = replay(dev_take("s03-a10-a06-a14-seed1032", Conditions::all(), 158), 140, 110);
  const std::size_t k = *capture::layout().index_of("hip");
  EXPECT_GE(r.visible[k], 4);
  EXPECT_GE(r.found[k], r.visible[k] - 1) << "hip found at its place";
  EXPECT_EQ(r.hidden_reported[k], 0) << "hip reported while hidden; " << r.score.summary();
}

// DEV s01 (a09 a20 a14, seed 1014), every condition: the right wrist, over a striped curtain of
// its colour, is lost at frame 14 and took a blob of the stripes beside it, which had been there
// (followed as a stray) while the wrist was tracked; it was reported on the stripes in every
// frame to 28. A marker just lost no longer takes a blob that was a stray before it was lost.
// (It is still missed on the stripes in about half of these frames: "What still fails" in
// docs/benchmarks.md.)
TEST(TrackCapture, AMarkerJustLostDoesNotTakeClutterThatWasThereBeside) {
  NEED_CAPTURE_DATA();
  const Replay r = replay(dev_take("s01-a09-a20-a14-seed1014", Conditions::all(), 29), 10);
  const std::size_t k = *capture::layout().index_of("r_wrist");
  EXPECT_GE(r.visible[k], 15);
  EXPECT_EQ(r.elsewhere[k], 0) << "r_wrist reported away from its place";
  EXPECT_GE(r.found[k], 5) << "r_wrist found at its place";
  EXPECT_EQ(r.score.swaps, 0) << r.score.summary();
}

// DEV s05 (a13 a11 a09, seed 1054), every condition: in frames 70-85 both wrists and the left
// elbow, fully seen, move 20-47 px a frame; motion blur smears each into a streak whose fitted
// circle and paler core put its seen fraction under 0.6, although the streak holds the colour of
// the whole disc, so they were reported missing (11 of their visible frames in 66-88). A blob
// with the weight of the whole disc, where its bone neighbours place it, is now reported.
TEST(TrackCapture, AMarkerSmearedByMotionBlurIsStillSeenWhole) {
  NEED_CAPTURE_DATA();
  const Replay r = replay(dev_take("s05-a13-a11-a09-seed1054", Conditions::all(), 89), 66);
  int visible = 0, found = 0;
  for (const char* name : {"l_wrist", "r_wrist", "l_elbow"}) {
    const std::size_t k = *capture::layout().index_of(name);
    visible += r.visible[k], found += r.found[k];
    EXPECT_EQ(r.elsewhere[k], 0) << name << " reported away from its place";
  }
  EXPECT_GE(visible, 60);
  EXPECT_LE(visible - found, 7) << "wrists and left elbow missed while visible";
  EXPECT_EQ(r.score.hidden_reported, 0) << r.score.summary();
  EXPECT_EQ(r.score.swaps, 0) << r.score.summary();
}
