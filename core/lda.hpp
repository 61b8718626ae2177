// Behaviour synthesis, part 1: per-class statistics kept on-line and the LDA between-class
// decomposition S = S_wc + S_B (paper §4.3, eqs. (8)-(11)). See docs/synthesis.md.
//
// Sequences are added one at a time and never stored: each class keeps n_i, its mean m_i and its
// within-class scatter S_i in centred (Welford / Chan) form, in double. Everything else (the grand
// mean m, S_wc, S_B, S, the eigen behaviours E_B of S_B and the synthesised behaviours) is derived
// from those on demand, exactly (to rounding) as the batch definitions over all raw samples.
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "base/container.hpp"
#include "base/crc32.hpp"
#include "base/read_file.hpp"
#include "core/markers.hpp"
#include "core/sample_space.hpp"

namespace mimic {

// How eq. (11) anchors the synthesised behaviour X'_syn(i) = E_B a_i + anchor, a_i = E_B^T (m_i -
// m).
enum class SynthesisAnchor {
  // The paper's eq. (11) as printed: anchor = m_i. Algebraically m_i + P_B (m_i - m), P_B = E_B
  // E_B^T:
  // the class mean pushed a second time along its between-class offset (in the spatio-temporal
  // space with k = c-1 this is exactly 2 m_i - m). Kept for fidelity to the paper.
  kClassMean,
  // The reconstruction form of eq. (4): anchor = m, X' = m + P_B (m_i - m), the class mean seen
  // through the between-class eigen behaviours (equal to m_i when E_B spans all offsets, which
  // is always the case in the spatio-temporal space with k = c-1). The default; see
  // docs/synthesis.md for the measured difference.
  kGrandMean,
};

// LDA state files are read whole: at most 1 GiB.
inline constexpr FileKind kLdaStateFileKind{"an LDA state file", std::uint64_t(1) << 30};
// Shapes an LDA state may declare (a state that has learned nothing still fixes them, and the first
// sequence then allocates a class of that shape): rows = dims * markers, frames per sequence, the
// values of one class mean, and the values of one scatter matrix when full scatters are kept.
inline constexpr std::int64_t kLdaMaxRows = 3 * 1000;
inline constexpr std::int64_t kLdaMaxFrames = 1 << 16;
inline constexpr std::int64_t kLdaMaxMeanValues = 1 << 22;
inline constexpr std::int64_t kLdaMaxScatterValues = std::int64_t(1) << 26;
inline constexpr std::int64_t kLdaMaxClasses = 1 << 20;

// Statistics of one class (one behaviour label): n_i, m_i and S_i = sum_j (X_ij - m_i)(X_ij -
// m_i)^T.
struct ClassStatistics {
  std::string label;
  std::size_t n = 0;
  Eigen::MatrixXd mean;        // rows x frames (m_i, same shape as X_i)
  Eigen::MatrixXd scatter;     // S_i in the model's space; empty when the model keeps traces only
  double scatter_trace = 0.0;  // tr S_i = sum_j ||X_ij - m_i||_F^2 (the same in both spaces)
};

struct LdaOptions {
  SampleSpace space = SampleSpace::kSpatial;
  // Keep each class's full scatter matrix. With false only tr S_i is kept (enough for the relative
  // trace of eq. (12) and for synthesis, which needs only the means), which matters in the
  // spatio-temporal space: 20 classes at 40 x 32 would otherwise hold 20 matrices of 1280 x 1280.
  bool keep_scatter = true;
};

// The per-class sufficient statistics plus everything derived from them.
class LdaModel {
 public:
  LdaModel() = default;
  explicit LdaModel(LdaOptions options) : options_(options) {}

  const LdaOptions& options() const { return options_; }

  // Adds one labelled sequence (its label, or the one given). Throws mimic::Error on an empty
  // label, an empty sequence, a non-finite value or a shape that differs from the first sequence's
  // (resample first: core/playback.hpp).
  void add(const Sequence& sequence);
  void add(const Sequence& sequence, std::string_view label);

  // Merges another model learned on other data: per class n, m_i and S_i combine exactly (Chan et
  // al.): S = S1 + S2 + n1 n2 / n (m1 - m2)(m1 - m2)^T. Classes new to this model are appended in
  // the other's order. Throws mimic::Error if spaces, scatter keeping or shapes differ.
  void merge(const LdaModel& other);

  // Shape of every sample: rows = dims*l, frames = q. Zero until the first add().
  Eigen::Index rows() const { return rows_; }
  Eigen::Index frames() const { return frames_; }
  // Side of the scatter matrices: rows (spatial) or rows*frames (spatio-temporal).
  Eigen::Index scatter_size() const;

  std::size_t classes() const { return classes_.size(); }  // c
  std::size_t n() const;                                   // total sample count
  const std::vector<ClassStatistics>& class_statistics() const { return classes_; }
  const ClassStatistics& class_statistics(std::size_t i) const;
  std::optional<std::size_t> index_of(std::string_view label) const;
  std::vector<std::string> labels() const;

  // The optional layout the sequences were recorded with (carried into model files).
  const std::optional<Layout>& layout() const { return layout_; }
  void set_layout(Layout layout) { layout_ = std::move(layout); }

  // Eq. (8): the grand mean m = sum n_i m_i / n (rows x frames).
  Eigen::MatrixXd mean() const;
  // Eq. (9): S_wc = sum_i S_i. Throws mimic::Error when the model keeps traces only.
  Eigen::MatrixXd within_scatter() const;
  // Eq. (10): S_B = sum_i n_i (m_i - m)(m_i - m)^T in the model's space.
  Eigen::MatrixXd between_scatter() const;
  // Eq. (8): S = S_wc + S_B, the scatter of all samples about m.
  Eigen::MatrixXd total_scatter() const;
  double within_trace() const;   // tr S_wc
  double between_trace() const;  // tr S_B = sum_i n_i ||m_i - m||_F^2

  // Eigen behaviours of S_B: the k leading eigenvectors as columns (scatter_size() x k), with their
  // eigenvalues, descending. k = min(requested, c-1 by default, numerical rank of S_B); computed
  // from the small Gram matrix of the weighted class offsets, never from the big S_B. Signs are
  // fixed (largest-magnitude component positive) so repeated solves agree.
  struct EigenBehaviours {
    Eigen::MatrixXd vectors;
    Eigen::VectorXd values;
  };
  EigenBehaviours eigen_behaviours(std::optional<std::size_t> k = std::nullopt) const;

  // a_i = E_B^T (m_i - m), in the model's space (spatial: k x frames; spatio-temporal: k x 1).
  Eigen::MatrixXd coefficients(std::size_t i, const EigenBehaviours& eb) const;
  // X'_syn(i) = E_B a_i + anchor (eq. 11), rows x frames, as a Sequence labelled with the class.
  Sequence synthesise(std::size_t i, SynthesisAnchor anchor = SynthesisAnchor::kGrandMean,
                      std::optional<std::size_t> k = std::nullopt) const;
  // Same with a precomputed basis (to synthesise several classes from one solve).
  Sequence synthesise(std::size_t i, const EigenBehaviours& eb, SynthesisAnchor anchor) const;

  // The common rest pose (one rows-vector): the frame-wise mean pose over the first `frames` frames
  // of every class mean, weighted by n_i (i.e. the mean over all samples of their first frames).
  Eigen::VectorXd rest_pose(std::size_t frames = 1) const;

  // The state file (docs/formats.md, "LDA state"): the checked container of every state file
  // (base/container.hpp), magic MIMICLDA, one record "LDA " with the statistics in binary
  // (exact). `checkpoint` goes into the header (core/checkpoint.hpp).
  std::string serialise(CheckpointId checkpoint = {}) const;
  // Accepts the container and the text form of mimic 0.1 (from_text). Throws mimic::Error (or
  // mimic::ParseError for the text form) naming `name` on any damage; never half-loads.
  static LdaModel deserialise(std::string_view bytes, const std::string& name = "<lda>");
  static std::optional<CheckpointId> checkpoint_of(std::string_view bytes);
  void save(const std::string& path, CheckpointId checkpoint = {}) const;  // atomically
  static LdaModel load(const std::string& path);

  // The text form mimic 0.1 saved ("mimic-lda 1" ... "crc32 XXXXXXXX", a CRC-32 over the body;
  // doubles in their shortest round-trip form, so it is exact too). Still read by load(); written
  // only by to_text(), which tests use to compare states.
  std::string to_text() const;
  // Throws mimic::ParseError naming source:line:column on any damage (bad checksum, truncation,
  // bad number, inconsistent shape); never returns a half-loaded model.
  static LdaModel from_text(std::string_view text, const std::string& source = "<lda>");

  // Rebuilds a model from statistics (e.g. read by another format). Validates shapes and counts.
  static LdaModel from_statistics(LdaOptions options, Eigen::Index rows, Eigen::Index frames,
                                  std::vector<ClassStatistics> classes);

 private:
  void check_shape(const Sequence& s, std::string_view label);
  std::size_t class_slot(std::string_view label);
  // The weighted offsets sqrt(n_i)(m_i - m) laid out so that S_B = B B^T.
  Eigen::MatrixXd weighted_offsets() const;

  LdaOptions options_;
  Eigen::Index rows_ = 0;
  Eigen::Index frames_ = 0;
  std::vector<ClassStatistics> classes_;
  std::optional<Layout> layout_;
};

}  // namespace mimic
