// Time-warped nearest-neighbour classification against 100 stored exemplars per class (#13: at
// most 1 ms per sequence in the stream), with Google Benchmark. In the same run, on the same
// exemplars and queries:
//   classify/...    IncrementalPca::classify() with the defaults (core/defaults.hpp: k 8, window
//                   0.2, mirrored matches): what the ipca element does per sequence;
//   pruned/...      the nearest-class search it runs (nearest_classes_packed, direct query only);
//   exhaustive/...  its peer, the brute force (every exemplar's full warping).
// Two stores: "synthetic" (CLASSES classes of smooth random trajectories of a 20-marker 2D body,
// each sequence with a random time warp, phase shift, amplitude and noise) and "msr" (MSR Action3D
// 2D skeletons, W. Li, Z. Zhang, Z. Liu, CVPR workshops 2010: the 20 actions of training
// subjects 1, 3, 5, 7, 9, each recording cut at random start and end points, up to 10% of its
// frames at either end, until every class has 100; queries: the test subjects' recordings; skipped
// when the data set is absent). Before timing, every query's pruned result is checked against the
// exhaustive one (classes and distances); a difference fails the run. Every row gets two clocks
// (counters wall_ms and thread_cpu_ms per iteration, read around its timed loop; and
// preempted_per_1000, the thread's involuntary context switches): the summary tables and the
// 1 ms target read the thread's CPU time (CLOCK_THREAD_CPUTIME_ID), which a loaded machine does
// not inflate by its other processes' turns (only by what they leave in the caches).
//
//   bench_warp [--data DIR] [--classes N] [--k K] [--warp-displacement D]
//              [--warp-shortlist-rows R] [--warp-shortlist-classes C] [Google Benchmark options]
// (--k, --warp-displacement and the shortlist's options replace the defaults' k and WarpConfig's
// fields, to time another setting against the same brute force.) With a shortlist
// (WarpConfig::shortlist_rows > 0, not exact) also, on the same exemplars and queries:
//   shortlist/...        its search (nearest_classes_shortlist, direct query only), and how often
//                        its result is the exhaustive one's (counted, not a failure: it is not
//                        exact) and how often that was proven;
//   classify-exact/...   classify() of a model learned from the same sequences with the same
//                        setting but the exact search (shortlist_rows 0);
// and whenever the setting is not the defaults':
//   classify-default/... classify() of a model with the defaults (the same sequences);
//   classify-k8/...      likewise with the defaults until session 11 (k 8, no displacement, exact),
//                        when they are neither this setting nor the defaults.
#include <benchmark/benchmark.h>
#include <sys/resource.h>
#include <time.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <memory>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include "core/classifier.hpp"
#include "core/defaults.hpp"
#include "core/evaluate.hpp"
#include "core/ipca.hpp"
#include "core/msr_action3d.hpp"
#include "core/preparation.hpp"
#include "core/warp_search.hpp"

namespace {

using Eigen::MatrixXd;

constexpr int kPerClass = 100;

// The defaults, or the setting of --k / --warp-displacement.
int g_k = 0;
double g_displacement = -1;
int g_shortlist_rows = -1, g_shortlist_classes = -1;

// One store and its queries, as the model and as the search sees them.
struct Setup {
  std::string name;
  std::unique_ptr<mimic::IncrementalPca> model;
  // The peers of `model` learned from the same sequences: "exact" (its setting without the
  // shortlist), "default" (the defaults); absent when they would be `model` itself.
  std::map<std::string, std::unique_ptr<mimic::IncrementalPca>> peers;
  std::vector<mimic::Sequence> queries;
  MatrixXd exemplars, packed;  // features x (q * n), and packed with envelopes
  MatrixXd packed_lead;        // the shortlist's leading rows, packed (empty without)
  int shortlist_rows = 0, shortlist_classes = 2;
  std::vector<int> cls;
  int classes = 0, radius = 0;
  std::vector<MatrixXd> query_features;
};

// The exemplars and queries as IncrementalPca::classify compares them (core/ipca_classify.cpp):
// stored coefficients plus E^T mu, queries E^T X, velocity features per the configuration.
void derive_search(Setup& s) {
  mimic::IncrementalPca& m = *s.model;
  const MatrixXd E = m.basis();
  const MatrixXd offset = E.transpose() * m.representation_mean();
  const double v = m.config().warp.velocity, dsp = m.config().warp.displacement;
  const int q = int(m.frames());
  s.radius = mimic::warp_radius(std::size_t(q), m.config().warp.window);
  std::vector<MatrixXd> all;
  const auto classes = m.classes();
  s.classes = int(classes.size());
  for (std::size_t c = 0; c < classes.size(); ++c)
    for (const MatrixXd& a : m.stored_coefficients(classes[c].label)) {
      all.push_back(mimic::frame_features(a + offset, v, dsp));
      s.cls.push_back(int(c));
    }
  s.exemplars.resize(all.front().rows(), q * Eigen::Index(all.size()));
  for (std::size_t e = 0; e < all.size(); ++e)
    s.exemplars.middleCols(Eigen::Index(e) * q, q) = all[e];
  s.packed = mimic::pack_exemplars(s.exemplars, q, s.radius);
  const int rows = m.config().warp.shortlist_rows;
  if (rows > 0 && rows < s.exemplars.rows()) {
    s.packed_lead = mimic::pack_exemplars(s.exemplars.topRows(rows), q, s.radius);
    s.shortlist_rows = rows;
    s.shortlist_classes = m.config().warp.shortlist_classes;
  }
  for (const auto& x : s.queries)
    s.query_features.push_back(mimic::frame_features(E.transpose() * x.X, v, dsp));
}

mimic::Config model_config() {
  mimic::Config c = mimic::default_model_config();
  c.store_per_class = kPerClass;
  if (g_k > 0) c.k = g_k;
  if (g_displacement >= 0) c.warp.displacement = g_displacement;
  if (g_shortlist_rows >= 0) c.warp.shortlist_rows = g_shortlist_rows;
  if (g_shortlist_classes >= 0) c.warp.shortlist_classes = g_shortlist_classes;
  return c;
}

std::vector<mimic::IncrementalPca*> all_models(Setup& s) {
  std::vector<mimic::IncrementalPca*> out{s.model.get()};
  for (auto& [name, m] : s.peers) out.push_back(m.get());
  return out;
}

// The model and its peers (Setup::peers), to learn the same sequences.
void make_models(Setup& s, const mimic::Layout& layout, const mimic::PrepareConfig& prepare) {
  const mimic::Config c = model_config();
  s.model = std::make_unique<mimic::IncrementalPca>(c);
  if (c.warp.shortlist_rows > 0) {
    mimic::Config exact = c;
    exact.warp.shortlist_rows = 0;
    s.peers["exact"] = std::make_unique<mimic::IncrementalPca>(exact);
  }
  mimic::Config d = mimic::default_model_config();
  d.store_per_class = kPerClass;
  if (!(d.k == c.k && d.warp == c.warp))
    s.peers["default"] = std::make_unique<mimic::IncrementalPca>(d);
  // The defaults until session 11: k 8, no displacement, the exact search.
  mimic::Config k8 = d;
  k8.k = 8;
  k8.warp.displacement = 0;
  k8.warp.shortlist_rows = 0;
  if (!(k8.k == c.k && k8.warp == c.warp) && !(k8.k == d.k && k8.warp == d.warp))
    s.peers["k8"] = std::make_unique<mimic::IncrementalPca>(k8);
  for (auto* m : all_models(s)) {
    m->set_layout(layout);
    m->set_preparation(prepare);
  }
}

// ---- synthetic --------------------------------------------------------------------------------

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
        double x = (i % 2 ? -1.0 : 0.0) * double(i / 2) * 0.05;  // a rest pose
        for (int h = 0; h < 3; ++h)
          x += g * amp[std::size_t(c)](i, h) *
               std::sin(2 * std::numbers::pi * (h + 1) * t + phase[std::size_t(c)](i, h));
        seq.X(i, j) = x + noise(rng);
      }
    }
    return seq;
  }
  int q;
  std::mt19937 rng;
  std::vector<MatrixXd> amp, phase;
};

Setup synthetic(int classes) {
  Setup s;
  s.name = "synthetic" + std::to_string(classes);
  make_models(s, mimic::msr::layout(2), mimic::default_preparation(mimic::msr::layout(2)));
  const int q = int(mimic::default_preparation(mimic::msr::layout(2)).frames);
  Generator g(classes, q, 7);
  for (int r = 0; r < kPerClass; ++r)
    for (int k = 0; k < classes; ++k) {
      const mimic::Sequence seq = g.next(k, "c" + std::to_string(k));
      for (auto* m : all_models(s)) m->update(seq);
    }
  for (int i = 0; i < 200; ++i) s.queries.push_back(g.next(i % classes, {}));
  derive_search(s);
  return s;
}

// ---- MSR Action3D -----------------------------------------------------------------------------

std::unique_ptr<Setup> msr(const std::string& dir) {
  if (!std::filesystem::is_directory(dir)) return nullptr;
  const mimic::Layout& layout = mimic::msr::layout(2);
  const mimic::EvalConfig config = mimic::default_eval_config(layout);
  std::map<int, std::vector<std::vector<mimic::Frame>>> train;  // action -> recordings
  auto s = std::make_unique<Setup>();
  s->name = "msr";
  for (const auto& e : mimic::msr::list_dataset(dir)) {
    const mimic::msr::SkeletonFile f = mimic::msr::read_skeleton_file(e.path, 2);
    if (f.stats.all_zero) continue;
    if (mimic::msr::is_train_subject(e.id.subject)) {
      train[e.id.action].push_back(f.file.frames);
    } else {
      mimic::Prepared p = mimic::make_sequence(layout, f.file.frames, config, {});
      if (p.ok()) s->queries.push_back(std::move(*p.sequence));
    }
  }
  make_models(*s, layout, config.prepare);
  std::mt19937 rng(11);
  std::map<int, int> stored;
  // Round robin over the actions and their recordings, so that the eigenspace grows from all.
  for (int round = 0; round < 40 * kPerClass; ++round)
    for (auto& [action, recordings] : train) {
      if (stored[action] >= kPerClass) continue;
      const auto& frames = recordings[std::size_t(round) % recordings.size()];
      const std::size_t n = frames.size(), cut = n / 10;
      std::uniform_int_distribution<std::size_t> pick(0, cut);
      const std::size_t a = pick(rng), b = n - pick(rng);
      const std::vector<mimic::Frame> part(frames.begin() + long(a), frames.begin() + long(b));
      mimic::Prepared p =
          mimic::make_sequence(layout, part, config, std::string(mimic::msr::action_label(action)));
      if (!p.ok()) continue;
      for (auto* m : all_models(*s)) m->update(*p.sequence);
      stored[action] += 1;
    }
  derive_search(*s);
  return s;
}

// ---- checks and benchmarks ----------------------------------------------------------------------

bool same(const mimic::NearestClasses& a, const mimic::NearestClasses& b) {
  auto d = [](const mimic::NearestClasses& r, int c) {
    return c < 0 ? 0.0 : r.distance[std::size_t(c)];
  };
  return a.best == b.best && a.second == b.second && d(a, a.best) == d(b, b.best) &&
         d(a, a.second) == d(b, b.second);
}

// The shortlist against the brute force (not exact: counted, not failed): queries with the same
// result, and those proven so.
struct ShortlistCheck {
  std::size_t same = 0, proven = 0;
};
ShortlistCheck check_shortlist(const Setup& s) {
  ShortlistCheck out;
  if (s.shortlist_rows == 0) return out;
  for (const auto& f : s.query_features) {
    const auto r =
        mimic::nearest_classes_shortlist(f, s.packed, s.packed_lead, s.cls, s.classes, s.radius,
                                         s.shortlist_rows, s.shortlist_classes);
    const auto x = mimic::nearest_classes_exhaustive(f, s.exemplars, s.cls, s.classes, s.radius);
    out.same += same(r, x);
    out.proven += r.proven_exact;
    if (r.proven_exact && !same(r, x)) std::abort();  // a proof that does not hold: a bug
  }
  return out;
}

// Every query: the pruned search against the brute force. Returns the mismatches.
int check(const Setup& s) {
  int bad = 0;
  for (const auto& f : s.query_features) {
    const auto p = mimic::nearest_classes_packed(f, s.packed, s.cls, s.classes, s.radius);
    const auto b = mimic::nearest_classes_packed(f, s.packed, s.cls, s.classes, s.radius,
                                                 std::numeric_limits<double>::infinity(),
                                                 mimic::WarpKernels::baseline);
    const auto w = mimic::nearest_classes_packed(f, s.packed, s.cls, s.classes, s.radius,
                                                 std::numeric_limits<double>::infinity(),
                                                 mimic::WarpKernels::four_lanes);
    const auto x = mimic::nearest_classes_exhaustive(f, s.exemplars, s.cls, s.classes, s.radius);
    bad += !same(p, x) || !same(b, x) || !same(w, x);
  }
  return bad;
}

// The benchmark thread's clocks, read around each timed loop: wall (CLOCK_MONOTONIC), the
// thread's own CPU time (CLOCK_THREAD_CPUTIME_ID: only while it runs, so the other processes of a
// loaded machine are not in it, though their trace in the caches is) and its involuntary context
// switches (getrusage RUSAGE_THREAD: how often the load took the processor away).
struct Clocks {
  double wall = 0, cpu = 0, preempted = 0;
  static Clocks now() {
    timespec w{}, c{};
    clock_gettime(CLOCK_MONOTONIC, &w);
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &c);
    rusage u{};
    getrusage(RUSAGE_THREAD, &u);
    return {double(w.tv_sec) + 1e-9 * double(w.tv_nsec),
            double(c.tv_sec) + 1e-9 * double(c.tv_nsec), double(u.ru_nivcsw)};
  }
};

// Runs `body` as the timed loop of `st`, with the counters wall_ms and thread_cpu_ms (per
// iteration) and preempted_per_1000 (involuntary context switches per 1,000 iterations).
template <class F>
void timed(benchmark::State& st, const F& body) {
  const Clocks a = Clocks::now();
  body();
  const Clocks b = Clocks::now();
  const double n = double(std::max<benchmark::IterationCount>(st.iterations(), 1));
  st.counters["wall_ms"] = 1e3 * (b.wall - a.wall) / n;
  st.counters["thread_cpu_ms"] = 1e3 * (b.cpu - a.cpu) / n;
  st.counters["preempted_per_1000"] = 1e3 * (b.preempted - a.preempted) / n;
}

void register_setup(const Setup* s) {
  auto classify = [s](const std::string& tag, mimic::IncrementalPca* m) {
    benchmark::RegisterBenchmark((tag + "/" + s->name).c_str(), [s, m](benchmark::State& st) {
      timed(st, [&] {
        std::size_t i = 0;
        for (auto _ : st) {
          const mimic::Classification c = m->classify(s->queries[i++ % s->queries.size()]);
          benchmark::DoNotOptimize(c.distance);
        }
      });
    });
  };
  // Interleaved with its peers, so that they share the machine's load as equally as one run can.
  classify("classify", s->model.get());
  for (const auto& [name, m] : s->peers) classify("classify-" + name, m.get());
  // One search over the queries in turn: find(query features) -> NearestClasses; with `warped`,
  // the counter warped_per_query (exemplars warped per query, the bounds' work).
  auto search = [s](const std::string& tag, bool warped, auto find) {
    benchmark::RegisterBenchmark((tag + "/" + s->name).c_str(), [s, warped,
                                                                 find](benchmark::State& st) {
      std::size_t i = 0, compared = 0, n = 0;
      timed(st, [&] {
        for (auto _ : st) {
          const mimic::NearestClasses r = find(s->query_features[i++ % s->queries.size()]);
          benchmark::DoNotOptimize(r.best);
          compared += r.compared;
          ++n;
        }
      });
      if (warped)
        st.counters["warped_per_query"] = double(compared) / double(std::max<std::size_t>(n, 1));
    });
  };
  if (s->shortlist_rows > 0)
    search("shortlist", true, [s](const MatrixXd& q) {
      return mimic::nearest_classes_shortlist(q, s->packed, s->packed_lead, s->cls, s->classes,
                                              s->radius, s->shortlist_rows, s->shortlist_classes);
    });
  search("pruned", true, [s](const MatrixXd& q) {
    return mimic::nearest_classes_packed(q, s->packed, s->cls, s->classes, s->radius);
  });
  search("pruned-baseline", false, [s](const MatrixXd& q) {
    return mimic::nearest_classes_packed(q, s->packed, s->cls, s->classes, s->radius,
                                         std::numeric_limits<double>::infinity(),
                                         mimic::WarpKernels::baseline);
  });
  search("pruned-four-lanes", false, [s](const MatrixXd& q) {
    return mimic::nearest_classes_packed(q, s->packed, s->cls, s->classes, s->radius,
                                         std::numeric_limits<double>::infinity(),
                                         mimic::WarpKernels::four_lanes);
  });
  // The exhaustive search warps every exemplar: warped_per_query is the store's size.
  search("exhaustive", true, [s](const MatrixXd& q) {
    return mimic::nearest_classes_exhaustive(q, s->exemplars, s->cls, s->classes, s->radius);
  });
}

// Console output, and the times kept for the ratios.
class Reporter : public benchmark::ConsoleReporter {
 public:
  void ReportRuns(const std::vector<Run>& runs) override {
    // One run per benchmark, or with --benchmark_repetitions their median.
    for (const auto& r : runs)
      if (r.run_type == Run::RT_Iteration ||
          (r.run_type == Run::RT_Aggregate && r.aggregate_name == "median")) {
        const std::string name = r.run_name.function_name;
        auto counter = [&](const char* c) {
          const auto it = r.counters.find(c);
          return it == r.counters.end() ? 0.0 : double(it->second);
        };
        wall[name] = counter("wall_ms");
        cpu[name] = counter("thread_cpu_ms");
        preempted[name] = counter("preempted_per_1000");
      }
    ConsoleReporter::ReportRuns(runs);
  }
  // Per benchmark (the median when repeated): ms per iteration, wall and the thread's CPU time;
  // involuntary context switches per 1,000 iterations.
  std::map<std::string, double> wall, cpu, preempted;
};

std::string loadavg() {
  std::ifstream in("/proc/loadavg");
  std::string a, b, c;
  in >> a >> b >> c;
  return a + " " + b + " " + c;
}

}  // namespace

int main(int argc, char** argv) {
  std::string data = std::string(MIMIC_SHARED_DIR) + "/data/msr-action3d-2d";
  int classes = 20;
  std::vector<char*> rest{argv[0]};
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--data" && i + 1 < argc)
      data = argv[++i];
    else if (a == "--classes" && i + 1 < argc)
      classes = std::atoi(argv[++i]);
    else if (a == "--k" && i + 1 < argc)
      g_k = std::atoi(argv[++i]);
    else if (a == "--warp-displacement" && i + 1 < argc)
      g_displacement = std::atof(argv[++i]);
    else if (a == "--warp-shortlist-rows" && i + 1 < argc)
      g_shortlist_rows = std::atoi(argv[++i]);
    else if (a == "--warp-shortlist-classes" && i + 1 < argc)
      g_shortlist_classes = std::atoi(argv[++i]);
    else
      rest.push_back(argv[i]);
  }
  int n = int(rest.size());
  benchmark::Initialize(&n, rest.data());
  std::printf("bench_warp: load average %s; pruned search kernels: %s\n", loadavg().c_str(),
              mimic::warp_kernel_lanes() == 8   ? "AVX-512 (8 lanes)"
              : mimic::warp_kernel_lanes() == 4 ? "AVX2 (4 lanes)"
                                                : "baseline SSE2 (2 lanes)");
  std::vector<std::unique_ptr<Setup>> setups;
  setups.push_back(std::make_unique<Setup>(synthetic(classes)));
  if (auto m = msr(data))
    setups.push_back(std::move(m));
  else
    std::printf("bench_warp: %s absent, the MSR Action3D rows are skipped\n", data.c_str());
  int bad = 0;
  for (const auto& s : setups) {
    const int b = check(*s);
    std::printf(
        "bench_warp: %s: %d classes, %zu exemplars (k %d, displacement %g: d %td, q %zu, radius "
        "%d), %zu queries; pruned = exhaustive on %zu of %zu\n",
        s->name.c_str(), s->classes, s->cls.size(), s->model->config().k,
        s->model->config().warp.displacement, s->exemplars.rows(), s->model->frames(), s->radius,
        s->queries.size(), s->queries.size() - std::size_t(b), s->queries.size());
    bad += b;
    if (s->shortlist_rows > 0) {
      const ShortlistCheck sc = check_shortlist(*s);
      std::printf(
          "bench_warp: %s: shortlist of %d classes by %d rows: the exhaustive result on %zu of "
          "%zu queries (proven on %zu)\n",
          s->name.c_str(), s->shortlist_classes, s->shortlist_rows, sc.same, s->queries.size(),
          sc.proven);
    }
    register_setup(s.get());
  }
  Reporter reporter;
  benchmark::RunSpecifiedBenchmarks(&reporter);
  // Every row's two clocks. The 1 ms target (#13) is read on the thread's CPU time: the wall
  // time on a shared machine adds the other processes' turns on the processor.
  std::printf(
      "\n| benchmark | thread CPU ms | wall ms | wall / CPU | preempted per 1,000 |\n"
      "|---|---|---|---|---|\n");
  for (const auto& [name, c] : reporter.cpu)
    std::printf("| %s | %.3f | %.3f | %.2f | %.0f |\n", name.c_str(), c, reporter.wall[name],
                c > 0 ? reporter.wall[name] / c : 0.0, reporter.preempted[name]);
  std::printf(
      "\n| store | classify ms | pruned search ms | pruned, baseline kernels ms | exhaustive ms | "
      "exhaustive / pruned |\n|---|---|---|---|---|---|\n");
  for (const auto& s : setups) {
    const double c = reporter.cpu["classify/" + s->name], p = reporter.cpu["pruned/" + s->name],
                 b = reporter.cpu["pruned-baseline/" + s->name],
                 x = reporter.cpu["exhaustive/" + s->name];
    if (p > 0)
      std::printf("| %s | %.3f | %.3f | %.3f | %.3f | %.1fx |\n", s->name.c_str(), c, p, b, x,
                  x / p);
  }
  std::printf("\n| store: peer | thread CPU ms per sequence |\n|---|---|\n");
  for (const auto& s : setups) {
    for (const auto& [name, m] : s->peers) {
      const double c = reporter.cpu["classify/" + s->name],
                   o = reporter.cpu["classify-" + name + "/" + s->name];
      if (o > 0)
        std::printf("| %s: classify-%s | %.3f ms (this setting %.3f ms: %.2fx) |\n",
                    s->name.c_str(), name.c_str(), o, c, c / o);
    }
    if (s->shortlist_rows > 0 && reporter.cpu["pruned/" + s->name] > 0)
      std::printf("| %s: shortlist search | %.3f ms (pruned exact %.3f ms: %.2fx) |\n",
                  s->name.c_str(), reporter.cpu["shortlist/" + s->name],
                  reporter.cpu["pruned/" + s->name],
                  reporter.cpu["shortlist/" + s->name] / reporter.cpu["pruned/" + s->name]);
  }
  std::printf(
      "(ms per sequence, the median when repeated: the thread's CPU time, CLOCK_THREAD_CPUTIME_ID, "
      "unless marked wall; load average %s at the end)\n",
      loadavg().c_str());
  benchmark::Shutdown();
  if (bad) {
    std::fprintf(stderr,
                 "bench_warp: the pruned search differed from the exhaustive one %d times\n", bad);
    return 1;
  }
  return 0;
}
