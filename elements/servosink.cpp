// servosink: marker frames (or behaviour sequences) in, servo commands out, at the buffers'
// timestamps, through core/servo_drive (retargeting, calibration, the safety limiter, soft start,
// clock faults, the resume after a flush, the way home, what is done after a problem): whatever
// arrives, what leaves is inside the profile's limits and slew limited. This file keeps only the
// GStreamer side: caps, buffers, events, messages, the clock and the gap watch. See
// docs/elements.md, "servosink", and docs/robots.md, "Safety semantics".
#include <gst/base/gstbasesink.h>
#include <gst/gst.h>

#include <atomic>
#include <chrono>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "core/idle_watch.hpp"
#include "core/servo_drive.hpp"
#include "elements/element.hpp"
#include "elements/elements.hpp"
#include "elements/streams.hpp"
#include "hw/servo_controller.hpp"

GST_DEBUG_CATEGORY_STATIC(servosink_debug);
#define GST_CAT_DEFAULT servosink_debug

namespace {

using mimic::EosAction;
using mimic::FlushAction;
using mimic::SafeAction;
using mimic::hw::kDeviceKinds;

// The devices of hw/servo_controller.hpp, in their order.
GType device_get_type() {
  static const GType t = [] {
    std::vector<mimic::gst::EnumValue<std::size_t>> v;
    for (std::size_t i = 0; i < kDeviceKinds.size(); ++i)
      v.push_back({i, kDeviceKinds[i].name, kDeviceKinds[i].description});
    return mimic::gst::enum_type<std::size_t>("GstServoSinkDevice", v);
  }();
  return t;
}

constexpr mimic::gst::EnumValue<EosAction> eos_values[] = {
    {EosAction::home, "home", "Go home slowly (home-velocity of the profile)"},
    {EosAction::hold, "hold", "Hold the last position"},
    {EosAction::relax, "relax", "Free the servos (no torque) where the device can"}};

constexpr mimic::gst::EnumValue<SafeAction> onerror_values[] = {
    {SafeAction::hold, "hold", "Hold the last safe position"},
    {SafeAction::relax, "relax", "Free the servos (no torque) where the device can, else hold"}};

constexpr mimic::gst::EnumValue<FlushAction> onflush_values[] = {
    {FlushAction::error, "error",
     "Stop: hold or relax as on-error says and post an element error (nothing more is sent)"},
    {FlushAction::hold, "hold",
     "Hold, post a warning, and resume slew limited from the held position after the flush"}};

// Properties (the object lock).
struct Settings {
  std::size_t device = mimic::hw::device_index("log");
  std::string serial;
  std::string profile;
  std::string log_location = "servosink.csv";
  EosAction on_eos = EosAction::home;
  SafeAction on_error = SafeAction::hold;
  FlushAction on_flush = FlushAction::error;
  guint timeout = 100;            // ms per USB transfer
  guint gap_timeout = 500;        // ms without a buffer while PLAYING
  guint watchdog = 500;           // ms, device watchdog
  gdouble max_rate = 0.0;         // Hz, 0 = every buffer
  guint home_timeout = 10000;     // ms, the longest the EOS home ramp may take
  bool configure_device = false;  // maestro-serial: set the serial mode the Command Port needs
};

// Made in start(), dropped in stop(): the drive (core/servo_drive: the session and the device)
// and what the caps said.
struct State {
  explicit State(mimic::ServoDrive d) : drive(std::move(d)) {}
  mimic::ServoDrive drive;
  mimic::Layout layout;
  int seq_frames = 0;  // 0: marker frames, else sequences of this many frames
};

// What the streaming thread shares with the gap watch's thread and with unlock().
struct Shared {
  std::mutex mu;                      // guards the State
  mimic::IdleWatch gap;               // no buffer for gap-timeout while PLAYING: a failure
  std::atomic<bool> unlocked{false};  // unlock(): abort waits (homing)
};

}  // namespace

// The locking rule of element.hpp, with one addition: the State is the streaming thread's, but
// the gap watch's thread makes the servos safe when the stream stalls, so the State is also
// guarded by `shared->mu` (start() and stop() make and drop it under mu; the gap thread touches it
// only under mu).
struct _GstServoSink : mimic::gst::Instance<GstBaseSink, State, Settings> {
  Shared* shared;
};
MIMIC_ELEMENT(GstServoSink, gst_servo_sink, SERVO_SINK, GstBaseSink, GST_TYPE_BASE_SINK, servosink,
              "servosink")

namespace {

using Port = mimic::ControllerPort<mimic::hw::ServoController, mimic::hw::ServoTarget,
                                   mimic::hw::ChannelRates>;

Settings settings_copy(GstServoSink* self) { return mimic::gst::copy(self, *self->settings); }

// What the session and the driver noticed (clock faults; a tripped watchdog cleared, a NAK
// resent, a Maestro's serial mode set): one warning each.
void post_notices(GstServoSink* self, mimic::ServoDrive& d) {
  for (const mimic::ServoNotice& n : d.take_notices()) {
    if (n.from == mimic::ServoNotice::From::timing)
      GST_ELEMENT_WARNING(self, STREAM, FAILED, ("%s", n.text.c_str()), ("servo timing"));
    else
      GST_ELEMENT_WARNING(self, RESOURCE, WRITE, ("%s", n.text.c_str()),
                          ("the %s driver", d.port().model().c_str()));
  }
}

// Posts the notices, then the failure (if any) as an element error. False on a failure.
bool report(GstServoSink* self, mimic::ServoDrive& d,
            const std::optional<mimic::ServoFailure>& failure) {
  post_notices(self, d);
  if (!failure) return true;
  GST_ELEMENT_ERROR(self, RESOURCE, WRITE, ("%s", failure->message.c_str()),
                    ("%s", failure->detail.c_str()));
  return false;
}

// One frame at buffer time `ts` through the drive. Called with mu held.
bool render_frame(GstServoSink* self, State& st, const mimic::Frame& f, GstClockTime ts) {
  const Settings s = settings_copy(self);
  const auto r = st.drive.frame(f, mimic::gst::running_seconds(GST_BASE_SINK(self)->segment, ts),
                                GST_CLOCK_TIME_IS_VALID(ts) ? double(ts) / GST_SECOND : mimic::kNaN,
                                s.max_rate, s.on_error);
  if (!report(self, st.drive, r.failure)) return false;
  if (r.sent) self->shared->gap.touch();
  if (auto late = mimic::gst::lateness_seconds(GST_ELEMENT(self), GST_BASE_SINK(self)->segment, ts))
    st.drive.note_latency(*late);
  return true;
}

// The gap watch (its own thread): no buffer for gap-timeout ms while PLAYING is a failure.
void on_gap(GstServoSink* self, long long idle_ms, unsigned gap_ms) {
  try {
    const Settings s = settings_copy(self);
    std::lock_guard<std::mutex> l(self->shared->mu);
    if (self->state && self->shared->gap.active())
      report(self, self->state->drive, self->state->drive.gap(s.on_error, idle_ms, gap_ms));
  } catch (...) {  // nothing may escape the thread (std::terminate)
    mimic::gst::post_current_exception(GST_ELEMENT(self), "the gap watchdog");
  }
}

// ---- GstBaseSink vfuncs -------------------------------------------------------------------------

gboolean servo_start(GstBaseSink* sink) {
  auto* self = GST_SERVO_SINK(sink);
  const Settings s = settings_copy(self);
  if (s.profile.empty()) {
    GST_ELEMENT_ERROR(self, RESOURCE, SETTINGS, ("no robot profile: set profile=FILE.yaml"),
                      ("see pipelines/profiles/ and docs/robots.md"));
    return FALSE;
  }
  std::optional<mimic::ServoSession> session;
  try {
    session.emplace(mimic::RobotProfile::load(s.profile));
  } catch (const std::exception& e) {
    GST_ELEMENT_ERROR(self, RESOURCE, SETTINGS, ("robot profile: %s", e.what()),
                      ("profile=%s", s.profile.c_str()));
    return FALSE;
  }
  mimic::hw::OpenOptions o;
  o.device = kDeviceKinds[s.device].name;
  o.serial = s.serial;
  o.timeout_ms = int(s.timeout);
  o.log_location = s.log_location;
  o.channels = session->profile().channels;
  o.configure = s.configure_device;
  std::unique_ptr<State> st;
  try {
    auto device = mimic::hw::open_for_profile(o, session->profile().controller, s.profile);
    GST_INFO_OBJECT(self, "opened %s (serial '%s', %d channels)", device->model().c_str(),
                    device->serial().c_str(), device->channels());
    st = std::make_unique<State>(
        mimic::ServoDrive(std::move(*session), std::make_unique<Port>(std::move(device))));
    for (const std::string& line : st->drive.open(s.profile, int(s.watchdog)))
      GST_INFO_OBJECT(self, "%s", line.c_str());
    // What opening did to the device (a Maestro's serial mode set by configure-device).
    post_notices(self, st->drive);
  } catch (const std::exception& e) {
    const char* hint = o.device == "maestro-serial" && !s.configure_device
                           ? "; configure-device=true sets a Maestro's serial mode to USB Dual "
                             "Port itself"
                           : "";
    GST_ELEMENT_ERROR(
        self, RESOURCE, OPEN_READ_WRITE,
        ("cannot open the servo controller (device=%s): %s", o.device.c_str(), e.what()),
        ("serial='%s' timeout=%u ms%s", s.serial.c_str(), s.timeout, hint));
    return FALSE;
  }
  {
    std::lock_guard<std::mutex> l(self->shared->mu);
    Life::adopt(self, std::move(st));
  }
  self->shared->unlocked.store(false);
  self->shared->gap.start([self] { return settings_copy(self).gap_timeout; },
                          [self](long long idle_ms, unsigned ms) { on_gap(self, idle_ms, ms); });
  return TRUE;
}

gboolean servo_stop(GstBaseSink* sink) {
  auto* self = GST_SERVO_SINK(sink);
  self->shared->gap.stop();
  std::lock_guard<std::mutex> l(self->shared->mu);
  if (self->state) {
    mimic::ServoDrive& d = self->state->drive;
    // Stopped without EOS (READY, an application stop): hold or relax as on an error.
    if (const auto r = d.stop(settings_copy(self).on_error))
      GST_INFO_OBJECT(self, "stopped: %s %s", r->done.c_str(), r->problem.c_str());
    GST_INFO_OBJECT(self, "%zu commands sent", d.session().commands());
  }
  Life::drop(self);
  return TRUE;
}

gboolean servo_set_caps(GstBaseSink* sink, GstCaps* caps) {
  auto* self = GST_SERVO_SINK(sink);
  std::string why;
  auto layout = mimic::gst::layout_from_caps(caps, &why);
  if (!layout) {
    GST_ELEMENT_ERROR(self, STREAM, FORMAT, ("bad marker caps: %s", why.c_str()), (nullptr));
    return FALSE;
  }
  const GstStructure* s = gst_caps_get_structure(caps, 0);
  std::lock_guard<std::mutex> l(self->shared->mu);
  if (!self->state) return FALSE;
  State& st = *self->state;
  st.seq_frames = 0;
  if (gst_structure_has_name(s, mimic::gst::kSequenceCapsName) &&
      (!gst_structure_get_int(s, "frames", &st.seq_frames) || st.seq_frames < 1)) {
    GST_ELEMENT_ERROR(self, STREAM, FORMAT, ("sequence caps without 'frames'"), (nullptr));
    return FALSE;
  }
  try {
    st.drive.set_layout(*layout);
  } catch (const std::exception& e) {
    GST_ELEMENT_ERROR(self, STREAM, FORMAT, ("%s", e.what()), (nullptr));
    return FALSE;
  }
  st.layout = *layout;
  return TRUE;
}

GstFlowReturn servo_render(GstBaseSink* sink, GstBuffer* buf) {
  auto* self = GST_SERVO_SINK(sink);
  std::unique_lock<std::mutex> l(self->shared->mu);
  if (!self->state) return GST_FLOW_FLUSHING;
  State& st = *self->state;
  if (st.drive.failed()) return GST_FLOW_ERROR;
  if (!st.drive.has_layout()) {
    GST_ELEMENT_ERROR(self, CORE, NEGOTIATION, ("no caps before the first buffer"), (nullptr));
    return GST_FLOW_NOT_NEGOTIATED;
  }
  const GstClockTime pts = GST_BUFFER_PTS(buf);
  const auto bad_input = [&](const std::string& what) {
    report(self, st.drive, st.drive.fail(settings_copy(self).on_error, what, "bad input"));
    return GST_FLOW_ERROR;
  };
  if (st.seq_frames == 0) {
    mimic::Frame f;
    if (!mimic::gst::buffer_to_frame(buf, st.layout, f))
      return bad_input("marker buffer of " + std::to_string(gst_buffer_get_size(buf)) +
                       " bytes does not match the layout " + st.layout.names_string());
    return render_frame(self, st, f, pts) ? GST_FLOW_OK : GST_FLOW_ERROR;
  }
  // A sequence: its frames spread evenly over the buffer's duration, each at its own time.
  mimic::Sequence seq;
  if (!mimic::gst::buffer_to_sequence(buf, st.layout, st.seq_frames, seq))
    return bad_input("sequence buffer does not match the layout and frame count");
  const GstClockTime dur = GST_BUFFER_DURATION(buf);
  const std::size_t q = seq.frames();
  for (std::size_t j = 0; j < q; ++j) {
    GstClockTime tj = pts;
    if (GST_CLOCK_TIME_IS_VALID(pts) && GST_CLOCK_TIME_IS_VALID(dur) && q > 1)
      tj = pts + gst_util_uint64_scale(dur, j, q - 1);
    if (j > 0 && GST_CLOCK_TIME_IS_VALID(tj) && gst_base_sink_get_sync(sink)) {
      const GstClockTime rt = gst_segment_to_running_time(&sink->segment, GST_FORMAT_TIME, tj);
      l.unlock();
      const GstClockReturn r = gst_base_sink_wait_clock(sink, rt, nullptr);
      l.lock();
      if (!self->state) return GST_FLOW_FLUSHING;
      if (r == GST_CLOCK_UNSCHEDULED) return GST_FLOW_FLUSHING;
    }
    if (!render_frame(self, st, seq.frame(st.layout, j, double(tj) / GST_SECOND), tj))
      return GST_FLOW_ERROR;
  }
  return GST_FLOW_OK;
}

gboolean servo_event(GstBaseSink* sink, GstEvent* event) {
  auto* self = GST_SERVO_SINK(sink);
  const GstEventType type = GST_EVENT_TYPE(event);
  if (type == GST_EVENT_EOS || type == GST_EVENT_FLUSH_START || type == GST_EVENT_FLUSH_STOP) {
    const Settings s = settings_copy(self);
    std::unique_lock<std::mutex> l(self->shared->mu);
    // A serialized event holds the stream lock, so stop() cannot drop the State meanwhile.
    if (self->state && type == GST_EVENT_EOS && !self->shared->unlocked.load()) {
      mimic::ServoDrive& d = self->state->drive;
      const auto t0 = std::chrono::steady_clock::now();
      const mimic::ServoDrive::Pacing pacing{
          [&] {
            return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
          },
          [&](double dt) {
            post_notices(self, d);
            self->shared->gap.touch();  // going home is the sink at work, not a stalled stream
            l.unlock();
            std::this_thread::sleep_for(std::chrono::duration<double>(dt));
            l.lock();
            return !self->shared->unlocked.load();
          }};
      const auto r = d.end_of_stream(s.on_eos, s.home_timeout / 1000.0, pacing, s.on_error);
      if (r.home_timed_out)
        GST_ELEMENT_WARNING(
            self, RESOURCE, WRITE,
            ("going home took longer than home-timeout (%u ms): holding", s.home_timeout),
            (nullptr));
      report(self, d, r.failure);
    } else if (self->state && type == GST_EVENT_FLUSH_START) {
      // A flushing seek (or a flushing stop) interrupts the motion (docs/robots.md).
      mimic::ServoDrive& d = self->state->drive;
      const auto r = d.flush_start(s.on_flush, s.on_error);
      if (r.warning)
        GST_ELEMENT_WARNING(self, STREAM, FAILED, ("%s", r.warning->c_str()), ("on-flush=hold"));
      report(self, d, r.failure);
    } else if (type == GST_EVENT_FLUSH_STOP) {
      if (self->state) self->state->drive.flush_stop(s.on_flush);
      self->shared->gap.touch();
    }
  }
  return GST_BASE_SINK_CLASS(gst_servo_sink_parent_class)->event(sink, event);
}

// unlock() and unlock_stop().
template <bool unlocked>
gboolean set_unlocked(GstBaseSink* sink) {
  GST_SERVO_SINK(sink)->shared->unlocked.store(unlocked);
  return TRUE;
}

GstStateChangeReturn servo_change_state(GstElement* element, GstStateChange transition) {
  mimic::IdleWatch& gap = GST_SERVO_SINK(element)->shared->gap;
  if (transition == GST_STATE_CHANGE_PAUSED_TO_PLAYING) gap.set_active(true);
  if (transition == GST_STATE_CHANGE_PLAYING_TO_PAUSED) gap.set_active(false);
  return GST_ELEMENT_CLASS(gst_servo_sink_parent_class)->change_state(element, transition);
}

// ---- GObject ----------------------------------------------------------------------------------

void read_stats(GObject* object, GValue* value) {
  auto* self = GST_SERVO_SINK(object);
  std::lock_guard<std::mutex> l(self->shared->mu);
  const mimic::ServoStats s = self->state ? self->state->drive.stats() : mimic::ServoStats{};
  g_value_take_boxed(
      value, gst_structure_new(
                 "servosink-stats", "commands", G_TYPE_UINT64, guint64(s.commands), "targets",
                 G_TYPE_UINT64, guint64(s.targets), "latency-mean", G_TYPE_DOUBLE, s.latency_mean,
                 "latency-max", G_TYPE_DOUBLE, s.latency_max, "latency-samples", G_TYPE_UINT64,
                 guint64(s.latency_samples), "invalid-inputs", G_TYPE_UINT64,
                 guint64(s.invalid_inputs), "rejected-jumps", G_TYPE_UINT64,
                 guint64(s.rejected_jumps), "limit-stops", G_TYPE_UINT64, guint64(s.limit_stops),
                 "timing-faults", G_TYPE_UINT64, guint64(s.timing_faults), nullptr));
}

const mimic::gst::Properties<Settings>& properties() {
  using S = Settings;
  using mimic::gst::Mutable;
  using mimic::gst::PathKind;
  static const auto p =
      mimic::gst::Properties<Settings>()
          .enumeration("device", "Device", "The servo controller (log = no hardware, a dry run)",
                       &S::device, device_get_type(), Mutable::ready)
          .string("serial", "Serial number",
                  "USB serial number of the controller to use (empty: the first found; see `mimic "
                  "devices`)",
                  &S::serial, Mutable::ready)
          .path("profile", "Robot profile",
                "Robot profile (YAML): joints from markers, channels, calibration, limits, home "
                "(see docs/robots.md)",
                &S::profile, PathKind::input, Mutable::ready)
          .path("log-location", "Log location",
                "device=log: the CSV file (time,channel,target,raw bytes)", &S::log_location,
                PathKind::output, Mutable::ready)
          .enumeration("on-eos", "On EOS", "What the robot does at the end of the stream",
                       &S::on_eos, mimic::gst::enum_type("GstServoSinkOnEos", eos_values),
                       Mutable::playing)
          .enumeration("on-error", "On error",
                       "What the robot does on an error, a gap, a USB timeout, unplugging or a "
                       "stop without EOS",
                       &S::on_error, mimic::gst::enum_type("GstServoSinkOnError", onerror_values),
                       Mutable::playing)
          .enumeration("on-flush", "On flush",
                       "What a flush (a flushing seek) does while the robot moves: error = hold or "
                       "relax as on-error says and post an element error; hold = hold, post a "
                       "warning and resume slew limited from the held position. Either way the "
                       "robot never jumps",
                       &S::on_flush, mimic::gst::enum_type("GstServoSinkOnFlush", onflush_values),
                       Mutable::playing)
          .number("timeout", "Timeout", "Timeout of each USB transfer or reply (ms)", &S::timeout,
                  1u, 10000u, Mutable::ready)
          .number("gap-timeout", "Gap timeout",
                  "While PLAYING, no buffer for this long (ms) is an error: the servos are held or "
                  "relaxed (0 = never)",
                  &S::gap_timeout, 0u, 600000u, Mutable::playing)
          .number("watchdog", "Watchdog",
                  "Arm the device's own watchdog (Maestro serial timeout, Dynamixel bus watchdog) "
                  "so the servos stop if the host dies (ms, 0 = leave it off)",
                  &S::watchdog, 0u, 600000u, Mutable::ready)
          .number("max-rate", "Maximum rate",
                  "At most this many commands per second (Hz; 0 = one per buffer)", &S::max_rate,
                  0.0, 1000.0, Mutable::playing)
          .number("home-timeout", "Home timeout",
                  "on-eos=home: the longest the way home may take before holding (ms)",
                  &S::home_timeout, 1u, 600000u, Mutable::playing)
          .boolean("configure-device", "Configure device",
                   "device=maestro-serial: when the Maestro's serial mode would make its Command "
                   "Port ignore commands (the factory default, UART), set it to USB Dual Port "
                   "and CRC off (stored in the Maestro) instead of refusing to start",
                   &S::configure_device, Mutable::ready)
          .readonly(g_param_spec_boxed("stats", "Statistics",
                                       "commands, targets, latency-mean/-max (s, buffer time to "
                                       "transfer done), invalid-inputs, rejected-jumps, "
                                       "limit-stops, timing-faults (frames without a time, "
                                       "running backwards or far ahead)",
                                       GST_TYPE_STRUCTURE,
                                       GParamFlags(G_PARAM_READABLE | G_PARAM_STATIC_STRINGS)),
                    read_stats);
  return p;
}

void finalize_also(GstServoSink* self) { delete self->shared; }

}  // namespace

static void gst_servo_sink_init(GstServoSink* self) {
  Life::init(self);
  self->shared = new Shared;
  gst_base_sink_set_sync(GST_BASE_SINK(self), TRUE);
}

static void gst_servo_sink_class_init(GstServoSinkClass* klass) {
  using mimic::gst::guard;
  GstBaseSinkClass* bc = GST_BASE_SINK_CLASS(klass);
  Life::class_init(klass,
                   {&servosink_debug, "mimic servo controller sink", "Servo controller sink",
                    "Sink/Hardware/Metadata",
                    "Drives a robot's servos from a marker stream through a robot profile, within "
                    "its limits (Pololu Maestro, Kondo RCB-1/RCB-4/ICS, Dynamixel, or a CSV log)",
                    MIMIC_ROBOT_CAPS},
                   finalize_also);
  Life::install(klass, properties());
  GST_ELEMENT_CLASS(klass)->change_state = guard<servo_change_state, "change_state">;
  bc->start = guard<servo_start, "start">;
  bc->stop = guard<servo_stop, "stop">;
  bc->set_caps = guard<servo_set_caps, "set_caps">;
  bc->render = guard<servo_render, "render">;
  bc->event = guard<servo_event, "event">;
  bc->unlock = guard<set_unlocked<true>, "unlock">;
  bc->unlock_stop = guard<set_unlocked<false>, "unlock_stop">;
}
