#include "elements/lda_synth_settings.hpp"

#include "elements/enums.hpp"

namespace mimic::gst {

namespace {

constexpr EnumValue<SynthesisAnchor> anchor_values[] = {
    {SynthesisAnchor::kGrandMean, "grand-mean",
     "X' = m + E_B a_i: the class mean seen through the between-class eigen behaviours"},
    {SynthesisAnchor::kClassMean, "class-mean", "X' = m_i + E_B a_i: eq. (11) as printed"}};

constexpr EnumValue<SynthSelect> select_values[] = {
    {SynthSelect::kNone, "none", "No relative-trace choice"},
    {SynthSelect::kAuto, "auto",
     "Choose the select-count most dissimilar behaviours (eq. 12), post them and play them"}};

constexpr EnumValue<ChoiceCriterion> criterion_values[] = {
    {ChoiceCriterion::kRelativeTrace, "relative-trace",
     "Eq. (12): the relative trace tr S_B(P) / tr S_p(P) of the subset"},
    {ChoiceCriterion::kDeterminant, "determinant",
     "Section 7's determinant criterion ln |S_p(P)| - ln |S_wc(P)| (keeps each class's "
     "scatter matrix)"}};

constexpr EnumValue<SynthTrigger> trigger_values[] = {
    {SynthTrigger::kEos, "eos", "Synthesise at the end of training (EOS), then forward EOS"},
    {SynthTrigger::kAction, "action",
     "Synthesise when the \"synthesise\" action signal is emitted"},
    {SynthTrigger::kImitate, "imitate",
     "Answer each classified (or labelled) input sequence with its class's synthesis"}};

constexpr EnumValue<LearnFrom> learn_from_values[] = {
    {LearnFrom::kLabels, "labels",
     "Learn each sequence as its label (MimicLabelMeta, the ground truth); a classification "
     "is never learned"},
    {LearnFrom::kClassification, "classification",
     "Learn only the sequences the classifier learned (MimicClassificationMeta learned=true, "
     "not unknown), as the class it decided; the label meta is never read for learning "
     "(self-training)"},
    {LearnFrom::kBoth, "both",
     "A sequence with a classification meta is learned as with 'classification', one "
     "without as with 'labels' (training, then self-training, in one stream)"}};

}  // namespace

const Properties<LdaSynthSettings>& lda_synth_properties() {
  using S = LdaSynthSettings;
  const auto when = Mutable::ready;
  static const auto p =
      Properties<LdaSynthSettings>()
          .enumeration<SampleSpace>(
              "space", "Sample space",
              "Space of the scatter matrices: spatial (frames) or spatiotemporal (whole "
              "sequences)",
              &S::space, sample_space_type(), when)
          .enumeration<SynthesisAnchor>(
              "anchor", "Synthesis anchor",
              "What eq. (11) adds to E_B a_i: the grand mean (reconstruction form) or the "
              "class mean (as printed)",
              &S::anchor, enum_type("GstLdaSynthAnchor", anchor_values), when)
          .string("blend", "Blends",
                  "Blends to synthesise, e.g. \"M2+M5\" or \"M1:0.5+M4\"; several separated by "
                  "';' are played one after another (empty: none)",
                  &S::blend, when)
          .enumeration<SynthSelect>(
              "select", "Select",
              "Relative-trace choice of the select-count most dissimilar behaviours "
              "(posted as \"lda-synth-choice\" and played after the blends)",
              &S::select, enum_type("GstLdaSynthSelect", select_values), when)
          .number<guint>("select-count", "Select count",
                         "p, the number of behaviours the relative-trace choice picks",
                         &S::select_count, 2u, 64u, when)
          .enumeration<ChoiceCriterion>(
              "criterion", "Choice criterion",
              "What ranks the subsets of the choice: the relative trace (eq. 12) or the "
              "determinant criterion ln |S_p| - ln |S_wc| that section 7 names beside it "
              "(determinant implies keep-scatter)",
              &S::criterion, enum_type("GstLdaSynthCriterion", criterion_values), when)
          .enumeration<SynthTrigger>(
              "trigger", "Trigger",
              "When to synthesise: at EOS, on the \"synthesise\" action signal, or "
              "answering each classified input sequence (imitate)",
              &S::trigger, enum_type("GstLdaSynthTrigger", trigger_values), when)
          .enumeration<LearnFrom>(
              "learn-from", "Learn from",
              "What a sequence is learned as: its label (labels: the ground truth), the "
              "class a classifier such as ipca learned it as (classification: "
              "MimicClassificationMeta learned=true; the label is never read, as in "
              "self-training), or the classification when there is one, else the label "
              "(both)",
              &S::learn_from, enum_type("GstLdaSynthLearnFrom", learn_from_values), when)
          .fraction("framerate", "Frame rate", "Output frames per second", &S::framerate, {1, 1},
                    {1000, 1}, when)
          .number<guint>("frames-per-behaviour", "Frames per behaviour",
                         "Output frames of each played behaviour (0: from behaviour-duration)",
                         &S::frames_per_behaviour, 0u, 1000000u, when)
          .number<double>(
              "behaviour-duration", "Behaviour duration",
              "Seconds each played behaviour lasts, round(duration * framerate) frames (0: the "
              "mean span of the learned sequences, else q frames)",
              &S::behaviour_duration, 0.0, 3600.0, when)
          .number<double>(
              "max-speed", "Maximum marker speed",
              "Bound on any marker's speed in coordinate units (px) per second; > 0 plays "
              "behaviours from and back to rest with transitions within it (slowing too fast "
              "behaviours), 0 plays them back to back as they are",
              &S::max_speed, 0.0, 1e9, when)
          .number<double>(
              "rest-hold", "Rest hold",
              "Seconds held at rest before, between and after behaviours (only with max-speed "
              "> 0)",
              &S::rest_hold, 0.0, 60.0, when)
          .path("model-location", "Model location",
                "LDA model file (the class statistics): loaded at start when it exists, saved "
                "atomically at EOS (empty: none)",
                &S::model_location, PathKind::both, when)
          .alias("state-location", "model-location")
          .boolean("keep-scatter", "Keep scatter",
                   "Keep each class's full scatter matrix (synthesis and the relative trace need "
                   "only its trace)",
                   &S::keep_scatter, when)
          .boolean("post-messages", "Post messages",
                   "Post an element message \"lda-synth\" per played behaviour (label, pts, "
                   "frames, timestamp, stream-time, running-time, duration)",
                   &S::post_messages, when)
          .readonly("learned", "Learned", "Sequences learned (see learn-from) since the last start",
                    &S::learned)
          .readonly("ignored", "Ignored",
                    "Sequences not learned (see learn-from) since the last start", &S::ignored)
          .readonly("answered", "Answered", "Input sequences answered (trigger=imitate)",
                    &S::answered)
          .readonly("frames-pushed", "Frames pushed", "Output frames since the last start",
                    &S::frames_pushed);
  return p;
}

}  // namespace mimic::gst
