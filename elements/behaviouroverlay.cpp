// behaviouroverlay: a video with what mimic saw and decided drawn on it (docs/elements.md,
// "behaviouroverlay"): the tracked stick figure (the MimicMarkersMeta of each frame, bones and
// joints as skeletonrender draws them, core/figure_draw.hpp), the stream time, and — when its
// request pad `decisions` is linked to ipca's output — the behaviour decided for the sequence the
// frame belongs to, drawn over every frame of that sequence ("at its time").
//
// A decision is made when its sequence has ended, after its frames went by; so the element is a
// GstAggregator that holds each video frame until the decisions stream has told what covers it:
// a decision whose sequence ends after the frame, a sequence without a decision, a gap, or the
// end of the decisions stream. The frames of the sequence in progress wait upstream (give the
// video branch a queue without limits: at most seqbuffer's max-duration of frames). In a live
// pipeline the aggregator's latency bounds the wait; a decision arriving later is drawn from then
// on as the last decision.
#include <gst/base/gstaggregator.h>
#include <gst/gst.h>
#include <gst/video/video.h>

#include <cmath>
#include <cstdio>
#include <mutex>
#include <opencv2/imgproc.hpp>
#include <optional>
#include <string>

#include "core/figure_draw.hpp"
#include "elements/element.hpp"
#include "elements/elements.hpp"
#include "elements/enums.hpp"
#include "elements/streams.hpp"

GST_DEBUG_CATEGORY_STATIC(behaviouroverlay_debug);
#define GST_CAT_DEFAULT behaviouroverlay_debug

namespace {

using mimic::gst::MetaSource;

// Properties (the object lock).
struct Settings {
  bool show_figure = true;
  bool show_time = true;
  bool show_decision = true;
  MetaSource meta = MetaSource::tracked;
};

struct Decided {
  GstClockTime start = 0, end = 0;
  mimic::gst::Classification c;
  std::string true_label;
};

struct State {
  GstVideoInfo info{};
  bool have_info = false;
  GstClockTime horizon = 0;     // the decisions stream has said everything before this
  std::optional<Decided> last;  // the last decision passed
  std::optional<mimic::Layout> layout;
  std::vector<cv::Scalar> colours;
  guint64 frames = 0, drawn_decisions = 0;
};

}  // namespace

// The streaming thread is the aggregator's src task.
struct _GstBehaviourOverlay : mimic::gst::Instance<GstAggregator, State, Settings> {
  GstAggregatorPad* video;
  GstAggregatorPad* decisions;  // object lock; nullptr until requested
};
MIMIC_ELEMENT(GstBehaviourOverlay, gst_behaviour_overlay, BEHAVIOUR_OVERLAY, GstAggregator,
              GST_TYPE_AGGREGATOR, behaviouroverlay, "behaviouroverlay")

static GstStaticPadTemplate video_template = GST_STATIC_PAD_TEMPLATE(
    "video", GST_PAD_SINK, GST_PAD_ALWAYS, GST_STATIC_CAPS(MIMIC_OVERLAY_VIDEO_CAPS));
static GstStaticPadTemplate decisions_template = GST_STATIC_PAD_TEMPLATE(
    "decisions", GST_PAD_SINK, GST_PAD_REQUEST, GST_STATIC_CAPS(MIMIC_SEQUENCE_CAPS));
static GstStaticPadTemplate src_template = GST_STATIC_PAD_TEMPLATE(
    "src", GST_PAD_SRC, GST_PAD_ALWAYS, GST_STATIC_CAPS(MIMIC_OVERLAY_VIDEO_CAPS));

static const mimic::gst::Properties<Settings>& properties() {
  using mimic::gst::Mutable;
  static const auto p =
      mimic::gst::Properties<Settings>()
          .boolean("show-figure", "Show figure",
                   "Draw the tracked stick figure (bones and joints of the frame's marker "
                   "metadata)",
                   &Settings::show_figure, Mutable::playing)
          .live()
          .boolean("show-time", "Show time", "Draw the frame's stream time (top right)",
                   &Settings::show_time, Mutable::playing)
          .live()
          .boolean("show-decision", "Show decision",
                   "Draw the decided behaviour over the frames of its sequence (top left; with "
                   "the true label below it when the stream has one)",
                   &Settings::show_decision, Mutable::playing)
          .live()
          .enumeration("meta", "Meta", "Which marker metadata to draw", &Settings::meta,
                       mimic::gst::meta_source_type(), Mutable::playing)
          .live();
  return p;
}

static Settings settings_copy(GstBehaviourOverlay* self) {
  return mimic::gst::copy(self, *self->settings);
}

static GstAggregatorPad* decisions_pad(GstBehaviourOverlay* self) {
  GST_OBJECT_LOCK(self);
  GstAggregatorPad* p =
      self->decisions ? GST_AGGREGATOR_PAD(gst_object_ref(self->decisions)) : nullptr;
  GST_OBJECT_UNLOCK(self);
  return p;
}

static std::string clock_text(GstClockTime t) {
  if (!GST_CLOCK_TIME_IS_VALID(t)) return "-:--:--.-";
  const guint64 ds = t / (GST_SECOND / 10);
  char b[32];
  std::snprintf(b, sizeof b, "%u:%02u:%02u.%u", unsigned(ds / 36000), unsigned(ds / 600 % 60),
                unsigned(ds / 10 % 60), unsigned(ds % 10));
  return b;
}

// Draws onto a mapped BGR/BGRx frame.
static void draw(GstBehaviourOverlay* self, const Settings& s, GstBuffer* buf,
                 const GstVideoFrame& vf, GstClockTime stream_time, const Decided* d) {
  State* st = self->state;
  const int w = GST_VIDEO_FRAME_WIDTH(&vf), h = GST_VIDEO_FRAME_HEIGHT(&vf);
  const int channels = GST_VIDEO_INFO_FORMAT(&st->info) == GST_VIDEO_FORMAT_BGR ? 3 : 4;
  cv::Mat frame(h, w, channels == 3 ? CV_8UC3 : CV_8UC4, GST_VIDEO_FRAME_PLANE_DATA(&vf, 0),
                std::size_t(GST_VIDEO_FRAME_PLANE_STRIDE(&vf, 0)));
  // OpenCV draws on three channels; a four-channel frame goes through a BGR copy.
  cv::Mat bgr;
  if (channels == 3)
    bgr = frame;
  else
    cv::cvtColor(frame, bgr, cv::COLOR_BGRA2BGR);

  if (s.show_figure) {
    mimic::Layout layout;
    mimic::Frame markers;
    int mw = 0, mh = 0;
    const char* meta = mimic::gst::meta_name(s.meta);
    if (mimic::gst::get_markers_meta(buf, meta, layout, markers, &mw, &mh)) {
      if (mw > 0 && mh > 0 && (mw != w || mh != h))
        for (auto& m : markers.markers) {
          m.p[0] *= double(w) / mw;
          m.p[1] *= double(h) / mh;
        }
      if (!st->layout || !(layout == *st->layout)) {
        st->layout = layout;
        st->colours = mimic::figure_joint_colours(layout);
      }
      mimic::FigureStyle style;
      style.bone = cv::Scalar(250, 250, 250);
      style.bone_outline = cv::Scalar(20, 20, 20);
      style.joint = st->colours;
      style.joint_outline = cv::Scalar(20, 20, 20);
      mimic::draw_figure(bgr, layout, markers, style);
    }
  }
  const double text_h = std::max(9.0, h / 22.0);
  const int pad = std::max(2, h / 60);
  if (s.show_time) {
    const std::string t = clock_text(stream_time);
    int base = 0;
    const double scale = text_h / 22.0;
    const cv::Size size = cv::getTextSize(t, cv::FONT_HERSHEY_SIMPLEX, scale,
                                          std::max(1, int(std::lround(text_h / 12.0))), &base);
    mimic::draw_caption(bgr, t, {w - size.width - 2 * pad - pad, pad}, text_h);
  }
  if (s.show_decision && d) {
    const bool wrong = !d->true_label.empty() && (d->c.unknown || d->c.label != d->true_label);
    const std::string text = d->c.unknown ? "unknown (" + d->c.label + "?)" : d->c.label;
    const cv::Scalar box = d->c.unknown ? cv::Scalar(90, 90, 90)
                           : wrong      ? cv::Scalar(30, 30, 170)
                                        : cv::Scalar(120, 70, 10);
    const cv::Rect r = mimic::draw_caption(bgr, text, {pad, pad}, text_h, {255, 255, 255}, box);
    if (!d->true_label.empty())
      mimic::draw_caption(bgr, "true " + d->true_label, {pad, r.y + r.height + pad / 2},
                          text_h * 0.8, {255, 255, 255}, cv::Scalar(40, 40, 40));
  }
  if (channels == 4) {
    // Back into the four-channel frame, keeping its fourth channel.
    std::vector<cv::Mat> planes;
    cv::split(frame, planes);
    std::vector<cv::Mat> drawn;
    cv::split(bgr, drawn);
    for (int i = 0; i < 3; ++i) drawn[std::size_t(i)].copyTo(planes[std::size_t(i)]);
    cv::merge(planes, frame);
  }
}

static GstClockTime buffer_end(GstBuffer* b) {
  const GstClockTime pts = GST_BUFFER_PTS(b);
  if (!GST_CLOCK_TIME_IS_VALID(pts)) return 0;
  return pts + (GST_BUFFER_DURATION_IS_VALID(b) ? GST_BUFFER_DURATION(b) : 0);
}

static GstFlowReturn emit(GstBehaviourOverlay* self, GstBuffer* in, const Decided* d) {
  State* st = self->state;
  const Settings s = settings_copy(self);
  GstBuffer* out = gst_buffer_make_writable(in);
  GstVideoFrame vf;
  if (!gst_video_frame_map(&vf, &st->info, out, GST_MAP_READWRITE)) {
    gst_buffer_unref(out);
    GST_ELEMENT_ERROR(self, STREAM, FAILED, ("behaviouroverlay: cannot map a video frame"),
                      (nullptr));
    return GST_FLOW_ERROR;
  }
  GST_OBJECT_LOCK(self->video);
  const GstClockTime stream_time =
      gst_segment_to_stream_time(&self->video->segment, GST_FORMAT_TIME, GST_BUFFER_PTS(out));
  GST_OBJECT_UNLOCK(self->video);
  draw(self, s, out, vf, stream_time, d);
  gst_video_frame_unmap(&vf);
  ++st->frames;
  if (d) ++st->drawn_decisions;
  return gst_aggregator_finish_buffer(GST_AGGREGATOR(self), out);
}

static GstFlowReturn gst_behaviour_overlay_aggregate(GstAggregator* agg, gboolean timeout) {
  auto* self = GST_BEHAVIOUR_OVERLAY(agg);
  State* st = self->state;
  GstBuffer* video = gst_aggregator_pad_peek_buffer(self->video);
  if (!video) return gst_aggregator_pad_is_eos(self->video) ? GST_FLOW_EOS : GST_FLOW_OK;
  if (!st->have_info) {
    gst_buffer_unref(video);
    GST_ELEMENT_ERROR(self, CORE, NEGOTIATION, ("behaviouroverlay: video before caps"), (nullptr));
    return GST_FLOW_NOT_NEGOTIATED;
  }
  const GstClockTime t = GST_BUFFER_PTS(video);
  GstAggregatorPad* dpad = decisions_pad(self);
  std::optional<Decided> current;
  bool ready = !dpad || !GST_CLOCK_TIME_IS_VALID(t) || timeout;
  while (dpad && !ready) {
    GstBuffer* d = gst_aggregator_pad_peek_buffer(dpad);
    if (!d) {
      // Nothing queued: the frame can go when the decisions stream is over or has passed it.
      ready = gst_aggregator_pad_is_eos(dpad) || t < st->horizon;
      break;
    }
    const GstClockTime end = buffer_end(d);
    std::optional<mimic::gst::Classification> c = mimic::gst::get_classification_meta(d);
    if (!c || t >= end) {
      // A sequence without a decision or a gap, or a decision that ends before this frame: it
      // says what there is up to its end; move on.
      st->horizon = std::max(st->horizon, end);
      if (c) {
        st->last = Decided{GST_BUFFER_PTS(d), end, *c, mimic::gst::get_label_meta(d).value_or("")};
      }
      gst_buffer_unref(d);
      gst_aggregator_pad_drop_buffer(dpad);
      continue;
    }
    if (t >= GST_BUFFER_PTS(d))
      current = Decided{GST_BUFFER_PTS(d), end, *c, mimic::gst::get_label_meta(d).value_or("")};
    gst_buffer_unref(d);
    ready = true;
  }
  if (dpad) gst_object_unref(dpad);
  if (!ready) {
    gst_buffer_unref(video);
    return GST_FLOW_OK;  // wait for the decisions stream
  }
  // Live and late: the last decision, when the frame is still inside its sequence.
  if (!current && st->last && GST_CLOCK_TIME_IS_VALID(t) && t >= st->last->start &&
      t < st->last->end)
    current = st->last;
  gst_aggregator_pad_drop_buffer(self->video);
  return emit(self, video, current ? &*current : nullptr);
}

static gboolean gst_behaviour_overlay_sink_event(GstAggregator* agg, GstAggregatorPad* pad,
                                                 GstEvent* event) {
  auto* self = GST_BEHAVIOUR_OVERLAY(agg);
  if (pad == self->video) {
    if (GST_EVENT_TYPE(event) == GST_EVENT_CAPS) {
      GstCaps* caps = mimic::gst::caps_of(event);
      GstVideoInfo info;
      const bool ok = gst_video_info_from_caps(&info, caps);
      const GstVideoFormat f = ok ? GST_VIDEO_INFO_FORMAT(&info) : GST_VIDEO_FORMAT_UNKNOWN;
      if (!ok ||
          (f != GST_VIDEO_FORMAT_BGR && f != GST_VIDEO_FORMAT_BGRx && f != GST_VIDEO_FORMAT_BGRA)) {
        GST_ELEMENT_ERROR(self, CORE, NEGOTIATION,
                          ("behaviouroverlay: video caps it cannot draw on (BGR, BGRx or BGRA: "
                           "put a videoconvert before it)"),
                          ("%" GST_PTR_FORMAT, caps));
        gst_event_unref(event);
        return FALSE;
      }
      self->state->info = info;
      self->state->have_info = true;
      // The output is the video: update_src_caps() gives downstream these caps.
      gst_pad_mark_reconfigure(GST_AGGREGATOR_SRC_PAD(agg));
      gst_event_unref(event);
      return TRUE;
    }
    if (GST_EVENT_TYPE(event) == GST_EVENT_SEGMENT) {
      const GstSegment* seg = nullptr;
      gst_event_parse_segment(event, &seg);
      if (seg->format == GST_FORMAT_TIME) gst_aggregator_update_segment(agg, seg);
    }
  } else if (GST_EVENT_TYPE(event) == GST_EVENT_CAPS) {
    gst_event_unref(event);  // the decisions' caps are not ours to forward
    return TRUE;
  }
  return GST_AGGREGATOR_CLASS(gst_behaviour_overlay_parent_class)->sink_event(agg, pad, event);
}

// The output caps are the video's, whatever else downstream could take.
static GstFlowReturn gst_behaviour_overlay_update_src_caps(GstAggregator* agg, GstCaps* caps,
                                                           GstCaps** ret) {
  auto* self = GST_BEHAVIOUR_OVERLAY(agg);
  GstCaps* current = gst_pad_get_current_caps(GST_PAD(self->video));
  if (!current) return GST_AGGREGATOR_FLOW_NEED_DATA;
  if (!gst_caps_can_intersect(current, caps)) {
    GST_ELEMENT_ERROR(self, CORE, NEGOTIATION,
                      ("behaviouroverlay: downstream does not take the video's format"),
                      ("video %" GST_PTR_FORMAT ", downstream %" GST_PTR_FORMAT, current, caps));
    gst_caps_unref(current);
    return GST_FLOW_NOT_NEGOTIATED;
  }
  *ret = current;
  return GST_FLOW_OK;
}

static gboolean gst_behaviour_overlay_sink_query(GstAggregator* agg, GstAggregatorPad* pad,
                                                 GstQuery* query) {
  auto* self = GST_BEHAVIOUR_OVERLAY(agg);
  if (pad == self->video && GST_QUERY_TYPE(query) == GST_QUERY_CAPS) {
    // Any of our formats, whatever downstream takes (it gets what the video is).
    GstCaps* filter = nullptr;
    gst_query_parse_caps(query, &filter);
    GstCaps* templ = gst_pad_get_pad_template_caps(GST_PAD(pad));
    GstCaps* res = filter ? gst_caps_intersect_full(filter, templ, GST_CAPS_INTERSECT_FIRST)
                          : gst_caps_ref(templ);
    gst_caps_unref(templ);
    gst_query_set_caps_result(query, res);
    gst_caps_unref(res);
    return TRUE;
  }
  return GST_AGGREGATOR_CLASS(gst_behaviour_overlay_parent_class)->sink_query(agg, pad, query);
}

static GstAggregatorPad* gst_behaviour_overlay_create_new_pad(GstAggregator* agg,
                                                              GstPadTemplate* templ,
                                                              const gchar* /*name*/,
                                                              const GstCaps* /*caps*/) {
  auto* self = GST_BEHAVIOUR_OVERLAY(agg);
  if (templ->direction != GST_PAD_SINK || templ->presence != GST_PAD_REQUEST) return nullptr;
  GST_OBJECT_LOCK(self);
  if (self->decisions) {
    GST_OBJECT_UNLOCK(self);
    GST_WARNING_OBJECT(self, "the decisions pad is already requested");
    return nullptr;
  }
  auto* pad =
      GST_AGGREGATOR_PAD(g_object_new(GST_TYPE_AGGREGATOR_PAD, "name", "decisions", "direction",
                                      GST_PAD_SINK, "template", templ, nullptr));
  self->decisions = GST_AGGREGATOR_PAD(gst_object_ref(pad));
  GST_OBJECT_UNLOCK(self);
  return pad;
}

static void gst_behaviour_overlay_release_pad(GstElement* element, GstPad* pad) {
  auto* self = GST_BEHAVIOUR_OVERLAY(element);
  GST_OBJECT_LOCK(self);
  if (GST_PAD(self->decisions) == pad) {
    gst_object_unref(self->decisions);
    self->decisions = nullptr;
  }
  GST_OBJECT_UNLOCK(self);
  GST_ELEMENT_CLASS(gst_behaviour_overlay_parent_class)->release_pad(element, pad);
}

static gboolean gst_behaviour_overlay_stop(GstAggregator* agg) {
  auto* self = GST_BEHAVIOUR_OVERLAY(agg);
  if (self->state)
    GST_INFO_OBJECT(self, "%" G_GUINT64_FORMAT " frames, %" G_GUINT64_FORMAT " with a decision",
                    self->state->frames, self->state->drawn_decisions);
  Life::drop(self);
  return TRUE;
}

static GstFlowReturn gst_behaviour_overlay_flush(GstAggregator* agg) {
  auto* self = GST_BEHAVIOUR_OVERLAY(agg);
  if (self->state) {
    self->state->horizon = 0;
    self->state->last.reset();
  }
  return GST_FLOW_OK;
}

static void gst_behaviour_overlay_finalize_also(GstBehaviourOverlay* self) {
  if (self->decisions) gst_object_unref(self->decisions);
}

static void gst_behaviour_overlay_class_init(GstBehaviourOverlayClass* klass) {
  auto* element_class = GST_ELEMENT_CLASS(klass);
  auto* agg_class = GST_AGGREGATOR_CLASS(klass);
  Life::class_init(klass,
                   {&behaviouroverlay_debug, "mimic behaviour overlay", "Behaviour overlay",
                    "Filter/Editor/Video",
                    "Draws on a video the tracked stick figure, the stream time and, from ipca's "
                    "decisions on a second pad, the behaviour decided over the frames it covers"},
                   gst_behaviour_overlay_finalize_also);
  Life::install(klass, properties());
  using mimic::gst::guard;
  element_class->release_pad = guard<gst_behaviour_overlay_release_pad, "release_pad">;
  agg_class->aggregate = guard<gst_behaviour_overlay_aggregate, "aggregate">;
  agg_class->sink_event = guard<gst_behaviour_overlay_sink_event, "sink_event">;
  agg_class->sink_query = guard<gst_behaviour_overlay_sink_query, "sink_query">;
  agg_class->update_src_caps = guard<gst_behaviour_overlay_update_src_caps, "update_src_caps">;
  agg_class->create_new_pad = guard<gst_behaviour_overlay_create_new_pad, "create_new_pad">;
  agg_class->start = guard<Life::start<GstAggregator>, "start">;
  agg_class->stop = guard<gst_behaviour_overlay_stop, "stop">;
  agg_class->flush = guard<gst_behaviour_overlay_flush, "flush">;

  gst_element_class_add_static_pad_template_with_gtype(element_class, &video_template,
                                                       GST_TYPE_AGGREGATOR_PAD);
  gst_element_class_add_static_pad_template_with_gtype(element_class, &decisions_template,
                                                       GST_TYPE_AGGREGATOR_PAD);
  gst_element_class_add_static_pad_template(element_class, &src_template);
}

static void gst_behaviour_overlay_init(GstBehaviourOverlay* self) {
  Life::init(self);
  self->decisions = nullptr;
  GstPadTemplate* templ = gst_element_class_get_pad_template(GST_ELEMENT_GET_CLASS(self), "video");
  self->video =
      GST_AGGREGATOR_PAD(g_object_new(GST_TYPE_AGGREGATOR_PAD, "name", "video", "direction",
                                      GST_PAD_SINK, "template", templ, nullptr));
  gst_element_add_pad(GST_ELEMENT(self), GST_PAD(self->video));
}
