// The incremental and lazy methods: growth on either side of the threshold, none for the
// non-incremental methods, lazy decomposition bounds, new training's frozen eigenspace.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <vector>

#include "base/error.hpp"
#include "ipca_test_util.hpp"

using namespace ipca_test;
using mimic::Config;
using mimic::Criterion;
using mimic::IncrementalPca;
using mimic::Method;
using mimic::SampleSpace;

// Growth exactly where the criteria say, and the eq. (7) bookkeeping against a literal
// re-projection of every sample, are checked against the independent reference of
// ipca_paper_reference.hpp in test_ipca_paper.cpp (both on-line updates, both forms of
// criterion 2, forgetting). This file keeps the properties that need no reference.

TEST(IpcaGrowth, NoGrowthBelowThresholdAndNoneForNonIncremental) {
  // Three patterns, k = 2: every sample leaves part of the third pattern outside the subspace.
  // Criterion 1 (relative) computed here from its definition for each judged sample: with E the
  // k leading eigenvectors of the batch scatter of the samples before it (the exact solver's
  // eigenspace) and m their mean, ||(I - E E^T)(X - m)||^2 / ||X - m||^2, judged once more than k
  // samples were learned. With the threshold just above the largest value nothing grows; just
  // below it, k grows at that sample and no earlier.
  constexpr int kK = 2, kN = 30;
  Generator g(8, 4, 3, 28, 50.0, 0.01);
  std::vector<mimic::Sequence> seqs;
  for (int i = 0; i < kN; ++i) seqs.push_back(g.next());
  std::vector<Eigen::VectorXd> x;
  for (const auto& s : seqs) x.push_back(Eigen::Map<const Eigen::VectorXd>(s.X.data(), s.X.size()));
  double top = -1;
  int at = -1;
  for (int i = kK + 1; i < kN; ++i) {
    Eigen::VectorXd m = Eigen::VectorXd::Zero(x[0].size());
    for (int j = 0; j < i; ++j) m += x[std::size_t(j)];
    m /= double(i);
    Eigen::MatrixXd S = Eigen::MatrixXd::Zero(m.size(), m.size());
    for (int j = 0; j < i; ++j) S += (x[std::size_t(j)] - m) * (x[std::size_t(j)] - m).transpose();
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(S);  // ascending
    const Eigen::MatrixXd E = es.eigenvectors().rightCols(kK);
    const Eigen::VectorXd d = x[std::size_t(i)] - m;
    const double v = (d - E * (E.transpose() * d)).squaredNorm() / d.squaredNorm();
    if (v > top) {
      top = v;
      at = i;
    }
  }
  ASSERT_GT(top, 1e-3) << "the data leave nothing outside the subspace";
  Config c;
  c.space = SampleSpace::kSpatiotemporal;
  c.solver = mimic::Solver::exact;
  c.method = Method::incremental_online;
  c.k = kK;
  c.k_max = kK + 1;  // one growth at most: the values above stay those of k = 2
  c.criterion = Criterion::sample;
  Config above = c, below = c;
  above.sample_threshold = {top * (1 + 1e-6), true};
  below.sample_threshold = {top * (1 - 1e-6), true};
  Config fixed_config = c;
  fixed_config.method = Method::nonincremental_online;
  fixed_config.sample_threshold = {0.0, true};
  IncrementalPca no(above), yes(below), fixed(fixed_config);
  for (int i = 0; i < kN; ++i) {
    EXPECT_FALSE(no.update(seqs[std::size_t(i)]).grew) << "sample " << i;
    EXPECT_FALSE(fixed.update(seqs[std::size_t(i)]).grew) << "sample " << i;
    const auto r = yes.update(seqs[std::size_t(i)]);
    EXPECT_EQ(r.grew, i == at) << "sample " << i << " (the largest value is sample " << at << "'s)";
    if (r.growth) {
      EXPECT_NEAR(r.growth->sample_error, top, 1e-9 * top);
    }
  }
  EXPECT_EQ(no.k(), kK);
  EXPECT_EQ(yes.k(), kK + 1);
  EXPECT_EQ(fixed.k(), kK);
}

TEST(IpcaGrowth, LazyOnlineErrorIsBetweenTheOptimumAndTheFrozenSpace) {
  // Lazy decomposition folds samples into the eigenspace in batches: the on-line error it reports
  // is an upper bound of the batch optimum, and the scatter stays exact.
  Generator g(10, 6, 8, 29);
  Config c;
  c.k = 3;
  c.lazy = true;
  c.lazy_buffer = 16;
  IncrementalPca lazy(c);
  c.lazy = false;
  IncrementalPca eager(c);
  std::vector<mimic::Sequence> all;
  for (int i = 0; i < 100; ++i) {
    all.push_back(g.next());
    lazy.update(all.back());
    eager.update(all.back());
  }
  Batch b(all, SampleSpace::kSpatial);
  EXPECT_GE(lazy.method_reconstruction_error(), b.tail(3) * (1 - 1e-12));
  EXPECT_GE(eager.method_reconstruction_error(), b.tail(3) * (1 - 1e-12));
  EXPECT_LE((lazy.scatter() - eager.scatter()).norm(), 1e-12 * b.scatter.norm());
  EXPECT_NEAR(lazy.optimal_reconstruction_error(3), b.tail(3), 1e-9 * b.tail(0));
}

TEST(IpcaGrowth, NewTrainingKeepsTheFrozenEigenspace) {
  Generator g(8, 4, 6, 30);
  Config c;
  c.method = Method::new_training;
  c.k = 2;
  c.initial = 20;
  IncrementalPca m(c);
  std::vector<mimic::Sequence> all;
  for (int i = 0; i < 20; ++i) {
    all.push_back(g.next());
    m.update(all.back());
  }
  EXPECT_TRUE(m.frozen());
  const MatrixXd E0 = m.basis();
  const MatrixXd m0 = m.representation_mean();
  MatrixXd shift = MatrixXd::Constant(8, 4, 3.0);
  for (int i = 0; i < 30; ++i) {
    all.push_back(g.next({}, &shift));
    m.update(all.back());
  }
  EXPECT_EQ(m.basis(), E0);
  EXPECT_EQ(m.representation_mean(), m0);
  double e = 0;
  for (const auto& s : all) {
    MatrixXd d = s.X - m0;
    e += (d - E0 * (E0.transpose() * d)).squaredNorm();
  }
  EXPECT_NEAR(m.method_reconstruction_error(), e, 1e-9 * e);
  // The statistics kept learning: the optimum is below the frozen space's error.
  EXPECT_LT(m.optimal_reconstruction_error(2), e);
  Config other;
  IncrementalPca online(other);
  online.update(all[0]);
  EXPECT_THROW(online.freeze(), mimic::Error);
}
