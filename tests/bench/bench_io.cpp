// Throughput of the marker CSV writer and reader, and of the MSR Action3D skeleton reader.
// Usage: bench_io [MSR_DIR]. Prints one JSON object; run by tests/bench/bench_io.sh.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <ctime>
#include <random>
#include <string>
#include <vector>

#include "base/atomic_file.hpp"
#include "base/read_file.hpp"
#include "core/marker_csv.hpp"
#include "core/msr_action3d.hpp"

using namespace mimic;
using Clock = std::chrono::steady_clock;

double cpu_now() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return double(ts.tv_sec) + 1e-9 * double(ts.tv_nsec);
}

// Median wall and CPU seconds over `reps` runs (CPU time is the steadier one on a shared machine).
struct Timing {
  double wall = 0, cpu = 0;
};
template <class F>
Timing median_seconds(int reps, F&& f) {
  std::vector<double> w, c;
  for (int r = 0; r < reps; ++r) {
    auto t0 = Clock::now();
    double c0 = cpu_now();
    f();
    c.push_back(cpu_now() - c0);
    w.push_back(std::chrono::duration<double>(Clock::now() - t0).count());
  }
  std::sort(w.begin(), w.end());
  std::sort(c.begin(), c.end());
  return {w[w.size() / 2], c[c.size() / 2]};
}

int main(int argc, char** argv) {
  // 20 markers, 2D, pixel-like coordinates with fractions, 5% missing: 100k frames.
  const Layout& l = msr::layout(2);
  MarkerFile f;
  f.header.layout = l;
  f.header.fps = 15;
  std::mt19937_64 rng(1);
  std::uniform_real_distribution<double> u(0, 320), c(0, 1);
  const std::size_t n = 100000;
  for (std::size_t j = 0; j < n; ++j) {
    Frame fr(l.size());
    fr.time = double(j) / 15.0;
    fr.label = "high_arm_wave";
    for (std::size_t k = 0; k < l.size(); ++k)
      if (rng() % 20) fr.markers[k] = Marker::at(u(rng), u(rng) * 0.75, kNaN, c(rng));
    f.frames.push_back(std::move(fr));
  }
  std::string text;
  const Timing tw = median_seconds(5, [&] { text = marker_csv(f); });
  std::size_t rows = 0;
  const Timing tr =
      median_seconds(5, [&] { rows = parse_marker_csv(text, "bench").frames.size(); });
  if (rows != n) return 1;
  std::printf("{\"frames\": %zu, \"markers\": %zu, \"bytes\": %zu,\n", n, l.size(), text.size());
  std::printf(" \"write_wall_s\": %.4f, \"write_cpu_s\": %.4f, \"write_frames_per_cpu_s\": %.0f,\n",
              tw.wall, tw.cpu, double(n) / tw.cpu);
  std::printf(
      " \"read_wall_s\": %.4f, \"read_cpu_s\": %.4f, \"read_frames_per_cpu_s\": %.0f, "
      "\"read_MB_per_cpu_s\": %.1f",
      tr.wall, tr.cpu, double(n) / tr.cpu, double(text.size()) / tr.cpu / 1e6);
  if (argc > 1) {
    // The real skeleton files, already in memory: parsing only.
    std::vector<std::pair<std::string, std::string>> files;
    for (const auto& e : msr::list_dataset(argv[1]))
      files.emplace_back(e.path, read_file(e.path, {"an MSR Action3D skeleton file", 64u << 20}));
    std::size_t frames = 0;
    const Timing ts = median_seconds(5, [&] {
      frames = 0;
      for (const auto& [p, t] : files)
        frames += msr::parse_skeleton(t, p, msr::parse_file_name(p)).stats.frames;
    });
    std::printf(
        ",\n \"msr_files\": %zu, \"msr_frames\": %zu, \"msr_parse_wall_s\": %.4f, "
        "\"msr_parse_cpu_s\": %.4f",
        files.size(), frames, ts.wall, ts.cpu);
  }
  std::printf("}\n");
  return 0;
}
