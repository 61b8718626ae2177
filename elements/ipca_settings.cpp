#include "elements/ipca_settings.hpp"

#include <limits>

#include "elements/enums.hpp"

namespace mimic::gst::ipca {

namespace {

constexpr EnumValue<Method> method_values[] = {
    {Method::new_training, "new-training", "Eigenspace frozen after the initial training"},
    {Method::nonincremental_online, "nonincremental-online", "On-line, k fixed"},
    {Method::incremental_online, "incremental-online", "On-line, k grown by the criterion"},
    {Method::nonincremental_offline, "nonincremental-offline",
     "Batch PCA over all samples, k fixed"},
    {Method::incremental_offline, "incremental-offline", "Batch PCA over all samples, k grown"}};

constexpr EnumValue<Criterion> criterion_values[] = {
    {Criterion::none, "none", "Never grow k"},
    {Criterion::sample, "sample", "Criterion 1: the new sample's reconstruction error"},
    {Criterion::total, "total", "Criterion 2: the total reconstruction error"},
    {Criterion::either, "either", "Criterion 1 or criterion 2"}};

constexpr EnumValue<ThresholdForm> form_values[] = {
    {ThresholdForm::relative, "relative", "Fractions of the corresponding totals"},
    {ThresholdForm::absolute, "absolute", "Squared Frobenius norms (data units squared)"}};

constexpr EnumValue<IpcaMode> mode_values[] = {
    {IpcaMode::train, "train", "Learn labelled sequences (unlabelled ones are only classified)"},
    {IpcaMode::classify, "classify", "Classify every sequence, learn nothing"},
    {IpcaMode::self_train, "self-train",
     "Classify, and learn as the class found when the gate passes"}};

constexpr EnumValue<ClassifyBy> classify_by_values[] = {
    {ClassifyBy::class_mean, "class-mean", "Nearest class mean in the eigenspace"},
    {ClassifyBy::nearest_neighbour, "nearest-neighbour",
     "Nearest stored sample of a class (needs store-per-class)"},
    {ClassifyBy::warped_neighbour, "warped-neighbour",
     "Nearest stored sample under time warping of the per-frame eigenspace coefficients "
     "(warp-window, warp-velocity, mirror; needs store-per-class), as `mimic eval`"}};

constexpr EnumValue<OnlineUpdate> online_update_values[] = {
    {OnlineUpdate::exact, "exact",
     "The exact d x d scatter (eqs. (1), (3)): the eigenspace equals batch PCA of all samples"},
    {OnlineUpdate::reconstructed, "reconstructed",
     "The paper's (section 5): from the new sample and the reconstructions of the old ones, "
     "keeping only the k eigenpairs, the mean and the class statistics"}};

constexpr EnumValue<TotalForm> total_form_values[] = {
    {TotalForm::squared, "squared",
     "Sum of squared reconstruction errors about the new mean (relative: over trace(S'))"},
    {TotalForm::printed, "printed",
     "As printed (eq. (4)): sum of the error norms with the old mean (relative: over the sum "
     "of ||X_i - m||, off-line methods only)"}};

}  // namespace

Config make_config(const Settings& s) {
  Config c = defaults();
  c.space = s.space;
  c.method = s.method;
  c.k = int(s.k);
  c.k_at_most_dimension = !s.k_set && c.k_at_most_dimension;
  c.k_max = int(s.k_max);
  c.criterion = s.criterion;
  const bool rel = s.form == ThresholdForm::relative;
  c.sample_threshold = {s.sample_threshold, rel};
  c.total_threshold = {s.total_threshold, rel};
  c.forgetting = s.forgetting;
  c.online_update = s.online_update;
  c.total_form = s.total_form;
  c.store_per_class = s.store_per_class;
  c.classify_by = s.classify_by;
  c.warp.window = s.warp_window;
  c.warp.velocity = s.warp_velocity;
  c.warp.displacement = s.warp_displacement;
  c.warp.shortlist_rows = int(s.warp_shortlist_rows);
  c.warp.shortlist_classes = int(s.warp_shortlist_classes);
  c.warp.mirror = s.mirror;
  c.unknown = {s.unknown, true};
  c.unknown_distance = {s.unknown_distance, true};
  return c;
}

const Properties<Settings>& properties() {
  using S = Settings;
  static const auto p =
      Properties<Settings>()
          .enumeration("space", "Sample space", "How a sequence X_i is seen", &S::space,
                       sample_space_type(), Mutable::ready)
          .enumeration("method", "Method", "Which of the paper's five methods learns", &S::method,
                       enum_type("GstIpcaMethod", method_values), Mutable::ready)
          .number("k", "k",
                  "Eigen behaviours used (the initial k for the incremental methods); by default "
                  "at most the frame dimension d (min(16, d)), set explicitly it must be at most d",
                  &S::k, 1u, 4096u, Mutable::ready)
          .number("k-max", "Maximum k",
                  "Ceiling for growth (0: the dimension, or k for the truncated solver)", &S::k_max,
                  0u, 1u << 20, Mutable::ready)
          .enumeration("criterion", "Growth criterion",
                       "When the incremental methods grow k to k + 1", &S::criterion,
                       enum_type("GstIpcaCriterion", criterion_values), Mutable::ready)
          .number("sample-threshold", "Criterion 1 threshold",
                  "Grow when the new sample's reconstruction error exceeds this",
                  &S::sample_threshold, 0.0, G_MAXDOUBLE, Mutable::ready)
          .number("total-threshold", "Criterion 2 threshold",
                  "Grow when the total reconstruction error exceeds this", &S::total_threshold, 0.0,
                  G_MAXDOUBLE, Mutable::ready)
          .enumeration("threshold-form", "Threshold form",
                       "relative: fractions of the sample's squared distance from the mean "
                       "(criterion 1) or of the scatter's trace (criterion 2); absolute: squared "
                       "norms",
                       &S::form, enum_type("GstIpcaThresholdForm", form_values), Mutable::ready)
          .enumeration("total-form", "Criterion 2 form",
                       "squared: summed squared errors about the new mean (the default); printed: "
                       "summed norms with the old mean, as eq. (4) is printed (its relative form "
                       "needs an off-line method; on-line methods take an absolute threshold)",
                       &S::total_form, enum_type("GstIpcaTotalForm", total_form_values),
                       Mutable::ready)
          .enumeration("online-update", "On-line update",
                       "How the on-line methods update the eigenspace: exact (the d x d scatter, "
                       "equal to batch PCA; the default) or reconstructed (the paper's section 5: "
                       "from the new sample and the reconstructions of the old ones)",
                       &S::online_update, enum_type("GstIpcaOnlineUpdate", online_update_values),
                       Mutable::ready)
          .enumeration("mode", "Mode", "What is done with each sequence", &S::mode,
                       enum_type("GstIpcaMode", mode_values), Mutable::playing)
          .path("model-location", "Model location",
                "Model file: loaded at start when it exists (its configuration then wins over the "
                "properties), saved atomically at EOS and every save-interval updates; none when "
                "unset",
                &S::model_location, PathKind::both, Mutable::ready)
          .path("initial-location", "Initial labelled set",
                "The paper's off-line start (section 4.1): labelled marker recordings (a marker "
                "file with a label column, or a folder of .csv marker files), read at start, cut "
                "at their label boundaries and prepared as the stream's sequences (the caps' "
                "frames and normalise), learned by one batch PCA before the first sequence; the "
                "stream is then learned on-line. Only for a new model (refused when model-location "
                "holds one); in classify mode it stands in for the model. Empty: on-line from the "
                "first sequence",
                &S::initial_location, PathKind::input, Mutable::ready)
          .path("initial-ranges-location", "Initial labels",
                "initial-location's labels as labelled time ranges (docs/formats.md), for "
                "recordings whose frames carry none (empty: the recordings' own labels)",
                &S::initial_ranges, PathKind::input, Mutable::ready)
          .number("save-interval", "Save interval",
                  "Also save the model after every this many learned sequences (0: only at EOS)",
                  &S::save_interval, 0u, G_MAXUINT, Mutable::ready)
          .enumeration("classify-by", "Classify by", "How the nearest behaviour is found",
                       &S::classify_by, enum_type("GstIpcaClassifyBy", classify_by_values),
                       Mutable::ready)
          .number("store-per-class", "Store per class",
                  "Samples kept per class for nearest-neighbour classification",
                  &S::store_per_class, 0u, 1u << 20, Mutable::ready)
          .number("warp-window", "Warping window",
                  "classify-by=warped-neighbour: the band of the time warping, a fraction of the "
                  "sequence (frame i meets frames i +- round(window (q - 1)); 0: frame by frame)",
                  &S::warp_window, 0.0, 1.0, Mutable::ready)
          .number("warp-velocity", "Warping velocity weight",
                  "classify-by=warped-neighbour: weight of the coefficients' velocity appended to "
                  "each frame's (0: positions only)",
                  &S::warp_velocity, 0.0, 1000.0, Mutable::ready)
          .number("warp-displacement", "Warping displacement weight",
                  "classify-by=warped-neighbour: weight of each frame's coefficients minus the "
                  "first frame's (the motion from the initial pose) appended to each frame's "
                  "(0: off; doubles the classification time)",
                  &S::warp_displacement, 0.0, 1000.0, Mutable::ready)
          .number("warp-shortlist-rows", "Warping shortlist rows",
                  "classify-by=warped-neighbour: shortlist the nearest classes by the search over "
                  "only this many leading rows of each frame's features (8 at k 16: the first 8 "
                  "coefficients), then search their exemplars over all the rows (not exact: a "
                  "class left out is never the decision nor the runner-up; 0: off, the exact "
                  "search)",
                  &S::warp_shortlist_rows, 0u, guint(kMaxK), Mutable::ready)
          .number("warp-shortlist-classes", "Warping shortlist classes",
                  "classify-by=warped-neighbour with warp-shortlist-rows: the classes the "
                  "shortlist keeps (the runner-up, for the margin and the gate, is the second "
                  "of them)",
                  &S::warp_shortlist_classes, 2u, guint(kMaxShortlistClasses), Mutable::ready)
          .number("mirror", "Mirrored matches",
                  "classify-by=warped-neighbour: also match the sequence mirrored left to right "
                  "(left-handed performers; needs l_/r_-style marker names) and take it when its "
                  "distance is below this many times the direct one (0: off)",
                  &S::mirror, 0.0, 10.0, Mutable::ready)
          .number("unknown-threshold", "Unknown threshold",
                  "A sequence is unknown when its reconstruction error exceeds this many times the "
                  "mean of the learned samples (0: never)",
                  &S::unknown, 0.0, G_MAXDOUBLE, Mutable::ready)
          .number(
              "unknown-distance", "Unknown distance",
              "classify-by=warped-neighbour: a sequence is unknown when its distance to the "
              "nearest class exceeds this many times the reference spread: the pooled within-class "
              "spread, at least the between-class spread (0: never)",
              &S::unknown_distance, 0.0, G_MAXDOUBLE, Mutable::ready)
          .number("gate-min-margin", "Gate: minimum margin",
                  "Self-training learns a sequence only when its margin over the runner-up is at "
                  "least this",
                  &S::gate_min_margin, 0.0, G_MAXDOUBLE, Mutable::playing)
          .number("gate-min-relative-margin", "Gate: minimum relative margin",
                  "Self-training: minimum margin / runner-up distance",
                  &S::gate_min_relative_margin, 0.0, 1.0, Mutable::playing)
          .number("gate-max-distance", "Gate: maximum distance",
                  "Self-training: maximum eigenspace distance to the class found",
                  &S::gate_max_distance, 0.0, std::numeric_limits<double>::infinity(),
                  Mutable::playing)
          .number("forgetting", "Forgetting",
                  "Old statistics are multiplied by this at each update (1: none)", &S::forgetting,
                  1e-6, 1.0, Mutable::ready)
          .boolean("post-messages", "Post messages",
                   "Post ipca-classification and ipca-growth element messages", &S::post_messages,
                   Mutable::playing)
          .readonly("sequences", "Sequences", "Sequences received", &S::sequences)
          .readonly("classified", "Classified", "Sequences classified", &S::classified)
          .readonly("learned", "Learned", "Sequences learned", &S::learned)
          .readonly("current-k", "Current k", "Eigen behaviours in use now", &S::current_k);
  return p;
}

}  // namespace mimic::gst::ipca
