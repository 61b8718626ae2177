// An independent reference of the paper's learning methods (Motai, sections 4.2 and 5), written
// from the equations with every sample kept: O(n) per update, for tests only. It shares nothing
// with core/ipca.cpp but the Config enums:
//   - the mean is the (weighted) mean of the true samples kept here;
//   - an on-line method keeps, for every old sample i, its reconstruction X'_i (eq. (4)/(5));
//     each new eigenspace re-expresses them by eq. (7), X'_i <- E' E'^T (X'_i - m') + m', and the
//     new sample is X'_new = E' E'^T (X - m') + m';
//   - the eigenspace of the exact update is the k leading eigenvectors of the scatter of the true
//     samples; of the paper's update (section 5), of the scatter of the old reconstructions and
//     the new sample, sum_i w_i (X'_i - m')(X'_i - m')^T + (X - m')(X - m')^T;
//   - off-line methods: the k leading eigenvectors of the scatter of all true samples;
//   - growth (incremental methods): judged when more than k samples were learned (section 4.2),
//     criterion 1 on the new sample in the old subspace about the old mean, criterion 2 summed over
//     all n + 1 samples: squared about the new mean, or as printed (norms about the old mean);
//   - forgetting f: every old weight is multiplied by f on each new sample.
// The Figure 4 error is sum_i w_i ||X_i - X'_i||^2 (on-line) or the off-line projection error.
#pragma once

#include <Eigen/Eigenvalues>
#include <vector>

#include "core/ipca.hpp"

namespace paper_ref {

using Eigen::MatrixXd;

struct Reference {
  explicit Reference(const mimic::Config& c) : cfg(c), k(c.k) {}

  // k leading eigenvectors of a symmetric matrix (descending).
  static MatrixXd leading(const MatrixXd& S, int k) {
    Eigen::SelfAdjointEigenSolver<MatrixXd> es(S);
    return es.eigenvectors().rightCols(k).rowwise().reverse();
  }
  bool offline() const {
    return cfg.method == mimic::Method::nonincremental_offline ||
           cfg.method == mimic::Method::incremental_offline;
  }
  bool incremental() const {
    return cfg.method == mimic::Method::incremental_online ||
           cfg.method == mimic::Method::incremental_offline;
  }
  bool reconstructed() const {
    return cfg.online_update == mimic::OnlineUpdate::reconstructed && !offline();
  }
  int kmax() const { return cfg.k_max != 0 ? cfg.k_max : int(rows()); }
  Eigen::Index rows() const { return X.empty() ? 0 : X[0].rows(); }
  MatrixXd weighted_mean() const {
    MatrixXd m = MatrixXd::Zero(X[0].rows(), X[0].cols());
    double W = 0;
    for (std::size_t i = 0; i < X.size(); ++i) m += w[i] * X[i], W += w[i];
    return m / W;
  }
  MatrixXd scatter_of(const std::vector<MatrixXd>& Y, const MatrixXd& about) const {
    MatrixXd S = MatrixXd::Zero(about.rows(), about.rows());
    for (std::size_t i = 0; i < Y.size(); ++i)
      S += w[i] * (Y[i] - about) * (Y[i] - about).transpose();
    return S;
  }
  MatrixXd project(const MatrixXd& Y, const MatrixXd& about) const {
    return E * (E.transpose() * (Y - about)) + about;
  }

  // The off-line start: batch PCA of the initial set, each sample its exact projection.
  void start(const std::vector<MatrixXd>& initial) {
    for (const auto& x : initial) X.push_back(x), w.push_back(1.0);
    m = weighted_mean();
    E = leading(scatter_of(X, m), k);
    R.clear();
    for (const auto& x : X) R.push_back(project(x, m));
  }

  // Learns one sample; returns whether k grew.
  bool add(const MatrixXd& x) {
    for (auto& wi : w) wi *= cfg.forgetting;
    const std::size_t before = X.size();
    const std::size_t after = cfg.grow_after != 0 ? cfg.grow_after : std::size_t(k);
    const bool judge = incremental() && cfg.criterion != mimic::Criterion::none && before > 0 &&
                       before > after && k < kmax();
    bool grew = false;
    last_e1 = last_e2 = 0;
    X.push_back(x);
    w.push_back(1.0);
    const MatrixXd m_old = m;
    const MatrixXd m_new = weighted_mean();
    if (judge) {
      // Criterion 1: the new sample in the old subspace about the old mean.
      const MatrixXd d = x - m_old;
      const double e1 = (d - E * (E.transpose() * d)).squaredNorm();
      const double v1 = cfg.sample_threshold.relative ? e1 / d.squaredNorm() : e1;
      // Criterion 2 over the n + 1 samples; an old on-line sample is its reconstruction, except
      // in the exact update's squared form, which measures the true samples.
      double e2 = 0, den = 0;
      for (std::size_t i = 0; i < X.size(); ++i) {
        const bool is_new = i + 1 == X.size();
        const MatrixXd& Y = (offline() || is_new) ? X[i] : R[i];
        if (cfg.total_form == mimic::TotalForm::printed) {
          e2 += w[i] * (Y - project(Y, m_old)).norm();
          den += w[i] * (Y - m_old).norm();
        } else {
          // Squared, about the new mean: the exact update's on-line methods compare the true
          // sample with its eq. (7) representation shifted to the new mean (basis unchanged);
          // the paper's update knows the old sample only as X'_i.
          const MatrixXd& against = (!offline() && !is_new && !reconstructed()) ? X[i] : Y;
          e2 += w[i] * (against - project(Y, m_new)).squaredNorm();
          den += w[i] * (X[i] - m_new).squaredNorm();
        }
      }
      const double v2 = cfg.total_threshold.relative ? e2 / den : e2;
      last_e1 = e1;
      last_e2 = e2;
      const bool c1 =
          cfg.criterion == mimic::Criterion::sample || cfg.criterion == mimic::Criterion::either;
      const bool c2 =
          cfg.criterion == mimic::Criterion::total || cfg.criterion == mimic::Criterion::either;
      if ((c1 && v1 > cfg.sample_threshold.value) || (c2 && v2 > cfg.total_threshold.value)) {
        ++k;
        grew = true;
      }
    }
    m = m_new;
    if (offline() || !reconstructed()) {
      E = leading(scatter_of(X, m), k);
    } else {
      std::vector<MatrixXd> Y = R;
      Y.push_back(x);
      E = leading(scatter_of(Y, m), k);
    }
    if (!offline()) {
      for (auto& r : R) r = project(r, m);
      R.push_back(project(x, m));
    }
    return grew;
  }

  // The scatter the eigenspace comes from (the paper's update: of the reconstructions).
  MatrixXd eigen_scatter() const { return reconstructed() ? scatter_of(R, m) : scatter_of(X, m); }

  double error() const {
    double e = 0;
    for (std::size_t i = 0; i < X.size(); ++i)
      e += w[i] * (X[i] - (offline() ? project(X[i], m) : R[i])).squaredNorm();
    return e;
  }

  mimic::Config cfg;
  int k;
  double last_e1 = 0,
         last_e2 = 0;  // the criteria's absolute values on the last add (0: not judged)
  std::vector<MatrixXd> X, R;
  std::vector<double> w;
  MatrixXd m, E;
};

}  // namespace paper_ref
