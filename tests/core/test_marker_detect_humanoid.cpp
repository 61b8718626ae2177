// markertrack's detector against the humanoid figure's ground truth (core/humanoid.hpp), at
// 640x480 with camera noise, stray blobs in marker colours and an occluder crossing the figure.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <opencv2/imgproc.hpp>

#include "core/humanoid.hpp"
#include "core/marker_detect.hpp"
#include "track_score.hpp"

using namespace mimic;

namespace {

using track_test::Score;

Score run(const humanoid::SceneOptions& scene, humanoid::PerformerOptions perf, PixelFormat fmt,
          std::size_t max_frames) {
  humanoid::Renderer renderer(scene);
  humanoid::Performer performer(perf, humanoid::Body::standard(scene.width, scene.height));
  MarkerDetector det(default_marker_profile());
  Score s;
  cv::Mat bgr, conv;
  for (std::size_t i = 0; i < max_frames; ++i) {
    auto st = performer.next();
    if (!st) break;
    const Frame truth = renderer.render(st->body, st->pose, st->occluder, st->frame, bgr);
    ImageView v;
    if (fmt == PixelFormat::BGR) {
      v = packed_view(fmt, bgr.data, bgr.cols, bgr.rows, int(bgr.step));
    } else {
      cv::cvtColor(bgr, conv, cv::COLOR_BGR2YUV_I420);
      const int w = bgr.cols, h = bgr.rows;
      v.format = PixelFormat::I420;
      v.width = w;
      v.height = h;
      v.data[0] = conv.data;
      v.stride[0] = w;
      v.data[1] = conv.data + w * h;
      v.stride[1] = w / 2;
      v.data[2] = conv.data + w * h + (w / 2) * (h / 2);
      v.stride[2] = w / 2;
      v.chroma_h_cosited = v.chroma_v_cosited = true;  // OpenCV's 4:2:0 sampling
    }
    const auto& res = det.detect(v);
    Frame found(res.size());
    for (std::size_t k = 0; k < res.size(); ++k)
      if (res[k].visible) found.markers[k] = Marker::at(res[k].x, res[k].y);
    track_test::compare(truth, found, s);
  }
  return s;
}

void report(const char* what, const Score& s) { std::printf("%s: %s\n", what, s.str().c_str()); }

}  // namespace

TEST(TrackHumanoid, AccurateWithNoiseClutterAndOcclusion) {
  humanoid::SceneOptions scene;
  scene.noise = 4;
  scene.clutter = 8;
  scene.seed = 3;
  humanoid::PerformerOptions perf;
  perf.behaviours = {"M3", "M1+M6"};
  perf.occlusion = 1.0;  // an occluder crosses in every performance
  perf.seed = 5;
  const Score s = run(scene, perf, PixelFormat::BGR, 100000);
  report("BGR", s);
  EXPECT_GT(s.hidden, 80) << "the test must include hidden markers";
  EXPECT_LE(s.mean_error(), 0.5);
  EXPECT_GE(s.found_rate(), 0.995);
  EXPECT_EQ(s.swaps, 0);
  EXPECT_EQ(s.hidden_reported, 0);
}

TEST(TrackHumanoid, AccurateOnI420Planes) {
  humanoid::SceneOptions scene;
  scene.noise = 4;
  scene.clutter = 8;
  scene.seed = 11;
  humanoid::PerformerOptions perf;
  perf.behaviours = {"M6", "M2+M5"};
  perf.occlusion = 1.0;
  perf.seed = 2;
  const Score s = run(scene, perf, PixelFormat::I420, 100000);
  report("I420", s);
  EXPECT_GT(s.hidden, 50);
  EXPECT_LE(s.mean_error(), 0.5);
  EXPECT_GE(s.found_rate(), 0.995);
  EXPECT_EQ(s.swaps, 0);
  EXPECT_EQ(s.hidden_reported, 0);
}
