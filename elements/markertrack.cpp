// markertrack: finds the coloured markers of a marker profile in every video frame.
//
// An in-place GstVideoFilter. It reads the frame's planes as they are (RGB family, I420, YV12,
// NV12, NV21: no conversion), runs core/marker_detect on them and attaches the result as
// MimicMarkersMeta (elements/streams.hpp). Passthrough unless draw=true. With post-messages=true
// it posts an element message "markertrack" per frame (timestamp, stream-time, running-time,
// duration, and per marker name, x, y, confidence, visible). See docs/elements.md, "markertrack".
//
// Threads: the detector is the streaming thread's (State). A new profile set while playing is
// loaded by the thread that sets it and handed over under the object lock (`pending`); the
// streaming thread swaps it in before its next frame. Detector options are read from the
// Settings at every frame.
#include <gst/gst.h>
#include <gst/video/gstvideofilter.h>
#include <gst/video/video.h>

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "base/error.hpp"
#include "core/marker_detect.hpp"
#include "core/marker_profile.hpp"
#include "elements/element.hpp"
#include "elements/elements.hpp"
#include "elements/streams.hpp"

GST_DEBUG_CATEGORY_STATIC(markertrack_debug);
#define GST_CAT_DEFAULT markertrack_debug

namespace {

using mimic::gst::Mutable;

// Properties (the object lock).
struct Settings {
  std::string profile;
  int max_per_colour = 4;
  bool draw = false;
  bool post_messages = false;
  bool attach_meta = true;
  double search_radius = 32.0;
  double min_confidence = 0.25;
};

// A detector for a profile: made from the Settings, used by the streaming thread.
struct Tracker {
  std::unique_ptr<mimic::MarkerDetector> detector;
  mimic::Layout layout;               // the profile's markers and bones
  std::vector<std::string> warnings;  // what the profile's reader found doubtful
};

// The streaming thread's, between start() and stop().
struct State {
  Tracker tracker;
  mimic::DetectorOptions options;  // last applied
  bool warned_format = false;
  // The previous frame's timestamp: a gap of several frame durations is dropped frames, and the
  // markers moved that many frames' worth (MarkerDetector::detect's `frames`).
  GstClockTime last_pts = GST_CLOCK_TIME_NONE;
};

}  // namespace

struct _GstMarkerTrack : mimic::gst::Instance<GstVideoFilter, State, Settings> {
  Tracker* pending;  // the object lock: a profile loaded while playing, not yet taken
  bool started;      // the object lock
};
MIMIC_ELEMENT(GstMarkerTrack, gst_marker_track, MARKER_TRACK, GstVideoFilter, GST_TYPE_VIDEO_FILTER,
              markertrack, "markertrack")

namespace {

mimic::DetectorOptions options_of(const Settings& s) {
  mimic::DetectorOptions o;
  o.search_radius = s.search_radius;
  o.min_confidence = s.min_confidence;
  o.max_markers_per_colour = s.max_per_colour;
  return o;
}

// Loads the profile and builds its detector; throws (a PropertyError naming the file).
Tracker make_tracker(const Settings& s) {
  mimic::MarkerProfile p = s.profile.empty() ? mimic::default_marker_profile()
                                             : mimic::gst::reading("profile", s.profile, [&] {
                                                 return mimic::MarkerProfile::load(s.profile);
                                               });
  Tracker t;
  t.layout = p.layout();
  t.warnings = p.warnings;
  t.detector = std::make_unique<mimic::MarkerDetector>(std::move(p), options_of(s));
  return t;
}

bool same(const mimic::DetectorOptions& a, const mimic::DetectorOptions& b) {
  return a.search_radius == b.search_radius && a.min_confidence == b.min_confidence &&
         a.max_markers_per_colour == b.max_markers_per_colour &&
         a.min_seen_fraction == b.min_seen_fraction;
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
  GstStructure* s = mimic::gst::timed_structure("markertrack", GST_BASE_TRANSFORM(self)->segment,
                                                GST_BUFFER_PTS(buf), GST_BUFFER_DURATION(buf));
  gst_structure_set(s, "width", G_TYPE_INT, width, "height", G_TYPE_INT, height, nullptr);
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
  mimic::gst::post_element_message(GST_ELEMENT(self), s);
}

// ---- properties ----

// A profile set while started is loaded here, in the setting thread; a bad one is refused with a
// warning and the previous one kept.
bool accept_setting(GObject* object, const Settings& next, const char* name) {
  GstMarkerTrack* self = GST_MARKER_TRACK(object);
  if (g_strcmp0(name, "profile") != 0 || !mimic::gst::copy(self, self->started)) return true;
  try {
    auto t = std::make_unique<Tracker>(make_tracker(next));
    mimic::gst::ObjectLock lock(self);
    delete self->pending;
    self->pending = t.release();
  } catch (...) {
    const std::string why = mimic::gst::describe_current_exception();
    GST_ELEMENT_WARNING(self, RESOURCE, READ, ("Cannot load marker profile: %s", why.c_str()),
                        ("keeping the previous profile"));
    return false;
  }
  return true;
}

void changed(GObject* object, const Settings& now, const char* name) {
  if (g_strcmp0(name, "draw") == 0)
    gst_base_transform_set_passthrough(GST_BASE_TRANSFORM(object), now.draw ? FALSE : TRUE);
}

const mimic::gst::Properties<Settings>& properties() {
  static const auto p =
      mimic::gst::Properties<Settings>()
          .path("profile", "Marker profile",
                "YAML marker profile (docs/formats.md, \"Marker profiles\"); unset = the humanoid "
                "figure's markers. Can be changed while playing: the new file is loaded at once, "
                "a bad one is refused with a warning and the previous profile kept",
                &Settings::profile, mimic::gst::PathKind::input, Mutable::playing)
          .number("max-markers-per-colour", "Max markers per colour",
                  "Most markers that may share one colour in the profile (told apart by temporal "
                  "continuity); a profile with more is refused",
                  &Settings::max_per_colour, 1, 16, Mutable::ready)
          .live()
          .boolean("draw", "Draw",
                   "Draw a cross and a ring (green: confident, red: doubtful) at every marker "
                   "found; the element is passthrough when false",
                   &Settings::draw, Mutable::playing)
          .boolean("post-messages", "Post messages",
                   "Post an element message \"markertrack\" per frame with timestamp, "
                   "stream-time, running-time, duration and the markers",
                   &Settings::post_messages, Mutable::playing)
          .boolean("attach-meta", "Attach metadata",
                   "Attach the markers found to each buffer as MimicMarkersMeta",
                   &Settings::attach_meta, Mutable::playing)
          .alias("meta", "attach-meta")
          .number("search-radius", "Search radius",
                  "How far (pixels) a tracked marker is looked for around its predicted position; "
                  "lost markers are searched for in the whole frame",
                  &Settings::search_radius, 1.0, 2000.0, Mutable::playing)
          .number("min-confidence", "Minimum confidence",
                  "Blobs whose confidence (size x shape x colour fit) is below this are not taken "
                  "as markers",
                  &Settings::min_confidence, 0.0, 1.0, Mutable::playing);
  return p;
}

// ---- GstBaseTransform / GstVideoFilter vfuncs ----

gboolean start(GstBaseTransform* bt) {
  GstMarkerTrack* self = GST_MARKER_TRACK(bt);
  const Settings s = mimic::gst::copy(self, *self->settings);
  auto st = std::make_unique<State>();
  try {
    st->tracker = make_tracker(s);
  } catch (...) {
    const std::string why = mimic::gst::describe_current_exception();
    GST_ELEMENT_ERROR(self, RESOURCE, OPEN_READ, ("Cannot load marker profile: %s", why.c_str()),
                      ("profile=%s", s.profile.empty() ? "(built-in)" : s.profile.c_str()));
    return FALSE;
  }
  for (const std::string& w : st->tracker.warnings)
    GST_ELEMENT_WARNING(self, RESOURCE, SETTINGS, ("Marker profile: %s", w.c_str()),
                        ("profile=%s", s.profile.c_str()));
  st->options = options_of(s);
  GST_INFO_OBJECT(self, "started with %zu markers", st->tracker.layout.size());
  Life::adopt(self, std::move(st));
  mimic::gst::ObjectLock lock(self);
  self->started = true;
  return TRUE;
}

gboolean stop(GstBaseTransform* bt) {
  GstMarkerTrack* self = GST_MARKER_TRACK(bt);
  {
    mimic::gst::ObjectLock lock(self);
    self->started = false;
    delete self->pending;
    self->pending = nullptr;
  }
  Life::drop(self);
  return TRUE;
}

gboolean sink_event(GstBaseTransform* bt, GstEvent* event) {
  GstMarkerTrack* self = GST_MARKER_TRACK(bt);
  if ((GST_EVENT_TYPE(event) == GST_EVENT_FLUSH_STOP ||
       GST_EVENT_TYPE(event) == GST_EVENT_STREAM_START) &&
      self->state) {
    self->state->tracker.detector->reset();
    self->state->last_pts = GST_CLOCK_TIME_NONE;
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
  State* st = self->state;
  if (!st) {
    GST_ELEMENT_ERROR(self, CORE, FAILED, ("markertrack is not started"), (nullptr));
    return GST_FLOW_ERROR;
  }
  Settings s;
  {
    mimic::gst::ObjectLock lock(self);
    s = *self->settings;
    if (self->pending) {  // a profile set while playing
      st->tracker = std::move(*self->pending);
      delete self->pending;
      self->pending = nullptr;
      st->options = st->tracker.detector->options();
    }
  }
  const mimic::DetectorOptions options = options_of(s);
  if (!same(options, st->options)) {
    st->options = options;
    try {
      st->tracker.detector->set_options(options);
    } catch (const mimic::Error& e) {
      GST_ELEMENT_WARNING(self, LIBRARY, SETTINGS, ("%s", e.what()), (nullptr));
    }
  }
  const auto fmt = pixel_format(GST_VIDEO_FRAME_FORMAT(frame));
  if (!fmt) {
    GST_ELEMENT_ERROR(
        self, STREAM, FORMAT,
        ("Unsupported video format %s", gst_video_format_to_string(GST_VIDEO_FRAME_FORMAT(frame))),
        (nullptr));
    return GST_FLOW_NOT_NEGOTIATED;
  }
  const mimic::ImageView view = view_of(frame, *fmt);
  // The frame's duration from the caps' framerate, else from the buffer.
  const GstVideoInfo& info = vf->in_info;
  const GstClockTime pts = GST_BUFFER_PTS(frame->buffer);
  GstClockTime frame_ns = GST_BUFFER_DURATION(frame->buffer);
  if (info.fps_n > 0 && info.fps_d > 0)
    frame_ns = gst_util_uint64_scale_int(GST_SECOND, info.fps_d, info.fps_n);
  auto ns = [](GstClockTime t) { return GST_CLOCK_TIME_IS_VALID(t) ? std::int64_t(t) : -1; };
  const double frames = mimic::frames_between(ns(st->last_pts), ns(pts), ns(frame_ns));
  if (GST_CLOCK_TIME_IS_VALID(pts)) st->last_pts = pts;
  std::vector<mimic::MarkerResult> res;
  try {
    res = st->tracker.detector->detect(view, frames);
  } catch (const mimic::Error& e) {
    GST_ELEMENT_ERROR(self, STREAM, FAILED, ("Marker detection failed: %s", e.what()), (nullptr));
    return GST_FLOW_ERROR;
  }
  const mimic::Layout& layout = st->tracker.layout;
  GstBuffer* buf = frame->buffer;
  if (s.draw) mimic::draw_markers(view, res);
  if (s.attach_meta) {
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

void finalize_also(GstMarkerTrack* self) { delete self->pending; }

}  // namespace

static void gst_marker_track_class_init(GstMarkerTrackClass* klass) {
  using mimic::gst::guard;
  GstBaseTransformClass* bc = GST_BASE_TRANSFORM_CLASS(klass);
  Life::class_init(
      klass,
      {&markertrack_debug, "mimic colour-marker tracker", "Colour marker tracker",
       "Filter/Analyzer/Video",
       "Finds the coloured markers of a marker profile in every frame: sub-pixel positions and "
       "confidences as buffer metadata, optional bus messages and overlay",
       MIMIC_TRACK_VIDEO_CAPS, MIMIC_TRACK_VIDEO_CAPS},
      finalize_also);
  Life::install(klass, properties(), accept_setting, changed);

  bc->start = guard<start, "start">;
  bc->stop = guard<stop, "stop">;
  bc->sink_event = guard<sink_event, "sink event">;
  bc->prepare_output_buffer = guard<prepare_output_buffer, "prepare_output_buffer">;
  bc->transform_ip_on_passthrough = TRUE;
  GST_VIDEO_FILTER_CLASS(klass)->transform_frame_ip =
      guard<transform_frame_ip, "transform_frame_ip">;
}

static void gst_marker_track_init(GstMarkerTrack* self) {
  Life::init(self);
  self->pending = nullptr;
  self->started = false;
  gst_base_transform_set_in_place(GST_BASE_TRANSFORM(self), TRUE);
  gst_base_transform_set_passthrough(GST_BASE_TRANSFORM(self), TRUE);
}
