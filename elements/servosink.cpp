// servosink: marker frames (or behaviour sequences) in, servo commands out, at the buffers'
// timestamps. Between the two sit the robot profile's retargeting and core/servo_session (the
// calibration, the safety limiter, the soft start, the stream clock's faults, the resume after a
// flush, the way home): whatever arrives, what leaves is inside the limits and slew limited.
// This file keeps only the GStreamer side: events, messages, the device and wall-clock waits. EOS
// sends the robot home slowly (or holds or relaxes it); an error, a gap in the stream, a USB
// timeout or unplugging holds or relaxes it and posts an element error; a flush does the same
// (on-flush=error) or holds, warns and resumes slew limited from the held command (on-flush=hold);
// the device's own watchdog is armed where it has one. See docs/elements.md, "servosink", and
// docs/robots.md, "Safety semantics".
#include <gst/base/gstbasesink.h>
#include <gst/gst.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "core/error.hpp"
#include "core/retarget.hpp"
#include "core/servo_session.hpp"
#include "elements/element.hpp"
#include "elements/elements.hpp"
#include "elements/streams.hpp"
#include "hw/servo_controller.hpp"

GST_DEBUG_CATEGORY_STATIC(servosink_debug);
#define GST_CAT_DEFAULT servosink_debug

namespace {

enum MimicServoDevice {
  DEVICE_AUTO,
  DEVICE_LOG,
  DEVICE_MAESTRO,
  DEVICE_MAESTRO_SERIAL,
  DEVICE_RCB1,
  DEVICE_RCB4,
  DEVICE_ICS,
  DEVICE_DYNAMIXEL,
};
enum MimicServoEos { EOS_HOME, EOS_HOLD, EOS_RELAX };
enum MimicServoOnError { ONERR_HOLD, ONERR_RELAX };
enum MimicServoOnFlush { ONFLUSH_ERROR, ONFLUSH_HOLD };

const char* device_name(int d) {
  static const char* n[] = {"auto", "log",  "maestro", "maestro-serial",
                            "rcb1", "rcb4", "ics",     "dynamixel"};
  return n[d];
}

GType device_get_type() {
  static const GType t = mimic::gst::enum_type<MimicServoDevice>(
      "GstServoSinkDevice",
      {{DEVICE_AUTO, "auto", "The first Maestro, RCB-4 cable or U2D2 found"},
       {DEVICE_LOG, "log", "No hardware: write every command to log-location (CSV)"},
       {DEVICE_MAESTRO, "maestro", "Pololu Maestro, native USB"},
       {DEVICE_MAESTRO_SERIAL, "maestro-serial",
        "Pololu Maestro, virtual COM port (compact protocol)"},
       {DEVICE_RCB1, "rcb1", "Kondo RCB-1 (KHR-1) behind an FTDI adapter"},
       {DEVICE_RCB4, "rcb4", "Kondo RCB-4 behind an FTDI adapter"},
       {DEVICE_ICS, "ics", "Kondo ICS 3.5 servo bus behind an FTDI adapter"},
       {DEVICE_DYNAMIXEL, "dynamixel",
        "Robotis Dynamixel 2.0 (X series) behind an FTDI adapter (U2D2)"}});
  return t;
}

GType eos_get_type() {
  static const GType t = mimic::gst::enum_type<MimicServoEos>(
      "GstServoSinkOnEos",
      {{EOS_HOME, "home", "Go home slowly (home-velocity of the profile)"},
       {EOS_HOLD, "hold", "Hold the last position"},
       {EOS_RELAX, "relax", "Free the servos (no torque) where the device can"}});
  return t;
}

GType onerror_get_type() {
  static const GType t = mimic::gst::enum_type<MimicServoOnError>(
      "GstServoSinkOnError",
      {{ONERR_HOLD, "hold", "Hold the last safe position"},
       {ONERR_RELAX, "relax", "Free the servos (no torque) where the device can, else hold"}});
  return t;
}

GType onflush_get_type() {
  static const GType t = mimic::gst::enum_type<MimicServoOnFlush>(
      "GstServoSinkOnFlush",
      {{ONFLUSH_ERROR, "error",
        "Stop: hold or relax as on-error says and post an element error (nothing more is sent)"},
       {ONFLUSH_HOLD, "hold",
        "Hold, post a warning, and resume slew limited from the held position after the flush"}});
  return t;
}

// Properties (the object lock).
struct Settings {
  MimicServoDevice device = DEVICE_LOG;
  std::string serial;
  std::string profile;
  std::string log_location = "servosink.csv";
  MimicServoEos on_eos = EOS_HOME;
  MimicServoOnError on_error = ONERR_HOLD;
  MimicServoOnFlush on_flush = ONFLUSH_ERROR;
  guint timeout = 100;            // ms per USB transfer
  guint gap_timeout = 500;        // ms without a buffer while PLAYING
  guint watchdog = 500;           // ms, device watchdog
  gdouble max_rate = 0.0;         // Hz, 0 = every buffer
  guint home_timeout = 10000;     // ms, the longest the EOS home ramp may take
  bool configure_device = false;  // maestro-serial: set the serial mode the Command Port needs
};

struct Stats {
  guint64 latency_n = 0;
  double latency_sum = 0, latency_max = 0;  // seconds, buffer time -> transfer done
};

// Run-time state, created in start() and dropped in stop().
struct State {
  std::optional<mimic::ServoSession> session;  // the profile and every servo policy
  std::unique_ptr<mimic::hw::ServoController> device;
  std::vector<int> channels;
  std::optional<mimic::Retargeter> retarget;
  mimic::Layout layout;
  bool is_sequence = false;
  int seq_frames = 0;
  bool failed = false;          // after an error: nothing more is sent
  bool finished = false;        // the EOS action ran
  bool watchdog_armed = false;  // the device's own watchdog is on
  Stats stats;
  std::chrono::steady_clock::time_point t0 = std::chrono::steady_clock::now();
};

}  // namespace

#define GST_TYPE_SERVO_SINK (gst_servo_sink_get_type())
G_DECLARE_FINAL_TYPE(GstServoSink, gst_servo_sink, GST, SERVO_SINK, GstBaseSink)

// The State is the streaming thread's, but the gap watchdog thread makes the servos safe when the
// stream stalls: so the State (and the device) are guarded by `mu`, and the watchdog by `gap_mu`.
struct _GstServoSink {
  GstBaseSink parent;
  Settings* settings;  // the object lock
  std::mutex* mu;      // guards state and the device
  State* state;        // made in start(), dropped in stop()
  // The gap watchdog thread.
  std::thread* gap_thread;
  std::mutex* gap_mu;
  std::condition_variable* gap_cv;
  bool gap_quit;
  std::atomic<bool>* playing;
  std::atomic<gint64>* last_activity_us;  // steady clock
  std::atomic<bool>* unlocked;            // unlock(): abort waits (homing)
};

G_DEFINE_TYPE(GstServoSink, gst_servo_sink, GST_TYPE_BASE_SINK)
GST_ELEMENT_REGISTER_DEFINE_WITH_CODE(servosink, "servosink", GST_RANK_NONE, GST_TYPE_SERVO_SINK,
                                      mimic::gst::register_metas())

namespace {

gint64 now_us() {
  return std::chrono::duration_cast<std::chrono::microseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

Settings settings_copy(GstServoSink* self) { return mimic::gst::copy(self, *self->settings); }

std::vector<mimic::hw::ServoTarget> to_hw(const std::vector<mimic::ChannelUnits>& u) {
  std::vector<mimic::hw::ServoTarget> t;
  for (const mimic::ChannelUnits& c : u) t.push_back({c.channel, c.units});
  return t;
}

// What the session and the driver noticed (clock faults; a tripped watchdog cleared, a NAK
// resent, a Maestro's serial mode set): one warning each.
void post_notices(GstServoSink* self, State& st) {
  for (const std::string& n : st.session->take_notices())
    GST_ELEMENT_WARNING(self, STREAM, FAILED, ("%s", n.c_str()), ("servo timing"));
  if (st.device)
    for (const std::string& n : st.device->take_notices())
      GST_ELEMENT_WARNING(self, RESOURCE, WRITE, ("%s", n.c_str()),
                          ("the %s driver", st.device->model().c_str()));
}

// Holds or relaxes after a problem; never throws (the device may be gone). Says what was done.
std::string make_safe(GstServoSink* self, State& st, int action, const char* why) {
  if (st.session) st.session->hold();
  if (!st.device || !st.session) return "servos not commanded: no device";
  // Holding relaxed servos would drive them back to the last command from wherever they sagged.
  if (st.session->relaxed()) return "servos left relaxed";
  try {
    if (action == ONERR_RELAX && st.device->relax(st.channels)) {
      st.session->set_relaxed(true);
      GST_INFO_OBJECT(self, "%s: servos relaxed", why);
      return "servos relaxed";
    }
    if (!st.session->last().empty()) st.device->hold(to_hw(st.session->last()));
    GST_INFO_OBJECT(self, "%s: servos held", why);
    return action == ONERR_RELAX ? "servos held: the device cannot free them" : "servos held";
  } catch (const std::exception& e) {
    GST_WARNING_OBJECT(self, "%s: could not make the servos safe: %s", why, e.what());
    return st.watchdog_armed
               ? "the device did not take the safe command: its watchdog stops the servos"
               : "the device did not take the safe command: servos left at their last, in-limit "
                 "command";
  }
}

// The common end of every failure: safe, then an element error. Called with mu held.
void fail(GstServoSink* self, State& st, const std::string& what, const std::string& detail) {
  if (st.failed) return;
  st.failed = true;
  const Settings s = settings_copy(self);
  const std::string done = make_safe(self, st, s.on_error, what.c_str());
  GST_ELEMENT_ERROR(self, RESOURCE, WRITE, ("%s (%s)", what.c_str(), done.c_str()),
                    ("%s", detail.c_str()));
}

double running_seconds(GstBaseSink* sink, GstClockTime pts) {
  if (!GST_CLOCK_TIME_IS_VALID(pts)) return mimic::kNaN;
  const GstClockTime rt = gst_segment_to_running_time(&sink->segment, GST_FORMAT_TIME, pts);
  return GST_CLOCK_TIME_IS_VALID(rt) ? double(rt) / GST_SECOND : mimic::kNaN;
}

void note_latency(GstBaseSink* sink, State& st, GstClockTime pts) {
  GstClock* clock = gst_element_get_clock(GST_ELEMENT(sink));
  if (!clock) return;
  const GstClockTime now = gst_clock_get_time(clock);
  gst_object_unref(clock);
  const GstClockTime base = gst_element_get_base_time(GST_ELEMENT(sink));
  const GstClockTime rt = gst_segment_to_running_time(&sink->segment, GST_FORMAT_TIME, pts);
  if (!GST_CLOCK_TIME_IS_VALID(rt) || now < base) return;
  const double lat = (double(now - base) - double(rt)) / GST_SECOND;
  if (lat < 0) return;
  st.stats.latency_n++;
  st.stats.latency_sum += lat;
  st.stats.latency_max = std::max(st.stats.latency_max, lat);
}

// One frame's worth: retarget, limit (core/servo_session), send. Called with mu held.
bool render_frame(GstServoSink* self, State& st, const mimic::Frame& f, double t,
                  double stream_time) {
  const Settings s = settings_copy(self);
  if (st.session->needs_positions() && std::isfinite(t)) {
    // The first frame after a flush that found the servos freed: they resume from where they
    // are, read back now, or not at all.
    std::optional<std::vector<int>> p;
    try {
      p = st.device->read_positions(st.channels);
      st.session->resume(p, t);
    } catch (const std::exception& e) {
      fail(self, st, std::string("cannot resume after the flush: ") + e.what(),
           "restart the pipeline with the robot at home (" + st.device->model() + ")");
      return false;
    }
  }
  st.session->set_max_rate(s.max_rate);
  const std::optional<std::vector<mimic::ChannelUnits>> out =
      st.session->frame(st.retarget->angles(f), t);
  post_notices(self, st);
  if (!out) return true;  // the rate cap
  try {
    st.device->set_targets(to_hw(*out), stream_time);
  } catch (const std::exception& e) {
    fail(self, st, std::string("servo device failed: ") + e.what(), e.what());
    return false;
  }
  post_notices(self, st);
  self->last_activity_us->store(now_us());
  return true;
}

void gap_watch(GstServoSink* self) {
  std::unique_lock<std::mutex> lk(*self->gap_mu);
  while (!self->gap_quit) {
    const Settings s = settings_copy(self);
    const auto period =
        std::chrono::milliseconds(s.gap_timeout ? std::max(5u, s.gap_timeout / 4) : 100);
    self->gap_cv->wait_for(lk, period);
    if (self->gap_quit) break;
    if (!s.gap_timeout || !self->playing->load()) continue;
    const gint64 idle_us = now_us() - self->last_activity_us->load();
    if (idle_us < gint64(s.gap_timeout) * 1000) continue;
    lk.unlock();
    {
      std::lock_guard<std::mutex> l(*self->mu);
      State* st = self->state;
      if (st && st->device && !st->failed && !st->finished && self->playing->load()) {
        const std::string what = "no marker buffer for " + std::to_string(idle_us / 1000) +
                                 " ms (gap-timeout " + std::to_string(s.gap_timeout) + " ms)";
        fail(self, *st, what, "a gap in the stream: the upstream element stalled or stopped");
      }
    }
    lk.lock();
  }
}

// The gap watchdog thread: nothing may escape it (std::terminate).
void gap_loop(GstServoSink* self) {
  try {
    gap_watch(self);
  } catch (...) {
    mimic::gst::post_current_exception(GST_ELEMENT(self), "the gap watchdog");
  }
}

// ---- GstBaseSink vfuncs -------------------------------------------------------------------------

gboolean servo_start(GstBaseSink* sink) {
  auto* self = GST_SERVO_SINK(sink);
  const Settings s = settings_copy(self);
  auto st = std::make_unique<State>();
  if (s.profile.empty()) {
    GST_ELEMENT_ERROR(self, RESOURCE, SETTINGS, ("no robot profile: set profile=FILE.yaml"),
                      ("see pipelines/profiles/ and docs/robots.md"));
    return FALSE;
  }
  try {
    st->session.emplace(mimic::RobotProfile::load(s.profile));
  } catch (const std::exception& e) {
    GST_ELEMENT_ERROR(self, RESOURCE, SETTINGS, ("robot profile: %s", e.what()),
                      ("profile=%s", s.profile.c_str()));
    return FALSE;
  }
  const mimic::RobotProfile& profile = st->session->profile();
  st->channels = st->session->channels();
  mimic::hw::OpenOptions o;
  o.device = device_name(s.device);
  o.serial = s.serial;
  o.timeout_ms = int(s.timeout);
  o.log_location = s.log_location;
  o.log_protocol = profile.controller == "log" ? "maestro" : profile.controller;
  o.channels = profile.channels;
  o.configure = s.configure_device;
  try {
    st->device = mimic::hw::open_controller(o);
    GST_INFO_OBJECT(self, "opened %s (serial '%s', %d channels)", st->device->model().c_str(),
                    st->device->serial().c_str(), st->device->channels());
    if (!mimic::hw::same_units(profile.controller, st->device->protocol()))
      throw mimic::Error("profile " + s.profile + " is written for controller '" +
                         profile.controller + "' but the device speaks '" + st->device->protocol() +
                         "': its units would be wrong (use a profile for this controller)");
    const int maxch = *std::max_element(st->channels.begin(), st->channels.end());
    if (maxch >= st->device->channels())
      throw mimic::Error("profile " + s.profile + " uses channel " + std::to_string(maxch) +
                         " but " + st->device->model() + " has " +
                         std::to_string(st->device->channels()));
    // Device-side rate limits a little above the host's, a second line of defence.
    std::vector<mimic::hw::ChannelRates> rates;
    for (const mimic::ChannelRate& r : st->session->device_rates())
      rates.push_back({r.channel, r.units_per_s, r.units_per_s2});
    st->device->configure(rates);
    // Soft start from what the device can tell.
    if (auto p = st->device->read_positions(st->channels)) {
      st->session->set_start_positions(*p);
      GST_INFO_OBJECT(self, "read back the present positions for a soft start");
    } else {
      GST_INFO_OBJECT(self, "%s cannot report positions: starting from home",
                      st->device->model().c_str());
    }
    if (s.watchdog > 0) {
      if ((st->watchdog_armed = st->device->arm_watchdog(int(s.watchdog))))
        GST_INFO_OBJECT(self, "device watchdog armed: %u ms", s.watchdog);
      else
        GST_INFO_OBJECT(self, "%s has no watchdog: the host holds or frees the servos itself",
                        st->device->model().c_str());
    }
    // What opening did to the device (a Maestro's serial mode set by configure-device).
    post_notices(self, *st);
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
    std::lock_guard<std::mutex> l(*self->mu);
    delete self->state;
    self->state = st.release();
  }
  self->last_activity_us->store(now_us());
  self->unlocked->store(false);
  {
    std::lock_guard<std::mutex> l(*self->gap_mu);
    self->gap_quit = false;
  }
  self->gap_thread = new std::thread(gap_loop, self);
  return TRUE;
}

gboolean servo_stop(GstBaseSink* sink) {
  auto* self = GST_SERVO_SINK(sink);
  {
    std::lock_guard<std::mutex> l(*self->gap_mu);
    self->gap_quit = true;
  }
  self->gap_cv->notify_all();
  if (self->gap_thread) {
    self->gap_thread->join();
    delete self->gap_thread;
    self->gap_thread = nullptr;
  }
  std::lock_guard<std::mutex> l(*self->mu);
  if (self->state) {
    State& st = *self->state;
    // Stopped without EOS (READY, an application stop): hold or relax as on an error.
    if (!st.failed && !st.finished) make_safe(self, st, settings_copy(self).on_error, "stopped");
    GST_INFO_OBJECT(self, "%zu commands sent", st.session ? st.session->commands() : 0);
    delete self->state;
    self->state = nullptr;
  }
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
  std::lock_guard<std::mutex> l(*self->mu);
  if (!self->state) return FALSE;
  State& st = *self->state;
  st.is_sequence = gst_structure_has_name(s, mimic::gst::kSequenceCapsName);
  st.seq_frames = 0;
  if (st.is_sequence && !gst_structure_get_int(s, "frames", &st.seq_frames)) {
    GST_ELEMENT_ERROR(self, STREAM, FORMAT, ("sequence caps without 'frames'"), (nullptr));
    return FALSE;
  }
  try {
    st.retarget.emplace(st.session->profile(), *layout);
  } catch (const std::exception& e) {
    GST_ELEMENT_ERROR(self, STREAM, FORMAT, ("%s", e.what()), (nullptr));
    return FALSE;
  }
  st.layout = *layout;
  return TRUE;
}

GstFlowReturn servo_render(GstBaseSink* sink, GstBuffer* buf) {
  auto* self = GST_SERVO_SINK(sink);
  std::unique_lock<std::mutex> l(*self->mu);
  if (!self->state) return GST_FLOW_FLUSHING;
  State& st = *self->state;
  if (st.failed) return GST_FLOW_ERROR;
  if (!st.retarget) {
    GST_ELEMENT_ERROR(self, CORE, NEGOTIATION, ("no caps before the first buffer"), (nullptr));
    return GST_FLOW_NOT_NEGOTIATED;
  }
  const GstClockTime pts = GST_BUFFER_PTS(buf);
  if (!st.is_sequence) {
    mimic::Frame f;
    if (!mimic::gst::buffer_to_frame(buf, st.layout, f)) {
      fail(self, st,
           "marker buffer of " + std::to_string(gst_buffer_get_size(buf)) +
               " bytes does not match the layout " + st.layout.names_string(),
           "bad input");
      return GST_FLOW_ERROR;
    }
    if (!render_frame(self, st, f, running_seconds(sink, pts),
                      GST_CLOCK_TIME_IS_VALID(pts) ? double(pts) / GST_SECOND : mimic::kNaN))
      return GST_FLOW_ERROR;
    note_latency(sink, st, pts);
    return GST_FLOW_OK;
  }
  // A sequence: its frames spread evenly over the buffer's duration, each at its own time.
  mimic::Sequence seq;
  if (!mimic::gst::buffer_to_sequence(buf, st.layout, st.seq_frames, seq)) {
    fail(self, st, "sequence buffer does not match the layout and frame count", "bad input");
    return GST_FLOW_ERROR;
  }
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
    const mimic::Frame f = seq.frame(st.layout, j, double(tj) / GST_SECOND);
    if (!render_frame(self, st, f, running_seconds(sink, tj),
                      GST_CLOCK_TIME_IS_VALID(tj) ? double(tj) / GST_SECOND : mimic::kNaN))
      return GST_FLOW_ERROR;
    note_latency(sink, st, tj);
  }
  return GST_FLOW_OK;
}

// The way home at EOS: the session's ramp (home_velocity, see docs/robots.md), one step every
// home_step_seconds() of wall time, for at most home-timeout.
void go_home(GstServoSink* self, State& st, std::unique_lock<std::mutex>& l, guint timeout_ms) {
  const double dt = st.session->home_step_seconds();
  const auto t_start = std::chrono::steady_clock::now();
  while (!st.session->at_home()) {
    if (self->unlocked->load()) return;
    if (std::chrono::steady_clock::now() - t_start > std::chrono::milliseconds(timeout_ms)) {
      GST_ELEMENT_WARNING(self, RESOURCE, WRITE,
                          ("going home took longer than home-timeout (%u ms): holding", timeout_ms),
                          (nullptr));
      make_safe(self, st, ONERR_HOLD, "home timeout");
      return;
    }
    const std::vector<mimic::ChannelUnits> u = st.session->home_step();
    st.device->set_targets(to_hw(u), st.session->safety().clock());
    post_notices(self, st);
    // Going home is the sink at work, not a stalled stream: keep the gap watch quiet.
    self->last_activity_us->store(now_us());
    l.unlock();
    std::this_thread::sleep_for(std::chrono::duration<double>(dt));
    l.lock();
    if (!self->state) return;
  }
}

gboolean servo_event(GstBaseSink* sink, GstEvent* event) {
  auto* self = GST_SERVO_SINK(sink);
  switch (GST_EVENT_TYPE(event)) {
    case GST_EVENT_EOS: {
      const Settings s = settings_copy(self);
      std::unique_lock<std::mutex> l(*self->mu);
      if (self->state && !self->state->failed && !self->state->finished) {
        State& st = *self->state;
        try {
          if (s.on_eos == EOS_HOME) {
            GST_INFO_OBJECT(self, "EOS: going home");
            go_home(self, st, l, s.home_timeout);
          } else if (s.on_eos == EOS_RELAX) {
            make_safe(self, st, ONERR_RELAX, "EOS");
          } else {
            make_safe(self, st, ONERR_HOLD, "EOS");
          }
          if (self->state) self->state->finished = true;
        } catch (const std::exception& e) {
          if (self->state) fail(self, *self->state, std::string("at EOS: ") + e.what(), e.what());
        }
      }
      break;
    }
    case GST_EVENT_FLUSH_START: {
      // A flushing seek (or a flushing stop) interrupts the motion. on-flush=error: hold or
      // relax as on-error says and post an element error; on-flush=hold: hold, warn, and resume
      // slew limited from the held command after FLUSH_STOP. A flush before the first command
      // moved nothing and passes quietly.
      const Settings s = settings_copy(self);
      std::lock_guard<std::mutex> l(*self->mu);
      if (!self->state || self->state->failed || !self->state->session ||
          self->state->session->commands() == 0)
        break;
      State& st = *self->state;
      if (s.on_flush == ONFLUSH_ERROR) {
        fail(self, st,
             st.finished ? "flush after EOS while driving the robot (on-flush=error)"
                         : "flush (a seek) while driving the robot (on-flush=error)",
             "a FLUSH_START event interrupted the stream; set on-flush=hold to hold through "
             "seeks and resume slew limited from the held position");
      } else {
        const std::string done = st.finished ? std::string("servos left as at EOS")
                                             : make_safe(self, st, ONERR_HOLD, "flush");
        if (done.rfind("the device did not take", 0) == 0) {
          // The hold itself failed: the device is gone or broken, so this is an error after all.
          st.failed = true;
          GST_ELEMENT_ERROR(self, RESOURCE, WRITE, ("flush (a seek): %s", done.c_str()),
                            ("on-flush=hold, but the device refused the hold"));
        } else {
          GST_ELEMENT_WARNING(
              self, STREAM, FAILED,
              ("flush (a seek): %s; resuming slew limited from there", done.c_str()),
              ("on-flush=hold"));
        }
      }
      break;
    }
    case GST_EVENT_FLUSH_STOP: {
      const Settings s = settings_copy(self);
      std::lock_guard<std::mutex> l(*self->mu);
      if (self->state && !self->state->failed && s.on_flush == ONFLUSH_HOLD) {
        if (self->state->session) self->state->session->flushed();
        self->state->finished = false;  // a new stream: its EOS runs the EOS action again
      }
      self->last_activity_us->store(now_us());
      break;
    }
    default:
      break;
  }
  return GST_BASE_SINK_CLASS(gst_servo_sink_parent_class)->event(sink, event);
}

gboolean servo_unlock(GstBaseSink* sink) {
  GST_SERVO_SINK(sink)->unlocked->store(true);
  return TRUE;
}

gboolean servo_unlock_stop(GstBaseSink* sink) {
  GST_SERVO_SINK(sink)->unlocked->store(false);
  return TRUE;
}

GstStateChangeReturn servo_change_state(GstElement* element, GstStateChange transition) {
  auto* self = GST_SERVO_SINK(element);
  if (transition == GST_STATE_CHANGE_PAUSED_TO_PLAYING) {
    self->last_activity_us->store(now_us());
    self->playing->store(true);
  }
  if (transition == GST_STATE_CHANGE_PLAYING_TO_PAUSED) self->playing->store(false);
  return GST_ELEMENT_CLASS(gst_servo_sink_parent_class)->change_state(element, transition);
}

// ---- GObject ----------------------------------------------------------------------------------

void read_stats(GObject* object, GValue* value) {
  auto* self = GST_SERVO_SINK(object);
  std::lock_guard<std::mutex> l(*self->mu);
  Stats s = self->state ? self->state->stats : Stats{};
  guint64 commands = 0, targets = 0, invalid = 0, jumps = 0, stops = 0, timing = 0;
  if (self->state && self->state->session) {
    const mimic::ServoSession& ss = *self->state->session;
    commands = ss.commands();
    targets = ss.targets_sent();
    invalid = ss.safety().invalid_inputs();
    jumps = ss.safety().rejected_jumps();
    stops = ss.safety().limit_stops();
    timing = ss.safety().timing_faults();
  }
  GstStructure* st = gst_structure_new(
      "servosink-stats", "commands", G_TYPE_UINT64, commands, "targets", G_TYPE_UINT64, targets,
      "latency-mean", G_TYPE_DOUBLE, s.latency_n ? s.latency_sum / double(s.latency_n) : 0.0,
      "latency-max", G_TYPE_DOUBLE, s.latency_max, "latency-samples", G_TYPE_UINT64, s.latency_n,
      "invalid-inputs", G_TYPE_UINT64, invalid, "rejected-jumps", G_TYPE_UINT64, jumps,
      "limit-stops", G_TYPE_UINT64, stops, "timing-faults", G_TYPE_UINT64, timing, nullptr);
  g_value_take_boxed(value, st);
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
                       &S::on_eos, eos_get_type(), Mutable::playing)
          .enumeration("on-error", "On error",
                       "What the robot does on an error, a gap, a USB timeout, unplugging or a "
                       "stop without EOS",
                       &S::on_error, onerror_get_type(), Mutable::playing)
          .enumeration("on-flush", "On flush",
                       "What a flush (a flushing seek) does while the robot moves: error = hold or "
                       "relax as on-error says and post an element error; hold = hold, post a "
                       "warning and resume slew limited from the held position. Either way the "
                       "robot never jumps",
                       &S::on_flush, onflush_get_type(), Mutable::playing)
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

void servo_finalize(GObject* object) {
  auto* self = GST_SERVO_SINK(object);
  delete self->state;
  delete self->settings;
  delete self->mu;
  delete self->gap_mu;
  delete self->gap_cv;
  delete self->playing;
  delete self->last_activity_us;
  delete self->unlocked;
  G_OBJECT_CLASS(gst_servo_sink_parent_class)->finalize(object);
}

}  // namespace

static void gst_servo_sink_init(GstServoSink* self) {
  self->settings = new Settings;
  self->mu = new std::mutex;
  self->state = nullptr;
  self->gap_thread = nullptr;
  self->gap_mu = new std::mutex;
  self->gap_cv = new std::condition_variable;
  self->gap_quit = false;
  self->playing = new std::atomic<bool>(false);
  self->last_activity_us = new std::atomic<gint64>(0);
  self->unlocked = new std::atomic<bool>(false);
  gst_base_sink_set_sync(GST_BASE_SINK(self), TRUE);
}

static void gst_servo_sink_class_init(GstServoSinkClass* klass) {
  using mimic::gst::guard;
  GObjectClass* oc = G_OBJECT_CLASS(klass);
  GstElementClass* ec = GST_ELEMENT_CLASS(klass);
  GstBaseSinkClass* bc = GST_BASE_SINK_CLASS(klass);
  GST_DEBUG_CATEGORY_INIT(servosink_debug, "servosink", 0, "mimic servo controller sink");
  oc->finalize = servo_finalize;
  properties().install(oc, servosink_debug,
                       [](GObject* o) -> Settings& { return *GST_SERVO_SINK(o)->settings; });

  mimic::gst::add_pad_template(ec, "sink", GST_PAD_SINK, MIMIC_ROBOT_CAPS);
  gst_element_class_set_static_metadata(
      ec, "Servo controller sink", "Sink/Device",
      "Drives a robot's servos from a marker stream through a robot profile, within its limits "
      "(Pololu Maestro, Kondo RCB-1/RCB-4/ICS, Dynamixel, or a CSV log)",
      MIMIC_AUTHOR);
  ec->change_state = guard<servo_change_state, "change_state">;
  bc->start = guard<servo_start, "start">;
  bc->stop = guard<servo_stop, "stop">;
  bc->set_caps = guard<servo_set_caps, "set_caps">;
  bc->render = guard<servo_render, "render">;
  bc->event = guard<servo_event, "event">;
  bc->unlock = guard<servo_unlock, "unlock">;
  bc->unlock_stop = guard<servo_unlock_stop, "unlock_stop">;
}
