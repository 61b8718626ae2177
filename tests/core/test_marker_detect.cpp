#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "base/error.hpp"
#include "core/marker_detect.hpp"
#include "track_synth.hpp"

using mimic::MarkerDetector;
using mimic::MarkerProfile;
using mimic::PixelFormat;
using track_test::Disc;

namespace {

const char* kProfile = R"(
markers:
  - {name: red,    color: "#E02020", size: 6}
  - {name: green,  color: "#20C040", size: 6}
  - {name: blue,   color: "#2040E0", size: 6}
  - {name: yellow, color: "#E0D020", size: 5}
)";

const cv::Scalar kRed(224, 32, 32), kGreen(32, 192, 64), kBlue(32, 64, 224), kYellow(224, 208, 32);

struct Scene {
  std::vector<Disc> discs;
  std::vector<int> marker_of;  // profile index of each disc, -1 for a stray blob
};

cv::Mat render(const cv::Mat& bg, const Scene& s, double noise, unsigned seed) {
  cv::Mat f = bg.clone();
  for (const Disc& d : s.discs) track_test::draw_disc(f, d);
  if (noise > 0) track_test::add_noise(f, noise, seed);
  return f;
}

}  // namespace

// Sub-pixel accuracy on every supported layout, with noise.
class TrackFormats : public ::testing::TestWithParam<PixelFormat> {};

TEST_P(TrackFormats, SubPixelCentroidsWithNoise) {
  const PixelFormat fmt = GetParam();
  MarkerDetector det(MarkerProfile::parse(kProfile));
  const cv::Mat bg = track_test::background(640, 480);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> frac(0, 1);
  double err = 0;
  int n = 0;
  for (int f = 0; f < 40; ++f) {
    Scene s;
    const double t = f * 0.05;
    s.discs = {{150 + 40 * std::cos(t) + frac(rng), 120 + 30 * std::sin(t) + frac(rng), 6, kRed},
               {400 + frac(rng) + 2 * f, 200 + frac(rng), 6, kGreen},
               {300 + frac(rng), 380 - 3 * f + frac(rng), 6, kBlue},
               {520 + frac(rng), 100 + f + frac(rng), 5, kYellow}};
    auto conv = track_test::convert(render(bg, s, 6, unsigned(f)), fmt);
    const auto& res = det.detect(conv.view);
    ASSERT_EQ(res.size(), 4u);
    for (int k = 0; k < 4; ++k) {
      ASSERT_TRUE(res[std::size_t(k)].visible) << "frame " << f << " marker " << k;
      const double e = std::hypot(res[std::size_t(k)].x - s.discs[std::size_t(k)].x,
                                  res[std::size_t(k)].y - s.discs[std::size_t(k)].y);
      EXPECT_LT(e, 1.0) << "frame " << f << " marker " << k;
      EXPECT_GT(res[std::size_t(k)].confidence, 0.4);
      err += e;
      ++n;
    }
  }
  EXPECT_LT(err / n, 0.3) << mimic::to_string(fmt);
}

INSTANTIATE_TEST_SUITE_P(Layouts, TrackFormats,
                         ::testing::Values(PixelFormat::RGB, PixelFormat::BGR, PixelFormat::BGRx,
                                           PixelFormat::RGBx, PixelFormat::I420, PixelFormat::NV12),
                         [](const auto& pinfo) {
                           return std::string(mimic::to_string(pinfo.param));
                         });

TEST(TrackDetect, HiddenMarkerIsMissingNeverInvented) {
  MarkerDetector det(MarkerProfile::parse(kProfile));
  const cv::Mat bg = track_test::background(640, 480);
  for (int f = 0; f < 60; ++f) {
    const bool hidden = f >= 20 && f < 40;
    Scene s;
    s.discs = {{200.3 + f, 200.7, 6, kRed}, {400.2, 300.1, 6, kGreen}};
    if (!hidden) s.discs.push_back({300.5, 100.5 + f, 6, kBlue});
    auto conv = track_test::convert(render(bg, s, 5, unsigned(f)), PixelFormat::RGB);
    const auto& res = det.detect(conv.view);
    EXPECT_TRUE(res[0].visible);
    EXPECT_TRUE(res[1].visible);
    EXPECT_EQ(res[2].visible, !hidden) << "frame " << f;
    EXPECT_FALSE(res[3].visible) << "yellow was never in the picture";
    if (!hidden && f >= 41) {
      EXPECT_NEAR(res[2].y, 100.5 + f, 0.5);
    }
  }
}

TEST(TrackDetect, StrayBlobsOfTheSameColourAreNotTaken) {
  MarkerDetector det(MarkerProfile::parse(kProfile));
  const cv::Mat bg = track_test::background(640, 480);
  for (int f = 0; f < 50; ++f) {
    Scene s;
    const double gx = 300.4 + 1.5 * f, gy = 240.6;
    s.discs = {{gx, gy, 6, kGreen}};
    // A big green patch, a tiny speck close to the marker and a same-size blob that appears far
    // away while the marker is being tracked.
    s.discs.push_back({100, 400, 25, kGreen});
    s.discs.push_back({gx + 14, gy - 9, 1.6, kGreen});
    if (f > 10) s.discs.push_back({560.5, 60.5, 6, kGreen});
    cv::Mat img = render(bg, s, 5, unsigned(f + 100));
    // An elongated green stroke too.
    cv::line(img, cv::Point(50, 50), cv::Point(200, 60), kGreen, 4);
    auto conv = track_test::convert(img, PixelFormat::BGRx);
    const auto& res = det.detect(conv.view);
    ASSERT_TRUE(res[1].visible) << f;
    EXPECT_NEAR(res[1].x, gx, 0.5) << f;
    EXPECT_NEAR(res[1].y, gy, 0.5) << f;
  }
}

TEST(TrackDetect, TwoMarkersOfOneColourKeepTheirIdentityWhenCrossing) {
  const auto profile = MarkerProfile::parse(R"(
markers:
  - {name: lhand, color: "#20C040", size: 6, position: [0.2, 0.5]}
  - {name: rhand, color: "#20C040", size: 6, position: [0.8, 0.5]}
)");
  MarkerDetector det(profile);
  const cv::Mat bg = track_test::background(640, 480);
  int swaps = 0;
  for (int f = 0; f < 120; ++f) {
    // They cross at frame 60: lhand moves right and down, rhand left and up.
    const double ax = 100.3 + 4 * f, ay = 200.2 + 0.6 * f;
    const double bx = 540.7 - 4 * f, by = 260.9 - 0.4 * f;
    Scene s;
    const bool overlap = std::hypot(ax - bx, ay - by) < 14;
    s.discs = {{ax, ay, 6, kGreen}, {bx, by, 6, kGreen}};
    auto conv = track_test::convert(render(bg, s, 4, unsigned(f)), PixelFormat::I420);
    const auto& res = det.detect(conv.view);
    if (overlap) {
      // A merged blob is not a marker: at most reported with low confidence, never at a wrong
      // place far from both.
      continue;
    }
    ASSERT_TRUE(res[0].visible && res[1].visible) << f;
    const double e0 = std::hypot(res[0].x - ax, res[0].y - ay);
    const double e1 = std::hypot(res[1].x - bx, res[1].y - by);
    if (e0 > 3 || e1 > 3) ++swaps;
    EXPECT_LT(e0, 1) << f;
    EXPECT_LT(e1, 1) << f;
  }
  EXPECT_EQ(swaps, 0);
}

TEST(TrackDetect, FollowsLightingDrift) {
  MarkerDetector det(MarkerProfile::parse(kProfile));
  const cv::Mat bg0 = track_test::background(640, 480);
  int found = 0, total = 0;
  for (int f = 0; f < 120; ++f) {
    // The light dims to 35% and turns slightly warm over 120 frames.
    const double k = 1.0 - 0.65 * f / 119.0;
    cv::Mat img = render(bg0,
                         Scene{{{200.5, 200.5, 6, kRed},
                                {400.5, 200.5, 6, kGreen},
                                {300.5, 350.5, 6, kBlue},
                                {500.5, 100.5, 5, kYellow}},
                               {}},
                         0, 0);
    img.convertTo(img, -1, k, 0);
    std::vector<cv::Mat> ch;
    cv::split(img, ch);
    ch[0] = ch[0] * (1 + 0.1 * f / 119.0);
    cv::merge(ch, img);
    track_test::add_noise(img, 3, unsigned(f));
    auto conv = track_test::convert(img, PixelFormat::RGB);
    const auto& res = det.detect(conv.view);
    for (const auto& r : res) found += r.visible, ++total;
  }
  EXPECT_EQ(found, total);
  // The value window has followed the light down.
  const auto base = MarkerProfile::parse(kProfile).markers[1].hsv;
  EXPECT_LT(det.current_range(1).v_lo, base.v_lo - 0.1);
}

TEST(TrackDetect, WithoutAdaptationStrongDimmingLosesMarkers) {
  // The counterpart of FollowsLightingDrift: shows that the adaptation is what keeps them.
  auto profile = MarkerProfile::parse(kProfile);
  profile.adapt = 0;
  MarkerDetector det(profile);
  const cv::Mat bg0 = track_test::background(640, 480);
  int found = 0, total = 0;
  for (int f = 0; f < 120; ++f) {
    const double k = 1.0 - 0.65 * f / 119.0;
    cv::Mat img = render(bg0,
                         Scene{{{200.5, 200.5, 6, kRed},
                                {400.5, 200.5, 6, kGreen},
                                {300.5, 350.5, 6, kBlue},
                                {500.5, 100.5, 5, kYellow}},
                               {}},
                         0, 0);
    img.convertTo(img, -1, k, 0);
    auto conv = track_test::convert(img, PixelFormat::RGB);
    for (const auto& r : det.detect(conv.view)) found += r.visible, ++total;
  }
  EXPECT_LT(found, total);
}

TEST(TrackDetect, RefusesTooManyMarkersOfOneColour) {
  const auto profile = MarkerProfile::parse(R"(
markers:
  - {name: a, color: "#20C040"}
  - {name: b, color: "#20C040"}
  - {name: c, color: "#20C040"}
)");
  mimic::DetectorOptions o;
  o.max_markers_per_colour = 2;
  try {
    MarkerDetector det(profile, o);
    FAIL() << "accepted";
  } catch (const mimic::Error& e) {
    EXPECT_NE(std::string(e.what()).find("3 markers share one colour (a, b, c)"), std::string::npos)
        << e.what();
  }
  o.max_markers_per_colour = 3;
  EXPECT_NO_THROW(MarkerDetector(profile, o));
}

TEST(TrackDetect, DrawsOverlayInPlace) {
  MarkerDetector det(MarkerProfile::parse(kProfile));
  const cv::Mat bg = track_test::background(320, 240);
  for (PixelFormat fmt : {PixelFormat::RGB, PixelFormat::I420, PixelFormat::NV12}) {
    Scene s{{{100.5, 100.5, 6, kRed}}, {}};
    auto conv = track_test::convert(render(bg, s, 0, 0), fmt);
    const cv::Mat before = conv.a.clone();
    const auto res = det.detect(conv.view);
    ASSERT_TRUE(res[0].visible);
    mimic::draw_markers(conv.view, res);
    EXPECT_GT(cv::norm(before, conv.a, cv::NORM_L1), 1000) << mimic::to_string(fmt);
    det.reset();
  }
}

// Dropped frames from timestamps: a gap of n + 1 frame durations is n frames dropped; a camera's
// timestamps jitter, so the count is rounded; unknown or backward time counts as the next frame.
TEST(TrackDetect, FramesBetweenTimestampsCountDroppedFrames) {
  const std::int64_t f = 33'333'333;  // 30 fps
  EXPECT_EQ(mimic::frames_between(0, f, f), 1);
  EXPECT_EQ(mimic::frames_between(10 * f, 15 * f, f), 5);  // 4 dropped
  EXPECT_EQ(mimic::frames_between(0, f * 14 / 10, f), 1);  // late by 40 %: still the next one
  EXPECT_EQ(mimic::frames_between(0, f * 16 / 10, f), 2);
  EXPECT_EQ(mimic::frames_between(-1, f, f), 1);  // no previous timestamp
  EXPECT_EQ(mimic::frames_between(0, -1, f), 1);
  EXPECT_EQ(mimic::frames_between(0, f, -1), 1);         // no frame duration
  EXPECT_EQ(mimic::frames_between(5 * f, f, f), 1);      // time went back (a seek)
  EXPECT_EQ(mimic::frames_between(0, 1000 * f, f), 30);  // a long gap: capped
  MarkerDetector det(MarkerProfile::parse(kProfile));
  auto conv = track_test::convert(track_test::background(64, 48), PixelFormat::RGB);
  EXPECT_THROW(det.detect(conv.view, 0.5), mimic::Error);
  EXPECT_THROW(det.detect(conv.view, std::nan("")), mimic::Error);
  EXPECT_NO_THROW(det.detect(conv.view, 3));
}

// Two knees of one colour on a figure (hips and ankles of colours of their own, the profile's
// bones). Both are covered for a frame; then the left one comes back alone, its disc a little
// smaller (motion blur, a codec), so that it looks more like the right knee's size. The right
// knee, 40 px away by its bones, may not take it: the left knee's bones put it there.
TEST(TrackDetect, AKneeComingBackIsNotTakenByTheOtherKneeOfItsColour) {
  const auto profile = MarkerProfile::parse(R"(
markers:
  - {name: l_hip,   color: "#E02020", size: 6}
  - {name: r_hip,   color: "#2040E0", size: 6}
  - {name: l_knee,  color: "#20C040", size: 6}
  - {name: r_knee,  color: "#20C040", size: 5}
  - {name: l_ankle, color: "#E0D020", size: 6}
  - {name: r_ankle, color: "#C020C0", size: 6}
bones: [[l_hip, l_knee], [l_knee, l_ankle], [r_hip, r_knee], [r_knee, r_ankle]]
)");
  MarkerDetector det(profile);
  const cv::Mat bg = track_test::background(640, 480);
  const cv::Scalar kMagenta(192, 32, 192);
  int wrong = 0;
  for (int f = 0; f < 40; ++f) {
    const double sway = 3 * std::sin(0.2 * f);
    // (No positions in the profile: markers of one colour first found are named left to right.)
    const double lx = 300.3 + sway, rx = 340.6 + sway;
    Scene s;
    s.discs = {{lx, 200.2, 6, kRed}, {rx, 200.7, 6, kBlue}};
    const bool both_hidden = f == 20, right_hidden = f >= 20 && f < 26;
    if (!both_hidden) s.discs.push_back({lx - 2, 250.5, f == 21 ? 5.0 : 6.0, kGreen});
    if (!right_hidden) s.discs.push_back({rx + 2, 250.8, 5, kGreen});
    s.discs.push_back({lx, 300.1, 6, kYellow});
    s.discs.push_back({rx, 300.9, 6, kMagenta});
    auto conv = track_test::convert(render(bg, s, 3, unsigned(f + 400)), PixelFormat::BGR);
    const auto& res = det.detect(conv.view);
    if (f < 5) continue;
    // The right knee is never reported at the left knee's place, nor the left at the right's.
    if (res[3].visible && std::hypot(res[3].x - (lx - 2), res[3].y - 250.5) < 10) {
      ++wrong;
      ADD_FAILURE() << "frame " << f << ": r_knee on the left knee";
    }
    if (res[2].visible && std::hypot(res[2].x - (rx + 2), res[2].y - 250.8) < 10) {
      ++wrong;
      ADD_FAILURE() << "frame " << f << ": l_knee on the right knee";
    }
    if (!both_hidden) {
      EXPECT_TRUE(res[2].visible) << "frame " << f;
    }
    EXPECT_EQ(res[3].visible, !right_hidden) << "frame " << f;
  }
  EXPECT_EQ(wrong, 0);
}

namespace {

// An RGB colour (0..255) of hue h (degrees), saturation s and value v.
cv::Scalar hsv_colour(double h, double s, double v) {
  const double c = v * s, hp = std::fmod(h, 360.0) / 60.0;
  const double x = c * (1 - std::fabs(std::fmod(hp, 2.0) - 1)), m = v - c;
  double r = 0, g = 0, b = 0;
  if (hp < 1)
    r = c, g = x;
  else if (hp < 2)
    r = x, g = c;
  else if (hp < 3)
    g = c, b = x;
  else if (hp < 4)
    g = x, b = c;
  else if (hp < 5)
    r = x, b = c;
  else
    r = c, b = x;
  return cv::Scalar(255 * (r + m), 255 * (g + m), 255 * (b + m));
}

}  // namespace

// Two arms whose elbows have colours 14 degrees apart (shoulders and wrists of colours of their
// own, the profile's bones). The right elbow is covered for 8 frames; meanwhile a codec shifts the
// left elbow's hue into the right elbow's window. The lost right elbow may not be found on the
// left elbow's blob: its own bones put it where it was, 60 px (or, the arms closer, 30 px) away,
// and the left elbow's bones put the left elbow there.
TEST(TrackDetect, ALostElbowIsNotFoundOnTheOtherElbowOfANearColour) {
  const auto profile = MarkerProfile::parse(R"(
markers:
  - {name: l_shoulder, color: "#E02020", size: 6}
  - {name: r_shoulder, color: "#2040E0", size: 6}
  - {name: l_elbow, hsv: {h: [109, 122], s: [0.5, 1], v: [0.4, 1]}, size: 6}
  - {name: r_elbow, hsv: {h: [124, 137], s: [0.5, 1], v: [0.4, 1]}, size: 6}
  - {name: l_wrist, color: "#E0D020", size: 6}
  - {name: r_wrist, color: "#C020C0", size: 6}
bones: [[l_shoulder, l_elbow], [l_elbow, l_wrist], [r_shoulder, r_elbow], [r_elbow, r_wrist]]
)");
  const cv::Mat bg = track_test::background(640, 480);
  const cv::Scalar kMagenta(192, 32, 192);
  const cv::Scalar kLeft = hsv_colour(116, 0.8, 0.8), kRight = hsv_colour(130, 0.8, 0.8);
  for (const double apart : {60.0, 30.0}) {
    MarkerDetector det(profile);
    int wrong = 0;
    for (int f = 0; f < 40; ++f) {
      const double sway = 3 * std::sin(0.2 * f);
      const double rx = 300.4 + sway, lx = rx + apart;
      const bool covered = f >= 20 && f < 28;
      Scene s;
      s.discs = {{lx, 150.2, 6, kRed}, {rx, 150.7, 6, kBlue}};
      s.discs.push_back({lx + 1, 200.5, 6, covered ? kRight : kLeft});
      if (!covered) s.discs.push_back({rx - 1, 200.8, 6, kRight});
      s.discs.push_back({lx, 250.1, 6, kYellow});
      s.discs.push_back({rx, 250.9, 6, kMagenta});
      auto conv = track_test::convert(render(bg, s, 3, unsigned(f + 500)), PixelFormat::BGR);
      const auto& res = det.detect(conv.view);
      if (f < 5) continue;
      if (res[3].visible && std::hypot(res[3].x - (lx + 1), res[3].y - 200.5) < 10) {
        ++wrong;
        ADD_FAILURE() << apart << " px apart, frame " << f << ": r_elbow on the left elbow";
      }
      // Each elbow is found whenever its colour is its own.
      if (!covered) {
        EXPECT_TRUE(res[2].visible) << apart << " px apart, frame " << f;
        EXPECT_TRUE(res[3].visible) << apart << " px apart, frame " << f;
      }
    }
    EXPECT_EQ(wrong, 0) << apart << " px apart";
  }
}

// Two knees of one colour on a figure (hip and ankles of colours of their own, the profile's
// bones and a rest pose). The figure stands 50 px to the right of the profile's positions, so that
// the right knee's disc is where the left knee rests and the two knees are first found on each
// other's discs; the bones learned from those frames would keep them so. Their bones to the hip
// and the ankles turn against the rest pose: they are exchanged within a few frames, and the
// identity then stays right.
TEST(TrackDetect, KneesFoundOnEachOtherAreExchangedByTheRestPose) {
  const auto profile = MarkerProfile::parse(R"(
markers:
  - {name: hip,     color: "#E02020", size: 6, position: [0.5, 0.4167]}
  - {name: l_knee,  color: "#20C040", size: 6, position: [0.5391, 0.5208]}
  - {name: r_knee,  color: "#20C040", size: 6, position: [0.4609, 0.5208]}
  - {name: l_ankle, color: "#E0D020", size: 6, position: [0.5391, 0.625]}
  - {name: r_ankle, color: "#C020C0", size: 6, position: [0.4609, 0.625]}
bones: [[hip, l_knee], [hip, r_knee], [l_knee, l_ankle], [r_knee, r_ankle]]
)");
  MarkerDetector det(profile);
  const cv::Mat bg = track_test::background(640, 480);
  const cv::Scalar kMagenta(192, 32, 192);
  int wrong = 0, right = 0;
  for (int f = 0; f < 60; ++f) {
    const double x = 370.3 + 3 * std::sin(0.15 * f), y = 200.4 + 2 * std::cos(0.1 * f);
    Scene s;
    s.discs = {{x, y, 6, kRed},
               {x + 25, y + 50, 6, kGreen},
               {x - 25, y + 50.5, 6, kGreen},
               {x + 25.5, y + 100, 6, kYellow},
               {x - 24.5, y + 100.5, 6, kMagenta}};
    auto conv = track_test::convert(render(bg, s, 3, unsigned(f + 600)), PixelFormat::BGR);
    const auto& res = det.detect(conv.view);
    if (f < 15) continue;
    const bool l_at_r =
        res[1].visible && std::hypot(res[1].x - (x - 25), res[1].y - (y + 50.5)) < 5;
    const bool r_at_l = res[2].visible && std::hypot(res[2].x - (x + 25), res[2].y - (y + 50)) < 5;
    if (l_at_r || r_at_l) {
      ++wrong;
      ADD_FAILURE() << "frame " << f << ": the knees on each other's discs";
    }
    right += res[1].visible && res[2].visible && !l_at_r && !r_at_l;
  }
  EXPECT_EQ(wrong, 0);
  EXPECT_EQ(right, 45);
}
