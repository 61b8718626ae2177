#include "core/reproduce.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>

#include "base/error.hpp"
#include "core/blend.hpp"
#include "core/humanoid.hpp"
#include "core/ipca.hpp"
#include "core/lda.hpp"
#include "core/msr_action3d.hpp"
#include "core/resample.hpp"

namespace mimic::reproduce {

namespace {

// Runs the performer and turns every performance (its non-rest frames, truth positions) into a
// sequence of q frames.
std::vector<Sequence> perform(const humanoid::PerformerOptions& po, std::size_t frames) {
  const humanoid::Body base = humanoid::Body::standard(640, 480);
  humanoid::Performer performer(po, base);
  const Layout& layout = humanoid::layout();
  PrepareConfig pc;
  pc.frames = frames;
  std::vector<Sequence> out;
  std::vector<Frame> run;
  std::string label;
  auto flush = [&] {
    if (!run.empty()) {
      Prepared p = prepare(layout, run, pc, label);
      if (!p.ok()) throw Error("humanoid performance '" + label + "' unusable: " + p.message);
      out.push_back(std::move(*p.sequence));
    }
    run.clear();
  };
  std::uint64_t current = ~0ull;
  while (auto st = performer.next()) {
    if (st->label == "rest") {
      flush();
      continue;
    }
    if (st->performance != current) {
      flush();
      current = st->performance;
    }
    label = st->label;
    const humanoid::Skeleton sk = humanoid::pose_skeleton(st->body, st->pose);
    Frame f(layout.size());
    f.time = double(st->frame) / po.fps;
    f.label = st->label;
    for (std::size_t i = 0; i < layout.size(); ++i)
      f.markers[i] = Marker::at(sk.markers[i].x, sk.markers[i].y);
    run.push_back(std::move(f));
  }
  flush();
  return out;
}

}  // namespace

Dataset humanoid_dataset(const HumanoidOptions& o) {
  if (o.initial_per_class < 1 || o.online_per_class < 0)
    throw Error("humanoid dataset: need at least 1 initial sequence per behaviour");
  Dataset d;
  d.name = "humanoid";
  d.layout = humanoid::layout();
  d.classes.assign(humanoid::kBehaviours.begin(), humanoid::kBehaviours.end());
  humanoid::PerformerOptions po;
  po.behaviours = d.classes;
  po.variation = o.variation;
  po.variation_model = o.variation_model;
  po.repetitions = o.initial_per_class;
  po.seed = o.seed;
  d.initial = perform(po, o.frames);
  if (o.online_per_class > 0) {
    po.repetitions = o.online_per_class;
    po.random_order = true;
    po.seed = o.seed * 7919 + 17;
    d.online = perform(po, o.frames);
  }
  return d;
}

std::vector<Sequence> humanoid_performances(const std::vector<std::string>& behaviours,
                                            int repetitions, std::size_t frames, double variation,
                                            std::uint64_t seed, humanoid::VariationModel model) {
  humanoid::PerformerOptions po;
  po.variation_model = model;
  po.behaviours = behaviours;
  po.repetitions = repetitions;
  po.variation = variation;
  po.seed = seed;
  return perform(po, frames);
}

Dataset msr_dataset(const MsrOptions& o, std::size_t* dropped) {
  const std::vector<msr::DatasetEntry> all = msr::list_dataset(o.dir);
  const bool have_list = std::any_of(all.begin(), all.end(),
                                     [](const msr::DatasetEntry& e) { return e.in_cvpr12_list; });
  Dataset d;
  d.name = "msr-action3d";
  d.layout = msr::layout(2);
  PrepareConfig pc;
  pc.frames = o.frames;
  std::size_t drop = 0;
  // Per action: the usable sequences in (subject, repetition) order.
  std::vector<std::vector<std::pair<int, Sequence>>> per(o.actions.size());
  for (std::size_t a = 0; a < o.actions.size(); ++a) {
    const std::string label(msr::action_label(o.actions[a]));
    d.classes.push_back(label);
    for (const auto& e : all) {
      if (e.id.action != o.actions[a]) continue;
      if (o.cvpr12_only && have_list && !e.in_cvpr12_list) continue;
      if (o.max_per_action > 0 && per[a].size() >= std::size_t(o.max_per_action)) break;
      msr::SkeletonFile f = msr::read_skeleton_file(e.path, 2);
      if (f.stats.all_zero) {
        ++drop;
        continue;
      }
      Prepared p = prepare(d.layout, f.file.frames, pc, label);
      if (!p.ok()) {
        ++drop;
        continue;
      }
      Sequence s = std::move(*p.sequence);
      const Eigen::Vector2d hip = s.X.block(12, 0, 2, 1);  // joint 7, hip centre, first frame
      for (Eigen::Index j = 0; j < Eigen::Index(msr::kJoints); ++j)
        s.X.middleRows(2 * j, 2).colwise() -= hip;
      per[a].emplace_back(e.id.subject, std::move(s));
    }
    if (per[a].empty())
      throw Error("MSR Action3D in " + o.dir + ": no usable sequence of action " + label);
  }
  std::vector<std::vector<Sequence>> rest(o.actions.size());
  for (std::size_t a = 0; a < per.size(); ++a) {
    std::set<int> subjects;
    for (auto& [subject, s] : per[a]) {
      if (subjects.size() < std::size_t(o.initial_subjects) || subjects.count(subject)) {
        subjects.insert(subject);
        d.initial.push_back(std::move(s));
      } else {
        rest[a].push_back(std::move(s));
      }
    }
  }
  for (std::size_t i = 0;; ++i) {
    bool any = false;
    for (auto& r : rest)
      if (i < r.size()) {
        d.online.push_back(std::move(r[i]));
        any = true;
      }
    if (!any) break;
  }
  if (dropped) *dropped = drop;
  return d;
}

std::string to_string(Fig4Axis a) { return a == Fig4Axis::start ? "start" : "cap"; }

Fig4Axis parse_fig4_axis(std::string_view s) {
  if (s == "start") return Fig4Axis::start;
  if (s == "cap") return Fig4Axis::cap;
  throw Error("figure 4 axis: unknown value '" + std::string(s) + "' (expected start or cap)");
}

Fig4 figure4(const Dataset& data, const Fig4Options& o,
             const std::function<void(std::size_t, std::size_t)>& progress) {
  if (data.initial.empty()) throw Error("figure 4: the initial training set is empty");
  const int d = int(data.dimension());
  const int kmax = o.k_max > 0 ? std::min(o.k_max, d) : d;
  if (o.k_min < 1 || o.k_min > kmax)
    throw Error("figure 4: k range " + std::to_string(o.k_min) + ".." + std::to_string(kmax) +
                " is empty");
  if (o.incremental_start < 1) throw Error("figure 4: incremental start must be >= 1");
  if (!(o.threshold >= 0) || !std::isfinite(o.threshold))
    throw Error("figure 4: the threshold must be finite and >= 0");
  // The models of one x: the on-line methods under both updates, then the off-line ones.
  struct Run {
    Method method;
    OnlineUpdate update;
  };
  const std::vector<Run> runs = {
      {Method::new_training, OnlineUpdate::reconstructed},
      {Method::nonincremental_online, OnlineUpdate::reconstructed},
      {Method::incremental_online, OnlineUpdate::reconstructed},
      {Method::new_training, OnlineUpdate::exact},
      {Method::nonincremental_online, OnlineUpdate::exact},
      {Method::incremental_online, OnlineUpdate::exact},
      {Method::nonincremental_offline, OnlineUpdate::exact},
      {Method::incremental_offline, OnlineUpdate::exact},
  };
  const std::size_t total = std::size_t(kmax - o.k_min + 1) * runs.size();
  std::size_t done = 0;
  Fig4 out;
  for (int k = o.k_min; k <= kmax; ++k) {
    std::vector<IncrementalPca> models;
    for (const Run& run : runs) {
      if (progress) progress(done, total);
      Config c;
      c.space = SampleSpace::kSpatial;
      c.method = run.method;
      c.online_update = run.update;
      c.solver = Solver::exact;
      c.lazy = false;  // the paper decomposes after every update
      c.keep_coefficients = true;
      c.k = k;
      if (run.method == Method::new_training && !o.offline_start) c.initial = data.initial.size();
      if (run.method == Method::incremental_online || run.method == Method::incremental_offline) {
        c.criterion = Criterion::sample;
        c.sample_threshold = {o.threshold, true};
        if (o.axis == Fig4Axis::cap) {
          c.k = std::min(o.incremental_start, k);
          c.k_max = k;
        }
      }
      IncrementalPca m(c);
      m.set_layout(data.layout);
      if (o.offline_start) {
        m.start_offline(data.initial);
      } else {
        for (const auto& s : data.initial) m.update(s);
      }
      for (const auto& s : data.online) m.update(s);
      models.push_back(std::move(m));
      ++done;
    }
    Fig4Row r;
    r.k = k;
    for (int u = 0; u < 2; ++u) {
      Fig4Online& on = u == 0 ? r.paper : r.exact;
      on.new_training = models[std::size_t(3 * u)].method_reconstruction_error();
      on.nonincremental = models[std::size_t(3 * u + 1)].method_reconstruction_error();
      on.incremental = models[std::size_t(3 * u + 2)].method_reconstruction_error();
      on.incremental_k = models[std::size_t(3 * u + 2)].k();
    }
    r.nonincremental_offline = models[6].method_reconstruction_error();
    r.incremental_offline = models[7].method_reconstruction_error();
    r.incremental_offline_k = models[7].k();
    r.optimal = models[6].optimal_reconstruction_error(k);
    out.rows.push_back(r);
    out.trace = models[6].scatter_trace();
    out.samples = std::size_t(models[6].updates());
  }
  if (progress) progress(done, total);
  return out;
}

Fig4Claims figure4_claims(const Fig4& f, OnlineUpdate online, double close) {
  Fig4Claims c;
  const double floor = 1e-9 * f.trace;
  auto ratio = [&](double on, double off) { return std::max(on, floor) / std::max(off, floor); };
  // Strictly below, beyond rounding.
  auto below = [&](double a, double b) { return a < b - 1e-9 * std::max(b, floor); };
  for (const auto& r : f.rows) {
    const Fig4Online& on = r.online(online);
    if (r.k >= 8) {
      c.measured_close = true;
      const double a = ratio(on.nonincremental, r.nonincremental_offline);
      const double b = ratio(on.incremental, r.incremental_offline);
      if (a >= c.nonincremental_ratio) c.nonincremental_ratio = a, c.nonincremental_ratio_k = r.k;
      if (b >= c.incremental_ratio) c.incremental_ratio = b, c.incremental_ratio_k = r.k;
    } else {
      ++c.small;
      c.online_better += below(on.incremental, on.nonincremental);
      c.offline_better += below(r.incremental_offline, r.nonincremental_offline);
    }
  }
  c.nonincremental_close = c.measured_close && c.nonincremental_ratio <= 1.0 + close;
  c.incremental_close = c.measured_close && c.incremental_ratio <= 1.0 + close;
  c.close = c.nonincremental_close && c.incremental_close;
  c.online_small = c.small > 0 && c.online_better == c.small;
  c.offline_small = c.small > 0 && c.offline_better == c.small;
  c.better_small = c.online_small && c.offline_small;
  return c;
}

namespace {
LdaModel learn_lda(const Dataset& data, bool keep_scatter) {
  LdaOptions lo;
  lo.space = SampleSpace::kSpatial;
  lo.keep_scatter = keep_scatter;
  LdaModel m(lo);
  for (const auto& s : data.initial) m.add(s);
  for (const auto& s : data.online) m.add(s);
  m.set_layout(data.layout);
  return m;
}
}  // namespace

std::vector<Fig5Row> figure5(const Dataset& data, const std::vector<Sequence>& actual) {
  const LdaModel model = learn_lda(data, false);
  std::vector<std::string> order;
  std::map<std::string, std::vector<const Sequence*>> by;
  for (const auto& s : actual) {
    if (!by.count(s.label)) order.push_back(s.label);
    by[s.label].push_back(&s);
  }
  std::vector<Fig5Row> out;
  for (const auto& label : order) {
    const BlendResult b = blend(model, label);
    Fig5Row r;
    r.combination = label;
    r.performances = by[label].size();
    r.accuracy_min = 1e300;
    r.accuracy_max = -1e300;
    for (const Sequence* s : by[label]) {
      const double a = accuracy(s->X, b.sequence.X);
      r.accuracy += a;
      r.accuracy_min = std::min(r.accuracy_min, a);
      r.accuracy_max = std::max(r.accuracy_max, a);
      r.displacement_accuracy += displacement_accuracy(s->X, b.sequence.X, b.rest);
    }
    r.accuracy /= double(r.performances);
    r.displacement_accuracy /= double(r.performances);
    out.push_back(r);
  }
  return out;
}

Fig5Confusion figure5_confusion(const Dataset& data, const std::vector<Sequence>& actual) {
  const LdaModel model = learn_lda(data, false);
  Fig5Confusion f;
  std::vector<std::size_t> of(actual.size());
  for (std::size_t a = 0; a < actual.size(); ++a) {
    const auto it = std::find(f.combinations.begin(), f.combinations.end(), actual[a].label);
    of[a] = std::size_t(it - f.combinations.begin());
    if (it == f.combinations.end()) f.combinations.push_back(actual[a].label);
  }
  const auto c = Eigen::Index(f.combinations.size());
  std::vector<Eigen::MatrixXd> synth;
  for (const auto& label : f.combinations) synth.push_back(blend(model, label).sequence.X);
  f.rms = Eigen::MatrixXd::Zero(c, c);
  f.counts = Eigen::MatrixXi::Zero(c, c);
  Eigen::VectorXd per = Eigen::VectorXd::Zero(c);
  for (std::size_t a = 0; a < actual.size(); ++a) {
    const Eigen::MatrixXd& A = actual[a].X;
    const double cells = double(A.size()) / double(data.layout.dims());  // markers x frames
    Eigen::Index best = 0;
    double best_d = 0;
    for (Eigen::Index i = 0; i < c; ++i) {
      if (synth[std::size_t(i)].rows() != A.rows() || synth[std::size_t(i)].cols() != A.cols())
        throw Error("figure 5: performance " + std::to_string(a + 1) + " (" + actual[a].label +
                    ") does not have the shape of the synthesised behaviours");
      const double dist = (A - synth[std::size_t(i)]).norm() / std::sqrt(cells);
      f.rms(i, Eigen::Index(of[a])) += dist;
      if (i == 0 || dist < best_d) best = i, best_d = dist;
    }
    f.counts(Eigen::Index(of[a]), best) += 1;
    per(Eigen::Index(of[a])) += 1;
  }
  for (Eigen::Index j = 0; j < c; ++j) f.rms.col(j) /= per(j);
  for (Eigen::Index i = 0; i < c; ++i) {
    Eigen::Index j = 0;
    f.rms.row(i).minCoeff(&j);
    f.nearest.push_back(std::size_t(j));
  }
  return f;
}

Fig7 figure7(const Dataset& data, std::size_t p) {
  const LdaModel model = learn_lda(data, true);
  Fig7 f;
  f.scalars = ClassScalars::from_model(model);
  f.ranking = rank_subsets(f.scalars, p);
  f.determinant = rank_subsets_by_determinant(model, p);
  return f;
}

Fig7 figure7_motion_scaled(const Dataset& data, std::size_t p) {
  const LdaModel model = learn_lda(data, true);
  const Eigen::VectorXd rest = model.rest_pose();
  std::vector<ClassStatistics> classes = model.class_statistics();
  double within = 0, energy = 0;
  std::vector<double> e;
  for (const auto& c : classes) {
    within += c.scatter_trace;
    e.push_back((c.mean.colwise() - rest).squaredNorm());
    energy += e.back();
  }
  if (!(energy > 0)) throw Error("figure 7: the class means do not move from the rest pose");
  for (std::size_t i = 0; i < classes.size(); ++i) {
    auto& c = classes[i];
    const double target = within * e[i] / energy;
    const double s = c.scatter_trace > 0 ? target / c.scatter_trace : 0.0;
    c.scatter *= s;
    c.scatter_trace = target;
  }
  const LdaModel scaled =
      LdaModel::from_statistics(model.options(), model.rows(), model.frames(), std::move(classes));
  Fig7 f;
  f.scalars = ClassScalars::from_model(scaled);
  f.ranking = rank_subsets(f.scalars, p);
  f.determinant = rank_subsets_by_determinant(scaled, p);
  return f;
}

std::vector<double> relative_traces_direct(const Dataset& data,
                                           const std::vector<std::string>& labels,
                                           const std::vector<std::uint64_t>& masks) {
  std::vector<const Sequence*> all;
  for (const auto& s : data.initial) all.push_back(&s);
  for (const auto& s : data.online) all.push_back(&s);
  auto trace_about_mean = [](const std::vector<const Sequence*>& v) {
    if (v.empty()) return 0.0;
    Eigen::MatrixXd m = Eigen::MatrixXd::Zero(v[0]->X.rows(), v[0]->X.cols());
    for (auto* x : v) m += x->X;
    m /= double(v.size());
    double t = 0;
    for (auto* x : v) t += (x->X - m).squaredNorm();
    return t;
  };
  std::vector<double> out;
  for (std::uint64_t mask : masks) {
    std::vector<const Sequence*> in;
    double within = 0;
    for (std::size_t i = 0; i < labels.size(); ++i) {
      if (!(mask & (std::uint64_t(1) << i))) continue;
      std::vector<const Sequence*> cls;
      for (auto* x : all)
        if (x->label == labels[i]) cls.push_back(x), in.push_back(x);
      within += trace_about_mean(cls);
    }
    const double total = trace_about_mean(in);
    out.push_back(total > 0 ? 1.0 - within / total : 0.0);
  }
  return out;
}

}  // namespace mimic::reproduce
