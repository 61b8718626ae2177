// core/reproduce.hpp on a small setting: the numbers of Figures 4, 5 and 7 against independent
// computations and the orderings theory guarantees.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <map>

#include "core/error.hpp"
#include "core/reproduce.hpp"

using namespace mimic;
using namespace mimic::reproduce;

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
  const Fig4 f = figure4(d);
  ASSERT_EQ(f.rows.size(), 22u);
  EXPECT_EQ(f.samples, v.size());
  EXPECT_NEAR(f.trace, ev.sum(), 1e-9 * ev.sum());
  const double tol = 1e-9 * ev.sum();
  double previous = ev.sum();
  for (const auto& r : f.rows) {
    const double trailing = ev.tail(22 - r.k).sum();
    EXPECT_NEAR(r.nonincremental_offline, trailing, tol) << "k " << r.k;
    EXPECT_NEAR(r.optimal, trailing, tol) << "k " << r.k;
    // The batch optimum bounds every method with at most k eigen behaviours.
    EXPECT_LE(r.nonincremental_offline, r.nonincremental_online + tol) << "k " << r.k;
    EXPECT_LE(r.nonincremental_offline, r.incremental_online + tol) << "k " << r.k;
    EXPECT_LE(r.nonincremental_offline, r.incremental_offline + tol) << "k " << r.k;
    EXPECT_LE(r.nonincremental_offline, r.new_training + tol) << "k " << r.k;
    EXPECT_LE(r.incremental_online_k, r.k);
    EXPECT_LE(r.incremental_offline_k, r.k);
    EXPECT_GE(r.incremental_offline_k, 1);
    // When the incremental off-line method reached the cap it is the batch PCA with that k.
    if (r.incremental_offline_k == r.k) {
      EXPECT_NEAR(r.incremental_offline, r.nonincremental_offline, tol) << "k " << r.k;
    }
    EXPECT_LE(r.nonincremental_offline, previous + tol);
    previous = r.nonincremental_offline;
  }
  EXPECT_NEAR(f.rows.back().nonincremental_offline, 0.0, tol);
}

// New training learns the initial set exactly like the non-incremental on-line method (eq. (7)
// after every update) and then freezes: without on-line data the two must agree.
TEST(ReproduceFigure4, NewTrainingWithoutOnlineDataIsTheOnlineMethod) {
  Dataset d = small_humanoid(0);
  ASSERT_TRUE(d.online.empty());
  Fig4Options o;
  o.k_max = 6;
  const Fig4 f = figure4(d, o);
  ASSERT_EQ(f.rows.size(), 6u);
  for (const auto& r : f.rows)
    EXPECT_NEAR(r.new_training, r.nonincremental_online, 1e-9 * f.trace) << "k " << r.k;
  // With on-line data the frozen eigenspace no longer fits all the samples as well.
  d = small_humanoid(2);
  const Fig4 g = figure4(d, o);
  EXPECT_GT(g.rows[2].new_training, g.rows[2].nonincremental_offline);
}

TEST(ReproduceFigure4, BadRangesAreRefused) {
  const Dataset d = small_humanoid(0);
  Fig4Options o;
  o.k_min = 0;
  EXPECT_THROW(figure4(d, o), mimic::Error);
  o.k_min = 5;
  o.k_max = 3;
  EXPECT_THROW(figure4(d, o), mimic::Error);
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

TEST(ReproduceFigure5, SynthesisedCombinationsResembleThePerformances) {
  const Dataset d = small_humanoid();
  const auto actual = humanoid_performances({"M2+M5", "M1"}, 2, 16, 0.1, 99);
  const auto rows = figure5(d, actual);
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(rows[0].combination, "M2+M5");
  EXPECT_EQ(rows[0].performances, 2u);
  for (const auto& r : rows) {
    EXPECT_LE(r.accuracy_min, r.accuracy);
    EXPECT_LE(r.accuracy, r.accuracy_max);
    EXPECT_LE(r.accuracy_max, 1.0);
    // A single behaviour is its class mean seen through the eigen behaviours; a combination of an
    // arm and a leg moves disjoint markers, so its displacements add: both must be close.
    EXPECT_GT(r.accuracy, 0.9) << r.combination;
    EXPECT_GT(r.displacement_accuracy, 0.5) << r.combination;
  }
}
