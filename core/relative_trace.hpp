// Behaviour synthesis, part 3: the relative-trace criterion of eq. (12) and the ranking of every
// subset of p of the c behaviours from per-class scalars only. See docs/synthesis.md.
//
// For a subset P of classes, with n_P = sum_{i in P} n_i and m_P = sum n_i m_i / n_P:
//   tr S_B(P)  = sum_{i in P} n_i ||m_i - m_P||^2
//              = sum_{i in P} n_i G_ii - (1/n_P) sum_{i,j in P} n_i n_j G_ij,   G_ij = m_i . m_j
//   tr S_wc(P) = sum_{i in P} tr S_i
//   J(P)       = tr S_B(P) / tr S_p(P),  S_p(P) = S_wc(P) + S_B(P)       (eq. 12)
// The identity holds for inner products about any centre, so the Gram matrix is taken about the
// grand mean (G_ij = (m_i - m).(m_j - m)), which avoids the cancellation that raw m_i . m_j suffer
// at realistic coordinate offsets (pixel positions in the hundreds).
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace mimic {

class LdaModel;

// Everything eq. (12) needs, per class.
struct ClassScalars {
  std::vector<std::string> labels;  // c labels (for reports)
  Eigen::VectorXd n;                // n_i
  Eigen::VectorXd within_trace;     // tr S_i
  Eigen::MatrixXd gram;             // G_ij = (m_i - o).(m_j - o) for some common centre o

  std::size_t classes() const { return std::size_t(n.size()); }
  // From a model: centred Gram matrix of the class means (Frobenius inner products, the same in
  // both sample spaces since tr of a spatial and of a spatio-temporal scatter agree).
  static ClassScalars from_model(const LdaModel& model);
  // Throws mimic::Error if sizes disagree, a count is not positive, a value is not finite or
  // the Gram matrix is not symmetric.
  void validate() const;
};

// One subset and its traces. mask has bit i set for class i (so c <= 64).
struct SubsetScore {
  std::uint64_t mask = 0;
  double between_trace = 0.0;   // tr S_B(P)
  double total_trace = 0.0;     // tr S_p(P) = tr S_wc(P) + tr S_B(P)
  double relative_trace = 0.0;  // J(P); 0 when tr S_p(P) is 0
  // The determinant criterion ln |S_p(P)| - ln |S_wc(P)| when ranked by it (0 otherwise).
  double determinant = 0.0;

  std::vector<std::size_t> members() const;  // ascending class indices
};

// J(P) for one subset given as class indices (any order, no duplicates). O(p^2).
SubsetScore relative_trace(const ClassScalars& s, const std::vector<std::size_t>& subset);

// Order of a ranking: higher J first; equal J broken by the lexicographically smaller sorted index
// list (so {0,1,5} before {0,2,3}), which is a total order: results are deterministic.
bool ranks_before(const SubsetScore& a, const SubsetScore& b);

struct RankOptions {
  // Keep only the best `top` subsets (0 = all C(c, p)). With top > 0 memory is O(top).
  std::size_t top = 0;
  // Refuse to enumerate more than this many subsets when top == 0 (memory guard).
  std::uint64_t max_subsets = 50'000'000;
};

// Scores every p-subset of the c classes and returns them sorted by ranks_before. Subsets are
// enumerated depth-first in lexicographic order; each level adds one class to running sums
// (n_P, sum n_i G_ii, sum tr S_i, and a running row vector r_k = sum_{i in P} n_i G_ik), so a leaf
// costs O(1) and the whole enumeration O(C(c, p) + c * C(c, p-1)). Throws mimic::Error unless
// 2 <= p <= c <= 64, or when the count exceeds max_subsets without a top.
std::vector<SubsetScore> rank_subsets(const ClassScalars& s, std::size_t p,
                                      const RankOptions& options = {});

// The most dissimilar p behaviours: the first entry of the ranking.
SubsetScore most_dissimilar(const ClassScalars& s, std::size_t p);

// The determinant criterion that section 7 names beside the relative trace (Fukunaga's
// J = ln |S_p| - ln |S_wc| = sum_j ln(1 + mu_j), mu_j the eigenvalues of S_wc^-1 S_B: large when
// the class means are far apart relative to the spread within the classes, in every direction
// rather than on average as the trace ratio). It needs each class's scatter matrix
// (LdaOptions::keep_scatter), and is computed in the range of the scatter of all the model's
// samples (directions in which no sample varies carry no information and would make both
// determinants 0), with ridge * tr(S_wc(P)) / r added to S_wc(P) (r the dimension of that range)
// so that a subset whose classes do not vary in some direction gets a large finite value instead
// of an infinite one. Every p-subset is scored (at most `max_subsets`); the result is sorted by
// the criterion, best first (ties by the smaller index list), each entry also carrying its
// relative trace. Throws mimic::Error unless 2 <= p <= c <= 64, or when the model keeps traces
// only.
struct DeterminantOptions {
  double ridge = 1e-6;
  std::uint64_t max_subsets = 100'000;
};
std::vector<SubsetScore> rank_subsets_by_determinant(const LdaModel& model, std::size_t p,
                                                     const DeterminantOptions& options = {});

// C(c, p) (saturating at UINT64_MAX).
std::uint64_t binomial(std::size_t c, std::size_t p);

// "M1-M2-M4-M5" for a subset, with the scalars' labels.
std::string subset_name(const ClassScalars& s, std::uint64_t mask, char sep = '-');

}  // namespace mimic
