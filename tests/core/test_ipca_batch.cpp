// Incremental PCA against a batch reference (all samples kept, decomposed directly).
#include <gtest/gtest.h>

#include "base/error.hpp"
#include "ipca_test_util.hpp"

using namespace ipca_test;
using mimic::Config;
using mimic::IncrementalPca;
using mimic::Method;
using mimic::SampleSpace;
using mimic::Solver;

namespace {

void expect_matches_batch(IncrementalPca& m, const Batch& b, int k, double tol = 1e-9) {
  ASSERT_EQ(m.samples(), b.w);
  EXPECT_LE((m.mean() - b.mean).norm(), 1e-12 * b.mean.norm());
  if (m.exact()) {
    EXPECT_LE((m.scatter() - b.scatter).norm(), 1e-11 * b.scatter.norm());
  }
  EXPECT_NEAR(m.scatter_trace(), b.scatter.trace(), 1e-11 * b.scatter.trace());
  const Eigen::VectorXd ev = m.eigenvalues();
  const double top = b.values(0);
  for (int j = 0; j < (m.exact() ? int(b.values.size()) : k); ++j) {
    const double scale = j < k ? b.values(j) : top;
    EXPECT_NEAR(ev(j), b.values(j), tol * scale) << "eigenvalue " << j;
  }
  const Eigen::MatrixXd E = m.basis();
  ASSERT_EQ(E.cols(), k);
  EXPECT_LE(subspace_distance(E, b.vectors.leftCols(k)), tol);
  EXPECT_LE((E.transpose() * E - Eigen::MatrixXd::Identity(k, k)).norm(), 1e-12);
  EXPECT_NEAR(m.optimal_reconstruction_error(k), b.tail(k), tol * b.tail(0));
}

std::vector<mimic::Sequence> stream(Generator& g, int n) {
  std::vector<mimic::Sequence> v;
  for (int i = 0; i < n; ++i) v.push_back(g.next(i % 3 == 0 ? "a" : "b"));
  return v;
}

}  // namespace

TEST(IpcaBatch, SpatialExactEqualsBatchLazyAndEager) {
  Generator g(12, 10, 6, 1);
  auto seqs = stream(g, 150);
  for (bool lazy : {true, false}) {
    Config c;
    c.space = SampleSpace::kSpatial;
    c.k = 4;
    c.lazy = lazy;
    IncrementalPca m(c);
    for (const auto& s : seqs) m.update(s);
    EXPECT_EQ(m.dimension(), 12u);
    expect_matches_batch(m, Batch(seqs, SampleSpace::kSpatial), 4);
  }
}

TEST(IpcaBatch, SpatiotemporalExactEqualsBatch) {
  Generator g(6, 8, 7, 2);
  auto seqs = stream(g, 120);
  Config c;
  c.space = SampleSpace::kSpatiotemporal;
  c.solver = Solver::exact;
  c.k = 5;
  IncrementalPca m(c);
  for (const auto& s : seqs) m.update(s);
  EXPECT_EQ(m.dimension(), 48u);
  EXPECT_EQ(m.cols(), 1u);
  expect_matches_batch(m, Batch(seqs, SampleSpace::kSpatiotemporal), 5);
}

TEST(IpcaBatch, SpatialAndSpatiotemporalScattersRelateAsDocumented) {
  // S_columns = S_paper + n * sum_j (m_j - mbar)(m_j - mbar)^T, with S_columns the scatter of all
  // frames as points (docs/learning.md, "Sample spaces"): checks that the spatial form is the
  // paper's.
  Generator g(6, 5, 4, 3);
  auto seqs = stream(g, 40);
  Config c;
  c.k = 2;
  IncrementalPca m(c);
  for (const auto& s : seqs) m.update(s);
  Eigen::MatrixXd frames(6, 40 * 5);
  for (int i = 0; i < 40; ++i) frames.middleCols(5 * i, 5) = seqs[std::size_t(i)].X;
  Eigen::VectorXd mbar = frames.rowwise().mean();
  Eigen::MatrixXd centred = frames.colwise() - mbar;
  Eigen::MatrixXd Scol = centred * centred.transpose();
  Eigen::MatrixXd Mc = m.mean().colwise() - mbar;
  Eigen::MatrixXd expect = m.scatter() + 40.0 * Mc * Mc.transpose();
  EXPECT_LE((Scol - expect).norm(), 1e-10 * Scol.norm());
}

TEST(IpcaBatch, ForgettingEqualsWeightedBatch) {
  Generator g(8, 6, 5, 4);
  auto seqs = stream(g, 100);
  const double f = 0.97;
  std::vector<double> w;
  for (int i = 0; i < 100; ++i) w.push_back(std::pow(f, 99 - i));
  for (auto space : {SampleSpace::kSpatial, SampleSpace::kSpatiotemporal}) {
    Config c;
    c.space = space;
    c.k = 3;
    c.forgetting = f;
    c.solver = Solver::exact;
    IncrementalPca m(c);
    for (const auto& s : seqs) m.update(s);
    Batch b(seqs, space, w);
    EXPECT_NEAR(m.samples(), b.w, 1e-12 * b.w);
    EXPECT_LE((m.mean() - b.mean).norm(), 1e-12 * b.mean.norm());
    EXPECT_LE((m.scatter() - b.scatter).norm(), 1e-11 * b.scatter.norm());
    EXPECT_LE(subspace_distance(m.basis(), b.vectors.leftCols(3)), 1e-9);
  }
}

TEST(IpcaBatch, OfflineMethodsAreTheBatchOfTheirRawSamples) {
  Generator g(10, 6, 5, 5);
  auto seqs = stream(g, 60);
  for (auto method : {Method::nonincremental_offline, Method::incremental_offline}) {
    Config c;
    c.method = method;
    c.k = 3;
    c.criterion = mimic::Criterion::none;
    IncrementalPca m(c);
    for (const auto& s : seqs) m.update(s);
    EXPECT_EQ(m.raw_samples(), 60u);
    Batch b(seqs, SampleSpace::kSpatial);
    expect_matches_batch(m, b, 3);
    EXPECT_NEAR(m.method_reconstruction_error(), b.tail(3), 1e-9 * b.tail(0));
  }
}

TEST(IpcaBatch, TruncatedSpatiotemporalIsNearTheOptimum) {
  // Low-rank motion plus noise at d = 8 x 16 = 128, k = 4: Brand's truncated SVD with a rank
  // margin stays within 1.0001 of the batch optimum and orthonormal.
  Generator g(8, 16, 6, 6, 100.0, 0.02);
  auto seqs = stream(g, 800);
  for (int block : {1, 8}) {
    Config c;
    c.space = SampleSpace::kSpatiotemporal;
    c.solver = Solver::truncated;
    c.k = 4;
    c.extra_rank = 8;
    c.block = block;
    c.reorthonormalise_every = 50;
    IncrementalPca m(c);
    for (const auto& s : seqs) m.update(s);
    EXPECT_FALSE(m.exact());
    Batch b(seqs, SampleSpace::kSpatiotemporal);
    const Eigen::MatrixXd E = m.basis();
    EXPECT_LE((E.transpose() * E - Eigen::MatrixXd::Identity(4, 4)).norm(), 1e-10);
    EXPECT_LE((m.mean() - b.mean).norm(), 1e-12 * b.mean.norm());
    // Error of all samples with the learned subspace, against the batch optimum.
    double err = 0;
    for (const auto& s : seqs) {
      Eigen::MatrixXd d = as_sample(s, SampleSpace::kSpatiotemporal) - b.mean;
      err += (d - E * (E.transpose() * d)).squaredNorm();
    }
    EXPECT_LE(err / b.tail(4), 1.0001) << "block " << block;
    EXPECT_GE(err / b.tail(4), 1.0 - 1e-9);
    for (int j = 0; j < 4; ++j) EXPECT_NEAR(m.eigenvalues()(j), b.values(j), 1e-4 * b.values(j));
  }
}

TEST(IpcaBatch, RejectsBadInput) {
  Config c;
  c.k = 3;
  IncrementalPca m(c);
  mimic::Sequence s;
  s.X = Eigen::MatrixXd::Ones(4, 5);
  s.X(1, 1) = 2;
  m.update(s);
  mimic::Sequence wrong;
  wrong.X = Eigen::MatrixXd::Ones(4, 6);
  EXPECT_THROW(m.update(wrong), mimic::Error);
  mimic::Sequence nan = s;
  nan.X(0, 0) = mimic::kNaN;
  EXPECT_THROW(m.update(nan), mimic::Error);
  Config bad;
  bad.k = 0;
  EXPECT_THROW(IncrementalPca{bad}, mimic::Error);
  bad.k = 2;
  bad.forgetting = 1.5;
  EXPECT_THROW(IncrementalPca{bad}, mimic::Error);
  Config big;
  big.k = 5;
  IncrementalPca too_big(big);
  EXPECT_THROW(too_big.update(s), mimic::Error);  // k = 5 > d = 4
  try {
    m.update(wrong);
  } catch (const mimic::Error& e) {
    EXPECT_NE(std::string(e.what()).find("4 x 5"), std::string::npos) << e.what();
  }
}

TEST(IpcaBatch, WithoutCoefficientsTheUpdateIsTheExactScatterOnly) {
  for (auto space : {SampleSpace::kSpatial, SampleSpace::kSpatiotemporal}) {
    Generator g(6, 8, 6, 7);
    auto seqs = stream(g, 90);
    Config c;
    c.space = space;
    c.solver = Solver::exact;
    c.k = 4;
    c.keep_coefficients = false;
    c.block = 5;  // a block that does not divide the stream
    IncrementalPca m(c);
    for (const auto& s : seqs) m.update(s);
    Batch b(seqs, space);
    expect_matches_batch(m, b, 4);
    // Every sample is its exact projection: the method's error is the batch optimum.
    EXPECT_NEAR(m.method_reconstruction_error(), b.tail(4), 1e-9 * b.tail(0));
  }
  Config nn;
  nn.keep_coefficients = false;
  nn.store_per_class = 3;
  EXPECT_THROW(IncrementalPca{nn}, mimic::Error);
}
