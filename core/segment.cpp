#include "core/segment.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <map>

#include "base/error.hpp"
#include "base/numbers.hpp"
#include "base/read_file.hpp"
#include "base/text.hpp"

namespace mimic {

namespace {

constexpr double kEps = 1e-9;  // seconds; GStreamer times are whole nanoseconds

std::string num(double v) { return general_text(v); }

bool usable(const Marker& m, std::size_t dims) {
  if (!m.visible) return false;
  for (std::size_t d = 0; d < dims; ++d)
    if (!std::isfinite(m.p[d])) return false;
  return true;
}

// Diagonal of the bounding box of the visible markers; 0 when fewer than two are visible.
double frame_size(const Frame& f, std::size_t dims) {
  std::array<double, 3> lo{}, hi{};
  std::size_t n = 0;
  for (const Marker& m : f.markers) {
    if (!usable(m, dims)) continue;
    for (std::size_t d = 0; d < dims; ++d) {
      lo[d] = n ? std::min(lo[d], m.p[d]) : m.p[d];
      hi[d] = n ? std::max(hi[d], m.p[d]) : m.p[d];
    }
    ++n;
  }
  if (n < 2) return 0.0;
  double s = 0;
  for (std::size_t d = 0; d < dims; ++d) s += (hi[d] - lo[d]) * (hi[d] - lo[d]);
  return std::sqrt(s);
}

double median(std::vector<double>& v) {
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

// The most frequent non-empty label other than `ignore`; ties go to the one seen first.
std::string majority_label(std::span<const Frame> frames, std::string_view ignore = {}) {
  std::vector<std::pair<std::string, std::size_t>> counts;
  for (const Frame& f : frames) {
    if (f.label.empty() || (!ignore.empty() && f.label == ignore)) continue;
    auto it = std::find_if(counts.begin(), counts.end(),
                           [&](const auto& c) { return c.first == f.label; });
    if (it == counts.end())
      counts.emplace_back(f.label, 1);
    else
      ++it->second;
  }
  std::string best;
  std::size_t best_n = 0;
  for (const auto& [label, n] : counts)
    if (n > best_n) {
      best = label;
      best_n = n;
    }
  return best;
}

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t')) s.remove_suffix(1);
  return s;
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Labelled time ranges

std::vector<LabelRange> parse_label_ranges(std::string_view text, const std::string& source) {
  std::vector<LabelRange> out;
  std::size_t line_no = 0;
  bool first_content = true;
  std::size_t pos = 0;
  while (pos < text.size()) {
    std::size_t nl = text.find('\n', pos);
    std::string_view line = text.substr(pos, nl == std::string_view::npos ? text.npos : nl - pos);
    pos = nl == std::string_view::npos ? text.size() : nl + 1;
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    std::string_view t = trim(line);
    if (t.empty() || t.front() == '#') continue;

    // Fields with their 1-based columns (of the first non-blank character).
    struct Field {
      std::string_view text;
      std::size_t column;
    };
    std::vector<Field> fields;
    std::size_t start = 0;
    for (;;) {
      std::size_t comma = line.find(',', start);
      std::string_view raw =
          line.substr(start, comma == std::string_view::npos ? line.npos : comma - start);
      std::size_t lead = 0;
      while (lead < raw.size() && (raw[lead] == ' ' || raw[lead] == '\t')) ++lead;
      fields.push_back({trim(raw), start + lead + 1});
      if (comma == std::string_view::npos) break;
      start = comma + 1;
    }
    const bool header = fields.size() == 3 && fields[0].text == "start" &&
                        fields[1].text == "end" && fields[2].text == "label";
    if (first_content && header) {
      first_content = false;
      continue;
    }
    first_content = false;
    if (fields.size() < 3)
      throw ParseError(source, line_no, 0,
                       "expected 3 fields start,end,label, found " + std::to_string(fields.size()));
    if (fields.size() > 3)
      throw ParseError(source, line_no, fields[3].column - 1,
                       "unexpected 4th field (a label may not contain ',')");
    auto time = [&](const Field& f, const char* what) {
      if (f.text.empty())
        throw ParseError(source, line_no, f.column,
                         std::string(what) + ": expected a time in seconds, found nothing");
      double v = 0;
      auto [end, ec] = std::from_chars(f.text.data(), f.text.data() + f.text.size(), v);
      if (ec != std::errc() || end != f.text.data() + f.text.size())
        throw ParseError(source, line_no, f.column,
                         std::string(what) + ": expected a time in seconds, found '" +
                             std::string(f.text) + "'");
      if (!std::isfinite(v) || v < 0)
        throw ParseError(source, line_no, f.column,
                         std::string(what) + ": expected a finite time >= 0, found '" +
                             std::string(f.text) + "'");
      return v;
    };
    LabelRange r;
    r.line = line_no;
    r.start = time(fields[0], "start");
    r.end = time(fields[1], "end");
    if (!(r.end > r.start))
      throw ParseError(source, line_no, fields[1].column,
                       "end " + std::string(fields[1].text) + " is not after start " +
                           std::string(fields[0].text));
    if (fields[2].text.empty())
      throw ParseError(source, line_no, fields[2].column, "label: expected a label, found nothing");
    std::size_t at = 0;
    if (std::string why = label_problem(fields[2].text, &at); !why.empty())
      throw ParseError(source, line_no, fields[2].column + at, "label: " + why);
    r.label = std::string(fields[2].text);
    if (!out.empty() && r.start < out.back().end - kEps)
      throw ParseError(source, line_no, fields[0].column,
                       "range starts at " + std::string(fields[0].text) +
                           " s, before the range on line " + std::to_string(out.back().line) +
                           " ends (" + num(out.back().end) +
                           " s); ranges must be in time order and must not overlap");
    out.push_back(std::move(r));
  }
  if (out.empty()) throw ParseError(source, 0, 0, "no labelled time ranges in the file");
  return out;
}

std::vector<LabelRange> read_label_ranges(const std::string& path) {
  return parse_label_ranges(read_file(path, kRangesFileKind), path);
}

std::string_view label_at(std::span<const LabelRange> ranges, double t) {
  auto it = std::upper_bound(ranges.begin(), ranges.end(), t,
                             [](double v, const LabelRange& r) { return v < r.start; });
  if (it == ranges.begin()) return {};
  --it;
  return t < it->end ? std::string_view(it->label) : std::string_view();
}

// ---------------------------------------------------------------------------------------------
// Configuration

void validate(const Layout& layout, const SegmentConfig& c) {
  validate(layout, c.prepare);
  auto positive = [](double v, const char* field, const char* unit) {
    if (!(v > 0) || !std::isfinite(v))
      throw Error(std::string(field) + ": must be a finite number of " + unit + " > 0, not " +
                  num(v));
  };
  auto nonneg = [](double v, const char* field) {
    if (!(v >= 0) || !std::isfinite(v))
      throw Error(std::string(field) + ": must be a finite number of seconds >= 0, not " + num(v));
  };
  nonneg(c.min_duration, "min-duration");
  nonneg(c.max_duration, "max-duration");
  if (c.max_duration > 0 && c.max_duration < c.min_duration)
    throw Error("max-duration: " + num(c.max_duration) + " s is below min-duration " +
                num(c.min_duration) + " s");
  switch (c.mode) {
    case SegmentMode::window:
      if (c.window.length_frames == 0) {
        positive(c.window.length, "window", "seconds");
        nonneg(c.window.hop, "hop");
      }
      break;
    case SegmentMode::motion: {
      const MotionConfig& m = c.motion;
      positive(m.threshold, "motion-threshold", "body sizes");
      if (!(m.hysteresis > 0 && m.hysteresis <= 1))
        throw Error("hysteresis: must be in (0, 1], not " + num(m.hysteresis));
      positive(m.still_time, "still-time", "seconds");
      positive(m.still_threshold, "still-threshold", "body sizes");
      positive(m.hold_time, "hold-time", "seconds");
      if (m.hold_time < m.still_time)
        throw Error("hold-time: " + num(m.hold_time) + " s is below still-time " +
                    num(m.still_time) + " s");
      if (!m.root.empty() && !layout.index_of(m.root))
        throw Error("root-marker: marker '" + m.root + "' is not in the layout (" +
                    layout.names_string() + ")");
      if (m.rest_pose) {
        if (m.rest_pose->markers.size() != layout.size())
          throw Error("rest pose: has " + std::to_string(m.rest_pose->markers.size()) +
                      " markers, the layout " + std::to_string(layout.size()));
        if (frame_size(*m.rest_pose, std::size_t(layout.dims())) <= 0)
          throw Error("rest pose: needs at least two visible, distinct markers");
      }
      break;
    }
    case SegmentMode::labels:
      for (std::size_t i = 0; i < c.ranges.size(); ++i) {
        const LabelRange& r = c.ranges[i];
        if (!(r.end > r.start))
          throw Error("ranges: range " + std::to_string(i + 1) + " ends before it starts");
        if (i && r.start < c.ranges[i - 1].end - kEps)
          throw Error("ranges: range " + std::to_string(i + 1) +
                      " overlaps the one before (ranges must be in time order)");
      }
      break;
  }
}

// ---------------------------------------------------------------------------------------------
// Segmenter

Segmenter::Segmenter(Layout layout, SegmentConfig config)
    : layout_(std::move(layout)), config_(std::move(config)) {
  validate(layout_, config_);
  reset(true);
}

void Segmenter::reset(bool forget_rest_pose) {
  last_time_.reset();
  buffer_.clear();
  t0_ = 0.0;
  next_window_ = 0;
  frame_index_ = 0;
  buffer_first_index_ = 0;
  history_.clear();
  current_.clear();
  last_seen_ = Frame();
  last_seen_time_.clear();
  run_label_.clear();
  if (forget_rest_pose) {
    rest_ = config_.motion.rest_pose;
    body_size_ = rest_ ? frame_size(*rest_, std::size_t(layout_.dims())) : 0.0;
  }
  state_ = rest_ ? MotionState::wait_rest : MotionState::estimating;
}

SegmentResult Segmenter::finish(std::vector<Frame> frames, bool partial, std::string label,
                                bool labelled_run) {
  SegmentResult r;
  r.frames = frames.size();
  r.partial = partial;
  // A motion segment is a behaviour by construction: the rest frames at its edges do not vote.
  r.label = labelled_run ? std::move(label)
                         : majority_label(frames, config_.mode == SegmentMode::motion
                                                      ? std::string_view(config_.rest_label)
                                                      : std::string_view());
  if (!frames.empty()) {
    r.t_begin = frames.front().time;
    r.t_end = frames.back().time;
  }
  ++stats_.segments;
  auto drop = [&](DropReason reason, std::string msg) {
    r.reason = reason;
    r.message = std::move(msg);
    ++stats_.dropped[std::size_t(reason)];
    return r;
  };
  const double span = r.t_end - r.t_begin;
  if (partial && !config_.emit_partial)
    return drop(DropReason::partial, "the stream ended during the segment (emit-partial is off)");
  if ((config_.mode != SegmentMode::window || partial) && span < config_.min_duration - kEps)
    return drop(DropReason::too_short,
                "it lasts " + num(span) + " s (min-duration " + num(config_.min_duration) + " s)");
  if (config_.mode != SegmentMode::labels && config_.drop_unlabelled && r.label.empty())
    return drop(DropReason::unlabelled, "no frame of it has a label (drop-unlabelled is on)");
  Prepared p = prepare(layout_, frames, config_.prepare, r.label);
  if (!p.ok()) return drop(p.reason, std::move(p.message));
  r.sequence = std::move(p.sequence);
  r.transform = std::move(p.transform);
  ++stats_.kept;
  return r;
}

std::vector<SegmentResult> Segmenter::push(const Frame& f) {
  if (f.markers.size() != layout_.size())
    throw Error("segmenter: frame at " + num(f.time) + " s has " +
                std::to_string(f.markers.size()) + " markers, the layout " +
                std::to_string(layout_.size()));
  std::vector<SegmentResult> out;
  ++stats_.frames;
  if (!std::isfinite(f.time) || (last_time_ && !(f.time > *last_time_))) {
    ++stats_.frames_skipped;
    return out;
  }
  last_time_ = f.time;
  const Frame* in = &f;
  Frame relabelled;
  if (!config_.ranges.empty()) {  // the ranges file, not the frame, says what is going on
    relabelled = f;
    relabelled.label = std::string(label_at(config_.ranges, f.time));
    in = &relabelled;
  }
  switch (config_.mode) {
    case SegmentMode::window:
      push_window(*in, out);
      break;
    case SegmentMode::motion:
      push_motion(*in, out);
      break;
    case SegmentMode::labels:
      push_labels(*in, out);
      break;
  }
  return out;
}

void Segmenter::push_window(const Frame& f, std::vector<SegmentResult>& out) {
  const WindowConfig& w = config_.window;
  if (w.length_frames > 0) {
    const std::size_t L = w.length_frames;
    const std::size_t H = w.hop_frames ? w.hop_frames : L;
    const std::size_t idx = frame_index_++;
    buffer_.push_back(f);
    // Window k holds frames [k*H, k*H + L).
    while (next_window_ * H + L - 1 <= idx) {
      const std::size_t begin = next_window_ * H;
      std::vector<Frame> seg(buffer_.begin() + std::ptrdiff_t(begin - buffer_first_index_),
                             buffer_.begin() + std::ptrdiff_t(begin + L - buffer_first_index_));
      out.push_back(finish(std::move(seg), false));
      ++next_window_;
      while (!buffer_.empty() && buffer_first_index_ < next_window_ * H) {
        buffer_.pop_front();
        ++buffer_first_index_;
      }
    }
    return;
  }
  const double L = w.length;
  const double H = w.hop > 0 ? w.hop : L;
  if (frame_index_++ == 0) {
    t0_ = f.time;
    next_window_ = 0;
  }
  const double t = f.time;
  auto start = [&](std::size_t k) { return t0_ + double(k) * H; };
  while (t >= start(next_window_) + L - kEps) {
    const double s = start(next_window_), e = s + L;
    std::vector<Frame> seg;
    for (const Frame& b : buffer_)
      if (b.time >= s - kEps && b.time < e - kEps) seg.push_back(b);
    if (!seg.empty()) out.push_back(finish(std::move(seg), false));
    ++next_window_;
    while (!buffer_.empty() && buffer_.front().time < start(next_window_) - kEps)
      buffer_.pop_front();
    if (buffer_.empty()) {
      // Skip the windows that hold no frame: the first window that ends after t.
      const double k = std::floor((t - t0_ - L + kEps) / H) + 1;
      if (k > double(next_window_)) next_window_ = std::size_t(k);
    }
  }
  // A frame before the next window's start (hop > window) belongs to no window.
  if (t >= start(next_window_) - kEps) buffer_.push_back(f);
}

double Segmenter::deviation(const Frame& f, bool* complete) const {
  *complete = false;
  if (!rest_ || body_size_ <= 0) return kNaN;
  const std::size_t dims = std::size_t(layout_.dims());
  const Frame& r = *rest_;
  // A marker missing now counts at its last sighting, if that is at most max-gap old.
  const double max_gap = config_.prepare.max_gap;
  auto position = [&](std::size_t k) -> const Marker* {
    if (usable(f.markers[k], dims)) return &f.markers[k];
    if (k < last_seen_.markers.size() && usable(last_seen_.markers[k], dims) &&
        f.time - last_seen_time_[k] <= max_gap + kEps)
      return &last_seen_.markers[k];
    return nullptr;
  };
  std::array<double, 3> fo{0, 0, 0}, ro{0, 0, 0};
  if (!config_.motion.root.empty()) {
    const std::size_t root = *layout_.index_of(config_.motion.root);
    const Marker* m = position(root);
    if (!m || !usable(r.markers[root], dims)) return kNaN;
    fo = m->p;
    ro = r.markers[root].p;
  }
  double worst = -1;
  bool all = true;
  for (std::size_t k = 0; k < layout_.size(); ++k) {
    if (!usable(r.markers[k], dims)) continue;
    const Marker* m = position(k);
    if (!m) {
      all = false;
      continue;
    }
    double s = 0;
    for (std::size_t d = 0; d < dims; ++d) {
      const double v = (m->p[d] - fo[d]) - (r.markers[k].p[d] - ro[d]);
      s += v * v;
    }
    worst = std::max(worst, std::sqrt(s));
  }
  *complete = all;
  return worst < 0 ? kNaN : worst / body_size_;
}

void Segmenter::update_history(const Frame& f) {
  history_.push_back(f);
  const double keep = std::max(config_.motion.still_time, config_.motion.hold_time);
  const double keep_from = f.time - keep + kEps;
  while (history_.size() >= 2 && history_[1].time <= keep_from) history_.pop_front();
}

std::optional<std::size_t> Segmenter::still_since(double duration, double size) const {
  if (size <= 0 || history_.size() < 2) return std::nullopt;
  // The window starts at the last frame at or before now - duration.
  const double from = history_.back().time - duration + kEps;
  if (history_.front().time > from) return std::nullopt;
  std::size_t first = history_.size() - 1;
  while (history_[first].time > from) --first;
  const std::size_t dims = std::size_t(layout_.dims());
  const double limit = config_.motion.still_threshold * size;
  std::size_t seen = 0;
  for (std::size_t k = 0; k < layout_.size(); ++k) {
    // A marker of the rest pose must be seen at both ends of the window to be judged still: an
    // unseen one may be the one moving.
    if (rest_ && usable(rest_->markers[k], dims) &&
        (!usable(history_[first].markers[k], dims) || !usable(history_.back().markers[k], dims)))
      return std::nullopt;
    std::array<double, 3> lo{}, hi{};
    std::size_t n = 0;
    for (std::size_t i = first; i < history_.size(); ++i) {
      const Marker& m = history_[i].markers[k];
      if (!usable(m, dims)) continue;
      for (std::size_t d = 0; d < dims; ++d) {
        lo[d] = n ? std::min(lo[d], m.p[d]) : m.p[d];
        hi[d] = n ? std::max(hi[d], m.p[d]) : m.p[d];
      }
      ++n;
    }
    if (n == 0) continue;
    ++seen;
    double s = 0;
    for (std::size_t d = 0; d < dims; ++d) s += (hi[d] - lo[d]) * (hi[d] - lo[d]);
    if (std::sqrt(s) > limit) return std::nullopt;
  }
  if (seen == 0) return std::nullopt;
  return first;
}

bool Segmenter::take_rest_pose(std::size_t from) {
  const std::size_t dims = std::size_t(layout_.dims());
  Frame rest(layout_.size());
  rest.time = history_[from].time;
  for (std::size_t k = 0; k < layout_.size(); ++k) {
    std::array<std::vector<double>, 3> v;
    for (std::size_t i = from; i < history_.size(); ++i) {
      const Marker& m = history_[i].markers[k];
      if (usable(m, dims))
        for (std::size_t d = 0; d < dims; ++d) v[d].push_back(m.p[d]);
    }
    if (v[0].empty()) continue;
    Marker& m = rest.markers[k];
    m.visible = true;
    m.confidence = 1.0;
    for (std::size_t d = 0; d < dims; ++d) m.p[d] = median(v[d]);
  }
  const double size = frame_size(rest, dims);
  if (size <= 0) return false;
  rest_ = std::move(rest);
  body_size_ = size;
  return true;
}

void Segmenter::push_motion(const Frame& f, std::vector<SegmentResult>& out) {
  const MotionConfig& mc = config_.motion;
  const std::size_t dims = std::size_t(layout_.dims());
  update_history(f);
  if (last_seen_.markers.size() != layout_.size()) {
    last_seen_ = Frame(layout_.size());
    last_seen_time_.assign(layout_.size(), 0.0);
  }
  // Deviation first (it needs the sightings before this frame), then remember this frame's.
  bool complete = false;
  const double dev = deviation(f, &complete);
  for (std::size_t k = 0; k < layout_.size(); ++k)
    if (usable(f.markers[k], dims)) {
      last_seen_.markers[k] = f.markers[k];
      last_seen_time_[k] = f.time;
    }
  if (state_ == MotionState::estimating) {
    const auto from = still_since(mc.still_time, frame_size(f, dims));
    if (!from || !take_rest_pose(*from)) return;
    state_ = MotionState::rest;
    current_ = {f};
    return;
  }
  const bool known = std::isfinite(dev);
  const double hi = mc.threshold, lo = mc.threshold * mc.hysteresis;
  // Back at rest needs every marker of the rest pose accounted for: a moving hand that is
  // missing must not make the figure look at rest.
  const bool at_rest = known && complete && dev <= lo;
  const double max_d = config_.max_duration;
  // A pose held for hold-time is the figure's new rest pose: returns when the hold began.
  auto settle = [&]() -> std::optional<double> {
    const auto from = still_since(mc.hold_time, body_size_);
    if (!from) return std::nullopt;
    const double began = history_[*from].time;
    if (!take_rest_pose(*from)) return std::nullopt;
    return began;
  };
  switch (state_) {
    case MotionState::estimating:
      break;
    case MotionState::wait_rest:
      if (at_rest || settle()) {
        state_ = MotionState::rest;
        current_ = {f};
      }
      break;
    case MotionState::rest: {
      // current_ is the pre-roll: frames since the figure was last within the rest threshold.
      if (known && dev > hi) {
        current_.push_back(f);
        state_ = MotionState::moving;
        break;
      }
      // Still near rest (it has not gone past the threshold): that is the rest pose now, so it
      // follows a figure that shifts its stance or position between behaviours.
      const auto from = still_since(mc.still_time, body_size_);
      if ((from && take_rest_pose(*from)) || at_rest) {
        current_ = {f};
      } else {
        current_.push_back(f);
        if (max_d > 0)
          while (current_.size() > 1 && f.time - current_.front().time > max_d + kEps)
            current_.erase(current_.begin());
      }
      break;
    }
    case MotionState::moving:
      cut_before(f, out, false);
      current_.push_back(f);
      if (at_rest) {
        out.push_back(finish(std::move(current_), false));
        state_ = MotionState::rest;
        current_ = {f};
      } else if (const auto began = settle()) {
        // Ended when the hold began.
        std::vector<Frame> seg;
        for (Frame& c : current_)
          if (c.time <= *began + kEps) seg.push_back(std::move(c));
        if (!seg.empty()) out.push_back(finish(std::move(seg), false));
        state_ = MotionState::rest;
        current_ = {f};
      } else if (max_d > 0 && f.time - current_.front().time >= max_d - kEps) {
        out.push_back(finish(std::move(current_), false));
        current_ = {f};  // still moving: the next segment starts here
      }
      break;
  }
}

void Segmenter::cut_before(const Frame& f, std::vector<SegmentResult>& out, bool labelled_run) {
  const double max_d = config_.max_duration;
  if (max_d <= 0 || current_.empty() || f.time - current_.front().time <= max_d + kEps) return;
  Frame last = current_.back();
  out.push_back(finish(std::move(current_), false, run_label_, labelled_run));
  current_.clear();
  if (f.time - last.time <= max_d + kEps) current_.push_back(std::move(last));
}

void Segmenter::push_labels(const Frame& f, std::vector<SegmentResult>& out) {
  const std::string& label = f.label;
  const bool active = !label.empty() && label != config_.rest_label;
  if (!current_.empty() && label != run_label_) {
    out.push_back(finish(std::move(current_), false, run_label_, true));
    current_.clear();
  }
  if (!active) return;
  if (current_.empty()) run_label_ = label;
  cut_before(f, out, true);
  current_.push_back(f);
  const double max_d = config_.max_duration;
  if (max_d > 0 && f.time - current_.front().time >= max_d - kEps) {
    out.push_back(finish(std::move(current_), false, run_label_, true));
    current_ = {f};
  }
}

std::vector<SegmentResult> Segmenter::flush() {
  std::vector<SegmentResult> out;
  switch (config_.mode) {
    case SegmentMode::window: {
      const WindowConfig& w = config_.window;
      std::vector<Frame> seg;
      if (w.length_frames > 0) {
        const std::size_t H = w.hop_frames ? w.hop_frames : w.length_frames;
        const std::size_t begin = next_window_ * H;
        for (std::size_t i = 0; i < buffer_.size(); ++i)
          if (buffer_first_index_ + i >= begin) seg.push_back(buffer_[i]);
      } else {
        const double H = w.hop > 0 ? w.hop : w.length;
        const double s = t0_ + double(next_window_) * H;
        for (const Frame& b : buffer_)
          if (b.time >= s - kEps) seg.push_back(b);
      }
      if (!seg.empty()) out.push_back(finish(std::move(seg), true));
      break;
    }
    case SegmentMode::motion:
      if (state_ == MotionState::moving && !current_.empty())
        out.push_back(finish(std::move(current_), true));
      break;
    case SegmentMode::labels:
      if (!current_.empty()) out.push_back(finish(std::move(current_), true, run_label_, true));
      break;
  }
  reset(false);
  return out;
}

std::vector<Sequence> segment_all(const Layout& layout, std::span<const Frame> frames,
                                  const SegmentConfig& config,
                                  std::vector<SegmentResult>* dropped) {
  Segmenter seg(layout, config);
  std::vector<Sequence> kept;
  auto take = [&](std::vector<SegmentResult>&& results) {
    for (SegmentResult& r : results) {
      if (r.ok())
        kept.push_back(std::move(*r.sequence));
      else if (dropped)
        dropped->push_back(std::move(r));
    }
  };
  for (const Frame& f : frames) take(seg.push(f));
  take(seg.flush());
  return kept;
}

std::optional<std::uint64_t> completion_latency_ns(const SegmentConfig& c,
                                                   std::uint64_t frame_interval_ns) {
  const auto ns = [](double seconds) { return std::uint64_t(std::llround(seconds * 1e9)); };
  switch (c.mode) {
    case SegmentMode::window:
      if (c.window.length_frames > 0) return (c.window.length_frames - 1) * frame_interval_ns;
      return ns(c.window.length) + frame_interval_ns;
    case SegmentMode::motion:
    case SegmentMode::labels:
      if (c.max_duration <= 0) return std::nullopt;
      return ns(c.max_duration) + frame_interval_ns;
  }
  return std::nullopt;
}

}  // namespace mimic
