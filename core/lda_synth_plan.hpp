// What the lda-synth stage learns and plays, and when (docs/elements.md, "lda-synth"): the rules
// the element follows, without GStreamer. The element feeds these with what it reads from buffers
// and properties, and only timestamps and pushes the frames they return.
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <optional>
#include <string>
#include <vector>

#include "core/blend.hpp"
#include "core/lda.hpp"
#include "core/markers.hpp"
#include "core/relative_trace.hpp"

namespace mimic {

// What a sequence is learned as.
enum class LearnFrom {
  kLabels,          // its label (the ground truth); a classification is never learned
  kClassification,  // only what the classifier learned (learned, not unknown), as the class decided
  kBoth,            // with a decision as kClassification, without one as kLabels
};
const char* to_string(LearnFrom from);

// What a classifier said of a sequence (MimicClassificationMeta in a stream).
struct Decision {
  std::string label;
  bool learned = false;  // the classifier learned the sequence (self-training)
  bool unknown = false;  // no class was close enough
};

// The class `label` / `decision` is learned as under `from`; empty: not learned.
std::string learn_as(LearnFrom from, const std::string& label,
                     const std::optional<Decision>& decision);

// Whether a sequence that was not learned had nothing at all to learn from (worth one warning;
// a classifier's rejection is not).
bool nothing_to_learn_from(LearnFrom from, const std::string& label,
                           const std::optional<Decision>& decision);

// The imitate answer to a sequence: the class the classifier decided (none when unknown), else,
// without a decision, its own label. Empty: no answer.
std::string imitation_answer(const std::string& label, const std::optional<Decision>& decision);

// `text` as ';'-separated blends (blank parts skipped). Throws mimic::Error: the core's ParseError
// text (column counted from the start of its part) followed by " (blend part N, \"part\")".
std::vector<BlendSpec> parse_blends(const std::string& text);

// The relative-trace choice (eq. 12) of `count` behaviours among the learned ones: the `top` best
// subsets, best first. Throws mimic::Error when fewer than `count` behaviours were learned.
std::vector<SubsetScore> choose_behaviours(const ClassScalars& scalars, std::size_t count,
                                           std::size_t top);

// What the eos / action triggers play: every blend, then the chosen classes (`chosen`, from
// choose_behaviours); with neither, every learned behaviour in label order.
std::vector<Sequence> configured_behaviours(const LdaModel& model,
                                            const std::vector<BlendSpec>& blends,
                                            const std::optional<std::vector<std::size_t>>& chosen,
                                            SynthesisAnchor anchor);

// How behaviours are laid out for playback.
struct PlaybackOptions {
  double rate = 30.0;                    // output frames per second
  std::size_t frames_per_behaviour = 0;  // > 0: this many frames per behaviour
  double behaviour_duration = 0.0;       // > 0 (and no frame count): seconds per behaviour
  double mean_span = 0.0;                // else the mean learned span (s), when > 0
  std::size_t sequence_frames = 1;       // else q, the learned sequences' frame count
  double max_speed = 0.0;                // > 0: chained through rest within this marker speed
  double rest_hold = 0.5;                // seconds at rest before, between and after (chained)
  int dims = 2;                          // coordinates per marker
};

// Frames each played behaviour gets: frames_per_behaviour, else round(D * rate) for D =
// behaviour_duration, else mean_span, else sequence_frames (at least 1).
std::size_t behaviour_frames(const PlaybackOptions& o);

// What to play: the frames (rows x N), a label per frame (empty during rest and transitions) and
// where each behaviour sits.
struct Programme {
  Eigen::MatrixXd X;
  std::vector<std::string> labels;
  struct Item {
    std::string label;
    std::size_t first = 0, frames = 0;
  };
  std::vector<Item> items;
};

// `behaviours`, each resampled to behaviour_frames(o) frames 1/rate apart, one after another:
// back to back (max_speed 0), or through chain() from and back to `rest` with rest_hold seconds
// at rest. Every behaviour must have `rows` rows. Throws mimic::Error from resample/chain.
Programme plan_playback(const std::vector<Sequence>& behaviours, Eigen::Index rows,
                        const Eigen::VectorXd& rest, const PlaybackOptions& o);

}  // namespace mimic
