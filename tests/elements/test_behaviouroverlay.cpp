// behaviouroverlay through GstHarness: every video frame comes out once, with its timestamps; a
// frame waits until the decisions stream has said what covers it; the decision is drawn over
// exactly the frames of its sequence, the time on every frame.
#include <gst/check/gstharness.h>
#include <gst/gst.h>
#include <gst/video/video.h>
#include <gtest/gtest.h>

#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "core/markers.hpp"
#include "element_test_support.hpp"
#include "elements/streams.hpp"

using namespace mimic;

namespace {

constexpr int kW = 160, kH = 120;
const Layout kLayout({"a", "b"}, 2, {{0, 1}});

GstBuffer* grey_frame(int index) {
  GstBuffer* b = gst_buffer_new_allocate(nullptr, gsize(kW * kH * 3), nullptr);
  gst_buffer_memset(b, 0, 128, gsize(kW * kH * 3));
  GST_BUFFER_PTS(b) = GstClockTime(index) * GST_SECOND / 10;
  GST_BUFFER_DURATION(b) = GST_SECOND / 10;
  return b;
}

// A sequence buffer over frames [first, first + count) with ipca's decision on it.
GstBuffer* decision(int first, int count, const char* label, bool unknown = false) {
  Sequence s;
  s.X = Eigen::MatrixXd::Zero(4, 4);
  GstBuffer* b = gst::sequence_to_buffer(s);
  GST_BUFFER_PTS(b) = GstClockTime(first) * GST_SECOND / 10;
  GST_BUFFER_DURATION(b) = GstClockTime(count) * GST_SECOND / 10;
  gst::Classification c;
  c.label = label;
  c.distance = 1.0;
  c.margin = 0.5;
  c.unknown = unknown;
  gst::set_classification_meta(b, c);
  return b;
}

cv::Vec3b pixel(GstBuffer* b, int x, int y) {
  GstMapInfo m;
  gst_buffer_map(b, &m, GST_MAP_READ);
  const guint8* p = m.data + (y * kW + x) * 3;
  const cv::Vec3b v(p[0], p[1], p[2]);
  gst_buffer_unmap(b, &m);
  return v;
}

class BehaviourOverlay : public ::testing::Test {
 protected:
  void SetUp() override {
    mimic_test::init_gst();
    element_ = gst_element_factory_make("behaviouroverlay", nullptr);
    ASSERT_NE(element_, nullptr);
    video_ = gst_harness_new_with_element(element_, "video", "src");
    const std::string caps = "video/x-raw,format=BGR,width=" + std::to_string(kW) +
                             ",height=" + std::to_string(kH) + ",framerate=10/1";
    gst_harness_set_src_caps_str(video_, caps.c_str());
  }
  void TearDown() override {
    if (decisions_) gst_harness_teardown(decisions_);
    if (video_) gst_harness_teardown(video_);
  }
  void with_decisions() {
    decisions_ = gst_harness_new_with_element(element_, "decisions", nullptr);
    GstCaps* c = gst::sequence_caps(kLayout, 4);
    gst_harness_set_src_caps(decisions_, c);
  }
  GstElement* element_ = nullptr;
  GstHarness* video_ = nullptr;
  GstHarness* decisions_ = nullptr;
};

TEST_F(BehaviourOverlay, WithoutDecisionsEveryFrameComesOutWithTheTime) {
  for (int i = 0; i < 5; ++i) ASSERT_EQ(gst_harness_push(video_, grey_frame(i)), GST_FLOW_OK);
  for (int i = 0; i < 5; ++i) {
    GstBuffer* out = gst_harness_pull(video_);
    ASSERT_NE(out, nullptr);
    EXPECT_EQ(GST_BUFFER_PTS(out), GstClockTime(i) * GST_SECOND / 10);
    EXPECT_EQ(pixel(out, 2, 2), cv::Vec3b(128, 128, 128));  // no decision drawn
    // The time's box, top right, in the caption colour (its padding, clear of the text).
    EXPECT_EQ(pixel(out, kW - 3, 3), cv::Vec3b(32, 32, 32)) << pixel(out, kW - 3, 3);
    gst_buffer_unref(out);
  }
}

TEST_F(BehaviourOverlay, FramesWaitForTheDecisionAndItIsDrawnOverItsSequence) {
  with_decisions();
  // An aggregator pad holds one frame (upstream, a queue holds the rest): a push returns when
  // the frame before it was taken. Nothing is decided yet: frame 0 cannot go (a decision covering
  // it may still come).
  ASSERT_EQ(gst_harness_push(video_, grey_frame(0)), GST_FLOW_OK);
  g_usleep(50 * 1000);
  EXPECT_EQ(gst_harness_try_pull(video_), nullptr);
  ASSERT_EQ(gst_harness_push(decisions_, decision(3, 3, "M1")), GST_FLOW_OK);
  ASSERT_TRUE(gst_harness_push_event(decisions_, gst_event_new_eos()));
  for (int i = 1; i < 10; ++i) ASSERT_EQ(gst_harness_push(video_, grey_frame(i)), GST_FLOW_OK);
  for (int i = 0; i < 10; ++i) {
    GstBuffer* out = gst_harness_pull(video_);
    ASSERT_NE(out, nullptr) << i;
    EXPECT_EQ(GST_BUFFER_PTS(out), GstClockTime(i) * GST_SECOND / 10);
    const bool inside = i >= 3 && i < 6;
    // The decision's box, top left (a right decision without a true label: blue).
    if (inside)
      EXPECT_EQ(pixel(out, 3, 3), cv::Vec3b(120, 70, 10)) << i;
    else
      EXPECT_EQ(pixel(out, 3, 3), cv::Vec3b(128, 128, 128)) << i;
    gst_buffer_unref(out);
  }
}

TEST_F(BehaviourOverlay, AnUnknownDecisionIsGrey) {
  with_decisions();
  ASSERT_EQ(gst_harness_push(decisions_, decision(0, 3, "M2", /*unknown=*/true)), GST_FLOW_OK);
  ASSERT_TRUE(gst_harness_push_event(decisions_, gst_event_new_eos()));
  for (int i = 0; i < 3; ++i) ASSERT_EQ(gst_harness_push(video_, grey_frame(i)), GST_FLOW_OK);
  GstBuffer* out = gst_harness_pull(video_);
  ASSERT_NE(out, nullptr);
  EXPECT_EQ(pixel(out, 3, 3), cv::Vec3b(90, 90, 90));
  gst_buffer_unref(out);
}

}  // namespace
