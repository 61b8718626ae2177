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
#include <cstdint>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "core/error.hpp"
#include "core/preparation.hpp"
#include "core/segment.hpp"
#include "elements/element.hpp"
#include "elements/elements.hpp"
#include "elements/enums.hpp"
#include "elements/streams.hpp"

GST_DEBUG_CATEGORY_STATIC(seqbuffer_debug);
#define GST_CAT_DEFAULT seqbuffer_debug

namespace {

using mimic::DropReason;
using mimic::Frame;
using mimic::Layout;
using mimic::SegmentConfig;
using mimic::SegmentMode;

using mimic::gst::MetaSource;
using mimic::gst::Mutable;

// normalise: core's Normalisation, or auto = what the preparation of the defaults chooses for the
// layout (mimic::auto_normalise, core/preparation.hpp), known when the layout is.
enum class Normalise { none, root, root_scale, centroid_scale, automatic };
// root-reference: core's RootReference, or auto = the preparation's choice for the normalisation.
enum class Reference { frame, first, automatic };

// Properties (the object lock); copied into a SegmentConfig at start. The counters are written by
// the streaming thread, under the object lock too.
//
// The preparation's defaults (frames, max-gap, max-missing, normalise, root-reference) are
// core/preparation.hpp's, the ones `mimic eval` and `mimic reproduce` use.
struct Settings {
  SegmentMode mode = SegmentMode::window;
  guint frames = guint(mimic::kDefaultFrames);
  double window = 4.0;
  double hop = 0.0;
  guint window_frames = 0;
  guint hop_frames = 0;
  double min_duration = 0.5;
  double max_duration = 10.0;
  double motion_threshold = 0.1;
  double hysteresis = 0.5;
  double still_time = 0.5;
  double still_threshold = 0.02;
  double hold_time = 2.0;
  double max_gap = mimic::kDefaultMaxGap;
  double max_missing = mimic::kDefaultMaxMissing;
  Normalise normalise = Normalise::automatic;
  std::string root_marker;
  Reference root_reference = Reference::automatic;
  std::string scale_markers;
  std::string ranges_location;
  std::string rest_label = "rest";
  bool drop_unlabelled = false;
  bool emit_partial = true;
  MetaSource meta = MetaSource::tracked;
  bool post_messages = false;
  guint64 sequences = 0;  // since the last start
  guint64 dropped = 0;
};

// The streaming thread's, between start() and stop().
struct State {
  SegmentConfig config;  // its preparation is made for the layout (prepare_for())
  std::vector<std::pair<std::string, std::string>> preparation;  // the properties that make it
  MetaSource meta = MetaSource::tracked;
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

#define GST_TYPE_SEQ_BUFFER (gst_seq_buffer_get_type())
G_DECLARE_FINAL_TYPE(GstSeqBuffer, gst_seq_buffer, GST, SEQ_BUFFER, GstElement)

struct _GstSeqBuffer {
  GstElement parent;
  GstPad* sinkpad;
  GstPad* srcpad;
  Settings* settings;  // the object lock
  State* state;        // the streaming thread
  // What the latency query needs (the object lock): the segmentation settings in use (copied at
  // start; the properties before that) and the input frame interval once known.
  SegmentConfig* latency_config;
  GstClockTime frame_interval;
  GstClockTime latency;  // the last one reported (NONE before), to post a message on a change
};

G_DEFINE_TYPE(GstSeqBuffer, gst_seq_buffer, GST_TYPE_ELEMENT)
GST_ELEMENT_REGISTER_DEFINE_WITH_CODE(seqbuffer, "seqbuffer", GST_RANK_NONE, GST_TYPE_SEQ_BUFFER,
                                      mimic::gst::register_metas())
using Life = mimic::gst::Lifecycle<GstSeqBuffer>;

namespace {

GType mode_type() {
  static const GType t = mimic::gst::enum_type<SegmentMode>(
      "GstSeqBufferMode",
      {{SegmentMode::window, "window",
        "Fixed windows of window seconds (or window-frames) every hop"},
       {SegmentMode::motion, "motion",
        "From leaving the rest pose to being back at rest or holding a pose (motion-threshold, "
        "hold-time)"},
       {SegmentMode::labels, "labels",
        "Runs of the same label (label meta, marker file label column or ranges-location)"}});
  return t;
}

GType normalise_type() {
  static const GType t = mimic::gst::enum_type<Normalise>(
      "GstSeqBufferNormalise",
      {{Normalise::none, "none", "Coordinates as they come"},
       {Normalise::root, "root", "Translate the root marker to the origin"},
       {Normalise::root_scale, "root-scale",
        "Translate the root marker to the origin and divide by the body length (scale-markers)"},
       {Normalise::centroid_scale, "centroid-scale",
        "Translate the centroid of all markers to the origin and divide by their spread"},
       {Normalise::automatic, "auto",
        "What `mimic eval` does by default, chosen from the layout's marker names (docs/"
        "evaluation.md)"}});
  return t;
}

GType root_reference_type() {
  static const GType t = mimic::gst::enum_type<Reference>(
      "GstSeqBufferRootReference",
      {{Reference::frame, "frame", "Each frame's own root position (removes travel)"},
       {Reference::first, "first", "The root position of the sequence's first frame"},
       {Reference::automatic, "auto", "The default preparation's choice (as `mimic eval`)"}});
  return t;
}

GstSeqBuffer* self_of(gpointer p) { return GST_SEQ_BUFFER(p); }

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
  return c;
}

// The preparation properties as core/preparation.hpp reads them (preparation_from_properties):
// the "auto" ones and unset marker names are left out, so the core's defaults decide them.
std::vector<std::pair<std::string, std::string>> preparation_properties(const Settings& s) {
  auto number = [](double v) {
    if (std::isinf(v)) return std::string("inf");
    char b[G_ASCII_DTOSTR_BUF_SIZE];
    return std::string(g_ascii_dtostr(b, sizeof b, v));
  };
  std::vector<std::pair<std::string, std::string>> p{{"frames", std::to_string(s.frames)},
                                                     {"max-gap", number(s.max_gap)},
                                                     {"max-missing", number(s.max_missing)}};
  static constexpr const char* kModes[] = {"none", "root", "root-scale", "centroid-scale", "auto"};
  p.emplace_back("normalise", kModes[int(s.normalise)]);
  if (!s.root_marker.empty()) p.emplace_back("root-marker", s.root_marker);
  if (s.root_reference != Reference::automatic)
    p.emplace_back("root-reference", s.root_reference == Reference::first ? "first" : "frame");
  if (!s.scale_markers.empty()) p.emplace_back("scale-markers", s.scale_markers);
  return p;
}

// The longest time from a sequence's first frame (its PTS) to the arrival of the frame that
// completes it (core completion_latency_ns), or NONE when there is no bound. `interval` is the
// input frame interval (NONE when not known: counted as 0).
GstClockTime own_latency(const SegmentConfig& c, GstClockTime interval) {
  const std::optional<std::uint64_t> ns =
      mimic::completion_latency_ns(c, GST_CLOCK_TIME_IS_VALID(interval) ? interval : 0);
  return ns ? GstClockTime(*ns) : GST_CLOCK_TIME_NONE;
}

// Recomputes our latency and posts a latency message when it changed since the last answer.
void update_latency(GstSeqBuffer* self, GstClockTime interval) {
  GstClockTime now;
  bool post;
  {
    mimic::gst::ObjectLock lock(self);
    const bool changed_interval = interval != self->frame_interval;
    self->frame_interval = interval;
    now = own_latency(*self->latency_config, interval);
    post = changed_interval && self->latency != now && GST_CLOCK_TIME_IS_VALID(self->latency);
  }
  if (post) {
    GST_INFO_OBJECT(self, "latency is now %" GST_TIME_FORMAT, GST_TIME_ARGS(now));
    gst_element_post_message(GST_ELEMENT(self), gst_message_new_latency(GST_OBJECT(self)));
  }
}

// Builds the segmentation config from the properties; false (and an element error) when a
// setting cannot be read or the ranges file is bad.
bool make_config(GstSeqBuffer* self, State& st) {
  const Settings s = mimic::gst::copy(self, *self->settings);
  SegmentConfig& c = st.config;
  c = config_of(s);
  st.meta = s.meta;
  st.post_messages = s.post_messages;
  st.preparation = preparation_properties(s);
  if (!s.scale_markers.empty()) {
    const auto comma = s.scale_markers.find(',');
    if (comma == std::string::npos || s.scale_markers.find(',', comma + 1) != std::string::npos) {
      GST_ELEMENT_ERROR(
          self, LIBRARY, SETTINGS,
          ("scale-markers: expected two marker names \"a,b\", got '%s'", s.scale_markers.c_str()),
          (nullptr));
      return false;
    }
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
    } catch (...) {
      mimic::gst::rethrow_for("ranges-location", s.ranges_location,
                              mimic::gst::PropertyError::Doing::reading);
    }
    GST_INFO_OBJECT(self, "%zu labelled ranges from %s", c.ranges.size(),
                    s.ranges_location.c_str());
  }
  const SegmentConfig latency = config_of(s);
  mimic::gst::ObjectLock lock(self);
  *self->latency_config = latency;
  self->frame_interval = GST_CLOCK_TIME_NONE;
  self->latency = GST_CLOCK_TIME_NONE;
  return true;
}

// Layout known: create the segmenter and send our caps, then the held sticky events.
bool start_stream(GstSeqBuffer* self, State& st, const Layout& layout) {
  try {
    // The same preparation `mimic eval` makes of these properties for this layout.
    st.config.prepare = mimic::preparation_from_properties(st.preparation, layout);
    GST_INFO_OBJECT(self, "preparation: %s", mimic::describe(st.config.prepare).c_str());
    st.seg.emplace(layout, st.config);
  } catch (const mimic::Error& e) {
    GST_ELEMENT_ERROR(self, LIBRARY, SETTINGS, ("%s", e.what()),
                      ("layout %s, dims %d", layout.names_string().c_str(), layout.dims()));
    return false;
  }
  st.layout = layout;
  GstCaps* caps = mimic::gst::sequence_caps(layout, st.config.prepare);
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
  GstStructure* s =
      mimic::gst::timed_structure("seqbuffer", st.segment, ts, to_clock(r.t_end) - ts);
  gst_structure_set(s, "label", G_TYPE_STRING, r.label.c_str(), "frames", G_TYPE_UINT,
                    guint(r.frames), "partial", G_TYPE_BOOLEAN, gboolean(r.partial), "kept",
                    G_TYPE_BOOLEAN, gboolean(r.ok()), "reason", G_TYPE_STRING,
                    r.ok() ? "" : mimic::to_string(r.reason), "message", G_TYPE_STRING,
                    r.message.c_str(), nullptr);
  mimic::gst::post_element_message(GST_ELEMENT(self), s);
}

void note_drop(GstSeqBuffer* self, State& st, const mimic::SegmentResult& r) {
  const auto i = std::size_t(r.reason);
  ++st.dropped[i];
  {
    mimic::gst::ObjectLock lock(self);
    ++self->settings->dropped;
  }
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
    mimic::gst::set_normalise_meta(buf, r.transform);  // so that lda-synth can undo it
    GST_BUFFER_PTS(buf) = to_clock(seq.t_begin);
    GST_BUFFER_DURATION(buf) = to_clock(seq.t_end) - to_clock(seq.t_begin);
    if (st.discont) {
      GST_BUFFER_FLAG_SET(buf, GST_BUFFER_FLAG_DISCONT);
      st.discont = false;
    }
    {
      mimic::gst::ObjectLock lock(self);
      ++self->settings->sequences;
    }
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
  if (!self->state) {
    gst_buffer_unref(buf);
    return GST_FLOW_FLUSHING;
  }
  State& st = *self->state;
  const char* meta_name = mimic::gst::meta_name(st.meta);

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
            ("meta=%s", mimic::gst::to_string(st.meta)));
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
  if (!self->state) return gst_pad_event_default(pad, parent, event);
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
  GstClockTime own;
  {
    mimic::gst::ObjectLock lock(self);
    const SegmentConfig c =
        GST_STATE(self) > GST_STATE_READY ? *self->latency_config : config_of(*self->settings);
    own = own_latency(c, self->frame_interval);
    self->latency = own;
  }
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

namespace {

const mimic::gst::Properties<Settings>& properties() {
  using S = Settings;
  const auto when = Mutable::ready;
  static const auto p =
      mimic::gst::Properties<Settings>()
          .enumeration("mode", "Mode", "How the stream is cut into behaviour segments", &S::mode,
                       mode_type(), when)
          .number("frames", "Frames (q)",
                  "Frames per output sequence: each segment is resampled by time to q equally "
                  "spaced frames",
                  &S::frames, 2u, 4096u, when)
          .number("window", "Window (s)",
                  "mode=window: window length in seconds (unless window-frames is set)", &S::window,
                  1e-3, 3600.0, when)
          .number("hop", "Hop (s)",
                  "mode=window: seconds between window starts; 0 = the window length (no overlap)",
                  &S::hop, 0.0, 3600.0, when)
          .number("window-frames", "Window (frames)",
                  "mode=window: window length in frames; 0 = use window (seconds)",
                  &S::window_frames, 0u, guint(G_MAXINT), when)
          .number("hop-frames", "Hop (frames)",
                  "mode=window with window-frames: frames between window starts; 0 = "
                  "window-frames",
                  &S::hop_frames, 0u, guint(G_MAXINT), when)
          .number("min-duration", "Minimum duration (s)",
                  "motion and labels segments shorter than this are dropped, as are partial "
                  "segments of any mode at the end of the stream",
                  &S::min_duration, 0.0, 3600.0, when)
          .number("max-duration", "Maximum duration (s)",
                  "motion and labels segments are cut at this length; 0 = no limit",
                  &S::max_duration, 0.0, 3600.0, when)
          .number("motion-threshold", "Motion threshold",
                  "mode=motion: a segment starts when some marker is farther than this fraction "
                  "of the body size (rest pose bounding-box diagonal) from its rest position",
                  &S::motion_threshold, 1e-6, 10.0, when)
          .number("hysteresis", "Hysteresis",
                  "mode=motion: back at rest when every marker is within motion-threshold * "
                  "hysteresis",
                  &S::hysteresis, 1e-3, 1.0, when)
          .number("still-time", "Still time (s)",
                  "mode=motion: the rest pose is the median of the first still-time seconds of "
                  "stillness, and is re-estimated whenever the figure holds still this long near "
                  "it",
                  &S::still_time, 1e-3, 60.0, when)
          .number("still-threshold", "Still threshold",
                  "mode=motion: still when every marker stays within a box whose diagonal is this "
                  "fraction of the body size",
                  &S::still_threshold, 1e-6, 10.0, when)
          .number("hold-time", "Hold time (s)",
                  "mode=motion: holding a pose away from rest this long ends the segment where the "
                  "hold began, and the held pose becomes the rest pose; shorter holds are part of "
                  "the behaviour (>= still-time)",
                  &S::hold_time, 1e-3, 60.0, when)
          .number("max-gap", "Maximum gap (s)",
                  "A marker missing for up to this long is filled by interpolation in time; a "
                  "longer gap drops the segment (inf = every gap is filled, as `mimic eval`)",
                  &S::max_gap, 0.0, std::numeric_limits<double>::infinity(), when)
          .number("max-missing", "Maximum missing fraction",
                  "A segment with a larger fraction of missing marker samples (or a marker never "
                  "seen) is dropped with a warning",
                  &S::max_missing, 0.0, 1.0, when)
          .enumeration("normalise", "Normalise",
                       "Normalisation of each sequence, for data from different bodies (auto: "
                       "as `mimic eval`, from the layout's marker names)",
                       &S::normalise, normalise_type(), when)
          .string("root-marker", "Root marker",
                  "Marker moved to the origin by normalise=root|root-scale; in mode=motion, poses "
                  "are also compared relative to it",
                  &S::root_marker, when)
          .enumeration("root-reference", "Root reference",
                       "Which root (or centroid) position normalisation subtracts",
                       &S::root_reference, root_reference_type(), when)
          .string("scale-markers", "Scale markers",
                  "\"a,b\": normalise=root-scale divides by the distance between these markers "
                  "(median over the sequence)",
                  &S::scale_markers, when)
          .path("ranges-location", "Ranges location",
                "File of labelled time ranges \"start,end,label\" (docs/formats.md); its labels "
                "replace the frames' own, in every mode",
                &S::ranges_location, mimic::gst::PathKind::input, when)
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
                       mimic::gst::meta_source_type(), when)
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

bool start(GstElement* element) {
  GstSeqBuffer* self = self_of(element);
  {
    mimic::gst::ObjectLock lock(self);
    self->settings->sequences = 0;
    self->settings->dropped = 0;
  }
  auto st = std::make_unique<State>();
  if (!make_config(self, *st)) return false;
  Life::adopt(self, std::move(st));
  return true;
}

void finalize_also(GstSeqBuffer* self) { delete self->latency_config; }

}  // namespace

static void gst_seq_buffer_class_init(GstSeqBufferClass* klass) {
  GObjectClass* gobject_class = G_OBJECT_CLASS(klass);
  GstElementClass* element_class = GST_ELEMENT_CLASS(klass);
  GST_DEBUG_CATEGORY_INIT(seqbuffer_debug, "seqbuffer", 0,
                          "mimic: per-frame markers to behaviour sequences");
  Life::class_init(klass, finalize_also);
  properties().install(gobject_class, seqbuffer_debug, Life::settings_of);
  element_class->change_state = mimic::gst::guard<Life::change_state<start>, "change_state">;

  mimic::gst::add_pad_template(element_class, "sink", GST_PAD_SINK, MIMIC_MARKERS_OR_VIDEO_CAPS);
  mimic::gst::add_pad_template(element_class, "src", GST_PAD_SRC, MIMIC_SEQUENCE_CAPS);
  gst_element_class_set_static_metadata(
      element_class, "Behaviour sequence buffer", "Filter/Analyzer/Metadata",
      "Cuts per-frame marker positions into behaviour sequences (window, motion or labels), "
      "fills short gaps, resamples each to q frames by time and optionally normalises it",
      MIMIC_AUTHOR);
}

static void gst_seq_buffer_init(GstSeqBuffer* self) {
  using mimic::gst::pad_guard;
  Life::init(self);
  self->latency_config = new SegmentConfig(config_of(*self->settings));
  self->frame_interval = GST_CLOCK_TIME_NONE;
  self->latency = GST_CLOCK_TIME_NONE;
  self->sinkpad = mimic::gst::add_pad(GST_ELEMENT(self), "sink",
                                      {.chain = pad_guard<chain, "chain">,
                                       .event = pad_guard<sink_event, "sink event">,
                                       .query = pad_guard<sink_query, "sink query">});
  self->srcpad =
      mimic::gst::add_pad(GST_ELEMENT(self), "src", {.query = pad_guard<src_query, "src query">});
}
