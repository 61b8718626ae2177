#include "core/ipca.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/QR>
#include <algorithm>
#include <cmath>

#include "base/error.hpp"
#include "base/numbers.hpp"
#include "core/ipca_kernels.hpp"
#include "core/preparation.hpp"

namespace mimic {

namespace {

using Eigen::Index;
using Eigen::MatrixXd;
using Eigen::VectorXd;

template <typename E>
struct Names {
  E value;
  const char* name;
};

constexpr Names<Method> kMethods[] = {{Method::new_training, "new-training"},
                                      {Method::nonincremental_online, "nonincremental-online"},
                                      {Method::incremental_online, "incremental-online"},
                                      {Method::nonincremental_offline, "nonincremental-offline"},
                                      {Method::incremental_offline, "incremental-offline"}};
constexpr Names<Solver> kSolvers[] = {
    {Solver::automatic, "auto"}, {Solver::exact, "exact"}, {Solver::truncated, "truncated"}};
constexpr Names<Criterion> kCriteria[] = {{Criterion::none, "none"},
                                          {Criterion::sample, "sample"},
                                          {Criterion::total, "total"},
                                          {Criterion::either, "either"}};
constexpr Names<ClassifyBy> kClassifyBy[] = {{ClassifyBy::class_mean, "class-mean"},
                                             {ClassifyBy::nearest_neighbour, "nearest-neighbour"},
                                             {ClassifyBy::warped_neighbour, "warped-neighbour"}};
constexpr Names<OnlineUpdate> kOnlineUpdates[] = {{OnlineUpdate::exact, "exact"},
                                                  {OnlineUpdate::reconstructed, "reconstructed"}};
constexpr Names<TotalForm> kTotalForms[] = {{TotalForm::squared, "squared"},
                                            {TotalForm::printed, "printed"}};

template <typename E, std::size_t N>
std::string name_of(const Names<E> (&table)[N], E v) {
  for (const auto& t : table)
    if (t.value == v) return t.name;
  return "?";
}

template <typename E, std::size_t N>
E parse_name(const Names<E> (&table)[N], std::string_view s, std::string_view what) {
  std::string accepted;
  for (const auto& t : table) {
    if (s == t.name) return t.value;
    accepted += accepted.empty() ? "" : ", ";
    accepted += t.name;
  }
  throw Error(std::string(what) + ": unknown value '" + std::string(s) + "' (expected one of " +
              accepted + ")");
}

// Makes each column's sign stable: the same direction as the previous basis' column when they
// clearly correspond, otherwise the entry of largest magnitude positive.
void stable_signs(MatrixXd& E, const MatrixXd& previous) {
  for (Index j = 0; j < E.cols(); ++j) {
    double dot = 0;
    if (j < previous.cols() && previous.rows() == E.rows()) dot = E.col(j).dot(previous.col(j));
    if (std::abs(dot) >= 0.5) {
      if (dot < 0) E.col(j) = -E.col(j);
      continue;
    }
    Index imax = 0;
    E.col(j).cwiseAbs().maxCoeff(&imax);
    if (E(imax, j) < 0) E.col(j) = -E.col(j);
  }
}

// Descending eigen-decomposition of a symmetric matrix (lower triangle read).
void symmetric_eigen(const MatrixXd& S, VectorXd& values, MatrixXd& vectors) {
  Eigen::SelfAdjointEigenSolver<MatrixXd> es(S);
  if (es.info() != Eigen::Success) throw Error("ipca: eigendecomposition did not converge");
  const Index n = S.rows();
  values.resize(n);
  vectors.resize(n, n);
  for (Index j = 0; j < n; ++j) {
    values(j) = es.eigenvalues()(n - 1 - j);
    vectors.col(j) = es.eigenvectors().col(n - 1 - j);
  }
}

}  // namespace

std::string to_string(Method v) { return name_of(kMethods, v); }
std::string to_string(Solver v) { return name_of(kSolvers, v); }
std::string to_string(Criterion v) { return name_of(kCriteria, v); }
std::string to_string(ClassifyBy v) { return name_of(kClassifyBy, v); }
std::string to_string(OnlineUpdate v) { return name_of(kOnlineUpdates, v); }
std::string to_string(TotalForm v) { return name_of(kTotalForms, v); }
Method parse_method(std::string_view s, std::string_view what) {
  return parse_name(kMethods, s, what);
}
Solver parse_solver(std::string_view s, std::string_view what) {
  return parse_name(kSolvers, s, what);
}
Criterion parse_criterion(std::string_view s, std::string_view what) {
  return parse_name(kCriteria, s, what);
}
ClassifyBy parse_classify_by(std::string_view s, std::string_view what) {
  return parse_name(kClassifyBy, s, what);
}
OnlineUpdate parse_online_update(std::string_view s, std::string_view what) {
  return parse_name(kOnlineUpdates, s, what);
}
TotalForm parse_total_form(std::string_view s, std::string_view what) {
  return parse_name(kTotalForms, s, what);
}

IncrementalPca::IncrementalPca(Config config) : cfg_(std::move(config)) {
  auto bad = [](const std::string& m) { throw Error("ipca: " + m); };
  if (cfg_.k < 1) bad("k must be at least 1 (got " + std::to_string(cfg_.k) + ")");
  if (cfg_.k > kMaxK) bad("k must be at most " + std::to_string(kMaxK));
  if (cfg_.k_max != 0 && cfg_.k_max < cfg_.k)
    bad("k-max (" + std::to_string(cfg_.k_max) + ") must be 0 or at least k (" +
        std::to_string(cfg_.k) + ")");
  if (!(cfg_.forgetting > 0.0 && cfg_.forgetting <= 1.0))
    bad("forgetting must be in (0, 1] (got " + general_text(cfg_.forgetting) + ")");
  auto check_threshold = [&](const Threshold& t, const char* what) {
    if (!(t.value >= 0.0) || !std::isfinite(t.value))
      bad(std::string(what) + " threshold must be finite and >= 0");
  };
  check_threshold(cfg_.sample_threshold, "sample");
  check_threshold(cfg_.total_threshold, "total");
  check_threshold(cfg_.unknown, "unknown");
  check_threshold(cfg_.unknown_distance, "unknown-distance");
  if (cfg_.extra_rank < 0 || cfg_.extra_rank > kMaxExtraRank)
    bad("extra-rank must be in [0, " + std::to_string(kMaxExtraRank) + "]");
  if (cfg_.block < 1 || cfg_.block > kMaxBlock)
    bad("block must be in [1, " + std::to_string(kMaxBlock) + "]");
  if (cfg_.reorthonormalise_every < 1) bad("reorthonormalise-every must be at least 1");
  if (cfg_.lazy_buffer < 1 || cfg_.lazy_buffer > kMaxLazyBuffer)
    bad("lazy-buffer must be in [1, " + std::to_string(kMaxLazyBuffer) + "]");
  if (cfg_.store_per_class > kMaxStorePerClass)
    bad("store-per-class must be at most " + std::to_string(kMaxStorePerClass));
  const bool neighbours = cfg_.classify_by == ClassifyBy::nearest_neighbour ||
                          cfg_.classify_by == ClassifyBy::warped_neighbour;
  if (neighbours && cfg_.store_per_class == 0 && !offline())
    bad(to_string(cfg_.classify_by) + " classification needs store-per-class > 0");
  if (cfg_.classify_by == ClassifyBy::warped_neighbour) {
    // (A spatio-temporal sample is one column: nothing to warp, the Frobenius nearest neighbour.)
    warp_radius(16, cfg_.warp.window);  // throws on a bad window
    if (!(cfg_.warp.velocity >= 0) || !std::isfinite(cfg_.warp.velocity))
      bad("warp-velocity must be finite and >= 0");
    if (!(cfg_.warp.displacement >= 0) || !std::isfinite(cfg_.warp.displacement))
      bad("warp-displacement must be finite and >= 0");
    if (!(cfg_.warp.mirror >= 0) || !std::isfinite(cfg_.warp.mirror))
      bad("warp-mirror must be finite and >= 0");
    if (cfg_.warp.shortlist_rows < 0 || cfg_.warp.shortlist_rows > kMaxK)
      bad("warp-shortlist-rows must be 0 (off) to " + std::to_string(kMaxK) + ", not " +
          std::to_string(cfg_.warp.shortlist_rows));
    if (cfg_.warp.shortlist_rows > 0 &&
        (cfg_.warp.shortlist_classes < 2 || cfg_.warp.shortlist_classes > kMaxShortlistClasses))
      bad("warp-shortlist-classes must be 2 to " + std::to_string(kMaxShortlistClasses) + ", not " +
          std::to_string(cfg_.warp.shortlist_classes));
  }
  const bool uses_total = cfg_.criterion == Criterion::total || cfg_.criterion == Criterion::either;
  if (!cfg_.keep_coefficients && !offline()) {
    if (neighbours || cfg_.store_per_class > 0)
      bad("a per-class store and nearest-neighbour classification need keep-coefficients");
    if (cfg_.method == Method::incremental_online && uses_total &&
        cfg_.total_form == TotalForm::squared && !reconstructed())
      bad("criterion 2 (total) of the incremental on-line method needs keep-coefficients");
  }
  if (cfg_.method == Method::incremental_online && uses_total &&
      cfg_.total_form == TotalForm::printed && cfg_.total_threshold.relative)
    bad("criterion 2 as printed (a sum of norms) has no relative form for the on-line methods, "
        "which keep no per-sample norms: give an absolute total threshold");
  if (cfg_.initial != 0 && cfg_.method != Method::new_training)
    bad("initial applies to the new-training method only");
  k_ = cfg_.k;
}

bool IncrementalPca::offline() const {
  return cfg_.method == Method::nonincremental_offline ||
         cfg_.method == Method::incremental_offline;
}

bool IncrementalPca::eager() const {
  if (cfg_.method == Method::incremental_online || cfg_.method == Method::incremental_offline)
    return true;
  // The paper's update truncates to k eigenpairs after every sample; the coefficients follow it.
  if (reconstructed()) return true;
  return !cfg_.lazy;
}

bool IncrementalPca::reconstructed() const {
  return cfg_.online_update == OnlineUpdate::reconstructed && !offline();
}

Index IncrementalPca::rank_cap() const {
  if (reconstructed()) return std::min<Index>(rows_, k_);
  return std::min<Index>(rows_, kmax_ + cfg_.extra_rank);
}

void IncrementalPca::set_layout(const Layout& layout) {
  if (rows_ != 0) {
    const Index want = cfg_.space == SampleSpace::kSpatial ? rows_ : rows_ / std::max<Index>(q_, 1);
    if (Index(layout.rows()) != want)
      throw Error("ipca: layout has " + std::to_string(layout.rows()) +
                  " rows (dims x markers) but the model has " + std::to_string(want));
  }
  layout_ = layout;
}

void IncrementalPca::set_preparation(const PrepareConfig& preparation) {
  if (q_ != 0 && Index(preparation.frames) != q_)
    throw Error("ipca: the preparation makes sequences of " + std::to_string(preparation.frames) +
                " frames but the model has learned sequences of " + std::to_string(q_));
  preparation_ = preparation;
}

void IncrementalPca::init_shape(Index rows, Index cols, Index q) {
  rows_ = rows;
  cols_ = cols;
  q_ = q;
  const Index d = rows_;
  Solver s = cfg_.solver;
  if (s == Solver::automatic) s = d <= 512 ? Solver::exact : Solver::truncated;
  // The paper's on-line update holds exactly k eigenpairs: the truncated factorisation with no rank
  // beyond k, updated one sample at a time.
  truncated_ = (s == Solver::truncated && !offline()) || reconstructed();
  // The default k on a layout smaller than it: the whole frame (an explicit k > d is refused
  // below).
  if (cfg_.k_at_most_dimension && cfg_.k > d) {
    cfg_.k = int(d);
    k_ = cfg_.k;
  }
  cfg_.k_at_most_dimension = false;
  kmax_ = cfg_.k_max != 0 ? cfg_.k_max : (truncated_ && !reconstructed() ? cfg_.k : int(d));
  if (cfg_.k > d)
    throw Error("ipca: k = " + std::to_string(cfg_.k) + " exceeds the dimension d = " +
                std::to_string(d) + " of the " + to_string(cfg_.space) + " scatter");
  kmax_ = std::min<int>(kmax_, int(d));
  mean_ = MatrixXd::Zero(rows_, cols_);
  if (truncated_) {
    U_.resize(rows_, 0);
    lam_.resize(0);
  } else {
    scatter_ = MatrixXd::Zero(rows_, rows_);
  }
  pending_.resize(rows_, Index(reconstructed() ? 1 : cfg_.block) * cols_);
  npending_ = 0;
  E_.resize(rows_, 0);
  mu_ = MatrixXd::Zero(rows_, cols_);
  chain_.A.resize(0, 0);
  chain_.B.resize(0, cols_);
  chain_.C.resize(rows_, 0);
  chain_.G = MatrixXd::Zero(rows_, cols_);
  chain_.w = 0;
  T_.resize(0, 0);
  t_.resize(0, cols_);
  store_identity_ = true;
}

Eigen::Map<const MatrixXd> IncrementalPca::work(const Sequence& seq) const {
  if (cfg_.space == SampleSpace::kSpatial)
    return Eigen::Map<const MatrixXd>(seq.X.data(), seq.X.rows(), seq.X.cols());
  return Eigen::Map<const MatrixXd>(seq.X.data(), seq.X.size(), 1);
}

void IncrementalPca::check(const Sequence& seq) const {
  if (seq.X.size() == 0) throw Error("ipca: empty sequence");
  if (rows_ != 0) {
    const Index r = cfg_.space == SampleSpace::kSpatial ? rows_ : rows_ / q_;
    if (seq.X.rows() != r || seq.X.cols() != q_)
      throw Error("ipca: sequence is " + std::to_string(seq.X.rows()) + " x " +
                  std::to_string(seq.X.cols()) + " (dims*markers x frames) but the model expects " +
                  std::to_string(r) + " x " + std::to_string(q_));
  } else if (!layout_.empty() && Index(layout_.rows()) != seq.X.rows()) {
    throw Error("ipca: sequence has " + std::to_string(seq.X.rows()) + " rows but the layout has " +
                std::to_string(layout_.rows()));
  }
  if (!seq.X.allFinite()) throw Error("ipca: sequence contains a non-finite value (NaN or inf)");
}

std::uint64_t IncrementalPca::next_random() {
  // splitmix64: small, fast, and its state is one integer saved in the model file.
  std::uint64_t z = (rng_ += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

int IncrementalPca::class_index(const std::string& label, bool create) {
  for (std::size_t i = 0; i < classes_.size(); ++i)
    if (classes_[i].label == label) return int(i);
  if (!create) return -1;
  ClassStats c;
  c.label = label;
  c.mean = MatrixXd::Zero(rows_, cols_);
  classes_.push_back(std::move(c));
  return int(classes_.size()) - 1;
}

void IncrementalPca::forget_classes() {
  const double f = cfg_.forgetting;
  if (f == 1.0) return;
  for (auto& c : classes_) {
    c.n *= f;
    c.trace *= f;
  }
}

// ---- eq. (7) chain ----------------------------------------------------------------------------

// a' = R a + s for every coefficient folded in, while the representation mean moves by
// shift = mu - mu' (so s = E'^T shift). Sufficient statistics follow linearly.
void IncrementalPca::transform_chain(Chain& c, const MatrixXd& R, const MatrixXd& s,
                                     const MatrixXd& shift) {
  MatrixXd RB = R * c.B;  // k' x cols
  MatrixXd A2 = R * c.A * R.transpose();
  MatrixXd RBs = RB * s.transpose();
  A2 += RBs + RBs.transpose();
  A2.noalias() += c.w * (s * s.transpose());
  MatrixXd C2 = (c.C + shift * c.B.transpose()) * R.transpose();
  MatrixXd Gs = c.G + c.w * shift;  // sum (X - mu') over the folded samples
  C2.noalias() += Gs * s.transpose();
  c.A = std::move(A2);
  c.B = RB + c.w * s;
  c.C = std::move(C2);
  c.G = std::move(Gs);
}

void IncrementalPca::add_to_chain(Chain& c, const MatrixXd& a, const MatrixXd& d, double w) {
  c.A.noalias() += w * (a * a.transpose());
  c.B += w * a;
  c.C.noalias() += w * (d * a.transpose());
  c.G += w * d;
  c.w += w;
}

// sum ||X - mu - E a||^2 = sum ||X - mu||^2 - 2 tr(E^T C) + tr(A), with q = sum ||X - mu||^2.
double IncrementalPca::chain_error(const Chain& c, const MatrixXd& E, double q) const {
  double cross = 0;
  for (Index j = 0; j < E.cols(); ++j) cross += E.col(j).dot(c.C.col(j));
  return std::max(0.0, q - 2.0 * cross + c.A.trace());
}

// ---- decompositions ---------------------------------------------------------------------------

void IncrementalPca::batch_scatter(MatrixXd& mean, MatrixXd& S, double& w) const {
  const double f = cfg_.forgetting;
  mean = MatrixXd::Zero(rows_, cols_);
  S = MatrixXd::Zero(rows_, rows_);
  w = 0;
  std::vector<double> weights(raw_.size());
  for (std::size_t i = 0; i < raw_.size(); ++i) {
    weights[i] = f == 1.0 ? 1.0 : std::pow(f, double(updates_ - 1 - raw_[i].step));
    w += weights[i];
    mean += weights[i] * raw_[i].X;
  }
  if (w <= 0) return;
  mean /= w;
  for (std::size_t i = 0; i < raw_.size(); ++i) {
    MatrixXd d = raw_[i].X - mean;
    S.selfadjointView<Eigen::Lower>().rankUpdate(d, weights[i]);
  }
}

double IncrementalPca::offline_total_error(const MatrixXd& E, const MatrixXd& mu) const {
  const double f = cfg_.forgetting;
  double total = 0;
  for (const auto& r : raw_) {
    const double wi = f == 1.0 ? 1.0 : std::pow(f, double(updates_ - 1 - r.step));
    MatrixXd d = r.X - mu;
    MatrixXd a = E.transpose() * d;
    total += wi * (d - E * a).squaredNorm();
  }
  return total;
}

void IncrementalPca::truncated_add(const MatrixXd& G) {
  const Index r0 = U_.cols();
  const Index rmax = rank_cap();
  MatrixXd P = U_.transpose() * G;
  MatrixXd H = G - U_ * P;
  MatrixXd P2 = U_.transpose() * H;  // second Gram-Schmidt pass keeps [U J] orthonormal
  H.noalias() -= U_ * P2;
  P += P2;
  const Index b = std::min<Index>(G.cols(), rows_ - r0);
  MatrixXd J(rows_, b), K(b, G.cols());
  if (b > 0 && b == G.cols()) {
    Eigen::HouseholderQR<MatrixXd> qr(H);
    J = qr.householderQ() * MatrixXd::Identity(rows_, b);
    K = J.transpose() * H;
  } else if (b > 0) {  // more new columns than free dimensions: pivot so J spans range(H)
    Eigen::ColPivHouseholderQR<MatrixXd> qr(H);
    J = qr.householderQ() * MatrixXd::Identity(rows_, b);
    K = J.transpose() * H;
  }
  const Index m = r0 + b;
  MatrixXd Z = MatrixXd::Zero(m, r0 + G.cols());
  for (Index i = 0; i < r0; ++i) Z(i, i) = std::sqrt(std::max(0.0, lam_(i)));
  Z.topRightCorner(r0, G.cols()) = P;
  Z.bottomRightCorner(b, G.cols()) = K;
  MatrixXd M = Z * Z.transpose();
  VectorXd vals;
  MatrixXd vecs;
  symmetric_eigen(M, vals, vecs);
  const double top = vals.size() > 0 ? std::max(vals(0), 0.0) : 0.0;
  Index rn = 0;
  while (rn < std::min(rmax, m) && vals(rn) > 1e-13 * top && vals(rn) > 0) ++rn;
  MatrixXd U2 = U_ * vecs.topLeftCorner(r0, rn);
  if (b > 0) U2.noalias() += J * vecs.bottomLeftCorner(b, rn);
  U_ = std::move(U2);
  lam_ = vals.head(rn);
  if (++flushes_ % std::uint64_t(cfg_.reorthonormalise_every) == 0) reorthonormalise();
}

void IncrementalPca::reorthonormalise() {
  if (U_.cols() == 0) return;
  Eigen::HouseholderQR<MatrixXd> qr(U_);
  const Index r = U_.cols();
  MatrixXd Q = qr.householderQ() * MatrixXd::Identity(rows_, r);
  MatrixXd Rm = qr.matrixQR().topRows(r).triangularView<Eigen::Upper>();
  MatrixXd M = Rm * lam_.asDiagonal() * Rm.transpose();
  VectorXd vals;
  MatrixXd vecs;
  symmetric_eigen(M, vals, vecs);
  U_ = Q * vecs;
  lam_ = vals.cwiseMax(0.0);
}

// Folds the pending Welford columns g_j = sqrt(c_j) (x_j - m_{j-1}) into the scatter:
// S <- scale S + sum g_j g_j^T, exactly the sequential eq. (3) updates (forgetting included).
void IncrementalPca::flush_pending() {
  if (offline()) return;
  if (pending_scale_ != 1.0) {
    if (truncated_)
      lam_ *= pending_scale_;
    else
      scatter_.triangularView<Eigen::Lower>() *= pending_scale_;
    pending_scale_ = 1.0;
  }
  if (npending_ == 0) return;
  if (truncated_)
    truncated_add(pending_.leftCols(npending_));
  else
    detail::syrk_lower(scatter_.data(), long(scatter_.outerStride()), pending_.data(),
                       long(pending_.outerStride()), long(rows_), long(npending_));
  npending_ = 0;
}

void IncrementalPca::decompose() {
  if (!dirty_) return;
  MatrixXd previous = std::move(evecs_);
  if (offline()) {
    MatrixXd m, S;
    double w = 0;
    batch_scatter(m, S, w);
    symmetric_eigen(S, evals_, evecs_);
    stable_signs(evecs_, previous);
    E_ = evecs_.leftCols(k_);
    mu_ = std::move(m);
    have_basis_ = true;
    dirty_ = false;
    return;
  } else if (truncated_) {
    flush_pending();
    evecs_ = U_;
    evals_ = lam_;
    if (evecs_.cols() < k_) {  // fewer directions than k so far: complete with an orthonormal basis
      const Index r = evecs_.cols();
      MatrixXd M(rows_, r + k_);
      M << evecs_, MatrixXd::Identity(rows_, k_);
      Eigen::HouseholderQR<MatrixXd> qr(M);
      MatrixXd Q = qr.householderQ() * MatrixXd::Identity(rows_, k_);
      MatrixXd E(rows_, k_);
      E << evecs_, Q.rightCols(k_ - r);
      evecs_ = std::move(E);
      VectorXd v = VectorXd::Zero(k_);
      v.head(r) = evals_;
      evals_ = std::move(v);
    }
  } else {
    flush_pending();
    symmetric_eigen(scatter_, evals_, evecs_);
  }
  stable_signs(evecs_, previous);
  dirty_ = false;
}

void IncrementalPca::align_signs(MatrixXd& E, const MatrixXd& previous) const {
  stable_signs(E, previous);
}

void IncrementalPca::flush_store() {
  if (store_identity_) return;
  for (auto& c : classes_)
    for (auto& a : c.store)
      if (a.size() != 0) a = T_ * a + t_;
  T_ = MatrixXd::Identity(k_, k_);
  t_ = MatrixXd::Zero(k_, cols_);
  store_identity_ = true;
}

void IncrementalPca::refresh() {
  if (rows_ == 0) return;
  if (offline()) {
    decompose();
    if (E_.cols() != k_) E_ = evecs_.leftCols(k_);
    return;
  }
  if (!dirty_ && buffer_.empty() && (frozen_ || E_.cols() == k_)) return;
  if (!cfg_.keep_coefficients) {
    if (!frozen_) {
      decompose();
      E_ = evecs_.leftCols(k_);
      mu_ = mean_;
    }
    have_basis_ = true;
    return;
  }
  MatrixXd E2, mu2;
  if (frozen_) {
    E2 = E_;
    mu2 = mu_;
  } else {
    decompose();
    E2 = evecs_.leftCols(k_);
    mu2 = mean_;
  }
  if (!frozen_) {
    MatrixXd R = E2.transpose() * E_;
    MatrixXd shift = mu_ - mu2;
    MatrixXd s = E2.transpose() * shift;
    transform_chain(chain_, R, s, shift);
    // The stores follow the same transform lazily: a_now = T a_stored + t.
    if (store_identity_) {
      T_ = R;
      t_ = s;
    } else {
      t_ = R * t_ + s;
      T_ = R * T_;
    }
    store_identity_ = false;
  }
  E_ = std::move(E2);
  mu_ = std::move(mu2);
  have_basis_ = true;
  bool stores = false;
  for (const auto& b : buffer_) stores = stores || b.slot >= 0;
  if (stores) flush_store();
  if (buffer_.empty()) return;
  // The buffered samples get eq. (7)'s second line, a = E'^T (X - m'), all in one product.
  const Index nb = Index(buffer_.size());
  MatrixXd D(rows_, nb * cols_);
  for (Index j = 0; j < nb; ++j) D.middleCols(j * cols_, cols_) = buffer_[std::size_t(j)].X - mu_;
  const MatrixXd Aall = E_.transpose() * D;
  const bool unit = cfg_.forgetting == 1.0;  // all weights are 1
  MatrixXd Dw, Aw;
  if (!unit) {
    Dw = D;
    Aw = Aall;
    for (Index j = 0; j < nb; ++j) {
      const double w = buffer_[std::size_t(j)].weight;
      Dw.middleCols(j * cols_, cols_) *= w;
      Aw.middleCols(j * cols_, cols_) *= w;
    }
  }
  const MatrixXd& Dr = unit ? D : Dw;
  const MatrixXd& Ar = unit ? Aall : Aw;
  chain_.A.noalias() += Ar * Aall.transpose();
  chain_.C.noalias() += Dr * Aall.transpose();
  for (Index j = 0; j < nb; ++j) {
    auto& b = buffer_[std::size_t(j)];
    chain_.B += Ar.middleCols(j * cols_, cols_);
    chain_.G += Dr.middleCols(j * cols_, cols_);
    chain_.w += b.weight;
    if (b.slot >= 0) {
      auto& st = classes_[std::size_t(b.cls)].store;
      if (std::size_t(b.slot) >= st.size()) st.resize(std::size_t(b.slot) + 1);
      st[std::size_t(b.slot)] = Aall.middleCols(j * cols_, cols_);
    }
  }
  buffer_.clear();
}

// ---- learning ---------------------------------------------------------------------------------

UpdateResult IncrementalPca::update(const Sequence& seq) {
  check(seq);
  if (rows_ == 0) {
    if (cfg_.space == SampleSpace::kSpatial)
      init_shape(seq.X.rows(), seq.X.cols(), seq.X.cols());
    else
      init_shape(seq.X.size(), 1, seq.X.cols());
  }
  const auto X = work(seq);
  const double f = cfg_.forgetting;
  const bool incremental =
      cfg_.method == Method::incremental_online || cfg_.method == Method::incremental_offline;
  const std::size_t grow_after = cfg_.grow_after != 0 ? cfg_.grow_after : std::size_t(k_);
  // The paper's rule: the criteria apply once more than k samples were learned.
  const bool judge = incremental && cfg_.criterion != Criterion::none && k_ < kmax_ &&
                     updates_ > grow_after && have_basis_;
  const std::uint64_t index = updates_;
  UpdateResult res;
  // Criterion 1: the new sample in the old subspace (eager: E_ is the eigenbasis of the old S).
  double e1 = 0, e1rel = 0;
  if (judge) {
    MatrixXd d = X - mu_;
    MatrixXd a = E_.transpose() * d;
    e1 = (d - E_ * a).squaredNorm();
    const double dn = d.squaredNorm();
    e1rel = dn > 0 ? e1 / dn : 0.0;
  }
  res.sample_error = e1;
  // Global statistics, centred (Welford) form with forgetting.
  const double w_old = f * w_;
  const MatrixXd& mu_before = mu_;  // refresh() below is what moves it
  if (!offline()) {
    // Eq. (1) and (3) in Welford form; the rank-cols term joins the pending block.
    if (f != 1.0) {
      pending_.leftCols(npending_) *= std::sqrt(f);
      pending_scale_ *= f;
    }
    if (npending_ + cols_ > pending_.cols()) flush_pending();
    auto V = pending_.middleCols(npending_, cols_);
    V = X - mean_;
    const double c = w_old / (w_old + 1.0);
    mean_ += V / (w_old + 1.0);
    trace_ = f * trace_ + c * V.squaredNorm();
    V *= std::sqrt(c);
    npending_ += int(cols_);
  } else {
    MatrixXd V = X - mean_;
    const double c = w_old / (w_old + 1.0);
    mean_ += V / (w_old + 1.0);
    trace_ = f * trace_ + c * V.squaredNorm();
  }
  w_ = w_old + 1.0;
  ++updates_;
  dirty_ = true;
  // Class statistics (Chan's form per class).
  int cls = -1;
  forget_classes();
  if (!seq.label.empty()) {
    cls = class_index(seq.label, true);
    auto& c = classes_[std::size_t(cls)];
    const double n0 = c.n;
    MatrixXd V = X - c.mean;
    c.mean += V / (n0 + 1.0);
    c.trace += n0 / (n0 + 1.0) * V.squaredNorm();
    c.n = n0 + 1.0;
    c.seen += 1;
  }
  // Chain weights decay with everything else.
  const bool chain = !offline() && cfg_.keep_coefficients;
  if (f != 1.0 && chain) {
    chain_.A *= f;
    chain_.B *= f;
    chain_.C *= f;
    chain_.G *= f;
    chain_.w *= f;
    for (auto& b : buffer_) b.weight *= f;
  }
  if (offline()) raw_.push_back(RawSample{MatrixXd(X), cls, index});
  // Criterion 2: all n + 1 samples in the old subspace (core/ipca_criteria.cpp).
  double e2 = 0, e2rel = 0;
  if (judge && (cfg_.criterion == Criterion::total || cfg_.criterion == Criterion::either)) {
    const auto [value, denominator] = total_criterion(X, mu_before);
    e2 = value;
    e2rel = denominator > 0 ? value / denominator : 0.0;
  }
  res.total_error = e2;
  if (judge) {
    const double v1 = cfg_.sample_threshold.relative ? e1rel : e1;
    const double v2 = cfg_.total_threshold.relative ? e2rel : e2;
    const bool by1 = (cfg_.criterion == Criterion::sample || cfg_.criterion == Criterion::either) &&
                     v1 > cfg_.sample_threshold.value;
    const bool by2 = (cfg_.criterion == Criterion::total || cfg_.criterion == Criterion::either) &&
                     v2 > cfg_.total_threshold.value;
    if (by1 || by2) {
      GrowthEvent ev;
      ev.update = index;
      ev.k_before = k_;
      ev.k_after = k_ + 1;
      ev.by_sample = by1;
      ev.by_total = by2;
      ev.sample_error = v1;
      ev.total_error = v2;
      ++k_;
      growth_.push_back(ev);
      res.grew = true;
      res.growth = ev;
    }
  }
  // Bounded per-class store: reservoir sampling (uniform over the class's sequences) without
  // forgetting, the most recent ones with forgetting.
  const std::int64_t slot = store_slot(cls);
  if (chain) {
    buffer_.push_back(Buffered{MatrixXd(X), cls, slot, 1.0});
    if (eager() || buffer_.size() >= cfg_.lazy_buffer) refresh();
  } else if (eager()) {
    refresh();
  }
  if (cfg_.method == Method::new_training && !frozen_ && cfg_.initial != 0 &&
      updates_ == cfg_.initial)
    freeze();
  res.k = k_;
  if (res.growth && on_growth_) on_growth_(*res.growth);
  return res;
}

std::int64_t IncrementalPca::store_slot(int cls) {
  if (cls < 0 || cfg_.store_per_class == 0 || offline()) return -1;
  auto& c = classes_[std::size_t(cls)];
  const std::size_t cap = cfg_.store_per_class;
  if (cfg_.forgetting != 1.0) {
    const auto slot = std::int64_t(c.next % cap);
    c.next += 1;
    return slot;
  }
  if (c.seen <= cap) return std::int64_t(c.seen - 1);
  const std::uint64_t j = next_random() % c.seen;
  return j < cap ? std::int64_t(j) : -1;
}

void IncrementalPca::freeze() {
  if (cfg_.method != Method::new_training)
    throw Error("ipca: freeze() applies to the new-training method only (this model is " +
                to_string(cfg_.method) + ")");
  if (rows_ == 0) throw Error("ipca: cannot freeze an empty model");
  refresh();
  frozen_ = true;
}

// ---- reading ----------------------------------------------------------------------------------

MatrixXd IncrementalPca::basis() {
  refresh();
  return E_;
}

const MatrixXd& IncrementalPca::representation_mean() {
  refresh();
  return mu_;
}

VectorXd IncrementalPca::eigenvalues() {
  if (rows_ == 0) return {};
  decompose();
  return evals_;
}

MatrixXd IncrementalPca::scatter() const {
  if (rows_ == 0) return {};
  if (offline()) {
    MatrixXd m, S;
    double w = 0;
    batch_scatter(m, S, w);
    return S.selfadjointView<Eigen::Lower>();
  }
  MatrixXd S;
  if (!truncated_)
    S = pending_scale_ * MatrixXd(scatter_.selfadjointView<Eigen::Lower>());
  else
    S = U_ * (pending_scale_ * lam_).asDiagonal() * U_.transpose();
  if (npending_ > 0)
    S.noalias() += pending_.leftCols(npending_) * pending_.leftCols(npending_).transpose();
  return S;
}

MatrixXd IncrementalPca::coefficients(const Sequence& seq) {
  check(seq);
  if (rows_ == 0) throw Error("ipca: the model has learned nothing yet");
  refresh();
  return E_.transpose() * (work(seq) - mu_);
}

double IncrementalPca::reconstruction_error(const Sequence& seq) {
  check(seq);
  if (rows_ == 0) throw Error("ipca: the model has learned nothing yet");
  refresh();
  MatrixXd d = work(seq) - mu_;
  return (d - E_ * (E_.transpose() * d)).squaredNorm();
}

double IncrementalPca::optimal_reconstruction_error(int k) {
  if (rows_ == 0) return 0.0;
  if (k < 0) throw Error("ipca: k must be >= 0");
  decompose();
  const Index kk = std::min<Index>(k, evals_.size());
  if (!truncated_) {
    double tail = 0;
    for (Index j = kk; j < evals_.size(); ++j) tail += std::max(0.0, evals_(j));
    return tail;
  }
  return std::max(0.0, trace_ - evals_.head(kk).sum());
}

double IncrementalPca::method_reconstruction_error() {
  if (rows_ == 0) return 0.0;
  refresh();
  if (offline()) return offline_total_error(E_, mu_);
  const double q = trace_ + w_ * (mean_ - mu_).squaredNorm();
  if (cfg_.keep_coefficients) return chain_error(chain_, E_, q);
  // Without coefficients every sample is its exact projection: tr(P S P) + n ||P (m - mu)||^2.
  flush_pending();
  double captured = 0;
  if (!truncated_) {
    captured = (E_.transpose() * scatter_.selfadjointView<Eigen::Lower>() * E_).trace();
  } else {
    const MatrixXd UE = U_.transpose() * E_;
    captured = (UE.transpose() * lam_.asDiagonal() * UE).trace();
  }
  const MatrixXd dm = mean_ - mu_;
  const MatrixXd pdm = dm - E_ * (E_.transpose() * dm);
  return std::max(0.0, trace_ - captured + w_ * pdm.squaredNorm());
}

std::vector<ClassSummary> IncrementalPca::classes() const {
  std::vector<ClassSummary> out;
  for (std::size_t i = 0; i < classes_.size(); ++i) {
    const auto& c = classes_[i];
    std::size_t stored = c.store.size();
    if (offline()) {
      stored = 0;
      for (const auto& r : raw_) stored += r.cls == int(i);
    }
    out.push_back(ClassSummary{c.label, c.n, c.mean, c.trace, stored});
  }
  return out;
}

std::vector<MatrixXd> IncrementalPca::stored_coefficients(std::string_view label) {
  refresh();
  std::vector<MatrixXd> out;
  const int ci = class_index(std::string(label), false);
  if (ci < 0) return out;
  if (offline()) {
    for (const auto& r : raw_)
      if (r.cls == ci) out.push_back(E_.transpose() * (r.X - mu_));
    return out;
  }
  flush_store();
  return classes_[std::size_t(ci)].store;
}

Classification IncrementalPca::classify(const Sequence& seq) {
  check(seq);
  Classification out;
  if (rows_ == 0) return out;
  refresh();
  const MatrixXd d = work(seq) - mu_;
  const MatrixXd a = E_.transpose() * d;
  out.recon_error = (d - E_ * a).squaredNorm();
  const double residual = w_ > 0 ? method_reconstruction_error() / w_ : 0.0;
  const double floor = 1e-12 * (w_ > 0 ? trace_ / w_ : 0.0) + 1e-300;
  out.recon_error_relative = out.recon_error / std::max(residual, floor);
  std::vector<std::pair<double, std::size_t>> dist;
  const bool nn = cfg_.classify_by == ClassifyBy::nearest_neighbour;
  const bool warped = cfg_.classify_by == ClassifyBy::warped_neighbour;
  if (warped) dist = warped_distances(seq, &out.mirrored);
  if (nn && !offline()) flush_store();
  for (std::size_t i = 0; i < classes_.size() && !warped; ++i) {
    const auto& c = classes_[i];
    if (c.n <= 0) continue;
    double best = std::numeric_limits<double>::infinity();
    bool any = false;
    if (nn) {
      if (offline()) {
        for (const auto& r : raw_)
          if (r.cls == int(i)) {
            best = std::min(best, (a - E_.transpose() * (r.X - mu_)).norm());
            any = true;
          }
      } else {
        for (const auto& s : c.store)
          if (s.rows() == a.rows()) {
            best = std::min(best, (a - s).norm());
            any = true;
          }
      }
    }
    if (!any) best = (a - E_.transpose() * (c.mean - mu_)).norm();
    dist.emplace_back(best, i);
  }
  if (dist.empty()) return out;
  std::sort(dist.begin(), dist.end());
  out.label = classes_[dist[0].second].label;
  out.distance = dist[0].first;
  if (dist.size() > 1) {
    out.runner_up = classes_[dist[1].second].label;
    out.margin = dist[1].first - dist[0].first;
  } else {
    out.margin = std::numeric_limits<double>::infinity();
  }
  double pooled_trace = 0, pooled_n = 0;
  for (const auto& c : classes_) {
    pooled_trace += c.trace;
    pooled_n += c.n;
  }
  // The reference of unknown_distance (relative form): the pooled within-class spread
  // sqrt(2 sum_c trace_c / sum_c n_c), never below the between-class spread
  // sqrt(2 sum_c n_c |m_c - m|^2 / sum_c n_c) (m: the mean of all learned samples' class means).
  // A training set of few performers (one subject's repetitions, rendered takes of one figure)
  // has a small within-class spread that says little about another performance, and flagged
  // known behaviours unknown (MSR Action3D, one training subject: 13% of the other subjects'
  // sequences, against 2.6% with four); the floor was chosen on the training subjects only
  // (docs/evaluation.md, "Unknowns and the reference spread").
  double spread = pooled_n > 0 ? std::sqrt(2.0 * pooled_trace / pooled_n) : 0.0;
  if (pooled_n > 0) {
    MatrixXd grand = MatrixXd::Zero(mean_.rows(), mean_.cols());
    for (const auto& c : classes_)
      if (c.n > 0) grand += c.n * c.mean;
    grand /= pooled_n;
    double between = 0;
    for (const auto& c : classes_)
      if (c.n > 0) between += c.n * (c.mean - grand).squaredNorm();
    spread = std::max(spread, std::sqrt(2.0 * between / pooled_n));
  }
  out.distance_relative = out.distance / std::max(spread, 1e-300);
  bool unknown = false;
  if (cfg_.unknown.value > 0) {
    const double v = cfg_.unknown.relative ? out.recon_error_relative : out.recon_error;
    unknown = v > cfg_.unknown.value;
  }
  if (cfg_.unknown_distance.value > 0) {
    const double v = cfg_.unknown_distance.relative ? out.distance_relative : out.distance;
    unknown = unknown || v > cfg_.unknown_distance.value;
  }
  out.unknown = unknown;
  return out;
}

SelfTrainResult IncrementalPca::self_train(const Sequence& seq, const Gate& gate) {
  SelfTrainResult r;
  r.classification = classify(seq);
  const auto& c = r.classification;
  if (c.label.empty() || c.unknown) return r;
  if (c.margin < gate.min_margin) return r;
  if (std::isfinite(c.margin) && c.distance + c.margin > 0 &&
      c.margin / (c.distance + c.margin) < gate.min_relative_margin)
    return r;
  if (c.distance > gate.max_distance) return r;
  Sequence labelled = seq;
  labelled.label = c.label;
  r.update = update(labelled);
  r.accepted = true;
  return r;
}

// ---- merge ------------------------------------------------------------------------------------

IncrementalPca IncrementalPca::merge(const IncrementalPca& a_in, const IncrementalPca& b_in) {
  IncrementalPca a = a_in, b = b_in;
  if (a.rows_ == 0) return b;
  if (b.rows_ == 0) return a;
  auto refuse = [](const std::string& m) { throw Error("model merge: " + m); };
  if (a.cfg_.space != b.cfg_.space)
    refuse("sample spaces differ (" + to_string(a.cfg_.space) + " vs " + to_string(b.cfg_.space) +
           ")");
  if (a.rows_ != b.rows_ || a.cols_ != b.cols_ || a.q_ != b.q_)
    refuse("shapes differ (" + std::to_string(a.rows_) + "x" + std::to_string(a.cols_) + " vs " +
           std::to_string(b.rows_) + "x" + std::to_string(b.cols_) + ")");
  if (a.cfg_.method != b.cfg_.method)
    refuse("methods differ (" + to_string(a.cfg_.method) + " vs " + to_string(b.cfg_.method) + ")");
  if (a.truncated_ != b.truncated_)
    refuse("one model uses the exact solver, the other the truncated one");
  if (a.frozen_ || b.frozen_)
    refuse(
        "a new-training model with a frozen eigenspace cannot be merged (the two frozen "
        "eigenspaces differ)");
  if (!a.layout_.empty() && !b.layout_.empty() && !(a.layout_ == b.layout_))
    refuse("layouts differ");
  if (a.cfg_.forgetting != b.cfg_.forgetting) refuse("forgetting factors differ");
  if (a.preparation_ && b.preparation_ && !same_preparation(*a.preparation_, *b.preparation_)) {
    // preparation_differences' lines start with the seqbuffer property ("normalise: the model was
    // trained with ..., the stream has ..."); two models have no stream, so only the names are
    // used.
    std::string which;
    for (const std::string& d : preparation_differences(*a.preparation_, *b.preparation_))
      which += (which.empty() ? "" : ", ") + d.substr(0, d.find(':'));
    refuse("the models were trained on sequences prepared differently (" + which + ": " +
           describe(*a.preparation_) + " vs " + describe(*b.preparation_) + ")");
  }
  if (a.reconstructed() != b.reconstructed())
    refuse("on-line updates differ (" + to_string(a.cfg_.online_update) + " vs " +
           to_string(b.cfg_.online_update) + ")");
  a.refresh();
  b.refresh();
  a.flush_store();
  b.flush_store();
  a.flush_pending();
  b.flush_pending();
  IncrementalPca m = a;
  if (m.layout_.empty()) m.layout_ = b.layout_;
  if (!m.preparation_) m.preparation_ = b.preparation_;
  const double wa = a.w_, wb = b.w_, w = wa + wb;
  const MatrixXd delta = a.mean_ - b.mean_;
  const double c = w > 0 ? wa * wb / w : 0.0;
  m.w_ = w;
  m.updates_ = a.updates_ + b.updates_;
  m.mean_ = w > 0 ? MatrixXd((wa * a.mean_ + wb * b.mean_) / w) : a.mean_;
  m.trace_ = a.trace_ + b.trace_ + c * delta.squaredNorm();
  m.k_ = std::max(a.k_, b.k_);  // before the factors are combined: the paper's update keeps k
  m.kmax_ = std::max(a.kmax_, b.kmax_);
  if (!m.truncated_) {
    m.scatter_ = a.scatter_ + b.scatter_;
    m.scatter_.selfadjointView<Eigen::Lower>().rankUpdate(delta, c);
  } else {
    MatrixXd G(m.rows_, b.U_.cols() + delta.cols());
    G << b.U_ * b.lam_.cwiseMax(0.0).cwiseSqrt().asDiagonal(), std::sqrt(c) * delta;
    m.truncated_add(G);
  }
  m.growth_.insert(m.growth_.end(), b.growth_.begin(), b.growth_.end());
  // Class statistics.
  for (const auto& cb : b.classes_) {
    const int ci = m.class_index(cb.label, true);
    auto& cm = m.classes_[std::size_t(ci)];
    const double na = cm.n, nb = cb.n, n = na + nb;
    const MatrixXd dc = cm.mean - cb.mean;
    if (n > 0) {
      cm.trace = cm.trace + cb.trace + na * nb / n * dc.squaredNorm();
      cm.mean = (na * cm.mean + nb * cb.mean) / n;
    }
    cm.n = n;
    cm.seen += cb.seen;
  }
  // Raw samples (off-line): b's steps re-based so that ages are kept.
  if (m.offline()) {
    for (auto& r : m.raw_) r.step += b.updates_;
    for (const auto& r : b.raw_) {
      int ci = -1;
      if (r.cls >= 0) ci = m.class_index(b.classes_[std::size_t(r.cls)].label, false);
      m.raw_.push_back(RawSample{r.X, ci, r.step + a.updates_});
    }
  }
  m.dirty_ = true;
  if (m.offline()) {
    m.refresh();
    return m;
  }
  m.decompose();
  const MatrixXd E = m.evecs_.leftCols(m.k_);
  if (!m.cfg_.keep_coefficients) {
    m.E_ = E;
    m.mu_ = m.mean_;
    m.have_basis_ = true;
    return m;
  }
  // Eq. (7) for both chains and stores onto the merged eigenspace.
  auto carry = [&](const IncrementalPca& src, Chain& ch, std::vector<ClassStats>& cls_out) {
    MatrixXd R = E.transpose() * src.E_;
    MatrixXd shift = src.mu_ - m.mean_;
    MatrixXd s = E.transpose() * shift;
    ch = src.chain_;
    transform_chain(ch, R, s, shift);
    for (const auto& cs : src.classes_) {
      const int ci = m.class_index(cs.label, true);
      auto& dst = cls_out[std::size_t(ci)].store;
      for (const auto& st : cs.store) dst.push_back(R * st + s);
    }
  };
  std::vector<ClassStats> stores = m.classes_;
  for (auto& cs : stores) cs.store.clear();
  Chain ca, cb;
  carry(a, ca, stores);
  carry(b, cb, stores);
  m.chain_.A = ca.A + cb.A;
  m.chain_.B = ca.B + cb.B;
  m.chain_.C = ca.C + cb.C;
  m.chain_.G = ca.G + cb.G;
  m.chain_.w = ca.w + cb.w;
  const std::size_t cap = m.cfg_.store_per_class;
  for (std::size_t i = 0; i < m.classes_.size(); ++i) {
    auto& st = stores[i].store;
    if (cap > 0 && st.size() > cap) {  // keep a uniform random subset
      for (std::size_t j = 0; j < cap; ++j) {
        const std::size_t pick = j + std::size_t(m.next_random() % (st.size() - j));
        std::swap(st[j], st[pick]);
      }
      st.resize(cap);
    }
    m.classes_[i].store = std::move(st);
    m.classes_[i].next = m.classes_[i].store.size();
  }
  m.E_ = E;
  m.mu_ = m.mean_;
  m.have_basis_ = true;
  m.T_ = MatrixXd::Identity(m.k_, m.k_);
  m.t_ = MatrixXd::Zero(m.k_, m.cols_);
  m.store_identity_ = true;
  m.buffer_.clear();
  return m;
}

}  // namespace mimic
