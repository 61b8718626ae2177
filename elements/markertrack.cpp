// markertrack: finds the coloured markers of a marker profile in every video frame.
//
// An in-place GstVideoFilter. It reads the frame's planes as they are (RGB family, I420, YV12,
// NV12, NV21: no conversion), runs core/marker_detect on them and attaches the result as
// MimicMarkersMeta (elements/streams.hpp). Passthrough unless draw=true. With post-messages=true
// it posts an element message "markertrack" per frame (timestamp, stream-time, running-time,
// duration, and per marker name, x, y, confidence, visible). See docs/elements.md, "markertrack".
#include <gst/gst.h>
#include <gst/video/gstvideofilter.h>
#include <gst/video/video.h>

#include <cmath>
#include <memory>
#include <mutex>
#include <optional>
#include <string>

#include "core/error.hpp"
#include "core/marker_detect.hpp"
#include "core/marker_profile.hpp"
#include "elements/elements.hpp"
#include "elements/streams.hpp"

GST_DEBUG_CATEGORY_STATIC(markertrack_debug);
#define GST_CAT_DEFAULT markertrack_debug

namespace {

constexpr int kDefaultMaxPerColour = 4;
constexpr double kDefaultSearchRadius = 32.0;
constexpr double kDefaultMinConfidence = 0.25;
constexpr gboolean kDefaultDraw = FALSE;
constexpr gboolean kDefaultPostMessages = FALSE;
constexpr gboolean kDefaultMeta = TRUE;

enum {
  PROP_0,
  PROP_PROFILE,
  PROP_MAX_PER_COLOUR,
  PROP_DRAW,
  PROP_POST_MESSAGES,
  PROP_META,
  PROP_SEARCH_RADIUS,
  PROP_MIN_CONFIDENCE,
};

#define MARKERTRACK_FORMATS \
  "{ RGB, BGR, RGBx, BGRx, xRGB, xBGR, RGBA, BGRA, ARGB, ABGR, I420, YV12, NV12, NV21 }"

struct Settings {
  std::string profile_path;
  int max_per_colour = kDefaultMaxPerColour;
  bool draw = kDefaultDraw;
  bool post_messages = kDefaultPostMessages;
  bool meta = kDefaultMeta;
  double search_radius = kDefaultSearchRadius;
  double min_confidence = kDefaultMinConfidence;
};

struct State {
  std::unique_ptr<mimic::MarkerDetector> detector;
  mimic::Layout layout;
  bool warned_format = false;
};

}  // namespace

struct GstMarkerTrack {
  GstVideoFilter parent;
  std::mutex* lock;  // guards settings and state (profile reloads while playing)
  Settings* settings;
  State* state;  // exists between start() and stop()
};

struct GstMarkerTrackClass {
  GstVideoFilterClass parent_class;
};

G_DEFINE_TYPE(GstMarkerTrack, gst_marker_track, GST_TYPE_VIDEO_FILTER)
#define GST_MARKER_TRACK(obj) (reinterpret_cast<GstMarkerTrack*>(obj))

GST_ELEMENT_REGISTER_DEFINE(markertrack, "markertrack", GST_RANK_NONE, gst_marker_track_get_type())

namespace {

mimic::DetectorOptions options_of(const Settings& s) {
  mimic::DetectorOptions o;
  o.search_radius = s.search_radius;
  o.min_confidence = s.min_confidence;
  o.max_markers_per_colour = s.max_per_colour;
  return o;
}

mimic::MarkerProfile load_profile(const std::string& path) {
  if (path.empty()) return mimic::default_marker_profile();
  return mimic::MarkerProfile::load(path);
}

// Builds a detector for the settings; throws mimic::Error.
std::unique_ptr<State> make_state(const Settings& s) {
  auto st = std::make_unique<State>();
  mimic::MarkerProfile p = load_profile(s.profile_path);
  st->layout = mimic::Layout(p.names(), 2);
  st->detector = std::make_unique<mimic::MarkerDetector>(std::move(p), options_of(s));
  return st;
}

void update_passthrough(GstMarkerTrack* self, bool draw) {
  gst_base_transform_set_passthrough(GST_BASE_TRANSFORM(self), draw ? FALSE : TRUE);
}

std::optional<mimic::PixelFormat> pixel_format(GstVideoFormat f) {
  using mimic::PixelFormat;
  switch (f) {
    case GST_VIDEO_FORMAT_RGB:
      return PixelFormat::RGB;
    case GST_VIDEO_FORMAT_BGR:
      return PixelFormat::BGR;
    case GST_VIDEO_FORMAT_RGBx:
      return PixelFormat::RGBx;
    case GST_VIDEO_FORMAT_BGRx:
      return PixelFormat::BGRx;
    case GST_VIDEO_FORMAT_xRGB:
      return PixelFormat::xRGB;
    case GST_VIDEO_FORMAT_xBGR:
      return PixelFormat::xBGR;
    case GST_VIDEO_FORMAT_RGBA:
      return PixelFormat::RGBA;
    case GST_VIDEO_FORMAT_BGRA:
      return PixelFormat::BGRA;
    case GST_VIDEO_FORMAT_ARGB:
      return PixelFormat::ARGB;
    case GST_VIDEO_FORMAT_ABGR:
      return PixelFormat::ABGR;
    case GST_VIDEO_FORMAT_I420:
      return PixelFormat::I420;
    case GST_VIDEO_FORMAT_YV12:
      return PixelFormat::YV12;
    case GST_VIDEO_FORMAT_NV12:
      return PixelFormat::NV12;
    case GST_VIDEO_FORMAT_NV21:
      return PixelFormat::NV21;
    default:
      return std::nullopt;
  }
}

mimic::ImageView view_of(GstVideoFrame* frame, mimic::PixelFormat fmt) {
  mimic::ImageView v;
  v.format = fmt;
  v.width = GST_VIDEO_FRAME_WIDTH(frame);
  v.height = GST_VIDEO_FRAME_HEIGHT(frame);
  const guint n = GST_VIDEO_FRAME_N_PLANES(frame);
  for (guint i = 0; i < n && i < 3; ++i) {
    v.data[i] = static_cast<std::uint8_t*>(GST_VIDEO_FRAME_PLANE_DATA(frame, i));
    v.stride[i] = GST_VIDEO_FRAME_PLANE_STRIDE(frame, i);
  }
  const GstVideoInfo* info = &frame->info;
  v.matrix = info->colorimetry.matrix == GST_VIDEO_COLOR_MATRIX_BT709 ? mimic::YuvMatrix::BT709
                                                                      : mimic::YuvMatrix::BT601;
  v.full_range = info->colorimetry.range == GST_VIDEO_COLOR_RANGE_0_255;
  const GstVideoChromaSite site = info->chroma_site;
  if (site == GST_VIDEO_CHROMA_SITE_UNKNOWN) {
    v.chroma_h_cosited = true;  // GStreamer's default for 4:2:0 ("mpeg2")
    v.chroma_v_cosited = false;
  } else {
    v.chroma_h_cosited = (site & GST_VIDEO_CHROMA_SITE_H_COSITED) != 0;
    v.chroma_v_cosited = (site & GST_VIDEO_CHROMA_SITE_V_COSITED) != 0;
  }
  return v;
}

void post_message(GstMarkerTrack* self, GstBuffer* buf, const mimic::Layout& layout,
                  const std::vector<mimic::MarkerResult>& res, int width, int height) {
  GstBaseTransform* bt = GST_BASE_TRANSFORM(self);
  const GstClockTime ts = GST_BUFFER_PTS(buf);
  GstClockTime stream_time = GST_CLOCK_TIME_NONE, running_time = GST_CLOCK_TIME_NONE;
  if (GST_CLOCK_TIME_IS_VALID(ts)) {
    stream_time = gst_segment_to_stream_time(&bt->segment, GST_FORMAT_TIME, ts);
    running_time = gst_segment_to_running_time(&bt->segment, GST_FORMAT_TIME, ts);
  }
  GstStructure* s = gst_structure_new(
      "markertrack", "timestamp", G_TYPE_UINT64, guint64(ts), "stream-time", G_TYPE_UINT64,
      guint64(stream_time), "running-time", G_TYPE_UINT64, guint64(running_time), "duration",
      G_TYPE_UINT64, guint64(GST_BUFFER_DURATION(buf)), "width", G_TYPE_INT, width, "height",
      G_TYPE_INT, height, nullptr);
  GValue arr = G_VALUE_INIT;
  gst_value_array_init(&arr, guint(res.size()));
  for (std::size_t k = 0; k < res.size(); ++k) {
    const auto& m = res[k];
    GstStructure* ms = gst_structure_new("marker", "name", G_TYPE_STRING, layout.names()[k].c_str(),
                                         "x", G_TYPE_DOUBLE, m.visible ? m.x : mimic::kNaN, "y",
                                         G_TYPE_DOUBLE, m.visible ? m.y : mimic::kNaN, "confidence",
                                         G_TYPE_DOUBLE, m.visible ? m.confidence : 0.0, "visible",
                                         G_TYPE_BOOLEAN, m.visible ? TRUE : FALSE, nullptr);
    GValue v = G_VALUE_INIT;
    g_value_init(&v, GST_TYPE_STRUCTURE);
    gst_value_set_structure(&v, ms);
    gst_structure_free(ms);
    gst_value_array_append_and_take_value(&arr, &v);
  }
  gst_structure_take_value(s, "markers", &arr);
  gst_element_post_message(GST_ELEMENT(self), gst_message_new_element(GST_OBJECT(self), s));
}

// ---- GObject / GstBaseTransform vfuncs ----

void set_property(GObject* object, guint id, const GValue* value, GParamSpec* pspec) {
  GstMarkerTrack* self = GST_MARKER_TRACK(object);
  std::unique_lock lk(*self->lock);
  Settings& s = *self->settings;
  switch (id) {
    case PROP_PROFILE: {
      const gchar* p = g_value_get_string(value);
      const std::string path = p ? p : "";
      GST_INFO_OBJECT(self, "profile: '%s' -> '%s'", s.profile_path.c_str(), path.c_str());
      if (self->state) {
        // Started: load the new profile now, outside the lock (the streaming thread goes on with
        // the old one meanwhile), then swap it in under the lock; a bad file keeps the old one.
        Settings next = s;
        next.profile_path = path;
        lk.unlock();
        std::unique_ptr<State> st;
        try {
          st = make_state(next);
        } catch (const mimic::Error& e) {
          GST_ELEMENT_WARNING(self, RESOURCE, READ, ("Cannot load marker profile: %s", e.what()),
                              ("keeping the previous profile"));
          return;
        }
        lk.lock();
        if (self->state) *self->state = std::move(*st);
        s.profile_path = path;
      } else {
        s.profile_path = path;
      }
      break;
    }
    case PROP_MAX_PER_COLOUR:
      s.max_per_colour = g_value_get_int(value);
      GST_INFO_OBJECT(self, "max-markers-per-colour: %d", s.max_per_colour);
      break;
    case PROP_DRAW:
      s.draw = g_value_get_boolean(value);
      GST_INFO_OBJECT(self, "draw: %d", s.draw);
      lk.unlock();
      update_passthrough(self, s.draw);
      return;
    case PROP_POST_MESSAGES:
      s.post_messages = g_value_get_boolean(value);
      GST_INFO_OBJECT(self, "post-messages: %d", s.post_messages);
      break;
    case PROP_META:
      s.meta = g_value_get_boolean(value);
      GST_INFO_OBJECT(self, "meta: %d", s.meta);
      break;
    case PROP_SEARCH_RADIUS:
      s.search_radius = g_value_get_double(value);
      GST_INFO_OBJECT(self, "search-radius: %g", s.search_radius);
      break;
    case PROP_MIN_CONFIDENCE:
      s.min_confidence = g_value_get_double(value);
      GST_INFO_OBJECT(self, "min-confidence: %g", s.min_confidence);
      break;
    default:
      G_OBJECT_WARN_INVALID_PROPERTY_ID(object, id, pspec);
      return;
  }
  if (self->state && self->state->detector && id != PROP_PROFILE) {
    try {
      self->state->detector->set_options(options_of(s));
    } catch (const mimic::Error& e) {
      lk.unlock();
      GST_ELEMENT_WARNING(self, LIBRARY, SETTINGS, ("%s", e.what()), (nullptr));
    }
  }
}

void get_property(GObject* object, guint id, GValue* value, GParamSpec* pspec) {
  GstMarkerTrack* self = GST_MARKER_TRACK(object);
  std::lock_guard lk(*self->lock);
  const Settings& s = *self->settings;
  switch (id) {
    case PROP_PROFILE:
      g_value_set_string(value, s.profile_path.empty() ? nullptr : s.profile_path.c_str());
      break;
    case PROP_MAX_PER_COLOUR:
      g_value_set_int(value, s.max_per_colour);
      break;
    case PROP_DRAW:
      g_value_set_boolean(value, s.draw);
      break;
    case PROP_POST_MESSAGES:
      g_value_set_boolean(value, s.post_messages);
      break;
    case PROP_META:
      g_value_set_boolean(value, s.meta);
      break;
    case PROP_SEARCH_RADIUS:
      g_value_set_double(value, s.search_radius);
      break;
    case PROP_MIN_CONFIDENCE:
      g_value_set_double(value, s.min_confidence);
      break;
    default:
      G_OBJECT_WARN_INVALID_PROPERTY_ID(object, id, pspec);
      break;
  }
}

void finalize(GObject* object) {
  GstMarkerTrack* self = GST_MARKER_TRACK(object);
  delete self->state;
  delete self->settings;
  delete self->lock;
  G_OBJECT_CLASS(gst_marker_track_parent_class)->finalize(object);
}

gboolean start(GstBaseTransform* bt) {
  GstMarkerTrack* self = GST_MARKER_TRACK(bt);
  std::unique_lock lk(*self->lock);
  try {
    auto st = make_state(*self->settings);
    delete self->state;
    self->state = st.release();
  } catch (const mimic::Error& e) {
    const std::string path = self->settings->profile_path;
    lk.unlock();
    GST_ELEMENT_ERROR(self, RESOURCE, OPEN_READ, ("Cannot load marker profile: %s", e.what()),
                      ("profile=%s", path.empty() ? "(built-in)" : path.c_str()));
    return FALSE;
  }
  GST_INFO_OBJECT(self, "started with %zu markers", self->state->layout.size());
  return TRUE;
}

gboolean stop(GstBaseTransform* bt) {
  GstMarkerTrack* self = GST_MARKER_TRACK(bt);
  std::lock_guard lk(*self->lock);
  delete self->state;
  self->state = nullptr;
  return TRUE;
}

gboolean sink_event(GstBaseTransform* bt, GstEvent* event) {
  GstMarkerTrack* self = GST_MARKER_TRACK(bt);
  if (GST_EVENT_TYPE(event) == GST_EVENT_FLUSH_STOP ||
      GST_EVENT_TYPE(event) == GST_EVENT_STREAM_START) {
    std::lock_guard lk(*self->lock);
    if (self->state && self->state->detector) self->state->detector->reset();
  }
  return GST_BASE_TRANSFORM_CLASS(gst_marker_track_parent_class)->sink_event(bt, event);
}

// In passthrough the input buffer goes out as it is; its pixels are only read, but the metadata
// needs a writable buffer: take a shallow copy (memory shared, not copied) when it is not.
GstFlowReturn prepare_output_buffer(GstBaseTransform* bt, GstBuffer* inbuf, GstBuffer** outbuf) {
  if (gst_base_transform_is_passthrough(bt)) {
    *outbuf = gst_buffer_is_writable(inbuf) ? inbuf : gst_buffer_copy(inbuf);
    return *outbuf ? GST_FLOW_OK : GST_FLOW_ERROR;
  }
  return GST_BASE_TRANSFORM_CLASS(gst_marker_track_parent_class)
      ->prepare_output_buffer(bt, inbuf, outbuf);
}

GstFlowReturn transform_frame_ip(GstVideoFilter* vf, GstVideoFrame* frame) {
  GstMarkerTrack* self = GST_MARKER_TRACK(vf);
  std::unique_lock lk(*self->lock);
  State* st = self->state;
  if (!st || !st->detector) {
    lk.unlock();
    GST_ELEMENT_ERROR(self, CORE, FAILED, ("markertrack is not started"), (nullptr));
    return GST_FLOW_ERROR;
  }
  const auto fmt = pixel_format(GST_VIDEO_FRAME_FORMAT(frame));
  if (!fmt) {
    lk.unlock();
    GST_ELEMENT_ERROR(
        self, STREAM, FORMAT,
        ("Unsupported video format %s", gst_video_format_to_string(GST_VIDEO_FRAME_FORMAT(frame))),
        (nullptr));
    return GST_FLOW_NOT_NEGOTIATED;
  }
  const mimic::ImageView view = view_of(frame, *fmt);
  const Settings s = *self->settings;
  std::vector<mimic::MarkerResult> res;
  try {
    res = st->detector->detect(view);
  } catch (const mimic::Error& e) {
    lk.unlock();
    GST_ELEMENT_ERROR(self, STREAM, FAILED, ("Marker detection failed: %s", e.what()), (nullptr));
    return GST_FLOW_ERROR;
  }
  const mimic::Layout layout = st->layout;
  lk.unlock();

  GstBuffer* buf = frame->buffer;
  if (s.draw) mimic::draw_markers(view, res);
  if (s.meta) {
    mimic::Frame f(res.size());
    for (std::size_t k = 0; k < res.size(); ++k)
      if (res[k].visible)
        f.markers[k] = mimic::Marker::at(res[k].x, res[k].y, mimic::kNaN, res[k].confidence);
    if (gst_buffer_is_writable(buf)) {
      mimic::gst::add_markers_meta(buf, mimic::gst::kMarkersMeta, layout, f, view.width,
                                   view.height);
    } else if (!st->warned_format) {
      st->warned_format = true;
      GST_ELEMENT_WARNING(self, STREAM, FAILED, ("Cannot attach marker metadata"),
                          ("buffer is not writable"));
    }
  }
  if (s.post_messages) post_message(self, buf, layout, res, view.width, view.height);
  return GST_FLOW_OK;
}

}  // namespace

static void gst_marker_track_class_init(GstMarkerTrackClass* klass) {
  GObjectClass* oc = G_OBJECT_CLASS(klass);
  GstElementClass* ec = GST_ELEMENT_CLASS(klass);
  GstBaseTransformClass* bc = GST_BASE_TRANSFORM_CLASS(klass);
  GstVideoFilterClass* vc = GST_VIDEO_FILTER_CLASS(klass);

  GST_DEBUG_CATEGORY_INIT(markertrack_debug, "markertrack", 0, "mimic colour-marker tracker");
  mimic::gst::register_metas();

  oc->set_property = set_property;
  oc->get_property = get_property;
  oc->finalize = finalize;

  const auto rw = GParamFlags(G_PARAM_READWRITE | G_PARAM_STATIC_STRINGS);
  g_object_class_install_property(
      oc, PROP_PROFILE,
      g_param_spec_string(
          "profile", "Marker profile",
          "YAML marker profile (docs/formats.md, \"Marker profiles\"); unset = the humanoid "
          "figure's markers. Can be changed while playing: the new file is loaded at once, a bad "
          "one is refused with a warning and the previous profile kept",
          nullptr, GParamFlags(rw | GST_PARAM_MUTABLE_PLAYING)));
  g_object_class_install_property(
      oc, PROP_MAX_PER_COLOUR,
      g_param_spec_int("max-markers-per-colour", "Max markers per colour",
                       "Most markers that may share one colour in the profile (told apart by "
                       "temporal continuity); a profile with more is refused",
                       1, 16, kDefaultMaxPerColour, GParamFlags(rw | GST_PARAM_MUTABLE_READY)));
  g_object_class_install_property(
      oc, PROP_DRAW,
      g_param_spec_boolean("draw", "Draw",
                           "Draw a cross and a ring (green: confident, red: doubtful) at every "
                           "marker found; the element is passthrough when false",
                           kDefaultDraw, GParamFlags(rw | GST_PARAM_MUTABLE_PLAYING)));
  g_object_class_install_property(
      oc, PROP_POST_MESSAGES,
      g_param_spec_boolean("post-messages", "Post messages",
                           "Post an element message \"markertrack\" per frame with timestamp, "
                           "stream-time, running-time, duration and the markers",
                           kDefaultPostMessages, GParamFlags(rw | GST_PARAM_MUTABLE_PLAYING)));
  g_object_class_install_property(
      oc, PROP_META,
      g_param_spec_boolean("meta", "Metadata",
                           "Attach the markers found to each buffer as MimicMarkersMeta",
                           kDefaultMeta, GParamFlags(rw | GST_PARAM_MUTABLE_PLAYING)));
  g_object_class_install_property(
      oc, PROP_SEARCH_RADIUS,
      g_param_spec_double("search-radius", "Search radius",
                          "How far (pixels) a tracked marker is looked for around its predicted "
                          "position; lost markers are searched for in the whole frame",
                          1.0, 2000.0, kDefaultSearchRadius,
                          GParamFlags(rw | GST_PARAM_MUTABLE_PLAYING)));
  g_object_class_install_property(
      oc, PROP_MIN_CONFIDENCE,
      g_param_spec_double("min-confidence", "Minimum confidence",
                          "Blobs whose confidence (size x shape x colour fit) is below this are "
                          "not taken as markers",
                          0.0, 1.0, kDefaultMinConfidence,
                          GParamFlags(rw | GST_PARAM_MUTABLE_PLAYING)));

  gst_element_class_set_static_metadata(
      ec, "Colour marker tracker", "Filter/Analyzer/Video",
      "Finds the coloured markers of a marker profile in every frame: sub-pixel positions and "
      "confidences as buffer metadata, optional bus messages and overlay",
      "mimic <mimic@localhost>");
  GstCaps* caps = gst_caps_from_string(GST_VIDEO_CAPS_MAKE(MARKERTRACK_FORMATS));
  gst_element_class_add_pad_template(
      ec, gst_pad_template_new("sink", GST_PAD_SINK, GST_PAD_ALWAYS, caps));
  gst_element_class_add_pad_template(
      ec, gst_pad_template_new("src", GST_PAD_SRC, GST_PAD_ALWAYS, caps));
  gst_caps_unref(caps);

  bc->start = GST_DEBUG_FUNCPTR(start);
  bc->stop = GST_DEBUG_FUNCPTR(stop);
  bc->sink_event = GST_DEBUG_FUNCPTR(sink_event);
  bc->prepare_output_buffer = GST_DEBUG_FUNCPTR(prepare_output_buffer);
  bc->transform_ip_on_passthrough = TRUE;
  vc->transform_frame_ip = GST_DEBUG_FUNCPTR(transform_frame_ip);
}

static void gst_marker_track_init(GstMarkerTrack* self) {
  self->lock = new std::mutex;
  self->settings = new Settings;
  self->state = nullptr;
  gst_base_transform_set_in_place(GST_BASE_TRANSFORM(self), TRUE);
  gst_base_transform_set_passthrough(GST_BASE_TRANSFORM(self), TRUE);
}
