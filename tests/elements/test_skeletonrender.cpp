// skeletonrender: marker frames in, video of the figure out.
#include <gst/video/video.h>

#include <cmath>
#include <cstring>

#include "core/humanoid.hpp"
#include "element_test_support.hpp"

using namespace mimic_test;
namespace hm = mimic::humanoid;

namespace {

GstHarness* renderer(const char* props, const mimic::Layout& layout, const char* sink_caps) {
  init_gst();
  GstHarness* h = gst_harness_new_parse((std::string("skeletonrender ") + props).c_str());
  gst_harness_set_sink_caps_str(h, sink_caps);
  gst_harness_set_src_caps(h, mimic::gst::markers_caps(layout, 30, 1));
  return h;
}

GstBuffer* marker_buffer(const mimic::Layout& layout, const mimic::Frame& f, GstClockTime pts) {
  GstBuffer* b = mimic::gst::frame_to_buffer(layout, f);
  GST_BUFFER_PTS(b) = pts;
  GST_BUFFER_DURATION(b) = GST_SECOND / 30;
  return b;
}

struct Bgr {
  GstVideoInfo info;
  GstVideoFrame frame;
  Bgr(GstHarness* h, GstBuffer* b) {
    GstCaps* caps = gst_pad_get_current_caps(h->sinkpad);
    gst_video_info_from_caps(&info, caps);
    gst_caps_unref(caps);
    gst_video_frame_map(&frame, &info, b, GST_MAP_READ);
  }
  ~Bgr() { gst_video_frame_unmap(&frame); }
  const guint8* at(int x, int y) const {
    return static_cast<const guint8*>(GST_VIDEO_FRAME_PLANE_DATA(&frame, 0)) +
           y * GST_VIDEO_FRAME_PLANE_STRIDE(&frame, 0) + x * 3;
  }
  std::size_t non_background(const guint8 bg[3]) const {
    std::size_t n = 0;
    for (int y = 0; y < info.height; ++y)
      for (int x = 0; x < info.width; ++x) n += std::memcmp(at(x, y), bg, 3) != 0;
    return n;
  }
};

mimic::Frame standing_humanoid(int w, int h) {
  const hm::Skeleton s = hm::pose_skeleton(hm::Body::standard(w, h), hm::Pose{});
  mimic::Frame f(hm::kMarkerCount);
  for (std::size_t k = 0; k < hm::kMarkerCount; ++k)
    f.markers[k] = mimic::Marker::at(s.markers[k].x, s.markers[k].y);
  return f;
}

}  // namespace

TEST(SkeletonRender, DrawsMarkersWhereTheyAreWithFitNone) {
  GstHarness* h = renderer("fit=none marker-radius=4 background=0xff000000", hm::layout(),
                           "video/x-raw,format=BGR,width=320,height=240");
  mimic::Frame f = standing_humanoid(320, 240);
  f.label = "M1";
  f.markers[hm::kLFoot] = mimic::Marker{};  // missing: not drawn
  ASSERT_EQ(gst_harness_push(h, marker_buffer(hm::layout(), f, 5 * GST_SECOND)), GST_FLOW_OK);
  GstBuffer* out = gst_harness_pull(h);
  ASSERT_NE(out, nullptr);
  EXPECT_EQ(GST_BUFFER_PTS(out), 5 * GST_SECOND);
  EXPECT_EQ(GST_BUFFER_DURATION(out), GST_SECOND / 30);
  EXPECT_EQ(mimic::gst::get_label_meta(out).value_or(""), "M1");
  {
    Bgr img(h, out);
    EXPECT_EQ(img.info.width, 320);
    EXPECT_EQ(img.info.height, 240);
    EXPECT_EQ(GST_VIDEO_INFO_FPS_N(&img.info), 30);
    for (std::size_t k = 0; k < hm::kMarkerCount; ++k) {
      if (k == hm::kLFoot) continue;
      const guint8* px = img.at(int(f.markers[k].p[0]), int(f.markers[k].p[1]));
      EXPECT_EQ(px[0], hm::kMarkers[k].bgr[0]) << hm::kMarkers[k].name;
      EXPECT_EQ(px[1], hm::kMarkers[k].bgr[1]) << hm::kMarkers[k].name;
      EXPECT_EQ(px[2], hm::kMarkers[k].bgr[2]) << hm::kMarkers[k].name;
    }
    // The missing foot (and its bone) is not drawn: its place stays background.
    const mimic::Marker lf = standing_humanoid(320, 240).markers[hm::kLFoot];
    const guint8* px = img.at(int(lf.p[0]), int(lf.p[1]) + 3);
    EXPECT_EQ(px[0] + px[1] + px[2], 0);
    // Bones: the middle of neck-waist is bone-coloured (0x303030, the default).
    const auto &a = f.markers[hm::kNeck], &b = f.markers[hm::kWaist];
    const guint8* mid = img.at(int((a.p[0] + b.p[0]) / 2), int((a.p[1] + b.p[1]) / 2));
    EXPECT_EQ(mid[0], 0x30);
    const guint8 bg[3] = {0, 0, 0};
    // A figure is drawn (bones with outlines, joints, the head's circle), not the picture
    // filled: under a tenth of its 76800 pixels.
    EXPECT_GT(img.non_background(bg), 400u);
    EXPECT_LT(img.non_background(bg), 7680u);
  }
  // The drawn positions ride along as truth (equal here, fit=none).
  mimic::Layout l;
  mimic::Frame drawn;
  ASSERT_TRUE(mimic::gst::get_markers_meta(out, mimic::gst::kTruthMeta, l, drawn));
  EXPECT_NEAR(drawn.markers[hm::kHead].p[0], f.markers[hm::kHead].p[0], 1.0 / 32);
  EXPECT_FALSE(drawn.markers[hm::kLFoot].visible);
  gst_buffer_unref(out);
  gst_harness_teardown(h);
}

TEST(SkeletonRender, FitAutoKeepsAStableScale) {
  // Unit-square coordinates (like normalised data): fit=auto must blow them up to the picture.
  mimic::Layout l({"a", "b", "c"}, 2, {{0, 1}, {1, 2}});
  GstHarness* h = renderer("background=0xff000000 marker-radius=3", l,
                           "video/x-raw,format=BGR,width=200,height=200");
  mimic::Frame f(3);
  f.markers[0] = mimic::Marker::at(0.0, 0.0);
  f.markers[1] = mimic::Marker::at(0.5, 1.0);
  f.markers[2] = mimic::Marker::at(1.0, 0.0);
  ASSERT_EQ(gst_harness_push(h, marker_buffer(l, f, 0)), GST_FLOW_OK);
  f.markers[2] = mimic::Marker::at(1.0, 0.5);  // one marker moves inside the view
  ASSERT_EQ(gst_harness_push(h, marker_buffer(l, f, GST_SECOND / 30)), GST_FLOW_OK);
  f.markers[2] = mimic::Marker::at(3.0, 0.5);  // far out: the view grows
  ASSERT_EQ(gst_harness_push(h, marker_buffer(l, f, 2 * GST_SECOND / 30)), GST_FLOW_OK);
  mimic::Frame d[3];
  for (auto& di : d) {
    GstBuffer* out = gst_harness_pull(h);
    ASSERT_NE(out, nullptr);
    mimic::Layout got;
    ASSERT_TRUE(mimic::gst::get_markers_meta(out, mimic::gst::kTruthMeta, got, di));
    gst_buffer_unref(out);
  }
  // Frame 0: the unit figure fills the picture with a 30% margin: 200 px / 1.6 = 125 px per unit.
  const double span0 = d[0].markers[2].p[0] - d[0].markers[0].p[0];
  EXPECT_NEAR(span0, 125.0, 0.2);
  EXPECT_NEAR(d[0].markers[0].p[0], 37.5, 0.2);
  // Frame 1: same scale, markers 0 and 1 where they were.
  EXPECT_DOUBLE_EQ(d[1].markers[0].p[0], d[0].markers[0].p[0]);
  EXPECT_DOUBLE_EQ(d[1].markers[1].p[1], d[0].markers[1].p[1]);
  EXPECT_NEAR(d[1].markers[2].p[1] - d[1].markers[0].p[1], 62.5, 0.2);
  // Frame 2: everything still inside the picture.
  for (const auto& m : d[2].markers) {
    EXPECT_GE(m.p[0], 0.0);
    EXPECT_LE(m.p[0], 200.0);
    EXPECT_GE(m.p[1], 0.0);
    EXPECT_LE(m.p[1], 200.0);
  }
  gst_harness_teardown(h);
}

TEST(SkeletonRender, OutputsOtherFormatsAndHonoursSizeProperties) {
  for (const char* fmt : {"I420", "RGBx", "NV12"}) {
    GstHarness* h = renderer("width=128 height=96", hm::layout(),
                             (std::string("video/x-raw,format=") + fmt).c_str());
    ASSERT_EQ(gst_harness_push(h, marker_buffer(hm::layout(), standing_humanoid(640, 480), 0)),
              GST_FLOW_OK);
    GstBuffer* out = gst_harness_pull(h);
    ASSERT_NE(out, nullptr);
    GstCaps* caps = gst_pad_get_current_caps(h->sinkpad);
    GstVideoInfo info;
    ASSERT_TRUE(gst_video_info_from_caps(&info, caps));
    gst_caps_unref(caps);
    EXPECT_STREQ(gst_video_format_to_string(GST_VIDEO_INFO_FORMAT(&info)), fmt);
    EXPECT_EQ(info.width, 128);
    EXPECT_EQ(info.height, 96);
    EXPECT_EQ(gst_buffer_get_size(out), GST_VIDEO_INFO_SIZE(&info));
    gst_buffer_unref(out);
    gst_harness_teardown(h);
  }
}

TEST(SkeletonRender, WrongBufferSizeIsAnElementError) {
  GstHarness* h = renderer("", hm::layout(), "video/x-raw,format=BGR,width=64,height=48");
  GstBus* bus = gst_bus_new();
  gst_element_set_bus(h->element, bus);
  GstBuffer* bad = gst_buffer_new_allocate(nullptr, 24, nullptr);
  EXPECT_EQ(gst_harness_push(h, bad), GST_FLOW_ERROR);
  const std::vector<std::string> e = mimic_test::errors(bus, /*with_debug=*/true);
  ASSERT_EQ(e.size(), 1u);
  EXPECT_NE(e[0].find("does not match the layout"), std::string::npos) << e[0];
  EXPECT_NE(e[0].find(" | "), std::string::npos) << e[0];
  EXPECT_NE(e[0].find("24 bytes", e[0].find(" | ")), std::string::npos) << e[0];
  gst_element_set_bus(h->element, nullptr);
  gst_object_unref(bus);
  gst_harness_teardown(h);
}

TEST(SkeletonRender, PropertiesAreDocumented) {
  init_gst();
  GstElement* e = gst_element_factory_make("skeletonrender", nullptr);
  ASSERT_NE(e, nullptr);
  for (const char* name : {"width", "height", "background", "bone-colour", "marker-radius",
                           "bone-thickness", "show-labels", "show-behaviour", "fit", "margin"}) {
    GParamSpec* p = g_object_class_find_property(G_OBJECT_GET_CLASS(e), name);
    ASSERT_NE(p, nullptr) << name;
    EXPECT_GT(std::strlen(g_param_spec_get_blurb(p)), 10u) << name;
  }
  gst_object_unref(e);
}

TEST(SkeletonRender, PlaysTheHumanoidThroughEncParse) {
  init_gst();
  GstHarness* h = gst_harness_new_parse(
      "humanoidsrc num-buffers=10 behaviours=M3 rest-frames=0 ! "
      "video/x-raw,width=320,height=240 ! markerenc meta=truth ! markerparse ! "
      "skeletonrender fit=none background=0xff000000");
  gst_harness_set_sink_caps_str(h, "video/x-raw,format=BGR,width=320,height=240");
  gst_harness_play(h);
  std::vector<GstBuffer*> bufs = pull_all(h);
  ASSERT_EQ(bufs.size(), 10u);
  for (std::size_t i = 0; i < bufs.size(); ++i) {
    EXPECT_EQ(GST_BUFFER_PTS(bufs[i]), gst_util_uint64_scale(i, GST_SECOND, 30));
    EXPECT_EQ(mimic::gst::get_label_meta(bufs[i]).value_or(""), "M3");
    mimic::Layout l;
    mimic::Frame drawn;
    ASSERT_TRUE(mimic::gst::get_markers_meta(bufs[i], mimic::gst::kTruthMeta, l, drawn));
    Bgr img(h, bufs[i]);
    // fit=none: the virtual robot's hand is drawn where the performer's hand was.
    const auto& hand = drawn.markers[hm::kLHand];
    ASSERT_TRUE(hand.visible);
    const guint8* px = img.at(int(hand.p[0]), int(hand.p[1]));
    EXPECT_EQ(px[0], hm::kMarkers[hm::kLHand].bgr[0]);
    EXPECT_EQ(px[1], hm::kMarkers[hm::kLHand].bgr[1]);
    EXPECT_EQ(px[2], hm::kMarkers[hm::kLHand].bgr[2]);
  }
  unref_all(bufs);
  gst_harness_teardown(h);
}
