// markerparse: marker CSV text (docs/formats.md; from filesrc in chunks of any size) to a marker
// stream, application/x-mimic-markers with the layout and framerate of the header, one buffer per
// row, PTS = the row's time, the row's label as MimicLabelMeta. Bad input is an element error
// naming file:line:column (the filesrc location when upstream answers the URI query).
#include <gst/gst.h>

#include <cmath>
#include <memory>
#include <optional>
#include <string>

#include "base/error.hpp"
#include "core/marker_csv.hpp"
#include "elements/element.hpp"
#include "elements/elements.hpp"
#include "elements/streams.hpp"

GST_DEBUG_CATEGORY_STATIC(markerparse_debug);
#define GST_CAT_DEFAULT markerparse_debug

namespace {

// No properties.
struct Settings {};

// The streaming thread's, between start() and stop().
struct State {
  std::unique_ptr<mimic::MarkerCsvParser> parser;
  std::string source;   // name used in errors
  std::string pending;  // bytes after the last newline
  bool caps_sent = false;
  bool segment_sent = false;
  bool failed = false;
  gint fps_n = 0, fps_d = 1;
  guint64 frames = 0;
  guint32 seqnum = 0;
};

}  // namespace

struct _GstMarkerParse : mimic::gst::Instance<GstElement, State, Settings> {
  GstPad* sinkpad;
  GstPad* srcpad;
};
MIMIC_ELEMENT(GstMarkerParse, gst_marker_parse, MARKER_PARSE, GstElement, GST_TYPE_ELEMENT,
              markerparse, "markerparse")

namespace {

// The file name upstream reads (filesrc answers the URI query), else the element's name.
std::string source_name(GstMarkerParse* self) {
  std::string name = std::string(GST_OBJECT_NAME(self)) + " input";
  GstQuery* q = gst_query_new_uri();
  if (gst_pad_peer_query(self->sinkpad, q)) {
    gchar* uri = nullptr;
    gst_query_parse_uri(q, &uri);
    if (uri) {
      if (gchar* file = g_filename_from_uri(uri, nullptr, nullptr)) {
        name = file;
        g_free(file);
      } else {
        name = uri;
      }
      g_free(uri);
    }
  }
  gst_query_unref(q);
  return name;
}

// The parse error as an element error. Before anything went out, downstream prerolls first, so
// that the error reaches a running application (elements/element.hpp, preroll_downstream).
void post_parse_error(GstMarkerParse* self, const mimic::Error& e) {
  State* st = self->state;
  st->failed = true;
  if (st->frames == 0) mimic::gst::preroll_downstream(self->srcpad);
  GST_ELEMENT_ERROR(
      self, STREAM, DECODE, ("%s", e.what()),
      ("markerparse: %s after %" G_GUINT64_FORMAT " frames", st->source.c_str(), st->frames));
}

GstFlowReturn push_frame(GstMarkerParse* self, const mimic::Frame& frame) {
  State* st = self->state;
  const mimic::MarkerFileHeader& header = st->parser->header();
  if (!st->caps_sent) {
    if (header.fps > 0) gst_util_double_to_fraction(header.fps, &st->fps_n, &st->fps_d);
    GstCaps* caps = mimic::gst::markers_caps(header.layout, st->fps_n, st->fps_d);
    const gboolean ok = gst_pad_set_caps(self->srcpad, caps);
    GST_INFO_OBJECT(self, "%s: %" GST_PTR_FORMAT, st->source.c_str(), caps);
    gst_caps_unref(caps);
    if (!ok) return GST_FLOW_NOT_NEGOTIATED;
    st->caps_sent = true;
  }
  if (!st->segment_sent) {
    GstSegment seg;
    gst_segment_init(&seg, GST_FORMAT_TIME);
    GstEvent* ev = gst_event_new_segment(&seg);
    if (st->seqnum) gst_event_set_seqnum(ev, st->seqnum);
    gst_pad_push_event(self->srcpad, ev);
    st->segment_sent = true;
  }
  GstBuffer* buf = mimic::gst::frame_to_buffer(header.layout, frame);
  GST_BUFFER_PTS(buf) = GstClockTime(std::llround(frame.time * double(GST_SECOND)));
  GST_BUFFER_DTS(buf) = GST_CLOCK_TIME_NONE;
  GST_BUFFER_DURATION(buf) = st->fps_n > 0 ? gst_util_uint64_scale_round(
                                                 GST_SECOND, guint64(st->fps_d), guint64(st->fps_n))
                                           : GST_CLOCK_TIME_NONE;
  GST_BUFFER_OFFSET(buf) = st->frames;
  GST_BUFFER_OFFSET_END(buf) = st->frames + 1;
  if (st->frames == 0) GST_BUFFER_FLAG_SET(buf, GST_BUFFER_FLAG_DISCONT);
  ++st->frames;
  return gst_pad_push(self->srcpad, buf);
}

GstFlowReturn feed_line(GstMarkerParse* self, std::string_view line) {
  State* st = self->state;
  std::optional<mimic::Frame> frame;
  try {
    frame = st->parser->line(line);
  } catch (const mimic::Error& e) {
    post_parse_error(self, e);
    return GST_FLOW_ERROR;
  }
  return frame ? push_frame(self, *frame) : GST_FLOW_OK;
}

GstFlowReturn chain(GstPad*, GstObject* parent, GstBuffer* in) {
  auto* self = GST_MARKER_PARSE(parent);
  State* st = Life::state_for(self, in);
  if (!st) return GST_FLOW_FLUSHING;
  if (st->failed) {
    gst_buffer_unref(in);
    return GST_FLOW_ERROR;
  }
  if (!st->parser) {
    st->source = source_name(self);
    st->parser = std::make_unique<mimic::MarkerCsvParser>(st->source);
  }
  GstMapInfo map;
  if (!gst_buffer_map(in, &map, GST_MAP_READ)) {
    gst_buffer_unref(in);
    GST_ELEMENT_ERROR(self, RESOURCE, READ, ("markerparse: cannot read the input buffer"),
                      (nullptr));
    return GST_FLOW_ERROR;
  }
  std::string_view data(reinterpret_cast<const char*>(map.data), map.size);
  GstFlowReturn ret = GST_FLOW_OK;
  while (ret == GST_FLOW_OK && !data.empty()) {
    const std::size_t nl = data.find('\n');
    if (nl == std::string_view::npos) {
      st->pending.append(data);
      data = {};
      // A line already longer than the parser accepts: let it report it now (binary input),
      // instead of buffering without bound.
      if (st->pending.size() > mimic::kMarkerCsvMaxLine + 1) {
        ret = feed_line(self, st->pending);
        if (ret == GST_FLOW_OK) {
          post_parse_error(
              self, mimic::ParseError(st->source, st->parser->line_number(), 0, "line too long"));
          ret = GST_FLOW_ERROR;
        }
      }
      break;
    }
    if (st->pending.empty()) {
      ret = feed_line(self, data.substr(0, nl));
    } else {
      st->pending.append(data.substr(0, nl));
      ret = feed_line(self, st->pending);
      st->pending.clear();
    }
    data.remove_prefix(nl + 1);
  }
  gst_buffer_unmap(in, &map);
  gst_buffer_unref(in);
  return ret;
}

gboolean sink_event(GstMarkerParse* self, State& st, GstPad* pad, GstEvent* event) {
  switch (GST_EVENT_TYPE(event)) {
    case GST_EVENT_CAPS:
      // Our own caps come from the file's header.
      gst_event_unref(event);
      return TRUE;
    case GST_EVENT_SEGMENT:
      // Upstream's segment is in bytes; ours (time) goes out before the first frame.
      st.seqnum = gst_event_get_seqnum(event);
      gst_event_unref(event);
      return TRUE;
    case GST_EVENT_FLUSH_STOP:
      st.pending.clear();
      break;
    case GST_EVENT_EOS: {
      if (st.failed) break;
      if (!st.parser) {
        st.source = source_name(self);
        st.parser = std::make_unique<mimic::MarkerCsvParser>(st.source);
      }
      if (!st.pending.empty()) {
        // An unterminated last line: report the truncation rather than whatever is cut off in
        // it (as read_marker_file does).
        std::size_t len = st.pending.size();
        if (st.pending.back() == '\r') --len;
        post_parse_error(self, mimic::ParseError(st.source, st.parser->line_number() + 1, len + 1,
                                                 "the last line ends without a newline "
                                                 "(truncated file?)"));
        gst_event_unref(event);
        return FALSE;
      }
      try {
        st.parser->finish(true);
      } catch (const mimic::Error& e) {
        post_parse_error(self, e);
        gst_event_unref(event);
        return FALSE;
      }
      GST_INFO_OBJECT(self, "%s: %" G_GUINT64_FORMAT " frames", st.source.c_str(), st.frames);
      break;
    }
    default:
      break;
  }
  return gst_pad_event_default(pad, GST_OBJECT(self), event);
}

gboolean src_query(GstPad* pad, GstObject* parent, GstQuery* query) {
  if (GST_QUERY_TYPE(query) == GST_QUERY_SEEKING) {
    GstFormat fmt;
    gst_query_parse_seeking(query, &fmt, nullptr, nullptr, nullptr);
    gst_query_set_seeking(query, fmt, FALSE, 0, -1);
    return TRUE;
  }
  return gst_pad_query_default(pad, parent, query);
}

gboolean src_event(GstPad* pad, GstObject* parent, GstEvent* event) {
  if (GST_EVENT_TYPE(event) == GST_EVENT_SEEK) {
    GST_DEBUG_OBJECT(parent, "seeking is not supported");
    gst_event_unref(event);
    return FALSE;
  }
  return gst_pad_event_default(pad, parent, event);
}

}  // namespace

static void gst_marker_parse_class_init(GstMarkerParseClass* klass) {
  Life::class_init(klass, {&markerparse_debug, "mimic marker CSV parser", "Marker CSV parser",
                           "Codec/Parser/Metadata",
                           "Reads mimic's marker CSV (recorded by markerenc or imported by 'mimic "
                           "import') as a marker stream: layout and framerate from the header, one "
                           "buffer per row, PTS from the time column, the label as metadata",
                           MIMIC_CSV_INPUT_CAPS, MIMIC_MARKERS_CAPS});
  static const mimic::gst::Properties<Settings> none;
  Life::install(klass, none);
  GST_ELEMENT_CLASS(klass)->change_state = mimic::gst::guard<Life::change_state<>, "change_state">;
}

static void gst_marker_parse_init(GstMarkerParse* self) {
  using mimic::gst::pad_guard;
  Life::init(
      self,
      {.chain = pad_guard<chain, "chain">,
       .event = mimic::gst::sink_event_guard<sink_event, "sink event">},
      {.event = pad_guard<src_event, "src event">, .query = pad_guard<src_query, "src query">});
}
