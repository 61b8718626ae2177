// Throughput of the marker CSV writer and reader, and of the MSR Action3D skeleton reader.
// Usage: bench_io [MSR_DIR]. Prints one JSON object; run by tests/bench/bench_io.sh.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include "core/atomic_file.hpp"
#include "core/marker_csv.hpp"
#include "core/msr_action3d.hpp"

using namespace mimic;
using Clock = std::chrono::steady_clock;

template <class F>
double median_seconds(int reps, F&& f) {
  std::vector<double> t;
  for (int r = 0; r < reps; ++r) {
    auto t0 = Clock::now();
    f();
    t.push_back(std::chrono::duration<double>(Clock::now() - t0).count());
  }
  std::sort(t.begin(), t.end());
  return t[t.size() / 2];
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
  const double tw = median_seconds(5, [&] { text = marker_csv(f); });
  std::size_t rows = 0;
  const double tr =
      median_seconds(5, [&] { rows = parse_marker_csv(text, "bench").frames.size(); });
  if (rows != n) return 1;
  std::printf("{\"frames\": %zu, \"markers\": %zu, \"bytes\": %zu,\n", n, l.size(), text.size());
  std::printf(" \"write_s\": %.4f, \"write_frames_per_s\": %.0f, \"write_MB_per_s\": %.1f,\n", tw,
              double(n) / tw, double(text.size()) / tw / 1e6);
  std::printf(" \"read_s\": %.4f, \"read_frames_per_s\": %.0f, \"read_MB_per_s\": %.1f", tr,
              double(n) / tr, double(text.size()) / tr / 1e6);

  if (argc > 1) {
    // The real skeleton files, already in memory: parsing only.
    std::vector<std::pair<std::string, std::string>> files;
    for (const auto& e : msr::list_dataset(argv[1])) files.emplace_back(e.path, read_file(e.path));
    std::size_t frames = 0;
    const double ts = median_seconds(5, [&] {
      frames = 0;
      for (const auto& [p, t] : files)
        frames += msr::parse_skeleton(t, p, msr::parse_file_name(p)).stats.frames;
    });
    std::printf(",\n \"msr_files\": %zu, \"msr_frames\": %zu, \"msr_parse_s\": %.4f", files.size(),
                frames, ts);
  }
  std::printf("}\n");
  return 0;
}
