// seqbuffer: per-frame markers in, behaviour sequences X_i out (docs/elements.md, "seqbuffer").
//
// A plain GstElement with a chain function rather than a GstBaseTransform: the output caps depend
// on data (for video input the layout is only known from the first buffer's marker meta), the
// output rate has nothing to do with the input rate (zero or several sequences per frame), and
// none of GstBaseTransform's 1:1 machinery (passthrough, in-place, transform_size, allocation, QoS)
// applies. The segmentation itself is core/segment.hpp, the same code `mimic eval` runs.
#include <gst/gst.h>

#include <array>
#include <cmath>
#include <optional>
#include <string>
#include <vector>

#include "core/error.hpp"
#include "core/segment.hpp"
#include "elements/elements.hpp"
#include "elements/streams.hpp"

GST_DEBUG_CATEGORY_STATIC(seqbuffer_debug);
#define GST_CAT_DEFAULT seqbuffer_debug

namespace {

using mimic::DropReason;
using mimic::Frame;
using mimic::Layout;
using mimic::SegmentConfig;
using mimic::SegmentMode;

enum class MetaSource { tracked, truth };

constexpr SegmentMode DEFAULT_MODE = SegmentMode::window;
constexpr guint DEFAULT_FRAMES = 16;
constexpr double DEFAULT_WINDOW = 4.0;
constexpr double DEFAULT_HOP = 0.0;
constexpr guint DEFAULT_WINDOW_FRAMES = 0;
constexpr guint DEFAULT_HOP_FRAMES = 0;
constexpr double DEFAULT_MIN_DURATION = 0.5;
constexpr double DEFAULT_MAX_DURATION = 10.0;
constexpr double DEFAULT_MOTION_THRESHOLD = 0.1;
constexpr double DEFAULT_HYSTERESIS = 0.5;
constexpr double DEFAULT_STILL_TIME = 0.5;
constexpr double DEFAULT_STILL_THRESHOLD = 0.02;
constexpr double DEFAULT_HOLD_TIME = 2.0;
constexpr double DEFAULT_MAX_GAP = 0.2;
constexpr double DEFAULT_MAX_MISSING = 0.2;
constexpr mimic::Normalisation DEFAULT_NORMALISE = mimic::Normalisation::none;
constexpr mimic::RootReference DEFAULT_ROOT_REFERENCE = mimic::RootReference::frame;
constexpr const char* DEFAULT_REST_LABEL = "rest";
constexpr gboolean DEFAULT_DROP_UNLABELLED = FALSE;
constexpr gboolean DEFAULT_EMIT_PARTIAL = TRUE;
constexpr MetaSource DEFAULT_META = MetaSource::tracked;
constexpr gboolean DEFAULT_POST_MESSAGES = FALSE;

enum {
  PROP_0,
  PROP_MODE,
  PROP_FRAMES,
  PROP_WINDOW,
  PROP_HOP,
  PROP_WINDOW_FRAMES,
  PROP_HOP_FRAMES,
  PROP_MIN_DURATION,
  PROP_MAX_DURATION,
  PROP_MOTION_THRESHOLD,
  PROP_HYSTERESIS,
  PROP_STILL_TIME,
  PROP_STILL_THRESHOLD,
  PROP_HOLD_TIME,
  PROP_MAX_GAP,
  PROP_MAX_MISSING,
  PROP_NORMALISE,
  PROP_ROOT_MARKER,
  PROP_ROOT_REFERENCE,
  PROP_SCALE_MARKERS,
  PROP_RANGES_LOCATION,
  PROP_REST_LABEL,
  PROP_DROP_UNLABELLED,
  PROP_EMIT_PARTIAL,
  PROP_META,
  PROP_POST_MESSAGES,
  PROP_SEQUENCES,
  PROP_DROPPED,
};

// Properties, guarded by the object lock; copied into a SegmentConfig at READY -> PAUSED.
struct Settings {
  SegmentMode mode = DEFAULT_MODE;
  guint frames = DEFAULT_FRAMES;
  double window = DEFAULT_WINDOW;
  double hop = DEFAULT_HOP;
  guint window_frames = DEFAULT_WINDOW_FRAMES;
  guint hop_frames = DEFAULT_HOP_FRAMES;
  double min_duration = DEFAULT_MIN_DURATION;
  double max_duration = DEFAULT_MAX_DURATION;
  double motion_threshold = DEFAULT_MOTION_THRESHOLD;
  double hysteresis = DEFAULT_HYSTERESIS;
  double still_time = DEFAULT_STILL_TIME;
  double still_threshold = DEFAULT_STILL_THRESHOLD;
  double hold_time = DEFAULT_HOLD_TIME;
  double max_gap = DEFAULT_MAX_GAP;
  double max_missing = DEFAULT_MAX_MISSING;
  mimic::Normalisation normalise = DEFAULT_NORMALISE;
  std::string root_marker;
  mimic::RootReference root_reference = DEFAULT_ROOT_REFERENCE;
  std::string scale_markers;
  std::string ranges_location;
  std::string rest_label = DEFAULT_REST_LABEL;
  bool drop_unlabelled = DEFAULT_DROP_UNLABELLED;
  bool emit_partial = DEFAULT_EMIT_PARTIAL;
  MetaSource meta = DEFAULT_META;
  bool post_messages = DEFAULT_POST_MESSAGES;
};

// Run-time state, created at READY -> PAUSED, touched only by the streaming thread while running.
struct State {
  SegmentConfig config;
  MetaSource meta = DEFAULT_META;
  bool post_messages = false;
  GstSegment segment;                   // the input's, for stream and running time
  bool video = false;                   // video/x-raw in: frames come from marker meta
  std::optional<Layout> layout;         // from the caps or the first meta
  std::optional<mimic::Segmenter> seg;  // once the layout is known
  bool caps_sent = false;
  bool discont = true;             // next output buffer gets DISCONT
  bool latency_announced = false;  // a LATENCY message was posted after the first sequence
  bool need_gap = true;            // no output since the start or a flush: a GAP lets sinks preroll
  std::vector<GstEvent*> pending;  // sticky events held until our caps are out
  std::array<guint64, mimic::kDropReasons> dropped{};
  std::array<bool, mimic::kDropReasons> warned{};
  bool warned_no_pts = false, warned_no_meta = false, warned_skipped = false;
  guint64 no_pts = 0, no_meta = 0;
  GstClockTime interval = GST_CLOCK_TIME_NONE;  // input frame interval, once known

  State() { gst_segment_init(&segment, GST_FORMAT_TIME); }
  ~State() {
    for (GstEvent* e : pending) gst_event_unref(e);
  }
};

}  // namespace

struct GstSeqBuffer {
  GstElement parent;
  GstPad* sinkpad;
  GstPad* srcpad;
  Settings* settings;  // object lock
  State* state;        // streaming thread
  guint64 sequences;   // object lock
  guint64 dropped;     // object lock
  // What the latency query needs (object lock): the segmentation settings in use (copied at
  // READY -> PAUSED; the properties before that) and the input frame interval once known.
  SegmentConfig* latency_config;
  GstClockTime frame_interval;
  GstClockTime latency;  // the last one reported (NONE before), to post a message on a change
};

struct GstSeqBufferClass {
  GstElementClass parent_class;
};

G_DEFINE_TYPE(GstSeqBuffer, gst_seq_buffer, GST_TYPE_ELEMENT)
GST_ELEMENT_REGISTER_DEFINE(seqbuffer, "seqbuffer", GST_RANK_NONE, gst_seq_buffer_get_type())

namespace {

GstStaticPadTemplate sink_template =
    GST_STATIC_PAD_TEMPLATE("sink", GST_PAD_SINK, GST_PAD_ALWAYS,
                            GST_STATIC_CAPS("application/x-mimic-markers; video/x-raw(ANY)"));
GstStaticPadTemplate src_template = GST_STATIC_PAD_TEMPLATE(
    "src", GST_PAD_SRC, GST_PAD_ALWAYS, GST_STATIC_CAPS("application/x-mimic-sequence"));

GType mode_type() {
  static GType type = 0;
  static const GEnumValue values[] = {
      {int(SegmentMode::window), "Fixed windows of window seconds (or window-frames) every hop",
       "window"},
      {int(SegmentMode::motion),
       "From leaving the rest pose to being back at rest or holding a pose (motion-threshold, "
       "hold-time)",
       "motion"},
      {int(SegmentMode::labels),
       "Runs of the same label (label meta, marker file label column or ranges-location)",
       "labels"},
      {0, nullptr, nullptr}};
  if (g_once_init_enter(&type))
    g_once_init_leave(&type, g_enum_register_static("GstSeqBufferMode", values));
  return type;
}

GType normalise_type() {
  static GType type = 0;
  static const GEnumValue values[] = {
      {int(mimic::Normalisation::none), "Coordinates as they come", "none"},
      {int(mimic::Normalisation::root), "Translate the root marker to the origin", "root"},
      {int(mimic::Normalisation::root_scale),
       "Translate the root marker to the origin and divide by the body length (scale-markers)",
       "root-scale"},
      {0, nullptr, nullptr}};
  if (g_once_init_enter(&type))
    g_once_init_leave(&type, g_enum_register_static("GstSeqBufferNormalise", values));
  return type;
}

GType root_reference_type() {
  static GType type = 0;
  static const GEnumValue values[] = {{int(mimic::RootReference::frame),
                                       "Each frame's own root position (removes travel)", "frame"},
                                      {int(mimic::RootReference::first),
                                       "The root position of the sequence's first frame", "first"},
                                      {0, nullptr, nullptr}};
  if (g_once_init_enter(&type))
    g_once_init_leave(&type, g_enum_register_static("GstSeqBufferRootReference", values));
  return type;
}

GType meta_type() {
  static GType type = 0;
  static const GEnumValue values[] = {
      {int(MetaSource::tracked), "Markers found by markertrack (MimicMarkersMeta)", "tracked"},
      {int(MetaSource::truth), "Ground truth from humanoidsrc (MimicTruthMeta)", "truth"},
      {0, nullptr, nullptr}};
  if (g_once_init_enter(&type))
    g_once_init_leave(&type, g_enum_register_static("GstSeqBufferMeta", values));
  return type;
}

GstSeqBuffer* self_of(gpointer p) { return reinterpret_cast<GstSeqBuffer*>(p); }

std::string str_or_empty(const gchar* s) { return s ? s : ""; }

GstClockTime to_clock(double seconds) {
  return GstClockTime(std::llround(seconds * double(GST_SECOND)));
}

// The segmentation settings of the properties (without the ranges file).
SegmentConfig config_of(const Settings& s) {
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
  c.prepare.normalise.mode = s.normalise;
  c.prepare.normalise.root = s.root_marker;
  c.prepare.normalise.reference = s.root_reference;
  return c;
}

// The longest time from a sequence's first frame (its PTS) to the arrival of the frame that
// completes it, or NONE when there is no bound (max-duration 0 in motion/labels modes).
// `interval` is the input frame interval (NONE when not known: counted as 0).
//   window (seconds): complete when a frame at or after its end comes: window + one frame;
//   window (frames): complete with its last frame: window-frames - 1 frames;
//   motion, labels: a segment spans at most max-duration, and is complete at the latest with
//     the frame after it (the frame that is back at rest, has another label, or goes past
//     max-duration; a segment ended by a hold begins at most max-duration before the frame
//     that detects the hold): max-duration + one frame.
GstClockTime own_latency(const SegmentConfig& c, GstClockTime interval) {
  const GstClockTime fi = GST_CLOCK_TIME_IS_VALID(interval) ? interval : 0;
  switch (c.mode) {
    case SegmentMode::window:
      if (c.window.length_frames > 0) return GstClockTime(c.window.length_frames - 1) * fi;
      return to_clock(c.window.length) + fi;
    case SegmentMode::motion:
    case SegmentMode::labels:
      if (c.max_duration <= 0) return GST_CLOCK_TIME_NONE;
      return to_clock(c.max_duration) + fi;
  }
  return GST_CLOCK_TIME_NONE;
}

// Recomputes our latency and posts a latency message when it changed since the last answer.
void update_latency(GstSeqBuffer* self, GstClockTime interval) {
  GST_OBJECT_LOCK(self);
  const bool changed_interval = interval != self->frame_interval;
  self->frame_interval = interval;
  const GstClockTime now = own_latency(*self->latency_config, interval);
  const bool post =
      changed_interval && self->latency != now && GST_CLOCK_TIME_IS_VALID(self->latency);
  GST_OBJECT_UNLOCK(self);
  if (post) {
    GST_INFO_OBJECT(self, "latency is now %" GST_TIME_FORMAT, GST_TIME_ARGS(now));
    gst_element_post_message(GST_ELEMENT(self), gst_message_new_latency(GST_OBJECT(self)));
  }
}

// Builds the segmentation config from the properties; false (and an element error) when a
// setting cannot be read or the ranges file is bad.
bool make_config(GstSeqBuffer* self, State& st) {
  Settings s;
  GST_OBJECT_LOCK(self);
  s = *self->settings;
  GST_OBJECT_UNLOCK(self);
  SegmentConfig& c = st.config;
  c = config_of(s);
  st.meta = s.meta;
  st.post_messages = s.post_messages;
  if (!s.scale_markers.empty()) {
    const auto comma = s.scale_markers.find(',');
    if (comma == std::string::npos || s.scale_markers.find(',', comma + 1) != std::string::npos) {
      GST_ELEMENT_ERROR(
          self, LIBRARY, SETTINGS,
          ("scale-markers: expected two marker names \"a,b\", got '%s'", s.scale_markers.c_str()),
          (nullptr));
      return false;
    }
    c.prepare.normalise.scale_a = s.scale_markers.substr(0, comma);
    c.prepare.normalise.scale_b = s.scale_markers.substr(comma + 1);
  }
  if (!s.ranges_location.empty()) {
    try {
      c.ranges = mimic::read_label_ranges(s.ranges_location);
    } catch (const mimic::ParseError& e) {
      GST_ELEMENT_ERROR(self, RESOURCE, READ, ("%s", e.what()),
                        ("ranges-location: bad labelled time ranges file"));
      return false;
    } catch (const mimic::Error& e) {
      GST_ELEMENT_ERROR(self, RESOURCE, OPEN_READ, ("ranges-location: %s", e.what()), (nullptr));
      return false;
    }
    GST_INFO_OBJECT(self, "%zu labelled ranges from %s", c.ranges.size(),
                    s.ranges_location.c_str());
  }
  GST_OBJECT_LOCK(self);
  *self->latency_config = config_of(s);
  self->frame_interval = GST_CLOCK_TIME_NONE;
  self->latency = GST_CLOCK_TIME_NONE;
  GST_OBJECT_UNLOCK(self);
  return true;
}

// Layout known: create the segmenter and send our caps, then the held sticky events.
bool start_stream(GstSeqBuffer* self, State& st, const Layout& layout) {
  try {
    st.seg.emplace(layout, st.config);
  } catch (const mimic::Error& e) {
    GST_ELEMENT_ERROR(self, LIBRARY, SETTINGS, ("%s", e.what()),
                      ("layout %s, dims %d", layout.names_string().c_str(), layout.dims()));
    return false;
  }
  st.layout = layout;
  GstCaps* caps = mimic::gst::sequence_caps(layout, int(st.config.prepare.frames));
  GST_INFO_OBJECT(self, "output caps %" GST_PTR_FORMAT, caps);
  const bool ok = gst_pad_push_event(self->srcpad, gst_event_new_caps(caps));
  gst_caps_unref(caps);
  st.caps_sent = true;
  for (GstEvent* e : st.pending) gst_pad_push_event(self->srcpad, e);
  st.pending.clear();
  if (!ok) GST_WARNING_OBJECT(self, "downstream refused the sequence caps");
  return true;
}

// An element message "seqbuffer" per segment, kept or dropped (post-messages).
void post_segment_message(GstSeqBuffer* self, State& st, const mimic::SegmentResult& r) {
  if (!st.post_messages) return;
  const GstClockTime ts = to_clock(r.t_begin);
  GstStructure* s = gst_structure_new(
      "seqbuffer", "timestamp", G_TYPE_UINT64, ts, "stream-time", G_TYPE_UINT64,
      gst_segment_to_stream_time(&st.segment, GST_FORMAT_TIME, ts), "running-time", G_TYPE_UINT64,
      gst_segment_to_running_time(&st.segment, GST_FORMAT_TIME, ts), "duration", G_TYPE_UINT64,
      to_clock(r.t_end) - ts, "label", G_TYPE_STRING, r.label.c_str(), "frames", G_TYPE_UINT,
      guint(r.frames), "partial", G_TYPE_BOOLEAN, gboolean(r.partial), "kept", G_TYPE_BOOLEAN,
      gboolean(r.ok()), "reason", G_TYPE_STRING, r.ok() ? "" : mimic::to_string(r.reason),
      "message", G_TYPE_STRING, r.message.c_str(), nullptr);
  gst_element_post_message(GST_ELEMENT(self), gst_message_new_element(GST_OBJECT(self), s));
}

void note_drop(GstSeqBuffer* self, State& st, const mimic::SegmentResult& r) {
  const auto i = std::size_t(r.reason);
  ++st.dropped[i];
  GST_OBJECT_LOCK(self);
  ++self->dropped;
  GST_OBJECT_UNLOCK(self);
  const bool missing_data = r.reason == DropReason::missing || r.reason == DropReason::gap ||
                            r.reason == DropReason::degenerate;
  GST_DEBUG_OBJECT(self, "dropped segment %.3f-%.3f s (%s): %s", r.t_begin, r.t_end,
                   mimic::to_string(r.reason), r.message.c_str());
  if (missing_data && !st.warned[i]) {
    st.warned[i] = true;
    GST_ELEMENT_WARNING(self, STREAM, FAILED,
                        ("Dropped the segment %.3f-%.3f s: %s (further ones are counted and "
                         "reported at the end of the stream)",
                         r.t_begin, r.t_end, r.message.c_str()),
                        ("reason: %s", mimic::to_string(r.reason)));
  }
}

GstFlowReturn emit(GstSeqBuffer* self, State& st, std::vector<mimic::SegmentResult>& results) {
  GstFlowReturn ret = GST_FLOW_OK;
  for (mimic::SegmentResult& r : results) {
    post_segment_message(self, st, r);
    if (!r.ok()) {
      note_drop(self, st, r);
      continue;
    }
    const mimic::Sequence& seq = *r.sequence;
    GstBuffer* buf = mimic::gst::sequence_to_buffer(seq);
    GST_BUFFER_PTS(buf) = to_clock(seq.t_begin);
    GST_BUFFER_DURATION(buf) = to_clock(seq.t_end) - to_clock(seq.t_begin);
    if (st.discont) {
      GST_BUFFER_FLAG_SET(buf, GST_BUFFER_FLAG_DISCONT);
      st.discont = false;
    }
    GST_OBJECT_LOCK(self);
    ++self->sequences;
    GST_OBJECT_UNLOCK(self);
    GST_LOG_OBJECT(self, "sequence %" GST_TIME_FORMAT " + %" GST_TIME_FORMAT " label '%s'%s",
                   GST_TIME_ARGS(GST_BUFFER_PTS(buf)), GST_TIME_ARGS(GST_BUFFER_DURATION(buf)),
                   seq.label.c_str(), r.partial ? " (partial)" : "");
    const GstFlowReturn fr = gst_pad_push(self->srcpad, buf);
    if (fr != GST_FLOW_OK && ret == GST_FLOW_OK) ret = fr;
    if (fr == GST_FLOW_OK && !st.latency_announced) {
      // A sink answers the latency query only once it has data: before the first sequence the
      // sinks after seqbuffer could not take part in the pipeline's latency (a live pipeline
      // queries at PLAYING, seconds before a segment is complete). Now they can: ask for a new
      // computation, so that what seqbuffer holds is accounted for (docs/elements.md, Latency).
      st.latency_announced = true;
      gst_element_post_message(GST_ELEMENT(self), gst_message_new_latency(GST_OBJECT(self)));
    }
  }
  return ret;
}

void post_summary(GstSeqBuffer* self, State& st) {
  const guint64 missing = st.dropped[std::size_t(DropReason::missing)];
  const guint64 gap = st.dropped[std::size_t(DropReason::gap)];
  const guint64 degenerate = st.dropped[std::size_t(DropReason::degenerate)];
  if (missing + gap + degenerate == 0) return;
  const std::size_t total = st.seg ? st.seg->stats().segments : 0;
  GST_ELEMENT_WARNING(
      self, STREAM, FAILED,
      ("Dropped %" G_GUINT64_FORMAT " of %zu segments for missing data: %" G_GUINT64_FORMAT
       " with more than max-missing, %" G_GUINT64_FORMAT
       " with a gap longer than max-gap, %" G_GUINT64_FORMAT " with no body length",
       missing + gap + degenerate, total, missing, gap, degenerate),
      (nullptr));
}

// The input frame interval from the caps' framerate; NONE when absent or variable (0/1).
GstClockTime interval_of(const GstCaps* caps) {
  gint n = 0, d = 0;
  const GstStructure* s = gst_caps_get_structure(caps, 0);
  if (!gst_structure_get_fraction(s, "framerate", &n, &d) || n <= 0 || d <= 0)
    return GST_CLOCK_TIME_NONE;
  return gst_util_uint64_scale_int(GST_SECOND, d, n);
}

void note_interval(GstSeqBuffer* self, State& st, GstClockTime interval) {
  if (!GST_CLOCK_TIME_IS_VALID(interval) || interval == st.interval) return;
  st.interval = interval;
  update_latency(self, interval);
}

GstFlowReturn chain(GstPad* /*pad*/, GstObject* parent, GstBuffer* buf) {
  GstSeqBuffer* self = self_of(parent);
  State& st = *self->state;
  const char* meta_name =
      st.meta == MetaSource::truth ? mimic::gst::kTruthMeta : mimic::gst::kMarkersMeta;

  if (!GST_BUFFER_PTS_IS_VALID(buf)) {
    ++st.no_pts;
    if (!st.warned_no_pts) {
      st.warned_no_pts = true;
      GST_ELEMENT_WARNING(
          self, STREAM, FAILED, ("Buffers without a timestamp are skipped"),
          ("sequences are cut and resampled by time; the first was at offset %" G_GUINT64_FORMAT,
           GST_BUFFER_OFFSET(buf)));
    }
    gst_buffer_unref(buf);
    return GST_FLOW_OK;
  }

  Frame frame;
  if (st.video) {
    Layout layout;
    const bool has = mimic::gst::get_markers_meta(buf, meta_name, layout, frame);
    if (has && !st.layout) {
      if (!start_stream(self, st, layout)) {
        gst_buffer_unref(buf);
        return GST_FLOW_ERROR;
      }
    }
    if (!st.layout) {
      ++st.no_meta;
      if (!st.warned_no_meta) {
        st.warned_no_meta = true;
        GST_ELEMENT_WARNING(
            self, STREAM, FAILED,
            ("Video buffers without %s are skipped until one carries the layout", meta_name),
            ("meta=%s", st.meta == MetaSource::truth ? "truth" : "tracked"));
      }
      gst_buffer_unref(buf);
      return GST_FLOW_OK;
    }
    if (has && !(layout == *st.layout)) {
      GST_ELEMENT_ERROR(
          self, STREAM, FORMAT, ("The marker layout changed within the stream"),
          ("was %s, now %s", st.layout->names_string().c_str(), layout.names_string().c_str()));
      gst_buffer_unref(buf);
      return GST_FLOW_ERROR;
    }
    if (!has) {
      // No markers for this frame: every marker missing (gap filling decides).
      frame = Frame(st.layout->size());
      frame.time = double(GST_BUFFER_PTS(buf)) / double(GST_SECOND);
    }
    if (frame.label.empty()) frame.label = mimic::gst::get_label_meta(buf).value_or("");
  } else {
    if (!st.seg) {
      GST_ELEMENT_ERROR(self, CORE, NEGOTIATION, ("Data before caps"), (nullptr));
      gst_buffer_unref(buf);
      return GST_FLOW_NOT_NEGOTIATED;
    }
    if (!mimic::gst::buffer_to_frame(buf, *st.layout, frame)) {
      GST_ELEMENT_ERROR(self, STREAM, DECODE, ("A markers buffer does not match its caps"),
                        ("%" G_GSIZE_FORMAT " bytes, the layout %s (dims %d) needs %zu",
                         gst_buffer_get_size(buf), st.layout->names_string().c_str(),
                         st.layout->dims(), st.layout->size() * (st.layout->dims() + 1) * 8));
      gst_buffer_unref(buf);
      return GST_FLOW_ERROR;
    }
  }
  const bool discont = GST_BUFFER_FLAG_IS_SET(buf, GST_BUFFER_FLAG_DISCONT);
  if (!GST_CLOCK_TIME_IS_VALID(st.interval)) note_interval(self, st, GST_BUFFER_DURATION(buf));
  if (st.need_gap && st.caps_sent) {
    // The output is sparse: the first sequence leaves seconds after the first frame. Like a
    // subtitle parser, say where the stream is with a GAP, so that sinks downstream preroll now;
    // otherwise a pipeline with a tee (the video shown, the sequences learned) waits for every
    // sink's preroll and stalls the other branches until a segment is complete. Zero duration:
    // it says nothing about where the sequences will lie.
    st.need_gap = false;
    gst_pad_push_event(self->srcpad, gst_event_new_gap(GST_BUFFER_PTS(buf), 0));
  }
  gst_buffer_unref(buf);

  mimic::Segmenter& seg = *st.seg;
  if (discont && seg.stats().frames > 0) {
    GST_DEBUG_OBJECT(self, "discontinuity at %.3f s: segment in progress discarded", frame.time);
    seg.reset();
    st.discont = true;
  }
  const std::size_t skipped = seg.stats().frames_skipped;
  std::vector<mimic::SegmentResult> results;
  try {
    results = seg.push(frame);
  } catch (const mimic::Error& e) {
    GST_ELEMENT_ERROR(self, STREAM, FAILED, ("%s", e.what()), (nullptr));
    return GST_FLOW_ERROR;
  }
  if (seg.stats().frames_skipped > skipped && !st.warned_skipped) {
    st.warned_skipped = true;
    GST_ELEMENT_WARNING(self, STREAM, FAILED, ("Frames whose time does not increase are skipped"),
                        ("first at %.6f s", frame.time));
  }
  return emit(self, st, results);
}

gboolean sink_event(GstPad* pad, GstObject* parent, GstEvent* event) {
  GstSeqBuffer* self = self_of(parent);
  State& st = *self->state;
  switch (GST_EVENT_TYPE(event)) {
    case GST_EVENT_CAPS: {
      GstCaps* caps = nullptr;
      gst_event_parse_caps(event, &caps);
      const GstStructure* s = gst_caps_get_structure(caps, 0);
      const bool video = gst_structure_has_name(s, "video/x-raw");
      GST_DEBUG_OBJECT(self, "input caps %" GST_PTR_FORMAT, caps);
      note_interval(self, st, interval_of(caps));
      if (video) {
        st.video = true;
        gst_event_unref(event);
        return TRUE;  // layout from the first buffer's meta
      }
      std::string why;
      auto layout = mimic::gst::layout_from_caps(caps, &why);
      gst_event_unref(event);
      if (!layout) {
        GST_ELEMENT_ERROR(self, STREAM, FORMAT, ("Input caps carry no usable marker layout"),
                          ("%s", why.c_str()));
        return FALSE;
      }
      st.video = false;
      if (st.layout && *st.layout == *layout && st.seg) return TRUE;
      if (st.seg) {  // a new layout: finish what the old one had
        auto results = st.seg->flush();
        emit(self, st, results);
        st.seg.reset();
        st.layout.reset();
      }
      return start_stream(self, st, *layout) ? TRUE : FALSE;
    }
    case GST_EVENT_SEGMENT:
      gst_event_copy_segment(event, &st.segment);
      if (st.segment.format != GST_FORMAT_TIME) {
        GST_ELEMENT_ERROR(self, STREAM, FORMAT, ("Only TIME segments are supported"),
                          ("got a %s segment", gst_format_get_name(st.segment.format)));
        gst_event_unref(event);
        return FALSE;
      }
      if (!st.caps_sent) {
        st.pending.push_back(event);  // after our caps
        return TRUE;
      }
      return gst_pad_event_default(pad, parent, event);
    case GST_EVENT_FLUSH_STOP:
      if (st.seg) st.seg->reset();
      st.discont = true;
      st.need_gap = true;  // the sinks lost their preroll
      return gst_pad_event_default(pad, parent, event);
    case GST_EVENT_EOS: {
      if (st.seg) {
        auto results = st.seg->flush();
        emit(self, st, results);
      }
      post_summary(self, st);
      if (st.seg && st.config.mode == SegmentMode::labels && st.seg->stats().frames > 0 &&
          st.seg->stats().segments == 0)
        GST_ELEMENT_WARNING(self, STREAM, FAILED,
                            ("mode=labels, but no frame had a behaviour label: no sequences"),
                            ("%zu frames; labels come from MimicLabelMeta, the marker meta's "
                             "label or ranges-location; rest-label is '%s'",
                             st.seg->stats().frames, st.config.rest_label.c_str()));
      if (st.warned_no_meta && !st.layout)
        GST_ELEMENT_WARNING(self, STREAM, FAILED,
                            ("No video buffer carried marker meta: no sequences"),
                            ("%" G_GUINT64_FORMAT " buffers skipped", st.no_meta));
      return gst_pad_push_event(self->srcpad, event);
    }
    case GST_EVENT_GAP:
      // Sequences are timestamped in the past of the input; a gap says nothing about them.
      gst_event_unref(event);
      return TRUE;
    default:
      if (GST_EVENT_IS_STICKY(event) && GST_EVENT_TYPE(event) != GST_EVENT_STREAM_START &&
          !st.caps_sent) {
        st.pending.push_back(event);  // after our caps
        return TRUE;
      }
      return gst_pad_event_default(pad, parent, event);
  }
}

// LATENCY: a sequence leaves when its segment is complete, up to own_latency() after its PTS;
// that adds to upstream's minimum and maximum latency (like a decoder or an aggregator that holds
// data). Without a bound (max-duration 0) the maximum is unlimited and nothing can be added to the
// minimum: clock-synchronised sinks downstream then need sync=false.
gboolean src_query(GstPad* pad, GstObject* parent, GstQuery* query) {
  GstSeqBuffer* self = self_of(parent);
  if (GST_QUERY_TYPE(query) != GST_QUERY_LATENCY) return gst_pad_query_default(pad, parent, query);
  if (!gst_pad_peer_query(self->sinkpad, query)) return FALSE;
  gboolean live = FALSE;
  GstClockTime min = 0, max = GST_CLOCK_TIME_NONE;
  gst_query_parse_latency(query, &live, &min, &max);
  GST_OBJECT_LOCK(self);
  const SegmentConfig c =
      GST_STATE(self) > GST_STATE_READY ? *self->latency_config : config_of(*self->settings);
  const GstClockTime own = own_latency(c, self->frame_interval);
  self->latency = own;
  GST_OBJECT_UNLOCK(self);
  if (GST_CLOCK_TIME_IS_VALID(own)) {
    min += own;
    if (GST_CLOCK_TIME_IS_VALID(max)) max += own;
  } else {
    GST_WARNING_OBJECT(self,
                       "max-duration is 0: a sequence can be late by any time; sinks that "
                       "synchronise to the clock downstream need sync=false");
    max = GST_CLOCK_TIME_NONE;
  }
  GST_DEBUG_OBJECT(self,
                   "latency: ours %" GST_TIME_FORMAT ", reporting live %d min %" GST_TIME_FORMAT
                   " max %" GST_TIME_FORMAT,
                   GST_TIME_ARGS(own), live, GST_TIME_ARGS(min), GST_TIME_ARGS(max));
  gst_query_set_latency(query, live, min, max);
  return TRUE;
}

gboolean sink_query(GstPad* pad, GstObject* parent, GstQuery* query) {
  switch (GST_QUERY_TYPE(query)) {
    case GST_QUERY_ALLOCATION:
      return FALSE;  // we only read the buffers; downstream's allocator is for sequences
    default:
      return gst_pad_query_default(pad, parent, query);
  }
}

}  // namespace

static void gst_seq_buffer_set_property(GObject* object, guint id, const GValue* value,
                                        GParamSpec* pspec) {
  GstSeqBuffer* self = self_of(object);
  GST_OBJECT_LOCK(self);
  Settings& s = *self->settings;
  switch (id) {
    case PROP_MODE:
      s.mode = SegmentMode(g_value_get_enum(value));
      break;
    case PROP_FRAMES:
      s.frames = g_value_get_uint(value);
      break;
    case PROP_WINDOW:
      s.window = g_value_get_double(value);
      break;
    case PROP_HOP:
      s.hop = g_value_get_double(value);
      break;
    case PROP_WINDOW_FRAMES:
      s.window_frames = g_value_get_uint(value);
      break;
    case PROP_HOP_FRAMES:
      s.hop_frames = g_value_get_uint(value);
      break;
    case PROP_MIN_DURATION:
      s.min_duration = g_value_get_double(value);
      break;
    case PROP_MAX_DURATION:
      s.max_duration = g_value_get_double(value);
      break;
    case PROP_MOTION_THRESHOLD:
      s.motion_threshold = g_value_get_double(value);
      break;
    case PROP_HYSTERESIS:
      s.hysteresis = g_value_get_double(value);
      break;
    case PROP_STILL_TIME:
      s.still_time = g_value_get_double(value);
      break;
    case PROP_STILL_THRESHOLD:
      s.still_threshold = g_value_get_double(value);
      break;
    case PROP_HOLD_TIME:
      s.hold_time = g_value_get_double(value);
      break;
    case PROP_MAX_GAP:
      s.max_gap = g_value_get_double(value);
      break;
    case PROP_MAX_MISSING:
      s.max_missing = g_value_get_double(value);
      break;
    case PROP_NORMALISE:
      s.normalise = mimic::Normalisation(g_value_get_enum(value));
      break;
    case PROP_ROOT_MARKER:
      s.root_marker = str_or_empty(g_value_get_string(value));
      break;
    case PROP_ROOT_REFERENCE:
      s.root_reference = mimic::RootReference(g_value_get_enum(value));
      break;
    case PROP_SCALE_MARKERS:
      s.scale_markers = str_or_empty(g_value_get_string(value));
      break;
    case PROP_RANGES_LOCATION:
      s.ranges_location = str_or_empty(g_value_get_string(value));
      break;
    case PROP_REST_LABEL:
      s.rest_label = str_or_empty(g_value_get_string(value));
      break;
    case PROP_DROP_UNLABELLED:
      s.drop_unlabelled = g_value_get_boolean(value);
      break;
    case PROP_EMIT_PARTIAL:
      s.emit_partial = g_value_get_boolean(value);
      break;
    case PROP_META:
      s.meta = MetaSource(g_value_get_enum(value));
      break;
    case PROP_POST_MESSAGES:
      s.post_messages = g_value_get_boolean(value);
      break;
    default:
      G_OBJECT_WARN_INVALID_PROPERTY_ID(object, id, pspec);
      GST_OBJECT_UNLOCK(self);
      return;
  }
  const bool running = GST_STATE(self) > GST_STATE_READY;
  GST_OBJECT_UNLOCK(self);
  if (running)
    GST_WARNING_OBJECT(self, "%s changed while running: it takes effect at the next start",
                       pspec->name);
  else
    GST_DEBUG_OBJECT(self, "%s set", pspec->name);
}

static void gst_seq_buffer_get_property(GObject* object, guint id, GValue* value,
                                        GParamSpec* pspec) {
  GstSeqBuffer* self = self_of(object);
  GST_OBJECT_LOCK(self);
  const Settings& s = *self->settings;
  switch (id) {
    case PROP_MODE:
      g_value_set_enum(value, int(s.mode));
      break;
    case PROP_FRAMES:
      g_value_set_uint(value, s.frames);
      break;
    case PROP_WINDOW:
      g_value_set_double(value, s.window);
      break;
    case PROP_HOP:
      g_value_set_double(value, s.hop);
      break;
    case PROP_WINDOW_FRAMES:
      g_value_set_uint(value, s.window_frames);
      break;
    case PROP_HOP_FRAMES:
      g_value_set_uint(value, s.hop_frames);
      break;
    case PROP_MIN_DURATION:
      g_value_set_double(value, s.min_duration);
      break;
    case PROP_MAX_DURATION:
      g_value_set_double(value, s.max_duration);
      break;
    case PROP_MOTION_THRESHOLD:
      g_value_set_double(value, s.motion_threshold);
      break;
    case PROP_HYSTERESIS:
      g_value_set_double(value, s.hysteresis);
      break;
    case PROP_STILL_TIME:
      g_value_set_double(value, s.still_time);
      break;
    case PROP_STILL_THRESHOLD:
      g_value_set_double(value, s.still_threshold);
      break;
    case PROP_HOLD_TIME:
      g_value_set_double(value, s.hold_time);
      break;
    case PROP_MAX_GAP:
      g_value_set_double(value, s.max_gap);
      break;
    case PROP_MAX_MISSING:
      g_value_set_double(value, s.max_missing);
      break;
    case PROP_NORMALISE:
      g_value_set_enum(value, int(s.normalise));
      break;
    case PROP_ROOT_MARKER:
      g_value_set_string(value, s.root_marker.empty() ? nullptr : s.root_marker.c_str());
      break;
    case PROP_ROOT_REFERENCE:
      g_value_set_enum(value, int(s.root_reference));
      break;
    case PROP_SCALE_MARKERS:
      g_value_set_string(value, s.scale_markers.empty() ? nullptr : s.scale_markers.c_str());
      break;
    case PROP_RANGES_LOCATION:
      g_value_set_string(value, s.ranges_location.empty() ? nullptr : s.ranges_location.c_str());
      break;
    case PROP_REST_LABEL:
      g_value_set_string(value, s.rest_label.c_str());
      break;
    case PROP_DROP_UNLABELLED:
      g_value_set_boolean(value, s.drop_unlabelled);
      break;
    case PROP_EMIT_PARTIAL:
      g_value_set_boolean(value, s.emit_partial);
      break;
    case PROP_META:
      g_value_set_enum(value, int(s.meta));
      break;
    case PROP_POST_MESSAGES:
      g_value_set_boolean(value, s.post_messages);
      break;
    case PROP_SEQUENCES:
      g_value_set_uint64(value, self->sequences);
      break;
    case PROP_DROPPED:
      g_value_set_uint64(value, self->dropped);
      break;
    default:
      G_OBJECT_WARN_INVALID_PROPERTY_ID(object, id, pspec);
      break;
  }
  GST_OBJECT_UNLOCK(self);
}

static GstStateChangeReturn gst_seq_buffer_change_state(GstElement* element,
                                                        GstStateChange transition) {
  GstSeqBuffer* self = self_of(element);
  if (transition == GST_STATE_CHANGE_READY_TO_PAUSED) {
    delete self->state;
    self->state = new State();
    GST_OBJECT_LOCK(self);
    self->sequences = 0;
    self->dropped = 0;
    GST_OBJECT_UNLOCK(self);
    if (!make_config(self, *self->state)) return GST_STATE_CHANGE_FAILURE;
  }
  const GstStateChangeReturn ret =
      GST_ELEMENT_CLASS(gst_seq_buffer_parent_class)->change_state(element, transition);
  if (transition == GST_STATE_CHANGE_PAUSED_TO_READY) {
    delete self->state;
    self->state = new State();
  }
  return ret;
}

static void gst_seq_buffer_finalize(GObject* object) {
  GstSeqBuffer* self = self_of(object);
  delete self->settings;
  delete self->state;
  delete self->latency_config;
  G_OBJECT_CLASS(gst_seq_buffer_parent_class)->finalize(object);
}

static void gst_seq_buffer_class_init(GstSeqBufferClass* klass) {
  GObjectClass* gobject_class = G_OBJECT_CLASS(klass);
  GstElementClass* element_class = GST_ELEMENT_CLASS(klass);
  GST_DEBUG_CATEGORY_INIT(seqbuffer_debug, "seqbuffer", 0,
                          "mimic: per-frame markers to behaviour sequences");
  mimic::gst::register_metas();

  gobject_class->set_property = gst_seq_buffer_set_property;
  gobject_class->get_property = gst_seq_buffer_get_property;
  gobject_class->finalize = gst_seq_buffer_finalize;
  element_class->change_state = GST_DEBUG_FUNCPTR(gst_seq_buffer_change_state);

  const auto rw = GParamFlags(G_PARAM_READWRITE | G_PARAM_STATIC_STRINGS | GST_PARAM_MUTABLE_READY);
  const auto ro = GParamFlags(G_PARAM_READABLE | G_PARAM_STATIC_STRINGS);

  g_object_class_install_property(
      gobject_class, PROP_MODE,
      g_param_spec_enum("mode", "Mode", "How the stream is cut into behaviour segments",
                        mode_type(), int(DEFAULT_MODE), rw));
  g_object_class_install_property(
      gobject_class, PROP_FRAMES,
      g_param_spec_uint("frames", "Frames (q)",
                        "Frames per output sequence: each segment is resampled by time to q "
                        "equally spaced frames",
                        2, 4096, DEFAULT_FRAMES, rw));
  g_object_class_install_property(
      gobject_class, PROP_WINDOW,
      g_param_spec_double("window", "Window (s)",
                          "mode=window: window length in seconds (unless window-frames is set)",
                          1e-3, 3600.0, DEFAULT_WINDOW, rw));
  g_object_class_install_property(
      gobject_class, PROP_HOP,
      g_param_spec_double("hop", "Hop (s)",
                          "mode=window: seconds between window starts; 0 = the window length "
                          "(no overlap)",
                          0.0, 3600.0, DEFAULT_HOP, rw));
  g_object_class_install_property(
      gobject_class, PROP_WINDOW_FRAMES,
      g_param_spec_uint("window-frames", "Window (frames)",
                        "mode=window: window length in frames; 0 = use window (seconds)", 0,
                        G_MAXINT, DEFAULT_WINDOW_FRAMES, rw));
  g_object_class_install_property(
      gobject_class, PROP_HOP_FRAMES,
      g_param_spec_uint("hop-frames", "Hop (frames)",
                        "mode=window with window-frames: frames between window starts; 0 = "
                        "window-frames",
                        0, G_MAXINT, DEFAULT_HOP_FRAMES, rw));
  g_object_class_install_property(
      gobject_class, PROP_MIN_DURATION,
      g_param_spec_double("min-duration", "Minimum duration (s)",
                          "motion and labels segments shorter than this are dropped, as are "
                          "partial segments of any mode at the end of the stream",
                          0.0, 3600.0, DEFAULT_MIN_DURATION, rw));
  g_object_class_install_property(
      gobject_class, PROP_MAX_DURATION,
      g_param_spec_double("max-duration", "Maximum duration (s)",
                          "motion and labels segments are cut at this length; 0 = no limit", 0.0,
                          3600.0, DEFAULT_MAX_DURATION, rw));
  g_object_class_install_property(
      gobject_class, PROP_MOTION_THRESHOLD,
      g_param_spec_double("motion-threshold", "Motion threshold",
                          "mode=motion: a segment starts when some marker is farther than this "
                          "fraction of the body size (rest pose bounding-box diagonal) from its "
                          "rest position",
                          1e-6, 10.0, DEFAULT_MOTION_THRESHOLD, rw));
  g_object_class_install_property(
      gobject_class, PROP_HYSTERESIS,
      g_param_spec_double("hysteresis", "Hysteresis",
                          "mode=motion: back at rest when every marker is within "
                          "motion-threshold * hysteresis",
                          1e-3, 1.0, DEFAULT_HYSTERESIS, rw));
  g_object_class_install_property(
      gobject_class, PROP_STILL_TIME,
      g_param_spec_double("still-time", "Still time (s)",
                          "mode=motion: the rest pose is the median of the first still-time "
                          "seconds of stillness, and is re-estimated whenever the figure holds "
                          "still this long near it",
                          1e-3, 60.0, DEFAULT_STILL_TIME, rw));
  g_object_class_install_property(
      gobject_class, PROP_STILL_THRESHOLD,
      g_param_spec_double("still-threshold", "Still threshold",
                          "mode=motion: still when every marker stays within a box whose "
                          "diagonal is this fraction of the body size",
                          1e-6, 10.0, DEFAULT_STILL_THRESHOLD, rw));
  g_object_class_install_property(
      gobject_class, PROP_HOLD_TIME,
      g_param_spec_double("hold-time", "Hold time (s)",
                          "mode=motion: holding a pose away from rest this long ends the segment "
                          "where the hold began, and the held pose becomes the rest pose; "
                          "shorter holds are part of the behaviour (>= still-time)",
                          1e-3, 60.0, DEFAULT_HOLD_TIME, rw));
  g_object_class_install_property(
      gobject_class, PROP_MAX_GAP,
      g_param_spec_double("max-gap", "Maximum gap (s)",
                          "A marker missing for up to this long is filled by interpolation in "
                          "time; a longer gap drops the segment",
                          0.0, 3600.0, DEFAULT_MAX_GAP, rw));
  g_object_class_install_property(
      gobject_class, PROP_MAX_MISSING,
      g_param_spec_double("max-missing", "Maximum missing fraction",
                          "A segment with a larger fraction of missing marker samples is "
                          "dropped with a warning",
                          0.0, 1.0, DEFAULT_MAX_MISSING, rw));
  g_object_class_install_property(
      gobject_class, PROP_NORMALISE,
      g_param_spec_enum("normalise", "Normalise",
                        "Normalisation of each sequence, for data from different bodies",
                        normalise_type(), int(DEFAULT_NORMALISE), rw));
  g_object_class_install_property(
      gobject_class, PROP_ROOT_MARKER,
      g_param_spec_string("root-marker", "Root marker",
                          "Marker moved to the origin by normalise=root|root-scale; in "
                          "mode=motion, poses are also compared relative to it",
                          nullptr, rw));
  g_object_class_install_property(
      gobject_class, PROP_ROOT_REFERENCE,
      g_param_spec_enum("root-reference", "Root reference",
                        "Which root position normalisation subtracts", root_reference_type(),
                        int(DEFAULT_ROOT_REFERENCE), rw));
  g_object_class_install_property(
      gobject_class, PROP_SCALE_MARKERS,
      g_param_spec_string("scale-markers", "Scale markers",
                          "\"a,b\": normalise=root-scale divides by the distance between these "
                          "markers (median over the sequence)",
                          nullptr, rw));
  g_object_class_install_property(
      gobject_class, PROP_RANGES_LOCATION,
      g_param_spec_string("ranges-location", "Ranges location",
                          "File of labelled time ranges \"start,end,label\" (docs/formats.md); "
                          "its labels replace the frames' own, in every mode",
                          nullptr, rw));
  g_object_class_install_property(
      gobject_class, PROP_REST_LABEL,
      g_param_spec_string("rest-label", "Rest label",
                          "mode=labels: runs with this label (and unlabelled runs) are not "
                          "behaviours",
                          DEFAULT_REST_LABEL, rw));
  g_object_class_install_property(
      gobject_class, PROP_DROP_UNLABELLED,
      g_param_spec_boolean("drop-unlabelled", "Drop unlabelled",
                           "mode=window|motion: drop segments none of whose frames has a label",
                           DEFAULT_DROP_UNLABELLED, rw));
  g_object_class_install_property(
      gobject_class, PROP_EMIT_PARTIAL,
      g_param_spec_boolean("emit-partial", "Emit partial",
                           "At EOS, emit the segment in progress (if at least min-duration "
                           "long) instead of dropping it",
                           DEFAULT_EMIT_PARTIAL, rw));
  g_object_class_install_property(
      gobject_class, PROP_META,
      g_param_spec_enum("meta", "Meta", "video/x-raw input: which marker meta to read", meta_type(),
                        int(DEFAULT_META), rw));
  g_object_class_install_property(
      gobject_class, PROP_POST_MESSAGES,
      g_param_spec_boolean("post-messages", "Post messages",
                           "Post an element message \"seqbuffer\" per segment, kept or dropped "
                           "(timestamp, stream-time, running-time, duration, label, frames, "
                           "partial, kept, reason, message)",
                           DEFAULT_POST_MESSAGES, rw));
  g_object_class_install_property(
      gobject_class, PROP_SEQUENCES,
      g_param_spec_uint64("sequences", "Sequences", "Sequences pushed since the last start", 0,
                          G_MAXUINT64, 0, ro));
  g_object_class_install_property(
      gobject_class, PROP_DROPPED,
      g_param_spec_uint64("dropped", "Dropped",
                          "Segments dropped since the last start (too short, missing data, "
                          "unlabelled, partial)",
                          0, G_MAXUINT64, 0, ro));

  gst_element_class_add_static_pad_template(element_class, &sink_template);
  gst_element_class_add_static_pad_template(element_class, &src_template);
  gst_element_class_set_static_metadata(
      element_class, "Behaviour sequence buffer", "Filter/Analyzer",
      "Cuts per-frame marker positions into behaviour sequences (window, motion or labels), "
      "fills short gaps, resamples each to q frames by time and optionally normalises it",
      "mimic");
  gst_type_mark_as_plugin_api(mode_type(), GstPluginAPIFlags(0));
  gst_type_mark_as_plugin_api(normalise_type(), GstPluginAPIFlags(0));
  gst_type_mark_as_plugin_api(root_reference_type(), GstPluginAPIFlags(0));
  gst_type_mark_as_plugin_api(meta_type(), GstPluginAPIFlags(0));
}

static void gst_seq_buffer_init(GstSeqBuffer* self) {
  self->settings = new Settings();
  self->state = new State();
  self->latency_config = new SegmentConfig(config_of(*self->settings));
  self->frame_interval = GST_CLOCK_TIME_NONE;
  self->latency = GST_CLOCK_TIME_NONE;
  self->sequences = 0;
  self->dropped = 0;
  self->sinkpad = gst_pad_new_from_static_template(&sink_template, "sink");
  gst_pad_set_chain_function(self->sinkpad, GST_DEBUG_FUNCPTR(chain));
  gst_pad_set_event_function(self->sinkpad, GST_DEBUG_FUNCPTR(sink_event));
  gst_pad_set_query_function(self->sinkpad, GST_DEBUG_FUNCPTR(sink_query));
  gst_element_add_pad(GST_ELEMENT(self), self->sinkpad);
  self->srcpad = gst_pad_new_from_static_template(&src_template, "src");
  gst_pad_use_fixed_caps(self->srcpad);
  gst_pad_set_query_function(self->srcpad, GST_DEBUG_FUNCPTR(src_query));
  gst_element_add_pad(GST_ELEMENT(self), self->srcpad);
}
