#include "core/evaluate.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <map>

#include "core/error.hpp"

namespace mimic {

EvalConfig default_eval_config() {
  EvalConfig c;
  c.prepare.frames = 16;
  // An evaluation scores every recording: one the classifier refuses is an error, not a sequence
  // to leave out. Off-line, a whole recording is at hand, so every gap is filled (interpolated
  // between sightings, held at the ends); only a marker never seen makes a recording unusable.
  // seqbuffer's limits (0.2 s, 20%) are for cutting live streams, where a dropped segment means
  // no decision rather than a wrong one; --max-gap 0.2 --max-missing 0.2 applies them here.
  c.prepare.max_gap = std::numeric_limits<double>::infinity();
  c.prepare.max_missing = 1.0;
  c.model.space = SampleSpace::kSpatial;
  c.model.method = Method::nonincremental_online;
  c.model.k = 8;
  c.model.classify_by = ClassifyBy::nearest_neighbour;
  c.model.store_per_class = 100000;        // every training sample
  c.model.unknown = Threshold{0.0, true};  // an evaluation always picks a class
  return c;
}

NormaliseConfig auto_normalise(const Layout& layout) {
  NormaliseConfig n;
  static constexpr std::array<const char*, 7> kRoots{"hip_c", "hip_centre", "hip_center", "pelvis",
                                                     "root",  "hips",       "hip"};
  static constexpr std::array<const char*, 4> kUpper{"neck", "spine", "chest", "head"};
  std::string root, upper;
  for (const char* r : kRoots)
    if (layout.index_of(r)) {
      root = r;
      break;
    }
  for (const char* u : kUpper)
    if (layout.index_of(u)) {
      upper = u;
      break;
    }
  if (root.empty() || upper.empty()) return n;
  n.mode = Normalisation::root_scale;
  n.root = root;
  n.reference = RootReference::frame;
  n.scale_a = root;
  n.scale_b = upper;
  return n;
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

void add_velocity(Sequence& seq) {
  const Eigen::Index r = seq.X.rows(), q = seq.X.cols();
  Eigen::MatrixXd out(2 * r, q);
  out.topRows(r) = seq.X;
  for (Eigen::Index j = 0; j < q; ++j) {
    const Eigen::Index a = std::max<Eigen::Index>(j - 1, 0),
                       b = std::min<Eigen::Index>(j + 1, q - 1);
    out.block(r, j, r, 1) = (seq.X.col(b) - seq.X.col(a)) / double(b - a);
  }
  seq.X = std::move(out);
}

Prepared make_sequence(const Layout& layout, const std::vector<Frame>& frames,
                       const EvalConfig& config, const std::string& label) {
  Prepared p = prepare(layout, frames, config.prepare, label);
  if (p.ok() && config.velocity) add_velocity(*p.sequence);
  return p;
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

EvalResult evaluate(const std::vector<Sequence>& train, const std::vector<Sequence>& test,
                    const Config& model,
                    const std::function<void(std::size_t, std::size_t)>& progress) {
  if (train.empty()) throw Error("evaluate: no training sequence");
  if (test.empty()) throw Error("evaluate: no test sequence");
  Config cfg = model;
  // k cannot exceed the dimension of the sample space.
  const Eigen::Index d =
      cfg.space == SampleSpace::kSpatial ? train.front().X.rows() : train.front().X.size();
  cfg.k = int(std::min<Eigen::Index>(cfg.k, d));
  IncrementalPca pca(cfg);
  const std::size_t total = train.size() + test.size();
  EvalResult r;
  for (const Sequence& s : train) {
    if (s.label.empty()) throw Error("evaluate: a training sequence has no label");
    pca.update(s);
    ++r.train;
    if (progress) progress(r.train, total);
  }
  for (const Sequence& s : test) {
    const Classification c = pca.classify(s);
    r.confusion.add(s.label, c.label);
    ++r.test;
    if (progress) progress(r.train + r.test, total);
  }
  r.k = pca.k();
  return r;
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

}  // namespace mimic
