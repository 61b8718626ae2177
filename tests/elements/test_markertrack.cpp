// GstHarness tests of markertrack: properties, metadata, messages, formats, overlay, profile
// reload while playing, and accuracy against the humanoid figure's truth after videoconvert,
// videoscale, tee/queue and lossy encoding (jpegenc ! jpegdec, x264enc ! avdec_h264).
#include <gst/check/gstharness.h>
#include <gst/gst.h>
#include <gst/video/gstvideofilter.h>
#include <gst/video/video.h>
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "../core/core_test_support.hpp"
#include "../core/track_score.hpp"
#include "core/capture_scene.hpp"
#include "core/humanoid.hpp"
#include "element_test_support.hpp"
#include "elements/streams.hpp"

using namespace mimic;
using track_test::Score;

namespace {

const bool kInit = (mimic_test::init_gst(), true);

std::string write_file(const std::string& name, const std::string& text) {
  return mimic_test::write_file(mimic_test::temp_dir("markertrack") + "/" + name, text);
}

// Humanoid frames with their truth.
struct Clip {
  int w = 640, h = 480;
  std::vector<cv::Mat> bgr;
  std::vector<Frame> truth;
};

Clip humanoid_clip(std::vector<std::string> behaviours, std::size_t frames, double occlusion,
                   std::uint64_t seed, int w = 640, int h = 480) {
  Clip c;
  c.w = w;
  c.h = h;
  humanoid::SceneOptions scene;
  scene.width = w;
  scene.height = h;
  scene.noise = 4;
  scene.clutter = 8;
  scene.seed = seed;
  humanoid::PerformerOptions perf;
  perf.behaviours = std::move(behaviours);
  perf.occlusion = occlusion;
  perf.seed = seed;
  perf.repetitions = 0;
  humanoid::Renderer r(scene);
  humanoid::Performer p(perf, humanoid::Body::standard(w, h));
  for (std::size_t i = 0; i < frames; ++i) {
    auto st = p.next();
    cv::Mat img;
    c.truth.push_back(r.render(st->body, st->pose, st->occluder, st->frame, img));
    c.bgr.push_back(img);
  }
  return c;
}

GstBuffer* to_buffer(const cv::Mat& bgr, std::size_t i) {
  const gsize n = bgr.total() * bgr.elemSize();
  GstBuffer* b = gst_buffer_new_allocate(nullptr, n, nullptr);
  gst_buffer_fill(b, 0, bgr.data, n);
  GST_BUFFER_PTS(b) = GstClockTime(i) * GST_SECOND / 30;
  GST_BUFFER_DURATION(b) = GST_SECOND / 30;
  return b;
}

std::string bgr_caps(int w, int h) {
  return "video/x-raw,format=BGR,width=" + std::to_string(w) + ",height=" + std::to_string(h) +
         ",framerate=30/1";
}

// Pushes a clip through `desc`, scoring the metadata of every buffer that comes out against the
// truth (by PTS). `sink_caps` forces what the pipeline outputs.
struct RunResult {
  Score score;
  std::size_t buffers = 0, with_meta = 0;
  int meta_width = 0, meta_height = 0;
  bool pts_kept = true;
};

RunResult run_clip(const std::string& desc, const Clip& clip, const std::string& sink_caps = "",
                   double sx = 1, double sy = 1) {
  RunResult rr;
  GstHarness* h = gst_harness_new_parse(desc.c_str());
  gst_harness_set_src_caps_str(h, bgr_caps(clip.w, clip.h).c_str());
  if (!sink_caps.empty()) gst_harness_set_sink_caps_str(h, sink_caps.c_str());
  GstClockTime base_pts = 0;
  auto take = [&](GstBuffer* out) {
    {
      ++rr.buffers;
      // Encoders may offset PTS (x264enc adds 1000 h, with a segment to match): count from the
      // first buffer's.
      if (rr.buffers == 1) base_pts = GST_BUFFER_PTS(out);
      const std::size_t i = std::size_t(
          std::llround(double(GST_BUFFER_PTS(out) - base_pts) * 30 / double(GST_SECOND)));
      if (i >= clip.truth.size()) rr.pts_kept = false;
      Layout l;
      Frame f;
      if (i < clip.truth.size() &&
          gst::get_markers_meta(out, gst::kMarkersMeta, l, f, &rr.meta_width, &rr.meta_height)) {
        ++rr.with_meta;
        track_test::compare(clip.truth[i], f, rr.score, 4.0 * std::max(sx, 1.0), sx, sy);
      }
      gst_buffer_unref(out);
    }
  };
  auto drain = [&]() {
    while (GstBuffer* out = gst_harness_try_pull(h)) take(out);
  };
  for (std::size_t i = 0; i < clip.bgr.size(); ++i) {
    EXPECT_EQ(gst_harness_push(h, to_buffer(clip.bgr[i], i)), GST_FLOW_OK);
    drain();
  }
  gst_harness_push_event(h, gst_event_new_eos());
  drain();
  // Elements with threads of their own (queue) may still hold buffers: wait for them.
  while (rr.buffers < clip.bgr.size()) {
    GstBuffer* out = gst_harness_pull(h);  // waits (up to 60 s)
    if (!out) break;
    take(out);
  }
  gst_harness_teardown(h);
  return rr;
}

void expect_accurate(const RunResult& r, const Clip& clip, const char* what,
                     double max_error = 0.5) {
  std::printf("%s: %zu buffers, %s\n", what, r.buffers, r.score.str().c_str());
  EXPECT_EQ(r.buffers, clip.bgr.size()) << what;
  EXPECT_EQ(r.with_meta, r.buffers) << what;
  EXPECT_TRUE(r.pts_kept) << what;
  EXPECT_LE(r.score.mean_error(), max_error) << what;
  EXPECT_GE(r.score.found_rate(), 0.995) << what;
  EXPECT_EQ(r.score.swaps, 0) << what;
  EXPECT_EQ(r.score.hidden_reported, 0) << what;
}

}  // namespace

TEST(MarkerTrack, PropertiesAreDocumented) {
  GstElement* e = gst_element_factory_make("markertrack", nullptr);
  ASSERT_NE(e, nullptr) << "markertrack not found in " MIMIC_PLUGIN_DIR;
  GstElementFactory* f = gst_element_get_factory(e);
  EXPECT_STREQ(gst_element_factory_get_metadata(f, GST_ELEMENT_METADATA_KLASS),
               "Filter/Analyzer/Video");
  struct P {
    const char* name;
    bool playing;
  };
  for (P p : {P{"profile", true}, P{"max-markers-per-colour", false}, P{"draw", true},
              P{"post-messages", true}, P{"attach-meta", true}, P{"search-radius", true},
              P{"min-confidence", true}}) {
    GParamSpec* ps = g_object_class_find_property(G_OBJECT_GET_CLASS(e), p.name);
    ASSERT_NE(ps, nullptr) << p.name;
    EXPECT_NE(std::string(g_param_spec_get_blurb(ps)), "") << p.name;
    EXPECT_EQ((ps->flags & GST_PARAM_MUTABLE_PLAYING) != 0, p.playing) << p.name;
    if (!p.playing) {
      EXPECT_NE(ps->flags & GST_PARAM_MUTABLE_READY, 0u) << p.name;
    }
  }
  gboolean meta = FALSE, draw = TRUE;
  double radius = 0;
  g_object_get(e, "attach-meta", &meta, "draw", &draw, "search-radius", &radius, nullptr);
  EXPECT_TRUE(meta);
  EXPECT_FALSE(draw);
  EXPECT_DOUBLE_EQ(radius, 32.0);
  gst_object_unref(e);
}

TEST(MarkerTrack, MetadataMatchesTruthAndPassthroughKeepsPixels) {
  const Clip clip = humanoid_clip({"M1+M5"}, 60, 1.0, 4);
  GstHarness* h = gst_harness_new("markertrack");
  gst_harness_set_src_caps_str(h, bgr_caps(clip.w, clip.h).c_str());
  Score s;
  for (std::size_t i = 0; i < clip.bgr.size(); ++i) {
    GstBuffer* in = to_buffer(clip.bgr[i], i);
    GstMapInfo m;
    gst_buffer_map(in, &m, GST_MAP_READ);
    const guint8* data = m.data;
    gst_buffer_unmap(in, &m);
    GstBuffer* out = gst_harness_push_and_pull(h, in);
    ASSERT_NE(out, nullptr);
    EXPECT_EQ(GST_BUFFER_PTS(out), GstClockTime(i) * GST_SECOND / 30);
    EXPECT_EQ(GST_BUFFER_DURATION(out), GST_SECOND / 30);
    gst_buffer_map(out, &m, GST_MAP_READ);
    EXPECT_EQ(m.data, data) << "passthrough: the same memory, not a copy";
    EXPECT_EQ(std::memcmp(m.data, clip.bgr[i].data, m.size), 0);
    gst_buffer_unmap(out, &m);
    Layout l;
    Frame f;
    int w = 0, hh = 0;
    ASSERT_TRUE(gst::get_markers_meta(out, gst::kMarkersMeta, l, f, &w, &hh));
    EXPECT_EQ(l.names_string(), humanoid::layout().names_string());
    EXPECT_EQ(w, 640);
    EXPECT_EQ(hh, 480);
    track_test::compare(clip.truth[i], f, s);
    gst_buffer_unref(out);
  }
  std::printf("harness BGR: %s\n", s.str().c_str());
  EXPECT_LE(s.mean_error(), 0.5);
  EXPECT_GE(s.found_rate(), 0.995);
  EXPECT_EQ(s.hidden_reported, 0);
  EXPECT_GT(s.hidden, 0);
  gst_harness_teardown(h);
}

TEST(MarkerTrack, WorksOnEveryCommonFormatWithoutConversion) {
  const Clip clip = humanoid_clip({"M3"}, 30, 0.0, 7);
  for (const char* fmt : {"RGB", "BGR", "BGRx", "RGBA", "I420", "NV12", "YV12"}) {
    // videoconvert makes the format; markertrack must accept it as it is.
    const RunResult r =
        run_clip("videoconvert ! markertrack name=t", clip,
                 std::string("video/x-raw,format=") + fmt + ",width=640,height=480");
    std::printf("%s: %s\n", fmt, r.score.str().c_str());
    EXPECT_EQ(r.with_meta, clip.bgr.size()) << fmt;
    EXPECT_LE(r.score.mean_error(), 0.5) << fmt;
    EXPECT_GE(r.score.found_rate(), 0.995) << fmt;
    EXPECT_EQ(r.score.swaps, 0) << fmt;
  }
}

TEST(MarkerTrack, MetadataSurvivesConvertScaleTeeAndQueueWithCoordinatesRescaled) {
  const Clip clip = humanoid_clip({"M2+M4"}, 40, 0.0, 9);
  const RunResult r = run_clip("markertrack ! tee ! queue ! videoconvert ! videoscale ! queue",
                               clip, "video/x-raw,format=I420,width=320,height=240", 0.5, 0.5);
  std::printf("scaled to 320x240: %s\n", r.score.str().c_str());
  EXPECT_EQ(r.with_meta, clip.bgr.size());
  EXPECT_EQ(r.meta_width, 320);
  EXPECT_EQ(r.meta_height, 240);
  // Positions in the 320x240 frame: the truth halved (so half the error budget).
  EXPECT_LE(r.score.mean_error(), 0.25);
  EXPECT_GE(r.score.found_rate(), 0.995);
  EXPECT_EQ(r.score.swaps, 0);
  // Upscaling too, to a different aspect.
  const RunResult u = run_clip("markertrack ! videoscale", clip,
                               "video/x-raw,format=BGR,width=960,height=540", 1.5, 540.0 / 480);
  EXPECT_EQ(u.meta_width, 960);
  EXPECT_EQ(u.meta_height, 540);
  EXPECT_LE(u.score.mean_error(), 0.75);
  EXPECT_EQ(u.score.swaps, 0);
}

TEST(MarkerTrack, AccurateAfterJpegEncodeAndDecode) {
  const Clip clip = humanoid_clip({"M3", "M1+M6"}, 120, 1.0, 12);
  expect_accurate(run_clip("videoconvert ! jpegenc quality=85 ! jpegdec ! markertrack", clip), clip,
                  "jpegenc ! jpegdec");
}

TEST(MarkerTrack, AccurateAfterH264EncodeAndDecode) {
  const Clip clip = humanoid_clip({"M2+M5", "M6"}, 120, 1.0, 13);
  expect_accurate(run_clip("videoconvert ! video/x-raw,format=I420 ! x264enc tune=zerolatency "
                           "speed-preset=ultrafast bitrate=2500 ! "
                           "avdec_h264 ! markertrack",
                           clip),
                  clip, "x264enc ! avdec_h264");
}

TEST(MarkerTrack, PostsMessagesWithTimes) {
  const Clip clip = humanoid_clip({"M1"}, 5, 0.0, 2);
  GstHarness* h = gst_harness_new("markertrack");
  GstBus* bus = gst_bus_new();
  gst_element_set_bus(h->element, bus);
  g_object_set(h->element, "post-messages", TRUE, nullptr);
  gst_harness_set_src_caps_str(h, bgr_caps(clip.w, clip.h).c_str());
  // A segment starting at 1 s: running-time = PTS - 1 s.
  GstSegment seg;
  gst_segment_init(&seg, GST_FORMAT_TIME);
  seg.start = GST_SECOND;
  seg.time = 10 * GST_SECOND;
  gst_harness_push_event(h, gst_event_new_segment(&seg));
  for (std::size_t i = 0; i < clip.bgr.size(); ++i) {
    GstBuffer* b = to_buffer(clip.bgr[i], i);
    GST_BUFFER_PTS(b) += GST_SECOND;
    gst_buffer_unref(gst_harness_push_and_pull(h, b));
  }
  int n = 0;
  while (GstMessage* m = gst_bus_pop_filtered(bus, GST_MESSAGE_ELEMENT)) {
    const GstStructure* s = gst_message_get_structure(m);
    ASSERT_TRUE(gst_structure_has_name(s, "markertrack"));
    guint64 ts = 0, st = 0, rt = 0, dur = 0;
    ASSERT_TRUE(gst_structure_get_uint64(s, "timestamp", &ts));
    ASSERT_TRUE(gst_structure_get_uint64(s, "stream-time", &st));
    ASSERT_TRUE(gst_structure_get_uint64(s, "running-time", &rt));
    ASSERT_TRUE(gst_structure_get_uint64(s, "duration", &dur));
    EXPECT_EQ(ts, GST_SECOND + guint64(n) * GST_SECOND / 30);
    EXPECT_EQ(rt, guint64(n) * GST_SECOND / 30);
    EXPECT_EQ(st, 10 * GST_SECOND + guint64(n) * GST_SECOND / 30);
    EXPECT_EQ(dur, GST_SECOND / 30);
    const GValue* arr = gst_structure_get_value(s, "markers");
    ASSERT_TRUE(arr && GST_VALUE_HOLDS_ARRAY(arr));
    ASSERT_EQ(gst_value_array_get_size(arr), 11u);
    const GstStructure* head = gst_value_get_structure(gst_value_array_get_value(arr, 0));
    EXPECT_STREQ(gst_structure_get_string(head, "name"), "head");
    double x = 0, y = 0, c = 0;
    gboolean vis = FALSE;
    gst_structure_get(head, "x", G_TYPE_DOUBLE, &x, "y", G_TYPE_DOUBLE, &y, "confidence",
                      G_TYPE_DOUBLE, &c, "visible", G_TYPE_BOOLEAN, &vis, nullptr);
    EXPECT_TRUE(vis);
    EXPECT_NEAR(x, clip.truth[std::size_t(n)].markers[0].p[0], 0.5);
    EXPECT_NEAR(y, clip.truth[std::size_t(n)].markers[0].p[1], 0.5);
    EXPECT_GT(c, 0.3);
    gst_message_unref(m);
    ++n;
  }
  EXPECT_EQ(n, 5);
  gst_element_set_bus(h->element, nullptr);
  gst_object_unref(bus);
  gst_harness_teardown(h);
}

TEST(MarkerTrack, MetaAndDrawSwitches) {
  const Clip clip = humanoid_clip({"M1"}, 3, 0.0, 2);
  GstHarness* h = gst_harness_new("markertrack");
  g_object_set(h->element, "attach-meta", FALSE, "draw", TRUE, nullptr);
  gst_harness_set_src_caps_str(h, bgr_caps(clip.w, clip.h).c_str());
  GstBuffer* out = gst_harness_push_and_pull(h, to_buffer(clip.bgr[0], 0));
  EXPECT_EQ(gst_buffer_get_custom_meta(out, gst::kMarkersMeta), nullptr);
  GstMapInfo m;
  gst_buffer_map(out, &m, GST_MAP_READ);
  std::size_t changed = 0;
  for (gsize i = 0; i < m.size; ++i) changed += m.data[i] != clip.bgr[0].data[i];
  gst_buffer_unmap(out, &m);
  EXPECT_GT(changed, 500u) << "draw=true overlays the markers";
  gst_buffer_unref(out);
  gst_harness_teardown(h);
}

TEST(MarkerTrack, ProfileChangesWhilePlayingAndBadOnesAreRefused) {
  const Clip clip = humanoid_clip({"M1"}, 6, 0.0, 2);
  const std::string one = write_file("one.yaml", R"(
frame-height: 480
markers:
  - {name: head, hsv: {h: [346, 14], s: [0.45, 1], v: [0.3, 1]}, size: 6}
)");
  const std::string bad =
      write_file("bad.yaml", "markers:\n  - {name: head, hsv: {h: [0, 400]}}\n");
  GstHarness* h = gst_harness_new("markertrack");
  GstBus* bus = gst_bus_new();
  gst_element_set_bus(h->element, bus);
  gst_harness_set_src_caps_str(h, bgr_caps(clip.w, clip.h).c_str());
  auto markers_out = [&](std::size_t i) {
    GstBuffer* out = gst_harness_push_and_pull(h, to_buffer(clip.bgr[i], i));
    Layout l;
    Frame f;
    std::size_t n = 0;
    if (gst::get_markers_meta(out, gst::kMarkersMeta, l, f)) n = l.size();
    if (n == 1) {
      EXPECT_TRUE(f.markers[0].visible);
      EXPECT_NEAR(f.markers[0].p[0], clip.truth[i].markers[0].p[0], 0.5);
    }
    gst_buffer_unref(out);
    return n;
  };
  EXPECT_EQ(markers_out(0), 11u);
  g_object_set(h->element, "profile", one.c_str(), nullptr);
  EXPECT_EQ(markers_out(1), 1u);
  EXPECT_EQ(markers_out(2), 1u);
  g_object_set(h->element, "profile", bad.c_str(), nullptr);
  EXPECT_EQ(markers_out(3), 1u) << "the previous profile is kept";
  GstMessage* w = gst_bus_pop_filtered(bus, GST_MESSAGE_WARNING);
  ASSERT_NE(w, nullptr);
  GError* err = nullptr;
  gst_message_parse_warning(w, &err, nullptr);
  EXPECT_NE(std::string(err->message).find("bad.yaml:2:"), std::string::npos) << err->message;
  g_error_free(err);
  gst_message_unref(w);
  gchar* p = nullptr;
  g_object_get(h->element, "profile", &p, nullptr);
  EXPECT_EQ(std::string(p), one);
  g_free(p);
  gst_element_set_bus(h->element, nullptr);
  gst_object_unref(bus);
  gst_harness_teardown(h);
}

TEST(MarkerTrack, BadProfileAtStartIsAnElementError) {
  GstElement* pipe = gst_parse_launch(
      "videotestsrc num-buffers=2 ! markertrack profile=/nonexistent/markers.yaml ! fakesink",
      nullptr);
  ASSERT_NE(pipe, nullptr);
  gst_element_set_state(pipe, GST_STATE_PLAYING);
  GstBus* bus = gst_element_get_bus(pipe);
  GstMessage* m = gst_bus_timed_pop_filtered(bus, 10 * GST_SECOND,
                                             GstMessageType(GST_MESSAGE_ERROR | GST_MESSAGE_EOS));
  ASSERT_NE(m, nullptr);
  ASSERT_EQ(GST_MESSAGE_TYPE(m), GST_MESSAGE_ERROR);
  GError* err = nullptr;
  gst_message_parse_error(m, &err, nullptr);
  EXPECT_NE(std::string(err->message).find("Cannot load marker profile"), std::string::npos)
      << err->message;
  EXPECT_NE(std::string(err->message).find("/nonexistent/markers.yaml"), std::string::npos)
      << err->message;
  g_error_free(err);
  gst_message_unref(m);
  gst_object_unref(bus);
  gst_element_set_state(pipe, GST_STATE_NULL);
  gst_object_unref(pipe);
}

// A profile set while frames are tracked, from another thread: the setting thread loads it and
// hands it over; the streaming thread swaps it in. It once replaced the streaming thread's state
// under the streaming thread's feet (markertrack wrote `warned_format` after releasing the lock
// while set_property move-assigned the whole state): a data race ThreadSanitizer reports
// (`make test-tsan`). The branch that writes `warned_format` needs a buffer the metadata cannot be
// attached to, which no upstream element hands over through the pad (basetransform makes it
// writable first), so the frame function is called here as basetransform calls it, on a frame
// whose buffer another holder keeps a reference to.
TEST(MarkerTrack, ProfileChangesFromAnotherThreadWhileTracking) {
  const std::string one = write_file("race-one.yaml", R"(
frame-height: 480
markers:
  - {name: head, hsv: {h: [346, 14], s: [0.45, 1], v: [0.3, 1]}, size: 6}
)");
  const int w = 160, h = 120;
  GstHarness* hr = gst_harness_new("markertrack");
  GstBus* bus = gst_bus_new();
  gst_element_set_bus(hr->element, bus);
  gst_harness_set_src_caps_str(hr, bgr_caps(w, h).c_str());
  // One buffer through the pad: the element is negotiated and started.
  GstBuffer* first =
      gst_harness_push_and_pull(hr, gst_buffer_new_allocate(nullptr, w * h * 3, nullptr));
  ASSERT_NE(first, nullptr);
  gst_buffer_unref(first);
  GstVideoInfo info;
  gst_video_info_set_format(&info, GST_VIDEO_FORMAT_BGR, w, h);
  auto* vf = GST_VIDEO_FILTER(hr->element);
  auto transform = GST_VIDEO_FILTER_GET_CLASS(vf)->transform_frame_ip;

  std::atomic<bool> done{false};
  std::thread setter([&] {
    for (int i = 0; !done.load(); ++i)
      g_object_set(hr->element, "profile", i % 2 ? one.c_str() : nullptr, nullptr);
  });
  int ok = 0;
  const int frames = 300;
  for (int i = 0; i < frames; ++i) {
    GstBuffer* b = gst_buffer_new_allocate(nullptr, w * h * 3, nullptr);
    GST_BUFFER_PTS(b) = GstClockTime(i) * GST_SECOND / 30;
    gst_buffer_ref(b);  // another holder: the buffer is not writable
    GstVideoFrame frame;
    ASSERT_TRUE(gst_video_frame_map(
        &frame, &info, b, GstMapFlags(int(GST_MAP_READ) | int(GST_VIDEO_FRAME_MAP_FLAG_NO_REF))));
    ok += transform(vf, &frame) == GST_FLOW_OK;
    gst_video_frame_unmap(&frame);
    EXPECT_EQ(gst_buffer_get_custom_meta(b, gst::kMarkersMeta), nullptr);
    gst_buffer_unref(b);
    gst_buffer_unref(b);
  }
  done = true;
  setter.join();
  EXPECT_EQ(ok, frames);
  std::size_t warned = 0;
  while (GstMessage* m = gst_bus_pop_filtered(bus, GST_MESSAGE_WARNING)) {
    GError* err = nullptr;
    gst_message_parse_warning(m, &err, nullptr);
    warned += std::string(err->message) == "Cannot attach marker metadata";
    g_error_free(err);
    gst_message_unref(m);
  }
  EXPECT_EQ(warned, 1u) << "once per start, whatever profile changes came between";
  gst_element_set_bus(hr->element, nullptr);
  gst_object_unref(bus);
  gst_harness_teardown(hr);
}

// Dropped frames show as a gap in the timestamps: markertrack counts the frame intervals from the
// PTS and the caps' framerate and expects the markers that far along. A development take of the
// capture benchmark (MSR Action3D subject 1 drawn as a marker video, dropped frames only): 4
// frames are dropped before frame 223 while the legs cross; the knees (one colour) keep their
// identity only when the gap is counted (tests/core/test_marker_detect_capture.cpp has the
// detector's side).
TEST(MarkerTrack, DroppedFramesAreCountedFromTheTimestamps) {
  NEED_CAPTURE_DATA();
  capture::Conditions c = capture::Conditions::none();
  c.drops = true;
  std::optional<capture::TakeSpec> spec;
  for (const capture::TakeSpec& s :
       capture::benchmark_takes(core_test::msr_action3d_dir, capture::Split::Development, 6, c))
    if (s.name() == "s01-a11-a05-a20-seed1015") spec = s;
  ASSERT_TRUE(spec);
  spec->max_frames = 236;
  const capture::Take take(*spec, core_test::msr_action3d_dir);
  ASSERT_EQ(take.truth(223).dropped_before, 4);
  const std::string profile = write_file("take1015.yaml", capture::take_profile(take).to_yaml());
  GstHarness* h = gst_harness_new_parse(("markertrack profile=" + profile).c_str());
  gst_harness_set_src_caps_str(h, ("video/x-raw,format=BGR,width=" + std::to_string(spec->width) +
                                   ",height=" + std::to_string(spec->height) +
                                   ",framerate=" + std::to_string(int(spec->fps)) + "/1")
                                      .c_str());
  const Layout& layout = capture::layout();
  int checked = 0, swapped = 0;
  cv::Mat bgr;
  for (std::size_t i = 0; i < take.frames(); ++i) {
    const capture::FrameTruth t = take.render(i, bgr);
    const gsize n = bgr.total() * bgr.elemSize();
    GstBuffer* b = gst_buffer_new_allocate(nullptr, n, nullptr);
    gst_buffer_fill(b, 0, bgr.data, n);
    GST_BUFFER_PTS(b) = GstClockTime(std::llround(t.time * GST_SECOND));
    GstBuffer* out = gst_harness_push_and_pull(h, b);
    ASSERT_NE(out, nullptr);
    Layout l;
    Frame f;
    ASSERT_TRUE(gst::get_markers_meta(out, gst::kMarkersMeta, l, f));
    gst_buffer_unref(out);
    if (i < 215) continue;
    for (const char* knee : {"l_knee", "r_knee"}) {
      const std::size_t k = *layout.index_of(knee), lk = *l.index_of(knee);
      const capture::MarkerTruth& m = t.markers[k];
      if (!m.visible) continue;
      ++checked;
      const Marker& r = f.markers[lk];
      const bool here = r.visible && std::hypot(r.p[0] - m.x, r.p[1] - m.y) <= 2.5;
      swapped += !here;
    }
  }
  EXPECT_GT(checked, 30);
  EXPECT_EQ(swapped, 0) << "knee reports not at their own knee, of " << checked;
  gst_harness_teardown(h);
}
