// humanoidsrc: caps, formats, metas, labels, schedule, determinism, errors.
#include <gst/video/video.h>

#include <cmath>
#include <cstring>

#include "core/humanoid.hpp"
#include "element_test_support.hpp"

using namespace mimic_test;
namespace hm = mimic::humanoid;

namespace {

struct Truth {
  mimic::Layout layout;
  mimic::Frame frame;
  int width = 0, height = 0;
};

Truth truth_of(GstBuffer* buf) {
  Truth t;
  EXPECT_TRUE(mimic::gst::get_markers_meta(buf, mimic::gst::kTruthMeta, t.layout, t.frame, &t.width,
                                           &t.height));
  return t;
}

GstHarness* source(const std::string& props, const std::string& caps) {
  init_gst();
  GstHarness* h = gst_harness_new_parse(("humanoidsrc " + props).c_str());
  gst_harness_set_sink_caps_str(h, caps.c_str());
  gst_harness_play(h);
  return h;
}

}  // namespace

TEST(HumanoidSrc, ProducesBgrWithTruthAndLabelOnEveryBuffer) {
  GstHarness* h = source("noise=0 variation=0 rest-frames=3 duration=1 behaviours=M1 repetitions=1",
                         "video/x-raw,format=BGR,width=320,height=240,framerate=30/1");
  std::vector<GstBuffer*> bufs = pull_all(h);
  ASSERT_EQ(bufs.size(), 3u + 30u);  // rest, then one 1 s performance at 30 fps, then EOS
  GstCaps* caps = gst_pad_get_current_caps(h->sinkpad);
  GstVideoInfo info;
  ASSERT_TRUE(gst_video_info_from_caps(&info, caps));
  gst_caps_unref(caps);
  EXPECT_EQ(GST_VIDEO_INFO_FORMAT(&info), GST_VIDEO_FORMAT_BGR);
  EXPECT_EQ(info.width, 320);
  EXPECT_EQ(info.height, 240);
  for (std::size_t i = 0; i < bufs.size(); ++i) {
    GstBuffer* b = bufs[i];
    EXPECT_EQ(GST_BUFFER_PTS(b), gst_util_uint64_scale(i, GST_SECOND, 30));
    EXPECT_EQ(GST_BUFFER_DURATION(b), gst_util_uint64_scale(i + 1, GST_SECOND, 30) -
                                          gst_util_uint64_scale(i, GST_SECOND, 30));
    EXPECT_EQ(GST_BUFFER_OFFSET(b), i);
    const auto label = mimic::gst::get_label_meta(b);
    ASSERT_TRUE(label.has_value());
    EXPECT_EQ(*label, i < 3 ? "rest" : "M1") << "buffer " << i;
    Truth t = truth_of(b);
    EXPECT_EQ(t.layout, hm::layout());
    EXPECT_EQ(t.width, 320);
    EXPECT_EQ(t.height, 240);
    EXPECT_EQ(t.frame.label, *label);
    EXPECT_NEAR(t.frame.time, double(GST_BUFFER_PTS(b)) / GST_SECOND, 1e-12);
    ASSERT_EQ(t.frame.markers.size(), hm::kMarkerCount);
    // No noise: the pixel at every visible marker centre is exactly the marker's colour.
    GstVideoFrame vf;
    ASSERT_TRUE(gst_video_frame_map(&vf, &info, b, GST_MAP_READ));
    for (std::size_t k = 0; k < hm::kMarkerCount; ++k) {
      const auto& m = t.frame.markers[k];
      ASSERT_TRUE(m.visible) << hm::kMarkers[k].name << " buffer " << i;
      const auto* px = static_cast<const guint8*>(GST_VIDEO_FRAME_PLANE_DATA(&vf, 0)) +
                       int(m.p[1]) * GST_VIDEO_FRAME_PLANE_STRIDE(&vf, 0) + int(m.p[0]) * 3;
      EXPECT_EQ(px[0], hm::kMarkers[k].bgr[0]);
      EXPECT_EQ(px[1], hm::kMarkers[k].bgr[1]);
      EXPECT_EQ(px[2], hm::kMarkers[k].bgr[2]);
    }
    gst_video_frame_unmap(&vf);
  }
  // The right hand rises during M1 and is back at rest at the end.
  const Truth first = truth_of(bufs[3]), mid = truth_of(bufs[3 + 15]), last = truth_of(bufs.back());
  EXPECT_LT(mid.frame.markers[hm::kRHand].p[1], first.frame.markers[hm::kHead].p[1]);
  EXPECT_DOUBLE_EQ(last.frame.markers[hm::kRHand].p[1], first.frame.markers[hm::kRHand].p[1]);
  unref_all(bufs);
  gst_harness_teardown(h);
}

TEST(HumanoidSrc, NegotiatesEveryAdvertisedFormat) {
  for (const char* fmt : {"RGB", "BGRx", "RGBA", "I420", "NV12", "GRAY8"}) {
    GstHarness* h = source("noise=0 num-buffers=2", std::string("video/x-raw,format=") + fmt +
                                                        ",width=160,height=120,framerate=15/1");
    std::vector<GstBuffer*> bufs = pull_all(h);
    ASSERT_EQ(bufs.size(), 2u) << fmt;
    GstCaps* caps = gst_pad_get_current_caps(h->sinkpad);
    GstVideoInfo info;
    ASSERT_TRUE(gst_video_info_from_caps(&info, caps));
    gst_caps_unref(caps);
    EXPECT_STREQ(gst_video_format_to_string(GST_VIDEO_INFO_FORMAT(&info)), fmt);
    EXPECT_EQ(gst_buffer_get_size(bufs[0]), GST_VIDEO_INFO_SIZE(&info)) << fmt;
    EXPECT_EQ(GST_BUFFER_PTS(bufs[1]), GST_SECOND / 15);
    if (std::strcmp(fmt, "RGB") == 0) {
      // RGB order: the red head marker has R = 255 first.
      const Truth t = truth_of(bufs[0]);
      GstVideoFrame vf;
      ASSERT_TRUE(gst_video_frame_map(&vf, &info, bufs[0], GST_MAP_READ));
      const auto& m = t.frame.markers[hm::kHead];
      const auto* px = static_cast<const guint8*>(GST_VIDEO_FRAME_PLANE_DATA(&vf, 0)) +
                       int(m.p[1]) * GST_VIDEO_FRAME_PLANE_STRIDE(&vf, 0) + int(m.p[0]) * 3;
      EXPECT_EQ(px[0], 255);
      EXPECT_EQ(px[1], 0);
      EXPECT_EQ(px[2], 0);
      gst_video_frame_unmap(&vf);
    }
    unref_all(bufs);
    gst_harness_teardown(h);
  }
}

TEST(HumanoidSrc, FollowsTheOrderAndCombinations) {
  GstHarness* h = source("rest-frames=2 duration=0.5 behaviours=\"M2+M5, M1\" repetitions=2",
                         "video/x-raw,format=BGR,width=64,height=48,framerate=30/1");
  std::vector<GstBuffer*> bufs = pull_all(h);
  std::vector<std::string> runs;
  std::string last;
  for (GstBuffer* b : bufs) {
    const std::string l = mimic::gst::get_label_meta(b).value_or("?");
    if (l != last) runs.push_back(l);
    last = l;
  }
  EXPECT_EQ(runs, (std::vector<std::string>{"rest", "M2+M5", "rest", "M1", "rest", "M2+M5", "rest",
                                            "M1"}));
  // 4 performances of 0.5 s at speed 1 +- 10 %, 2 rest frames each.
  EXPECT_GE(bufs.size(), 4u * (2 + 13));
  EXPECT_LE(bufs.size(), 4u * (2 + 17));
  unref_all(bufs);
  gst_harness_teardown(h);
}

TEST(HumanoidSrc, SameSeedSameBytesOtherSeedOtherBytes) {
  auto run = [](int seed) {
    GstHarness* h = source("num-buffers=20 noise=4 clutter=6 occlusion=1 behaviours=random seed=" +
                               std::to_string(seed),
                           "video/x-raw,format=I420,width=96,height=72,framerate=30/1");
    std::vector<GstBuffer*> bufs = pull_all(h);
    gst_harness_teardown(h);
    return bufs;
  };
  std::vector<GstBuffer*> a = run(5), b = run(5), c = run(6);
  ASSERT_EQ(a.size(), 20u);
  ASSERT_EQ(b.size(), 20u);
  ASSERT_EQ(c.size(), 20u);
  bool any_diff = false;
  for (std::size_t i = 0; i < a.size(); ++i) {
    GstMapInfo ma, mb, mc;
    gst_buffer_map(a[i], &ma, GST_MAP_READ);
    gst_buffer_map(b[i], &mb, GST_MAP_READ);
    gst_buffer_map(c[i], &mc, GST_MAP_READ);
    ASSERT_EQ(ma.size, mb.size);
    EXPECT_EQ(std::memcmp(ma.data, mb.data, ma.size), 0) << "frame " << i;
    any_diff = any_diff || std::memcmp(ma.data, mc.data, ma.size) != 0;
    gst_buffer_unmap(a[i], &ma);
    gst_buffer_unmap(b[i], &mb);
    gst_buffer_unmap(c[i], &mc);
  }
  EXPECT_TRUE(any_diff);
  unref_all(a);
  unref_all(b);
  unref_all(c);
}

TEST(HumanoidSrc, OcclusionHidesMarkersInTheTruth) {
  GstHarness* h =
      source("noise=0 variation=0 occlusion=1 rest-frames=0 duration=1 behaviours=M3 repetitions=1",
             "video/x-raw,format=BGR,width=160,height=120,framerate=30/1");
  std::vector<GstBuffer*> bufs = pull_all(h);
  ASSERT_EQ(bufs.size(), 30u);
  std::size_t hidden = 0, seen = 0;
  for (GstBuffer* b : bufs) {
    const Truth t = truth_of(b);
    for (const auto& m : t.frame.markers) {
      if (m.visible) {
        ++seen;
      } else {
        ++hidden;
        EXPECT_TRUE(std::isnan(m.p[0]));
      }
    }
  }
  EXPECT_GT(hidden, 10u);
  EXPECT_GT(seen, hidden);
  unref_all(bufs);
  gst_harness_teardown(h);
}

TEST(HumanoidSrc, MetasSurviveConvertScaleQueueTee) {
  init_gst();
  GstHarness* h = gst_harness_new_parse(
      "humanoidsrc noise=0 num-buffers=5 ! video/x-raw,format=BGR,width=640,height=480 ! "
      "tee name=ref ! queue ! videoconvert ! videoscale ! "
      "video/x-raw,format=I420,width=320,height=240 ! queue ! tee ! queue");
  gst_harness_play(h);
  std::vector<GstBuffer*> bufs = pull_all(h);
  ASSERT_EQ(bufs.size(), 5u);
  // The same frames straight from the source.
  GstHarness* ref = source("noise=0 num-buffers=5", "video/x-raw,format=BGR,width=640,height=480");
  std::vector<GstBuffer*> direct = pull_all(ref);
  ASSERT_EQ(direct.size(), 5u);
  for (std::size_t i = 0; i < bufs.size(); ++i) {
    ASSERT_EQ(gst_buffer_get_size(bufs[i]), 320u * 240u * 3 / 2);
    const auto label = mimic::gst::get_label_meta(bufs[i]);
    ASSERT_TRUE(label.has_value()) << "label lost, buffer " << i;
    EXPECT_EQ(*label, "rest");
    Truth scaled = truth_of(bufs[i]), full = truth_of(direct[i]);
    EXPECT_EQ(scaled.width, 320);
    EXPECT_EQ(scaled.height, 240);
    EXPECT_EQ(scaled.layout, hm::layout());
    for (std::size_t k = 0; k < hm::kMarkerCount; ++k) {
      ASSERT_TRUE(scaled.frame.markers[k].visible);
      EXPECT_DOUBLE_EQ(scaled.frame.markers[k].p[0], full.frame.markers[k].p[0] / 2);
      EXPECT_DOUBLE_EQ(scaled.frame.markers[k].p[1], full.frame.markers[k].p[1] / 2);
    }
  }
  unref_all(bufs);
  unref_all(direct);
  gst_harness_teardown(ref);
  gst_harness_teardown(h);
}

TEST(HumanoidSrc, VideoflipDropsTheCoordinatesButKeepsTheLabel) {
  init_gst();
  GstHarness* h = gst_harness_new_parse(
      "humanoidsrc num-buffers=2 ! video/x-raw,format=BGRx,width=160,height=120 ! "
      "videoflip video-direction=horiz");
  gst_harness_play(h);
  std::vector<GstBuffer*> bufs = pull_all(h);
  ASSERT_EQ(bufs.size(), 2u);
  for (GstBuffer* b : bufs) {
    mimic::Layout l;
    mimic::Frame f;
    EXPECT_FALSE(mimic::gst::get_markers_meta(b, mimic::gst::kTruthMeta, l, f));
    EXPECT_EQ(mimic::gst::get_label_meta(b).value_or(""), "rest");
  }
  unref_all(bufs);
  gst_harness_teardown(h);
}

TEST(HumanoidSrc, BadBehaviourListIsAnElementError) {
  init_gst();
  const std::string err = run_until_error_or_eos("humanoidsrc behaviours=M1,M9 ! fakesink");
  EXPECT_NE(err.find("humanoidsrc"), std::string::npos) << err;
  EXPECT_NE(err.find("item 2"), std::string::npos) << err;
  EXPECT_NE(err.find("M9"), std::string::npos) << err;
}

TEST(HumanoidSrc, PropertiesAreDocumented) {
  init_gst();
  GstElement* e = gst_element_factory_make("humanoidsrc", nullptr);
  ASSERT_NE(e, nullptr);
  for (const char* name : {"behaviours", "repetitions", "combinations", "seed", "noise", "blur",
                           "clutter", "occlusion", "variation", "rest-frames", "duration",
                           "marker-radius", "is-live", "num-buffers"}) {
    GParamSpec* p = g_object_class_find_property(G_OBJECT_GET_CLASS(e), name);
    ASSERT_NE(p, nullptr) << name;
    EXPECT_GT(std::strlen(g_param_spec_get_blurb(p)), 10u) << name;
  }
  gst_object_unref(e);
}

TEST(HumanoidSrc, LiveSourceReportsOneFrameOfLatency) {
  init_gst();
  GstHarness* h = gst_harness_new_parse("humanoidsrc is-live=true num-buffers=2");
  gst_harness_use_systemclock(h);  // a live source waits for the clock
  gst_harness_set_sink_caps_str(h, "video/x-raw,format=BGR,width=64,height=48,framerate=25/1");
  gst_harness_play(h);
  GstBuffer* b = gst_harness_pull(h);
  ASSERT_NE(b, nullptr);
  gst_buffer_unref(b);
  GstQuery* q = gst_query_new_latency();
  ASSERT_TRUE(gst_pad_peer_query(h->sinkpad, q));
  gboolean live = FALSE;
  GstClockTime min = 0, max = 0;
  gst_query_parse_latency(q, &live, &min, &max);
  EXPECT_TRUE(live);
  EXPECT_EQ(min, GST_SECOND / 25);
  gst_query_unref(q);
  gst_harness_teardown(h);
}

// A finite schedule answers the duration query with its exact length (issue #14: `mimic run`
// shows the ETA from it): the frames it then produces, whatever the speed variation drew.
TEST(HumanoidSrc, DurationIsTheScheduleLength) {
  GstHarness* h = source("rest-frames=2 duration=0.5 behaviours=\"M2+M5, M1\" repetitions=2",
                         "video/x-raw,format=BGR,width=64,height=48,framerate=30/1");
  GstBuffer* first = gst_harness_pull(h);
  ASSERT_NE(first, nullptr);
  gint64 duration = -1;
  ASSERT_TRUE(gst_element_query_duration(h->element, GST_FORMAT_TIME, &duration));
  std::vector<GstBuffer*> bufs = pull_all(h);
  bufs.push_back(first);
  EXPECT_EQ(duration, gint64(gst_util_uint64_scale(bufs.size(), GST_SECOND, 30)))
      << bufs.size() << " frames";
  unref_all(bufs);
  gst_harness_teardown(h);
  // An endless schedule has no duration: the query fails or answers -1 (GStreamer's unknown).
  h = source("repetitions=0", "video/x-raw,format=BGR,width=64,height=48,framerate=30/1");
  gst_buffer_unref(gst_harness_pull(h));
  duration = 0;
  if (gst_element_query_duration(h->element, GST_FORMAT_TIME, &duration)) {
    EXPECT_EQ(duration, -1);
  }
  gst_harness_teardown(h);
}
