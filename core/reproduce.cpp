#include "core/reproduce.hpp"

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>

#include "core/blend.hpp"
#include "core/error.hpp"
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
                                            std::uint64_t seed) {
  humanoid::PerformerOptions po;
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

Fig4 figure4(const Dataset& data, const Fig4Options& o, const std::function<void(int)>& progress) {
  if (data.initial.empty()) throw Error("figure 4: the initial training set is empty");
  const int d = int(data.dimension());
  const int kmax = o.k_max > 0 ? std::min(o.k_max, d) : d;
  if (o.k_min < 1 || o.k_min > kmax)
    throw Error("figure 4: k range " + std::to_string(o.k_min) + ".." + std::to_string(kmax) +
                " is empty");
  if (o.incremental_start < 1) throw Error("figure 4: incremental start must be >= 1");
  Fig4 out;
  for (int k = o.k_min; k <= kmax; ++k) {
    if (progress) progress(k);
    auto make = [&](Method m) {
      Config c;
      c.space = SampleSpace::kSpatial;
      c.method = m;
      c.solver = Solver::exact;
      c.lazy = false;  // the paper decomposes after every update
      c.keep_coefficients = true;
      c.k = k;
      if (m == Method::new_training) c.initial = data.initial.size();
      if (m == Method::incremental_online || m == Method::incremental_offline) {
        c.k = std::min(o.incremental_start, k);
        c.k_max = k;
        c.criterion = Criterion::sample;
        c.sample_threshold = {o.threshold, true};
      }
      return IncrementalPca(c);
    };
    std::vector<IncrementalPca> models;
    for (Method m :
         {Method::new_training, Method::nonincremental_online, Method::incremental_online,
          Method::nonincremental_offline, Method::incremental_offline})
      models.push_back(make(m));
    for (auto& m : models) {
      m.set_layout(data.layout);
      for (const auto& s : data.initial) m.update(s);
      for (const auto& s : data.online) m.update(s);
    }
    Fig4Row r;
    r.k = k;
    r.new_training = models[0].method_reconstruction_error();
    r.nonincremental_online = models[1].method_reconstruction_error();
    r.incremental_online = models[2].method_reconstruction_error();
    r.incremental_online_k = models[2].k();
    r.nonincremental_offline = models[3].method_reconstruction_error();
    r.incremental_offline = models[4].method_reconstruction_error();
    r.incremental_offline_k = models[4].k();
    r.optimal = models[3].optimal_reconstruction_error(k);
    out.rows.push_back(r);
    out.trace = models[3].scatter_trace();
    out.samples = std::size_t(models[3].updates());
  }
  return out;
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

Fig7 figure7(const Dataset& data, std::size_t p) {
  const LdaModel model = learn_lda(data, false);
  Fig7 f;
  f.scalars = ClassScalars::from_model(model);
  f.ranking = rank_subsets(f.scalars, p);
  return f;
}

}  // namespace mimic::reproduce
