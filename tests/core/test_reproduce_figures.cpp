// core/reproduce.hpp on a small setting: the numbers of Figures 4, 5 and 7 against independent
// computations and the orderings theory guarantees.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <map>

#include "base/error.hpp"
#include "core/blend.hpp"
#include "core/lda.hpp"
#include "core/reproduce.hpp"
#include "ipca_paper_reference.hpp"

using namespace mimic;
using namespace mimic::reproduce;
using mimic::Config;
using mimic::Criterion;
using mimic::Method;
using mimic::OnlineUpdate;

namespace {

Dataset small_humanoid(int online = 1) {
  HumanoidOptions o;
  o.online_per_class = online;
  o.seed = 3;
  return humanoid_dataset(o);
}

std::vector<const Sequence*> all_of(const Dataset& d) {
  std::vector<const Sequence*> v;
  for (const auto& s : d.initial) v.push_back(&s);
  for (const auto& s : d.online) v.push_back(&s);
  return v;
}

// Batch scatter of all samples in the spatial form, computed here from the raw sequences.
Eigen::MatrixXd batch_scatter(const std::vector<const Sequence*>& v) {
  Eigen::MatrixXd m = Eigen::MatrixXd::Zero(v[0]->X.rows(), v[0]->X.cols());
  for (auto* s : v) m += s->X;
  m /= double(v.size());
  Eigen::MatrixXd S = Eigen::MatrixXd::Zero(m.rows(), m.rows());
  for (auto* s : v) S += (s->X - m) * (s->X - m).transpose();
  return S;
}

}  // namespace

TEST(ReproduceData, HumanoidProtocol) {
  const Dataset d = small_humanoid(2);
  EXPECT_EQ(d.dimension(), 22u);
  ASSERT_EQ(d.initial.size(), 30u);
  EXPECT_EQ(d.online.size(), 12u);
  std::map<std::string, int> count;
  for (const auto& s : d.initial) {
    EXPECT_EQ(s.X.rows(), 22);
    EXPECT_EQ(s.X.cols(), 16);
    ++count[s.label];
  }
  ASSERT_EQ(count.size(), 6u);
  for (const auto& [label, n] : count) EXPECT_EQ(n, 5) << label;
}

TEST(ReproduceFigure4, OfflineIsTheSumOfTrailingEigenvaluesAndBoundsTheOthers) {
  const Dataset d = small_humanoid();
  const auto v = all_of(d);
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(batch_scatter(v));
  const Eigen::VectorXd ev = es.eigenvalues().reverse();  // descending
  for (auto axis : {Fig4Axis::start, Fig4Axis::cap}) {
    Fig4Options o;
    o.axis = axis;
    const Fig4 f = figure4(d, o);
    ASSERT_EQ(f.rows.size(), 22u);
    EXPECT_EQ(f.samples, v.size());
    EXPECT_NEAR(f.trace, ev.sum(), 1e-9 * ev.sum());
    const double tol = 1e-9 * ev.sum();
    double previous = ev.sum();
    for (const auto& r : f.rows) {
      const double trailing = ev.tail(22 - r.k).sum();
      EXPECT_NEAR(r.nonincremental_offline, trailing, tol) << "k " << r.k;
      EXPECT_NEAR(r.optimal, trailing, tol) << "k " << r.k;
      for (const Fig4Online* on : {&r.paper, &r.exact}) {
        // The batch optimum bounds every method with at most k eigen behaviours.
        EXPECT_LE(r.nonincremental_offline, on->nonincremental + tol) << "k " << r.k;
        EXPECT_LE(r.nonincremental_offline, on->new_training + tol) << "k " << r.k;
        EXPECT_LE(ev.tail(22 - on->incremental_k).sum(), on->incremental + tol) << "k " << r.k;
        if (axis == Fig4Axis::start) {
          EXPECT_GE(on->incremental_k, r.k);
        } else {
          EXPECT_LE(on->incremental_k, r.k);
        }
      }
      // The incremental off-line method is the batch PCA at the k it reached.
      EXPECT_NEAR(r.incremental_offline, ev.tail(22 - r.incremental_offline_k).sum(), tol);
      EXPECT_LE(r.nonincremental_offline, previous + tol);
      previous = r.nonincremental_offline;
    }
    EXPECT_NEAR(f.rows.back().nonincremental_offline, 0.0, tol);
  }
}

// Figure 4's on-line curves against the independent literal reference (every sample kept, its
// reconstruction re-expressed by eq. (7) on every update; the paper's update builds its
// eigenspace from those reconstructions): the off-line start, then the on-line set.
TEST(ReproduceFigure4, OnlineCurvesEqualTheLiteralReference) {
  const Dataset d = small_humanoid();
  Fig4Options o;
  o.k_max = 5;
  const Fig4 f = figure4(d, o);
  ASSERT_EQ(f.rows.size(), 5u);
  std::vector<Eigen::MatrixXd> initial;
  for (const auto& s : d.initial) initial.push_back(s.X);
  for (int x : {2, 5}) {
    const Fig4Row& r = f.rows[std::size_t(x - 1)];
    for (auto u : {OnlineUpdate::reconstructed, OnlineUpdate::exact}) {
      for (auto method : {Method::nonincremental_online, Method::incremental_online}) {
        Config c;
        c.method = method;
        c.online_update = u;
        c.k = x;
        if (method == Method::incremental_online) {
          c.criterion = Criterion::sample;
          c.sample_threshold = {o.threshold, true};
        }
        paper_ref::Reference ref(c);
        ref.start(initial);
        for (const auto& s : d.online) ref.add(s.X);
        const Fig4Online& on = r.online(u);
        const double got =
            method == Method::incremental_online ? on.incremental : on.nonincremental;
        EXPECT_NEAR(got, ref.error(), 1e-8 * ref.error()) << "x " << x << " " << to_string(u);
        if (method == Method::incremental_online) {
          EXPECT_EQ(on.incremental_k, ref.k);
        }
      }
    }
  }
}

// New training with the off-line start is the batch eigenspace of the initial set, frozen: its
// error is that eigenspace's error over every sample, computed here directly.
TEST(ReproduceFigure4, NewTrainingIsTheFrozenBatchEigenspaceOfTheInitialSet) {
  const Dataset d = small_humanoid(2);
  Fig4Options o;
  o.k_max = 4;
  const Fig4 f = figure4(d, o);
  std::vector<const Sequence*> init;
  for (const auto& s : d.initial) init.push_back(&s);
  Eigen::MatrixXd m0 = Eigen::MatrixXd::Zero(22, 16);
  for (auto* s : init) m0 += s->X;
  m0 /= double(init.size());
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(batch_scatter(init));
  for (const auto& r : f.rows) {
    const Eigen::MatrixXd E = es.eigenvectors().rightCols(r.k);
    double e = 0;
    for (auto* s : all_of(d)) {
      const Eigen::MatrixXd dd = s->X - m0;
      e += (dd - E * (E.transpose() * dd)).squaredNorm();
    }
    EXPECT_NEAR(r.paper.new_training, e, 1e-9 * e) << "k " << r.k;
    EXPECT_NEAR(r.exact.new_training, e, 1e-9 * e) << "k " << r.k;
    EXPECT_GT(r.paper.new_training, r.nonincremental_offline);
  }
}

TEST(ReproduceFigure4, BadRangesAreRefused) {
  const Dataset d = small_humanoid(0);
  Fig4Options o;
  o.k_min = 0;
  EXPECT_THROW(figure4(d, o), mimic::Error);
  o.k_min = 5;
  o.k_max = 3;
  EXPECT_THROW(figure4(d, o), mimic::Error);
  EXPECT_THROW(parse_fig4_axis("middle"), mimic::Error);
}

// The claims from made-up rows, where the answer is known.
TEST(ReproduceFigure4, ClaimsAreDecidedPerPairAndRelativeToTheOfflineError) {
  Fig4 f;
  f.trace = 1e6;
  for (int k = 1; k <= 10; ++k) {
    Fig4Row r;
    r.k = k;
    r.nonincremental_offline = 1e5 / k;
    r.incremental_offline = k < 8 ? r.nonincremental_offline / 2 : r.nonincremental_offline;
    r.paper = {0, 1.05e5 / k, k < 8 ? 0.6e5 / k : 1.05e5 / k, k};
    r.exact = r.paper;
    r.exact.nonincremental = k == 9 ? 2e5 / k : r.paper.nonincremental;  // twice the off-line
    if (k == 3) r.exact.incremental = r.exact.nonincremental;            // not better at 3
    f.rows.push_back(r);
  }
  const Fig4Claims p = figure4_claims(f, OnlineUpdate::reconstructed, 0.10);
  EXPECT_TRUE(p.close);
  EXPECT_NEAR(p.nonincremental_ratio, 1.05, 1e-12);
  EXPECT_EQ(p.small, 7);
  EXPECT_TRUE(p.better_small);
  const Fig4Claims e = figure4_claims(f, OnlineUpdate::exact, 0.10);
  EXPECT_FALSE(e.nonincremental_close);  // 1% of the trace, but twice the off-line error
  EXPECT_EQ(e.nonincremental_ratio_k, 9);
  EXPECT_TRUE(e.incremental_close);
  EXPECT_FALSE(e.online_small);
  EXPECT_EQ(e.online_better, 6);
  EXPECT_TRUE(e.offline_small);
  EXPECT_FALSE(e.better_small);
  EXPECT_FALSE(figure4_claims(f, OnlineUpdate::reconstructed, 0.01).close);
}

TEST(ReproduceFigure7, RankingMatchesADirectComputation) {
  const Dataset d = small_humanoid();
  const Fig7 f = figure7(d, 4);
  ASSERT_EQ(f.ranking.size(), 15u);
  for (std::size_t i = 1; i < f.ranking.size(); ++i)
    EXPECT_GE(f.ranking[i - 1].relative_trace, f.ranking[i].relative_trace);
  // J of every subset from the raw samples of its classes: between / total scatter traces.
  const auto v = all_of(d);
  for (const auto& s : f.ranking) {
    std::vector<const Sequence*> in;
    std::map<std::string, std::vector<const Sequence*>> by;
    for (std::size_t c : s.members())
      for (auto* x : v)
        if (x->label == f.scalars.labels[c]) in.push_back(x), by[x->label].push_back(x);
    const double total = batch_scatter(in).trace();
    double within = 0;
    for (const auto& [label, xs] : by) within += batch_scatter(xs).trace();
    EXPECT_NEAR(s.total_trace, total, 1e-8 * total);
    EXPECT_NEAR(s.relative_trace, (total - within) / total, 1e-8);
  }
}

// A synthesised combination must be nearer to the performances of its own combination than to
// those of any other: a blend of the wrong parts, a literal sum of absolute poses or a class mean
// without its motion would not be. The displacement accuracy is against the rest pose (0 for a
// synthesis that does not move at all).
TEST(ReproduceFigure5, EachSynthesisIsNearestToItsOwnCombination) {
  const Dataset d = small_humanoid(2);
  const std::vector<std::string> combos = {"M1+M4", "M2+M5", "M3+M6", "M1+M5", "M2+M4"};
  const auto actual = humanoid_performances(combos, 3, 16, 0.1, 99);
  const auto rows = figure5(d, actual);
  ASSERT_EQ(rows.size(), 5u);
  const Fig5Confusion c = figure5_confusion(d, actual);
  ASSERT_EQ(c.combinations, combos);
  for (std::size_t i = 0; i < combos.size(); ++i) {
    EXPECT_EQ(c.nearest[i], i) << combos[i];
    EXPECT_EQ(c.counts(Eigen::Index(i), Eigen::Index(i)), 3) << combos[i];
    EXPECT_EQ(rows[i].performances, 3u);
    EXPECT_LE(rows[i].accuracy_min, rows[i].accuracy);
    EXPECT_LE(rows[i].accuracy, rows[i].accuracy_max);
    EXPECT_GT(rows[i].displacement_accuracy, 0.5) << combos[i];
  }
  EXPECT_EQ(c.counts.sum(), 15);
  // One cell recomputed: the M2+M4 synthesis against the M1+M5 performances, RMS over the 11
  // markers and 16 frames.
  LdaModel model;
  for (const auto* s : all_of(d)) model.add(*s);
  const Eigen::MatrixXd S = blend(model, "M2+M4").sequence.X;
  double rms = 0;
  int n = 0;
  for (const auto& a : actual)
    if (a.label == "M1+M5") rms += (a.X - S).norm() / std::sqrt(11.0 * 16.0), ++n;
  ASSERT_EQ(n, 3);
  EXPECT_NEAR(c.rms(4, 3), rms / n, 1e-9 * rms);
}
