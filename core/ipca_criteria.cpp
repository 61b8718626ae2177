// Criterion 2 of the incremental methods in its two forms (docs/learning.md, "Growth"): today's
// sum of squared errors about the new mean, and the paper's as printed, a sum of norms with the
// old mean of eq. (4). Kept apart from core/ipca.cpp so that the update paths stay readable.
#include <cmath>

#include "core/ipca.hpp"

namespace mimic {

using Eigen::MatrixXd;

// Returns (value, denominator of the relative form). Called from update() after the global
// statistics took the new sample X (mean_, trace_, w_, raw_) and before the eigenspace moved:
// E_ is the old basis and mu_old the mean it is centred on (the old mean: the incremental methods
// decompose after every update).
std::pair<double, double> IncrementalPca::total_criterion(const Eigen::Ref<const MatrixXd>& X,
                                                          const MatrixXd& mu_old) const {
  const double f = cfg_.forgetting;
  auto residual = [&](const MatrixXd& d) -> MatrixXd { return d - E_ * (E_.transpose() * d); };
  if (cfg_.total_form == TotalForm::printed) {
    // sum_i ||X_i - X'_i(n)||, X'_i(n) = E a_i(n) + m, a_i(n) = E^T (X_i - m), m the old mean.
    if (offline()) {
      double value = 0, norms = 0;
      for (const auto& r : raw_) {
        const double wi = f == 1.0 ? 1.0 : std::pow(f, double(updates_ - 1 - r.step));
        const MatrixXd d = r.X - mu_old;
        value += wi * residual(d).norm();
        norms += wi * d.norm();
      }
      return {value, norms};
    }
    // The on-line methods know an old sample only as its reconstruction E a_i + mu, which the old
    // subspace about the old mean reproduces exactly when mu is the old mean (always, as the
    // incremental methods decompose after every update): only the new sample's residual is left,
    // plus the shift of the old samples if mu differed from it.
    const MatrixXd d = X - mu_old;
    return {residual(d).norm(), 0.0};
  }
  // Squared form about the new mean m'.
  if (offline()) return {offline_total_error(E_, mean_), trace_};
  if (reconstructed()) {
    // The old samples are their reconstructions E a_i + mu: about m' each leaves (I - E E^T)(mu -
    // m') in the old subspace; w_ already counts the new sample.
    const double w_old = w_ - 1.0;
    const double old = w_old * residual(mu_old - mean_).squaredNorm();
    return {old + residual(X - mean_).squaredNorm(), trace_};
  }
  // Exact on-line: the old samples as eq. (7) represents them (their coefficients shifted to the
  // new mean, basis unchanged), measured against the samples themselves through the coefficient
  // statistics, plus the new one.
  Chain tmp = chain_;
  for (const auto& b : buffer_) {  // empty when eager; kept for completeness
    MatrixXd d = b.X - mu_old;
    add_to_chain(tmp, E_.transpose() * d, d, b.weight);
  }
  const MatrixXd shift = mu_old - mean_;
  transform_chain(tmp, MatrixXd::Identity(E_.cols(), E_.cols()), E_.transpose() * shift, shift);
  const MatrixXd d = X - mean_;
  add_to_chain(tmp, E_.transpose() * d, d, 1.0);
  return {chain_error(tmp, E_, trace_), trace_};
}

}  // namespace mimic
