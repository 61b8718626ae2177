// Relative-trace ranking benchmark (docs/benchmarks.md, "Relative-trace ranking").
//
// c = 20 classes of 40 x 16 sequences (20 2D markers, 16 frames: the MSR Action3D 2D shape),
// n_i = 3..8 samples each. Times rank_subsets() over all C(20, 4) = 4,845 and C(20, 10) = 184,756
// subsets (median of several runs), the top-1 search, and compares with the brute-force
// computation that forms S_B(P) and S_p(P) (40 x 40) for each subset, on a sample of subsets.
//
// Usage: bench_synth [OUT.json]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "core/lda.hpp"
#include "core/relative_trace.hpp"

using namespace mimic;
using Clock = std::chrono::steady_clock;

namespace {

double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

template <class F>
double median_seconds(int runs, F&& f) {
  std::vector<double> t;
  for (int r = 0; r < runs; ++r) {
    const auto t0 = Clock::now();
    f();
    t.push_back(seconds_since(t0));
  }
  std::sort(t.begin(), t.end());
  return t[t.size() / 2];
}

// J(P) from formed matrices: the computation the scalar ranking avoids.
SubsetScore brute_force(const LdaModel& model, std::uint64_t mask) {
  const Eigen::Index d = model.rows();
  double nP = 0;
  Eigen::MatrixXd mP = Eigen::MatrixXd::Zero(model.rows(), model.frames());
  Eigen::MatrixXd Swc = Eigen::MatrixXd::Zero(d, d);
  for (std::size_t i = 0; i < model.classes(); ++i) {
    if (!(mask & (std::uint64_t(1) << i))) continue;
    const auto& c = model.class_statistics(i);
    nP += double(c.n);
    mP += double(c.n) * c.mean;
    Swc += c.scatter;
  }
  mP /= nP;
  Eigen::MatrixXd SB = Eigen::MatrixXd::Zero(d, d);
  for (std::size_t i = 0; i < model.classes(); ++i) {
    if (!(mask & (std::uint64_t(1) << i))) continue;
    const auto& c = model.class_statistics(i);
    const Eigen::MatrixXd off = c.mean - mP;
    SB.noalias() += double(c.n) * off * off.transpose();
  }
  const Eigen::MatrixXd Sp = Swc + SB;
  SubsetScore s;
  s.mask = mask;
  s.between_trace = SB.trace();
  s.total_trace = Sp.trace();
  s.relative_trace = s.between_trace / s.total_trace;
  return s;
}

// The first line of /proc/<file> that starts with `key` (or the whole first line), trimmed.
std::string proc_line(const char* file, const std::string& key) {
  std::ifstream in(file);
  std::string line;
  while (std::getline(in, line)) {
    if (key.empty()) return line;
    if (line.rfind(key, 0) == 0) {
      const auto colon = line.find(':');
      return colon == std::string::npos ? line
                                        : line.substr(line.find_first_not_of(" \t", colon + 1));
    }
  }
  return "unknown";
}

}  // namespace

int main(int argc, char** argv) {
  const std::string out_path = argc > 1 ? argv[1] : "out/bench/synth.json";
  const std::size_t c = 20;
  const Eigen::Index rows = 40, frames = 16;

  std::mt19937 rng(20);
  std::normal_distribution<double> g(0.0, 1.0);
  LdaModel model(LdaOptions{SampleSpace::kSpatial, true});
  for (std::size_t k = 0; k < c; ++k) {
    Eigen::MatrixXd centre(rows, frames);
    for (Eigen::Index i = 0; i < centre.size(); ++i) centre(i) = 300.0 + 25.0 * g(rng);
    for (std::size_t r = 0; r < 3 + k % 6; ++r) {
      Sequence s;
      s.X = centre;
      for (Eigen::Index i = 0; i < s.X.size(); ++i) s.X(i) += (2.0 + 0.5 * double(k)) * g(rng);
      model.add(s, "a" + std::to_string(k + 1));
    }
  }
  ClassScalars sc;
  const double scalars_s = median_seconds(21, [&] { sc = ClassScalars::from_model(model); });

  nlohmann::json report;
  report["machine"] = {{"hardware_threads", std::thread::hardware_concurrency()},
                       {"cpu", proc_line("/proc/cpuinfo", "model name")},
                       {"loadavg_at_start", proc_line("/proc/loadavg", "")},
                       {"threads_used", 1}};
  report["classes"] = c;
  report["sequence"] = {{"rows", rows}, {"frames", frames}, {"space", "spatial"}};
  report["class_scalars_seconds"] = scalars_s;
  report["runs"] = nlohmann::json::array();
  std::printf("bench_synth: c = %zu classes of %ld x %ld sequences; class scalars in %.1f us\n", c,
              long(rows), long(frames), scalars_s * 1e6);

  for (std::size_t p : {std::size_t(4), std::size_t(10)}) {
    const std::uint64_t count = binomial(c, p);
    std::vector<SubsetScore> ranking;
    const int runs = p == 4 ? 51 : 11;
    const double full_s = median_seconds(runs, [&] { ranking = rank_subsets(sc, p); });
    SubsetScore best;
    const double top1_s = median_seconds(runs, [&] { best = most_dissimilar(sc, p); });

    // Brute force on an evenly spread sample of the ranked subsets.
    const std::size_t sample = std::min<std::size_t>(ranking.size(), p == 4 ? 4845 : 2000);
    std::vector<std::uint64_t> masks;
    for (std::size_t k = 0; k < sample; ++k)
      masks.push_back(ranking[k * ranking.size() / sample].mask);
    double max_rel_diff = 0;
    const auto t0 = Clock::now();
    std::vector<SubsetScore> brute;
    brute.reserve(masks.size());
    for (std::uint64_t m : masks) brute.push_back(brute_force(model, m));
    const double brute_s = seconds_since(t0);
    for (std::size_t k = 0; k < masks.size(); ++k) {
      const auto& fast = ranking[k * ranking.size() / sample];
      max_rel_diff =
          std::max(max_rel_diff, std::abs(fast.relative_trace - brute[k].relative_trace) /
                                     brute[k].relative_trace);
    }
    const double fast_per_subset = full_s / double(count);
    const double brute_per_subset = brute_s / double(masks.size());

    std::printf(
        "bench_synth: p = %2zu: %7llu subsets, full ranking %.3f ms (median of %d), %.1f M "
        "subsets/s; top-1 %.3f ms; brute force %.2f us/subset (%zu sampled) = %.0fx slower, "
        "%.2f s extrapolated for all; max relative difference %.1e; best %s (J = %.6f)\n",
        p, (unsigned long long)count, full_s * 1e3, runs, double(count) / full_s / 1e6,
        top1_s * 1e3, brute_per_subset * 1e6, masks.size(), brute_per_subset / fast_per_subset,
        brute_per_subset * double(count), max_rel_diff, subset_name(sc, best.mask).c_str(),
        best.relative_trace);
    report["runs"].push_back(
        {{"p", p},
         {"subsets", count},
         {"full_ranking_seconds", full_s},
         {"runs", runs},
         {"subsets_per_second", double(count) / full_s},
         {"top1_seconds", top1_s},
         {"brute_force_sampled_subsets", masks.size()},
         {"brute_force_seconds_per_subset", brute_per_subset},
         {"scalar_seconds_per_subset", fast_per_subset},
         {"brute_over_scalar_ratio", brute_per_subset / fast_per_subset},
         {"brute_force_extrapolated_seconds", brute_per_subset * double(count)},
         {"max_relative_difference", max_rel_diff},
         {"best_subset", subset_name(sc, best.mask)},
         {"best_relative_trace", best.relative_trace}});
  }
  std::ofstream f(out_path);
  if (!f) {
    std::fprintf(stderr, "bench_synth: cannot write %s\n", out_path.c_str());
    return 1;
  }
  f << report.dump(2) << '\n';
  std::printf("bench_synth: wrote %s\n", out_path.c_str());
  return 0;
}
