#include "core/relative_trace.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <bit>
#include <cmath>
#include <limits>
#include <queue>

#include "base/error.hpp"
#include "core/lda.hpp"

namespace mimic {

ClassScalars ClassScalars::from_model(const LdaModel& model) {
  ClassScalars s;
  const std::size_t c = model.classes();
  s.labels = model.labels();
  s.n.resize(Eigen::Index(c));
  s.within_trace.resize(Eigen::Index(c));
  s.gram.resize(Eigen::Index(c), Eigen::Index(c));
  if (c == 0) return s;
  const Eigen::MatrixXd m = model.mean();
  const Eigen::Index size = model.rows() * model.frames();
  Eigen::MatrixXd D(size, Eigen::Index(c));
  for (std::size_t i = 0; i < c; ++i) {
    const ClassStatistics& cs = model.class_statistics(i);
    s.n(Eigen::Index(i)) = double(cs.n);
    s.within_trace(Eigen::Index(i)) = cs.scatter_trace;
    const Eigen::MatrixXd d = cs.mean - m;
    D.col(Eigen::Index(i)) = Eigen::Map<const Eigen::VectorXd>(d.data(), d.size());
  }
  s.gram = D.transpose() * D;
  return s;
}

void ClassScalars::validate() const {
  const Eigen::Index c = n.size();
  if (within_trace.size() != c || gram.rows() != c || gram.cols() != c)
    throw Error("relative trace: class scalars disagree in size (n: " + std::to_string(c) +
                ", traces: " + std::to_string(within_trace.size()) + ", Gram " +
                std::to_string(gram.rows()) + " x " + std::to_string(gram.cols()) + ")");
  if (!labels.empty() && Eigen::Index(labels.size()) != c)
    throw Error("relative trace: " + std::to_string(labels.size()) + " labels for " +
                std::to_string(c) + " classes");
  for (Eigen::Index i = 0; i < c; ++i) {
    const std::string name =
        labels.empty() ? "class " + std::to_string(i) : "class '" + labels[std::size_t(i)] + "'";
    if (!(n(i) > 0) || !std::isfinite(n(i)))
      throw Error("relative trace: " + name + " has no samples (n must be > 0)");
    if (!std::isfinite(within_trace(i)) || within_trace(i) < 0)
      throw Error("relative trace: " + name + " has a negative or non-finite scatter trace");
  }
  if (!gram.allFinite()) throw Error("relative trace: the Gram matrix has non-finite values");
  const double scale = std::max(1.0, gram.cwiseAbs().maxCoeff());
  if ((gram - gram.transpose()).cwiseAbs().maxCoeff() > 1e-12 * scale)
    throw Error("relative trace: the Gram matrix is not symmetric");
}

std::vector<std::size_t> SubsetScore::members() const {
  std::vector<std::size_t> out;
  for (std::uint64_t m = mask; m; m &= m - 1) out.push_back(std::size_t(std::countr_zero(m)));
  return out;
}

namespace {

SubsetScore score(std::uint64_t mask, double nP, double sum_nG, double Q, double W) {
  SubsetScore r;
  r.mask = mask;
  // tr S_B(P) = sum n_i G_ii - Q / n_P, Q = sum_{i,j} n_i n_j G_ij; clamp the rounding below 0.
  r.between_trace = std::max(0.0, sum_nG - Q / nP);
  r.total_trace = W + r.between_trace;
  r.relative_trace = r.total_trace > 0 ? r.between_trace / r.total_trace : 0.0;
  return r;
}

}  // namespace

SubsetScore relative_trace(const ClassScalars& s, const std::vector<std::size_t>& subset) {
  s.validate();
  if (subset.empty()) throw Error("relative trace: the subset is empty");
  std::uint64_t mask = 0;
  for (std::size_t i : subset) {
    if (i >= s.classes())
      throw Error("relative trace: class index " + std::to_string(i) + " out of range (" +
                  std::to_string(s.classes()) + " classes)");
    if (i >= 64) throw Error("relative trace: at most 64 classes");
    if (mask & (std::uint64_t(1) << i))
      throw Error("relative trace: class index " + std::to_string(i) + " appears twice");
    mask |= std::uint64_t(1) << i;
  }
  double nP = 0, sum_nG = 0, Q = 0, W = 0;
  for (std::size_t a : subset) {
    const auto i = Eigen::Index(a);
    nP += s.n(i);
    sum_nG += s.n(i) * s.gram(i, i);
    W += s.within_trace(i);
    for (std::size_t b : subset) {
      const auto j = Eigen::Index(b);
      Q += s.n(i) * s.n(j) * s.gram(i, j);
    }
  }
  return score(mask, nP, sum_nG, Q, W);
}

bool ranks_before(const SubsetScore& a, const SubsetScore& b) {
  if (a.relative_trace != b.relative_trace) return a.relative_trace > b.relative_trace;
  const std::uint64_t diff = a.mask ^ b.mask;
  if (!diff) return false;
  // The smallest class index where the sets differ: the set holding it is lexicographically first.
  return (a.mask & (diff & (~diff + 1))) != 0;
}

std::uint64_t binomial(std::size_t c, std::size_t p) {
  if (p > c) return 0;
  p = std::min(p, c - p);
  unsigned __int128 r = 1;
  for (std::size_t i = 1; i <= p; ++i) {
    r = r * (c - p + i) / i;
    if (r > std::numeric_limits<std::uint64_t>::max())
      return std::numeric_limits<std::uint64_t>::max();
  }
  return std::uint64_t(r);
}

namespace {

// Depth-first lexicographic enumeration with running sums; `emit` is called once per p-subset.
template <class Emit>
void enumerate(const ClassScalars& s, std::size_t p, Emit&& emit) {
  const std::size_t c = s.classes();
  // Per-class weighted Gram rows: nG(k, i) = n_i G_ik (column-major: column k is row k of n G).
  const Eigen::MatrixXd nG = s.gram * s.n.asDiagonal();  // nG(k, i) = G_ki n_i
  struct Level {
    double nP, sum_nG, Q, W;
    std::uint64_t mask;
  };
  std::vector<Level> level(p + 1);
  // r[t] (length c): r_k = sum_{i in P_t} n_i G_ik for the first t chosen classes.
  std::vector<Eigen::VectorXd> r(p + 1, Eigen::VectorXd::Zero(Eigen::Index(c)));
  std::vector<std::size_t> pick(p + 1, 0);
  level[0] = {0, 0, 0, 0, 0};
  std::size_t t = 0;  // classes chosen so far
  std::size_t k = 0;  // next candidate class
  for (;;) {
    if (t < p && k + (p - t) <= c) {
      const Level& L = level[t];
      const auto kk = Eigen::Index(k);
      const double nk = s.n(kk);
      Level& N = level[t + 1];
      N.nP = L.nP + nk;
      N.sum_nG = L.sum_nG + nk * s.gram(kk, kk);
      N.W = L.W + s.within_trace(kk);
      // Q(P + k) = Q(P) + 2 n_k r_k(P) + n_k^2 G_kk
      N.Q = L.Q + 2.0 * nk * r[t](kk) + nk * nk * s.gram(kk, kk);
      N.mask = L.mask | (std::uint64_t(1) << k);
      pick[t] = k;
      if (t + 1 == p) {
        emit(score(N.mask, N.nP, N.sum_nG, N.Q, N.W));
        ++k;
        continue;
      }
      // Only classes after k are ever added below this node.
      r[t + 1].tail(Eigen::Index(c - k - 1)) =
          r[t].tail(Eigen::Index(c - k - 1)) + nG.col(kk).tail(Eigen::Index(c - k - 1));
      ++t;
      ++k;
      continue;
    }
    if (t == 0) break;
    --t;
    k = pick[t] + 1;
  }
}

}  // namespace

std::vector<SubsetScore> rank_subsets(const ClassScalars& s, std::size_t p,
                                      const RankOptions& options) {
  s.validate();
  const std::size_t c = s.classes();
  if (c > 64)
    throw Error("relative trace: at most 64 classes can be ranked, not " + std::to_string(c));
  if (p < 2 || p > c)
    throw Error("relative trace: the subset size p must be between 2 and the number of classes (" +
                std::to_string(c) + "), not " + std::to_string(p));
  const std::uint64_t count = binomial(c, p);
  std::vector<SubsetScore> out;
  if (options.top == 0) {
    if (count > options.max_subsets)
      throw Error("relative trace: C(" + std::to_string(c) + ", " + std::to_string(p) +
                  ") = " + std::to_string(count) + " subsets exceed the limit of " +
                  std::to_string(options.max_subsets) + "; ask for the top ones only");
    out.reserve(std::size_t(count));
    enumerate(s, p, [&](const SubsetScore& sc) { out.push_back(sc); });
    std::sort(out.begin(), out.end(), ranks_before);
    return out;
  }
  // Bounded heap whose top is the worst kept subset.
  std::priority_queue<SubsetScore, std::vector<SubsetScore>, decltype(&ranks_before)> heap(
      &ranks_before);
  enumerate(s, p, [&](const SubsetScore& sc) {
    if (heap.size() < options.top) {
      heap.push(sc);
    } else if (ranks_before(sc, heap.top())) {
      heap.pop();
      heap.push(sc);
    }
  });
  out.reserve(heap.size());
  while (!heap.empty()) {
    out.push_back(heap.top());
    heap.pop();
  }
  std::reverse(out.begin(), out.end());
  return out;
}

SubsetScore most_dissimilar(const ClassScalars& s, std::size_t p) {
  RankOptions o;
  o.top = 1;
  return rank_subsets(s, p, o).front();
}

std::vector<SubsetScore> rank_subsets_by_determinant(const LdaModel& model, std::size_t p,
                                                     const DeterminantOptions& options) {
  const ClassScalars scalars = ClassScalars::from_model(model);
  scalars.validate();
  const std::size_t c = scalars.classes();
  if (c > 64)
    throw Error("determinant criterion: at most 64 classes can be ranked, not " +
                std::to_string(c));
  if (p < 2 || p > c)
    throw Error(
        "determinant criterion: the subset size p must be between 2 and the number of classes (" +
        std::to_string(c) + "), not " + std::to_string(p));
  if (!model.options().keep_scatter)
    throw Error("determinant criterion: the model keeps only scatter traces (keep_scatter)");
  if (!(options.ridge >= 0) || !std::isfinite(options.ridge))
    throw Error("determinant criterion: the ridge must be finite and >= 0");
  const std::uint64_t count = binomial(c, p);
  if (count > options.max_subsets)
    throw Error("determinant criterion: C(" + std::to_string(c) + ", " + std::to_string(p) +
                ") = " + std::to_string(count) + " subsets exceed the limit of " +
                std::to_string(options.max_subsets));
  // The range of the total scatter.
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(model.total_scatter());
  if (es.info() != Eigen::Success)
    throw Error("determinant criterion: eigendecomposition did not converge");
  const Eigen::Index size = es.eigenvalues().size();
  const double top = std::max(es.eigenvalues()(size - 1), 0.0);
  Eigen::Index r = 0;
  while (r < size && es.eigenvalues()(size - 1 - r) > 1e-10 * top) ++r;
  if (r == 0) throw Error("determinant criterion: the samples do not vary");
  const Eigen::MatrixXd Q = es.eigenvectors().rightCols(r);
  // Per class, in that range: n_i, Q^T S_i Q and the projected mean.
  const bool spatial = model.options().space == SampleSpace::kSpatial;
  std::vector<Eigen::MatrixXd> within(c), means(c);
  for (std::size_t i = 0; i < c; ++i) {
    const ClassStatistics& cs = model.class_statistics(i);
    within[i] = Q.transpose() * cs.scatter * Q;
    const Eigen::MatrixXd& m = cs.mean;
    means[i] = spatial ? Eigen::MatrixXd(Q.transpose() * m)
                       : Eigen::MatrixXd(Q.transpose() *
                                         Eigen::Map<const Eigen::VectorXd>(m.data(), m.size()));
  }
  auto logdet = [](const Eigen::MatrixXd& A) {
    Eigen::LLT<Eigen::MatrixXd> llt(A);
    if (llt.info() != Eigen::Success) return -std::numeric_limits<double>::infinity();
    return 2.0 * llt.matrixLLT().diagonal().array().log().sum();
  };
  std::vector<SubsetScore> out;
  out.reserve(std::size_t(count));
  std::vector<std::size_t> pick(p);
  for (std::size_t i = 0; i < p; ++i) pick[i] = i;
  for (;;) {
    double nP = 0;
    Eigen::MatrixXd W = Eigen::MatrixXd::Zero(r, r), mP = Eigen::MatrixXd::Zero(r, means[0].cols());
    for (std::size_t i : pick) {
      const double n = scalars.n(Eigen::Index(i));
      nP += n;
      W += within[i];
      mP += n * means[i];
    }
    mP /= nP;
    Eigen::MatrixXd B = Eigen::MatrixXd::Zero(r, r);
    for (std::size_t i : pick) {
      const Eigen::MatrixXd dm = means[i] - mP;
      B.noalias() += scalars.n(Eigen::Index(i)) * dm * dm.transpose();
    }
    W.diagonal().array() += options.ridge * W.trace() / double(r);
    SubsetScore sc = relative_trace(scalars, pick);
    sc.determinant = logdet(Eigen::MatrixXd(W + B)) - logdet(W);
    out.push_back(sc);
    // Next combination in lexicographic order.
    std::size_t t = p;
    while (t > 0 && pick[t - 1] == c - p + t - 1) --t;
    if (t == 0) break;
    ++pick[t - 1];
    for (std::size_t j = t; j < p; ++j) pick[j] = pick[j - 1] + 1;
  }
  std::sort(out.begin(), out.end(), [](const SubsetScore& a, const SubsetScore& b) {
    if (a.determinant != b.determinant) return a.determinant > b.determinant;
    const std::uint64_t diff = a.mask ^ b.mask;
    return diff != 0 && (a.mask & (diff & (~diff + 1))) != 0;
  });
  return out;
}

std::string subset_name(const ClassScalars& s, std::uint64_t mask, char sep) {
  std::string out;
  for (std::uint64_t m = mask; m; m &= m - 1) {
    const auto i = std::size_t(std::countr_zero(m));
    if (!out.empty()) out += sep;
    out += i < s.labels.size() ? s.labels[i] : std::to_string(i);
  }
  return out;
}

}  // namespace mimic
