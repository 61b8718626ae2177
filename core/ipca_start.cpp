// The off-line start of the paper (section 4.1): a standard batch PCA of the initial labelled set,
// then on-line learning with update(). docs/learning.md, "The off-line start".
#include <Eigen/Eigenvalues>
#include <algorithm>

#include "base/error.hpp"
#include "core/ipca.hpp"

namespace mimic {

using Eigen::Index;
using Eigen::MatrixXd;
using Eigen::VectorXd;

void IncrementalPca::start_offline(const std::vector<Sequence>& initial) {
  if (initial.empty()) throw Error("ipca: the off-line start needs at least one sequence");
  if (rows_ != 0 || updates_ != 0)
    throw Error("ipca: the off-line start needs a model that has learned nothing (this one has " +
                std::to_string(updates_) + " sequences)");
  auto named = [](std::size_t i, const Error& e) {
    return Error("ipca: off-line start, sequence " + std::to_string(i + 1) + ": " + e.what());
  };
  try {
    check(initial[0]);
  } catch (const Error& e) {
    throw named(0, e);
  }
  const Sequence& first = initial[0];
  try {
    if (cfg_.space == SampleSpace::kSpatial)
      init_shape(first.X.rows(), first.X.cols(), first.X.cols());
    else
      init_shape(first.X.size(), 1, first.X.cols());
  } catch (const Error&) {
    rows_ = cols_ = q_ = 0;
    throw;
  }
  for (std::size_t i = 1; i < initial.size(); ++i) {
    try {
      check(initial[i]);
    } catch (const Error& e) {
      rows_ = cols_ = q_ = 0;  // nothing learned: the model stays empty
      throw named(i, e);
    }
  }
  const double n = double(initial.size());
  // Batch statistics, two passes (centred), in double.
  mean_.setZero();
  for (const auto& s : initial) mean_ += work(s);
  mean_ /= n;
  MatrixXd S = MatrixXd::Zero(rows_, rows_);
  trace_ = 0;
  for (const auto& s : initial) {
    const MatrixXd d = work(s) - mean_;
    S.selfadjointView<Eigen::Lower>().rankUpdate(d);
    trace_ += d.squaredNorm();
  }
  S.triangularView<Eigen::StrictlyUpper>() = S.transpose();
  w_ = n;
  updates_ = std::uint64_t(initial.size());
  // Class statistics, per class in the same two-pass form.
  std::vector<int> cls(initial.size(), -1);
  for (std::size_t i = 0; i < initial.size(); ++i)
    if (!initial[i].label.empty()) {
      cls[i] = class_index(initial[i].label, true);
      auto& c = classes_[std::size_t(cls[i])];
      c.n += 1;
      c.mean += work(initial[i]);
    }
  for (auto& c : classes_) c.mean /= c.n;
  for (std::size_t i = 0; i < initial.size(); ++i)
    if (cls[i] >= 0) {
      auto& c = classes_[std::size_t(cls[i])];
      c.trace += (work(initial[i]) - c.mean).squaredNorm();
    }
  // The batch eigenspace.
  if (offline()) {
    // One batch: every initial sample has the same age under forgetting.
    for (std::size_t i = 0; i < initial.size(); ++i)
      raw_.push_back(RawSample{MatrixXd(work(initial[i])), cls[i], updates_ - 1});
  } else if (truncated_) {
    Eigen::SelfAdjointEigenSolver<MatrixXd> es(S);
    if (es.info() != Eigen::Success) throw Error("ipca: eigendecomposition did not converge");
    const Index d = S.rows();
    const double top = std::max(es.eigenvalues()(d - 1), 0.0);
    Index r = 0;
    while (r < std::min(rank_cap(), d) && es.eigenvalues()(d - 1 - r) > 1e-13 * top &&
           es.eigenvalues()(d - 1 - r) > 0)
      ++r;
    U_.resize(rows_, r);
    lam_.resize(r);
    for (Index j = 0; j < r; ++j) {
      U_.col(j) = es.eigenvectors().col(d - 1 - j);
      lam_(j) = es.eigenvalues()(d - 1 - j);
    }
  } else {
    scatter_ = S;
  }
  dirty_ = true;
  decompose();
  E_ = evecs_.leftCols(k_);
  mu_ = mean_;
  have_basis_ = true;
  // The on-line methods represent the initial samples by their exact projections.
  if (!offline()) {
    const Index k = E_.cols();
    chain_.A = MatrixXd::Zero(k, k);
    chain_.B = MatrixXd::Zero(k, cols_);
    chain_.C = MatrixXd::Zero(rows_, k);
    chain_.G = MatrixXd::Zero(rows_, cols_);
    chain_.w = 0;
    T_ = MatrixXd::Identity(k, k);
    t_ = MatrixXd::Zero(k, cols_);
    store_identity_ = true;
    for (std::size_t i = 0; i < initial.size(); ++i) {
      const MatrixXd d = work(initial[i]) - mean_;
      const MatrixXd a = E_.transpose() * d;
      if (cfg_.keep_coefficients) add_to_chain(chain_, a, d, 1.0);
      if (cls[i] < 0) continue;
      auto& c = classes_[std::size_t(cls[i])];
      c.seen += 1;
      const std::int64_t slot = store_slot(cls[i]);
      if (slot >= 0) {
        if (std::size_t(slot) >= c.store.size()) c.store.resize(std::size_t(slot) + 1);
        c.store[std::size_t(slot)] = a;
      }
    }
  } else {
    for (std::size_t i = 0; i < initial.size(); ++i)
      if (cls[i] >= 0) classes_[std::size_t(cls[i])].seen += 1;
  }
  if (cfg_.method == Method::new_training) frozen_ = true;
}

}  // namespace mimic
