// The incremental and lazy methods: no growth below the thresholds, none for the non-incremental
// methods, lazy decomposition bounds, new training's frozen eigenspace.
#include <gtest/gtest.h>

#include "core/error.hpp"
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
  Generator g(8, 4, 3, 28, 50.0, 0.01);
  Config c;
  c.space = SampleSpace::kSpatiotemporal;  // three patterns span three dimensions
  c.solver = mimic::Solver::exact;
  c.method = Method::incremental_online;
  c.k = 3;
  c.criterion = Criterion::sample;
  c.sample_threshold = {0.5, true};  // three patterns, k = 3: every sample is well explained
  IncrementalPca m(c);
  Config c2 = c;
  c2.method = Method::nonincremental_online;
  c2.sample_threshold = {0.0, true};
  IncrementalPca fixed(c2);
  for (int i = 0; i < 40; ++i) {
    auto s = g.next();
    EXPECT_FALSE(m.update(s).grew);
    EXPECT_FALSE(fixed.update(s).grew);
  }
  EXPECT_EQ(m.k(), 3);
  EXPECT_EQ(fixed.k(), 3);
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
