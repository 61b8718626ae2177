// What the seqbuffer stage does around the Segmenter (core/segment.hpp), without GStreamer: its
// settings (the element's properties, with core/preparation.hpp's defaults, the ones `mimic eval`
// uses), the segmentation and preparation they make for a layout, the latency the stage adds to a
// pipeline, and what it reports of the frames it skips and the segments it drops. The element
// reads frames from buffers, pushes the sequences this returns and posts the notices it gives.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "core/preparation.hpp"
#include "core/segment.hpp"

namespace mimic {

// normalise: core's Normalisation, or automatic = what the default preparation chooses for the
// layout (auto_normalise), known when the layout is. The order is seqbuffer's enum's.
enum class NormaliseSetting { none, root, root_scale, centroid_scale, automatic };
// root-reference: core's RootReference, or automatic = the preparation's choice.
enum class ReferenceSetting { frame, first, automatic };

// seqbuffer's segmentation and preparation properties (docs/elements.md, "seqbuffer"), one field
// each; the initialisers are the properties' defaults.
struct SegmentSettings {
  SegmentMode mode = SegmentMode::window;
  unsigned frames = unsigned(kDefaultFrames);
  double window = 4.0;
  double hop = 0.0;
  unsigned window_frames = 0;
  unsigned hop_frames = 0;
  double min_duration = 0.5;
  double max_duration = 10.0;
  double motion_threshold = 0.1;
  double hysteresis = 0.5;
  double still_time = 0.5;
  double still_threshold = 0.02;
  double hold_time = 2.0;
  double max_gap = kDefaultMaxGap;
  double max_missing = kDefaultMaxMissing;
  NormaliseSetting normalise = NormaliseSetting::automatic;
  std::string root_marker;
  ReferenceSetting root_reference = ReferenceSetting::automatic;
  std::string scale_markers;  // "a,b"
  std::string ranges_location;
  std::string rest_label = "rest";
  bool drop_unlabelled = false;
  bool emit_partial = true;
};

// The segmentation these settings make, without the ranges file; its preparation has only the
// frame count and the gap limits (the normalisation needs the layout: SegmentStream::start).
SegmentConfig segment_config(const SegmentSettings& s);

// The preparation settings as preparation_from_properties() reads them: the "auto" ones and the
// unset marker names are left out, so that the core's defaults decide them for the layout.
std::vector<std::pair<std::string, std::string>> preparation_properties(const SegmentSettings& s);

// What is wrong with settings that no layout can fix (scale-markers that are not two names
// "a,b"), or nullopt.
std::optional<std::string> settings_problem(const SegmentSettings& s);

// A warning for the element to post: its message and its detail.
struct SegmentNotice {
  std::string message, detail;
};

// The latency the stage adds to a pipeline (docs/elements.md, "Latency"): a sequence leaves when
// its segment is complete, up to completion_latency_ns() after its first frame (its PTS). Times
// in nanoseconds; kNone (GStreamer's GST_CLOCK_TIME_NONE) is unknown or unlimited.
class SegmentLatency {
 public:
  static constexpr std::uint64_t kNone = std::numeric_limits<std::uint64_t>::max();

  explicit SegmentLatency(SegmentConfig config = {}) : config_(std::move(config)) {}

  // The settings to answer for, keeping what was learned of the input (before a start: the
  // properties as they are now).
  void set_config(SegmentConfig config) { config_ = std::move(config); }
  // A new run with these settings: the input's frame interval is not known, nothing reported.
  void restart(SegmentConfig config);

  // The input's frames are `interval` apart (kNone: not known, counted as 0). True when this
  // changes a latency already reported: the pipeline should be told (a LATENCY message).
  bool set_interval(std::uint64_t interval);
  std::uint64_t interval() const { return interval_; }

  // Ours now: kNone when the segments have no bound (max-duration 0 in motion or labels mode).
  std::uint64_t own() const;

  // The answer to a latency query that upstream answered with min and max (kNone: unlimited):
  // ours added to both; without a bound the maximum is unlimited and nothing can be added to the
  // minimum (clock-synchronised sinks downstream then need sync=false). Recorded as reported.
  struct Answer {
    std::uint64_t own = kNone, min = 0, max = kNone;
  };
  Answer answer(std::uint64_t upstream_min, std::uint64_t upstream_max);

 private:
  SegmentConfig config_;
  std::uint64_t interval_ = kNone, reported_ = kNone;
};

// One run of the seqbuffer stage without GStreamer: the segmentation of the settings, made for
// the stream's layout once it is known (the same preparation `mimic eval` makes of these
// properties), the frames pushed through it, and the reports: the first frame skipped for its
// time, the first segment dropped for missing data of each reason (further ones are counted),
// and at the end a summary and what made no sequence at all.
class SegmentStream {
 public:
  // `ranges` from the settings' ranges_location (read by the caller, which names the file).
  SegmentStream(const SegmentSettings& settings, std::vector<LabelRange> ranges);

  // The segmentation in use; its preparation is the layout's once started.
  const SegmentConfig& config() const { return config_; }
  // The layout is known: the preparation for it and the segmenter. Throws mimic::Error when the
  // settings do not fit the layout (a marker it lacks, ...).
  void start(const Layout& layout);
  bool started() const { return seg_.has_value(); }
  const std::optional<Layout>& layout() const { return layout_; }
  // A new layout is coming: what the old one had (as flush()), then no layout.
  std::vector<SegmentResult> stop();

  // A frame (markers in the layout's order), after a discontinuity when `discont`: the segments
  // it completes; `discarded` when a discontinuity discarded what came before (the next sequence
  // starts a new run); `warning` the first time a frame whose time does not increase is skipped.
  // Throws mimic::Error from the segmenter, and before start().
  struct Pushed {
    std::vector<SegmentResult> results;
    bool discarded = false;
    std::optional<SegmentNotice> warning;
  };
  Pushed push(const Frame& frame, bool discont);
  // The frame of a video buffer at `time` (seconds) whose marker meta gave `meta` (the layout,
  // else nullptr: none) and `frame` (`source`: that meta's name and the setting that chose it);
  // `label` (the label meta) labels a frame that has none. The first meta's layout is the stream's:
  // start() it first. Before that the buffer is skipped (`warning` the first time, and counted for
  // end_notices()); without meta every marker is missing (gap filling decides); another layout is
  // an error.
  struct VideoFrame {
    std::optional<Frame> frame;  // to push; nullopt: skipped, or the error
    std::optional<SegmentNotice> warning, error;
  };
  struct MetaSource {
    std::string meta, setting;
  };
  VideoFrame video_frame(const Layout* meta, Frame frame, double time, const std::string& label,
                         const MetaSource& source);

  // The end of the stream: the segment in progress, emitted or dropped as emit_partial says.
  std::vector<SegmentResult> flush();
  // A flush: the segment in progress is forgotten.
  void reset();

  // Counts a dropped segment; the warning to post when it is the first one dropped for missing
  // data (max-missing, max-gap, no body length) of its reason.
  std::optional<SegmentNotice> dropped(const SegmentResult& r);
  std::uint64_t dropped(DropReason reason) const { return dropped_[std::size_t(reason)]; }

  // What to warn of at the end of the stream: how many segments were dropped for missing data, a
  // labels mode that found no labelled frame, video whose buffers never carried marker meta.
  std::vector<SegmentNotice> end_notices() const;

 private:
  std::vector<std::pair<std::string, std::string>> preparation_;
  SegmentConfig config_;
  std::optional<Layout> layout_;
  std::optional<Segmenter> seg_;
  std::array<std::uint64_t, kDropReasons> dropped_{};
  std::array<bool, kDropReasons> warned_{};
  bool warned_skipped_ = false;
  std::uint64_t no_meta_ = 0;  // video buffers skipped before the layout was known
};

}  // namespace mimic
