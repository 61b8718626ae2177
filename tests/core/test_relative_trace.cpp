// Relative trace (eq. 12) from per-class scalars against matrices formed from the raw samples, and
// the ranking of all subsets against a brute-force computation.
#include <gtest/gtest.h>

#include <Eigen/LU>
#include <algorithm>
#include <map>

#include "base/error.hpp"
#include "core/lda.hpp"
#include "core/relative_trace.hpp"
#include "synth_test_data.hpp"

using namespace mimic;
using synth_test::random_sequences;

namespace {

// J(P) the slow way: form S_B(P) and S_p(P) in the spatial space from the raw samples of P.
SubsetScore brute_force(const std::vector<Sequence>& seqs, const std::vector<std::string>& labels,
                        std::uint64_t mask) {
  std::vector<const Sequence*> in;
  for (const auto& s : seqs) {
    const auto i = std::size_t(std::find(labels.begin(), labels.end(), s.label) - labels.begin());
    if (mask & (std::uint64_t(1) << i)) in.push_back(&s);
  }
  const Eigen::Index rows = seqs[0].X.rows(), q = seqs[0].X.cols();
  Eigen::MatrixXd mP = Eigen::MatrixXd::Zero(rows, q);
  for (const auto* s : in) mP += s->X;
  mP /= double(in.size());
  Eigen::MatrixXd Sp = Eigen::MatrixXd::Zero(rows, rows), SB = Sp;
  for (const auto* s : in) Sp += (s->X - mP) * (s->X - mP).transpose();
  for (std::size_t i = 0; i < labels.size(); ++i) {
    if (!(mask & (std::uint64_t(1) << i))) continue;
    Eigen::MatrixXd mi = Eigen::MatrixXd::Zero(rows, q);
    int n = 0;
    for (const auto* s : in)
      if (s->label == labels[i]) {
        mi += s->X;
        ++n;
      }
    mi /= n;
    SB += n * (mi - mP) * (mi - mP).transpose();
  }
  SubsetScore r;
  r.mask = mask;
  r.between_trace = SB.trace();
  r.total_trace = Sp.trace();
  r.relative_trace = r.between_trace / r.total_trace;
  return r;
}

std::vector<std::uint64_t> all_masks(std::size_t c, std::size_t p) {
  std::vector<std::uint64_t> out;
  for (std::uint64_t m = 0; m < (std::uint64_t(1) << c); ++m)
    if (std::size_t(std::popcount(m)) == p) out.push_back(m);
  return out;
}

}  // namespace

TEST(RelativeTrace, TracesFromScalarsEqualFormedMatrices) {
  const auto seqs = random_sequences(7, 6, 5, 17);
  for (SampleSpace space : {SampleSpace::kSpatial, SampleSpace::kSpatiotemporal}) {
    LdaModel model(LdaOptions{space, false});
    for (const auto& s : seqs) model.add(s);
    const ClassScalars sc = ClassScalars::from_model(model);
    ASSERT_EQ(sc.classes(), 7u);
    for (std::size_t p = 2; p <= 7; ++p) {
      for (std::uint64_t mask : all_masks(7, p)) {
        const SubsetScore want = brute_force(seqs, sc.labels, mask);
        SubsetScore pick;
        pick.mask = mask;
        const SubsetScore got = relative_trace(sc, pick.members());
        EXPECT_EQ(got.mask, mask);
        EXPECT_NEAR(got.between_trace, want.between_trace, 1e-9 * want.between_trace);
        EXPECT_NEAR(got.total_trace, want.total_trace, 1e-9 * want.total_trace);
        EXPECT_NEAR(got.relative_trace, want.relative_trace, 1e-9 * want.relative_trace);
      }
    }
    // All c classes: the model's own decomposition.
    std::vector<std::size_t> every(7);
    for (std::size_t i = 0; i < 7; ++i) every[i] = i;
    const SubsetScore all = relative_trace(sc, every);
    EXPECT_NEAR(all.between_trace, model.between_trace(), 1e-9 * model.between_trace());
    EXPECT_NEAR(all.total_trace, model.within_trace() + model.between_trace(),
                1e-9 * all.total_trace);
  }
}

TEST(RelativeTrace, RankingEqualsBruteForce) {
  const auto seqs = random_sequences(9, 4, 3, 99);
  LdaModel model;
  for (const auto& s : seqs) model.add(s);
  const ClassScalars sc = ClassScalars::from_model(model);
  for (std::size_t p : {2u, 4u, 5u, 9u}) {
    std::vector<SubsetScore> want;
    for (std::uint64_t m : all_masks(9, p)) want.push_back(brute_force(seqs, sc.labels, m));
    std::sort(want.begin(), want.end(), ranks_before);
    // The data have no near-ties, so the order is unambiguous at 1e-9.
    for (std::size_t k = 1; k < want.size(); ++k)
      ASSERT_GT(want[k - 1].relative_trace - want[k].relative_trace, 1e-8 * want[k].relative_trace);
    const auto got = rank_subsets(sc, p);
    ASSERT_EQ(got.size(), want.size());
    ASSERT_EQ(got.size(), binomial(9, p));
    for (std::size_t k = 0; k < got.size(); ++k) {
      ASSERT_EQ(got[k].mask, want[k].mask) << "rank " << k << " for p = " << p;
      EXPECT_NEAR(got[k].relative_trace, want[k].relative_trace, 1e-9 * want[k].relative_trace);
    }
    // The top of a bounded ranking is the prefix of the full one.
    RankOptions top;
    top.top = 5;
    const auto best = rank_subsets(sc, p, top);
    ASSERT_EQ(best.size(), std::min<std::size_t>(5, got.size()));
    for (std::size_t k = 0; k < best.size(); ++k) EXPECT_EQ(best[k].mask, got[k].mask);
    EXPECT_EQ(most_dissimilar(sc, p).mask, got[0].mask);
  }
}

TEST(RelativeTrace, PicksTheMostDissimilarBehaviours) {
  // Three nearly identical behaviours (A, A2, A3) and three well separated ones: the best four
  // can hold at most one of the A's, and the three separated ones must all be in.
  std::mt19937 rng(3);
  std::normal_distribution<double> g(0.0, 1.0);
  const std::map<std::string, double> centres = {{"A", 0.0},  {"A2", 0.5}, {"A3", -0.5},
                                                 {"B", 40.0}, {"C", 80.0}, {"D", -60.0}};
  LdaModel model;
  for (const auto& [label, x] : centres)
    for (int k = 0; k < 4; ++k) {
      Sequence s;
      s.X = Eigen::MatrixXd::Constant(4, 3, 200.0 + x);
      for (Eigen::Index i = 0; i < s.X.size(); ++i) s.X(i) += 2.0 * g(rng);
      model.add(s, label);
    }
  const ClassScalars sc = ClassScalars::from_model(model);
  const SubsetScore best = most_dissimilar(sc, 4);
  const std::string name = subset_name(sc, best.mask);
  int as = 0;
  for (std::size_t i : best.members()) as += sc.labels[i][0] == 'A';
  EXPECT_EQ(as, 1) << name;
  for (const char* want : {"B", "C", "D"}) EXPECT_NE(name.find(want), std::string::npos) << name;
  // And the worst 4-subset keeps all three A's together.
  const auto all = rank_subsets(sc, 4);
  int worst_as = 0;
  for (std::size_t i : all.back().members()) worst_as += sc.labels[i][0] == 'A';
  EXPECT_EQ(worst_as, 3) << subset_name(sc, all.back().mask);
}

TEST(RelativeTrace, TiesAreBrokenLexicographically) {
  // Four identical classes: every pair has the same J; the ranking is then lexicographic.
  ClassScalars sc;
  sc.n = Eigen::VectorXd::Constant(4, 3.0);
  sc.within_trace = Eigen::VectorXd::Constant(4, 2.0);
  sc.gram = Eigen::MatrixXd::Identity(4, 4);
  const auto r = rank_subsets(sc, 2);
  ASSERT_EQ(r.size(), 6u);
  const std::vector<std::uint64_t> lex = {0b0011, 0b0101, 0b1001, 0b0110, 0b1010, 0b1100};
  for (std::size_t k = 0; k < 6; ++k) {
    EXPECT_EQ(r[k].mask, lex[k]) << k;
    EXPECT_EQ(r[k].relative_trace, r[0].relative_trace);
  }
  EXPECT_EQ(subset_name(sc, 0b0101), "0-2");
}

TEST(RelativeTrace, RefusesBadRequests) {
  ClassScalars sc;
  sc.n = Eigen::VectorXd::Constant(3, 2.0);
  sc.within_trace = Eigen::VectorXd::Constant(3, 1.0);
  sc.gram = Eigen::MatrixXd::Identity(3, 3);
  EXPECT_THROW(rank_subsets(sc, 1), Error);
  EXPECT_THROW(rank_subsets(sc, 4), Error);
  EXPECT_THROW(relative_trace(sc, {0, 0}), Error);
  EXPECT_THROW(relative_trace(sc, {3}), Error);
  ClassScalars bad = sc;
  bad.n(1) = 0;
  EXPECT_THROW(rank_subsets(bad, 2), Error);
  bad = sc;
  bad.gram(0, 1) = 5.0;  // not symmetric
  EXPECT_THROW(rank_subsets(bad, 2), Error);
  bad = sc;
  bad.within_trace.resize(2);
  EXPECT_THROW(rank_subsets(bad, 2), Error);
  RankOptions small;
  small.max_subsets = 2;
  EXPECT_THROW(rank_subsets(sc, 2, small), Error);
  EXPECT_EQ(binomial(20, 10), 184756u);
  EXPECT_EQ(binomial(20, 4), 4845u);
  EXPECT_EQ(binomial(6, 4), 15u);
  EXPECT_EQ(binomial(3, 4), 0u);
}

// The determinant criterion against its definition, formed from the raw samples:
// ln |S_p(P)| - ln |S_wc(P)| (spatial scatters, full rank here, no ridge).
TEST(DeterminantCriterion, EqualsTheLogDeterminantRatioOfTheFormedMatrices) {
  // 6 classes of 4 x 3 samples, enough samples per class for a full-rank S_wc in every subset.
  std::mt19937 rng(11);
  std::normal_distribution<double> g(0.0, 1.0);
  std::vector<Sequence> seqs;
  for (int c = 0; c < 6; ++c) {
    Eigen::MatrixXd centre(4, 3);
    for (Eigen::Index i = 0; i < centre.size(); ++i) centre(i) = 300.0 + 15.0 * g(rng);
    for (int k = 0; k < 5; ++k) {
      Sequence s;
      s.X = centre;
      for (Eigen::Index i = 0; i < s.X.size(); ++i) s.X(i) += (1.0 + 0.5 * c) * g(rng);
      s.label = "C" + std::to_string(c);
      seqs.push_back(s);
    }
  }
  LdaModel model;
  for (const auto& s : seqs) model.add(s);
  const ClassScalars sc = ClassScalars::from_model(model);
  DeterminantOptions o;
  o.ridge = 0.0;
  for (std::size_t p : {2u, 3u, 4u}) {
    const auto got = rank_subsets_by_determinant(model, p, o);
    ASSERT_EQ(got.size(), binomial(6, p));
    for (std::size_t r = 1; r < got.size(); ++r)
      EXPECT_GE(got[r - 1].determinant, got[r].determinant);
    for (const auto& s : got) {
      Eigen::MatrixXd Sp = Eigen::MatrixXd::Zero(4, 4), Sw = Sp;
      Eigen::MatrixXd mP = Eigen::MatrixXd::Zero(4, 3);
      int n = 0;
      for (const auto& x : seqs) {
        const auto i = std::size_t(x.label[1] - '0');
        if (!(s.mask & (1ull << i))) continue;
        mP += x.X;
        ++n;
      }
      mP /= n;
      for (std::size_t c : s.members()) {
        Eigen::MatrixXd mi = Eigen::MatrixXd::Zero(4, 3);
        int nc = 0;
        for (const auto& x : seqs)
          if (x.label == sc.labels[c]) mi += x.X, ++nc;
        mi /= nc;
        for (const auto& x : seqs)
          if (x.label == sc.labels[c]) {
            Sw += (x.X - mi) * (x.X - mi).transpose();
            Sp += (x.X - mP) * (x.X - mP).transpose();
          }
      }
      const double want = std::log(Sp.determinant()) - std::log(Sw.determinant());
      EXPECT_NEAR(s.determinant, want, 1e-9 * std::abs(want)) << subset_name(sc, s.mask);
      EXPECT_NEAR(s.relative_trace, relative_trace(sc, s.members()).relative_trace, 1e-15);
    }
  }
}

// Where the two criteria disagree: a pair of classes whose means are far apart along a direction
// in which both vary a lot (large trace ratio, little determinant gain) against a pair barely
// apart along a direction in which neither varies (small trace ratio, large determinant gain).
TEST(DeterminantCriterion, RewardsSeparationAgainstTheSpreadInEveryDirection) {
  std::mt19937 rng(12);
  std::normal_distribution<double> g(0.0, 1.0);
  LdaModel model;
  auto add = [&](const std::string& label, double x0, double x1) {
    for (int k = 0; k < 40; ++k) {
      Sequence s;
      s.X.resize(2, 1);
      s.X(0, 0) = 100.0 + x0 + 30.0 * g(rng);  // a noisy direction
      s.X(1, 0) = 100.0 + x1 + 0.1 * g(rng);   // a quiet one
      model.add(s, label);
    }
  };
  add("far", -60.0, 0.0);
  add("far2", 60.0, 0.0);
  add("near", 0.0, -1.0);
  add("near2", 0.0, 1.0);
  const ClassScalars sc = ClassScalars::from_model(model);
  EXPECT_EQ(subset_name(sc, most_dissimilar(sc, 2).mask), "far-far2");
  EXPECT_EQ(subset_name(sc, rank_subsets_by_determinant(model, 2).front().mask), "near-near2");
  // Refusals: traces-only model, bad p.
  LdaOptions lo;
  lo.keep_scatter = false;
  LdaModel traces(lo);
  for (const auto& cs : {"a", "b"}) {
    Sequence s;
    s.X = Eigen::MatrixXd::Constant(2, 1, 1.0);
    traces.add(s, cs);
    s.X(0, 0) = 2.0;
    traces.add(s, cs);
  }
  EXPECT_THROW(rank_subsets_by_determinant(traces, 2), Error);
  EXPECT_THROW(rank_subsets_by_determinant(model, 1), Error);
  EXPECT_THROW(rank_subsets_by_determinant(model, 5), Error);
}
