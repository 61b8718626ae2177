// The virtual robot's view (core/render_view): marker coordinates to picture pixels, fitted from
// the first frame and grown only when a marker would leave it; worked through by hand below.
#include <gtest/gtest.h>

#include <cmath>

#include "core/render_view.hpp"

using namespace mimic;

namespace {
Frame frame(std::initializer_list<std::pair<double, double>> points) {
  Frame f(points.size());
  std::size_t k = 0;
  for (const auto& [x, y] : points) f.markers[k++] = Marker::at(x, y, 3.0, 0.75);
  return f;
}

void expect_box(const ViewBox& b, double x, double y, double w, double h) {
  EXPECT_NEAR(b.x, x, 1e-9);
  EXPECT_NEAR(b.y, y, 1e-9);
  EXPECT_NEAR(b.width, w, 1e-9);
  EXPECT_NEAR(b.height, h, 1e-9);
}
}  // namespace

TEST(RenderView, WithAspectWidensOrHeightensAroundTheCentre) {
  expect_box(with_aspect({0, 0, 2, 1}, 1.0), 0, -0.5, 2, 2);
  expect_box(with_aspect({0, 0, 1, 2}, 2.0), -1.5, 0, 4, 2);
  expect_box(with_aspect({1, 1, 4, 3}, 4.0 / 3.0), 1, 1, 4, 3);
}

TEST(RenderView, BoundingBoxOfTheVisibleMarkers) {
  Frame f = frame({{5, 7}, {-1, 2}, {100, 100}});
  f.markers[2].visible = false;
  expect_box(*bounding_box(f), -1, 2, 6, 5);
  f.markers[0].visible = f.markers[1].visible = false;
  EXPECT_FALSE(bounding_box(f));
}

// A vertical bone from (100, 100) to (100, 200) in a 640x480 picture with margin 0.3: the box
// 100 high is padded by 30 (y 70..230), widened to 4:3 around x = 100 (width 213.33), so 3 pixels
// a unit: the bone spans y 90..390, centred, at x 320.
TEST(RenderView, FitsTheFirstFrameAndKeepsTheScale) {
  RenderView v(RenderView::Fit::automatic, 0.3);
  Frame f = frame({{100, 100}, {100, 200}});
  f.time = 1.5;
  f.label = "wave";
  EXPECT_TRUE(v.update(f, 640, 480));
  expect_box(*v.view(), 100 - 320.0 / 3, 70, 640.0 / 3, 160);
  EXPECT_NEAR(v.scale(640), 3.0, 1e-12);
  const Frame p = v.project(f, 640);
  EXPECT_DOUBLE_EQ(p.markers[0].p[0], 320);
  EXPECT_DOUBLE_EQ(p.markers[0].p[1], 90);
  EXPECT_DOUBLE_EQ(p.markers[1].p[0], 320);
  EXPECT_DOUBLE_EQ(p.markers[1].p[1], 390);
  EXPECT_TRUE(std::isnan(p.markers[0].p[2]));
  EXPECT_DOUBLE_EQ(p.markers[0].confidence, 0.75);
  EXPECT_DOUBLE_EQ(p.time, 1.5);
  EXPECT_EQ(p.label, "wave");
  // Moving inside the view changes nothing.
  EXPECT_FALSE(v.update(frame({{60, 120}, {150, 220}}), 640, 480));
  expect_box(*v.view(), 100 - 320.0 / 3, 70, 640.0 / 3, 160);
}

// The bone stretched to y = 260 leaves the view (bottom 230): the new box 160 high grows by 5% of
// it, 8, to y 268; x stays -6.67..206.67; then 4:3 around x = 100: width 264, height 198.
TEST(RenderView, GrowsOnlyWhenAMarkerWouldLeave) {
  RenderView v(RenderView::Fit::automatic, 0.3);
  v.update(frame({{100, 100}, {100, 200}}), 640, 480);
  EXPECT_TRUE(v.update(frame({{100, 100}, {100, 260}}), 640, 480));
  expect_box(*v.view(), -32, 70, 264, 198);
  EXPECT_NEAR(v.scale(640), 640 / 264.0, 1e-12);
  // A new picture: the next frame fits again.
  v.reset();
  EXPECT_FALSE(v.view());
  EXPECT_TRUE(v.update(frame({{0, 0}, {0, 10}}), 640, 480));
  expect_box(*v.view(), -64.0 / 6, -3, 64.0 / 3, 16);
}

TEST(RenderView, WithoutAFitCoordinatesArePixelsToASixteenth) {
  RenderView v(RenderView::Fit::none);
  Frame f = frame({{10.26, 20.5}, {3, 4}});
  f.markers[1].visible = false;
  EXPECT_FALSE(v.update(f, 640, 480));
  EXPECT_FALSE(v.view());
  const Frame p = v.project(f, 640);
  EXPECT_DOUBLE_EQ(p.markers[0].p[0], 10.25);  // 10.26 to the nearest 1/16 from the centre
  EXPECT_DOUBLE_EQ(p.markers[0].p[1], 20.5);
  EXPECT_FALSE(p.markers[1].visible);
  // Fitted, but no marker seen yet: the identity too.
  RenderView a;
  Frame none(2);
  EXPECT_FALSE(a.update(none, 640, 480));
  EXPECT_DOUBLE_EQ(a.project(f, 640).markers[0].p[0], 10.25);
}
