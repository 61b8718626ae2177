// markertrack in real pipelines fed by humanoidsrc: the tracked markers (MimicMarkersMeta) are
// compared on every buffer with the truth humanoidsrc attached (MimicTruthMeta), both carried
// through lossy codecs, videoconvert and videoscale.
#include <gst/gst.h>
#include <gtest/gtest.h>

#include <cstdio>
#include <string>

#include "../core/track_score.hpp"
#include "elements/streams.hpp"

using namespace mimic;
using track_test::Score;

namespace {

struct Result {
  Score score;
  long buffers = 0, without_meta = 0;
  std::string error;
};

void on_handoff(GstElement*, GstBuffer* buf, GstPad*, gpointer user) {
  auto* r = static_cast<Result*>(user);
  ++r->buffers;
  Layout lt, lm;
  Frame truth, found;
  int tw = 0, th = 0, mw = 0, mh = 0;
  if (!gst::get_markers_meta(buf, gst::kTruthMeta, lt, truth, &tw, &th) ||
      !gst::get_markers_meta(buf, gst::kMarkersMeta, lm, found, &mw, &mh) || tw != mw || th != mh ||
      lt.names() != lm.names()) {
    ++r->without_meta;
    return;
  }
  // Both metas are in pixels of this buffer; 640x480 source: a 4 px swap radius there.
  track_test::compare(truth, found, r->score, 4.0 * mw / 640.0);
}

Result run(const std::string& middle, int frames, std::uint64_t seed, double occlusion = 1.0) {
  Result r;
  const std::string desc = "humanoidsrc num-buffers=" + std::to_string(frames) +
                           " seed=" + std::to_string(seed) +
                           " noise=4 clutter=8 occlusion=" + std::to_string(occlusion) +
                           " behaviours=M3,M1+M6,M2+M5 ! "
                           "video/x-raw,width=640,height=480,framerate=30/1 ! " +
                           middle + " ! fakesink name=sink signal-handoffs=true sync=false";
  GError* err = nullptr;
  GstElement* pipe =
      gst_parse_launch_full(desc.c_str(), nullptr, GST_PARSE_FLAG_FATAL_ERRORS, &err);
  if (!pipe) {
    r.error = err ? err->message : "cannot parse";
    if (err) g_error_free(err);
    return r;
  }
  GstElement* sink = gst_bin_get_by_name(GST_BIN(pipe), "sink");
  g_signal_connect(sink, "handoff", G_CALLBACK(on_handoff), &r);
  gst_element_set_state(pipe, GST_STATE_PLAYING);
  GstBus* bus = gst_element_get_bus(pipe);
  GstMessage* m = gst_bus_timed_pop_filtered(bus, 120 * GST_SECOND,
                                             GstMessageType(GST_MESSAGE_EOS | GST_MESSAGE_ERROR));
  if (!m) {
    r.error = "timeout";
  } else {
    if (GST_MESSAGE_TYPE(m) == GST_MESSAGE_ERROR) {
      GError* e = nullptr;
      gst_message_parse_error(m, &e, nullptr);
      r.error = e->message;
      g_error_free(e);
    }
    gst_message_unref(m);
  }
  gst_element_set_state(pipe, GST_STATE_NULL);
  gst_object_unref(bus);
  gst_object_unref(sink);
  gst_object_unref(pipe);
  return r;
}

void expect_accurate(const Result& r, int frames, const char* what, double max_error = 0.5,
                     bool with_hidden = true) {
  std::printf("%s: %ld buffers, %s\n", what, r.buffers, r.score.str().c_str());
  ASSERT_EQ(r.error, "") << what;
  EXPECT_EQ(r.buffers, frames) << what;
  EXPECT_EQ(r.without_meta, 0) << what;
  if (with_hidden) {
    EXPECT_GT(r.score.hidden, 0) << what << ": the run must hide markers";
  }
  EXPECT_LE(r.score.mean_error(), max_error) << what;
  EXPECT_GE(r.score.found_rate(), 0.995) << what;
  EXPECT_EQ(r.score.swaps, 0) << what;
  EXPECT_EQ(r.score.hidden_reported, 0) << what;
}

}  // namespace

TEST(MarkerTrackPipeline, HumanoidsrcRaw) {
  gst_init(nullptr, nullptr);
  expect_accurate(run("markertrack", 200, 21), 200, "humanoidsrc ! markertrack");
}

TEST(MarkerTrackPipeline, HumanoidsrcThroughJpeg) {
  gst_init(nullptr, nullptr);
  expect_accurate(run("videoconvert ! jpegenc quality=85 ! jpegdec ! markertrack", 150, 22), 150,
                  "jpegenc ! jpegdec ! markertrack");
}

TEST(MarkerTrackPipeline, HumanoidsrcThroughH264) {
  gst_init(nullptr, nullptr);
  expect_accurate(run("videoconvert ! video/x-raw,format=I420 ! x264enc tune=zerolatency "
                      "speed-preset=ultrafast bitrate=2500 ! avdec_h264 ! markertrack",
                      150, 23),
                  150, "x264enc ! avdec_h264 ! markertrack");
}

TEST(MarkerTrackPipeline, MetadataRightAfterConvertAndScale) {
  gst_init(nullptr, nullptr);
  // Both metas are rescaled by videoscale: compared in the 320x240 frame (half the budget).
  expect_accurate(run("markertrack ! queue ! videoconvert ! videoscale ! "
                      "video/x-raw,format=NV12,width=320,height=240",
                      120, 24, 0.3),
                  120, "markertrack ! videoconvert ! videoscale (320x240)", 0.25, false);
}
