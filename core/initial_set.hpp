// The initial labelled set of the paper's off-line start (section 4.1; IncrementalPca::
// start_offline) from labelled marker recordings, cut and prepared exactly as a stream's
// `seqbuffer mode=labels` would cut and prepare them (core/segment.hpp, core/resample.hpp). The
// ipca element's initial-location uses it (docs/elements.md, "ipca").
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "core/marker_csv.hpp"
#include "core/markers.hpp"
#include "core/resample.hpp"
#include "core/segment.hpp"

namespace mimic {

// The recordings of `path`: one marker file (docs/formats.md), or every `.csv` marker file of a
// folder in name order. Throws mimic::Error naming the path when it does not exist, a folder has
// no .csv file, or two files have different layouts; a file's own problems are
// mimic::ParseError naming file:line:column.
std::vector<MarkerFile> read_initial_recordings(const std::string& path);

struct InitialSet {
  std::vector<Sequence> sequences;  // in recording order, each labelled
  std::size_t segments = 0;         // labelled runs found (kept + dropped)
  std::size_t dropped = 0;          // runs prepare() or the segmenter refused (too short, gaps)
};

// Cuts every recording at its label boundaries (SegmentMode::labels with SegmentConfig's
// defaults: runs of `rest` skipped, runs shorter than 0.5 s dropped, at most 10 s each; frames
// labelled from `ranges` instead of their own labels when `ranges` is not empty) and prepares each
// run with `prepare`. Throws mimic::Error when a recording's layout is not `layout` (names and
// dims), and when no labelled behaviour is left ("the off-line start needs ...").
InitialSet initial_set(const std::vector<MarkerFile>& recordings, const Layout& layout,
                       const PrepareConfig& prepare, const std::vector<LabelRange>& ranges = {});

}  // namespace mimic
