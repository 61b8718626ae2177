// Cutting a stream of frames into behaviour segments and making each one a sequence X_i
// (docs/elements.md, "seqbuffer"). One streaming Segmenter serves the seqbuffer element and the
// `mimic eval` commands (segment_all), so both cut the same segments.
//
// Modes:
//   window  fixed windows of `length` seconds (or frames), one every `hop`;
//   motion  a segment starts when the figure leaves its rest pose and ends when it is back at
//           rest, holds a pose for hold-time (that pose becomes the rest pose), or reaches
//           max-duration;
//   labels  a segment is a run of frames with the same label (frame labels, or a file of
//           labelled time ranges); runs labelled with the rest label or unlabelled are skipped.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <deque>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "base/read_file.hpp"
#include "core/markers.hpp"
#include "core/resample.hpp"

namespace mimic {

enum class SegmentMode { window, motion, labels };

struct WindowConfig {
  double length = 4.0;  // seconds
  double hop = 0.0;     // seconds between window starts; 0 = length (no overlap)
  // When length_frames > 0 windows are counted in frames instead: length_frames frames, one
  // every hop_frames (0 = length_frames).
  std::size_t length_frames = 0;
  std::size_t hop_frames = 0;
};

struct MotionConfig {
  // The figure leaves rest when some marker is farther than threshold * body size from its rest
  // position, and is back at rest when every marker is within threshold * hysteresis.
  double threshold = 0.1;
  double hysteresis = 0.5;  // in (0, 1]
  // The figure is still over a time T when every marker stayed within a box whose diagonal is at
  // most still_threshold * body size during the last T seconds.
  double still_threshold = 0.02;
  // Still for still_time at rest (never past threshold since the last segment): the rest pose is
  // re-estimated there (the per-marker median of those frames), so it follows a figure that
  // shifts its stance between behaviours.
  double still_time = 0.5;
  // Still for hold_time away from rest: the segment ends where the hold began and the held pose
  // becomes the rest pose (the figure settled into a new posture). Shorter holds, such as the
  // apex of a raise, are part of the behaviour. Must be >= still_time.
  double hold_time = 2.0;
  // The rest pose. When absent it is estimated: the per-marker median of the first still_time
  // seconds during which the figure is still.
  std::optional<Frame> rest_pose;
  // When set, poses are compared relative to this marker, so the figure may travel.
  std::string root;
};

// One labelled time range: frames with start <= time < end get `label`.
struct LabelRange {
  double start = 0.0;
  double end = 0.0;
  std::string label;
  std::size_t line = 0;  // line in its file, for messages
};

// Labelled time ranges file (docs/formats.md, "Labelled time ranges"): CSV "start,end,label",
// times in seconds, ranges in time order and not overlapping. Throws mimic::ParseError naming
// file:line:column.
// Labels: UTF-8 text of at most kMaxLabelBytes (base/text.hpp), no control characters.
std::vector<LabelRange> parse_label_ranges(std::string_view text, const std::string& source_name);
inline constexpr FileKind kRangesFileKind{"a ranges file", 16u << 20};
std::vector<LabelRange> read_label_ranges(const std::string& path);
// The label of time t; empty when no range holds it. `ranges` sorted as parse_label_ranges gives.
std::string_view label_at(std::span<const LabelRange> ranges, double t);

struct SegmentConfig {
  SegmentMode mode = SegmentMode::window;
  WindowConfig window;
  MotionConfig motion;
  // When non-empty, frames are labelled from these ranges (their own label is ignored), in every
  // mode: labels mode cuts at their boundaries, window and motion segments take the majority.
  std::vector<LabelRange> ranges;
  // motion and labels segments shorter than this are dropped (too_short), as are partial
  // segments of any mode at the end of the stream.
  double min_duration = 0.5;
  // motion and labels segments never last longer: they are cut at the last frame within this
  // length, or at a frame exactly at it (0 = no limit).
  double max_duration = 10.0;
  // Frames with this label are not a behaviour: labels mode skips their runs, and a motion
  // segment's label is the majority of its other labelled frames.
  std::string rest_label = "rest";
  bool drop_unlabelled = false;  // window/motion modes: drop segments without a label
  bool emit_partial = true;      // emit the segment in progress at the end of the stream
  PrepareConfig prepare;
};

// Checks a configuration (ranges, thresholds, marker names) against a layout; throws
// mimic::Error naming the field.
void validate(const Layout& layout, const SegmentConfig& config);

// What became of one segment.
struct SegmentResult {
  std::optional<Sequence> sequence;  // set when kept
  NormaliseTransform transform;      // how it was normalised (prepare()), to undo it
  DropReason reason = DropReason::none;
  std::string message;  // why dropped
  std::string label;
  double t_begin = 0.0, t_end = 0.0;  // first and last frame time of the segment
  std::size_t frames = 0;             // input frames in the segment
  bool partial = false;               // cut short by the end of the stream
  bool ok() const { return sequence.has_value(); }
};

struct SegmenterStats {
  std::size_t frames = 0;          // frames pushed
  std::size_t frames_skipped = 0;  // frames whose time was not after the previous frame's
  std::size_t segments = 0;        // segments completed (kept + dropped)
  std::size_t kept = 0;
  std::array<std::size_t, kDropReasons> dropped{};  // by DropReason
};

// Streaming segmentation: push frames in time order, get the segments they complete.
class Segmenter {
 public:
  // Throws mimic::Error when the configuration does not fit the layout (see validate).
  Segmenter(Layout layout, SegmentConfig config);

  // Adds a frame (markers in layout order). Returns the segments it completes, kept or dropped.
  // A frame whose time is not after the previous frame's is skipped (counted in stats).
  std::vector<SegmentResult> push(const Frame& frame);
  // End of stream: the segment in progress, emitted or dropped as emit_partial says. Leaves the
  // segmenter reset.
  std::vector<SegmentResult> flush();
  // Discontinuity (FLUSH, DISCONT): forgets the segment in progress and the frame history. The
  // rest pose is kept unless forget_rest_pose; motion segmentation then waits until the figure is
  // seen at rest before starting a segment.
  void reset(bool forget_rest_pose = false);

  const Layout& layout() const { return layout_; }
  const SegmentConfig& config() const { return config_; }
  const SegmenterStats& stats() const { return stats_; }
  // Motion mode: the rest pose in use (given or estimated), and the body size thresholds are
  // fractions of.
  const std::optional<Frame>& rest_pose() const { return rest_; }
  double body_size() const { return body_size_; }

 private:
  enum class MotionState { estimating, wait_rest, rest, moving };

  SegmentResult finish(std::vector<Frame> frames, bool partial, std::string label = {},
                       bool labelled_run = false);
  void push_window(const Frame& f, std::vector<SegmentResult>& out);
  void push_motion(const Frame& f, std::vector<SegmentResult>& out);
  void push_labels(const Frame& f, std::vector<SegmentResult>& out);
  // Before adding f: when f would take the segment past max-duration, the segment ends at its
  // last frame and the next one starts there.
  void cut_before(const Frame& f, std::vector<SegmentResult>& out, bool labelled_run);
  // Largest marker distance from the rest pose in body sizes (NaN when unknown); *complete is
  // false when some marker of the rest pose is neither seen nor recently seen.
  double deviation(const Frame& f, bool* complete) const;
  // Index in history_ of the first frame of the last `duration` seconds when every marker stayed
  // still over them (see MotionConfig), relative to `size`; nullopt when not still or when the
  // history is shorter.
  std::optional<std::size_t> still_since(double duration, double size) const;
  // Makes the per-marker median of history_[from..] the rest pose; false when it has fewer
  // than two distinct visible markers.
  bool take_rest_pose(std::size_t from);
  void update_history(const Frame& f);

  Layout layout_;
  SegmentConfig config_;
  SegmenterStats stats_;
  std::optional<double> last_time_;

  // window mode
  std::deque<Frame> buffer_;
  double t0_ = 0.0;
  std::size_t next_window_ = 0;  // oldest window not yet completed
  std::size_t frame_index_ = 0;  // frames since reset (frame-counted windows)
  std::size_t buffer_first_index_ = 0;

  // motion mode
  MotionState state_ = MotionState::estimating;
  std::optional<Frame> rest_;
  double body_size_ = 0.0;
  std::deque<Frame> history_;           // the last max(still_time, hold_time) s (and one before)
  std::vector<Frame> current_;          // segment in progress (moving) or pre-roll (rest)
  Frame last_seen_;                     // each marker's last sighting...
  std::vector<double> last_seen_time_;  // ...and its time

  // labels mode
  std::string run_label_;
};

// Segments a whole recording with the same code as the pipeline: push every frame, then flush.
// Returns the kept sequences; the dropped segments' results go to *dropped when given.
std::vector<Sequence> segment_all(const Layout& layout, std::span<const Frame> frames,
                                  const SegmentConfig& config,
                                  std::vector<SegmentResult>* dropped = nullptr);

// The longest time, in nanoseconds, from a segment's first frame to the arrival of the frame that
// completes it (what seqbuffer adds to a pipeline's latency), for input frames
// `frame_interval_ns` apart (0 when not known); nullopt when there is no bound (max_duration 0 in
// motion and labels modes).
//   window (seconds): complete when a frame at or after its end comes: length + one frame;
//   window (frames): complete with its last frame: length_frames - 1 frames;
//   motion, labels: a segment spans at most max_duration and is complete at the latest with the
//     frame after it (the frame that is back at rest, has another label, or goes past
//     max_duration; a segment ended by a hold begins at most max_duration before the frame that
//     detects the hold): max_duration + one frame.
std::optional<std::uint64_t> completion_latency_ns(const SegmentConfig& config,
                                                   std::uint64_t frame_interval_ns);

}  // namespace mimic
