// The capture benchmark's scenes (core/capture_scene.hpp): the truth agrees with the pixels, the
// conditions are there as documented, everything is reproducible.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <opencv2/imgproc.hpp>

#include "base/error.hpp"
#include "core/capture_scene.hpp"
#include "core_test_support.hpp"

using namespace mimic;
using namespace mimic::capture;

namespace {

const std::string& kDir = core_test::msr_action3d_dir;

TakeSpec spec(const Conditions& c, std::size_t frames = 90) {
  TakeSpec s;
  s.subject = 1;
  s.actions = {12, 10};  // side boxing (a forearm crosses the body), hand clap
  s.seed = 77;
  s.conditions = c;
  s.max_frames = frames;
  return s;
}

// Pixels of marker k's colour (hue within 6 degrees, saturation within 0.12) in its disc: their
// count and centroid.
struct Seen {
  double n = 0, x = 0, y = 0;
};
Seen marker_pixels(const cv::Mat& bgr, const MarkerTruth& m, const SuitMarker& s) {
  cv::Mat f, hsv;
  bgr.convertTo(f, CV_32FC3, 1.0 / 255);
  cv::cvtColor(f, hsv, cv::COLOR_BGR2HSV);
  Seen out;
  const int r = int(std::ceil(m.radius)) + 1;
  for (int y = int(m.y) - r; y <= int(m.y) + r; ++y)
    for (int x = int(m.x) - r; x <= int(m.x) + r; ++x) {
      if (x < 0 || y < 0 || x >= bgr.cols || y >= bgr.rows) continue;
      if (std::hypot(x + 0.5 - m.x, y + 0.5 - m.y) > m.radius - 0.7) continue;
      const cv::Vec3f p = hsv.at<cv::Vec3f>(y, x);
      double dh = std::fabs(p[0] - s.hue);
      dh = std::min(dh, 360 - dh);
      if (dh > 6 || std::fabs(p[1] - s.sat) > 0.12) continue;
      out.n += 1, out.x += x + 0.5, out.y += y + 0.5;
    }
  if (out.n > 0) out.x /= out.n, out.y /= out.n;
  return out;
}

}  // namespace

TEST(CaptureScene, SuitHasTheHardColours) {
  const auto& s = suit();
  ASSERT_EQ(s.size(), kMarkerCount);
  int close_pairs = 0, pale = 0, shared = 0;
  for (std::size_t a = 0; a < s.size(); ++a) {
    if (s[a].sat < 0.35) ++pale;
    for (std::size_t b = a + 1; b < s.size(); ++b) {
      double d = std::fabs(s[a].hue - s[b].hue);
      d = std::min(d, 360 - d);
      if (d == 0 && s[a].sat == s[b].sat) ++shared;
      if (d >= 10 && d <= 15 && (s[a].sat >= 0.5) == (s[b].sat >= 0.5)) ++close_pairs;
    }
  }
  EXPECT_GE(close_pairs, 4);
  EXPECT_EQ(pale, 1);
  EXPECT_EQ(shared, 1);
  EXPECT_EQ(layout().bones().size(), 12u);
  // The true profile keeps different colours apart.
  EXPECT_TRUE(suit_profile().warnings.empty());
  EXPECT_TRUE(window_overlaps(suit_profile().markers).empty());
}

TEST(CaptureScene, ConditionNamesRoundTrip) {
  EXPECT_EQ(Conditions::all().name(), "all");
  EXPECT_EQ(Conditions::none().name(), "none");
  EXPECT_EQ(Conditions::parse("clutter+noise").name(), "clutter+noise");
  EXPECT_EQ(Conditions::parse(Conditions::all().name()).name(), "all");
  EXPECT_THROW(Conditions::parse("clutter+fog"), Error);
}

TEST(CaptureScene, TruthIsWhereTheMarkersAreDrawn) {
  NEED_CAPTURE_DATA();
  const Take take(spec(Conditions::parse("occlusion")), kDir);
  ASSERT_GT(take.frames(), 40u);
  cv::Mat bgr;
  int checked = 0, hidden_checked = 0;
  for (std::size_t i = 0; i < take.frames(); i += 3) {
    const FrameTruth t = take.render(i, bgr);
    ASSERT_EQ(t.markers.size(), kMarkerCount);
    for (std::size_t k = 0; k < kMarkerCount; ++k) {
      const MarkerTruth& m = t.markers[k];
      EXPECT_GE(m.radius, 4.0);
      EXPECT_LE(m.radius, 10.0);
      bool alone = true;
      for (std::size_t j = 0; j < kMarkerCount; ++j)
        if (j != k && std::hypot(t.markers[j].x - m.x, t.markers[j].y - m.y) <
                          m.radius + t.markers[j].radius + 2)
          alone = false;
      const Seen s = marker_pixels(bgr, m, suit()[k]);
      const double area = 3.14159 * (m.radius - 0.7) * (m.radius - 0.7);
      if (m.seen >= 0.999 && alone) {
        // Fully seen: its colour fills the disc, centred on the truth. The highlight of a ball
        // is not the marker's colour, hence the margin.
        EXPECT_GT(s.n, 0.7 * area) << take.spec().name() << " frame " << i << " " << suit()[k].name;
        EXPECT_NEAR(s.x, m.x, 0.6) << i << " " << suit()[k].name;
        EXPECT_NEAR(s.y, m.y, 0.6) << i << " " << suit()[k].name;
        ++checked;
      } else if (m.seen < 0.2 && alone) {
        EXPECT_LT(s.n, 0.35 * area) << i << " " << suit()[k].name << " seen " << m.seen;
        ++hidden_checked;
      }
    }
  }
  EXPECT_GT(checked, 100);
  EXPECT_GT(hidden_checked, 0) << "the take should hide some markers behind limbs";
}

TEST(CaptureScene, ConditionsAreThere) {
  NEED_CAPTURE_DATA();
  const Take take(spec(Conditions::all(), 0), kDir);
  int bumps = 0, drops = 0, big_moves = 0;
  double min_r = 1e9, max_r = 0;
  std::size_t distractor_frames = 0;
  for (std::size_t i = 0; i < take.frames(); ++i) {
    const FrameTruth t = take.truth(i);
    bumps += t.bump;
    if (t.dropped_before) {
      ++drops;
      EXPECT_GE(t.dropped_before, 2);
      EXPECT_LE(t.dropped_before, 4);
    }
    if (t.bump) {
      EXPECT_GE(t.max_move, 55.0) << i;
    }
    big_moves += t.max_move >= 60;
    distractor_frames += !t.distractors.empty();
    for (const auto& m : t.markers)
      min_r = std::min(min_r, m.radius), max_r = std::max(max_r, m.radius);
  }
  EXPECT_GE(bumps, 1);
  EXPECT_GE(big_moves, 1);
  EXPECT_GT(distractor_frames, take.frames() / 3);
  EXPECT_GE(min_r, 4.0);
  EXPECT_LE(max_r, 10.0);
  EXPECT_GT(max_r / min_r, 1.15) << "radii change with the figure's size";
  (void)drops;
}

TEST(CaptureScene, ReproducibleInAnyOrder) {
  NEED_CAPTURE_DATA();
  const Take a(spec(Conditions::all(), 20), kDir), b(spec(Conditions::all(), 20), kDir);
  cv::Mat x, y, z;
  a.render(7, x);
  b.render(12, z);
  b.render(7, y);
  EXPECT_EQ(cv::norm(x, y, cv::NORM_INF), 0);
  EXPECT_GT(cv::norm(x, z, cv::NORM_L1), 0);
  TakeSpec other = spec(Conditions::all(), 20);
  other.seed = 78;
  const Take c(other, kDir);
  c.render(7, z);
  EXPECT_GT(cv::norm(x, z, cv::NORM_L1), 0);
}

TEST(CaptureScene, MissingDataIsNamed) {
  TakeSpec s = spec(Conditions::none());
  try {
    Take t(s, "/nonexistent/msr");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/msr"), std::string::npos) << e.what();
  }
}

TEST(CaptureScene, BenchmarkSplitsKeepSubjectsApart) {
  NEED_CAPTURE_DATA();
  const auto dev = benchmark_takes(kDir, Split::Development, 2, Conditions::all());
  const auto held = benchmark_takes(kDir, Split::HeldOut, 2, Conditions::all());
  ASSERT_EQ(dev.size(), 10u);
  ASSERT_EQ(held.size(), 10u);
  for (const auto& t : dev) {
    EXPECT_EQ(t.subject % 2, 1);
    EXPECT_EQ(t.actions.size(), 3u);
    EXPECT_LT(t.seed, 2000u);
  }
  for (const auto& t : held) {
    EXPECT_EQ(t.subject % 2, 0);
    EXPECT_GE(t.seed, 2000u);
  }
}
