// decisionenc through GstHarness: one CSV line per decided sequence, pushed as it comes, with a
// true_label column when the first decision's sequence had a label; undecided sequences skipped.
#include <gst/check/gstharness.h>
#include <gst/gst.h>
#include <gtest/gtest.h>

#include <string>

#include "core/markers.hpp"
#include "element_test_support.hpp"
#include "elements/streams.hpp"

using namespace mimic;

namespace {

const Layout kLayout({"a", "b"}, 2, {{0, 1}});

GstBuffer* sequence(double start, double duration, const char* label, const char* truth) {
  Sequence s;
  s.X = Eigen::MatrixXd::Zero(4, 4);
  GstBuffer* b = gst::sequence_to_buffer(s);
  GST_BUFFER_PTS(b) = GstClockTime(start * GST_SECOND);
  GST_BUFFER_DURATION(b) = GstClockTime(duration * GST_SECOND);
  if (label) {
    gst::Classification c;
    c.label = label;
    c.distance = 0.25;
    c.margin = 0.125;
    gst::set_classification_meta(b, c);
  }
  if (truth) gst::set_label_meta(b, truth);
  return b;
}

std::string text(GstBuffer* b) {
  const std::string t = mimic_test::buffer_text(b);
  gst_buffer_unref(b);
  return t;
}

class DecisionEnc : public ::testing::Test {
 protected:
  void SetUp() override {
    mimic_test::init_gst();
    h_ = gst_harness_new("decisionenc");
    ASSERT_NE(h_, nullptr);
    gst_harness_set_src_caps(h_, gst::sequence_caps(kLayout, 4));
  }
  void TearDown() override { gst_harness_teardown(h_); }
  GstHarness* h_ = nullptr;
};

TEST_F(DecisionEnc, OneLinePerDecisionWithTheTrueLabel) {
  ASSERT_EQ(gst_harness_push(h_, sequence(1.5, 2.0, "M1", "M1")), GST_FLOW_OK);
  EXPECT_EQ(text(gst_harness_pull(h_)), "start,end,label,distance,margin,unknown,true_label\n");
  EXPECT_EQ(text(gst_harness_pull(h_)), "1.5,3.5,M1,0.25,0.125,false,M1\n");
  // Not decided (ipca train mode learning it): no line.
  ASSERT_EQ(gst_harness_push(h_, sequence(4, 1, nullptr, "M2")), GST_FLOW_OK);
  EXPECT_EQ(gst_harness_try_pull(h_), nullptr);
  ASSERT_EQ(gst_harness_push(h_, sequence(6, 1, "M3", nullptr)), GST_FLOW_OK);
  EXPECT_EQ(text(gst_harness_pull(h_)), "6,7,M3,0.25,0.125,false,\n");
}

TEST_F(DecisionEnc, NoTrueLabelColumnWithoutLabels) {
  ASSERT_EQ(gst_harness_push(h_, sequence(0, 1, "M1", nullptr)), GST_FLOW_OK);
  EXPECT_EQ(text(gst_harness_pull(h_)), "start,end,label,distance,margin,unknown\n");
  EXPECT_EQ(text(gst_harness_pull(h_)), "0,1,M1,0.25,0.125,false\n");
}

}  // namespace
