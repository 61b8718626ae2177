#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <opencv2/imgproc.hpp>
#include <set>

#include "base/error.hpp"
#include "core/humanoid.hpp"

using namespace mimic;
using namespace mimic::humanoid;

namespace {

// Chroma-weighted centroid (continuous coordinates) of one marker's hue near p. An anti-aliased
// edge pixel is a mix a*C + (1-a)*B of the marker colour and an unsaturated body colour, so its
// chroma (max - min) is ~a*255: the weight is the disc's coverage of the pixel.
cv::Point2d chroma_centroid(const cv::Mat& bgr, cv::Point2d p, int hue, double radius) {
  cv::Mat hsv;
  cv::cvtColor(bgr, hsv, cv::COLOR_BGR2HSV);
  double sx = 0, sy = 0, n = 0;
  const int R = int(radius) + 4;
  for (int y = int(p.y) - R; y <= int(p.y) + R; ++y)
    for (int x = int(p.x) - R; x <= int(p.x) + R; ++x) {
      if (x < 0 || y < 0 || x >= bgr.cols || y >= bgr.rows) continue;
      const cv::Vec3b v = hsv.at<cv::Vec3b>(y, x);
      const cv::Vec3b c = bgr.at<cv::Vec3b>(y, x);
      int dh = std::abs(int(v[0]) - hue);
      dh = std::min(dh, 180 - dh);
      const double chroma = std::max({c[0], c[1], c[2]}) - std::min({c[0], c[1], c[2]});
      if (dh <= 8 && chroma > 12) {
        const double w = chroma - 6;  // the body's own chroma is ~5
        sx += w * (x + 0.5);
        sy += w * (y + 0.5);
        n += w;
      }
    }
  return n > 0 ? cv::Point2d(sx / n, sy / n) : cv::Point2d(-1, -1);
}

}  // namespace

TEST(HumanoidMarkers, TableIsConsistentAndSeparableInHue) {
  const Layout& l = layout();
  ASSERT_EQ(l.size(), 11u);
  EXPECT_EQ(l.dims(), 2);
  EXPECT_EQ(l.bones().size(), 10u);
  EXPECT_EQ(l.names_string(),
            "head,neck,r_elbow,r_hand,l_elbow,l_hand,waist,r_knee,r_foot,l_knee,l_foot");
  std::set<int> hues;
  for (const auto& m : kMarkers) {
    cv::Mat px(1, 1, CV_8UC3, cv::Scalar(m.bgr[0], m.bgr[1], m.bgr[2])), hsv;
    cv::cvtColor(px, hsv, cv::COLOR_BGR2HSV);
    const cv::Vec3b v = hsv.at<cv::Vec3b>(0, 0);
    EXPECT_NEAR(v[0], m.hue, 1) << m.name;
    EXPECT_EQ(v[1], 255) << m.name;
    EXPECT_EQ(v[2], 255) << m.name;
    hues.insert(m.hue);
  }
  std::vector<int> h(hues.begin(), hues.end());
  ASSERT_EQ(h.size(), 11u);
  for (std::size_t i = 0; i < h.size(); ++i) {
    const int d = (i + 1 < h.size() ? h[i + 1] : h[0] + 180) - h[i];
    EXPECT_GE(d, 15) << "hues " << h[i] << " too close";
  }
}

TEST(HumanoidBehaviours, ParsesLabelsAndLists) {
  EXPECT_EQ(parse_behaviour("M1"), unsigned(kRightArm));
  EXPECT_EQ(parse_behaviour("M3"), unsigned(kRightArm | kLeftArm));
  EXPECT_EQ(parse_behaviour("M6"), unsigned(kRightLeg | kLeftLeg));
  EXPECT_EQ(parse_behaviour("M2+M5"), unsigned(kLeftArm | kLeftLeg));
  EXPECT_THROW(parse_behaviour("M7"), Error);
  EXPECT_THROW(parse_behaviour("M2+"), Error);
  EXPECT_THROW(parse_behaviour(""), Error);
  EXPECT_EQ(parse_behaviour_list(" M1, M2+M5 ,M6"),
            (std::vector<std::string>{"M1", "M2+M5", "M6"}));
  try {
    parse_behaviour_list("M1,M9");
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("item 2"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("M9"), std::string::npos) << e.what();
  }
  EXPECT_EQ(arm_leg_combinations().size(), 9u);
}

TEST(HumanoidSkeleton, FacesTheCameraAndRaisesTheRightLimbs) {
  const Body b = Body::standard(640, 480);
  const Skeleton rest = pose_skeleton(b, Pose{});
  // Facing the camera: the performer's right is at smaller x.
  EXPECT_LT(rest.markers[kRHand].x, rest.markers[kLHand].x);
  EXPECT_LT(rest.markers[kRFoot].x, rest.markers[kLFoot].x);
  EXPECT_LT(rest.markers[kHead].y, rest.markers[kNeck].y);
  EXPECT_LT(rest.markers[kNeck].y, rest.markers[kWaist].y);
  EXPECT_LT(rest.markers[kWaist].y, rest.markers[kRKnee].y);
  EXPECT_LT(rest.markers[kRKnee].y, rest.markers[kRFoot].y);
  for (const auto& p : rest.markers) {
    EXPECT_GT(p.x, 0);
    EXPECT_LT(p.x, 640);
    EXPECT_GT(p.y, 0);
    EXPECT_LT(p.y, 480);
  }
  Pose m1;
  m1.raise[0] = 1.0;
  const Skeleton up = pose_skeleton(b, m1);
  EXPECT_LT(up.markers[kRHand].y, rest.markers[kHead].y);  // hand above the head
  for (std::size_t k = 0; k < kMarkerCount; ++k) {
    const double moved = cv::norm(up.markers[k] - rest.markers[k]);
    if (k == kRElbow || k == kRHand) {
      EXPECT_GT(moved, 20.0) << kMarkers[k].name;
    } else {
      EXPECT_EQ(moved, 0.0) << kMarkers[k].name;
    }
  }
  Pose m5;
  m5.raise[3] = 1.0;
  const Skeleton leg = pose_skeleton(b, m5);
  EXPECT_LT(leg.markers[kLFoot].y, rest.markers[kLFoot].y - 30.0);
  EXPECT_EQ(leg.markers[kRFoot], rest.markers[kRFoot]);
}

TEST(HumanoidRender, TruthIsTheCentreOfTheDrawnDisc) {
  Renderer r(SceneOptions{640, 480, 0.0, 0.0, 0, 7});
  const Body b = Body::standard(640, 480);
  Pose pose;
  pose.raise = {0.37, 0.81, 0.55, 0.12};  // arbitrary, non-grid positions
  cv::Mat img;
  const Frame truth = r.render(b, pose, std::nullopt, 0, img);
  ASSERT_EQ(img.cols, 640);
  ASSERT_EQ(img.rows, 480);
  ASSERT_EQ(img.type(), CV_8UC3);
  ASSERT_EQ(truth.markers.size(), kMarkerCount);
  const Skeleton s = pose_skeleton(b, pose);
  for (std::size_t k = 0; k < kMarkerCount; ++k) {
    const Marker& m = truth.markers[k];
    ASSERT_TRUE(m.visible) << kMarkers[k].name;
    EXPECT_DOUBLE_EQ(m.confidence, 1.0) << kMarkers[k].name;
    // Sub-pixel: the drawn centre is within 1/32 px of the skeleton's joint, on a 1/16 grid.
    EXPECT_NEAR(m.p[0], s.markers[k].x, 1.0 / 32 + 1e-12);
    EXPECT_NEAR(m.p[1], s.markers[k].y, 1.0 / 32 + 1e-12);
    EXPECT_DOUBLE_EQ(std::fmod((m.p[0] - 0.5) * 16, 1.0), 0.0);
    const cv::Vec3b c = img.at<cv::Vec3b>(int(m.p[1]), int(m.p[0]));
    EXPECT_EQ(c, cv::Vec3b(kMarkers[k].bgr[0], kMarkers[k].bgr[1], kMarkers[k].bgr[2]))
        << kMarkers[k].name;
    const cv::Point2d cen =
        chroma_centroid(img, {m.p[0], m.p[1]}, kMarkers[k].hue, b.marker_radius);
    EXPECT_NEAR(cen.x, m.p[0], 0.05) << kMarkers[k].name;
    EXPECT_NEAR(cen.y, m.p[1], 0.05) << kMarkers[k].name;
  }
}

TEST(HumanoidRender, OccludedMarkersAreNotVisible) {
  Renderer r(SceneOptions{320, 240, 0.0, 0.0, 0, 1});
  const Body b = Body::standard(320, 240);
  const Skeleton s = pose_skeleton(b, Pose{});
  cv::Mat img;
  // Fully covers the right hand.
  const cv::Point2d h = s.markers[kRHand];
  const double R = b.marker_radius;
  Frame t = r.render(b, Pose{}, cv::Rect2d(h.x - 2 * R, h.y - 2 * R, 4 * R, 4 * R), 0, img);
  EXPECT_FALSE(t.markers[kRHand].visible);
  EXPECT_TRUE(std::isnan(t.markers[kRHand].p[0]));
  EXPECT_EQ(t.missing(), 1u);
  // Covers the left 30% of it: still visible, confidence below 1.
  t = r.render(b, Pose{}, cv::Rect2d(h.x - 2 * R, h.y - 2 * R, 1.4 * R, 4 * R), 0, img);
  ASSERT_TRUE(t.markers[kRHand].visible);
  EXPECT_LT(t.markers[kRHand].confidence, 0.9);
  EXPECT_GT(t.markers[kRHand].confidence, 0.55);
  // Covers 70%: not visible.
  t = r.render(b, Pose{}, cv::Rect2d(h.x - 2 * R, h.y - 2 * R, 2.6 * R, 4 * R), 0, img);
  EXPECT_FALSE(t.markers[kRHand].visible);
  // A marker moved out of the image is not visible either.
  Body off = b;
  off.cx = -100;
  t = r.render(off, Pose{}, std::nullopt, 0, img);
  EXPECT_EQ(t.missing(), kMarkerCount);
}

TEST(HumanoidRender, NoiseAndBlurHaveTheRequestedStrength) {
  const Body b = Body::standard(320, 240);
  cv::Mat clean, noisy, blurred;
  Renderer(SceneOptions{320, 240, 0.0, 0.0, 0, 3}).render(b, Pose{}, std::nullopt, 0, clean);
  const Frame t1 =
      Renderer(SceneOptions{320, 240, 6.0, 0.0, 0, 3}).render(b, Pose{}, std::nullopt, 0, noisy);
  cv::Mat d;
  clean.convertTo(d, CV_32F);
  cv::Mat n32;
  noisy.convertTo(n32, CV_32F);
  cv::Scalar mean, sd;
  cv::meanStdDev(n32 - d, mean, sd);
  for (int c = 0; c < 3; ++c) {
    EXPECT_NEAR(sd[c], 6.0, 0.6);  // a little less where 255 or 0 saturate
    EXPECT_NEAR(mean[c], 0.0, 0.3);
  }
  // Another frame: other noise, same strength; the same frame again: the same noise.
  Renderer cam(SceneOptions{320, 240, 6.0, 0.0, 0, 3});
  cv::Mat f1, f1_again, f7;
  cam.render(b, Pose{}, std::nullopt, 1, f1);
  cam.render(b, Pose{}, std::nullopt, 7, f7);
  cam.render(b, Pose{}, std::nullopt, 1, f1_again);
  EXPECT_EQ(cv::norm(f1, f1_again, cv::NORM_INF), 0.0);
  EXPECT_GT(cv::norm(f1, noisy, cv::NORM_L1), 1e5);
  cv::Mat f7_32;
  f7.convertTo(f7_32, CV_32F);
  cv::meanStdDev(f7_32 - d, mean, sd);
  EXPECT_NEAR(sd[0], 6.0, 0.6);
  Renderer(SceneOptions{320, 240, 0.0, 2.0, 0, 3}).render(b, Pose{}, std::nullopt, 0, blurred);
  EXPECT_GT(cv::norm(clean, blurred, cv::NORM_L1), 1000.0);
  // The truth does not depend on the camera.
  const Frame t0 =
      Renderer(SceneOptions{320, 240, 0.0, 0.0, 0, 3}).render(b, Pose{}, std::nullopt, 0, clean);
  for (std::size_t k = 0; k < kMarkerCount; ++k) {
    EXPECT_EQ(t0.markers[k].p[0], t1.markers[k].p[0]);
    EXPECT_EQ(t0.markers[k].p[1], t1.markers[k].p[1]);
  }
}

TEST(HumanoidRender, ClutterAddsMarkerColouredBlobs) {
  const Body b = Body::standard(320, 240);
  auto saturated = [](const cv::Mat& img) {
    cv::Mat hsv, mask;
    cv::cvtColor(img, hsv, cv::COLOR_BGR2HSV);
    cv::inRange(hsv, cv::Scalar(0, 150, 150), cv::Scalar(180, 255, 255), mask);
    return cv::countNonZero(mask);
  };
  cv::Mat plain, busy;
  Renderer(SceneOptions{320, 240, 0.0, 0.0, 0, 5}).render(b, Pose{}, std::nullopt, 0, plain);
  Renderer(SceneOptions{320, 240, 0.0, 0.0, 20, 5}).render(b, Pose{}, std::nullopt, 0, busy);
  EXPECT_GT(saturated(busy), saturated(plain) + 200);
}

TEST(HumanoidPerformer, FollowsTheScheduleWithRestBetween) {
  PerformerOptions o;
  o.behaviours = {"M1", "M2+M5"};
  o.repetitions = 2;
  o.variation = 0.0;
  o.rest_frames = 5;
  o.fps = 30;
  Performer p(o, Body::standard(640, 480));
  EXPECT_EQ(p.performance_frames(1.0), 120);
  std::vector<std::string> labels;
  double peak_r_arm = 0, peak_l_leg = 0;
  while (auto s = p.next()) {
    labels.push_back(s->label);
    if (s->label == "M1") {
      peak_r_arm = std::max(peak_r_arm, s->pose.raise[0]);
      EXPECT_EQ(s->pose.raise[1], 0.0);
      EXPECT_EQ(s->pose.raise[3], 0.0);
    }
    if (s->label == "M2+M5") {
      EXPECT_EQ(s->pose.raise[1], s->pose.raise[3]);
      peak_l_leg = std::max(peak_l_leg, s->pose.raise[3]);
    }
    if (s->label == "rest") {
      EXPECT_EQ(s->pose.raise, (std::array<double, 4>{}));
    }
  }
  ASSERT_EQ(labels.size(), 4u * (5 + 120));
  EXPECT_DOUBLE_EQ(peak_r_arm, 1.0);
  EXPECT_DOUBLE_EQ(peak_l_leg, 1.0);
  std::vector<std::string> runs;
  for (std::size_t i = 0; i < labels.size(); ++i)
    if (i == 0 || labels[i] != labels[i - 1]) runs.push_back(labels[i]);
  EXPECT_EQ(runs, (std::vector<std::string>{"rest", "M1", "rest", "M2+M5", "rest", "M1", "rest",
                                            "M2+M5"}));
  EXPECT_FALSE(p.next().has_value());
}

TEST(HumanoidPerformer, RandomOrderPermutesEveryRoundAndVariationVaries) {
  PerformerOptions o;
  o.random_order = true;
  o.combinations = true;
  o.repetitions = 3;
  o.rest_frames = 0;
  o.duration = 0.5;  // short performances keep the test fast
  o.variation = 0.2;
  o.seed = 42;
  Performer p(o, Body::standard(640, 480));
  std::vector<std::string> order;
  std::set<double> amplitudes, speeds, heights;
  std::string last;
  while (auto s = p.next()) {
    if (s->label != last) {
      order.push_back(s->label);
      amplitudes.insert(s->amplitude);
      speeds.insert(s->speed);
      heights.insert(s->body.height);
    }
    last = s->label;
  }
  // 15 per round (6 + 9 combinations); consecutive equal labels merge, so count by round sets.
  std::multiset<std::string> all(order.begin(), order.end());
  EXPECT_LE(order.size(), 45u);
  EXPECT_GE(order.size(), 40u);
  EXPECT_GT(amplitudes.size(), 30u);
  EXPECT_GT(speeds.size(), 30u);
  EXPECT_GT(heights.size(), 30u);
  for (double a : amplitudes) {
    EXPECT_GE(a, 0.8 - 1e-9);
    EXPECT_LE(a, 1.2 + 1e-9);
  }
  // Not the list order.
  std::vector<std::string> listed = {"M1", "M2", "M3", "M4", "M5", "M6"};
  EXPECT_NE(std::vector<std::string>(order.begin(), order.begin() + 6), listed);
}

TEST(HumanoidPerformer, SameSeedSameStreamOtherSeedOtherStream) {
  auto run = [](std::uint64_t seed) {
    PerformerOptions o;
    o.behaviours = {"M3", "M4"};
    o.duration = 1.0;
    o.rest_frames = 2;
    o.seed = seed;
    o.occlusion = 0.5;
    SceneOptions so{160, 120, 3.0, 0.8, 5, seed};
    Renderer r(so);
    Performer p(o, Body::standard(160, 120));
    std::vector<cv::Mat> imgs;
    std::vector<Frame> truth;
    while (auto s = p.next()) {
      cv::Mat img;
      truth.push_back(r.render(s->body, s->pose, s->occluder, s->frame, img));
      imgs.push_back(img);
    }
    return std::make_pair(imgs, truth);
  };
  const auto a = run(11), b = run(11), c = run(12);
  ASSERT_EQ(a.first.size(), b.first.size());
  for (std::size_t i = 0; i < a.first.size(); ++i) {
    ASSERT_EQ(cv::norm(a.first[i], b.first[i], cv::NORM_INF), 0.0) << "frame " << i;
    for (std::size_t k = 0; k < kMarkerCount; ++k) {
      EXPECT_EQ(a.second[i].markers[k].visible, b.second[i].markers[k].visible);
      if (a.second[i].markers[k].visible) {
        EXPECT_EQ(a.second[i].markers[k].p[0], b.second[i].markers[k].p[0]);
        EXPECT_EQ(a.second[i].markers[k].p[1], b.second[i].markers[k].p[1]);
      }
    }
  }
  bool differs = a.first.size() != c.first.size();
  for (std::size_t i = 0; !differs && i < a.first.size(); ++i)
    differs = cv::norm(a.first[i], c.first[i], cv::NORM_INF) > 0;
  EXPECT_TRUE(differs);
}

TEST(HumanoidPerformer, RefusesBadOptions) {
  const Body b = Body::standard(64, 48);
  PerformerOptions o;
  o.behaviours = {"M1", "X"};
  EXPECT_THROW(Performer(o, b), Error);
  o = {};
  o.variation = 0.9;
  EXPECT_THROW(Performer(o, b), Error);
  o = {};
  o.occlusion = 2;
  EXPECT_THROW(Performer(o, b), Error);
  EXPECT_THROW(Renderer(SceneOptions{8, 8}), Error);
}

TEST(HumanoidRender, OnlyMarkersAreSaturated) {
  // Before camera noise and without clutter, every pixel farther than the disc edge from a marker
  // has chroma <= 12 (anti-aliased edges between grey parts included), so saturation alone
  // separates the markers.
  Renderer r(SceneOptions{320, 240, 0.0, 0.0, 0, 4});
  const Body b = Body::standard(320, 240);
  Pose pose;
  pose.raise = {0.8, 0.3, 0.6, 1.0};
  cv::Mat img;
  const Frame t = r.render(b, pose, cv::Rect2d(200, 40, 20, 100), 0, img);
  int saturated_away = 0, saturated_near = 0;
  for (int y = 0; y < img.rows; ++y)
    for (int x = 0; x < img.cols; ++x) {
      const cv::Vec3b c = img.at<cv::Vec3b>(y, x);
      const int chroma = std::max({c[0], c[1], c[2]}) - std::min({c[0], c[1], c[2]});
      if (chroma <= 12) continue;
      const cv::Point2d p(x + 0.5, y + 0.5);
      bool near = false;
      const Skeleton s = pose_skeleton(b, pose);
      for (const auto& m : s.markers) near = near || cv::norm(p - m) <= b.marker_radius + 1.5;
      if (!near)
        ADD_FAILURE() << "saturated pixel at " << x << "," << y << " chroma " << chroma << " bgr "
                      << int(c[0]) << "," << int(c[1]) << "," << int(c[2]);
      (near ? saturated_near : saturated_away)++;
    }
  EXPECT_EQ(saturated_away, 0);
  EXPECT_GT(saturated_near, int(t.markers.size()) * 20);
}
