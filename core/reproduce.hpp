// The paper's experiments (Motai, section 5 and 6) as numbers, no plotting: Figure 4 (total
// reconstruction error against the eigenspace dimension for the five methods), Figure 5 (accuracy
// of synthesised combinations) and Figure 7 (relative trace of every choice of p of c behaviours).
// `mimic reproduce` (pipelines/cli/cmd_reproduce.cpp) writes them as CSV, plots and a report;
// docs/reproduce.md describes the protocol and the results.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <string>
#include <string_view>
#include <vector>

#include "core/humanoid.hpp"
#include "core/ipca.hpp"
#include "core/markers.hpp"
#include "core/relative_trace.hpp"

namespace mimic::reproduce {

// The data of one run: the initial training set (labelled, learned first) and the sequences added
// on-line afterwards, in the order they arrive.
struct Dataset {
  std::string name;  // "humanoid" or "msr-action3d"
  Layout layout;
  std::vector<std::string> classes;  // behaviour labels in class order
  std::vector<Sequence> initial;
  std::vector<Sequence> online;
  std::size_t dimension() const { return layout.rows(); }  // d (spatial form)
};

struct HumanoidOptions {
  int initial_per_class = 5;  // the paper: 5 labelled sequences of each of M1..M6
  int online_per_class = 10;  // sequences of each behaviour added on-line afterwards
  std::size_t frames = 16;    // q
  double variation = 0.1;     // the performer's spread of amplitude, speed and body
  humanoid::VariationModel variation_model = humanoid::VariationModel::body;
  std::uint64_t seed = 1;
};
// M1..M6 performed by the built-in humanoid (core/humanoid.hpp), the truth marker positions
// (pixels, 11 markers, 2D: d = 22) resampled to q frames (core/resample.hpp prepare()). The
// initial set is initial_per_class rounds of M1..M6, the on-line set online_per_class rounds in a
// shuffled order, all from one performer (one seed).
Dataset humanoid_dataset(const HumanoidOptions& options);
// `repetitions` performances of each combination (e.g. "M2+M5") by the same kind of performer (a
// different seed), as ground truth for Figure 5.
std::vector<Sequence> humanoid_performances(
    const std::vector<std::string>& behaviours, int repetitions, std::size_t frames,
    double variation, std::uint64_t seed,
    humanoid::VariationModel model = humanoid::VariationModel::body);

struct MsrOptions {
  std::string dir;  // the folder of aAA_sSS_eEE_skeleton.txt files
  std::vector<int> actions{2, 3, 5, 6, 10, 13, 18, 20};  // AS1
  std::size_t frames = 16;
  int initial_subjects = 1;  // subjects 1.. of each action go to the initial set, the rest on-line
  int max_per_action = 0;    // 0: every usable sequence; otherwise at most this many per action
  bool cvpr12_only = true;   // only the sequences of files_used_in_cvpr12_paper.txt, if present
};
// MSR Action3D 2D skeletons (Li, Zhang & Liu 2010), 20 joints (d = 40), each sequence made a
// behaviour sequence by prepare() and translated so that the hip centre of its first frame is the
// origin. The sequences of the first `initial_subjects` subjects who performed an action are the
// initial set; the others come on-line in (subject, repetition) order interleaved by action.
// Sequences that prepare() drops (missing joints) are skipped and counted in `dropped`.
Dataset msr_dataset(const MsrOptions& options, std::size_t* dropped = nullptr);

// Figure 4. For every x on the x-axis the five methods of core/ipca.hpp learn the same stream and
// the total reconstruction error of all samples is taken at the end, as each method represents
// them (IncrementalPca::method_reconstruction_error()). The stream is the initial labelled set,
// then the on-line set: with `offline_start` (the paper's section 4.1) every model begins with
// the batch PCA of the initial set (IncrementalPca::start_offline()), otherwise the initial set is
// learned on-line too.
//   new_training: the eigenspace of the initial set only, k = x;
//   nonincremental_online / _offline: k = x fixed;
//   incremental_online / _offline: placed on the x-axis by `axis`:
//     start (the paper's "number of input eigenvalues"): they start at k = x and grow by
//       criterion 1 (relative threshold `threshold`) up to d;
//     cap: they start at `incremental_start` and grow up to k = x (k_max = x).
// The on-line methods run under both on-line updates (`paper` = OnlineUpdate::reconstructed, the
// paper's; `exact` = the exact scatter); the off-line methods keep their raw samples either way.
// `optimal` is the batch optimum (sum of the eigenvalues beyond x of all samples' scatter) and
// `trace` the total scatter (the error at k = 0).
enum class Fig4Axis { start, cap };
std::string to_string(Fig4Axis);
Fig4Axis parse_fig4_axis(std::string_view s);

struct Fig4Online {
  double new_training = 0, nonincremental = 0, incremental = 0;
  int incremental_k = 0;  // k the incremental on-line method reached
};
struct Fig4Row {
  int k = 0;
  Fig4Online paper, exact;  // on-line methods under the paper's update and the exact scatter
  double nonincremental_offline = 0, incremental_offline = 0, optimal = 0;
  int incremental_offline_k = 0;
  const Fig4Online& online(OnlineUpdate u) const {
    return u == OnlineUpdate::reconstructed ? paper : exact;
  }
};
struct Fig4Options {
  int k_min = 1, k_max = 0;  // 0: d
  Fig4Axis axis = Fig4Axis::start;
  int incremental_start = 1;  // cap reading only
  // Criterion 1's relative threshold: a new sample makes the eigenspace grow when more than this
  // fraction of its squared distance from the mean lies outside the eigenspace. 0.01 is the
  // usual 99%-of-the-variance rule; docs/reproduce.md shows other values.
  double threshold = 0.01;
  bool offline_start = true;
};
struct Fig4 {
  std::vector<Fig4Row> rows;
  double trace = 0;         // trace of the scatter of all samples
  std::size_t samples = 0;  // sequences learned
};
// progress(done, total): models run so far of all (x values times 8 models).
Fig4 figure4(const Dataset& data, const Fig4Options& options = {},
             const std::function<void(std::size_t done, std::size_t total)>& progress = {});

// The claims of Figure 4, decided from its rows (docs/reproduce.md, "The claims").
struct Fig4Claims {
  // "On-line close to off-line for k = 8..d": for each pair, the largest ratio over x >= 8 of the
  // on-line error to the off-line error at that x (errors below 1e-9 of the trace count as
  // 1e-9 of the trace: the data's rank is reached), and whether it is within `close`.
  double nonincremental_ratio = 0, incremental_ratio = 0;
  int nonincremental_ratio_k = 0, incremental_ratio_k = 0;
  bool nonincremental_close = false, incremental_close = false, close = false;
  bool measured_close = false;  // some x >= 8 was run
  // "Incremental better for small k (x = 1..7)": for each pair, the x in 1..7 where the
  // incremental method's error is below the non-incremental one's (by more than rounding).
  int small = 0;  // x values in 1..7 that were run
  int online_better = 0, offline_better = 0;
  bool online_small = false, offline_small = false, better_small = false;
};
Fig4Claims figure4_claims(const Fig4& f, OnlineUpdate online, double close = 0.10);

// Figure 5: accuracy of synthesised combinations. The LDA model is learned from every sequence of
// `data` (initial and on-line); each combination is synthesised with core/blend.hpp (rest pose
// estimated from the model) and compared with every actual performance of it.
struct Fig5Row {
  std::string combination;
  std::size_t performances = 0;
  double accuracy = 0;  // mean of 1 - ||A - S|| / ||A|| (paper section 6)
  double accuracy_min = 0, accuracy_max = 0;
  double displacement_accuracy = 0;  // the same on displacements from the rest pose (mean)
};
std::vector<Fig5Row> figure5(const Dataset& data, const std::vector<Sequence>& actual);

// Figure 5 as a confusion table: every combination of `actual` is synthesised and compared with
// the performances of every combination. rms(i, j) is the mean over the performances of
// combination j of the RMS marker distance (pixels per marker and frame) between them and the
// synthesis of combination i; nearest[i] the j with the smallest rms(i, j). counts(j, i) is how
// many performances of combination j have the synthesis of i as their nearest (so its diagonal
// is the performances recognised as their own combination).
struct Fig5Confusion {
  std::vector<std::string> combinations;  // order of first appearance in `actual`
  Eigen::MatrixXd rms;
  std::vector<std::size_t> nearest;
  Eigen::MatrixXi counts;
};
Fig5Confusion figure5_confusion(const Dataset& data, const std::vector<Sequence>& actual);

// Figure 7: relative trace J (eq. 12) of every p-subset of the classes of `data` (all its
// sequences), ranked (best first), and the same subsets ranked by the determinant criterion
// (core/relative_trace.hpp, rank_subsets_by_determinant()).
struct Fig7 {
  ClassScalars scalars;
  std::vector<SubsetScore> ranking;      // by J, eq. (12)
  std::vector<SubsetScore> determinant;  // by ln |S_p| / |S_wc|
};
Fig7 figure7(const Dataset& data, std::size_t p);
// Figure 7 with the class means of `data` kept and the within-class spread redistributed: each
// class's scatter is scaled so that its trace is proportional to its motion energy ||m_i - R||^2
// (R the rest pose, LdaModel::rest_pose(), repeated in every frame), the total within-class trace
// kept. The noise model "variation proportional to each behaviour's motion" applied to the same
// means (docs/reproduce.md, Figure 7).
Fig7 figure7_motion_scaled(const Dataset& data, std::size_t p);
// Eq. (12) computed directly from the sequences of `data` for each subset (bit i of a mask =
// labels[i]): two-pass traces of the subset's scatter and of each class's scatter, J = 1 -
// within / total. Independent of ClassScalars and of the LDA model: the run's check that the
// subset it chose is the one of largest J.
std::vector<double> relative_traces_direct(const Dataset& data,
                                           const std::vector<std::string>& labels,
                                           const std::vector<std::uint64_t>& masks);

}  // namespace mimic::reproduce
