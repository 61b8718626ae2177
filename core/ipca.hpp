// On-line learning of eigen behaviours: incremental PCA of behaviour sequences (paper section 4.2),
// the five methods of section 5, classification in the eigenspace, self-training, forgetting,
// model files and exact merging. See docs/learning.md for how it works and what "exact" means.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <limits>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "base/container.hpp"
#include "base/read_file.hpp"
#include "core/classifier.hpp"
#include "core/markers.hpp"
#include "core/resample.hpp"
#include "core/sample_space.hpp"

namespace mimic {

// The sample space (how a sequence X_i is seen) is core/sample_space.hpp's SampleSpace.

// The five methods compared in the paper's section 5.
enum class Method {
  new_training,            // eigenspace frozen after initial training; new data only placed in it
  nonincremental_online,   // eqs. (1)-(3), (7) with k fixed
  incremental_online,      // eqs. (1)-(3), (7) with k grown by criterion 1 or 2
  nonincremental_offline,  // batch PCA over all raw samples (kept), k fixed
  incremental_offline,     // batch PCA over all raw samples (kept), k grown by criterion 1 or 2
};

// How the scatter is held and decomposed.
enum class Solver {
  automatic,  // exact when d <= 512, truncated otherwise
  exact,      // full d x d scatter in centred form; symmetric eigendecomposition when read
  truncated,  // truncated incremental SVD (Brand 2002; Ross et al. 2008) of rank k_max + extra
};

// When the incremental methods grow k to k + 1.
enum class Criterion {
  none,
  sample,  // criterion 1: the new sample's reconstruction error in the old subspace
  total,   // criterion 2: the summed reconstruction error of all n + 1 samples
  either,  // criterion 1 or criterion 2
};

// How the on-line methods (new training before its freeze, non-incremental and incremental on-line)
// update their eigenspace. docs/learning.md, "Two on-line modes", says which is which and why.
enum class OnlineUpdate {
  // The exact d x d scatter in centred form (eqs. (1) and (3)): the eigenspace equals batch PCA of
  // all samples seen, to rounding. The default: it is the better eigenspace.
  exact,
  // The paper's (section 5): the eigenspace is updated from the new sample and the reconstructions
  // E a_i + m of the old ones (Hall, Marshall & Martin 1998): S' = E diag(lambda) E^T +
  // n/(n+1) (X - m)(X - m)^T, of which the k leading eigenpairs are kept. Only the eigenspace
  // (k eigenvectors and eigenvalues), the mean and the per-class statistics carry the past.
  reconstructed,
};

// The form of criterion 2.
enum class TotalForm {
  // Sum of squared reconstruction errors of all n + 1 samples in the old subspace about the new
  // mean; relative form divided by trace(S').
  squared,
  // As printed: sum of the norms ||X_i - X'_i(n)||, X'_i(n) = E a_i(n) + m with the old mean m
  // (eq. (4)); relative form divided by sum ||X_i - m|| (off-line methods only: the on-line
  // methods keep no per-sample norms, so they take an absolute threshold).
  printed,
};

enum class ClassifyBy {
  class_mean,         // nearest class mean of the coefficients
  nearest_neighbour,  // nearest stored sample of a class (bounded store, store_per_class)
  warped_neighbour,  // nearest stored sample under time warping (core/classifier.hpp, Config::warp)
};

// A threshold in absolute form (squared Frobenius norm, the units of the data squared) or relative
// form (a fraction of the corresponding total: the sample's own squared distance from the mean for
// criterion 1, the trace of the scatter for criterion 2).
struct Threshold {
  double value = 0.05;
  bool relative = true;
};

struct Config {
  SampleSpace space = SampleSpace::kSpatial;
  Method method = Method::nonincremental_online;
  int k = 8;      // eigen behaviours used (the initial k for the incremental methods)
  int k_max = 0;  // ceiling for growth; 0 means d (exact solver) or k (truncated solver)
  // k is the default (core/defaults.hpp), not chosen by the user: where the dimension d is known
  // (the first sequence), k becomes min(k, d) and is recorded so; an explicit k > d is refused.
  bool k_at_most_dimension = false;
  Criterion criterion = Criterion::sample;
  Threshold sample_threshold{0.05, true};  // criterion 1
  Threshold total_threshold{0.05, true};   // criterion 2
  TotalForm total_form = TotalForm::squared;
  // On-line methods: exact scatter (default) or the paper's update from reconstructions.
  OnlineUpdate online_update = OnlineUpdate::exact;
  double forgetting = 1.0;          // in (0, 1]: old statistics are multiplied by it at each update
  std::size_t store_per_class = 0;  // samples kept per class for nearest-neighbour (0: none)
  ClassifyBy classify_by = ClassifyBy::class_mean;
  WarpConfig warp;  // warped_neighbour: band, velocity features, mirrored matches
  // warped_neighbour also: "unknown" when the distance to the nearest class exceeds this many times
  // the reference spread (relative form; absolute: in distance units): the pooled within-class
  // spread sqrt(2 sum_c trace_c / sum_c n_c), at least the between-class spread
  // sqrt(2 sum_c n_c |m_c - m|^2 / sum_c n_c) (docs/evaluation.md, session 6). 0 disables.
  Threshold unknown_distance{0.0, true};
  // "unknown" when the reconstruction error exceeds this: relative form = times the mean
  // reconstruction error of the samples learned so far; absolute = squared norm. 0 disables.
  Threshold unknown{10.0, true};
  Solver solver = Solver::automatic;
  int extra_rank = 8;  // truncated solver: rank kept beyond k_max
  int block = 8;       // sequences whose scatter updates are folded into one (rank-block) update
  int reorthonormalise_every =
      256;  // truncated solver: low-rank updates between re-orthonormalisations
  // Non-incremental on-line and new training: decompose only when the eigenspace is read
  // (classify, basis, save, ...) instead of after every update. Incremental and off-line methods
  // always decompose after every update (their growth criterion needs the old subspace).
  bool lazy = true;
  // On-line methods: keep the eq. (7) coefficients of the old samples (as per-class stores and
  // sufficient statistics), needed by method_reconstruction_error() (the paper's on-line error),
  // the nearest-neighbour store and criterion 2. Without them an update is only the exact
  // centred scatter update, and the eigenspace is decomposed when read.
  bool keep_coefficients = true;
  std::size_t initial =
      0;  // new training: freeze the eigenspace after this many updates (0: freeze())
  // Growth criteria are evaluated only once more than this many sequences were learned before the
  // new one (0: more than k, the paper's rule), so that the old subspace is one the data
  // determined.
  std::size_t grow_after = 0;
  std::size_t lazy_buffer = 64;  // lazy mode: sequences learned between decompositions at most
};

struct GrowthEvent {
  std::uint64_t update = 0;  // index of the update (0-based) that caused it
  int k_before = 0;
  int k_after = 0;
  bool by_sample = false;   // criterion 1 held
  bool by_total = false;    // criterion 2 held
  double sample_error = 0;  // criterion 1's value (relative or absolute, as configured)
  double total_error = 0;   // criterion 2's value
};

struct UpdateResult {
  bool grew = false;
  int k = 0;
  // The new sample's squared reconstruction error in the old subspace, when a growth criterion
  // was evaluated on this update (0 otherwise).
  double sample_error = 0;
  // Criterion 2's absolute value (its form as configured), when it was evaluated (0 otherwise).
  double total_error = 0;
  std::optional<GrowthEvent> growth;
};

struct Classification {
  std::string label;      // nearest learned behaviour; empty when nothing is learned
  std::string runner_up;  // second nearest; empty when fewer than two classes
  double distance = std::numeric_limits<double>::infinity();  // in the eigenspace
  double distance_relative = 0;     // distance / the reference spread (see unknown_distance)
  bool mirrored = false;            // warped_neighbour: decided on the mirrored sequence
  double margin = 0;                // runner-up distance minus distance (infinity with one class)
  double recon_error = 0;           // ||X - m - E a||_F^2
  double recon_error_relative = 0;  // recon_error / mean reconstruction error of learned samples
  bool unknown = true;  // unlike anything learned (by the unknown threshold) or nothing learned
};

// What a classified unlabelled sequence must show before it is learned as its class.
struct Gate {
  double min_margin = 0.0;           // absolute margin over the runner-up
  double min_relative_margin = 0.0;  // margin / runner-up distance
  double max_distance = std::numeric_limits<double>::infinity();
};

struct SelfTrainResult {
  Classification classification;
  bool accepted = false;
  UpdateResult update;
};

struct ClassSummary {
  std::string label;
  double n = 0;            // (weighted) number of sequences
  Eigen::MatrixXd mean;    // in the working shape (rows() x cols())
  double trace = 0;        // trace of the class scatter, sum ||X - m_c||_F^2
  std::size_t stored = 0;  // samples in the nearest-neighbour store
};

std::string to_string(Method);
std::string to_string(Solver);
std::string to_string(Criterion);
std::string to_string(ClassifyBy);
std::string to_string(OnlineUpdate);
std::string to_string(TotalForm);
// Parse the names above; throw mimic::Error naming `what` and the accepted values.
Method parse_method(std::string_view s, std::string_view what = "method");
Solver parse_solver(std::string_view s, std::string_view what = "solver");
Criterion parse_criterion(std::string_view s, std::string_view what = "criterion");
ClassifyBy parse_classify_by(std::string_view s, std::string_view what = "classify-by");
OnlineUpdate parse_online_update(std::string_view s, std::string_view what = "online-update");
TotalForm parse_total_form(std::string_view s, std::string_view what = "total-form");

// Model files are read whole: at most 1 GiB.
inline constexpr FileKind kModelFileKind{"a model file", std::uint64_t(1) << 30};
// Upper bounds of the configuration (IncrementalPca refuses more; so does a model file). They keep
// what a configuration makes the model allocate bounded: the pending block is block * cols columns,
// the lazy buffer holds up to lazy_buffer sequences.
inline constexpr int kMaxK = 1 << 16;
inline constexpr int kMaxExtraRank = 1 << 12;
inline constexpr int kMaxBlock = 1 << 10;
inline constexpr std::size_t kMaxLazyBuffer = 1 << 12;
inline constexpr std::size_t kMaxStorePerClass = 1 << 20;

class IncrementalPca {
 public:
  // Throws mimic::Error on an invalid configuration (k < 1, forgetting outside (0, 1], ...).
  explicit IncrementalPca(Config config = {});

  const Config& config() const { return cfg_; }
  // The layout is optional (recorded in the model file); once the shape is known it must match.
  void set_layout(const Layout& layout);
  const Layout& layout() const { return layout_; }
  // How the sequences were prepared (core/preparation.hpp), recorded in the model file so that a
  // stream prepared differently can be refused. Unset in a model that never learned from a
  // recorded preparation (and in model files written before it was recorded). Throws
  // mimic::Error when the model has learned sequences of another q than preparation.frames.
  void set_preparation(const PrepareConfig& preparation);
  const std::optional<PrepareConfig>& preparation() const { return preparation_; }

  // Learns one sequence (labelled when seq.label is not empty). The first sequence fixes the
  // shape; later ones must match. Throws mimic::Error on a wrong shape or non-finite value.
  UpdateResult update(const Sequence& seq);
  // Nearest learned behaviour in the eigenspace.
  Classification classify(const Sequence& seq);
  // The off-line start of the paper (section 4.1): a standard batch PCA of the initial labelled
  // set, after which update() goes on on-line. Only on a model that has learned nothing; the
  // sequences are learned as one batch (no growth, equal weights under forgetting; the
  // incremental methods keep the configured k as their start). On-line methods represent the
  // initial samples by their exact projections a_i = E^T (X_i - m); new training freezes the
  // batch eigenspace. Throws mimic::Error on an empty set, a non-empty model or a bad sequence.
  // Defined in core/ipca_start.cpp.
  void start_offline(const std::vector<Sequence>& initial);
  // Classifies an unlabelled sequence and, when the gate passes and it is not unknown, learns it
  // with the label found (the paper's on-line phase).
  SelfTrainResult self_train(const Sequence& seq, const Gate& gate = {});
  // New training: freezes the current eigenspace (basis and mean); later updates only add
  // statistics. Throws for the other methods.
  void freeze();
  bool frozen() const { return frozen_; }
  void on_growth(std::function<void(const GrowthEvent&)> callback) {
    on_growth_ = std::move(callback);
  }

  int k() const { return k_; }
  int k_max() const { return kmax_; }
  bool exact() const { return !truncated_; }
  std::size_t rows() const { return std::size_t(rows_); }       // working shape: spatial dims*l,
  std::size_t cols() const { return std::size_t(cols_); }       // q; spatio-temporal dims*l*q, 1
  std::size_t frames() const { return std::size_t(q_); }        // q
  std::size_t dimension() const { return std::size_t(rows_); }  // d, the scatter's size
  double samples() const { return w_; }                         // n (weighted with forgetting)
  std::uint64_t updates() const { return updates_; }            // sequences learned
  const std::vector<GrowthEvent>& growth_history() const { return growth_; }

  const Eigen::MatrixXd& mean() const { return mean_; }  // rows() x cols()
  // The eigenspace as used by the method (for new training the frozen one); decomposes if needed.
  Eigen::MatrixXd basis();                       // rows() x k
  const Eigen::MatrixXd& representation_mean();  // the mean the eigenspace is centred on
  Eigen::VectorXd eigenvalues();    // of the current scatter, descending (all d when exact)
  Eigen::MatrixXd scatter() const;  // exact: the scatter; truncated: its rank-r approximation
  double scatter_trace() const { return trace_; }     // exact in both solvers
  Eigen::MatrixXd coefficients(const Sequence& seq);  // k x cols(): E^T (X - m)
  double reconstruction_error(const Sequence& seq);   // ||X - m - E E^T (X - m)||_F^2

  // Batch optimum for k: sum of the eigenvalues beyond k of the current scatter (trace minus the
  // top k), i.e. the total reconstruction error of all samples seen with the best k-dim subspace.
  double optimal_reconstruction_error(int k);
  // The total reconstruction error of all samples seen as this model's method represents them
  // (paper Figure 4): on-line methods through their eq. (7) coefficients, off-line methods from the
  // raw samples, new training in the frozen eigenspace.
  double method_reconstruction_error();

  std::vector<ClassSummary> classes() const;
  // Stored coefficients of one class (k x cols each, in the current eigenspace).
  std::vector<Eigen::MatrixXd> stored_coefficients(std::string_view label);
  std::size_t raw_samples() const { return raw_.size(); }  // off-line methods only

  // Model files (docs/formats.md, "Model files"). save() writes atomically; load() refuses a
  // damaged, truncated or mismatched file with a mimic::Error naming it and never half-loads.
  // `checkpoint` goes into the file's header (core/checkpoint.hpp); a plain save has none.
  void save(const std::string& path, CheckpointId checkpoint = {});
  static IncrementalPca load(const std::string& path);
  std::string serialise(CheckpointId checkpoint = {});
  static IncrementalPca deserialise(std::string_view bytes, const std::string& name = "model");
  // The checkpoint a serialised model belongs to, read from its header only (nullopt: not a model
  // file of the current container version).
  static std::optional<CheckpointId> checkpoint_of(std::string_view bytes);

  // Exact merge of two models learned on different streams: n, mean, scatter and class statistics
  // combine exactly (Chan et al.); the recorded preparation is kept (either model's; both must
  // agree, same_preparation). Throws mimic::Error when they cannot be merged.
  static IncrementalPca merge(const IncrementalPca& a, const IncrementalPca& b);

 private:
  struct ClassStats {
    std::string label;
    double n = 0;
    Eigen::MatrixXd mean;
    double trace = 0;
    std::uint64_t seen = 0;  // sequences ever seen (reservoir sampling)
    std::vector<Eigen::MatrixXd> store;
    std::uint64_t next = 0;  // ring position (forgetting < 1)
  };
  struct RawSample {
    Eigen::MatrixXd X;
    int cls = -1;
    std::uint64_t step = 0;
  };

  void init_shape(Eigen::Index rows, Eigen::Index cols, Eigen::Index q);
  bool reconstructed() const;     // the paper's on-line update (not for off-line methods)
  Eigen::Index rank_cap() const;  // truncated factorisation: eigenpairs kept
  // Criterion 2's value (absolute) and its denominator for the relative form
  // (core/ipca_criteria.cpp). X the new sample, mu_old the mean before it (the representation
  // mean), all statistics already updated with it (mean_, trace_, raw_).
  std::pair<double, double> total_criterion(const Eigen::Ref<const Eigen::MatrixXd>& X,
                                            const Eigen::MatrixXd& mu_old) const;
  Eigen::Map<const Eigen::MatrixXd> work(const Sequence& seq) const;
  void check(const Sequence& seq) const;
  bool eager() const;
  bool offline() const;
  void decompose();      // refresh evecs_/evals_ from the scatter if dirty
  void flush_pending();  // truncated solver: fold pending columns into U, lam
  void truncated_add(const Eigen::MatrixXd& G);
  void reorthonormalise();
  void align_signs(Eigen::MatrixXd& E, const Eigen::MatrixXd& previous) const;
  void flush_store();
  int class_index(const std::string& label, bool create);
  void forget_classes();
  double offline_total_error(const Eigen::MatrixXd& E, const Eigen::MatrixXd& mu) const;
  void batch_scatter(Eigen::MatrixXd& mean, Eigen::MatrixXd& S, double& w) const;
  std::uint64_t next_random();
  // Where a labelled sample's coefficients go in its class's store (-1: not stored); called once
  // per sample after the class's `seen` counted it.
  std::int64_t store_slot(int cls);
  // warped_neighbour: (distance, class) of every class with a stored sample, nearest first
  // (core/ipca_classify.cpp); sets *mirrored when the mirrored sequence decided.
  std::vector<std::pair<double, std::size_t>> warped_distances(const Sequence& seq, bool* mirrored);
  // The exemplars' frame features as warped_distances() compares them, rebuilt only when the
  // store or the eigenspace changed (a copy of what it was built from tells).
  struct WarpCache {
    std::uint64_t updates = ~std::uint64_t(0);
    Eigen::MatrixXd E, mu;
    std::size_t classes = 0;
    Eigen::MatrixXd exemplars;  // features x (q * exemplars), packed (core/warp_search.hpp)
    // WarpConfig::shortlist_rows: the exemplars' leading `lead_rows` feature rows, packed
    // likewise, for the shortlist's first stage (empty, lead_rows 0, without a shortlist).
    Eigen::MatrixXd lead;
    int lead_rows = 0;
    std::vector<int> cls;
  };
  WarpCache warp_cache_;
  friend struct ModelCodec;

  Config cfg_;
  Layout layout_;
  std::optional<PrepareConfig> preparation_;
  bool truncated_ = false;
  int kmax_ = 0;
  int k_ = 0;
  Eigen::Index rows_ = 0, cols_ = 0, q_ = 0;
  // Global statistics (centred form).
  double w_ = 0;
  std::uint64_t updates_ = 0;
  Eigen::MatrixXd mean_;     // rows x cols
  Eigen::MatrixXd scatter_;  // exact: rows x rows, lower triangle valid
  double trace_ = 0;
  // Truncated solver: S ~ U diag(lam) U^T, plus pending columns G G^T scaled by pending_scale.
  Eigen::MatrixXd U_;
  Eigen::VectorXd lam_;
  Eigen::MatrixXd pending_;
  int npending_ = 0;
  double pending_scale_ = 1;  // forgetting applied to U diag(lam) U^T since the last flush
  std::uint64_t flushes_ = 0;
  // Decomposition.
  bool dirty_ = true;
  Eigen::MatrixXd evecs_;  // rows x r (descending)
  Eigen::VectorXd evals_;
  // The eigenspace the method uses (chain basis) and its mean (mu).
  Eigen::MatrixXd E_;   // rows x k
  Eigen::MatrixXd mu_;  // rows x cols
  bool have_basis_ = false;
  bool frozen_ = false;
  // Eq. (7) chain sufficient statistics of the coefficients a_i (k x cols each) of the samples
  // folded in so far: A = sum a a^T (k x k), B = sum a (k x cols), C = sum (X - mu) a^T
  // (rows x k), G = sum (X - mu) (rows x cols), wchain = their weight.
  struct Chain {
    Eigen::MatrixXd A, B, C, G;
    double w = 0;
  };
  static void transform_chain(Chain& c, const Eigen::MatrixXd& R, const Eigen::MatrixXd& s,
                              const Eigen::MatrixXd& shift);
  static void add_to_chain(Chain& c, const Eigen::MatrixXd& a, const Eigen::MatrixXd& d, double w);
  double chain_error(const Chain& c, const Eigen::MatrixXd& E, double q) const;
  Chain chain_;
  // Samples learned since the last decomposition (at most lazy_buffer; 1 when eager).
  struct Buffered {
    Eigen::MatrixXd X;
    int cls = -1;
    std::int64_t slot = -1;  // store slot to write, -1 none
    double weight = 1;
  };
  std::vector<Buffered> buffer_;
  void refresh();  // decompose, eq. (7) onto the new eigenspace, fold in the buffered samples
  // Pending eq. (7) transform for the per-class stores: a_now = T a_stored + t.
  Eigen::MatrixXd T_, t_;
  bool store_identity_ = true;
  std::vector<ClassStats> classes_;
  std::vector<RawSample> raw_;
  std::vector<GrowthEvent> growth_;
  std::uint64_t rng_ = 0x9E3779B97F4A7C15ull;
  std::function<void(const GrowthEvent&)> on_growth_;
};

}  // namespace mimic
