// Shared helpers of the tests/core/test_ipca_*.cpp and test_model_file*.cpp files: synthetic
// sequences with a known structure and a batch PCA reference (all samples kept, decomposed
// directly).
#pragma once

#include <Eigen/Eigenvalues>
#include <random>
#include <string>
#include <vector>

#include "core/ipca.hpp"

namespace ipca_test {

using Eigen::MatrixXd;
using Eigen::VectorXd;

// Sequences rows x q: offset + sum_j c_j P_j + noise, with pattern amplitudes decreasing so that
// the eigenvalues are distinct (the subspaces are then well defined).
struct Generator {
  Generator(int rows, int q, int patterns, unsigned seed, double offset = 100.0,
            double noise = 0.05)
      : rows_(rows), q_(q), rng_(seed), noise_(noise) {
    std::normal_distribution<double> n01;
    base_ = MatrixXd::Constant(rows, q, offset);
    for (int i = 0; i < rows; ++i)
      for (int j = 0; j < q; ++j) base_(i, j) += 10.0 * n01(rng_);
    for (int p = 0; p < patterns; ++p) {
      MatrixXd P(rows, q);
      for (int i = 0; i < rows; ++i)
        for (int j = 0; j < q; ++j) P(i, j) = n01(rng_);
      patterns_.push_back(P / P.norm());
      amp_.push_back(8.0 / (1.0 + p));
    }
  }
  mimic::Sequence next(const std::string& label = {}, const MatrixXd* shift = nullptr) {
    std::normal_distribution<double> n01;
    mimic::Sequence s;
    s.X = base_;
    for (std::size_t p = 0; p < patterns_.size(); ++p) s.X += amp_[p] * n01(rng_) * patterns_[p];
    for (int i = 0; i < rows_; ++i)
      for (int j = 0; j < q_; ++j) s.X(i, j) += noise_ * n01(rng_);
    if (shift) s.X += *shift;
    s.label = label;
    return s;
  }
  int rows_, q_;
  std::mt19937_64 rng_;
  double noise_;
  MatrixXd base_;
  std::vector<MatrixXd> patterns_;
  std::vector<double> amp_;
};

inline MatrixXd as_sample(const mimic::Sequence& s, mimic::SampleSpace space) {
  if (space == mimic::SampleSpace::kSpatial) return s.X;
  return Eigen::Map<const MatrixXd>(s.X.data(), s.X.size(), 1);
}

// Batch PCA: mean, scatter, eigen-decomposition (descending), from all samples (weights optional).
struct Batch {
  Batch(const std::vector<mimic::Sequence>& seqs, mimic::SampleSpace space,
        const std::vector<double>& weights = {}) {
    const std::size_t n = seqs.size();
    MatrixXd first = as_sample(seqs[0], space);
    mean = MatrixXd::Zero(first.rows(), first.cols());
    w = 0;
    for (std::size_t i = 0; i < n; ++i) {
      const double wi = weights.empty() ? 1.0 : weights[i];
      mean += wi * as_sample(seqs[i], space);
      w += wi;
    }
    mean /= w;
    scatter = MatrixXd::Zero(first.rows(), first.rows());
    for (std::size_t i = 0; i < n; ++i) {
      const double wi = weights.empty() ? 1.0 : weights[i];
      MatrixXd d = as_sample(seqs[i], space) - mean;
      scatter += wi * d * d.transpose();
    }
    Eigen::SelfAdjointEigenSolver<MatrixXd> es(scatter);
    const auto d = scatter.rows();
    values = es.eigenvalues().reverse();
    vectors = es.eigenvectors().rowwise().reverse();
    (void)d;
  }
  double tail(int k) const {
    double t = 0;
    for (int j = k; j < values.size(); ++j) t += std::max(0.0, values(j));
    return t;
  }
  MatrixXd mean, scatter, vectors;
  VectorXd values;
  double w = 0;
};

// Largest singular value of the difference of the two projectors: sin of the largest principal
// angle between the subspaces.
inline double subspace_distance(const MatrixXd& A, const MatrixXd& B) {
  MatrixXd D = A * A.transpose() - B * B.transpose();
  Eigen::SelfAdjointEigenSolver<MatrixXd> es(D);
  return es.eigenvalues().cwiseAbs().maxCoeff();
}

}  // namespace ipca_test
