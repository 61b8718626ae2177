// Decisions CSV (docs/formats.md, "Decisions CSV"): what a classifier decided about each
// sequence of a stream, one line per decision, written as the stream goes (decisionenc,
// pipelines/classify-video.yaml):
//
//   start,end,label,distance,margin,unknown[,true_label]
//   4.033,7.1,M2,0.41,0.33,false,M2
//
// start and end are seconds of the stream (the sequence's first frame and the end of its last);
// true_label is there when the stream had labels (the majority label of the sequence's frames).
#pragma once

#include <string>
#include <string_view>
#include <vector>

namespace mimic {

struct DecisionRow {
  double start = 0, end = 0;
  std::string label;
  double distance = 0, margin = 0;
  bool unknown = false;
  std::string true_label;
};

// The header line (with its newline).
std::string decision_csv_header(bool with_true_label);
// One line (with its newline); fields that hold a comma, a quote or a line break are quoted
// (RFC 4180). Times in seconds to the microsecond (trailing zeros dropped), distance and margin
// with 6 significant digits ("inf" when infinite), unknown as true/false.
std::string decision_csv_row(const DecisionRow& row, bool with_true_label);

// Reads a decisions CSV (tests, tools); throws mimic::ParseError naming file:line.
std::vector<DecisionRow> parse_decision_csv(std::string_view text, const std::string& name,
                                            bool* with_true_label = nullptr);

}  // namespace mimic
