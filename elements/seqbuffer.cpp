// seqbuffer: per-frame markers in, behaviour sequences X_i out (docs/elements.md, "seqbuffer").
//
// A plain GstElement with a chain function rather than a GstBaseTransform: the output caps depend
// on data (for video input the layout is only known from the first buffer's marker meta), the
// output rate has nothing to do with the input rate (zero or several sequences per frame), and
// none of GstBaseTransform's 1:1 machinery (passthrough, in-place, transform_size, allocation, QoS)
// applies. The segmentation is core/segment.hpp, the same code `mimic eval` runs; the settings,
// the preparation, the latency and the reports of dropped segments are core/segment_stream.hpp;
// the properties are declared in elements/seqbuffer_settings.cpp.
#include <gst/gst.h>

#include <cmath>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "base/error.hpp"
#include "core/segment_stream.hpp"
#include "elements/element.hpp"
#include "elements/elements.hpp"
#include "elements/enums.hpp"
#include "elements/seqbuffer_settings.hpp"
#include "elements/streams.hpp"

GST_DEBUG_CATEGORY_STATIC(seqbuffer_debug);
#define GST_CAT_DEFAULT seqbuffer_debug

namespace {

using mimic::Frame;
using mimic::Layout;

using mimic::gst::MetaSource;
using Settings = mimic::gst::SeqBufferSettings;

// The streaming thread's, between start() and stop().
struct State {
  State(mimic::SegmentStream s, MetaSource m, bool post)
      : stream(std::move(s)), meta(m), post_messages(post) {
    gst_segment_init(&segment, GST_FORMAT_TIME);
  }
  ~State() {
    for (GstEvent* e : pending) gst_event_unref(e);
  }
  mimic::SegmentStream stream;  // the segmenter, once the layout is known, and its reports
  MetaSource meta;
  bool post_messages;
  GstSegment segment;              // the input's, for stream and running time
  bool video = false;              // video/x-raw in: frames come from marker meta
  bool caps_sent = false;          // our caps are out
  bool discont = true;             // next output buffer gets DISCONT
  bool latency_announced = false;  // a LATENCY message was posted after the first sequence
  bool need_gap = true;            // no output since the start or a flush: a GAP lets sinks preroll
  std::vector<GstEvent*> pending;  // sticky events held until our caps are out
  bool warned_no_pts = false;
  GstClockTime interval = GST_CLOCK_TIME_NONE;  // input frame interval, once known
};

}  // namespace

struct _GstSeqBuffer : mimic::gst::Instance<GstElement, State, Settings> {
  GstPad* sinkpad;
  GstPad* srcpad;
  // What the latency query answers (the object lock): the settings in use (those of the start;
  // the properties before it), the input frame interval and the latency last reported.
  mimic::SegmentLatency* latency;
};
MIMIC_ELEMENT(GstSeqBuffer, gst_seq_buffer, SEQ_BUFFER, GstElement, GST_TYPE_ELEMENT, seqbuffer,
              "seqbuffer")

namespace {

GstSeqBuffer* self_of(gpointer p) { return GST_SEQ_BUFFER(p); }

GstClockTime to_clock(double seconds) {
  return GstClockTime(std::llround(seconds * double(GST_SECOND)));
}

void warn(GstSeqBuffer* self, const mimic::SegmentNotice& n) {
  if (n.detail.empty())
    GST_ELEMENT_WARNING(self, STREAM, FAILED, ("%s", n.message.c_str()), (nullptr));
  else
    GST_ELEMENT_WARNING(self, STREAM, FAILED, ("%s", n.message.c_str()), ("%s", n.detail.c_str()));
}

// The input frames are `interval` apart: a latency message when that changes what was reported.
void note_interval(GstSeqBuffer* self, State& st, GstClockTime interval) {
  if (!GST_CLOCK_TIME_IS_VALID(interval) || interval == st.interval) return;
  st.interval = interval;
  bool post;
  GstClockTime now;
  {
    mimic::gst::ObjectLock lock(self);
    post = self->latency->set_interval(interval);
    now = self->latency->own();
  }
  if (post) {
    GST_INFO_OBJECT(self, "latency is now %" GST_TIME_FORMAT, GST_TIME_ARGS(now));
    gst_element_post_message(GST_ELEMENT(self), gst_message_new_latency(GST_OBJECT(self)));
  }
}

// The input frame interval from the caps' framerate; NONE when absent or variable (0/1).
GstClockTime interval_of(const GstCaps* caps) {
  gint n = 0, d = 0;
  const GstStructure* s = gst_caps_get_structure(caps, 0);
  if (!gst_structure_get_fraction(s, "framerate", &n, &d) || n <= 0 || d <= 0)
    return GST_CLOCK_TIME_NONE;
  return gst_util_uint64_scale_int(GST_SECOND, d, n);
}

// Layout known: create the segmenter and send our caps, then the held sticky events.
bool start_stream(GstSeqBuffer* self, State& st, const Layout& layout) {
  try {
    // The same preparation `mimic eval` makes of these properties for this layout.
    st.stream.start(layout);
    GST_INFO_OBJECT(self, "preparation: %s", mimic::describe(st.stream.config().prepare).c_str());
  } catch (const mimic::Error& e) {
    GST_ELEMENT_ERROR(self, LIBRARY, SETTINGS, ("%s", e.what()),
                      ("layout %s, dims %d", layout.names_string().c_str(), layout.dims()));
    return false;
  }
  GstCaps* caps = mimic::gst::sequence_caps(layout, st.stream.config().prepare);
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

GstFlowReturn emit(GstSeqBuffer* self, State& st,
                   const std::vector<mimic::SegmentResult>& results) {
  GstFlowReturn ret = GST_FLOW_OK;
  for (const mimic::SegmentResult& r : results) {
    post_segment_message(self, st, r);
    if (!r.ok()) {
      {
        mimic::gst::ObjectLock lock(self);
        ++self->settings->dropped;
      }
      GST_DEBUG_OBJECT(self, "dropped segment %.3f-%.3f s (%s): %s", r.t_begin, r.t_end,
                       mimic::to_string(r.reason), r.message.c_str());
      if (const auto notice = st.stream.dropped(r)) warn(self, *notice);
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

// The frame of a video buffer, from its marker meta (the first one gives the layout);
// GST_FLOW_CUSTOM_SUCCESS: no layout yet, the buffer is skipped.
GstFlowReturn video_frame(GstSeqBuffer* self, State& st, GstBuffer* buf, Frame& frame) {
  const char* meta_name = mimic::gst::meta_name(st.meta);
  Layout layout;
  Frame meta_frame;
  const bool has = mimic::gst::get_markers_meta(buf, meta_name, layout, meta_frame);
  if (has && !st.stream.started() && !start_stream(self, st, layout)) return GST_FLOW_ERROR;
  mimic::SegmentStream::VideoFrame v =
      st.stream.video_frame(has ? &layout : nullptr, std::move(meta_frame),
                            double(GST_BUFFER_PTS(buf)) / double(GST_SECOND),
                            mimic::gst::get_label_meta(buf).value_or(""),
                            {meta_name, std::string("meta=") + mimic::gst::to_string(st.meta)});
  if (v.warning) warn(self, *v.warning);
  if (v.error) {
    GST_ELEMENT_ERROR(self, STREAM, FORMAT, ("%s", v.error->message.c_str()),
                      ("%s", v.error->detail.c_str()));
    return GST_FLOW_ERROR;
  }
  if (!v.frame) return GST_FLOW_CUSTOM_SUCCESS;
  frame = std::move(*v.frame);
  return GST_FLOW_OK;
}

// The frame of a markers buffer.
GstFlowReturn markers_frame(GstSeqBuffer* self, State& st, GstBuffer* buf, Frame& frame) {
  const std::optional<Layout>& layout = st.stream.layout();
  if (!st.stream.started()) {
    GST_ELEMENT_ERROR(self, CORE, NEGOTIATION, ("Data before caps"), (nullptr));
    return GST_FLOW_NOT_NEGOTIATED;
  }
  if (!mimic::gst::buffer_to_frame(buf, *layout, frame)) {
    GST_ELEMENT_ERROR(self, STREAM, DECODE, ("A markers buffer does not match its caps"),
                      ("%" G_GSIZE_FORMAT " bytes, the layout %s (dims %d) needs %zu",
                       gst_buffer_get_size(buf), layout->names_string().c_str(), layout->dims(),
                       layout->size() * (layout->dims() + 1) * 8));
    return GST_FLOW_ERROR;
  }
  return GST_FLOW_OK;
}

GstFlowReturn chain(GstPad* /*pad*/, GstObject* parent, GstBuffer* buf) {
  GstSeqBuffer* self = self_of(parent);
  if (!Life::state_for(self, buf)) return GST_FLOW_FLUSHING;
  State& st = *self->state;
  if (!GST_BUFFER_PTS_IS_VALID(buf)) {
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
  const GstFlowReturn read =
      st.video ? video_frame(self, st, buf, frame) : markers_frame(self, st, buf, frame);
  if (read != GST_FLOW_OK) {
    gst_buffer_unref(buf);
    return read == GST_FLOW_CUSTOM_SUCCESS ? GST_FLOW_OK : read;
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
  mimic::SegmentStream::Pushed p;
  try {
    p = st.stream.push(frame, discont);
  } catch (const mimic::Error& e) {
    GST_ELEMENT_ERROR(self, STREAM, FAILED, ("%s", e.what()), (nullptr));
    return GST_FLOW_ERROR;
  }
  if (p.discarded) {
    GST_DEBUG_OBJECT(self, "discontinuity at %.3f s: segment in progress discarded", frame.time);
    st.discont = true;
  }
  if (p.warning) warn(self, *p.warning);
  return emit(self, st, p.results);
}

gboolean sink_event(GstSeqBuffer* self, State& st, GstPad* pad, GstEvent* event) {
  switch (GST_EVENT_TYPE(event)) {
    case GST_EVENT_CAPS: {
      GstCaps* caps = mimic::gst::caps_of(event);
      const bool video = gst_structure_has_name(gst_caps_get_structure(caps, 0), "video/x-raw");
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
      if (st.stream.started() && *st.stream.layout() == *layout) return TRUE;
      if (st.stream.started()) emit(self, st, st.stream.stop());  // finish the old layout's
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
      break;
    case GST_EVENT_FLUSH_STOP:
      st.stream.reset();
      st.discont = true;
      st.need_gap = true;  // the sinks lost their preroll
      return gst_pad_event_default(pad, GST_OBJECT(self), event);
    case GST_EVENT_EOS: {
      emit(self, st, st.stream.flush());
      for (const mimic::SegmentNotice& n : st.stream.end_notices()) warn(self, n);
      return gst_pad_push_event(self->srcpad, event);
    }
    case GST_EVENT_GAP:
      // Sequences are timestamped in the past of the input; a gap says nothing about them.
      gst_event_unref(event);
      return TRUE;
    default:
      break;
  }
  if (GST_EVENT_IS_STICKY(event) && GST_EVENT_TYPE(event) != GST_EVENT_STREAM_START &&
      !st.caps_sent) {
    st.pending.push_back(event);  // after our caps
    return TRUE;
  }
  return gst_pad_event_default(pad, GST_OBJECT(self), event);
}

// LATENCY: a sequence leaves when its segment is complete, up to SegmentLatency::own() after its
// PTS; that adds to upstream's minimum and maximum latency (like a decoder or an aggregator that
// holds data).
gboolean src_query(GstPad* pad, GstObject* parent, GstQuery* query) {
  GstSeqBuffer* self = self_of(parent);
  if (GST_QUERY_TYPE(query) != GST_QUERY_LATENCY) return gst_pad_query_default(pad, parent, query);
  if (!gst_pad_peer_query(self->sinkpad, query)) return FALSE;
  gboolean live = FALSE;
  GstClockTime min = 0, max = GST_CLOCK_TIME_NONE;
  gst_query_parse_latency(query, &live, &min, &max);
  mimic::SegmentLatency::Answer a;
  {
    mimic::gst::ObjectLock lock(self);
    if (GST_STATE(self) <= GST_STATE_READY)
      self->latency->set_config(mimic::segment_config(*self->settings));
    a = self->latency->answer(min, max);
  }
  if (!GST_CLOCK_TIME_IS_VALID(a.own))
    GST_WARNING_OBJECT(self,
                       "max-duration is 0: a sequence can be late by any time; sinks that "
                       "synchronise to the clock downstream need sync=false");
  GST_DEBUG_OBJECT(self,
                   "latency: ours %" GST_TIME_FORMAT ", reporting live %d min %" GST_TIME_FORMAT
                   " max %" GST_TIME_FORMAT,
                   GST_TIME_ARGS(a.own), live, GST_TIME_ARGS(a.min), GST_TIME_ARGS(a.max));
  gst_query_set_latency(query, live, a.min, a.max);
  return TRUE;
}

// Allocation stops here: we only read the buffers; downstream's allocator is for sequences.
gboolean sink_query(GstPad* pad, GstObject* parent, GstQuery* query) {
  if (GST_QUERY_TYPE(query) == GST_QUERY_ALLOCATION) return FALSE;
  return gst_pad_query_default(pad, parent, query);
}

bool start(GstElement* element) {
  GstSeqBuffer* self = self_of(element);
  Settings s;
  {
    mimic::gst::ObjectLock lock(self);
    self->settings->sequences = 0;
    self->settings->dropped = 0;
    s = *self->settings;
  }
  if (const auto problem = mimic::settings_problem(s)) {
    GST_ELEMENT_ERROR(self, LIBRARY, SETTINGS, ("%s", problem->c_str()), (nullptr));
    return false;
  }
  std::vector<mimic::LabelRange> ranges;
  if (!s.ranges_location.empty()) {
    try {
      ranges = mimic::read_label_ranges(s.ranges_location);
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
    GST_INFO_OBJECT(self, "%zu labelled ranges from %s", ranges.size(), s.ranges_location.c_str());
  }
  {
    mimic::gst::ObjectLock lock(self);
    self->latency->restart(mimic::segment_config(s));
  }
  Life::adopt(self, std::make_unique<State>(mimic::SegmentStream(s, std::move(ranges)), s.meta,
                                            s.post_messages));
  return true;
}

void finalize_also(GstSeqBuffer* self) { delete self->latency; }

}  // namespace

static void gst_seq_buffer_class_init(GstSeqBufferClass* klass) {
  Life::class_init(
      klass,
      {&seqbuffer_debug, "mimic: per-frame markers to behaviour sequences",
       "Behaviour sequence buffer", "Filter/Analyzer/Metadata",
       "Cuts per-frame marker positions into behaviour sequences (window, motion or labels), fills "
       "short gaps, resamples each to q frames by time and optionally normalises it",
       MIMIC_MARKERS_OR_VIDEO_CAPS, MIMIC_SEQUENCE_CAPS},
      finalize_also);
  Life::install(klass, mimic::gst::seqbuffer_properties());
  GST_ELEMENT_CLASS(klass)->change_state =
      mimic::gst::guard<Life::change_state<start>, "change_state">;
}

static void gst_seq_buffer_init(GstSeqBuffer* self) {
  using mimic::gst::pad_guard;
  Life::init(self,
             {.chain = pad_guard<chain, "chain">,
              .event = mimic::gst::sink_event_guard<sink_event, "sink event">,
              .query = pad_guard<sink_query, "sink query">},
             {.query = pad_guard<src_query, "src query">});
  self->latency = new mimic::SegmentLatency(mimic::segment_config(*self->settings));
}
