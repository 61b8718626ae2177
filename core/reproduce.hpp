// The paper's experiments (Motai, section 5 and 6) as numbers, no plotting: Figure 4 (total
// reconstruction error against the eigenspace dimension for the five methods), Figure 5 (accuracy
// of synthesised combinations) and Figure 7 (relative trace of every choice of p of c behaviours).
// `mimic reproduce` (pipelines/cli/cmd_reproduce.cpp) writes them as CSV, plots and a report;
// docs/reproduce.md describes the protocol and the results.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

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
  std::uint64_t seed = 1;
};
// M1..M6 performed by the built-in humanoid (core/humanoid.hpp), the truth marker positions
// (pixels, 11 markers, 2D: d = 22) resampled to q frames (core/resample.hpp prepare()). The
// initial set is initial_per_class rounds of M1..M6, the on-line set online_per_class rounds in a
// shuffled order, all from one performer (one seed).
Dataset humanoid_dataset(const HumanoidOptions& options);
// `repetitions` performances of each combination (e.g. "M2+M5") by the same kind of performer (a
// different seed), as ground truth for Figure 5.
std::vector<Sequence> humanoid_performances(const std::vector<std::string>& behaviours,
                                            int repetitions, std::size_t frames, double variation,
                                            std::uint64_t seed);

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

// Figure 4. For every k on the x-axis the five methods are run over the same stream (initial set,
// then the on-line set) and the total reconstruction error of all samples is taken at the end,
// as each method represents them (IncrementalPca::method_reconstruction_error()):
//   new_training: the eigenspace of the initial set only, with k fixed;
//   nonincremental_online / _offline: k fixed;
//   incremental_online / _offline: k starts at `incremental_start` and grows by criterion 1
//     (relative threshold `threshold`), capped at the x-axis value (k_max = k); the k reached is
//     reported next to the error.
// `optimal` is the batch optimum (sum of the eigenvalues beyond k of all samples' scatter) and
// `trace` the total scatter (the error at k = 0).
struct Fig4Row {
  int k = 0;
  double new_training = 0, nonincremental_online = 0, incremental_online = 0,
         nonincremental_offline = 0, incremental_offline = 0, optimal = 0;
  int incremental_online_k = 0, incremental_offline_k = 0;  // k reached
};
struct Fig4Options {
  int k_min = 1, k_max = 0;  // 0: d
  int incremental_start = 1;
  double threshold = 0.05;
};
struct Fig4 {
  std::vector<Fig4Row> rows;
  double trace = 0;         // trace of the scatter of all samples
  std::size_t samples = 0;  // sequences learned
};
Fig4 figure4(const Dataset& data, const Fig4Options& options = {},
             const std::function<void(int k)>& progress = {});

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

// Figure 7: relative trace J (eq. 12) of every p-subset of the classes of `data` (all its
// sequences), ranked (best first).
struct Fig7 {
  ClassScalars scalars;
  std::vector<SubsetScore> ranking;
};
Fig7 figure7(const Dataset& data, std::size_t p);

}  // namespace mimic::reproduce
