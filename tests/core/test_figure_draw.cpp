// The stick figure (core/figure_draw.hpp): bones drawn between visible joints, joints as discs,
// sizes that follow the picture so a 320x240 figure stays legible.
#include <gtest/gtest.h>

#include <cmath>
#include <opencv2/imgproc.hpp>

#include "core/figure_draw.hpp"

using namespace mimic;

namespace {

Layout two_joints() { return Layout({"a", "b"}, 2, {{0, 1}}); }

Frame at(std::vector<std::pair<double, double>> pts) {
  Frame f(pts.size());
  for (std::size_t i = 0; i < pts.size(); ++i)
    f.markers[i] = Marker::at(pts[i].first, pts[i].second);
  return f;
}

cv::Vec3b pixel(const cv::Mat& m, int x, int y) { return m.at<cv::Vec3b>(y, x); }

bool is(const cv::Vec3b& v, int b, int g, int r, int tol = 40) {
  return std::abs(v[0] - b) <= tol && std::abs(v[1] - g) <= tol && std::abs(v[2] - r) <= tol;
}

}  // namespace

TEST(FigureDraw, BoneBetweenTwoJointsAndDiscsAtThem) {
  cv::Mat m(240, 320, CV_8UC3, cv::Scalar(255, 255, 255));
  FigureStyle s;
  s.joint = {cv::Scalar(0, 0, 255), cv::Scalar(255, 0, 0)};
  draw_figure(m, two_joints(), at({{60.5, 120.5}, {260.5, 120.5}}), s);
  EXPECT_TRUE(is(pixel(m, 60, 120), 0, 0, 255)) << pixel(m, 60, 120);     // joint a, red
  EXPECT_TRUE(is(pixel(m, 260, 120), 255, 0, 0)) << pixel(m, 260, 120);   // joint b, blue
  EXPECT_TRUE(is(pixel(m, 160, 120), 40, 40, 40)) << pixel(m, 160, 120);  // the bone, dark
  // Bone thickness at 240 rows: 3 px; two rows off the line is background again.
  EXPECT_EQ(figure_bone_thickness(s, 240), 3.0);
  EXPECT_TRUE(is(pixel(m, 160, 124), 255, 255, 255)) << pixel(m, 160, 124);
  // Joints are larger than the bone is thick, at any size.
  for (int h : {120, 240, 480, 1080})
    EXPECT_GT(2 * figure_joint_radius(s, h), figure_bone_thickness(s, h)) << h;
}

TEST(FigureDraw, MissingJointDrawsNeitherItNorItsBones) {
  cv::Mat m(240, 320, CV_8UC3, cv::Scalar(255, 255, 255));
  Frame f = at({{60.5, 120.5}, {260.5, 120.5}});
  f.markers[1] = Marker{};
  draw_figure(m, two_joints(), f, FigureStyle{});
  EXPECT_TRUE(is(pixel(m, 160, 120), 255, 255, 255, 0));
  EXPECT_TRUE(is(pixel(m, 260, 120), 255, 255, 255, 0));
  EXPECT_FALSE(is(pixel(m, 60, 120), 255, 255, 255, 0));
}

TEST(FigureDraw, HeadIsAnOpenCircleTheBoneStopsAtItsRim) {
  cv::Mat m(480, 640, CV_8UC3, cv::Scalar(255, 255, 255));
  const Layout l({"head", "neck"}, 2, {{0, 1}});
  FigureStyle s;
  s.joint = {cv::Scalar(0, 0, 255), cv::Scalar(0, 0, 255)};
  draw_figure(m, l, at({{320.5, 120.5}, {320.5, 320.5}}), s);
  const double jr = figure_joint_radius(s, 480), r = 2.2 * jr;  // 8.7 and 19.2 px
  const int mid = int(std::lround((jr + r) / 2));
  // Inside the head circle, between the joint's disc and the rim, beside and below the centre:
  // background (the bone from the neck stops at the rim).
  EXPECT_TRUE(is(pixel(m, 320 + mid, 120), 255, 255, 255, 10)) << pixel(m, 320 + mid, 120);
  EXPECT_TRUE(is(pixel(m, 320, 120 + mid), 255, 255, 255, 10)) << pixel(m, 320, 120 + mid);
  // On the rim, and on the bone below it: the bone colour.
  EXPECT_TRUE(is(pixel(m, 320 + int(std::lround(r)), 120), 40, 40, 40, 60))
      << pixel(m, 320 + int(std::lround(r)), 120);
  EXPECT_TRUE(is(pixel(m, 320, 220), 40, 40, 40, 10)) << pixel(m, 320, 220);
}

TEST(FigureDraw, OutlineMakesBonesVisibleOnTheirOwnColour) {
  cv::Mat m(240, 320, CV_8UC3, cv::Scalar(255, 255, 255));
  FigureStyle s;
  s.bone = cv::Scalar(255, 255, 255);  // white bones on white video
  s.bone_outline = cv::Scalar(0, 0, 0);
  draw_figure(m, two_joints(), at({{60.5, 120.5}, {260.5, 120.5}}), s);
  // The outline is one pixel wider on each side: dark just outside the white core.
  int dark = 0;
  for (int y = 114; y <= 126; ++y) dark += is(pixel(m, 160, y), 0, 0, 0, 60);
  EXPECT_GE(dark, 2);
}

TEST(FigureDraw, CaptionBoxFitsItsText) {
  cv::Mat m(240, 320, CV_8UC3, cv::Scalar(255, 255, 255));
  const cv::Rect box = draw_caption(m, "M2+M5", {4, 4});
  EXPECT_GT(box.width, 30);
  EXPECT_GE(box.height, 15);  // at 240 rows the text is 15 px high, legible
  EXPECT_LT(box.height, 40);
  EXPECT_TRUE(is(pixel(m, 5, 5), 32, 32, 32, 0));
  EXPECT_EQ(draw_caption(m, "", {4, 4}), cv::Rect());
}
