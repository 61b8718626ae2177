// The incremental methods: k grows exactly when criterion 1 or 2 says so, and the on-line
// methods' eq. (7) bookkeeping equals re-projecting every stored coefficient literally.
#include <gtest/gtest.h>

#include "core/error.hpp"
#include "ipca_test_util.hpp"

using namespace ipca_test;
using mimic::Config;
using mimic::Criterion;
using mimic::IncrementalPca;
using mimic::Method;
using mimic::SampleSpace;

namespace {

// The paper's on-line procedure taken literally: every coefficient a_i kept and re-expressed by
// eq. (7) on every update (O(n) per update; fine for a test), growth decided from its definition.
struct LiteralOnline {
  LiteralOnline(int k, int kmax, Criterion crit, mimic::Threshold t1, mimic::Threshold t2,
                bool online, std::size_t grow_after)
      : k(k), kmax(kmax), crit(crit), t1(t1), t2(t2), online(online), grow_after(grow_after) {}

  bool add(const MatrixXd& X) {
    bool grew = false;
    const bool judge =
        !X_.empty() && X_.size() >= grow_after && k < kmax && crit != Criterion::none;
    double e1 = 0, e1n = 1, e2 = 0, tr = 1;
    if (judge) {
      MatrixXd d = X - m;
      e1 = (d - E * (E.transpose() * d)).squaredNorm();
      e1n = d.squaredNorm();
    }
    std::vector<mimic::Sequence> seqs;
    for (const auto& x : X_) seqs.push_back(mimic::Sequence{x, {}, 0, 0});
    seqs.push_back(mimic::Sequence{X, {}, 0, 0});
    Batch b(seqs, SampleSpace::kSpatial);
    if (judge) {
      tr = b.scatter.trace();
      for (std::size_t i = 0; i < X_.size(); ++i) {
        MatrixXd r = online ? MatrixXd(E * (a_[i] + E.transpose() * (m - b.mean)) + b.mean)
                            : MatrixXd(E * (E.transpose() * (X_[i] - b.mean)) + b.mean);
        e2 += (X_[i] - r).squaredNorm();
      }
      MatrixXd d = X - b.mean;
      e2 += (d - E * (E.transpose() * d)).squaredNorm();
      const double v1 = t1.relative ? e1 / e1n : e1;
      const double v2 = t2.relative ? e2 / tr : e2;
      const bool by1 = (crit == Criterion::sample || crit == Criterion::either) && v1 > t1.value;
      const bool by2 = (crit == Criterion::total || crit == Criterion::either) && v2 > t2.value;
      if (by1 || by2) {
        ++k;
        grew = true;
      }
    }
    MatrixXd E2 = b.vectors.leftCols(k);
    for (std::size_t i = 0; i < X_.size(); ++i)
      a_[i] = online ? MatrixXd(E2.transpose() * (E * a_[i] + m - b.mean))
                     : MatrixXd(E2.transpose() * (X_[i] - b.mean));
    X_.push_back(X);
    a_.push_back(E2.transpose() * (X - b.mean));
    E = E2;
    m = b.mean;
    return grew;
  }
  double error() const {
    double e = 0;
    for (std::size_t i = 0; i < X_.size(); ++i) e += (X_[i] - m - E * a_[i]).squaredNorm();
    return e;
  }
  int k, kmax;
  Criterion crit;
  mimic::Threshold t1, t2;
  bool online;
  std::size_t grow_after;
  std::vector<MatrixXd> X_, a_;
  MatrixXd E, m;
};

struct Case {
  Method method;
  Criterion crit;
  mimic::Threshold t1, t2;
};

void run_case(const Case& cs, unsigned seed, int* growths) {
  Generator g(8, 4, 10, seed, 50.0, 0.01);
  Config c;
  c.method = cs.method;
  c.k = 1;
  c.k_max = 6;
  c.criterion = cs.crit;
  c.sample_threshold = cs.t1;
  c.total_threshold = cs.t2;
  c.grow_after = 2;
  IncrementalPca m(c);
  std::vector<std::uint64_t> seen_by_callback;
  m.on_growth([&](const mimic::GrowthEvent& e) { seen_by_callback.push_back(e.update); });
  const bool online = cs.method == Method::incremental_online;
  LiteralOnline ref(1, 6, cs.crit, cs.t1, cs.t2, online, 2);
  std::vector<std::uint64_t> grew_model, grew_ref;
  for (int i = 0; i < 60; ++i) {
    auto s = g.next();
    const auto r = m.update(s);
    if (r.grew) grew_model.push_back(std::uint64_t(i));
    if (ref.add(s.X)) grew_ref.push_back(std::uint64_t(i));
    ASSERT_EQ(m.k(), ref.k) << "update " << i;
    const double e = ref.error();
    EXPECT_NEAR(m.method_reconstruction_error(), e, 1e-9 * std::max(e, 1e-3)) << "update " << i;
  }
  EXPECT_EQ(grew_model, grew_ref);
  EXPECT_EQ(seen_by_callback, grew_model);
  ASSERT_EQ(m.growth_history().size(), grew_model.size());
  for (std::size_t i = 0; i < grew_model.size(); ++i)
    EXPECT_EQ(m.growth_history()[i].k_after, m.growth_history()[i].k_before + 1);
  *growths = int(grew_model.size());
}

}  // namespace

TEST(IpcaGrowth, OnlineCriterion1RelativeGrowsExactlyWhenItHolds) {
  int n = 0;
  run_case({Method::incremental_online, Criterion::sample, {0.02, true}, {0, true}}, 21, &n);
  EXPECT_GE(n, 2);  // the data has more structure than k = 1 explains
  EXPECT_LE(n, 5);
}

TEST(IpcaGrowth, OnlineCriterion1Absolute) {
  int n = 0;
  run_case({Method::incremental_online, Criterion::sample, {3.0, false}, {0, true}}, 22, &n);
  EXPECT_GE(n, 1);
}

TEST(IpcaGrowth, OnlineCriterion2RelativeAndAbsolute) {
  int n = 0;
  run_case({Method::incremental_online, Criterion::total, {0, true}, {0.05, true}}, 23, &n);
  EXPECT_GE(n, 1);
  run_case({Method::incremental_online, Criterion::total, {0, true}, {200.0, false}}, 24, &n);
  EXPECT_GE(n, 1);
}

TEST(IpcaGrowth, OnlineEitherCriterion) {
  int n = 0;
  run_case({Method::incremental_online, Criterion::either, {0.05, true}, {0.05, true}}, 25, &n);
  EXPECT_GE(n, 1);
}

TEST(IpcaGrowth, OfflineCriteria) {
  int n = 0;
  run_case({Method::incremental_offline, Criterion::sample, {0.02, true}, {0, true}}, 26, &n);
  EXPECT_GE(n, 1);
  run_case({Method::incremental_offline, Criterion::total, {0, true}, {0.05, true}}, 27, &n);
  EXPECT_GE(n, 1);
}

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
