// markerenc: a marker stream (application/x-mimic-markers, or video carrying MimicMarkersMeta /
// MimicTruthMeta) to the marker CSV text of docs/formats.md: the header first, then one row per
// buffer, so `... ! markerenc ! filesink location=take.csv` records a stream that
// `filesrc location=take.csv ! markerparse` replays with the same values and timestamps.
#include <gst/gst.h>
#include <gst/video/video.h>

#include <optional>
#include <string>

#include "base/error.hpp"
#include "core/marker_csv.hpp"
#include "elements/element.hpp"
#include "elements/elements.hpp"
#include "elements/enums.hpp"
#include "elements/streams.hpp"

GST_DEBUG_CATEGORY_STATIC(markerenc_debug);
#define GST_CAT_DEFAULT markerenc_debug

namespace {

using mimic::gst::MetaSource;

// Properties (the object lock).
struct Settings {
  MetaSource meta = MetaSource::tracked;
};

// The streaming thread's, between start() and stop().
struct State {
  bool video = false;  // video/x-raw input: the markers come from a meta
  std::optional<mimic::Layout> caps_layout;
  double fps = 0.0;
  std::optional<mimic::Layout> layout;  // of the file, fixed by the header
  bool header_sent = false;
  bool caps_sent = false;
  double last_time = 0.0;
  bool have_time = false;
  guint64 rows = 0;
  guint64 offset = 0;  // bytes pushed
  guint64 skipped = 0;
  bool warned_missing = false, warned_backwards = false;
  int video_width = 0, video_height = 0;
  std::string meta_name;
};

}  // namespace

struct _GstMarkerEnc : mimic::gst::Instance<GstElement, State, Settings> {
  GstPad* sinkpad;
  GstPad* srcpad;
};
MIMIC_ELEMENT(GstMarkerEnc, gst_marker_enc, MARKER_ENC, GstElement, GST_TYPE_ELEMENT, markerenc,
              "markerenc")

namespace {

const mimic::gst::Properties<Settings>& properties() {
  static const auto p = mimic::gst::Properties<Settings>().enumeration(
      "meta", "Meta",
      "Video input: which marker metadata to write (marker-stream input ignores it)",
      &Settings::meta, mimic::gst::meta_source_type(), mimic::gst::Mutable::ready);
  return p;
}

GstFlowReturn push_text(GstMarkerEnc* self, const std::string& text, GstClockTime pts,
                        GstClockTime duration, bool header) {
  State* st = self->state;
  if (!st->caps_sent) {
    GstCaps* caps = gst_caps_new_empty_simple(mimic::gst::kCsvCapsName);
    gst_pad_set_caps(self->srcpad, caps);
    gst_caps_unref(caps);
    st->caps_sent = true;
  }
  return gst_pad_push(self->srcpad,
                      mimic::gst::text_buffer(text, pts, duration, st->offset, header));
}

gboolean sink_event(GstMarkerEnc* self, State& st, GstPad* pad, GstEvent* event) {
  if (GST_EVENT_TYPE(event) == GST_EVENT_CAPS) {
    GstCaps* caps = mimic::gst::caps_of(event);
    const GstStructure* s = gst_caps_get_structure(caps, 0);
    st.video = gst_structure_has_name(s, "video/x-raw");
    gint n = 0, d = 1;
    st.fps =
        gst_structure_get_fraction(s, "framerate", &n, &d) && n > 0 && d > 0 ? double(n) / d : 0.0;
    if (!st.video) {
      std::string why;
      auto layout = mimic::gst::layout_from_caps(caps, &why);
      if (!layout) {
        GST_ELEMENT_ERROR(self, STREAM, FORMAT, ("markerenc: invalid marker caps: %s", why.c_str()),
                          ("caps %" GST_PTR_FORMAT, caps));
        gst_event_unref(event);
        return FALSE;
      }
      if (st.layout && !(*layout == *st.layout)) {
        GST_ELEMENT_ERROR(self, STREAM, FORMAT,
                          ("markerenc: the layout changed mid-stream (one file holds one layout)"),
                          ("was '%s', now '%s'", st.layout->names_string().c_str(),
                           layout->names_string().c_str()));
        gst_event_unref(event);
        return FALSE;
      }
      st.caps_layout = *layout;
    }
    gst_event_unref(event);
    if (!st.caps_sent) {
      GstCaps* out = gst_caps_new_empty_simple(mimic::gst::kCsvCapsName);
      const gboolean ok = gst_pad_set_caps(self->srcpad, out);
      gst_caps_unref(out);
      st.caps_sent = ok;
      return ok;
    }
    return TRUE;
  }
  if (GST_EVENT_TYPE(event) == GST_EVENT_EOS) {
    if (st.skipped > 0)
      GST_INFO_OBJECT(self, "%" G_GUINT64_FORMAT " buffers without markers were not written",
                      st.skipped);
    if (st.rows == 0)
      GST_ELEMENT_WARNING(self, STREAM, FORMAT, ("markerenc: no marker frame was written"),
                          ("the stream ended before any buffer carried markers"));
  }
  return gst_pad_event_default(pad, GST_OBJECT(self), event);
}

GstFlowReturn chain(GstPad*, GstObject* parent, GstBuffer* in) {
  auto* self = GST_MARKER_ENC(parent);
  State* st = Life::state_for(self, in);
  if (!st) return GST_FLOW_FLUSHING;
  mimic::Layout layout;
  mimic::Frame frame;
  bool have = false;
  if (st->video) {
    const MetaSource which = mimic::gst::copy(self, self->settings->meta);
    const char* name = mimic::gst::meta_name(which);
    int w = 0, h = 0;
    have = mimic::gst::get_markers_meta(in, name, layout, frame, &w, &h);
    if (have && frame.label.empty()) frame.label = mimic::gst::get_label_meta(in).value_or("");
    if (!have && st->layout) {
      // Known layout, no markers on this frame: a row with every marker missing.
      layout = *st->layout;
      frame = mimic::Frame(layout.size());
      frame.label = mimic::gst::get_label_meta(in).value_or("");
      have = true;
      if (!st->warned_missing) {
        GST_ELEMENT_WARNING(
            self, STREAM, FORMAT,
            ("markerenc: a video buffer has no %s; written with every marker "
             "missing",
             name),
            ("first at buffer %" GST_TIME_FORMAT, GST_TIME_ARGS(GST_BUFFER_PTS(in))));
        st->warned_missing = true;
      }
    } else if (!have) {
      if (!st->warned_missing) {
        GST_ELEMENT_WARNING(self, STREAM, FORMAT,
                            ("markerenc: video buffers carry no %s (meta=%s?); skipped until one "
                             "does",
                             name, which == MetaSource::truth ? "tracked" : "truth"),
                            (nullptr));
        st->warned_missing = true;
      }
      ++st->skipped;
      gst_buffer_unref(in);
      return GST_FLOW_OK;
    }
    if (!st->header_sent && w > 0 && h > 0) {
      // The frame size, so a reader knows what the pixel coordinates refer to.
      st->video_width = w;
      st->video_height = h;
      st->meta_name = name;
    }
  } else {
    if (!st->caps_layout) {
      gst_buffer_unref(in);
      GST_ELEMENT_ERROR(self, CORE, NEGOTIATION, ("markerenc: marker buffer before caps"),
                        (nullptr));
      return GST_FLOW_NOT_NEGOTIATED;
    }
    layout = *st->caps_layout;
    if (!mimic::gst::buffer_to_frame(in, layout, frame)) {
      GST_ELEMENT_ERROR(self, STREAM, FORMAT,
                        ("markerenc: marker buffer does not match the layout of the caps"),
                        ("%" G_GSIZE_FORMAT " bytes for %zu markers in %d dims",
                         gst_buffer_get_size(in), layout.size(), layout.dims()));
      gst_buffer_unref(in);
      return GST_FLOW_ERROR;
    }
    have = true;
  }

  // Time: the buffer's PTS in seconds.
  const GstClockTime pts = GST_BUFFER_PTS(in);
  const GstClockTime duration = GST_BUFFER_DURATION(in);
  if (!GST_CLOCK_TIME_IS_VALID(pts)) {
    GST_ELEMENT_ERROR(self, STREAM, FORMAT, ("markerenc: buffer without a timestamp"),
                      ("row %" G_GUINT64_FORMAT " would have no time", st->rows + 1));
    gst_buffer_unref(in);
    return GST_FLOW_ERROR;
  }
  frame.time = double(pts) / GST_SECOND;
  gst_buffer_unref(in);
  if (st->have_time && frame.time < st->last_time) {
    if (!st->warned_backwards) {
      GST_ELEMENT_WARNING(self, STREAM, FORMAT,
                          ("markerenc: time went backwards (%.9f s after %.9f s); such frames are "
                           "dropped, a marker file's times never decrease",
                           frame.time, st->last_time),
                          (nullptr));
      st->warned_backwards = true;
    }
    return GST_FLOW_OK;
  }

  GstFlowReturn ret = GST_FLOW_OK;
  try {
    if (!st->header_sent) {
      mimic::MarkerFileHeader header;
      header.layout = layout;
      header.fps = st->fps;
      if (st->video_width > 0) {
        header.meta.emplace_back("video_width", std::to_string(st->video_width));
        header.meta.emplace_back("video_height", std::to_string(st->video_height));
        header.meta.emplace_back("video_meta", st->meta_name);
      }
      st->layout = layout;
      ret = push_text(self, mimic::marker_csv_header(header), pts, 0, true);
      st->header_sent = true;
      if (ret != GST_FLOW_OK) return ret;
    } else if (!(layout == *st->layout)) {
      GST_ELEMENT_ERROR(self, STREAM, FORMAT,
                        ("markerenc: the layout changed mid-stream (one file holds one layout)"),
                        ("was '%s', now '%s'", st->layout->names_string().c_str(),
                         layout.names_string().c_str()));
      return GST_FLOW_ERROR;
    }
    const std::string row = mimic::marker_csv_row(layout, frame);
    st->last_time = frame.time;
    st->have_time = true;
    ++st->rows;
    ret = push_text(self, row, pts, duration, false);
  } catch (const mimic::Error& e) {
    GST_ELEMENT_ERROR(
        self, STREAM, ENCODE,
        ("markerenc: cannot write frame %" G_GUINT64_FORMAT ": %s", st->rows + 1, e.what()),
        (nullptr));
    return GST_FLOW_ERROR;
  }
  return ret;
}

}  // namespace

static void gst_marker_enc_class_init(GstMarkerEncClass* klass) {
  Life::class_init(klass, {&markerenc_debug, "mimic marker CSV encoder", "Marker CSV encoder",
                           "Codec/Encoder/Metadata",
                           "Writes a marker stream (or the marker metadata of video) as mimic's "
                           "marker CSV: the header, then one row per frame with its time and label",
                           MIMIC_MARKERS_OR_VIDEO_CAPS, MIMIC_CSV_CAPS});
  Life::install(klass, properties());
  GST_ELEMENT_CLASS(klass)->change_state = mimic::gst::guard<Life::change_state<>, "change_state">;
}

static void gst_marker_enc_init(GstMarkerEnc* self) {
  using mimic::gst::pad_guard;
  Life::init(self, {.chain = pad_guard<chain, "chain">,
                    .event = mimic::gst::sink_event_guard<sink_event, "sink event">});
}
