// seqbuffer through GstHarness: marker buffers or video with marker meta in, sequences out.
#include <gst/check/gstharness.h>
#include <gst/gst.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "core/markers.hpp"
#include "core/preparation.hpp"
#include "element_test_support.hpp"
#include "elements/streams.hpp"

using namespace mimic;

namespace {

const Layout kLayout({"a", "b"}, 2, {{0, 1}});

Frame line_frame(std::size_t j, double t, std::string label = {}) {
  Frame f(2);
  f.time = t;
  f.markers[0] = Marker::at(double(j), 0.5);
  f.markers[1] = Marker::at(-1.0, 2.0 * double(j), 0, 0.75);
  f.label = std::move(label);
  return f;
}

GstBuffer* markers_buffer(const Frame& f) {
  GstBuffer* b = gst::frame_to_buffer(kLayout, f);
  GST_BUFFER_PTS(b) = GstClockTime(std::llround(f.time * GST_SECOND));
  GST_BUFFER_DURATION(b) = GST_SECOND / 10;
  return b;
}

class SeqBuffer : public mimic_test::ElementTest {
 protected:
  SeqBuffer() : ElementTest("seqbuffer") {}
  void start_markers() {
    GstCaps* caps = gst::markers_caps(kLayout, 10, 1);
    gchar* s = gst_caps_to_string(caps);
    start(s);
    g_free(s);
    gst_caps_unref(caps);
  }
  void push(const Frame& f) { ASSERT_EQ(gst_harness_push(h_, markers_buffer(f)), GST_FLOW_OK); }
  void send_eos() { ASSERT_TRUE(gst_harness_push_event(h_, gst_event_new_eos())); }
};

Sequence to_sequence(GstBuffer* b, const Layout& l, int q) {
  Sequence s;
  EXPECT_TRUE(gst::buffer_to_sequence(b, l, q, s));
  return s;
}

}  // namespace

TEST_F(SeqBuffer, MarkerBuffersWithLabelsBecomeSequences) {
  g_object_set(element_, "window", 1.0, "frames", 4u, "normalise", 0 /* none */, nullptr);
  start_markers();
  for (std::size_t j = 0; j < 27; ++j) push(line_frame(j, 0.1 * double(j), j < 10 ? "M1" : "M2"));
  auto out = pull_all();
  ASSERT_EQ(out.size(), 2u);  // [0, 1) seen complete at 1.0, [1, 2) at 2.0

  GstCaps* caps = gst_pad_get_current_caps(h_->sinkpad);
  ASSERT_NE(caps, nullptr);
  const GstStructure* s = gst_caps_get_structure(caps, 0);
  EXPECT_STREQ(gst_structure_get_name(s), "application/x-mimic-sequence");
  EXPECT_STREQ(gst_structure_get_string(s, "markers"), "a,b");
  EXPECT_STREQ(gst_structure_get_string(s, "bones"), "a-b");
  int frames = 0, dims = 0;
  EXPECT_TRUE(gst_structure_get_int(s, "frames", &frames));
  EXPECT_TRUE(gst_structure_get_int(s, "dims", &dims));
  EXPECT_EQ(frames, 4);
  EXPECT_EQ(dims, 2);
  gst_caps_unref(caps);

  EXPECT_EQ(GST_BUFFER_PTS(out[0]), 0u);
  EXPECT_EQ(GST_BUFFER_DURATION(out[0]), 900 * GST_MSECOND);
  EXPECT_TRUE(GST_BUFFER_FLAG_IS_SET(out[0], GST_BUFFER_FLAG_DISCONT));
  EXPECT_EQ(GST_BUFFER_PTS(out[1]), GST_SECOND);
  EXPECT_FALSE(GST_BUFFER_FLAG_IS_SET(out[1], GST_BUFFER_FLAG_DISCONT));
  EXPECT_EQ(gst::get_label_meta(out[0]).value_or("?"), "M1");
  EXPECT_EQ(gst::get_label_meta(out[1]).value_or("?"), "M2");
  Sequence seq = to_sequence(out[0], kLayout, 4);
  for (int j = 0; j < 4; ++j) {  // resampled at 0, 0.3, 0.6, 0.9 s
    EXPECT_NEAR(seq.X(0, j), 3.0 * j, 1e-9);
    EXPECT_NEAR(seq.X(1, j), 0.5, 1e-12);
    EXPECT_NEAR(seq.X(3, j), 6.0 * j, 1e-9);
  }
  unref(out);

  send_eos();  // the partial window [2.0, 2.6] is long enough and emitted
  out = pull_all();
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(GST_BUFFER_PTS(out[0]), 2 * GST_SECOND);
  EXPECT_EQ(GST_BUFFER_DURATION(out[0]), 600 * GST_MSECOND);
  unref(out);
  EXPECT_EQ(counter("sequences"), 3u);
  EXPECT_EQ(counter("dropped"), 0u);
  // EOS went on downstream (after stream-start, caps, segment).
  bool eos = false;
  while (GstEvent* e = gst_harness_try_pull_event(h_)) {
    eos = eos || GST_EVENT_TYPE(e) == GST_EVENT_EOS;
    gst_event_unref(e);
  }
  EXPECT_TRUE(eos);
}

TEST_F(SeqBuffer, EosDropsThePartialSegmentWhenAskedTo) {
  g_object_set(element_, "window", 1.0, "frames", 4u, "emit-partial", FALSE, nullptr);
  start_markers();
  for (std::size_t j = 0; j < 17; ++j) push(line_frame(j, 0.1 * double(j)));
  send_eos();
  auto out = pull_all();
  EXPECT_EQ(out.size(), 1u);
  unref(out);
  EXPECT_EQ(counter("dropped"), 1u);
}

TEST_F(SeqBuffer, FlushResetsTheSegmenter) {
  g_object_set(element_, "window", 1.0, "frames", 4u, nullptr);
  start_markers();
  for (std::size_t j = 0; j < 15; ++j) push(line_frame(j, 0.1 * double(j)));
  auto out = pull_all();
  ASSERT_EQ(out.size(), 1u);
  unref(out);
  ASSERT_TRUE(gst_harness_push_event(h_, gst_event_new_flush_start()));
  ASSERT_TRUE(gst_harness_push_event(h_, gst_event_new_flush_stop(TRUE)));
  GstSegment segment;
  gst_segment_init(&segment, GST_FORMAT_TIME);
  ASSERT_TRUE(gst_harness_push_event(h_, gst_event_new_segment(&segment)));
  // After the flush the frames 1.0..1.4 s before it are forgotten: the next window starts at 5 s.
  for (std::size_t j = 0; j < 11; ++j) push(line_frame(j, 5.0 + 0.1 * double(j)));
  out = pull_all();
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(GST_BUFFER_PTS(out[0]), 5 * GST_SECOND);
  EXPECT_EQ(GST_BUFFER_DURATION(out[0]), 900 * GST_MSECOND);
  EXPECT_TRUE(GST_BUFFER_FLAG_IS_SET(out[0], GST_BUFFER_FLAG_DISCONT));
  unref(out);
}

TEST_F(SeqBuffer, DiscontDiscardsTheSegmentInProgress) {
  g_object_set(element_, "window", 1.0, "frames", 4u, nullptr);
  start_markers();
  for (std::size_t j = 0; j < 5; ++j) push(line_frame(j, 0.1 * double(j)));
  GstBuffer* b = markers_buffer(line_frame(30, 3.0));
  GST_BUFFER_FLAG_SET(b, GST_BUFFER_FLAG_DISCONT);
  ASSERT_EQ(gst_harness_push(h_, b), GST_FLOW_OK);
  for (std::size_t j = 31; j < 41; ++j) push(line_frame(j, 0.1 * double(j)));
  auto out = pull_all();
  ASSERT_EQ(out.size(), 1u);  // [3.0, 4.0): the frames before the discontinuity are gone
  EXPECT_EQ(GST_BUFFER_PTS(out[0]), 3 * GST_SECOND);
  unref(out);
}

TEST_F(SeqBuffer, MissingDataDropsWithOneWarningPerCauseAndASummary) {
  g_object_set(element_, "window", 1.0, "frames", 4u, "max-gap", 0.25, "max-missing", 0.5,
               "normalise", 0 /* none */, nullptr);
  start_markers();
  for (std::size_t j = 0; j < 41; ++j) {
    Frame f = line_frame(j, 0.1 * double(j));
    // b missing for 0.4 s in the first, second and third window; one frame in the fourth.
    if ((j % 10 >= 2 && j % 10 <= 5 && j < 30) || j == 35) f.markers[1] = Marker{};
    push(f);
  }
  auto out = pull_all();
  ASSERT_EQ(out.size(), 1u);  // only [3, 4): its one-frame gap is filled
  EXPECT_EQ(GST_BUFFER_PTS(out[0]), 3 * GST_SECOND);
  Sequence seq = to_sequence(out[0], kLayout, 4);
  EXPECT_NEAR(seq.X(3, 1), 2.0 * 33, 1e-9);  // b at 3.3 s, seen
  unref(out);
  auto w = warnings();
  ASSERT_EQ(w.size(), 1u);
  EXPECT_EQ(w[0],
            "Dropped the segment 0.000-0.900 s: marker 'b' is missing between 0.1 s and 0.6 s, "
            "a gap of 0.5 s (max-gap 0.25 s) (further ones are counted and reported at the end "
            "of the stream)");
  send_eos();
  w = warnings();
  ASSERT_EQ(w.size(), 1u);
  EXPECT_EQ(w[0],
            "Dropped 3 of 5 segments for missing data: 0 with more than max-missing, 3 with a gap "
            "longer than max-gap, 0 with no body length");
  EXPECT_EQ(counter("dropped"), 4u);  // and the one-frame partial window at EOS, too short
  EXPECT_EQ(counter("sequences"), 1u);
}

TEST_F(SeqBuffer, LabelsModeWithRangesFile) {
  const std::string path =
      mimic_test::write_file(mimic_test::temp_dir("seqbuffer") + "/ranges.csv",
                             "start,end,label\n0.5,1.5,M1\n1.5,2.0,rest\n2.0,3.0,M4\n");
  g_object_set(element_, "mode", 2 /* labels */, "frames", 5u, "ranges-location", path.c_str(),
               nullptr);
  start_markers();
  for (std::size_t j = 0; j < 35; ++j) push(line_frame(j, 0.1 * double(j), "ignored"));
  auto out = pull_all();
  ASSERT_EQ(out.size(), 2u);
  EXPECT_EQ(GST_BUFFER_PTS(out[0]), 500 * GST_MSECOND);
  EXPECT_EQ(GST_BUFFER_DURATION(out[0]), 900 * GST_MSECOND);
  EXPECT_EQ(gst::get_label_meta(out[0]).value_or("?"), "M1");
  EXPECT_EQ(GST_BUFFER_PTS(out[1]), 2 * GST_SECOND);
  EXPECT_EQ(gst::get_label_meta(out[1]).value_or("?"), "M4");
  unref(out);
  std::filesystem::remove(path);
}

TEST_F(SeqBuffer, BadRangesFileFailsTheStartNamingFileLineColumn) {
  const std::string path = mimic_test::write_file(
      mimic_test::temp_dir("seqbuffer") + "/bad_ranges.csv", "0,1,M1\n1,0.5,M2\n");
  g_object_set(element_, "mode", 2, "ranges-location", path.c_str(), nullptr);
  EXPECT_EQ(gst_element_set_state(element_, GST_STATE_PAUSED), GST_STATE_CHANGE_FAILURE);
  EXPECT_EQ(errors(), std::vector<std::string>{path + ":2:3: end 0.5 is not after start 1"});
  gst_element_set_state(element_, GST_STATE_NULL);
  std::filesystem::remove(path);
}

TEST_F(SeqBuffer, UnknownRootMarkerIsAnErrorAtCaps) {
  g_object_set(element_, "normalise", 1 /* root */, "root-marker", "hip", nullptr);
  h_ = gst_harness_new_with_element(element_, "sink", "src");
  GstCaps* caps = gst::markers_caps(kLayout, 10, 1);
  gst_harness_push_event(h_, gst_event_new_caps(caps));  // sticky: refusal shows on data
  gst_caps_unref(caps);
  GstSegment segment;
  gst_segment_init(&segment, GST_FORMAT_TIME);
  gst_harness_push_event(h_, gst_event_new_segment(&segment));
  EXPECT_NE(gst_harness_push(h_, markers_buffer(line_frame(0, 0.0))), GST_FLOW_OK);
  EXPECT_EQ(mimic_test::first_error(bus_), "root-marker: marker 'hip' is not in the layout (a,b)");
}

TEST_F(SeqBuffer, VideoWithMarkerMetaBecomesSequences) {
  // Layout from the first meta; meta=truth picks humanoidsrc's ground truth over markertrack's.
  const Layout body({"head", "hip", "rhand"}, 2, {{0, 1}, {1, 2}});
  g_object_set(element_, "meta", 1 /* truth */, "window-frames", 8u, "frames", 8u, "normalise",
               2 /* root-scale */, "root-marker", "hip", "scale-markers", "hip,head", nullptr);
  start("video/x-raw,format=GRAY8,width=16,height=12,framerate=15/1");
  for (std::size_t j = 0; j < 10; ++j) {
    GstBuffer* b = gst_buffer_new_allocate(nullptr, 16 * 12, nullptr);
    gst_buffer_memset(b, 0, 0, 16 * 12);
    GST_BUFFER_PTS(b) = j * GST_SECOND / 15;
    Frame truth(3), tracked(3);
    truth.markers[0] = Marker::at(8, 2);
    truth.markers[1] = Marker::at(8, 7);
    truth.markers[2] = Marker::at(11, 7 - 0.5 * double(j));
    for (std::size_t k = 0; k < 3; ++k) tracked.markers[k] = Marker::at(double(k), double(k));
    gst::add_markers_meta(b, gst::kTruthMeta, body, truth, 16, 12);
    gst::add_markers_meta(b, gst::kMarkersMeta, body, tracked, 16, 12);
    gst::set_label_meta(b, "M1");
    ASSERT_EQ(gst_harness_push(h_, b), GST_FLOW_OK);
  }
  auto out = pull_all();
  ASSERT_EQ(out.size(), 1u);
  GstCaps* caps = gst_pad_get_current_caps(h_->sinkpad);
  ASSERT_NE(caps, nullptr);
  auto layout = gst::layout_from_caps(caps);
  ASSERT_TRUE(layout);
  EXPECT_EQ(*layout, body);
  gst_caps_unref(caps);
  EXPECT_EQ(GST_BUFFER_PTS(out[0]), 0u);
  EXPECT_EQ(GST_BUFFER_DURATION(out[0]), 7 * GST_SECOND / 15);
  EXPECT_EQ(gst::get_label_meta(out[0]).value_or("?"), "M1");
  Sequence seq = to_sequence(out[0], body, 8);
  for (int j = 0; j < 8; ++j) {
    EXPECT_NEAR(seq.X(0, j), 0.0, 1e-12);            // head above the hip...
    EXPECT_NEAR(seq.X(1, j), -1.0, 1e-12);           // ...by one body length
    EXPECT_NEAR(seq.X(2, j), 0.0, 1e-12);            // hip at the origin
    EXPECT_NEAR(seq.X(4, j), 0.6, 1e-9);             // rhand 3 px right of 5 px
    EXPECT_NEAR(seq.X(5, j), -0.5 * j / 5.0, 1e-9);  // rising 0.5 px per frame
  }
  unref(out);
}

TEST_F(SeqBuffer, VideoWithoutMetaWarnsOnce) {
  start("video/x-raw,format=GRAY8,width=4,height=4,framerate=15/1");
  for (std::size_t j = 0; j < 5; ++j) {
    GstBuffer* b = gst_buffer_new_allocate(nullptr, 16, nullptr);
    GST_BUFFER_PTS(b) = j * GST_SECOND / 15;
    ASSERT_EQ(gst_harness_push(h_, b), GST_FLOW_OK);
  }
  auto w = warnings();
  ASSERT_EQ(w.size(), 1u);
  EXPECT_EQ(w[0],
            "Video buffers without MimicMarkersMeta are skipped until one carries the layout");
  EXPECT_EQ(gst_harness_try_pull(h_), nullptr);
}

TEST_F(SeqBuffer, PostsOneMessagePerSegmentWhenAsked) {
  g_object_set(element_, "window", 1.0, "frames", 4u, "post-messages", TRUE, "max-gap", 0.2,
               "max-missing", 0.2, nullptr);
  start_markers();
  for (std::size_t j = 0; j < 21; ++j) {
    Frame f = line_frame(j, 0.1 * double(j), "M5");
    if (j >= 12 && j <= 17) f.markers[0] = Marker{};  // a gap of 0.7 s in the second window
    push(f);
  }
  std::vector<const GstStructure*> msgs;
  std::vector<GstMessage*> keep;
  while (GstMessage* m = gst_bus_pop_filtered(bus_, GST_MESSAGE_ELEMENT)) {
    keep.push_back(m);
    msgs.push_back(gst_message_get_structure(m));
  }
  ASSERT_EQ(msgs.size(), 2u);
  EXPECT_TRUE(gst_structure_has_name(msgs[0], "seqbuffer"));
  guint64 ts = 1, rt = 1, dur = 0;
  gboolean kept = FALSE;
  EXPECT_TRUE(gst_structure_get_uint64(msgs[0], "timestamp", &ts));
  EXPECT_TRUE(gst_structure_get_uint64(msgs[0], "running-time", &rt));
  EXPECT_TRUE(gst_structure_get_uint64(msgs[0], "duration", &dur));
  EXPECT_TRUE(gst_structure_get_boolean(msgs[0], "kept", &kept));
  EXPECT_EQ(ts, 0u);
  EXPECT_EQ(rt, 0u);
  EXPECT_EQ(dur, 900 * GST_MSECOND);
  EXPECT_TRUE(kept);
  EXPECT_STREQ(gst_structure_get_string(msgs[0], "label"), "M5");
  EXPECT_TRUE(gst_structure_get_boolean(msgs[1], "kept", &kept));
  EXPECT_FALSE(kept);
  EXPECT_STREQ(gst_structure_get_string(msgs[1], "reason"), "too much missing");
  for (GstMessage* m : keep) gst_message_unref(m);
}

TEST_F(SeqBuffer, BadBuffersAreErrorsOrSkippedWithOneWarning) {
  start_markers();
  GstBuffer* nopts = markers_buffer(line_frame(0, 0.0));
  GST_BUFFER_PTS(nopts) = GST_CLOCK_TIME_NONE;
  EXPECT_EQ(gst_harness_push(h_, nopts), GST_FLOW_OK);
  EXPECT_EQ(gst_harness_push(h_, gst_buffer_copy(nopts)), GST_FLOW_OK);
  auto w = warnings();
  ASSERT_EQ(w.size(), 1u);
  EXPECT_EQ(w[0], "Buffers without a timestamp are skipped");
  GstBuffer* small = gst_buffer_new_allocate(nullptr, 24, nullptr);
  GST_BUFFER_PTS(small) = 0;
  EXPECT_EQ(gst_harness_push(h_, small), GST_FLOW_ERROR);
  // 24 bytes are 3 doubles; the layout a,b in 2 D needs 2 markers x (x, y, confidence) x 8.
  const std::vector<std::string> e = errors(/*with_debug=*/true);
  ASSERT_EQ(e.size(), 1u);
  EXPECT_EQ(e[0].rfind("A markers buffer does not match its caps | ", 0), 0u) << e[0];
  EXPECT_NE(e[0].find("24 bytes, the layout a,b (dims 2) needs 48"), std::string::npos) << e[0];
}

TEST_F(SeqBuffer, LabelsModeWithoutLabelsSaysSoAtEos) {
  g_object_set(element_, "mode", 2, nullptr);
  start_markers();
  for (std::size_t j = 0; j < 20; ++j) push(line_frame(j, 0.1 * double(j), j < 10 ? "" : "rest"));
  send_eos();
  EXPECT_EQ(gst_harness_try_pull(h_), nullptr);
  auto w = warnings();
  ASSERT_EQ(w.size(), 1u);
  EXPECT_EQ(w[0], "mode=labels, but no frame had a behaviour label: no sequences");
}

// ---------------------------------------------------------------------------------------------
// LATENCY: a sequence leaves when its segment is complete, so seqbuffer adds the longest
// possible wait to upstream's minimum and maximum.

namespace {

// Answers the LATENCY query on the harness's source pad in place of the harness: live, min 10 ms,
// max 500 ms.
GstPadProbeReturn answer_latency(GstPad*, GstPadProbeInfo* info, gpointer) {
  GstQuery* q = GST_PAD_PROBE_INFO_QUERY(info);
  if (GST_QUERY_TYPE(q) != GST_QUERY_LATENCY) return GST_PAD_PROBE_OK;
  gst_query_set_latency(q, TRUE, 10 * GST_MSECOND, 500 * GST_MSECOND);
  return GST_PAD_PROBE_HANDLED;
}

struct Latency {
  gboolean live = FALSE;
  GstClockTime min = 0, max = 0;
};

}  // namespace

class SeqBufferLatency : public SeqBuffer {
 protected:
  // Starts with markers caps at `fps`/1 and upstream's latency answered by answer_latency.
  void start_at(int fps) {
    GstCaps* caps = gst::markers_caps(kLayout, fps, 1);
    gchar* s = gst_caps_to_string(caps);
    start(s);
    g_free(s);
    gst_caps_unref(caps);
    gst_pad_add_probe(h_->srcpad, GST_PAD_PROBE_TYPE_QUERY_UPSTREAM, answer_latency, nullptr,
                      nullptr);
  }
  Latency query() {
    Latency l;
    GstQuery* q = gst_query_new_latency();
    EXPECT_TRUE(gst_pad_peer_query(h_->sinkpad, q));
    gst_query_parse_latency(q, &l.live, &l.min, &l.max);
    gst_query_unref(q);
    return l;
  }
  int latency_messages() {
    int n = 0;
    while (GstMessage* m = gst_bus_pop_filtered(bus_, GST_MESSAGE_LATENCY)) {
      ++n;
      gst_message_unref(m);
    }
    return n;
  }
};

TEST_F(SeqBufferLatency, MotionAndLabelsAddMaxDurationAndOneFrame) {
  g_object_set(element_, "mode", 1 /* motion */, "max-duration", 4.0, nullptr);
  start_at(25);
  push(line_frame(0, 0.0));  // the caps reach the element with the first buffer
  const Latency l = query();
  EXPECT_TRUE(l.live);
  EXPECT_EQ(l.min, 10 * GST_MSECOND + 4 * GST_SECOND + 40 * GST_MSECOND);
  EXPECT_EQ(l.max, 500 * GST_MSECOND + 4 * GST_SECOND + 40 * GST_MSECOND);
}

TEST_F(SeqBufferLatency, WindowsAddTheirLength) {
  g_object_set(element_, "mode", 0 /* window */, "window", 2.0, nullptr);
  start_at(10);
  push(line_frame(0, 0.0));
  Latency l = query();
  // A time window is complete when the first frame at or after its end comes.
  EXPECT_EQ(l.min, 10 * GST_MSECOND + 2 * GST_SECOND + 100 * GST_MSECOND);
  EXPECT_EQ(l.max, 500 * GST_MSECOND + 2 * GST_SECOND + 100 * GST_MSECOND);
}

TEST_F(SeqBufferLatency, FrameWindowsAddAllButOneFrame) {
  g_object_set(element_, "mode", 0 /* window */, "window-frames", 16u, nullptr);
  start_at(10);
  push(line_frame(0, 0.0));
  const Latency l = query();
  EXPECT_EQ(l.min, 10 * GST_MSECOND + 15 * 100 * GST_MSECOND);
  EXPECT_EQ(l.max, 500 * GST_MSECOND + 15 * 100 * GST_MSECOND);
}

TEST_F(SeqBufferLatency, NoMaximumDurationMeansNoBound) {
  g_object_set(element_, "mode", 2 /* labels */, "max-duration", 0.0, nullptr);
  start_at(10);
  push(line_frame(0, 0.0));
  const Latency l = query();
  EXPECT_EQ(l.min, 10 * GST_MSECOND);
  EXPECT_EQ(l.max, GST_CLOCK_TIME_NONE);
}

TEST_F(SeqBufferLatency, AFramerateChangePostsALatencyMessage) {
  g_object_set(element_, "mode", 1 /* motion */, "max-duration", 3.0, nullptr);
  start_at(10);
  push(line_frame(0, 0.0));
  EXPECT_EQ(query().min, 10 * GST_MSECOND + 3 * GST_SECOND + 100 * GST_MSECOND);
  EXPECT_EQ(latency_messages(), 0);
  // New caps at 20 fps: one frame is now 50 ms, the element says its latency changed.
  GstCaps* caps = gst::markers_caps(kLayout, 20, 1);
  gst_harness_set_src_caps(h_, caps);  // takes the caps
  push(line_frame(1, 0.05));
  EXPECT_EQ(latency_messages(), 1);
  EXPECT_EQ(query().min, 10 * GST_MSECOND + 3 * GST_SECOND + 50 * GST_MSECOND);
  // The same caps again change nothing.
  push(line_frame(2, 0.1));
  EXPECT_EQ(latency_messages(), 0);
}

TEST_F(SeqBufferLatency, TheFirstSequenceAsksForANewLatencyOnce) {
  // Sinks after seqbuffer answer the latency query only once they have data, i.e. after the
  // first sequence: then the pipeline must compute its latency again.
  g_object_set(element_, "window", 1.0, "frames", 4u, nullptr);
  start_at(10);
  for (std::size_t j = 0; j < 10; ++j) push(line_frame(j, 0.1 * double(j)));
  EXPECT_EQ(latency_messages(), 0);  // nothing has left yet
  push(line_frame(10, 1.0));         // completes [0, 1)
  auto out = pull_all();
  ASSERT_EQ(out.size(), 1u);
  unref(out);
  EXPECT_EQ(latency_messages(), 1);
  for (std::size_t j = 11; j < 25; ++j) push(line_frame(j, 0.1 * double(j)));
  out = pull_all();
  EXPECT_EQ(out.size(), 1u);
  unref(out);
  EXPECT_EQ(latency_messages(), 0);  // once is enough
}

namespace {
// The GAP events seqbuffer sent downstream so far, as their timestamps.
std::vector<GstClockTime> gaps(GstHarness* h) {
  std::vector<GstClockTime> out;
  while (GstEvent* e = gst_harness_try_pull_event(h)) {
    if (GST_EVENT_TYPE(e) == GST_EVENT_GAP) {
      GstClockTime ts = 0, duration = 0;
      gst_event_parse_gap(e, &ts, &duration);
      EXPECT_EQ(duration, 0u);  // says nothing about where sequences will lie
      out.push_back(ts);
    }
    gst_event_unref(e);
  }
  return out;
}
}  // namespace

TEST_F(SeqBuffer, AGapAtTheFirstFrameLetsSinksPrerollAndAgainAfterAFlush) {
  // The output is sparse (a sequence seconds after its first frame): a GAP at the first frame
  // lets the sinks preroll, so a live pipeline with a tee does not wait for the first sequence.
  g_object_set(element_, "mode", 1 /* motion */, nullptr);
  start_markers();
  push(line_frame(0, 2.5));
  EXPECT_EQ(gaps(h_), std::vector<GstClockTime>{2500 * GST_MSECOND});
  push(line_frame(0, 2.6));
  EXPECT_TRUE(gaps(h_).empty());  // only the first frame
  ASSERT_TRUE(gst_harness_push_event(h_, gst_event_new_flush_start()));
  ASSERT_TRUE(gst_harness_push_event(h_, gst_event_new_flush_stop(TRUE)));
  GstSegment segment;
  gst_segment_init(&segment, GST_FORMAT_TIME);
  ASSERT_TRUE(gst_harness_push_event(h_, gst_event_new_segment(&segment)));
  push(line_frame(0, 7.0));
  EXPECT_EQ(gaps(h_), std::vector<GstClockTime>{7 * GST_SECOND});  // the sinks lost their preroll
}

// The defaults are the core's (core/preparation.hpp), the ones `mimic eval` prepares with: the
// properties read them, the caps say the normalisation auto chose for the layout, and a window
// is the sequence prepare() makes of the same frames with default_preparation(layout).
TEST_F(SeqBuffer, DefaultsAreTheCorePreparation) {
  const PrepareConfig want = default_preparation(kLayout);
  guint frames = 0;
  double max_gap = 0, max_missing = 0;
  gint normalise = -1, reference = -1;
  g_object_get(element_, "frames", &frames, "max-gap", &max_gap, "max-missing", &max_missing,
               "normalise", &normalise, "root-reference", &reference, nullptr);
  EXPECT_EQ(frames, want.frames);
  EXPECT_EQ(max_gap, want.max_gap);
  EXPECT_EQ(max_missing, want.max_missing);
  EXPECT_EQ(normalise, 4);  // auto
  EXPECT_EQ(reference, 2);  // auto
  g_object_set(element_, "window", 1.6, nullptr);
  start_markers();
  std::vector<Frame> frames_in;
  for (std::size_t j = 0; j < 20; ++j) {
    Frame f = line_frame(j, 0.1 * double(j));
    f.markers[1].p[0] = std::sin(0.3 * double(j));  // not a straight line: normalisation shows
    if (j == 5) f.markers[0] = Marker{};            // a gap the defaults fill
    frames_in.push_back(f);
    push(f);
  }
  auto out = pull_all();
  ASSERT_EQ(out.size(), 1u);  // [0, 1.6) complete at 1.6
  GstCaps* caps = gst_pad_get_current_caps(h_->sinkpad);
  ASSERT_NE(caps, nullptr);
  const GstStructure* st = gst_caps_get_structure(caps, 0);
  EXPECT_STREQ(gst_structure_get_string(st, "normalise"), to_string(want.normalise.mode));
  EXPECT_STREQ(gst_structure_get_string(st, "root-reference"), to_string(want.normalise.reference));
  const std::optional<PrepareConfig> carried = gst::preparation_from_caps(caps, kLayout);
  gst_caps_unref(caps);
  ASSERT_TRUE(carried);
  EXPECT_TRUE(same_preparation(*carried, want));

  const std::vector<Frame> window(frames_in.begin(), frames_in.begin() + 16);
  const Prepared p = prepare(kLayout, window, want, "");
  ASSERT_TRUE(p.ok()) << p.message;
  const Sequence got = to_sequence(out[0], kLayout, int(want.frames));
  ASSERT_EQ(got.X.rows(), p.sequence->X.rows());
  ASSERT_EQ(got.X.cols(), p.sequence->X.cols());
  EXPECT_LT((got.X - p.sequence->X).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_GT(got.X.cwiseAbs().maxCoeff(), 0.1);
  unref(out);
}
