// Classification time in the stream: IncrementalPca::classify() of one sequence against a full
// store of exemplars, for the time-warped nearest neighbour (the default) and its peers (the
// frame-by-frame nearest neighbour, the class mean) on the same model.
//
//   bench_classify [CLASSES [PER_CLASS [Q [QUERIES]]]]      (defaults 8 100 32 400)
//
// The model: the defaults of core/defaults.hpp (k 8, window 0.15, mirrored matches on) with
// store-per-class = PER_CLASS, learned from CLASSES x PER_CLASS sequences of a 20-marker 2D body
// (d = 40, the MSR Action3D shape, marker names pairing the sides so mirroring is active): each
// class a smooth random trajectory, each sequence it with a random time warp, a phase shift,
// amplitude variation and noise. The queries are new sequences of the same kind. Prints a
// Markdown table (mean, median, 99th percentile, per sequence) and the ratios to the peers.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include "core/defaults.hpp"
#include "core/ipca.hpp"
#include "core/msr_action3d.hpp"

namespace {

using Eigen::MatrixXd;

struct Generator {
  Generator(int classes, int q, unsigned seed) : q(q), rng(seed) {
    std::normal_distribution<double> n01;
    for (int c = 0; c < classes; ++c) {
      // Per class: 40 coordinates, each a sum of 3 slow sines of random phase and amplitude.
      MatrixXd a(40, 3), p(40, 3);
      for (int i = 0; i < a.size(); ++i) {
        a.data()[i] = 0.3 * n01(rng);
        p.data()[i] = std::uniform_real_distribution<double>(0, 2 * std::numbers::pi)(rng);
      }
      amp.push_back(a);
      phase.push_back(p);
    }
  }
  mimic::Sequence next(int c, const std::string& label) {
    std::uniform_real_distribution<double> warp(-0.15, 0.15), shift(-0.08, 0.08), gain(0.8, 1.2);
    std::normal_distribution<double> noise(0, 0.02);
    const double w = warp(rng), s = shift(rng), g = gain(rng);
    mimic::Sequence seq;
    seq.label = label;
    seq.X.resize(40, q);
    for (int j = 0; j < q; ++j) {
      double t = double(j) / double(q - 1);
      t = std::clamp(t + w * t * (1 - t) * 4 + s, 0.0, 1.0);
      for (int i = 0; i < 40; ++i) {
        double v = (i % 2 ? -1.0 : 0.0) * double(i / 2) * 0.05;  // a rest pose
        for (int h = 0; h < 3; ++h)
          v += g * amp[std::size_t(c)](i, h) *
               std::sin(2 * std::numbers::pi * (h + 1) * t + phase[std::size_t(c)](i, h));
        seq.X(i, j) = v + noise(rng);
      }
    }
    return seq;
  }
  int q;
  std::mt19937 rng;
  std::vector<MatrixXd> amp, phase;
};

struct Timing {
  double mean = 0, median = 0, p99 = 0;
  double cpu_mean = 0, cpu_median = 0;  // this thread's CPU time: not inflated by preemption
  int right = 0;
};

// This thread's CPU time in ms (on a shared machine the wall time also counts the other
// sessions' turns on the core).
double thread_cpu_ms() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return double(t.tv_sec) * 1e3 + double(t.tv_nsec) * 1e-6;
}

Timing run(mimic::ClassifyBy by, int classes, int per_class, int q, int queries) {
  mimic::Config c = mimic::default_model_config();
  c.classify_by = by;
  c.store_per_class = std::size_t(per_class);
  mimic::IncrementalPca m(c);
  m.set_layout(mimic::msr::layout(2));
  mimic::PrepareConfig p = mimic::default_preparation(mimic::msr::layout(2));
  p.frames = std::size_t(q);
  m.set_preparation(p);
  Generator g(classes, q, 7);
  for (int r = 0; r < per_class; ++r)
    for (int k = 0; k < classes; ++k) m.update(g.next(k, "c" + std::to_string(k)));
  std::vector<mimic::Sequence> qs;
  std::vector<int> truth;
  for (int i = 0; i < queries; ++i) {
    truth.push_back(i % classes);
    qs.push_back(g.next(i % classes, {}));
  }
  m.classify(qs[0]);  // the eigenspace is decomposed once, outside the timing
  std::vector<double> t, cpu;
  Timing out;
  for (int i = 0; i < queries; ++i) {
    const double c0 = thread_cpu_ms();
    const auto a = std::chrono::steady_clock::now();
    const mimic::Classification r = m.classify(qs[std::size_t(i)]);
    const auto b = std::chrono::steady_clock::now();
    cpu.push_back(thread_cpu_ms() - c0);
    t.push_back(std::chrono::duration<double, std::milli>(b - a).count());
    out.right += r.label == "c" + std::to_string(truth[std::size_t(i)]);
  }
  std::sort(t.begin(), t.end());
  std::sort(cpu.begin(), cpu.end());
  for (double x : cpu) out.cpu_mean += x / double(cpu.size());
  out.cpu_median = cpu[cpu.size() / 2];
  for (double x : t) out.mean += x / double(t.size());
  out.median = t[t.size() / 2];
  out.p99 = t[std::min(t.size() - 1, std::size_t(0.99 * double(t.size())))];
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  const int classes = argc > 1 ? std::atoi(argv[1]) : 8;
  const int per_class = argc > 2 ? std::atoi(argv[2]) : 100;
  const int q = argc > 3 ? std::atoi(argv[3]) : 32;
  const int queries = argc > 4 ? std::atoi(argv[4]) : 400;
  if (classes < 2 || per_class < 1 || q < 2 || queries < 1) {
    std::fprintf(stderr, "usage: bench_classify [CLASSES [PER_CLASS [Q [QUERIES]]]]\n");
    return 2;
  }
  std::printf(
      "classify one sequence: %d classes x %d stored exemplars, d 40, q %d, k 8, %d "
      "queries\n\n",
      classes, per_class, q, queries);
  std::printf(
      "| classify-by | mean ms | median ms | p99 ms | CPU mean ms | CPU median ms | right |\n"
      "|---|---|---|---|---|---|---|\n");
  const mimic::ClassifyBy by[] = {mimic::ClassifyBy::warped_neighbour,
                                  mimic::ClassifyBy::nearest_neighbour,
                                  mimic::ClassifyBy::class_mean};
  std::vector<Timing> r;
  for (auto b : by) {
    r.push_back(run(b, classes, per_class, q, queries));
    std::printf("| %s | %.3f | %.3f | %.3f | %.3f | %.3f | %d/%d |\n", mimic::to_string(b).c_str(),
                r.back().mean, r.back().median, r.back().p99, r.back().cpu_mean,
                r.back().cpu_median, r.back().right, queries);
  }
  std::printf(
      "\nwarped-neighbour / nearest-neighbour: %.1fx; / class-mean: %.1fx (mean times); CPU: "
      "%.1fx, %.1fx\n",
      r[0].mean / r[1].mean, r[0].mean / r[2].mean, r[0].cpu_mean / r[1].cpu_mean,
      r[0].cpu_mean / r[2].cpu_mean);
  return 0;
}
