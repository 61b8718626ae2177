// Classification in the eigenspace, unknown detection, self-training, bounded memory.
#include <gtest/gtest.h>

#include "core/error.hpp"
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

TEST(IpcaClassify, NearestBehaviourInBothSpacesAndAllMethods) {
  for (auto space : {SampleSpace::kSpatial, SampleSpace::kSpatiotemporal}) {
    for (auto method :
         {Method::new_training, Method::nonincremental_online, Method::incremental_online,
          Method::nonincremental_offline, Method::incremental_offline}) {
      for (auto by : {mimic::ClassifyBy::class_mean, mimic::ClassifyBy::nearest_neighbour,
                      mimic::ClassifyBy::warped_neighbour}) {
        Behaviours b(40);
        Config c;
        c.space = space;
        c.method = method;
        c.k = 4;
        c.classify_by = by;
        c.store_per_class = 6;
        c.solver = mimic::Solver::exact;
        IncrementalPca m(c);
        for (int i = 0; i < 30; ++i) m.update(b.next(i % 3));
        if (method == Method::new_training) m.freeze();
        int right = 0;
        for (int i = 0; i < 30; ++i) {
          const auto r = m.classify(b.next(i % 3, false));
          right += r.label == b.labels[std::size_t(i % 3)];
          EXPECT_GT(r.margin, 0.0);
          EXPECT_FALSE(r.unknown);
          EXPECT_FALSE(r.runner_up.empty());
          EXPECT_NE(r.runner_up, r.label);
          EXPECT_GE(r.recon_error, 0.0);
        }
        EXPECT_EQ(right, 30) << to_string(space) << " " << to_string(method) << " "
                             << to_string(by);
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
