#include "core/segment_stream.hpp"

#include <cmath>
#include <sstream>

#include "base/error.hpp"
#include "base/numbers.hpp"

namespace mimic {

SegmentConfig segment_config(const SegmentSettings& s) {
  SegmentConfig c;
  c.mode = s.mode;
  c.window.length = s.window;
  c.window.hop = s.hop;
  c.window.length_frames = s.window_frames;
  c.window.hop_frames = s.hop_frames;
  c.min_duration = s.min_duration;
  c.max_duration = s.max_duration;
  c.motion.threshold = s.motion_threshold;
  c.motion.hysteresis = s.hysteresis;
  c.motion.still_time = s.still_time;
  c.motion.still_threshold = s.still_threshold;
  c.motion.hold_time = s.hold_time;
  c.motion.root = s.root_marker;
  c.rest_label = s.rest_label;
  c.drop_unlabelled = s.drop_unlabelled;
  c.emit_partial = s.emit_partial;
  c.prepare.frames = s.frames;
  c.prepare.max_gap = s.max_gap;
  c.prepare.max_missing = s.max_missing;
  return c;
}

std::vector<std::pair<std::string, std::string>> preparation_properties(const SegmentSettings& s) {
  std::vector<std::pair<std::string, std::string>> p{{"frames", std::to_string(s.frames)},
                                                     {"max-gap", shortest_text(s.max_gap)},
                                                     {"max-missing", shortest_text(s.max_missing)}};
  static constexpr const char* kModes[] = {"none", "root", "root-scale", "centroid-scale", "auto"};
  p.emplace_back("normalise", kModes[int(s.normalise)]);
  if (!s.root_marker.empty()) p.emplace_back("root-marker", s.root_marker);
  if (s.root_reference != ReferenceSetting::automatic)
    p.emplace_back("root-reference",
                   s.root_reference == ReferenceSetting::first ? "first" : "frame");
  if (!s.scale_markers.empty()) p.emplace_back("scale-markers", s.scale_markers);
  return p;
}

std::optional<std::string> settings_problem(const SegmentSettings& s) {
  if (s.scale_markers.empty()) return std::nullopt;
  const auto comma = s.scale_markers.find(',');
  if (comma != std::string::npos && s.scale_markers.find(',', comma + 1) == std::string::npos)
    return std::nullopt;
  return "scale-markers: expected two marker names \"a,b\", got '" + s.scale_markers + "'";
}

// ---- SegmentLatency ----------------------------------------------------------------------------

void SegmentLatency::restart(SegmentConfig config) {
  config_ = std::move(config);
  interval_ = reported_ = kNone;
}

bool SegmentLatency::set_interval(std::uint64_t interval) {
  if (interval == interval_) return false;
  interval_ = interval;
  return reported_ != kNone && own() != reported_;
}

std::uint64_t SegmentLatency::own() const {
  const std::optional<std::uint64_t> ns =
      completion_latency_ns(config_, interval_ == kNone ? 0 : interval_);
  return ns ? *ns : kNone;
}

SegmentLatency::Answer SegmentLatency::answer(std::uint64_t upstream_min,
                                              std::uint64_t upstream_max) {
  Answer a;
  a.own = reported_ = own();
  a.min = upstream_min;
  a.max = kNone;
  if (a.own != kNone) {
    a.min += a.own;
    if (upstream_max != kNone) a.max = upstream_max + a.own;
  }
  return a;
}

// ---- SegmentStream -----------------------------------------------------------------------------

SegmentStream::SegmentStream(const SegmentSettings& settings, std::vector<LabelRange> ranges)
    : preparation_(preparation_properties(settings)), config_(segment_config(settings)) {
  config_.ranges = std::move(ranges);
}

void SegmentStream::start(const Layout& layout) {
  SegmentConfig c = config_;
  c.prepare = preparation_from_properties(preparation_, layout);
  seg_.emplace(layout, c);
  config_ = std::move(c);
  layout_ = layout;
}

std::vector<SegmentResult> SegmentStream::stop() {
  std::vector<SegmentResult> out;
  if (seg_) out = seg_->flush();
  seg_.reset();
  layout_.reset();
  return out;
}

SegmentStream::Pushed SegmentStream::push(const Frame& frame, bool discont) {
  if (!seg_) throw Error("seqbuffer: a frame before the layout is known");
  Pushed out;
  if (discont && seg_->stats().frames > 0) {
    seg_->reset();
    out.discarded = true;
  }
  const std::size_t skipped = seg_->stats().frames_skipped;
  out.results = seg_->push(frame);
  if (seg_->stats().frames_skipped > skipped && !warned_skipped_) {
    warned_skipped_ = true;
    out.warning = SegmentNotice{"Frames whose time does not increase are skipped",
                                "first at " + fixed_text(frame.time, 6) + " s"};
  }
  return out;
}

SegmentStream::VideoFrame SegmentStream::video_frame(const Layout* meta, Frame frame, double time,
                                                     const std::string& label,
                                                     const MetaSource& source) {
  VideoFrame out;
  if (!layout_) {
    if (no_meta_++ == 0)
      out.warning = {
          "Video buffers without " + source.meta + " are skipped until one carries the layout",
          source.setting};
    return out;
  }
  if (meta && !(*meta == *layout_)) {
    out.error = {"The marker layout changed within the stream",
                 "was " + layout_->names_string() + ", now " + meta->names_string()};
    return out;
  }
  if (!meta) {
    frame = Frame(layout_->size());
    frame.time = time;
  }
  if (frame.label.empty()) frame.label = label;
  out.frame = std::move(frame);
  return out;
}

std::vector<SegmentResult> SegmentStream::flush() {
  return seg_ ? seg_->flush() : std::vector<SegmentResult>{};
}

void SegmentStream::reset() {
  if (seg_) seg_->reset();
}

std::optional<SegmentNotice> SegmentStream::dropped(const SegmentResult& r) {
  const auto i = std::size_t(r.reason);
  ++dropped_[i];
  const bool missing_data = r.reason == DropReason::missing || r.reason == DropReason::gap ||
                            r.reason == DropReason::degenerate;
  if (!missing_data || warned_[i]) return std::nullopt;
  warned_[i] = true;
  return SegmentNotice{"Dropped the segment " + fixed_text(r.t_begin, 3) + "-" +
                           fixed_text(r.t_end, 3) + " s: " + r.message +
                           " (further ones are counted and reported at the end of the stream)",
                       std::string("reason: ") + to_string(r.reason)};
}

std::vector<SegmentNotice> SegmentStream::end_notices() const {
  std::vector<SegmentNotice> out;
  const std::uint64_t missing = dropped(DropReason::missing), gap = dropped(DropReason::gap),
                      degenerate = dropped(DropReason::degenerate);
  if (missing + gap + degenerate > 0) {
    std::ostringstream m;
    m << "Dropped " << missing + gap + degenerate << " of " << (seg_ ? seg_->stats().segments : 0)
      << " segments for missing data: " << missing << " with more than max-missing, " << gap
      << " with a gap longer than max-gap, " << degenerate << " with no body length";
    out.push_back({m.str(), ""});
  }
  if (seg_ && config_.mode == SegmentMode::labels && seg_->stats().frames > 0 &&
      seg_->stats().segments == 0)
    out.push_back({"mode=labels, but no frame had a behaviour label: no sequences",
                   std::to_string(seg_->stats().frames) +
                       " frames; labels come from MimicLabelMeta, the marker meta's label or "
                       "ranges-location; rest-label is '" +
                       config_.rest_label + "'"});
  if (no_meta_ > 0 && !layout_)
    out.push_back({"No video buffer carried marker meta: no sequences",
                   std::to_string(no_meta_) + " buffers skipped"});
  return out;
}

}  // namespace mimic
