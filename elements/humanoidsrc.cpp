// humanoidsrc: the built-in performer. A humanoid figure with KHR-1-like proportions wearing the
// 11 coloured markers performs the behaviours M1..M6 (and combinations) one after another; every
// buffer carries the ground truth (MimicTruthMeta) and the behaviour label (MimicLabelMeta).
// See core/humanoid.hpp for the figure and docs/elements.md for the properties.
#include <gst/base/gstpushsrc.h>
#include <gst/gst.h>
#include <gst/video/video.h>

#include <memory>
#include <optional>
#include <string>

#include "base/error.hpp"
#include "core/humanoid.hpp"
#include "elements/element.hpp"
#include "elements/elements.hpp"
#include "elements/stream_video.hpp"
#include "elements/streams.hpp"

GST_DEBUG_CATEGORY_STATIC(humanoidsrc_debug);
#define GST_CAT_DEFAULT humanoidsrc_debug

namespace {

namespace hm = mimic::humanoid;

using mimic::gst::Mutable;

constexpr const char* kAllBehaviours = "M1,M2,M3,M4,M5,M6";

// Properties (the object lock).
struct Settings {
  std::string behaviours = kAllBehaviours;
  guint repetitions = 0;
  bool combinations = false;
  guint64 seed = 0;
  double noise = 2.0;
  double blur = 0.0;
  gint clutter = 0;
  double occlusion = 0.0;
  double variation = 0.1;
  gint rest_frames = 15;
  double duration = 4.0;
  double marker_radius = 0.0;
  bool is_live = false;
};

// The streaming thread's, between start() and stop().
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
    list = kAllBehaviours;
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

struct _GstHumanoidSrc : mimic::gst::Instance<GstPushSrc, State, Settings> {
  GstClockTime frame_duration;  // the object lock: for the latency query (NONE before caps)
  // The object lock: frames the schedule holds (0 when endless or before caps), for the duration
  // query (a progress display's ETA).
  guint64 total_frames;
  gint fps_n, fps_d;  // the object lock: the frame rate of the caps (0/1 before)
};
MIMIC_ELEMENT(GstHumanoidSrc, gst_humanoid_src, HUMANOID_SRC, GstPushSrc, GST_TYPE_PUSH_SRC,
              humanoidsrc, "humanoidsrc")

namespace {

void changed(GObject* object, const Settings& now, const char* name) {
  if (g_strcmp0(name, "is-live") == 0) gst_base_src_set_live(GST_BASE_SRC(object), now.is_live);
}

const mimic::gst::Properties<Settings>& properties() {
  static const auto p =
      mimic::gst::Properties<Settings>()
          .string("behaviours", "Behaviours",
                  "Comma-separated behaviours performed in this order each repetition: M1 raise "
                  "right hand, M2 left hand, M3 both hands, M4 right leg, M5 left leg, M6 both "
                  "legs, or a combination such as M2+M5. \"random\" shuffles M1..M6 anew every "
                  "repetition; \"random:LIST\" shuffles LIST",
                  &Settings::behaviours, Mutable::ready)
          .number("repetitions", "Repetitions",
                  "Rounds through the behaviour list, then EOS (0 = forever)",
                  &Settings::repetitions, 0u, guint(G_MAXINT), Mutable::ready)
          .boolean("combinations", "Combinations",
                   "Append the nine arm+leg combinations (M1+M4 ... M3+M6) to every round",
                   &Settings::combinations, Mutable::ready)
          .number("seed", "Seed",
                  "Seed of every random choice (order, variation, clutter, occlusion, noise): the "
                  "same seed gives the same stream",
                  &Settings::seed, guint64(0), G_MAXUINT64, Mutable::ready)
          .number("noise", "Noise",
                  "Sigma of additive Gaussian camera noise in 8-bit levels (0 = none)",
                  &Settings::noise, 0.0, 100.0, Mutable::playing)
          .number("blur", "Blur",
                  "Sigma in pixels of a Gaussian blur applied before the noise (0 = none)",
                  &Settings::blur, 0.0, 20.0, Mutable::playing)
          .number("clutter", "Clutter",
                  "Number of stray blobs in the marker colours scattered over the background",
                  &Settings::clutter, 0, 1000, Mutable::ready)
          .number("occlusion", "Occlusion",
                  "Probability that a dark panel sweeps across the figure during a performance, "
                  "hiding markers (reported not visible in the truth)",
                  &Settings::occlusion, 0.0, 1.0, Mutable::ready)
          .number("variation", "Variation",
                  "Relative spread per performance of the amplitude, the speed and the body "
                  "proportions (0 = every repetition identical)",
                  &Settings::variation, 0.0, 0.5, Mutable::ready)
          .number("rest-frames", "Rest frames",
                  "Frames of flat standing (label \"rest\") before every performance",
                  &Settings::rest_frames, 0, 100000, Mutable::ready)
          .number("duration", "Duration",
                  "Seconds of one performance (rest, raise, hold, lower, rest) at speed 1",
                  &Settings::duration, 0.25, 600.0, Mutable::ready)
          .number("marker-radius", "Marker radius",
                  "Radius of the marker discs in pixels (0 = figure height / 64)",
                  &Settings::marker_radius, 0.0, 100.0, Mutable::ready)
          .boolean("is-live", "Is live", "Act as a live source: frames are produced in real time",
                   &Settings::is_live, Mutable::ready)
          .live();
  return p;
}

gboolean start(GstBaseSrc* src) {
  auto* self = GST_HUMANOID_SRC(src);
  const Settings s = mimic::gst::copy(self, *self->settings);
  try {
    hm::Performer check(performer_options(s, 30.0), hm::Body::standard(640, 480));
  } catch (const mimic::Error& e) {
    GST_ELEMENT_ERROR(self, RESOURCE, SETTINGS, ("Invalid humanoidsrc settings: %s", e.what()),
                      ("behaviours='%s'", s.behaviours.c_str()));
    return FALSE;
  }
  Life::make(self);
  gst_base_src_set_live(src, s.is_live);
  GST_INFO_OBJECT(self, "started: behaviours '%s', repetitions %u, seed %" G_GUINT64_FORMAT,
                  s.behaviours.c_str(), s.repetitions, s.seed);
  return TRUE;
}

gboolean stop(GstBaseSrc* src) {
  auto* self = GST_HUMANOID_SRC(src);
  Life::drop(self);
  mimic::gst::ObjectLock lock(self);
  self->frame_duration = GST_CLOCK_TIME_NONE;
  self->total_frames = 0;
  self->fps_n = 0;
  self->fps_d = 1;
  return TRUE;
}

GstCaps* fixate(GstBaseSrc* src, GstCaps* caps) {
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

gboolean set_caps(GstBaseSrc* src, GstCaps* caps) {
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
  st->info = info;
  st->have_info = true;
  {
    mimic::gst::ObjectLock lock(self);
    self->frame_duration =
        gst_util_uint64_scale(GST_SECOND, GstClockTime(info.fps_d), GstClockTime(info.fps_n));
  }
  gst_base_src_set_blocksize(src, guint(GST_VIDEO_INFO_SIZE(&info)));
  if (same_scene && st->performer) return TRUE;
  const Settings s = mimic::gst::copy(self, *self->settings);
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
    // The length of a finite schedule: a copy played through (no rendering: microseconds a
    // frame).
    guint64 total = 0;
    if (s.repetitions > 0) {
      hm::Performer count = *st->performer;
      while (count.next()) ++total;
    }
    mimic::gst::ObjectLock lock(self);
    self->total_frames = total;
    self->fps_n = info.fps_n;
    self->fps_d = info.fps_d;
  } catch (const mimic::Error& e) {
    GST_ELEMENT_ERROR(self, RESOURCE, SETTINGS, ("Invalid humanoidsrc settings: %s", e.what()),
                      (nullptr));
    return FALSE;
  }
  GST_INFO_OBJECT(self, "producing %" GST_PTR_FORMAT, caps);
  return TRUE;
}

gboolean decide_allocation(GstBaseSrc* src, GstQuery* query) {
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

gboolean is_seekable(GstBaseSrc*) { return FALSE; }

// Live: one frame of latency (a frame exists only once its time has come).
gboolean query(GstBaseSrc* src, GstQuery* query) {
  auto* self = GST_HUMANOID_SRC(src);
  if (GST_QUERY_TYPE(query) == GST_QUERY_LATENCY) {
    const GstClockTime frame = mimic::gst::copy(self, self->frame_duration);
    if (!GST_CLOCK_TIME_IS_VALID(frame)) return FALSE;
    const bool live = gst_base_src_is_live(src);
    gst_query_set_latency(query, live, live ? frame : 0, live ? frame : 0);
    return TRUE;
  }
  if (GST_QUERY_TYPE(query) == GST_QUERY_DURATION) {
    // A finite schedule's length (repetitions > 0), or num-buffers when that is shorter.
    GstFormat format;
    gst_query_parse_duration(query, &format, nullptr);
    guint64 frames;
    gint n, d;
    {
      mimic::gst::ObjectLock lock(self);
      frames = self->total_frames;
      n = self->fps_n;
      d = self->fps_d;
    }
    const gint limit = src->num_buffers;
    if (limit > 0 && (frames == 0 || guint64(limit) < frames)) frames = guint64(limit);
    if (format == GST_FORMAT_TIME && frames > 0 && n > 0 && d > 0) {
      // The end of the last frame, as the buffers' timestamps are made.
      gst_query_set_duration(
          query, GST_FORMAT_TIME,
          gint64(gst_util_uint64_scale(frames, GST_SECOND * guint64(d), guint64(n))));
      return TRUE;
    }
  }
  return GST_BASE_SRC_CLASS(gst_humanoid_src_parent_class)->query(src, query);
}

void get_times(GstBaseSrc* src, GstBuffer* buf, GstClockTime* start, GstClockTime* end) {
  *start = *end = GST_CLOCK_TIME_NONE;
  if (!gst_base_src_is_live(src)) return;
  if (GST_BUFFER_PTS_IS_VALID(buf)) {
    *start = GST_BUFFER_PTS(buf);
    if (GST_BUFFER_DURATION_IS_VALID(buf)) *end = *start + GST_BUFFER_DURATION(buf);
  }
}

GstFlowReturn fill(GstPushSrc* psrc, GstBuffer* buf) {
  auto* self = GST_HUMANOID_SRC(psrc);
  State* st = self->state;
  if (!st || !st->have_info || !st->performer) return GST_FLOW_NOT_NEGOTIATED;
  const std::optional<hm::PerformerState> ps = st->performer->next();
  if (!ps) {
    GST_INFO_OBJECT(self, "every performance done after %" G_GUINT64_FORMAT " frames", st->frames);
    return GST_FLOW_EOS;
  }
  {
    const Settings s = mimic::gst::copy(self, *self->settings);  // noise and blur may change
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

}  // namespace

static void gst_humanoid_src_class_init(GstHumanoidSrcClass* klass) {
  using mimic::gst::guard;
  auto* base_class = GST_BASE_SRC_CLASS(klass);
  Life::class_init(
      klass, {&humanoidsrc_debug, "mimic humanoid performer", "Humanoid performer", "Source/Video",
              "A humanoid figure with 11 coloured markers performing behaviours M1-M6, with "
              "ground-truth marker positions and behaviour labels as buffer metadata",
              nullptr, MIMIC_DRAW_VIDEO_CAPS("1/1")});
  Life::install(klass, properties(), nullptr, changed);

  base_class->start = guard<start, "start">;
  base_class->stop = guard<stop, "stop">;
  base_class->fixate = guard<fixate, "fixate">;
  base_class->set_caps = guard<set_caps, "set_caps">;
  base_class->decide_allocation = guard<decide_allocation, "decide_allocation">;
  base_class->is_seekable = guard<is_seekable, "is_seekable">;
  base_class->get_times = guard<get_times, "get_times">;
  base_class->query = guard<query, "query">;
  GST_PUSH_SRC_CLASS(klass)->fill = guard<fill, "fill">;
}

static void gst_humanoid_src_init(GstHumanoidSrc* self) {
  Life::init(self);
  self->frame_duration = GST_CLOCK_TIME_NONE;
  self->total_frames = 0;
  self->fps_n = 0;
  self->fps_d = 1;
  gst_base_src_set_format(GST_BASE_SRC(self), GST_FORMAT_TIME);
  gst_base_src_set_live(GST_BASE_SRC(self), self->settings->is_live);
}
