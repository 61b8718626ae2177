// markerenc through GstHarness: video with marker metadata in, marker CSV out (the round trip
// with markerparse is in test_markerparse.cpp).
#include <gst/gst.h>
#include <gtest/gtest.h>

#include <string>

#include "core/marker_csv.hpp"
#include "element_test_support.hpp"

using namespace mimic_test;

TEST(MarkerEnc, TakesTrackedOrTruthMetaFromVideo) {
  init_gst();
  GstHarness* h = gst_harness_new_parse("markerenc meta=tracked");
  GstBus* bus = gst_bus_new();
  gst_element_set_bus(h->element, bus);
  gst_harness_set_src_caps_str(h, "video/x-raw,format=BGR,width=64,height=48,framerate=10/1");
  const mimic::Layout layout({"p", "q"}, 2);
  for (int i = 0; i < 3; ++i) {
    GstBuffer* v = gst_buffer_new_allocate(nullptr, 64 * 48 * 3, nullptr);
    GST_BUFFER_PTS(v) = GstClockTime(i) * GST_SECOND / 10;
    mimic::Frame tracked(2), truth(2);
    tracked.markers[0] = mimic::Marker::at(10.5, 20.25, mimic::kNaN, 0.75);
    truth.markers[0] = mimic::Marker::at(10, 20);
    truth.markers[1] = mimic::Marker::at(30, 40);
    if (i != 1) mimic::gst::add_markers_meta(v, mimic::gst::kMarkersMeta, layout, tracked, 64, 48);
    mimic::gst::add_markers_meta(v, mimic::gst::kTruthMeta, layout, truth, 64, 48);
    mimic::gst::set_label_meta(v, "M3");
    EXPECT_EQ(gst_harness_push(h, v), GST_FLOW_OK);
  }
  std::string text;
  while (GstBuffer* b = gst_harness_try_pull(h)) {
    text += buffer_text(b);
    gst_buffer_unref(b);
  }
  const mimic::MarkerFile f = mimic::parse_marker_csv(text, "enc");
  ASSERT_EQ(f.frames.size(), 3u);
  EXPECT_EQ(f.header.layout, layout);
  EXPECT_EQ(f.header.fps, 10.0);
  EXPECT_EQ(f.frames[0].label, "M3");
  EXPECT_EQ(f.frames[0].markers[0].p[0], 10.5);
  EXPECT_EQ(f.frames[0].markers[0].confidence, 0.75);
  EXPECT_FALSE(f.frames[0].markers[1].visible);
  // Frame 1 had no tracked meta: every marker missing, and one warning.
  EXPECT_EQ(f.frames[1].missing(), 2u);
  EXPECT_DOUBLE_EQ(f.frames[2].time, 0.2);
  // One warning for the three buffers, naming the first without markers (frame 1, at 0.1 s).
  const std::vector<std::string> w = mimic_test::warnings(bus, /*with_debug=*/true);
  ASSERT_EQ(w.size(), 1u);
  const std::size_t debug = w[0].find(" | ");
  EXPECT_NE(w[0].substr(0, debug).find("written with every marker missing"), std::string::npos)
      << w[0];
  EXPECT_NE(w[0].find("first at buffer 0:00:00.100000000", debug), std::string::npos) << w[0];
  gst_element_set_bus(h->element, nullptr);
  gst_object_unref(bus);
  gst_harness_teardown(h);
}

// The meta property: which of the two marker metas of a video buffer is written.
TEST(MarkerEnc, MetaPropertyChoosesTrackedOrTruth) {
  init_gst();
  GstElement* e = gst_element_factory_make("markerenc", nullptr);
  ASSERT_NE(e, nullptr);
  GParamSpec* p = g_object_class_find_property(G_OBJECT_GET_CLASS(e), "meta");
  ASSERT_NE(p, nullptr);
  EXPECT_STREQ(g_param_spec_get_blurb(p),
               "Video input: which marker metadata to write (marker-stream input ignores it)");
  EXPECT_STREQ(g_type_name(G_PARAM_SPEC_VALUE_TYPE(p)), "GstMimicMetaSource");
  GEnumClass* k = G_PARAM_SPEC_ENUM(p)->enum_class;
  EXPECT_STREQ(g_enum_get_value(k, G_PARAM_SPEC_ENUM(p)->default_value)->value_nick, "tracked");
  ASSERT_EQ(k->n_values, 2u);
  EXPECT_STREQ(k->values[1].value_nick, "truth");
  EXPECT_NE(p->flags & GST_PARAM_MUTABLE_READY, 0u);
  EXPECT_EQ(p->flags & GST_PARAM_MUTABLE_PLAYING, 0u);
  gst_object_unref(e);
}
