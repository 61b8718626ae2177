// The paper's methods against an independent literal reference (ipca_paper_reference.hpp): the
// paper's on-line update (from reconstructions), the exact one, the off-line start, both forms of
// criterion 2, the "more than k samples" rule, and forgetting for every method.
#include <gtest/gtest.h>

#include "base/error.hpp"
#include "ipca_paper_reference.hpp"
#include "ipca_test_util.hpp"

using namespace ipca_test;
using mimic::Config;
using mimic::Criterion;
using mimic::IncrementalPca;
using mimic::Method;
using mimic::OnlineUpdate;
using mimic::SampleSpace;
using mimic::TotalForm;

namespace {

Config base(Method m, OnlineUpdate u, int k) {
  Config c;
  c.method = m;
  c.online_update = u;
  c.k = k;
  c.solver = mimic::Solver::exact;
  c.lazy = false;
  return c;
}

// Runs model and reference side by side over `n` samples of `g` (after an optional off-line start
// of `initial` samples) and compares k, the growth decisions and the Figure 4 error at each step.
// Returns the number of growth steps.
int run_against_reference(const Config& c, Generator& g, int n, int initial = 0,
                          double tol = 1e-9) {
  IncrementalPca model(c);
  paper_ref::Reference ref(c);
  if (initial > 0) {
    std::vector<mimic::Sequence> init;
    std::vector<MatrixXd> xs;
    for (int i = 0; i < initial; ++i) {
      init.push_back(g.next("a"));
      xs.push_back(init.back().X);
    }
    model.start_offline(init);
    ref.start(xs);
    const double e = ref.error();
    EXPECT_NEAR(model.method_reconstruction_error(), e, tol * std::max(e, 1.0)) << "start";
  }
  int grown = 0;
  std::vector<std::uint64_t> by_callback, by_result;
  model.on_growth([&](const mimic::GrowthEvent& e) { by_callback.push_back(e.update); });
  for (int i = 0; i < n; ++i) {
    const auto s = g.next("a");
    const auto r = model.update(s);
    const bool grew = r.grew;
    if (grew) {
      EXPECT_TRUE(r.growth);
      if (r.growth) by_result.push_back(r.growth->update);
    }
    const bool ref_grew = ref.add(s.X);
    EXPECT_EQ(grew, ref_grew) << "update " << i;
    const bool judged = c.criterion != Criterion::none;
    if (judged && (c.criterion == Criterion::sample || c.criterion == Criterion::either)) {
      EXPECT_NEAR(r.sample_error, ref.last_e1, 1e-9 * std::max(ref.last_e1, 1e-6)) << i;
    }
    if (judged && (c.criterion == Criterion::total || c.criterion == Criterion::either)) {
      EXPECT_NEAR(r.total_error, ref.last_e2, 1e-9 * std::max(ref.last_e2, 1e-6)) << i;
    }
    EXPECT_EQ(model.k(), ref.k) << "update " << i;
    if (model.k() != ref.k) return grown;
    grown += grew;
    const double e = ref.error();
    EXPECT_NEAR(model.method_reconstruction_error(), e, tol * std::max(e, 1.0)) << "update " << i;
  }
  // The eigenspace spans the reference's.
  EXPECT_LT(subspace_distance(model.basis(), ref.E), 1e-7);
  EXPECT_EQ(by_callback, by_result);
  EXPECT_EQ(model.growth_history().size(), std::size_t(grown));
  for (const auto& e : model.growth_history()) EXPECT_EQ(e.k_after, e.k_before + 1);
  return grown;
}

}  // namespace

// ---- the paper's on-line update ---------------------------------------------------------------

TEST(IpcaPaperUpdate, NonIncrementalMatchesTheLiteralReconstructionUpdate) {
  for (int k : {1, 2, 4}) {
    Generator g(8, 4, 6, 100 + unsigned(k));
    run_against_reference(base(Method::nonincremental_online, OnlineUpdate::reconstructed, k), g,
                          40);
  }
}

TEST(IpcaPaperUpdate, ItsEigenspaceIsThatOfTheReconstructionsNotOfTheSamples) {
  Generator g(8, 4, 6, 110);
  const Config c = base(Method::nonincremental_online, OnlineUpdate::reconstructed, 2);
  IncrementalPca paper(c);
  IncrementalPca exact(base(Method::nonincremental_online, OnlineUpdate::exact, 2));
  paper_ref::Reference ref(c);
  std::vector<mimic::Sequence> all;
  for (int i = 0; i < 50; ++i) {
    all.push_back(g.next());
    paper.update(all.back());
    exact.update(all.back());
    ref.add(all.back().X);
  }
  // The model holds k eigenpairs: its scatter is that of the reconstructions (rank k).
  const MatrixXd S = ref.eigen_scatter();
  EXPECT_LE((paper.scatter() - S).norm(), 1e-9 * S.norm());
  EXPECT_EQ(paper.eigenvalues().size(), 2);
  // ... which is not the scatter of the samples: the eigenspace differs from batch PCA, and its
  // error is above the exact update's (the reconstructions lost what lay outside the old
  // eigenspaces).
  Batch b(all, SampleSpace::kSpatial);
  EXPECT_GT(subspace_distance(paper.basis(), b.vectors.leftCols(2)), 1e-3);
  EXPECT_LT(subspace_distance(exact.basis(), b.vectors.leftCols(2)), 1e-9);
  EXPECT_GT(paper.method_reconstruction_error(), b.tail(2) * 1.001);
}

TEST(IpcaPaperUpdate, SpatioTemporalForm) {
  Generator g(6, 3, 5, 120);
  Config c = base(Method::nonincremental_online, OnlineUpdate::reconstructed, 3);
  c.space = SampleSpace::kSpatiotemporal;
  IncrementalPca model(c);
  paper_ref::Reference ref(c);
  for (int i = 0; i < 30; ++i) {
    const auto s = g.next();
    model.update(s);
    ref.add(as_sample(s, SampleSpace::kSpatiotemporal));
  }
  EXPECT_NEAR(model.method_reconstruction_error(), ref.error(), 1e-9 * ref.error());
}

TEST(IpcaPaperUpdate, IncrementalGrowsWhereTheLiteralCriteriaSay) {
  struct Case {
    Criterion crit;
    mimic::Threshold t1, t2;
    TotalForm form;
  };
  const Case cases[] = {
      {Criterion::sample, {0.02, true}, {0, true}, TotalForm::squared},
      {Criterion::sample, {3.0, false}, {0, true}, TotalForm::squared},
      {Criterion::total, {0, true}, {0.05, true}, TotalForm::squared},
      {Criterion::total, {0, true}, {150.0, false}, TotalForm::squared},
      {Criterion::total, {0, true}, {2.0, false}, TotalForm::printed},
      {Criterion::either, {0.05, true}, {0.05, true}, TotalForm::squared},
  };
  unsigned seed = 130;
  for (const auto& cs : cases) {
    Config c = base(Method::incremental_online, OnlineUpdate::reconstructed, 1);
    c.k_max = 6;
    c.criterion = cs.crit;
    c.sample_threshold = cs.t1;
    c.total_threshold = cs.t2;
    c.total_form = cs.form;
    Generator g(8, 4, 10, seed++, 50.0, 0.01);
    const int grown = run_against_reference(c, g, 60);
    EXPECT_GE(grown, 1) << int(cs.crit) << " " << int(cs.form);
  }
}

TEST(IpcaPaperUpdate, PrintedCriterion2HasNoRelativeFormOnLine) {
  Config c = base(Method::incremental_online, OnlineUpdate::reconstructed, 1);
  c.criterion = Criterion::total;
  c.total_form = TotalForm::printed;
  c.total_threshold = {0.05, true};
  EXPECT_THROW(IncrementalPca{c}, mimic::Error);
  c.total_threshold = {0.05, false};
  EXPECT_NO_THROW(IncrementalPca{c});
}

// ---- the exact update (the default), rewritten against the same reference --------------------

TEST(IpcaExactUpdate, GrowthAndErrorMatchTheLiteralReferenceForEveryCriterion) {
  struct Case {
    Method method;
    Criterion crit;
    mimic::Threshold t1, t2;
    TotalForm form;
  };
  const Case cases[] = {
      {Method::incremental_online, Criterion::sample, {0.02, true}, {0, true}, TotalForm::squared},
      {Method::incremental_online, Criterion::total, {0, true}, {0.05, true}, TotalForm::squared},
      {Method::incremental_online, Criterion::total, {0, true}, {200.0, false}, TotalForm::squared},
      {Method::incremental_online, Criterion::total, {0, true}, {2.0, false}, TotalForm::printed},
      {Method::incremental_offline, Criterion::sample, {0.02, true}, {0, true}, TotalForm::squared},
      {Method::incremental_offline, Criterion::total, {0, true}, {0.05, true}, TotalForm::squared},
      {Method::incremental_offline, Criterion::total, {0, true}, {0.05, true}, TotalForm::printed},
      {Method::incremental_offline, Criterion::total, {0, true}, {60.0, false}, TotalForm::printed},
  };
  unsigned seed = 140;
  for (const auto& cs : cases) {
    Config c = base(cs.method, OnlineUpdate::exact, 1);
    c.k_max = 6;
    c.criterion = cs.crit;
    c.sample_threshold = cs.t1;
    c.total_threshold = cs.t2;
    c.total_form = cs.form;
    Generator g(8, 4, 10, seed++, 50.0, 0.01);
    const int grown = run_against_reference(c, g, 60);
    EXPECT_GE(grown, 1) << to_string(cs.method) << " " << int(cs.crit) << " " << int(cs.form);
  }
}

// "More than k samples": with k = 3 the criteria are first judged on the 5th sample (4 learned
// before it), so an absolute threshold of 0 cannot grow k before it.
TEST(IpcaExactUpdate, CriteriaAreJudgedOnlyOnceMoreThanKSamplesWereLearned) {
  for (auto u : {OnlineUpdate::exact, OnlineUpdate::reconstructed}) {
    Generator g(8, 4, 8, 150);
    Config c = base(Method::incremental_online, u, 3);
    c.criterion = Criterion::sample;
    c.sample_threshold = {0.0, false};
    IncrementalPca m(c);
    for (int i = 0; i < 4; ++i) EXPECT_FALSE(m.update(g.next()).grew) << "sample " << i + 1;
    const auto r = m.update(g.next());
    EXPECT_TRUE(r.grew);
    ASSERT_TRUE(r.growth);
    EXPECT_EQ(r.growth->update, 4u);
  }
}

// ---- the off-line start ------------------------------------------------------------------------

TEST(IpcaOfflineStart, IsTheBatchPcaOfTheInitialSet) {
  for (auto method :
       {Method::new_training, Method::nonincremental_online, Method::incremental_online,
        Method::nonincremental_offline, Method::incremental_offline}) {
    for (auto u : {OnlineUpdate::exact, OnlineUpdate::reconstructed}) {
      Generator g(8, 4, 6, 160);
      std::vector<mimic::Sequence> init;
      for (int i = 0; i < 12; ++i) init.push_back(g.next(i % 2 ? "M1" : "M2"));
      Config c = base(method, u, 3);
      c.store_per_class = 4;
      IncrementalPca m(c);
      m.start_offline(init);
      Batch b(init, SampleSpace::kSpatial);
      EXPECT_EQ(m.updates(), 12u);
      EXPECT_EQ(m.k(), 3);
      EXPECT_LT(subspace_distance(m.basis(), b.vectors.leftCols(3)), 1e-9) << to_string(method);
      EXPECT_LE((m.mean() - b.mean).norm(), 1e-12 * b.mean.norm());
      // Every initial sample is its exact projection: the error is the batch optimum.
      EXPECT_NEAR(m.method_reconstruction_error(), b.tail(3), 1e-9 * b.tail(0))
          << to_string(method) << " " << to_string(u);
      EXPECT_NEAR(m.scatter_trace(), b.scatter.trace(), 1e-10 * b.scatter.trace());
      const auto classes = m.classes();
      ASSERT_EQ(classes.size(), 2u);
      for (const auto& cl : classes) {
        std::vector<mimic::Sequence> mine;
        for (const auto& s : init)
          if (s.label == cl.label) mine.push_back(s);
        Batch bc(mine, SampleSpace::kSpatial);
        EXPECT_EQ(cl.n, 6.0);
        EXPECT_LE((cl.mean - bc.mean).norm(), 1e-12 * bc.mean.norm());
        EXPECT_NEAR(cl.trace, bc.scatter.trace(), 1e-10 * bc.scatter.trace());
        if (method != Method::nonincremental_offline && method != Method::incremental_offline) {
          EXPECT_EQ(cl.stored, 4u);
          for (const auto& a : m.stored_coefficients(cl.label)) {
            bool found = false;
            for (const auto& s : mine)
              found = found || (a - m.basis().transpose() * (s.X - b.mean)).norm() < 1e-9;
            EXPECT_TRUE(found) << "a stored coefficient is the projection of a class sample";
          }
        }
      }
      EXPECT_EQ(m.frozen(), method == Method::new_training);
    }
  }
}

TEST(IpcaOfflineStart, ThenOnLineAsTheReferenceStartedTheSameWay) {
  unsigned seed = 170;
  for (auto method :
       {Method::nonincremental_online, Method::incremental_online, Method::incremental_offline}) {
    for (auto u : {OnlineUpdate::exact, OnlineUpdate::reconstructed}) {
      Config c = base(method, u, 2);
      if (method != Method::nonincremental_online) {
        c.criterion = Criterion::sample;
        c.sample_threshold = {0.02, true};
        c.k_max = 6;
      }
      Generator g(8, 4, 10, seed++, 50.0, 0.01);
      run_against_reference(c, g, 40, 15);
    }
  }
}

TEST(IpcaOfflineStart, RefusesANonEmptyModelAndNamesABadSequence) {
  Generator g(8, 4, 3, 180);
  IncrementalPca m(base(Method::nonincremental_online, OnlineUpdate::exact, 2));
  EXPECT_THROW(m.start_offline({}), mimic::Error);
  std::vector<mimic::Sequence> init = {g.next(), g.next(), g.next()};
  init[2].X = MatrixXd::Zero(8, 5);
  try {
    m.start_offline(init);
    FAIL() << "a sequence of the wrong shape was accepted";
  } catch (const mimic::Error& e) {
    EXPECT_NE(std::string(e.what()).find("sequence 3"), std::string::npos) << e.what();
  }
  EXPECT_EQ(m.updates(), 0u);  // nothing learned: it can still start
  init.pop_back();
  m.start_offline(init);
  EXPECT_THROW(m.start_offline(init), mimic::Error);
}

// ---- forgetting, every method ------------------------------------------------------------------

TEST(IpcaForgetting, EveryMethodMatchesTheWeightedReference) {
  unsigned seed = 190;
  for (auto method : {Method::nonincremental_online, Method::incremental_online,
                      Method::nonincremental_offline, Method::incremental_offline}) {
    for (auto u : {OnlineUpdate::exact, OnlineUpdate::reconstructed}) {
      if ((method == Method::nonincremental_offline || method == Method::incremental_offline) &&
          u == OnlineUpdate::reconstructed)
        continue;  // the off-line methods keep their raw samples: one update only
      Config c = base(method, u, 2);
      c.forgetting = 0.9;
      if (method == Method::incremental_online || method == Method::incremental_offline) {
        c.criterion = Criterion::either;
        c.sample_threshold = {0.03, true};
        c.total_threshold = {0.05, true};
        c.k_max = 6;
      }
      Generator g(8, 4, 10, seed++, 50.0, 0.01);
      run_against_reference(c, g, 50, 0, 1e-8);
    }
  }
}

TEST(IpcaForgetting, NewTrainingWeighsItsFrozenEigenspaceErrorsByAge) {
  Generator g(8, 4, 6, 200);
  Config c = base(Method::new_training, OnlineUpdate::exact, 2);
  c.forgetting = 0.8;
  IncrementalPca m(c);
  std::vector<mimic::Sequence> init;
  for (int i = 0; i < 10; ++i) init.push_back(g.next());
  m.start_offline(init);
  const MatrixXd E0 = m.basis(), m0 = m.representation_mean();
  std::vector<mimic::Sequence> all = init;
  for (int i = 0; i < 20; ++i) {
    all.push_back(g.next());
    m.update(all.back());
  }
  // The initial samples count as one batch (weight 0.8^20 each now), then 0.8^(19..0).
  double e = 0;
  for (std::size_t i = 0; i < all.size(); ++i) {
    const double age = i < init.size() ? 20.0 : double(all.size() - 1 - i);
    const MatrixXd d = all[i].X - m0;
    e += std::pow(0.8, age) * (d - E0 * (E0.transpose() * d)).squaredNorm();
  }
  EXPECT_NEAR(m.method_reconstruction_error(), e, 1e-9 * e);
}

TEST(IpcaForgetting, MergeKeepsEachSampleItsOwnAge) {
  for (auto method : {Method::nonincremental_online, Method::nonincremental_offline}) {
    Generator ga(8, 4, 6, 210), gb(8, 4, 6, 211);
    Config c = base(method, OnlineUpdate::exact, 3);
    c.forgetting = 0.9;
    IncrementalPca a(c), b(c);
    std::vector<mimic::Sequence> sa, sb;
    std::vector<double> wa, wb;
    for (int i = 0; i < 15; ++i) sa.push_back(ga.next("M1")), a.update(sa.back());
    for (int i = 0; i < 10; ++i) sb.push_back(gb.next("M2")), b.update(sb.back());
    IncrementalPca m = IncrementalPca::merge(a, b);
    std::vector<mimic::Sequence> all;
    std::vector<double> w;
    for (int i = 0; i < 15; ++i)
      all.push_back(sa[std::size_t(i)]), w.push_back(std::pow(0.9, 14 - i));
    for (int i = 0; i < 10; ++i)
      all.push_back(sb[std::size_t(i)]), w.push_back(std::pow(0.9, 9 - i));
    Batch ref(all, SampleSpace::kSpatial, w);
    EXPECT_NEAR(m.samples(), ref.w, 1e-12 * ref.w);
    EXPECT_LE((m.scatter() - ref.scatter).norm(), 1e-9 * ref.scatter.norm()) << to_string(method);
    EXPECT_LT(subspace_distance(m.basis(), ref.vectors.leftCols(3)), 1e-8);
    // Learning on: every old weight decays once more.
    Generator gc(8, 4, 6, 212);
    for (int i = 0; i < 5; ++i) {
      all.push_back(gc.next());
      m.update(all.back());
      for (auto& x : w) x *= 0.9;
      w.push_back(1.0);
    }
    Batch after(all, SampleSpace::kSpatial, w);
    EXPECT_LE((m.scatter() - after.scatter).norm(), 1e-9 * after.scatter.norm());
    if (method == Method::nonincremental_offline) {
      EXPECT_NEAR(m.method_reconstruction_error(), after.tail(3), 1e-9 * after.tail(0));
    } else {
      EXPECT_GE(m.method_reconstruction_error(), after.tail(3) * (1 - 1e-12));
    }
    for (const auto& cl : m.classes()) {
      double n = 0;
      for (std::size_t i = 0; i < all.size(); ++i)
        if (all[i].label == cl.label) n += w[i];
      EXPECT_NEAR(cl.n, n, 1e-12 * n) << cl.label;
    }
  }
}

// Forgetting through a merge, for every method and both on-line updates: each sample keeps its own
// age (its weight f^age in its own model), and after the merge every weight decays once more per
// new sample. Checked against sums computed here from the raw samples and their weights: n, the
// mean, the scatter's trace and, per class, n, mean and within-class trace; the scatter itself
// where the model keeps the exact one (the paper's update keeps only its eigenspace).
TEST(IpcaForgetting, MergeOfEveryMethodAndUpdateKeepsEachSampleItsOwnAge) {
  const double f = 0.85;
  for (auto method : {Method::nonincremental_online, Method::incremental_online,
                      Method::nonincremental_offline, Method::incremental_offline}) {
    for (auto u : {OnlineUpdate::exact, OnlineUpdate::reconstructed}) {
      const bool offline =
          method == Method::nonincremental_offline || method == Method::incremental_offline;
      if (offline && u == OnlineUpdate::reconstructed) continue;  // raw samples: one update only
      SCOPED_TRACE(to_string(method) + " " + to_string(u));
      Config c = base(method, u, 2);
      c.forgetting = f;
      Generator ga(8, 4, 6, 230), gb(8, 4, 6, 231), gc(8, 4, 6, 232);
      IncrementalPca a(c), b(c);
      std::vector<mimic::Sequence> all;
      std::vector<double> w;
      for (int i = 0; i < 12; ++i)
        all.push_back(ga.next(i % 2 ? "M1" : "M2")), a.update(all.back());
      for (int i = 0; i < 12; ++i) w.push_back(std::pow(f, 11 - i));
      for (int i = 0; i < 7; ++i) all.push_back(gb.next("M3")), b.update(all.back());
      for (int i = 0; i < 7; ++i) w.push_back(std::pow(f, 6 - i));
      IncrementalPca m = IncrementalPca::merge(a, b);
      for (int step = 0; step < 2; ++step) {
        Batch ref(all, SampleSpace::kSpatial, w);
        EXPECT_NEAR(m.samples(), ref.w, 1e-12 * ref.w) << "step " << step;
        EXPECT_LE((m.mean() - ref.mean).norm(), 1e-10 * ref.mean.norm()) << "step " << step;
        EXPECT_NEAR(m.scatter_trace(), ref.scatter.trace(), 1e-9 * ref.scatter.trace());
        if (u == OnlineUpdate::exact) {
          EXPECT_LE((m.scatter() - ref.scatter).norm(), 1e-9 * ref.scatter.norm());
        }
        const auto classes = m.classes();
        ASSERT_EQ(classes.size(), 3u);
        for (const auto& cl : classes) {
          std::vector<mimic::Sequence> in;
          std::vector<double> wi;
          for (std::size_t i = 0; i < all.size(); ++i)
            if (all[i].label == cl.label) in.push_back(all[i]), wi.push_back(w[i]);
          Batch rc(in, SampleSpace::kSpatial, wi);
          EXPECT_NEAR(cl.n, rc.w, 1e-12 * rc.w) << cl.label;
          EXPECT_LE((cl.mean - rc.mean).norm(), 1e-10 * rc.mean.norm()) << cl.label;
          EXPECT_NEAR(cl.trace, rc.scatter.trace(), 1e-9 * rc.scatter.trace()) << cl.label;
        }
        // Learning on: every old weight decays once more per sample.
        for (int i = 0; i < 5; ++i) {
          all.push_back(gc.next("M1"));
          m.update(all.back());
          for (auto& x : w) x *= f;
          w.push_back(1.0);
        }
      }
    }
  }
}

// The model file holds the paper's update and the printed criterion 2 ("PCA " record v2): a saved
// model loads with them and learns on exactly as the saved one does (every mode:
// tests/core/test_model_file_records.cpp).
TEST(IpcaPaperUpdate, SaveKeepsThePapersUpdateAndCriterionForm) {
  Generator g(8, 4, 3, 220);
  Config c = base(Method::incremental_online, OnlineUpdate::reconstructed, 2);
  c.criterion = Criterion::total;
  c.total_form = TotalForm::printed;
  c.total_threshold = {40.0, false};
  IncrementalPca m(c);
  for (int i = 0; i < 5; ++i) m.update(g.next());
  IncrementalPca l = IncrementalPca::deserialise(m.serialise(), "paper.mimic");
  EXPECT_EQ(l.config().online_update, OnlineUpdate::reconstructed);
  EXPECT_EQ(l.config().total_form, TotalForm::printed);
  for (int i = 0; i < 5; ++i) {
    auto s = g.next();
    EXPECT_EQ(m.update(s).total_error, l.update(s).total_error);
  }
  EXPECT_EQ(l.serialise(), m.serialise());
}
