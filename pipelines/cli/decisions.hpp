// The closing summary of what a run decided and learned (docs/pipelines.md, "The closing
// summary"): ipca's decisions (ipca-classification messages) counted as decided or unknown, scored
// against the true label when the stream had one (accuracy and confusion matrix), and the
// sequences learned per class (learned decisions in self-train mode, ipca-summary at the end of a
// training run).
#pragma once

#include <gst/gst.h>

#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace mimic::cli {

// Text of an "unknown" decision in the confusion matrix (a class label is never empty, so it
// cannot clash with one).
inline constexpr const char* kUnknownColumn = "(unknown)";

struct Decision {
  std::string source;         // the ipca element
  double start = 0, end = 0;  // seconds, stream time of the sequence
  std::string label;
  std::string true_label;  // empty when the stream had no labels
  double distance = 0, margin = 0;
  bool unknown = false, learned = false;
};

class RunDecisions {
 public:
  // Takes an element message; false when it is not one of ipca's.
  bool add(GstObject* source, const GstStructure* s);

  std::size_t count() const { return decisions_.size(); }
  std::size_t unknown() const;
  std::size_t labelled() const;  // decisions with a true label
  std::size_t right() const;     // of the labelled: decided as the true label (not unknown)
  const std::vector<Decision>& decisions() const { return decisions_; }
  // Rows: the true labels (sorted); columns: the same labels, then decided labels that are no
  // true label, then kUnknownColumn when a decision was unknown.
  struct Matrix {
    std::vector<std::string> rows, columns;
    std::vector<std::vector<std::uint64_t>> counts;  // counts[row][column]
  };
  Matrix confusion() const;
  // Per ipca element: label -> sequences learned in this run.
  const std::map<std::string, std::map<std::string, std::uint64_t>>& learned() const {
    return learned_;
  }
  bool empty() const { return decisions_.empty() && learned_.empty(); }

  // The closing summary's lines (none when nothing was decided or learned).
  std::vector<std::string> text() const;
  // {count, decided, unknown, labelled, right, accuracy, confusion: {rows, columns, counts},
  // list: [{source, start, end, label, true_label, distance, margin, unknown, learned}]};
  // right, accuracy and confusion are null without true labels.
  nlohmann::json json() const;
  // {ELEMENT: {LABEL: sequences learned}}
  nlohmann::json learned_json() const { return learned_; }

 private:
  std::vector<Decision> decisions_;
  std::map<std::string, std::map<std::string, std::uint64_t>> learned_;
  std::map<std::string, bool> has_summary_;  // an ipca-summary gave the counts of this element
};

// A confusion matrix as aligned text: a header line of the decided labels, then one line per true
// label with its counts and its recall.
std::vector<std::string> confusion_table(const RunDecisions::Matrix& m);

}  // namespace mimic::cli
