// Incremental PCA benchmark, mimic's side (tests/bench/bench_ipca.sh runs it with the scikit-learn
// side on the same data file).
//
//   bench_ipca gen FILE N ROWS Q SEED          writes N sequences (ROWS x Q, float64, column-major,
//                                              one after the other) of synthetic motion
//   bench_ipca run FILE N ROWS Q SPACE K SOLVER BLOCK LAZY KEEP OUT.json
//                                              learns the N sequences one update() each, then reads
//                                              the eigenspace; reports throughput, peak memory and
//                                              the error against the batch optimum (two exact
//                                              passes)
#include <sys/resource.h>

#include <Eigen/Eigenvalues>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include "core/ipca.hpp"

namespace {

using Eigen::MatrixXd;

long status_kb(const char* key) {
  std::ifstream f("/proc/self/status");
  std::string line;
  const std::string k(key);
  while (std::getline(f, line))
    if (line.rfind(k, 0) == 0) return std::atol(line.c_str() + k.size() + 1);
  return -1;
}

int gen(const std::string& file, long n, int rows, int q, unsigned seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> n01;
  const long d = long(rows) * q;
  // A body at image scale (hundreds of pixels) moving along a few whole-motion patterns with
  // decreasing amplitude, plus half a pixel of tracking noise.
  std::vector<double> base(static_cast<std::size_t>(d));
  for (int j = 0; j < q; ++j)
    for (int i = 0; i < rows; ++i)
      base[std::size_t(j * rows + i)] = 320.0 + 60.0 * n01(rng) + 2.0 * j;
  const int patterns = 16;
  std::vector<std::vector<double>> P(patterns, std::vector<double>(std::size_t(d)));
  for (auto& p : P) {
    double s = 0;
    for (auto& v : p) {
      v = n01(rng);
      s += v * v;
    }
    for (auto& v : p) v /= std::sqrt(s);
  }
  std::FILE* f = std::fopen(file.c_str(), "wb");
  if (!f) {
    std::perror(file.c_str());
    return 1;
  }
  std::vector<double> x(static_cast<std::size_t>(d));
  for (long s = 0; s < n; ++s) {
    x = base;
    for (int p = 0; p < patterns; ++p) {
      const double c = 400.0 / (1.0 + p * p * 0.5) * n01(rng);
      for (long i = 0; i < d; ++i) x[std::size_t(i)] += c * P[std::size_t(p)][std::size_t(i)];
    }
    for (auto& v : x) v += 0.5 * n01(rng);
    if (std::fwrite(x.data(), sizeof(double), x.size(), f) != x.size()) {
      std::perror(file.c_str());
      return 1;
    }
  }
  return std::fclose(f) == 0 ? 0 : 1;
}

// Streams the file in chunks of sequences (memory stays flat in N).
template <typename F>
void stream(const std::string& file, long n, int rows, int q, F&& each) {
  std::FILE* f = std::fopen(file.c_str(), "rb");
  if (!f) {
    std::perror(file.c_str());
    std::exit(1);
  }
  const long chunk = 256;
  mimic::Sequence seq;
  seq.X.resize(rows, q);
  std::vector<double> buf(std::size_t(chunk * rows * q));
  for (long s = 0; s < n; s += chunk) {
    const long m = std::min(chunk, n - s);
    if (std::fread(buf.data(), sizeof(double) * std::size_t(rows * q), std::size_t(m), f) !=
        std::size_t(m)) {
      std::fprintf(stderr, "%s: short read\n", file.c_str());
      std::exit(1);
    }
    each(buf.data(), m, s);
  }
  std::fclose(f);
}

}  // namespace

int main(int argc, char** argv) {
  const std::vector<std::string> a(argv, argv + argc);
  if (a.size() == 7 && a[1] == "gen")
    return gen(a[2], std::atol(a[3].c_str()), std::atoi(a[4].c_str()), std::atoi(a[5].c_str()),
               unsigned(std::atoi(a[6].c_str())));
  if (a.size() != 13 || a[1] != "run") {
    std::fprintf(stderr,
                 "usage: bench_ipca gen FILE N ROWS Q SEED\n"
                 "       bench_ipca run FILE N ROWS Q SPACE K SOLVER BLOCK LAZY KEEP OUT.json\n");
    return 2;
  }
  const std::string file = a[2];
  const long n = std::atol(a[3].c_str());
  const int rows = std::atoi(a[4].c_str()), q = std::atoi(a[5].c_str());
  mimic::Config c;
  c.space = mimic::parse_sample_space(a[6]);
  c.k = std::atoi(a[7].c_str());
  c.solver = mimic::parse_solver(a[8]);
  c.block = std::atoi(a[9].c_str());
  c.lazy = a[10] == "1";
  c.keep_coefficients = a[11] == "1";
  c.method = mimic::Method::nonincremental_online;
  const bool spatial = c.space == mimic::SampleSpace::kSpatial;
  mimic::IncrementalPca model(c);
  using clock = std::chrono::steady_clock;
  double seconds = 0;
  long hwm_at_tenth = -1;
  mimic::Sequence seq;
  seq.X.resize(rows, q);
  stream(file, n, rows, q, [&](const double* data, long m, long first) {
    const auto t0 = clock::now();
    for (long i = 0; i < m; ++i) {
      std::copy(data + i * rows * q, data + (i + 1) * rows * q, seq.X.data());
      model.update(seq);
    }
    seconds += std::chrono::duration<double>(clock::now() - t0).count();
    if (hwm_at_tenth < 0 && first + m >= n / 10) hwm_at_tenth = status_kb("VmHWM:");
  });
  // Reading the eigenspace (the lazy decomposition, the truncated solver's last block) counts.
  const auto t0 = clock::now();
  const MatrixXd E = model.basis();
  const MatrixXd mu = model.representation_mean();
  const double read_seconds = std::chrono::duration<double>(clock::now() - t0).count();
  seconds += read_seconds;
  const long hwm = status_kb("VmHWM:");
  struct rusage ru {};
  getrusage(RUSAGE_SELF, &ru);

  // Batch optimum, two exact passes over the same file (centred scatter in double).
  const long D = spatial ? rows : long(rows) * q, C = spatial ? q : 1;
  MatrixXd mean = MatrixXd::Zero(D, C);
  stream(file, n, rows, q, [&](const double* data, long m, long) {
    for (long i = 0; i < m; ++i) mean += Eigen::Map<const MatrixXd>(data + i * rows * q, D, C);
  });
  mean /= double(n);
  MatrixXd S = MatrixXd::Zero(D, D);
  stream(file, n, rows, q, [&](const double* data, long m, long) {
    MatrixXd block(D, m * C);
    for (long i = 0; i < m; ++i)
      block.middleCols(i * C, C) = Eigen::Map<const MatrixXd>(data + i * rows * q, D, C) - mean;
    S.selfadjointView<Eigen::Lower>().rankUpdate(block);
  });
  S = MatrixXd(S.selfadjointView<Eigen::Lower>());
  Eigen::SelfAdjointEigenSolver<MatrixXd> es(S, Eigen::EigenvaluesOnly);
  const Eigen::VectorXd ev = es.eigenvalues().reverse();
  double optimum = 0;
  for (long j = c.k; j < ev.size(); ++j) optimum += std::max(0.0, ev(j));
  // The model's error over all samples: tr(P S P) + n ||P (mean - mu)||^2, P = I - E E^T.
  const MatrixXd SE = S * E;
  const MatrixXd dm = mean - mu;
  const MatrixXd pdm = dm - E * (E.transpose() * dm);
  const double err = S.trace() - (E.transpose() * SE).trace() + double(n) * pdm.squaredNorm();

  std::FILE* out = std::fopen(a[12].c_str(), "w");
  if (!out) {
    std::perror(a[12].c_str());
    return 1;
  }
  std::fprintf(
      out,
      "{\"side\": \"mimic\", \"space\": \"%s\", \"d\": %ld, \"k\": %d, \"solver\": \"%s\", "
      "\"block\": %d, \"lazy\": %s, \"keep_coefficients\": %s, \"sequences\": %ld, \"seconds\": "
      "%.6f, "
      "\"read_seconds\": %.6f, \"sequences_per_second\": %.1f, \"peak_rss_kb\": %ld, "
      "\"peak_rss_kb_at_tenth\": %ld, \"maxrss_kb\": %ld, \"error\": %.17g, "
      "\"optimum\": %.17g, \"error_ratio\": %.12f}\n",
      a[6].c_str(), D, c.k, model.exact() ? "exact" : "truncated", c.block,
      c.lazy ? "true" : "false", c.keep_coefficients ? "true" : "false", n, seconds, read_seconds,
      double(n) / seconds, hwm, hwm_at_tenth, ru.ru_maxrss, err, optimum, err / optimum);
  std::fclose(out);
  std::printf(
      "mimic   %-14s d=%-5ld k=%d %-9s block=%-2d %-5s %-7s %9.0f seq/s  peak %6ld kB (%ld at "
      "n/10)  "
      "error/optimum %.8f\n",
      a[6].c_str(), D, c.k, model.exact() ? "exact" : "truncated", c.block,
      c.lazy ? "lazy" : "eager", c.keep_coefficients ? "+coeffs" : "", double(n) / seconds, hwm,
      hwm_at_tenth, err / optimum);
  return 0;
}
