// Classification in the eigenspace, unknown detection, self-training, bounded memory.
#include <gtest/gtest.h>

#include "base/error.hpp"
#include "ipca_paper_reference.hpp"
#include "ipca_test_util.hpp"

using namespace ipca_test;
using mimic::Config;
using mimic::IncrementalPca;
using mimic::Method;
using mimic::SampleSpace;

namespace {

// Three behaviours: the same body with different motions (class offsets along distinct
// directions), plus within-class variation.
struct Behaviours {
  explicit Behaviours(unsigned seed) : g(10, 8, 4, seed, 100.0, 0.05) {
    std::mt19937_64 rng(seed + 100);
    std::normal_distribution<double> n01;
    for (int c = 0; c < 3; ++c) {
      MatrixXd d(10, 8);
      for (int i = 0; i < 10; ++i)
        for (int j = 0; j < 8; ++j) d(i, j) = n01(rng);
      offsets.push_back(12.0 * d / d.norm() * std::sqrt(80.0));
    }
  }
  mimic::Sequence next(int c, bool labelled = true) {
    auto s = g.next(labelled ? labels[std::size_t(c)] : std::string(), &offsets[std::size_t(c)]);
    return s;
  }
  Generator g;
  std::vector<MatrixXd> offsets;
  std::vector<std::string> labels{"M1", "M2", "M3"};
};

}  // namespace

// Near-separable behaviours: the class offsets are about as large as the spread within a class, so
// some test sequences lie nearer another class (76 of 90 right by class mean, 87 by nearest
// neighbour) and every decision depends on the eigenspace, the mean and the class means being
// right.
// Each decision must equal an independent reference's (ipca_paper_reference.hpp: every sample
// kept, the paper's equations; nearest class mean or nearest stored sample in its eigenspace).
TEST(IpcaClassify, NearestBehaviourAgreesWithTheReferenceOnNearSeparableData) {
  using paper_ref::Reference;
  for (auto space : {SampleSpace::kSpatial, SampleSpace::kSpatiotemporal}) {
    for (auto method :
         {Method::new_training, Method::nonincremental_online, Method::incremental_online,
          Method::nonincremental_offline, Method::incremental_offline}) {
      for (auto u : {mimic::OnlineUpdate::exact, mimic::OnlineUpdate::reconstructed}) {
        for (auto by : {mimic::ClassifyBy::class_mean, mimic::ClassifyBy::nearest_neighbour}) {
          if (u == mimic::OnlineUpdate::reconstructed &&
              (method == Method::nonincremental_offline || method == Method::incremental_offline))
            continue;  // the off-line methods have one update only
          Generator g(6, 4, 3, 40, 100.0, 0.5);
          std::mt19937_64 rng(41);
          std::normal_distribution<double> n01;
          std::vector<MatrixXd> offsets;
          for (int cl = 0; cl < 3; ++cl) {
            MatrixXd d(6, 4);
            for (Eigen::Index i = 0; i < d.size(); ++i) d(i) = n01(rng);
            offsets.push_back(7.0 * d / d.norm());  // pattern amplitudes are 8, 4, 2.7
          }
          const std::vector<std::string> labels{"M1", "M2", "M3"};
          Config c;
          c.space = space;
          c.method = method;
          c.online_update = u;
          c.k = 6;
          c.classify_by = by;
          c.store_per_class = 100;  // all of them: the reference keeps every sample
          c.solver = mimic::Solver::exact;
          c.lazy = false;
          if (method == Method::incremental_online || method == Method::incremental_offline) {
            c.criterion = mimic::Criterion::sample;
            c.sample_threshold = {0.02, true};
            c.k = 3;
            c.k_max = 8;
          }
          IncrementalPca m(c);
          Reference ref(c);
          std::vector<int> cls;
          for (int i = 0; i < 60; ++i) {
            auto s = g.next(labels[std::size_t(i % 3)], &offsets[std::size_t(i % 3)]);
            m.update(s);
            if (method == Method::new_training && i == 29) m.freeze();
            if (method != Method::new_training || i < 30) ref.add(as_sample(s, space));
            cls.push_back(i % 3);
          }
          // The reference's class means and stored samples in its eigenspace.
          const MatrixXd& E = ref.E;
          const MatrixXd& mu = ref.m;
          std::vector<MatrixXd> mean(3, MatrixXd::Zero(mu.rows(), mu.cols()));
          std::vector<double> n(3, 0.0);
          std::vector<std::vector<MatrixXd>> stored(3);
          // New training: class means of all 60, the eigenspace of the first 30.
          Generator g2(6, 4, 3, 40, 100.0, 0.5);
          for (int i = 0; i < 60; ++i) {
            const auto s = g2.next(labels[std::size_t(i % 3)], &offsets[std::size_t(i % 3)]);
            const MatrixXd x = as_sample(s, space);
            mean[std::size_t(i % 3)] += x;
            n[std::size_t(i % 3)] += 1;
            // Stored: the reference's representation of the sample (new training: after the
            // freeze, the sample itself in the frozen eigenspace).
            const bool off =
                method == Method::nonincremental_offline || method == Method::incremental_offline;
            const MatrixXd& rep = std::size_t(i) >= ref.X.size() ? x
                                  : off                          ? ref.X[std::size_t(i)]
                                                                 : ref.R[std::size_t(i)];
            stored[std::size_t(i % 3)].push_back(E.transpose() * (rep - mu));
          }
          const bool nn = by == mimic::ClassifyBy::nearest_neighbour;
          const std::string what =
              to_string(space) + " " + to_string(method) + " " + to_string(u) + " " + to_string(by);
          int right = 0, agree = 0;
          const int tests = 90;
          for (int i = 0; i < tests; ++i) {
            const auto s = g.next({}, &offsets[std::size_t(i % 3)]);
            const auto r = m.classify(s);
            const MatrixXd a = E.transpose() * (as_sample(s, space) - mu);
            double best = 1e300;
            std::size_t want = 0;
            for (std::size_t cl = 0; cl < 3; ++cl) {
              double dist = (a - E.transpose() * (mean[cl] / n[cl] - mu)).norm();
              if (nn) {
                dist = 1e300;
                for (const auto& st : stored[cl]) dist = std::min(dist, (a - st).norm());
              }
              if (dist < best) best = dist, want = cl;
            }
            agree += r.label == labels[want];
            right += r.label == labels[std::size_t(i % 3)];
            EXPECT_NEAR(r.distance, best, 1e-7 * best) << what;
          }
          EXPECT_EQ(agree, tests) << what;
          // Near-separable: well above chance (1/3), below perfect.
          EXPECT_GT(right, tests * 4 / 9) << what;
          EXPECT_LT(right, tests) << what;
        }
      }
    }
  }
}

TEST(IpcaClassify, UnknownWhenUnlikeAnythingLearned) {
  Behaviours b(41);
  Config c;
  c.k = 8;  // the 4 patterns and 3 class offsets: what is left is noise
  c.unknown = {10.0, true};
  IncrementalPca m(c);
  for (int i = 0; i < 60; ++i) m.update(b.next(i % 3));
  const auto known = m.classify(b.next(1, false));
  EXPECT_FALSE(known.unknown);
  EXPECT_EQ(known.label, "M2");
  // A sequence far out of the learned subspace (a body doing something else entirely).
  std::mt19937_64 rng(7);
  std::normal_distribution<double> n01;
  mimic::Sequence odd = b.next(1, false);
  for (int i = 0; i < odd.X.size(); ++i) odd.X.data()[i] += 20.0 * n01(rng);
  const auto r = m.classify(odd);
  EXPECT_TRUE(r.unknown);
  EXPECT_GT(r.recon_error_relative, 10.0);
  EXPECT_LT(known.recon_error_relative, 10.0);
  // Absolute form.
  Config ca = c;
  ca.unknown = {std::sqrt(known.recon_error * r.recon_error), false};
  IncrementalPca ma(ca);
  Behaviours b2(41);
  for (int i = 0; i < 60; ++i) ma.update(b2.next(i % 3));
  EXPECT_TRUE(ma.classify(odd).unknown);
  EXPECT_FALSE(ma.classify(b2.next(0, false)).unknown);
  // An empty model knows nothing.
  IncrementalPca empty(c);
  const auto e = empty.classify(odd);
  EXPECT_TRUE(e.unknown);
  EXPECT_TRUE(e.label.empty());
}

TEST(IpcaClassify, SelfTrainingLearnsOnlyWhatPassesTheGate) {
  Behaviours b(42);
  Config c;
  c.k = 4;
  IncrementalPca m(c);
  for (int i = 0; i < 15; ++i) m.update(b.next(i % 3));
  const auto before = m.classes();
  int accepted = 0;
  for (int i = 0; i < 30; ++i) {
    const auto r = m.self_train(b.next(i % 3, false));
    accepted += r.accepted;
    EXPECT_EQ(r.classification.label, b.labels[std::size_t(i % 3)]);
  }
  EXPECT_EQ(accepted, 30);
  EXPECT_EQ(m.updates(), 45u);
  const auto after = m.classes();
  for (std::size_t i = 0; i < 3; ++i) EXPECT_EQ(after[i].n, before[i].n + 10);
  // A gate nothing passes.
  mimic::Gate strict;
  strict.min_margin = 1e9;
  const auto r = m.self_train(b.next(0, false), strict);
  EXPECT_FALSE(r.accepted);
  EXPECT_EQ(m.updates(), 45u);
  mimic::Gate rel;
  rel.min_relative_margin = 0.999999;
  EXPECT_FALSE(m.self_train(b.next(0, false), rel).accepted);
  mimic::Gate near;
  near.max_distance = 1e-9;
  EXPECT_FALSE(m.self_train(b.next(0, false), near).accepted);
}

TEST(IpcaClassify, MemoryDoesNotGrowWithTheStream) {
  Behaviours b(43);
  for (double f : {1.0, 0.99}) {
    Config c;
    c.k = 3;
    c.store_per_class = 5;
    c.forgetting = f;
    c.classify_by = mimic::ClassifyBy::nearest_neighbour;
    IncrementalPca m(c);
    std::size_t size_at_200 = 0;
    for (int i = 0; i < 2000; ++i) {
      m.update(b.next(i % 3));
      if (i == 199) size_at_200 = m.serialise().size();
    }
    EXPECT_EQ(m.serialise().size(), size_at_200);
    for (const auto& cs : m.classes()) EXPECT_EQ(cs.stored, 5u);
    EXPECT_EQ(m.raw_samples(), 0u);
    // The store holds coefficients in the current eigenspace, re-expressed by eq. (7).
    for (const auto& a : m.stored_coefficients("M1")) EXPECT_EQ(a.rows(), 3);
    EXPECT_EQ(m.classify(b.next(2, false)).label, "M3");
  }
}

TEST(IpcaClassify, StoredCoefficientsFollowEquation7) {
  // Without forgetting and with a store large enough for every sample, each stored coefficient is
  // the literal eq. (7) chain; its reconstruction m + E a equals a stepwise re-projection.
  Behaviours b(44);
  Config c;
  c.k = 3;
  c.lazy = false;
  c.store_per_class = 100;
  IncrementalPca m(c);
  std::vector<MatrixXd> X, a;
  MatrixXd E, mu;
  for (int i = 0; i < 25; ++i) {
    auto s = b.next(0);
    m.update(s);
    const MatrixXd E2 = m.basis(), mu2 = m.representation_mean();
    for (auto& ai : a) ai = E2.transpose() * (E * ai + mu - mu2);
    a.push_back(E2.transpose() * (s.X - mu2));
    E = E2;
    mu = mu2;
  }
  const auto st = m.stored_coefficients("M1");
  ASSERT_EQ(st.size(), a.size());
  for (std::size_t i = 0; i < a.size(); ++i)
    EXPECT_LE((st[i] - a[i]).norm(), 1e-9 * (1 + a[i].norm()));
}
