// humanoidsrc: the built-in performer. A humanoid figure with KHR-1-like proportions wearing the
// 11 coloured markers performs the behaviours M1..M6 (and combinations) one after another; every
// buffer carries the ground truth (MimicTruthMeta) and the behaviour label (MimicLabelMeta).
// See core/humanoid.hpp for the figure and docs/elements.md for the properties.
#include <gst/base/gstpushsrc.h>
#include <gst/gst.h>
#include <gst/video/video.h>

#include <memory>
#include <mutex>
#include <optional>
#include <string>

#include "core/error.hpp"
#include "core/humanoid.hpp"
#include "elements/elements.hpp"
#include "elements/stream_video.hpp"
#include "elements/streams.hpp"

GST_DEBUG_CATEGORY_STATIC(humanoidsrc_debug);
#define GST_CAT_DEFAULT humanoidsrc_debug

namespace {

namespace hm = mimic::humanoid;

constexpr const char* DEFAULT_BEHAVIOURS = "M1,M2,M3,M4,M5,M6";
constexpr guint DEFAULT_REPETITIONS = 0;
constexpr gboolean DEFAULT_COMBINATIONS = FALSE;
constexpr guint64 DEFAULT_SEED = 0;
constexpr double DEFAULT_NOISE = 2.0;
constexpr double DEFAULT_BLUR = 0.0;
constexpr gint DEFAULT_CLUTTER = 0;
constexpr double DEFAULT_OCCLUSION = 0.0;
constexpr double DEFAULT_VARIATION = 0.1;
constexpr gint DEFAULT_REST_FRAMES = 15;
constexpr double DEFAULT_DURATION = 4.0;
constexpr double DEFAULT_MARKER_RADIUS = 0.0;
constexpr gboolean DEFAULT_IS_LIVE = FALSE;

enum {
  PROP_0,
  PROP_BEHAVIOURS,
  PROP_REPETITIONS,
  PROP_COMBINATIONS,
  PROP_SEED,
  PROP_NOISE,
  PROP_BLUR,
  PROP_CLUTTER,
  PROP_OCCLUSION,
  PROP_VARIATION,
  PROP_REST_FRAMES,
  PROP_DURATION,
  PROP_MARKER_RADIUS,
  PROP_IS_LIVE,
};

struct Settings {
  std::string behaviours = DEFAULT_BEHAVIOURS;
  guint repetitions = DEFAULT_REPETITIONS;
  bool combinations = DEFAULT_COMBINATIONS;
  guint64 seed = DEFAULT_SEED;
  double noise = DEFAULT_NOISE;
  double blur = DEFAULT_BLUR;
  gint clutter = DEFAULT_CLUTTER;
  double occlusion = DEFAULT_OCCLUSION;
  double variation = DEFAULT_VARIATION;
  gint rest_frames = DEFAULT_REST_FRAMES;
  double duration = DEFAULT_DURATION;
  double marker_radius = DEFAULT_MARKER_RADIUS;
  bool is_live = DEFAULT_IS_LIVE;
};

struct State {
  GstVideoInfo info{};
  bool have_info = false;
  std::unique_ptr<hm::Renderer> renderer;
  std::unique_ptr<hm::Performer> performer;
  mimic::gst::BgrVideoWriter writer;
  guint64 frames = 0;
  GstClockTime live_offset = GST_CLOCK_TIME_NONE;
  std::string last_label;
};

// "random" or "random:LIST" shuffle; otherwise the list in order.
hm::PerformerOptions performer_options(const Settings& s, double fps) {
  hm::PerformerOptions o;
  std::string list = s.behaviours;
  if (list == "random") {
    o.random_order = true;
    list = DEFAULT_BEHAVIOURS;
  } else if (list.rfind("random:", 0) == 0) {
    o.random_order = true;
    list = list.substr(7);
  }
  o.behaviours = hm::parse_behaviour_list(list);
  o.combinations = s.combinations;
  o.repetitions = int(s.repetitions);
  o.variation = s.variation;
  o.rest_frames = s.rest_frames;
  o.fps = fps;
  o.duration = s.duration;
  o.occlusion = s.occlusion;
  o.seed = s.seed;
  return o;
}

}  // namespace

#define GST_TYPE_HUMANOID_SRC (gst_humanoid_src_get_type())
G_DECLARE_FINAL_TYPE(GstHumanoidSrc, gst_humanoid_src, GST, HUMANOID_SRC, GstPushSrc)

struct _GstHumanoidSrc {
  GstPushSrc parent;
  std::mutex* lock;  // guards settings
  Settings* settings;
  State* state;  // streaming thread only
};

G_DEFINE_TYPE(GstHumanoidSrc, gst_humanoid_src, GST_TYPE_PUSH_SRC)
GST_ELEMENT_REGISTER_DEFINE_WITH_CODE(humanoidsrc, "humanoidsrc", GST_RANK_NONE,
                                      GST_TYPE_HUMANOID_SRC, mimic::gst::register_metas())

static GstStaticPadTemplate src_template = GST_STATIC_PAD_TEMPLATE(
    "src", GST_PAD_SRC, GST_PAD_ALWAYS,
    GST_STATIC_CAPS("video/x-raw, format = (string) " MIMIC_DRAW_VIDEO_FORMATS
                    ", width = (int) [ 16, 8192 ], height = (int) [ 16, 8192 ], "
                    "framerate = (fraction) [ 1/1, 1000/1 ], pixel-aspect-ratio = (fraction) 1/1"));

static Settings settings_copy(GstHumanoidSrc* self) {
  std::lock_guard<std::mutex> g(*self->lock);
  return *self->settings;
}

static void gst_humanoid_src_set_property(GObject* object, guint id, const GValue* value,
                                          GParamSpec* pspec) {
  auto* self = GST_HUMANOID_SRC(object);
  std::lock_guard<std::mutex> g(*self->lock);
  Settings& s = *self->settings;
  switch (id) {
    case PROP_BEHAVIOURS: {
      const gchar* v = g_value_get_string(value);
      s.behaviours = v ? v : DEFAULT_BEHAVIOURS;
      break;
    }
    case PROP_REPETITIONS:
      s.repetitions = g_value_get_uint(value);
      break;
    case PROP_COMBINATIONS:
      s.combinations = g_value_get_boolean(value);
      break;
    case PROP_SEED:
      s.seed = g_value_get_uint64(value);
      break;
    case PROP_NOISE:
      s.noise = g_value_get_double(value);
      break;
    case PROP_BLUR:
      s.blur = g_value_get_double(value);
      break;
    case PROP_CLUTTER:
      s.clutter = g_value_get_int(value);
      break;
    case PROP_OCCLUSION:
      s.occlusion = g_value_get_double(value);
      break;
    case PROP_VARIATION:
      s.variation = g_value_get_double(value);
      break;
    case PROP_REST_FRAMES:
      s.rest_frames = g_value_get_int(value);
      break;
    case PROP_DURATION:
      s.duration = g_value_get_double(value);
      break;
    case PROP_MARKER_RADIUS:
      s.marker_radius = g_value_get_double(value);
      break;
    case PROP_IS_LIVE:
      s.is_live = g_value_get_boolean(value);
      gst_base_src_set_live(GST_BASE_SRC(self), s.is_live);
      break;
    default:
      G_OBJECT_WARN_INVALID_PROPERTY_ID(object, id, pspec);
      return;
  }
  GST_DEBUG_OBJECT(self, "set %s", pspec->name);
}

static void gst_humanoid_src_get_property(GObject* object, guint id, GValue* value,
                                          GParamSpec* pspec) {
  auto* self = GST_HUMANOID_SRC(object);
  std::lock_guard<std::mutex> g(*self->lock);
  const Settings& s = *self->settings;
  switch (id) {
    case PROP_BEHAVIOURS:
      g_value_set_string(value, s.behaviours.c_str());
      break;
    case PROP_REPETITIONS:
      g_value_set_uint(value, s.repetitions);
      break;
    case PROP_COMBINATIONS:
      g_value_set_boolean(value, s.combinations);
      break;
    case PROP_SEED:
      g_value_set_uint64(value, s.seed);
      break;
    case PROP_NOISE:
      g_value_set_double(value, s.noise);
      break;
    case PROP_BLUR:
      g_value_set_double(value, s.blur);
      break;
    case PROP_CLUTTER:
      g_value_set_int(value, s.clutter);
      break;
    case PROP_OCCLUSION:
      g_value_set_double(value, s.occlusion);
      break;
    case PROP_VARIATION:
      g_value_set_double(value, s.variation);
      break;
    case PROP_REST_FRAMES:
      g_value_set_int(value, s.rest_frames);
      break;
    case PROP_DURATION:
      g_value_set_double(value, s.duration);
      break;
    case PROP_MARKER_RADIUS:
      g_value_set_double(value, s.marker_radius);
      break;
    case PROP_IS_LIVE:
      g_value_set_boolean(value, s.is_live);
      break;
    default:
      G_OBJECT_WARN_INVALID_PROPERTY_ID(object, id, pspec);
      break;
  }
}

static gboolean gst_humanoid_src_start(GstBaseSrc* src) {
  auto* self = GST_HUMANOID_SRC(src);
  const Settings s = settings_copy(self);
  try {
    hm::Performer check(performer_options(s, 30.0), hm::Body::standard(640, 480));
  } catch (const mimic::Error& e) {
    GST_ELEMENT_ERROR(self, RESOURCE, SETTINGS, ("Invalid humanoidsrc settings: %s", e.what()),
                      ("behaviours='%s'", s.behaviours.c_str()));
    return FALSE;
  }
  GST_OBJECT_LOCK(self);
  delete self->state;
  self->state = new State();
  GST_OBJECT_UNLOCK(self);
  gst_base_src_set_live(src, s.is_live);
  GST_INFO_OBJECT(self, "started: behaviours '%s', repetitions %u, seed %" G_GUINT64_FORMAT,
                  s.behaviours.c_str(), s.repetitions, s.seed);
  return TRUE;
}

static gboolean gst_humanoid_src_stop(GstBaseSrc* src) {
  auto* self = GST_HUMANOID_SRC(src);
  GST_OBJECT_LOCK(self);
  delete self->state;
  self->state = nullptr;
  GST_OBJECT_UNLOCK(self);
  return TRUE;
}

static GstCaps* gst_humanoid_src_fixate(GstBaseSrc* src, GstCaps* caps) {
  caps = gst_caps_make_writable(caps);
  caps = gst_caps_truncate(caps);
  GstStructure* st = gst_caps_get_structure(caps, 0);
  gst_structure_fixate_field_nearest_int(st, "width", 640);
  gst_structure_fixate_field_nearest_int(st, "height", 480);
  gst_structure_fixate_field_nearest_fraction(st, "framerate", 30, 1);
  gst_structure_fixate_field(st, "format");
  if (gst_structure_has_field(st, "pixel-aspect-ratio"))
    gst_structure_fixate_field_nearest_fraction(st, "pixel-aspect-ratio", 1, 1);
  return GST_BASE_SRC_CLASS(gst_humanoid_src_parent_class)->fixate(src, caps);
}

static gboolean gst_humanoid_src_set_caps(GstBaseSrc* src, GstCaps* caps) {
  auto* self = GST_HUMANOID_SRC(src);
  State* st = self->state;
  if (!st) return FALSE;
  GstVideoInfo info;
  if (!gst_video_info_from_caps(&info, caps) || GST_VIDEO_INFO_FPS_N(&info) <= 0) {
    GST_ELEMENT_ERROR(self, CORE, NEGOTIATION, ("humanoidsrc cannot produce these caps"),
                      ("caps %" GST_PTR_FORMAT " (needs a fixed size and framerate > 0)", caps));
    return FALSE;
  }
  if (!st->writer.configure(info)) {
    GST_ELEMENT_ERROR(
        self, CORE, NEGOTIATION,
        ("humanoidsrc cannot convert to %s", gst_video_format_to_string(info.finfo->format)),
        (nullptr));
    return FALSE;
  }
  const bool same_scene = st->have_info && info.width == st->info.width &&
                          info.height == st->info.height && info.fps_n == st->info.fps_n &&
                          info.fps_d == st->info.fps_d;
  GST_OBJECT_LOCK(self);
  st->info = info;
  st->have_info = true;
  GST_OBJECT_UNLOCK(self);
  gst_base_src_set_blocksize(src, guint(GST_VIDEO_INFO_SIZE(&info)));
  if (same_scene && st->performer) return TRUE;
  const Settings s = settings_copy(self);
  try {
    hm::SceneOptions so;
    so.width = info.width;
    so.height = info.height;
    so.noise = s.noise;
    so.blur = s.blur;
    so.clutter = s.clutter;
    so.seed = s.seed;
    st->renderer = std::make_unique<hm::Renderer>(so);
    hm::Body body = hm::Body::standard(info.width, info.height);
    if (s.marker_radius > 0) body.marker_radius = s.marker_radius;
    const double fps = double(info.fps_n) / info.fps_d;
    if (st->performer)
      GST_WARNING_OBJECT(self, "scene renegotiated to %dx%d: the schedule starts again", info.width,
                         info.height);
    st->performer = std::make_unique<hm::Performer>(performer_options(s, fps), body);
  } catch (const mimic::Error& e) {
    GST_ELEMENT_ERROR(self, RESOURCE, SETTINGS, ("Invalid humanoidsrc settings: %s", e.what()),
                      (nullptr));
    return FALSE;
  }
  GST_INFO_OBJECT(self, "producing %" GST_PTR_FORMAT, caps);
  return TRUE;
}

static gboolean gst_humanoid_src_decide_allocation(GstBaseSrc* src, GstQuery* query) {
  GstCaps* caps = nullptr;
  gst_query_parse_allocation(query, &caps, nullptr);
  GstVideoInfo info;
  if (!caps || !gst_video_info_from_caps(&info, caps)) return FALSE;
  GstBufferPool* pool = nullptr;
  guint size = 0, min = 0, max = 0;
  const bool update = gst_query_get_n_allocation_pools(query) > 0;
  if (update) {
    gst_query_parse_nth_allocation_pool(query, 0, &pool, &size, &min, &max);
    size = MAX(size, guint(info.size));
  } else {
    size = guint(info.size);
  }
  if (!pool) pool = gst_video_buffer_pool_new();
  GstStructure* config = gst_buffer_pool_get_config(pool);
  gst_buffer_pool_config_set_params(config, caps, size, min, max);
  if (gst_query_find_allocation_meta(query, GST_VIDEO_META_API_TYPE, nullptr))
    gst_buffer_pool_config_add_option(config, GST_BUFFER_POOL_OPTION_VIDEO_META);
  gst_buffer_pool_set_config(pool, config);
  if (update)
    gst_query_set_nth_allocation_pool(query, 0, pool, size, min, max);
  else
    gst_query_add_allocation_pool(query, pool, size, min, max);
  gst_object_unref(pool);
  return GST_BASE_SRC_CLASS(gst_humanoid_src_parent_class)->decide_allocation(src, query);
}

static gboolean gst_humanoid_src_is_seekable(GstBaseSrc*) { return FALSE; }

// Live: one frame of latency (a frame exists only once its time has come).
static gboolean gst_humanoid_src_query(GstBaseSrc* src, GstQuery* query) {
  auto* self = GST_HUMANOID_SRC(src);
  if (GST_QUERY_TYPE(query) == GST_QUERY_LATENCY) {
    gint n = 0, d = 1;
    GST_OBJECT_LOCK(self);
    if (self->state && self->state->have_info) {
      n = self->state->info.fps_n;
      d = self->state->info.fps_d;
    }
    GST_OBJECT_UNLOCK(self);
    if (n <= 0) return FALSE;
    const GstClockTime frame = gst_util_uint64_scale(GST_SECOND, GstClockTime(d), GstClockTime(n));
    const bool live = gst_base_src_is_live(src);
    gst_query_set_latency(query, live, live ? frame : 0, live ? frame : 0);
    return TRUE;
  }
  return GST_BASE_SRC_CLASS(gst_humanoid_src_parent_class)->query(src, query);
}

static void gst_humanoid_src_get_times(GstBaseSrc* src, GstBuffer* buf, GstClockTime* start,
                                       GstClockTime* end) {
  *start = *end = GST_CLOCK_TIME_NONE;
  if (!gst_base_src_is_live(src)) return;
  if (GST_BUFFER_PTS_IS_VALID(buf)) {
    *start = GST_BUFFER_PTS(buf);
    if (GST_BUFFER_DURATION_IS_VALID(buf)) *end = *start + GST_BUFFER_DURATION(buf);
  }
}

static GstFlowReturn gst_humanoid_src_fill(GstPushSrc* psrc, GstBuffer* buf) {
  auto* self = GST_HUMANOID_SRC(psrc);
  State* st = self->state;
  if (!st || !st->have_info || !st->performer) return GST_FLOW_NOT_NEGOTIATED;
  const std::optional<hm::PerformerState> ps = st->performer->next();
  if (!ps) {
    GST_INFO_OBJECT(self, "every performance done after %" G_GUINT64_FORMAT " frames", st->frames);
    return GST_FLOW_EOS;
  }
  {
    const Settings s = settings_copy(self);  // noise and blur may change while playing
    if (s.noise != st->renderer->options().noise || s.blur != st->renderer->options().blur)
      st->renderer->set_camera(s.noise, s.blur);
  }
  mimic::Frame truth =
      st->renderer->render(ps->body, ps->pose, ps->occluder, ps->frame, st->writer.canvas());
  if (!st->writer.write(buf)) {
    GST_ELEMENT_ERROR(self, RESOURCE, WRITE, ("Could not write the video frame"), (nullptr));
    return GST_FLOW_ERROR;
  }
  const GstVideoInfo& info = st->info;
  const GstClockTime base = gst_util_uint64_scale(st->frames, GST_SECOND * GstClockTime(info.fps_d),
                                                  GstClockTime(info.fps_n));
  const GstClockTime next = gst_util_uint64_scale(
      st->frames + 1, GST_SECOND * GstClockTime(info.fps_d), GstClockTime(info.fps_n));
  GstClockTime offset = 0;
  if (gst_base_src_is_live(GST_BASE_SRC(self))) {
    if (!GST_CLOCK_TIME_IS_VALID(st->live_offset)) {
      // Live: the first frame is stamped with the running time at which it is made.
      st->live_offset = 0;
      if (GstClock* clock = gst_element_get_clock(GST_ELEMENT(self))) {
        const GstClockTime now = gst_clock_get_time(clock);
        const GstClockTime base_time = gst_element_get_base_time(GST_ELEMENT(self));
        if (now > base_time) st->live_offset = now - base_time;
        gst_object_unref(clock);
      }
    }
    offset = st->live_offset;
  }
  const GstClockTime pts = base + offset;
  GST_BUFFER_PTS(buf) = pts;
  GST_BUFFER_DTS(buf) = GST_CLOCK_TIME_NONE;
  GST_BUFFER_DURATION(buf) = next - base;
  GST_BUFFER_OFFSET(buf) = st->frames;
  GST_BUFFER_OFFSET_END(buf) = st->frames + 1;
  truth.time = double(pts) / GST_SECOND;
  truth.label = ps->label;
  mimic::gst::add_markers_meta(buf, mimic::gst::kTruthMeta, hm::layout(), truth, info.width,
                               info.height);
  mimic::gst::set_label_meta(buf, ps->label);
  if (ps->label != st->last_label) {
    GST_DEBUG_OBJECT(self, "frame %" G_GUINT64_FORMAT ": %s", st->frames, ps->label.c_str());
    st->last_label = ps->label;
  }
  ++st->frames;
  return GST_FLOW_OK;
}

static void gst_humanoid_src_finalize(GObject* object) {
  auto* self = GST_HUMANOID_SRC(object);
  delete self->state;
  delete self->settings;
  delete self->lock;
  G_OBJECT_CLASS(gst_humanoid_src_parent_class)->finalize(object);
}

static void gst_humanoid_src_class_init(GstHumanoidSrcClass* klass) {
  auto* gobject_class = G_OBJECT_CLASS(klass);
  auto* element_class = GST_ELEMENT_CLASS(klass);
  auto* base_class = GST_BASE_SRC_CLASS(klass);
  auto* push_class = GST_PUSH_SRC_CLASS(klass);

  gobject_class->set_property = gst_humanoid_src_set_property;
  gobject_class->get_property = gst_humanoid_src_get_property;
  gobject_class->finalize = gst_humanoid_src_finalize;

  constexpr auto rw = GParamFlags(G_PARAM_READWRITE | G_PARAM_STATIC_STRINGS);
  constexpr auto ready = GParamFlags(rw | GST_PARAM_MUTABLE_READY);
  constexpr auto playing = GParamFlags(rw | GST_PARAM_MUTABLE_PLAYING);

  g_object_class_install_property(
      gobject_class, PROP_BEHAVIOURS,
      g_param_spec_string(
          "behaviours", "Behaviours",
          "Comma-separated behaviours performed in this order each repetition: M1 raise right "
          "hand, M2 left hand, M3 both hands, M4 right leg, M5 left leg, M6 both legs, or a "
          "combination such as M2+M5. \"random\" shuffles M1..M6 anew every repetition; "
          "\"random:LIST\" shuffles LIST",
          DEFAULT_BEHAVIOURS, ready));
  g_object_class_install_property(
      gobject_class, PROP_REPETITIONS,
      g_param_spec_uint("repetitions", "Repetitions",
                        "Rounds through the behaviour list, then EOS (0 = forever)", 0, G_MAXINT,
                        DEFAULT_REPETITIONS, ready));
  g_object_class_install_property(
      gobject_class, PROP_COMBINATIONS,
      g_param_spec_boolean("combinations", "Combinations",
                           "Append the nine arm+leg combinations (M1+M4 ... M3+M6) to every round",
                           DEFAULT_COMBINATIONS, ready));
  g_object_class_install_property(
      gobject_class, PROP_SEED,
      g_param_spec_uint64("seed", "Seed",
                          "Seed of every random choice (order, variation, clutter, occlusion, "
                          "noise): the same seed gives the same stream",
                          0, G_MAXUINT64, DEFAULT_SEED, ready));
  g_object_class_install_property(
      gobject_class, PROP_NOISE,
      g_param_spec_double("noise", "Noise",
                          "Sigma of additive Gaussian camera noise in 8-bit levels (0 = none)", 0.0,
                          100.0, DEFAULT_NOISE, playing));
  g_object_class_install_property(
      gobject_class, PROP_BLUR,
      g_param_spec_double("blur", "Blur",
                          "Sigma in pixels of a Gaussian blur applied before the noise (0 = none)",
                          0.0, 20.0, DEFAULT_BLUR, playing));
  g_object_class_install_property(
      gobject_class, PROP_CLUTTER,
      g_param_spec_int("clutter", "Clutter",
                       "Number of stray blobs in the marker colours scattered over the background",
                       0, 1000, DEFAULT_CLUTTER, ready));
  g_object_class_install_property(
      gobject_class, PROP_OCCLUSION,
      g_param_spec_double("occlusion", "Occlusion",
                          "Probability that a dark panel sweeps across the figure during a "
                          "performance, hiding markers (reported not visible in the truth)",
                          0.0, 1.0, DEFAULT_OCCLUSION, ready));
  g_object_class_install_property(
      gobject_class, PROP_VARIATION,
      g_param_spec_double("variation", "Variation",
                          "Relative spread per performance of the amplitude, the speed and the "
                          "body proportions (0 = every repetition identical)",
                          0.0, 0.5, DEFAULT_VARIATION, ready));
  g_object_class_install_property(
      gobject_class, PROP_REST_FRAMES,
      g_param_spec_int("rest-frames", "Rest frames",
                       "Frames of flat standing (label \"rest\") before every performance", 0,
                       100000, DEFAULT_REST_FRAMES, ready));
  g_object_class_install_property(
      gobject_class, PROP_DURATION,
      g_param_spec_double("duration", "Duration",
                          "Seconds of one performance (rest, raise, hold, lower, rest) at speed 1",
                          0.25, 600.0, DEFAULT_DURATION, ready));
  g_object_class_install_property(
      gobject_class, PROP_MARKER_RADIUS,
      g_param_spec_double("marker-radius", "Marker radius",
                          "Radius of the marker discs in pixels (0 = figure height / 64)", 0.0,
                          100.0, DEFAULT_MARKER_RADIUS, ready));
  g_object_class_install_property(
      gobject_class, PROP_IS_LIVE,
      g_param_spec_boolean("is-live", "Is live",
                           "Act as a live source: frames are produced in real time",
                           DEFAULT_IS_LIVE, ready));

  gst_element_class_set_static_metadata(
      element_class, "Humanoid performer", "Source/Video",
      "A humanoid figure with 11 coloured markers performing behaviours M1-M6, with ground-truth "
      "marker positions and behaviour labels as buffer metadata",
      "mimic");
  gst_element_class_add_static_pad_template(element_class, &src_template);

  base_class->start = GST_DEBUG_FUNCPTR(gst_humanoid_src_start);
  base_class->stop = GST_DEBUG_FUNCPTR(gst_humanoid_src_stop);
  base_class->fixate = GST_DEBUG_FUNCPTR(gst_humanoid_src_fixate);
  base_class->set_caps = GST_DEBUG_FUNCPTR(gst_humanoid_src_set_caps);
  base_class->decide_allocation = GST_DEBUG_FUNCPTR(gst_humanoid_src_decide_allocation);
  base_class->is_seekable = GST_DEBUG_FUNCPTR(gst_humanoid_src_is_seekable);
  base_class->get_times = GST_DEBUG_FUNCPTR(gst_humanoid_src_get_times);
  base_class->query = GST_DEBUG_FUNCPTR(gst_humanoid_src_query);
  push_class->fill = GST_DEBUG_FUNCPTR(gst_humanoid_src_fill);

  GST_DEBUG_CATEGORY_INIT(humanoidsrc_debug, "humanoidsrc", 0, "mimic humanoid performer");
}

static void gst_humanoid_src_init(GstHumanoidSrc* self) {
  self->lock = new std::mutex();
  self->settings = new Settings();
  self->state = nullptr;
  gst_base_src_set_format(GST_BASE_SRC(self), GST_FORMAT_TIME);
  gst_base_src_set_live(GST_BASE_SRC(self), DEFAULT_IS_LIVE);
}
