// The detector (core/marker_detect.hpp) on a development take of the capture benchmark
// (core/capture_scene.hpp, MSR Action3D training subject 1) after a lossy codec through GStreamer
// (tests/bench/capture_codec.hpp: jpegenc quality=75 ! jpegdec, the benchmark's MJPG), with the
// profile a careful user writes on the raw first frame (capture::take_profile). Held-out takes are
// never used here.
#include <gst/gst.h>
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "../bench/capture_codec.hpp"
#include "../core/core_test_support.hpp"
#include "core/capture_scene.hpp"
#include "core/marker_detect.hpp"
#include "element_test_support.hpp"

using namespace mimic;
using namespace mimic::capture;

namespace {

const bool kInit = (mimic_test::init_gst(), true);

// Per layout marker: frames visible, frames found at its own place, frames reported at another
// visible marker's place (an identity swap, as the benchmark scores it).
struct Counts {
  std::vector<int> visible, found, swapped;
};

Counts through_codec(const std::string& take_name, const std::string& codec, std::size_t frames,
                     Conditions conditions = Conditions::none()) {
  TakeSpec spec;
  bool have = false;
  for (TakeSpec s : benchmark_takes(core_test::msr_action3d_dir, Split::Development, 6, conditions))
    if (s.name() == take_name) spec = s, have = true;
  EXPECT_TRUE(have) << "no development take " << take_name;
  spec.max_frames = frames;
  const Take take(spec, core_test::msr_action3d_dir);
  MarkerDetector det(take_profile(take));
  const Layout& layout = capture::layout();
  Counts c;
  c.visible.assign(layout.size(), 0);
  c.found.assign(layout.size(), 0);
  c.swapped.assign(layout.size(), 0);
  std::vector<FrameTruth> truths;
  capture_test::CodecRoundTrip rt(
      codec, spec.width, spec.height, spec.fps, [&](std::size_t i, const ImageView& v) {
        const FrameTruth& t = truths.at(i);
        const auto& res = det.detect(v, 1.0 + t.dropped_before);
        for (std::size_t k = 0; k < res.size(); ++k) {
          const std::size_t li = *layout.index_of(det.profile().markers[k].name);
          const MarkerTruth& m = t.markers[li];
          if (res[k].visible)
            for (std::size_t j = 0; j < t.markers.size(); ++j) {
              const MarkerTruth& o = t.markers[j];
              if (j != li && o.visible &&
                  std::hypot(res[k].x - o.x, res[k].y - o.y) <= std::max(2.5, 0.75 * o.radius) &&
                  std::hypot(res[k].x - m.x, res[k].y - m.y) > std::max(2.5, 0.75 * m.radius)) {
                ++c.swapped[li];
                break;
              }
            }
          if (!m.visible) continue;
          ++c.visible[li];
          c.found[li] += res[k].visible && std::hypot(res[k].x - m.x, res[k].y - m.y) <=
                                               std::max(2.5, 0.75 * m.radius);
        }
      });
  cv::Mat bgr;
  for (std::size_t i = 0; i < take.frames(); ++i) {
    truths.push_back(take.render(i, bgr));
    rt.push(bgr);
  }
  rt.finish();
  return c;
}

}  // namespace

// DEV s01 (a13 a09 a02, seed 1010), no condition, MJPG (quality 75): the elbows (hues 118 and 128
// degrees, windows +-4 degrees, radius ~4 px) were missed in 11 and 29 of their ~120 visible frames
// out of the first 120. Through 4:2:0 chroma and JPEG's quantisation the hue of a disc that small
// spreads over +-10 degrees and its chroma falls by about a quarter: about 45 % of its pixels
// left the window (bench_capture --pixels), and the blob, about half the disc, was taken for a
// half-covered marker. The windows are now widened by a few degrees where pixels are classified
// (nearer window wins) and a partly seen blob's fraction is measured against the density the
// marker's fully seen blobs have.
TEST(TrackCaptureCodec, SmallMarkersOfCloseHuesHoldThroughMjpg) {
  NEED_CAPTURE_DATA();
  (void)kInit;
  const Counts c = through_codec("s01-a13-a09-a02-seed1010", "mjpg", 120);
  for (const char* name : {"l_elbow", "r_elbow"}) {
    const std::size_t k = *capture::layout().index_of(name);
    EXPECT_GE(c.visible[k], 100) << name;
    EXPECT_GE(c.found[k], c.visible[k] - 6) << name << " found at its place through MJPG";
  }
}

// DEV s01 (a10 a18 a06, seed 1013), every condition, MJPG and H.264 (the benchmark's settings): the
// two knees share one colour and stand ~30 px apart. Through either codec a knee's blob is now
// and then not found (both knees in one frame through H.264, frame 86; the left one in frames
// 46-51 through MJPG); when it came back, the assignment of the colour's blob to the two knees
// went by the blob's size against each knee's (the two differ by a few per cent) and a distance
// term too weak at the whole-frame gate to matter, so the right knee took the left one's blob and
// the two stayed swapped (83 frames through MJPG, 112 through H.264 on main 9d570f6). Now a knee
// being reacquired costs by how far the blob lies from where its own bone neighbours (hip,
// ankle) put it, and the other knee does not take it.
TEST(TrackCaptureCodec, KneesOfOneColourKeepTheirIdentityThroughCodecs) {
  NEED_CAPTURE_DATA();
  (void)kInit;
  for (const char* codec : {"mjpg", "h264"}) {
    const Counts c = through_codec("s01-a10-a18-a06-seed1013", codec, 150, Conditions::all());
    for (const char* name : {"l_knee", "r_knee"}) {
      const std::size_t k = *capture::layout().index_of(name);
      EXPECT_GE(c.visible[k], 140) << name;
      EXPECT_EQ(c.swapped[k], 0) << name << " at the other knee's place through " << codec;
      EXPECT_GE(c.found[k], c.visible[k] - 15) << name << " found at its place through " << codec;
    }
  }
}

// DEV s01 (a13 a09 a02, seed 1010), every condition, H.264 (the benchmark's one-thread encoder):
// at frame 59 the figure changes action, shrinks and moves ~45 px, and every marker is lost. A
// knee was found again first, alone, with no bone neighbour found (the colour's other blob is not
// there through the codec): the right knee, nearer where it was, took the left knee's blob; in the
// next frame the hip was found, the knee was kept as tracked, and from then on the bones (learned
// from that frame) carried the swap (75 and 88 frames on main 54e4027). Now a marker found fewer
// than 3 frames in a row gives its blob to a missing marker of its colour whose bones put that
// one clearly nearer (here the hip's bone to the left knee): the swap lasts the one frame before
// the hip is found.
TEST(TrackCaptureCodec, AKneeFoundAgainAloneKeepsItsIdentityByTheBones) {
  NEED_CAPTURE_DATA();
  (void)kInit;
  const Counts c = through_codec("s01-a13-a09-a02-seed1010", "h264", 150, Conditions::all());
  for (const char* name : {"l_knee", "r_knee"}) {
    const std::size_t k = *capture::layout().index_of(name);
    EXPECT_GE(c.visible[k], 140) << name;
    // At most the one frame in which the knee is found again before any bone neighbour is.
    EXPECT_LE(c.swapped[k], 1) << name << " at the other knee's place through H.264";
  }
}
