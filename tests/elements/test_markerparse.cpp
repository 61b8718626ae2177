// markerparse through GstHarness and pipelines: marker CSV text in, marker streams out, and the
// round trip from markerenc (whose own tests are in test_markerenc.cpp).
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>

#include "core/humanoid.hpp"
#include "core/marker_csv.hpp"
#include "core/msr_action3d.hpp"
#include "element_test_support.hpp"

using namespace mimic_test;
namespace hm = mimic::humanoid;
namespace fs = std::filesystem;

namespace {

std::string tmp_dir() { return mimic_test::temp_dir("markerparse"); }

// What the encoder writes for these frames (all buffers concatenated).
std::string encode(const mimic::Layout& layout, const std::vector<mimic::Frame>& frames,
                   std::vector<GstClockTime> pts, int fps) {
  GstHarness* h = gst_harness_new("markerenc");
  gst_harness_set_src_caps(h, mimic::gst::markers_caps(layout, fps, 1));
  for (std::size_t i = 0; i < frames.size(); ++i) {
    GstBuffer* b = mimic::gst::frame_to_buffer(layout, frames[i]);
    GST_BUFFER_PTS(b) = pts[i];
    GST_BUFFER_DURATION(b) = GST_SECOND / fps;
    EXPECT_EQ(gst_harness_push(h, b), GST_FLOW_OK);
  }
  std::string text;
  bool first = true;
  while (GstBuffer* b = gst_harness_try_pull(h)) {
    EXPECT_EQ(GST_BUFFER_FLAG_IS_SET(b, GST_BUFFER_FLAG_HEADER), first);
    first = false;
    text += buffer_text(b);
    gst_buffer_unref(b);
  }
  GstCaps* caps = gst_pad_get_current_caps(h->sinkpad);
  EXPECT_TRUE(caps &&
              gst_structure_has_name(gst_caps_get_structure(caps, 0), mimic::gst::kCsvCapsName));
  if (caps) gst_caps_unref(caps);
  gst_harness_teardown(h);
  return text;
}

// Feeds `text` to markerparse in chunks of `chunk` bytes, then EOS; returns the buffers.
std::vector<GstBuffer*> parse(const std::string& text, std::size_t chunk, GstHarness** out_h) {
  GstHarness* h = gst_harness_new("markerparse");
  gst_harness_set_src_caps_str(h, "text/x-csv");
  for (std::size_t i = 0; i < text.size(); i += chunk) {
    const std::string piece = text.substr(i, chunk);
    GstBuffer* b = gst_buffer_new_allocate(nullptr, piece.size(), nullptr);
    gst_buffer_fill(b, 0, piece.data(), piece.size());
    EXPECT_EQ(gst_harness_push(h, b), GST_FLOW_OK) << "chunk at " << i;
  }
  EXPECT_TRUE(gst_harness_push_event(h, gst_event_new_eos()));
  std::vector<GstBuffer*> bufs = pull_all(h);
  *out_h = h;
  return bufs;
}

bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

std::string error_of(GstBus* bus) { return mimic_test::first_error(bus); }

}  // namespace

TEST(MarkerParse, RoundTripIsExactForAnyChunking) {
  init_gst();
  const mimic::Layout layout({"a", "b", "c"}, 2, {{0, 1}, {1, 2}});
  std::vector<mimic::Frame> frames;
  std::vector<GstClockTime> pts;
  for (int i = 0; i < 25; ++i) {
    mimic::Frame f(3);
    f.markers[0] = mimic::Marker::at(0.1 + 0.2 * i, -0.0 + 1e-7 * i, mimic::kNaN, 1.0);
    f.markers[1] = mimic::Marker::at(123456.789 / (i + 1), 1.0 / 3.0, mimic::kNaN, 0.25);
    if (i % 4 != 1) f.markers[2] = mimic::Marker::at(5e-310, 9999999.5, mimic::kNaN, 0.0);
    f.label = i < 10 ? "rest" : "M2+M5";
    frames.push_back(f);
    pts.push_back(GstClockTime(i) * 66666667 + 1234567);  // arbitrary nanoseconds
  }
  const std::string text = encode(layout, frames, pts, 15);
  ASSERT_EQ(text.rfind("# mimic markers v1\n", 0), 0u) << text.substr(0, 80);
  EXPECT_NE(text.find("# fps: 15\n"), std::string::npos);
  for (std::size_t chunk : {std::size_t(1), std::size_t(3), std::size_t(7), std::size_t(64),
                            std::size_t(4096), text.size()}) {
    GstHarness* h = nullptr;
    std::vector<GstBuffer*> bufs = parse(text, chunk, &h);
    ASSERT_EQ(bufs.size(), frames.size()) << "chunk " << chunk;
    GstCaps* caps = gst_pad_get_current_caps(h->sinkpad);
    ASSERT_NE(caps, nullptr);
    auto got_layout = mimic::gst::layout_from_caps(caps);
    ASSERT_TRUE(got_layout.has_value());
    EXPECT_EQ(*got_layout, layout);
    gint n = 0, d = 0;
    EXPECT_TRUE(gst_structure_get_fraction(gst_caps_get_structure(caps, 0), "framerate", &n, &d));
    EXPECT_EQ(n, 15);
    EXPECT_EQ(d, 1);
    gst_caps_unref(caps);
    for (std::size_t i = 0; i < bufs.size(); ++i) {
      EXPECT_EQ(GST_BUFFER_PTS(bufs[i]), pts[i]) << "frame " << i << " chunk " << chunk;
      EXPECT_EQ(GST_BUFFER_DURATION(bufs[i]), GstClockTime(66666667));
      mimic::Frame f;
      ASSERT_TRUE(mimic::gst::buffer_to_frame(bufs[i], layout, f));
      EXPECT_EQ(f.label, frames[i].label);
      for (std::size_t k = 0; k < 3; ++k) {
        ASSERT_EQ(f.markers[k].visible, frames[i].markers[k].visible) << i << "/" << k;
        if (!f.markers[k].visible) continue;
        EXPECT_TRUE(same_bits(f.markers[k].p[0], frames[i].markers[k].p[0])) << i << "/" << k;
        EXPECT_TRUE(same_bits(f.markers[k].p[1], frames[i].markers[k].p[1])) << i << "/" << k;
        EXPECT_TRUE(same_bits(f.markers[k].confidence, frames[i].markers[k].confidence));
      }
    }
    unref_all(bufs);
    gst_harness_teardown(h);
  }
}

TEST(MarkerParse, HumanoidTruthRecordedWithFilesinkReplaysIdentically) {
  init_gst();
  const std::string path = tmp_dir() + "/humanoid_truth.csv";
  const std::string props =
      "humanoidsrc num-buffers=40 seed=9 occlusion=1 duration=1 rest-frames=4 behaviours=M2+M5,M1";
  const std::string err = run_until_error_or_eos(
      props +
      " ! video/x-raw,width=320,height=240 ! markerenc meta=truth ! filesink location=" + path);
  ASSERT_EQ(err, "");
  // The truth straight from the source.
  GstHarness* src = gst_harness_new_parse(props.c_str());
  gst_harness_set_sink_caps_str(src, "video/x-raw,format=BGR,width=320,height=240");
  gst_harness_play(src);
  std::vector<GstBuffer*> video = pull_all(src);
  ASSERT_EQ(video.size(), 40u);
  // Replay.
  GstHarness* h =
      gst_harness_new_parse(("filesrc blocksize=97 location=" + path + " ! markerparse").c_str());
  gst_harness_play(h);
  std::vector<GstBuffer*> replay = pull_all(h);
  ASSERT_EQ(replay.size(), video.size());
  std::size_t hidden = 0;
  for (std::size_t i = 0; i < video.size(); ++i) {
    mimic::Layout l;
    mimic::Frame truth, back;
    ASSERT_TRUE(mimic::gst::get_markers_meta(video[i], mimic::gst::kTruthMeta, l, truth));
    ASSERT_TRUE(mimic::gst::buffer_to_frame(replay[i], hm::layout(), back));
    EXPECT_EQ(GST_BUFFER_PTS(replay[i]), GST_BUFFER_PTS(video[i]));
    EXPECT_EQ(back.label, mimic::gst::get_label_meta(video[i]).value_or("?"));
    for (std::size_t k = 0; k < hm::kMarkerCount; ++k) {
      ASSERT_EQ(back.markers[k].visible, truth.markers[k].visible);
      if (!truth.markers[k].visible) {
        ++hidden;
        continue;
      }
      EXPECT_TRUE(same_bits(back.markers[k].p[0], truth.markers[k].p[0]));
      EXPECT_TRUE(same_bits(back.markers[k].p[1], truth.markers[k].p[1]));
      EXPECT_TRUE(same_bits(back.markers[k].confidence, truth.markers[k].confidence));
    }
  }
  EXPECT_GT(hidden, 0u);  // the occluder was there, and missing markers round-trip as missing
  // The header says what the pixel coordinates refer to.
  const mimic::MarkerFile file = mimic::read_marker_file(path);
  EXPECT_EQ(file.header.get("video_width").value_or(""), "320");
  EXPECT_EQ(file.header.get("video_meta").value_or(""), "MimicTruthMeta");
  EXPECT_EQ(file.header.fps, 30.0);
  unref_all(video);
  unref_all(replay);
  gst_harness_teardown(src);
  gst_harness_teardown(h);
}

TEST(MarkerParse, MalformedFileIsAnErrorNamingFileLineColumn) {
  init_gst();
  const std::string path = tmp_dir() + "/bad.csv";
  {
    std::ofstream f(path);
    f << "# mimic markers v1\n# dims: 2\n# markers: a,b\n# fps: 10\n"
         "time,label,a.x,a.y,a.conf,b.x,b.y,b.conf\n"
         "0,rest,1,2,1,3,4,1\n"
         "0.1,rest,1,abc,1,3,4,1\n";
  }
  const std::string err =
      run_until_error_or_eos("filesrc location=" + path + " ! markerparse ! fakesink");
  EXPECT_NE(err.find(path + ":7:"), std::string::npos) << err;
  EXPECT_NE(err.find("abc"), std::string::npos) << err;
  EXPECT_NE(err.find("markerparse"), std::string::npos) << err;
}

TEST(MarkerParse, TruncatedAndEmptyInputAreErrors) {
  init_gst();
  const std::string good =
      "# mimic markers v1\n# dims: 2\n# markers: a\ntime,label,a.x,a.y,a.conf\n0,,1,2,1\n0.5,,1,2";
  for (const std::string& text : {good, std::string()}) {
    GstHarness* h = gst_harness_new("markerparse");
    GstBus* bus = gst_bus_new();
    gst_element_set_bus(h->element, bus);
    gst_harness_set_src_caps_str(h, "text/x-csv");
    if (!text.empty()) {
      GstBuffer* b = gst_buffer_new_allocate(nullptr, text.size(), nullptr);
      gst_buffer_fill(b, 0, text.data(), text.size());
      EXPECT_EQ(gst_harness_push(h, b), GST_FLOW_OK);
    }
    gst_harness_push_event(h, gst_event_new_eos());
    const std::string err = error_of(bus);
    if (text.empty()) {
      EXPECT_NE(err.find(":1:1: empty file"), std::string::npos) << err;
    } else {
      EXPECT_NE(err.find(":6:"), std::string::npos) << err;
      EXPECT_NE(err.find("truncated"), std::string::npos) << err;
    }
    gst_element_set_bus(h->element, nullptr);
    gst_object_unref(bus);
    gst_harness_teardown(h);
  }
}

TEST(MarkerParse, BinaryInputFailsFastWithoutBufferingForever) {
  init_gst();
  GstHarness* h = gst_harness_new("markerparse");
  GstBus* bus = gst_bus_new();
  gst_element_set_bus(h->element, bus);
  gst_harness_set_src_caps_str(h, "text/x-csv");
  // Newline-free junk: refused once it exceeds the longest line a marker file may have, without
  // waiting for EOS.
  const std::string junk(64 * 1024, '\x01');
  GstFlowReturn ret = GST_FLOW_OK;
  std::size_t pushed = 0;
  while (ret == GST_FLOW_OK && pushed < 2 * mimic::kMarkerCsvMaxLine) {
    GstBuffer* b = gst_buffer_new_allocate(nullptr, junk.size(), nullptr);
    gst_buffer_fill(b, 0, junk.data(), junk.size());
    ret = gst_harness_push(h, b);
    pushed += junk.size();
  }
  EXPECT_EQ(ret, GST_FLOW_ERROR);
  EXPECT_LE(pushed, mimic::kMarkerCsvMaxLine + 2 * junk.size());
  const std::string err = error_of(bus);
  EXPECT_NE(err.find(":1:"), std::string::npos) << err;
  gst_element_set_bus(h->element, nullptr);
  gst_object_unref(bus);
  gst_harness_teardown(h);
}

TEST(MarkerParse, ImportedMsrAction3DReplays) {
  init_gst();
  const std::string skel =
      std::string(MIMIC_SHARED_DIR) + "/data/msr-action3d-2d/a01_s01_e01_skeleton.txt";
  if (!fs::exists(skel))
    GTEST_SKIP() << "MSR Action3D (Li, Zhang & Liu, CVPR workshops 2010) not found at " << skel;
  const mimic::msr::SkeletonFile sk = mimic::msr::read_skeleton_file(skel);
  const std::string path = tmp_dir() + "/a01_s01_e01.csv";
  mimic::write_marker_file(path, sk.file);
  GstHarness* h = gst_harness_new_parse(("filesrc location=" + path + " ! markerparse").c_str());
  gst_harness_play(h);
  std::vector<GstBuffer*> bufs = pull_all(h);
  ASSERT_EQ(bufs.size(), sk.file.frames.size());
  GstCaps* caps = gst_pad_get_current_caps(h->sinkpad);
  auto layout = mimic::gst::layout_from_caps(caps);
  gst_caps_unref(caps);
  ASSERT_TRUE(layout.has_value());
  EXPECT_EQ(*layout, mimic::msr::layout());
  for (std::size_t j = 0; j < bufs.size(); ++j) {
    EXPECT_EQ(GST_BUFFER_PTS(bufs[j]), GstClockTime(std::llround(double(j) / 15.0 * 1e9))) << j;
    mimic::Frame f;
    ASSERT_TRUE(mimic::gst::buffer_to_frame(bufs[j], *layout, f));
    EXPECT_EQ(f.label, "high_arm_wave");
    for (std::size_t k = 0; k < layout->size(); ++k) {
      ASSERT_EQ(f.markers[k].visible, sk.file.frames[j].markers[k].visible);
      if (f.markers[k].visible) {
        EXPECT_EQ(f.markers[k].p[0], sk.file.frames[j].markers[k].p[0]);
      }
    }
  }
  unref_all(bufs);
  gst_harness_teardown(h);
}
