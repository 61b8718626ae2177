// Evaluating classification (docs/evaluation.md): labelled recordings become sequences through the
// same prepare() that seqbuffer uses (core/resample.hpp), an IncrementalPca is trained on one set
// and classifies the other, and a confusion matrix reports overall and per-class accuracy.
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <functional>
#include <string>
#include <vector>

#include "core/ipca.hpp"
#include "core/marker_csv.hpp"
#include "core/markers.hpp"
#include "core/msr_action3d.hpp"
#include "core/preparation.hpp"
#include "core/resample.hpp"

namespace mimic {

struct EvalConfig {
  PrepareConfig prepare;  // q, gap filling, normalisation: as seqbuffer's properties
  Config model;           // the incremental PCA and how it classifies
};

// The defaults of `mimic eval`: those of the pipeline (core/defaults.hpp), one definition.
// Without a layout the normalisation is left to auto_normalise() once the layout is known.
EvalConfig default_eval_config();
EvalConfig default_eval_config(const Layout& layout);

// The label of a recording: the most frequent non-empty frame label, else the header's "label" or
// "action_name" metadata; empty when none.
std::string recording_label(const MarkerFile& file);

// One recording as one sequence X_i through prepare().
Prepared make_sequence(const Layout& layout, const std::vector<Frame>& frames,
                       const EvalConfig& config, const std::string& label);

// Counts of (true class, predicted class); classes in first-seen order (truth first).
class Confusion {
 public:
  void add(const std::string& truth, const std::string& predicted);
  const std::vector<std::string>& labels() const { return labels_; }
  // counts()(i, j): samples of class labels()[i] predicted as labels()[j].
  const Eigen::MatrixXi& counts() const { return counts_; }
  std::size_t total() const;
  std::size_t correct() const;
  double accuracy() const;  // correct / total; 0 when empty
  // Recall of each class: correct of the class / samples of the class (NaN when it has none).
  std::vector<double> per_class() const;
  // Adds every count of `other` (labels matched by name).
  void add(const Confusion& other);

 private:
  int index(const std::string& label);
  std::vector<std::string> labels_;
  Eigen::MatrixXi counts_;
};

struct EvalResult {
  Confusion confusion;
  std::vector<Classification> decisions;  // one per test sequence, in order
  std::size_t train = 0;                  // training sequences learned
  std::size_t test = 0;                   // test sequences classified
  int k = 0;                              // eigen behaviours used
};

// Trains on `train` (all labelled) and classifies `test` (all labelled, their labels are the
// truth). `progress`, when set, is called after each sequence with (done, total).
EvalResult evaluate(const std::vector<Sequence>& train, const std::vector<Sequence>& test,
                    const Config& model,
                    const std::function<void(std::size_t, std::size_t)>& progress = {});
// The same with the layout and the preparation recorded in the model, as a pipeline's ipca has
// them (the mirrored matches of warped-neighbour need both).
EvalResult evaluate(const std::vector<Sequence>& train, const std::vector<Sequence>& test,
                    const EvalConfig& config, const Layout& layout,
                    const std::function<void(std::size_t, std::size_t)>& progress = {});

// The paper's scenario (Motai, section 4.2): a model learns a few labelled sequences, then a
// stream of unlabelled ones, each classified and learned as the class found when the gate passes
// (IncrementalPca::self_train; the stream's labels only score the decisions), then classifies the
// test sequences.
struct SelfTrainEval {
  std::size_t labelled = 0;        // sequences learned with their label
  std::size_t stream = 0;          // unlabelled sequences offered
  std::size_t accepted = 0;        // learned under the gate
  std::size_t accepted_wrong = 0;  // ... as a class that was not theirs
  std::size_t unknown = 0;         // stream sequences found unknown (never learned)
  Confusion decisions;             // every stream decision (truth, class found)
  Confusion initial;               // the test sequences with the labelled sequences only
  Confusion test;                  // the test sequences after self-training
};
SelfTrainEval evaluate_self_training(const std::vector<Sequence>& labelled,
                                     const std::vector<Sequence>& stream,
                                     const std::vector<Sequence>& test, const EvalConfig& config,
                                     const Layout& layout, const Gate& gate);

// What unknown detection sees (docs/evaluation.md, "Unknown behaviours"): for every class c in
// turn the model learns `train` without c and classifies `test`; the relative distance and the
// relative reconstruction error of every test sequence are collected, as "novel" for the
// sequences of c (which should be found unknown) and "known" for the others (which should not).
struct UnknownSamples {
  std::vector<double> known_distance, novel_distance;  // Classification::distance_relative
  std::vector<double> known_recon, novel_recon;        // Classification::recon_error_relative
};
void collect_unknown_samples(const std::vector<Sequence>& train, const std::vector<Sequence>& test,
                             const EvalConfig& config, const Layout& layout, UnknownSamples& out);

// The cross-subject protocol of Li, Zhang & Liu 2010 on one action subset (1..3): the entries of
// the subset's actions, subjects 1, 3, 5, 7, 9 in `train`, 2, 4, 6, 8, 10 in `test`.
struct MsrSplit {
  std::vector<msr::DatasetEntry> train, test;
};
MsrSplit msr_cross_subject(const std::vector<msr::DatasetEntry>& entries, int subset);
// Leave-one-subject-out among the training subjects only (1, 3, 5, 7, 9; the test subjects are
// never included): fold f tests on subject msr::kTrainSubjects[f] and trains on the other four.
// This is how every choice of the defaults was made (docs/evaluation.md).
std::vector<MsrSplit> msr_leave_one_subject_out(const std::vector<msr::DatasetEntry>& entries,
                                                int subset);

}  // namespace mimic
