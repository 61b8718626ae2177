// CPU cost of drawing the built-in performer (core/humanoid.hpp) per frame, at 640x480, for the
// scene options that matter. Prints one JSON object; run by tests/bench/bench_stream.sh.
#include <algorithm>
#include <cstdio>
#include <ctime>
#include <vector>

#include "core/humanoid.hpp"

using namespace mimic::humanoid;

namespace {

double cpu_seconds() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return double(ts.tv_sec) + 1e-9 * double(ts.tv_nsec);
}

// Median over 5 runs of the CPU milliseconds per frame of `frames` frames of a performance.
double ms_per_frame(const SceneOptions& so, int frames) {
  std::vector<double> runs;
  for (int r = 0; r < 5; ++r) {
    Renderer renderer(so);
    PerformerOptions po;
    po.behaviours = {"M3+M6"};
    po.repetitions = 0;
    po.rest_frames = 0;
    po.occlusion = 0.5;
    po.seed = 1;
    Performer performer(po, Body::standard(so.width, so.height));
    cv::Mat img;
    const double t0 = cpu_seconds();
    for (int i = 0; i < frames; ++i) {
      auto s = performer.next();
      renderer.render(s->body, s->pose, s->occluder, s->frame, img);
    }
    runs.push_back((cpu_seconds() - t0) * 1e3 / frames);
  }
  std::sort(runs.begin(), runs.end());
  return runs[runs.size() / 2];
}

}  // namespace

int main() {
  const int n = 120;
  struct Case {
    const char* name;
    SceneOptions so;
  } cases[] = {
      {"640x480 clean", {640, 480, 0.0, 0.0, 0, 1}},
      {"640x480 noise=2 (default)", {640, 480, 2.0, 0.0, 0, 1}},
      {"640x480 noise=2 blur=1 clutter=20", {640, 480, 2.0, 1.0, 20, 1}},
      {"320x240 noise=2", {320, 240, 2.0, 0.0, 0, 1}},
      {"1280x720 noise=2", {1280, 720, 2.0, 0.0, 0, 1}},
  };
  std::printf("{\n  \"frames_per_run\": %d,\n  \"cpu_ms_per_frame\": {\n", n);
  for (std::size_t i = 0; i < std::size(cases); ++i)
    std::printf("    \"%s\": %.3f%s\n", cases[i].name, ms_per_frame(cases[i].so, n),
                i + 1 < std::size(cases) ? "," : "");
  std::printf("  }\n}\n");
  return 0;
}
