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
#include "core/resample.hpp"

namespace mimic {

struct EvalConfig {
  PrepareConfig prepare;  // q, gap filling, normalisation: as seqbuffer's properties
  Config model;           // the incremental PCA and how it classifies
  // Append the temporal derivative of every coordinate (central differences over the q resampled
  // frames) as extra rows, so that X_i is (2 dims l) x q.
  bool velocity = false;
};

// The defaults of `mimic eval` (docs/evaluation.md, "Defaults and why"): q = 16, body-centred and
// length-normalised when the layout names a hip centre and a neck (see auto_normalise), spatial
// sample space, k = 8, nearest neighbour over every training sample.
EvalConfig default_eval_config();

// Body-centred, length-normalised coordinates for a layout whose marker names say where the hips
// and neck are: root = the first of hip_c, hip_centre, hip_center, pelvis, root, hips, hip; body
// length = distance from that root to the first of neck, spine, chest, head. Returns mode = none
// when no such markers exist.
NormaliseConfig auto_normalise(const Layout& layout);

// The label of a recording: the most frequent non-empty frame label, else the header's "label" or
// "action_name" metadata; empty when none.
std::string recording_label(const MarkerFile& file);

// One recording as one sequence X_i through prepare() (and the velocity rows when configured).
Prepared make_sequence(const Layout& layout, const std::vector<Frame>& frames,
                       const EvalConfig& config, const std::string& label);
// Appends the derivative rows: [X; dX], dX(:, j) = (X(:, j+1) - X(:, j-1)) / 2 inside, one-sided
// differences at both ends.
void add_velocity(Sequence& seq);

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

 private:
  int index(const std::string& label);
  std::vector<std::string> labels_;
  Eigen::MatrixXi counts_;
};

struct EvalResult {
  Confusion confusion;
  std::size_t train = 0;  // training sequences learned
  std::size_t test = 0;   // test sequences classified
  int k = 0;              // eigen behaviours used
};

// Trains on `train` (all labelled) and classifies `test` (all labelled, their labels are the
// truth). `progress`, when set, is called after each sequence with (done, total).
EvalResult evaluate(const std::vector<Sequence>& train, const std::vector<Sequence>& test,
                    const Config& model,
                    const std::function<void(std::size_t, std::size_t)>& progress = {});

// The cross-subject protocol of Li, Zhang & Liu 2010 on one action subset (1..3): the entries of
// the subset's actions, subjects 1, 3, 5, 7, 9 in `train`, 2, 4, 6, 8, 10 in `test`.
struct MsrSplit {
  std::vector<msr::DatasetEntry> train, test;
};
MsrSplit msr_cross_subject(const std::vector<msr::DatasetEntry>& entries, int subset);

}  // namespace mimic
