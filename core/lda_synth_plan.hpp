// What the lda-synth stage learns and plays, and when (docs/elements.md, "lda-synth"): the rules
// the element follows, without GStreamer. The element feeds these with what it reads from buffers
// and properties, and only timestamps and pushes the frames they return.
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "base/checkpoint.hpp"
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
  // Frame j in `layout`, at time t (seconds), with its label.
  Frame frame(const Layout& layout, std::size_t j, double t) const;
};

// `behaviours`, each resampled to behaviour_frames(o) frames 1/rate apart, one after another:
// back to back (max_speed 0), or through chain() from and back to `rest` with rest_hold seconds
// at rest. Every behaviour must have `rows` rows. Throws mimic::Error from resample/chain.
Programme plan_playback(const std::vector<Sequence>& behaviours, Eigen::Index rows,
                        const Eigen::VectorXd& rest, const PlaybackOptions& o);

// The output's time line, in nanoseconds: frame k of a run at base + k / rate (rounded down). An
// imitate answer starts when the input it answers ended, or right after the answer before it
// while that still plays; a flush starts the time line again from 0.
class PlaybackClock {
 public:
  PlaybackClock(int rate_n, int rate_d) : n_(std::uint64_t(rate_n)), d_(std::uint64_t(rate_d)) {}
  std::uint64_t pts(std::uint64_t k) const;  // frame k of the run
  std::uint64_t next() const { return pts(out_); }
  std::uint64_t frames() const { return out_; }  // played in this run
  void advance() { ++out_; }
  // The hole (start, duration) to announce before an answer to input that ended at `end`; the
  // answer then starts at `end`. nullopt when it starts right after what was played.
  struct Hole {
    std::uint64_t start = 0, duration = 0;
  };
  std::optional<Hole> start_at(std::uint64_t end);
  void restart() { base_ = out_ = 0; }

 private:
  std::uint64_t n_, d_, base_ = 0, out_ = 0;
};

// A message and its detail (an element error's two parts).
struct SynthProblem {
  std::string message, detail;
};

// What the relative-trace choice picked, as lda-synth posts it ("lda-synth-choice").
// Which criterion ranks the p-subsets of the choice (section 7 names both): eq. (12)'s relative
// trace, or the determinant criterion (rank_subsets_by_determinant; needs the class scatters).
enum class ChoiceCriterion { kRelativeTrace, kDeterminant };
const char* to_string(ChoiceCriterion c);

struct SynthChoice {
  ChoiceCriterion criterion = ChoiceCriterion::kRelativeTrace;
  std::size_t count = 0, classes = 0;
  std::string chosen;               // the subset's name, "M1-M2-M4-M5"
  std::vector<std::string> labels;  // its members
  double relative_trace = 0, between_trace = 0, total_trace = 0;
  double determinant = 0;        // ln |S_p| - ln |S_wc| of the chosen (criterion kDeterminant only)
  std::vector<std::string> top;  // the best subsets, best first
  std::vector<double> top_relative_trace;
  std::vector<std::size_t> members;  // class indices of the chosen
};

struct SynthOptions {
  LdaOptions lda;
  LearnFrom learn_from = LearnFrom::kLabels;
  SynthesisAnchor anchor = SynthesisAnchor::kGrandMean;
  std::string blend;             // ';'-separated blends (parse_blends)
  std::size_t select_count = 0;  // > 0: the relative-trace choice of this many, after the blends
  std::size_t choice_top = 5;    // subsets listed in the choice
  ChoiceCriterion criterion = ChoiceCriterion::kRelativeTrace;  // what ranks the subsets
  PlaybackOptions playback;    // rate, frame counts, duration, max_speed, rest_hold
  std::string model_location;  // the model file: loaded at start, saved at EOS ("": none)
};

// When the stage plays (lda-synth's trigger).
enum class SynthTrigger {
  kEos,      // the configured programme at the end of training (EOS)
  kAction,   // the configured programme when asked (the "synthesise" action)
  kImitate,  // each classified (or labelled) input sequence answered with its class's synthesis
};
// Whether the configured programme ends with the relative-trace choice (lda-synth's select).
enum class SynthSelect { kNone, kAuto };

// lda-synth's properties in core terms (docs/elements.md, "lda-synth"), one field each; the
// initialisers are the properties' defaults. The output frame rate is the element's.
struct SynthSettings {
  SampleSpace space = SampleSpace::kSpatial;
  SynthesisAnchor anchor = SynthesisAnchor::kGrandMean;
  std::string blend;
  SynthSelect select = SynthSelect::kNone;
  unsigned select_count = 4;
  ChoiceCriterion criterion = ChoiceCriterion::kRelativeTrace;
  SynthTrigger trigger = SynthTrigger::kEos;
  LearnFrom learn_from = LearnFrom::kLabels;
  unsigned frames_per_behaviour = 0;
  double behaviour_duration = 0.0;
  double max_speed = 0.0;
  double rest_hold = 0.5;
  std::string model_location;
  bool keep_scatter = false;
};

// The relative-trace subsets the choice lists (lda-synth-choice's "top").
inline constexpr std::size_t kChoiceTop = 5;

// A session's options for these settings, at `rate` output frames per second.
SynthOptions synth_options(const SynthSettings& s, double rate);

// One run of the lda-synth stage without GStreamer: the statistics (loaded from the model file,
// learned from the stream), the stream they must fit, what each sequence is learned as, the
// imitate answers, and the programme the eos / action triggers play.
class SynthSession {
 public:
  // Throws mimic::Error from parse_blends (the blend part named).
  explicit SynthSession(SynthOptions options);

  const SynthOptions& options() const { return o_; }
  const LdaModel& model() const { return model_; }
  const std::vector<BlendSpec>& blends() const { return blends_; }
  // The stream's layout, else the loaded model's; nullopt before either.
  const std::optional<Layout>& layout() const { return layout_; }
  int frames() const { return frames_; }  // q of the stream (0 before its caps)

  // Takes model_location's writer lock (held until the session ends: a second writer is refused;
  // save() takes it when load() did not) and loads the file when it exists (false otherwise).
  // Throws mimic::Error: another process writes it, a damaged file, or "F holds a spatial model,
  // but space=spatiotemporal".
  bool load();
  bool loaded() const { return loaded_; }
  // The state is saved as checkpoints (base/checkpoint.hpp). Following ipca's model (a pair:
  // save_checkpoint at each of the model's checkpoints, naming it in the PAIR record), or else as
  // a series of its own. save(), at the end: when model_location is set and a class was learned
  // (after save_checkpoint: only when something was learned since). A state loaded from a pair's
  // checkpoint starts a series of its own, so that its own saves never pass for the model's.
  void save();
  void save_checkpoint(const std::string& leader, CheckpointId id);

  // The stream's sequences: `layout`, `frames` each. What does not fit the learned statistics
  // (their shape, the marker names, or the bones), else nullopt and the stream is taken.
  std::optional<SynthProblem> set_stream(const Layout& layout, int frames);

  // Learns `seq` as learn_as() says. `as` empty: not learned; `warning`: for the first sequence
  // with nothing at all to learn from (a classifier's rejection is normal), what such sequences
  // lack. Throws mimic::Error from LdaModel::add.
  struct Learned {
    std::string as;
    std::string warning;
  };
  Learned learn(Sequence seq, const std::optional<Decision>& decision);

  // The imitate answer to a sequence: the programme of the class imitation_answer() names.
  // nullopt when there is none; `not_learned` is then set, the first time only, to a behaviour
  // that was asked for but never learned. Throws mimic::Error from synthesis and playback.
  std::optional<Programme> answer(const std::string& label, const std::optional<Decision>& decision,
                                  std::string* not_learned);

  // What the eos / action triggers play (configured_behaviours(), laid out by plan_playback()),
  // and the relative-trace choice when select_count > 0. Throws mimic::Error.
  Programme configured(std::optional<SynthChoice>* choice);

  // Nothing learned: the error to report (error = true: the end of training, so it is an error),
  // or nullopt when there is training data.
  std::optional<SynthProblem> no_training() const;

  // The layout of programmes in time: the mean span of the learned sequences, their q, dims.
  PlaybackOptions playback() const;

 private:
  SynthOptions o_;
  std::vector<BlendSpec> blends_;
  LdaModel model_;
  std::optional<Layout> layout_;
  int frames_ = 0;
  bool loaded_ = false;
  std::optional<CheckpointFile> file_;
  bool paired_ = false;   // saved as a checkpoint of the leader in this session
  bool changed_ = false;  // learned since the load or the last save
  double span_sum_ = 0;
  std::size_t span_count_ = 0;
  bool warned_unlearned_ = false, warned_unanswered_ = false;
};

}  // namespace mimic
