#include "elements/seqbuffer_settings.hpp"

#include <limits>

namespace mimic::gst {

namespace {

constexpr EnumValue<SegmentMode> mode_values[] = {
    {SegmentMode::window, "window", "Fixed windows of window seconds (or window-frames) every hop"},
    {SegmentMode::motion, "motion",
     "From leaving the rest pose to being back at rest or holding a pose (motion-threshold, "
     "hold-time)"},
    {SegmentMode::labels, "labels",
     "Runs of the same label (label meta, marker file label column or ranges-location)"}};

constexpr EnumValue<mimic::NormaliseSetting> normalise_values[] = {
    {mimic::NormaliseSetting::none, "none", "Coordinates as they come"},
    {mimic::NormaliseSetting::root, "root", "Translate the root marker to the origin"},
    {mimic::NormaliseSetting::root_scale, "root-scale",
     "Translate the root marker to the origin and divide by the body length (scale-markers)"},
    {mimic::NormaliseSetting::centroid_scale, "centroid-scale",
     "Translate the centroid of all markers to the origin and divide by their spread"},
    {mimic::NormaliseSetting::automatic, "auto",
     "What `mimic eval` does by default, chosen from the layout's marker names (docs/"
     "evaluation.md)"}};

constexpr EnumValue<mimic::ReferenceSetting> root_reference_values[] = {
    {mimic::ReferenceSetting::frame, "frame", "Each frame's own root position (removes travel)"},
    {mimic::ReferenceSetting::first, "first", "The root position of the sequence's first frame"},
    {mimic::ReferenceSetting::automatic, "auto",
     "The default preparation's choice (as `mimic eval`)"}};

}  // namespace

const Properties<SeqBufferSettings>& seqbuffer_properties() {
  using S = SeqBufferSettings;
  const auto when = Mutable::ready;
  static const auto p =
      Properties<SeqBufferSettings>()
          .enumeration<mimic::SegmentMode>(
              "mode", "Mode", "How the stream is cut into behaviour segments", &S::mode,
              enum_type("GstSeqBufferMode", mode_values), when)
          .number<guint>(
              "frames", "Frames (q)",
              "Frames per output sequence: each segment is resampled by time to q equally "
              "spaced frames",
              &S::frames, 2u, 4096u, when)
          .number<double>("window", "Window (s)",
                          "mode=window: window length in seconds (unless window-frames is set)",
                          &S::window, 1e-3, 3600.0, when)
          .number<double>(
              "hop", "Hop (s)",
              "mode=window: seconds between window starts; 0 = the window length (no overlap)",
              &S::hop, 0.0, 3600.0, when)
          .number<guint>("window-frames", "Window (frames)",
                         "mode=window: window length in frames; 0 = use window (seconds)",
                         &S::window_frames, 0u, guint(G_MAXINT), when)
          .number<guint>("hop-frames", "Hop (frames)",
                         "mode=window with window-frames: frames between window starts; 0 = "
                         "window-frames",
                         &S::hop_frames, 0u, guint(G_MAXINT), when)
          .number<double>(
              "min-duration", "Minimum duration (s)",
              "motion and labels segments shorter than this are dropped, as are partial "
              "segments of any mode at the end of the stream",
              &S::min_duration, 0.0, 3600.0, when)
          .number<double>("max-duration", "Maximum duration (s)",
                          "motion and labels segments are cut at this length; 0 = no limit",
                          &S::max_duration, 0.0, 3600.0, when)
          .number<double>(
              "motion-threshold", "Motion threshold",
              "mode=motion: a segment starts when some marker is farther than this fraction "
              "of the body size (rest pose bounding-box diagonal) from its rest position",
              &S::motion_threshold, 1e-6, 10.0, when)
          .number<double>(
              "hysteresis", "Hysteresis",
              "mode=motion: back at rest when every marker is within motion-threshold * "
              "hysteresis",
              &S::hysteresis, 1e-3, 1.0, when)
          .number<double>(
              "still-time", "Still time (s)",
              "mode=motion: the rest pose is the median of the first still-time seconds of "
              "stillness, and is re-estimated whenever the figure holds still this long near "
              "it",
              &S::still_time, 1e-3, 60.0, when)
          .number<double>(
              "still-threshold", "Still threshold",
              "mode=motion: still when every marker stays within a box whose diagonal is this "
              "fraction of the body size",
              &S::still_threshold, 1e-6, 10.0, when)
          .number<double>(
              "hold-time", "Hold time (s)",
              "mode=motion: holding a pose away from rest this long ends the segment where the "
              "hold began, and the held pose becomes the rest pose; shorter holds are part of "
              "the behaviour (>= still-time)",
              &S::hold_time, 1e-3, 60.0, when)
          .number<double>(
              "max-gap", "Maximum gap (s)",
              "A marker missing for up to this long is filled by interpolation in time; a "
              "longer gap drops the segment (inf = every gap is filled, as `mimic eval`)",
              &S::max_gap, 0.0, std::numeric_limits<double>::infinity(), when)
          .number<double>(
              "max-missing", "Maximum missing fraction",
              "A segment with a larger fraction of missing marker samples (or a marker never "
              "seen) is dropped with a warning",
              &S::max_missing, 0.0, 1.0, when)
          .enumeration<mimic::NormaliseSetting>(
              "normalise", "Normalise",
              "Normalisation of each sequence, for data from different bodies (auto: "
              "as `mimic eval`, from the layout's marker names)",
              &S::normalise, enum_type("GstSeqBufferNormalise", normalise_values), when)
          .string("root-marker", "Root marker",
                  "Marker moved to the origin by normalise=root|root-scale; in mode=motion, poses "
                  "are also compared relative to it",
                  &S::root_marker, when)
          .enumeration<mimic::ReferenceSetting>(
              "root-reference", "Root reference",
              "Which root (or centroid) position normalisation subtracts", &S::root_reference,
              enum_type("GstSeqBufferRootReference", root_reference_values), when)
          .string("scale-markers", "Scale markers",
                  "\"a,b\": normalise=root-scale divides by the distance between these markers "
                  "(median over the sequence)",
                  &S::scale_markers, when)
          .path("ranges-location", "Ranges location",
                "File of labelled time ranges \"start,end,label\" (docs/formats.md); its labels "
                "replace the frames' own, in every mode",
                &S::ranges_location, PathKind::input, when)
          .string("rest-label", "Rest label",
                  "mode=labels: runs with this label (and unlabelled runs) are not behaviours",
                  &S::rest_label, when)
          .boolean("drop-unlabelled", "Drop unlabelled",
                   "mode=window|motion: drop segments none of whose frames has a label",
                   &S::drop_unlabelled, when)
          .boolean("emit-partial", "Emit partial",
                   "At EOS, emit the segment in progress (if at least min-duration long) instead "
                   "of dropping it",
                   &S::emit_partial, when)
          .enumeration("meta", "Meta", "video/x-raw input: which marker meta to read", &S::meta,
                       meta_source_type(), when)
          .boolean("post-messages", "Post messages",
                   "Post an element message \"seqbuffer\" per segment, kept or dropped "
                   "(timestamp, stream-time, running-time, duration, label, frames, partial, "
                   "kept, reason, message)",
                   &S::post_messages, when)
          .readonly("sequences", "Sequences", "Sequences pushed since the last start",
                    &S::sequences)
          .readonly("dropped", "Dropped",
                    "Segments dropped since the last start (too short, missing data, unlabelled, "
                    "partial)",
                    &S::dropped);
  return p;
}

}  // namespace mimic::gst
