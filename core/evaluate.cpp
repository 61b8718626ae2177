#include "core/evaluate.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <map>

#include "base/error.hpp"
#include "core/defaults.hpp"

namespace mimic {

EvalConfig default_eval_config() {
  EvalConfig c;
  c.prepare = default_preparation(Layout());
  c.model = default_model_config();
  return c;
}

EvalConfig default_eval_config(const Layout& layout) {
  EvalConfig c = default_eval_config();
  c.prepare = default_preparation(layout);
  return c;
}

std::string recording_label(const MarkerFile& file) {
  std::map<std::string, std::size_t> count;
  for (const Frame& f : file.frames)
    if (!f.label.empty()) ++count[f.label];
  std::string best;
  std::size_t most = 0;
  for (const auto& [label, n] : count)
    if (n > most) {
      most = n;
      best = label;
    }
  if (!best.empty()) return best;
  if (auto l = file.header.get("label")) return *l;
  if (auto l = file.header.get("action_name")) return *l;
  return {};
}

Prepared make_sequence(const Layout& layout, const std::vector<Frame>& frames,
                       const EvalConfig& config, const std::string& label) {
  return prepare(layout, frames, config.prepare, label);
}

int Confusion::index(const std::string& label) {
  for (std::size_t i = 0; i < labels_.size(); ++i)
    if (labels_[i] == label) return int(i);
  labels_.push_back(label);
  const Eigen::Index n = Eigen::Index(labels_.size());
  Eigen::MatrixXi grown = Eigen::MatrixXi::Zero(n, n);
  if (counts_.size() > 0) grown.topLeftCorner(n - 1, n - 1) = counts_;
  counts_ = std::move(grown);
  return int(n - 1);
}

void Confusion::add(const std::string& truth, const std::string& predicted) {
  const int t = index(truth);
  const int p = index(predicted);
  ++counts_(t, p);
}

std::size_t Confusion::total() const { return counts_.size() ? std::size_t(counts_.sum()) : 0; }
std::size_t Confusion::correct() const { return counts_.size() ? std::size_t(counts_.trace()) : 0; }
double Confusion::accuracy() const {
  const std::size_t n = total();
  return n ? double(correct()) / double(n) : 0.0;
}
std::vector<double> Confusion::per_class() const {
  std::vector<double> out(labels_.size(), kNaN);
  for (std::size_t i = 0; i < labels_.size(); ++i) {
    const int n = counts_.row(Eigen::Index(i)).sum();
    if (n > 0) out[i] = double(counts_(Eigen::Index(i), Eigen::Index(i))) / double(n);
  }
  return out;
}

void Confusion::add(const Confusion& other) {
  for (std::size_t i = 0; i < other.labels_.size(); ++i) {
    const int t = index(other.labels_[i]);
    for (std::size_t j = 0; j < other.labels_.size(); ++j) {
      const int p = index(other.labels_[j]);
      counts_(t, p) += other.counts_(Eigen::Index(i), Eigen::Index(j));
    }
  }
}

namespace {

EvalResult run_evaluation(const std::vector<Sequence>& train, const std::vector<Sequence>& test,
                          const Config& model, const Layout* layout, const PrepareConfig* prepare,
                          const std::function<void(std::size_t, std::size_t)>& progress) {
  if (train.empty()) throw Error("evaluate: no training sequence");
  if (test.empty()) throw Error("evaluate: no test sequence");
  // k cannot exceed the dimension of the sample space: the default k is made min(k, d) by the
  // model (Config::k_at_most_dimension), an explicit k above d is refused by it.
  const Config& cfg = model;
  IncrementalPca pca(cfg);
  if (layout && Eigen::Index(layout->rows()) == train.front().X.rows()) pca.set_layout(*layout);
  if (prepare) pca.set_preparation(*prepare);
  const std::size_t total = train.size() + test.size();
  EvalResult r;
  for (const Sequence& s : train) {
    if (s.label.empty()) throw Error("evaluate: a training sequence has no label");
    pca.update(s);
    ++r.train;
    if (progress) progress(r.train, total);
  }
  for (const Sequence& s : test) {
    Classification c = pca.classify(s);
    r.confusion.add(s.label, c.label);
    r.decisions.push_back(std::move(c));
    ++r.test;
    if (progress) progress(r.train + r.test, total);
  }
  r.k = pca.k();
  return r;
}

}  // namespace

EvalResult evaluate(const std::vector<Sequence>& train, const std::vector<Sequence>& test,
                    const Config& model,
                    const std::function<void(std::size_t, std::size_t)>& progress) {
  return run_evaluation(train, test, model, nullptr, nullptr, progress);
}

EvalResult evaluate(const std::vector<Sequence>& train, const std::vector<Sequence>& test,
                    const EvalConfig& config, const Layout& layout,
                    const std::function<void(std::size_t, std::size_t)>& progress) {
  return run_evaluation(train, test, config.model, &layout, &config.prepare, progress);
}

SelfTrainEval evaluate_self_training(const std::vector<Sequence>& labelled,
                                     const std::vector<Sequence>& stream,
                                     const std::vector<Sequence>& test, const EvalConfig& config,
                                     const Layout& layout, const Gate& gate) {
  if (labelled.empty()) throw Error("evaluate: no labelled sequence to start from");
  Config cfg = config.model;
  IncrementalPca pca(cfg);
  if (Eigen::Index(layout.rows()) == labelled.front().X.rows()) pca.set_layout(layout);
  pca.set_preparation(config.prepare);
  SelfTrainEval r;
  for (const Sequence& s : labelled) {
    if (s.label.empty()) throw Error("evaluate: a labelled sequence has no label");
    pca.update(s);
    ++r.labelled;
  }
  {
    IncrementalPca initial = pca;
    for (const Sequence& s : test) r.initial.add(s.label, initial.classify(s).label);
  }
  for (const Sequence& s : stream) {
    Sequence unlabelled = s;
    unlabelled.label.clear();
    const SelfTrainResult st = pca.self_train(unlabelled, gate);
    ++r.stream;
    r.decisions.add(s.label, st.classification.label);
    if (st.classification.unknown) ++r.unknown;
    if (st.accepted) {
      ++r.accepted;
      if (st.classification.label != s.label) ++r.accepted_wrong;
    }
  }
  for (const Sequence& s : test) r.test.add(s.label, pca.classify(s).label);
  return r;
}

void collect_unknown_samples(const std::vector<Sequence>& train, const std::vector<Sequence>& test,
                             const EvalConfig& config, const Layout& layout, UnknownSamples& out) {
  std::vector<std::string> labels;
  for (const Sequence& s : train)
    if (std::find(labels.begin(), labels.end(), s.label) == labels.end()) labels.push_back(s.label);
  for (const std::string& held : labels) {
    Config cfg = config.model;
    IncrementalPca pca(cfg);
    if (Eigen::Index(layout.rows()) == train.front().X.rows()) pca.set_layout(layout);
    pca.set_preparation(config.prepare);
    for (const Sequence& s : train)
      if (s.label != held) pca.update(s);
    if (pca.updates() == 0) continue;
    for (const Sequence& s : test) {
      const Classification c = pca.classify(s);
      const bool novel = s.label == held;
      (novel ? out.novel_distance : out.known_distance).push_back(c.distance_relative);
      (novel ? out.novel_recon : out.known_recon).push_back(c.recon_error_relative);
    }
  }
}

MsrSplit msr_cross_subject(const std::vector<msr::DatasetEntry>& entries, int subset) {
  const std::span<const int> actions = msr::action_subset(subset);
  MsrSplit s;
  for (const msr::DatasetEntry& e : entries) {
    if (std::find(actions.begin(), actions.end(), e.id.action) == actions.end()) continue;
    (msr::is_train_subject(e.id.subject) ? s.train : s.test).push_back(e);
  }
  return s;
}

std::vector<MsrSplit> msr_leave_one_subject_out(const std::vector<msr::DatasetEntry>& entries,
                                                int subset) {
  const MsrSplit all = msr_cross_subject(entries, subset);
  std::vector<MsrSplit> folds;
  for (int held : msr::kTrainSubjects) {
    MsrSplit f;
    for (const msr::DatasetEntry& e : all.train)
      (e.id.subject == held ? f.test : f.train).push_back(e);
    folds.push_back(std::move(f));
  }
  return folds;
}

}  // namespace mimic
