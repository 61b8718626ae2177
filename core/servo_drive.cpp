#include "core/servo_drive.hpp"

#include <algorithm>
#include <cmath>
#include <exception>

#include "base/error.hpp"

namespace mimic {

ServoDrive::ServoDrive(ServoSession session, std::unique_ptr<ServoPort> port)
    : session_(std::move(session)), port_(std::move(port)) {
  if (!port_) throw Error("a servo drive needs a device");
}

std::vector<std::string> ServoDrive::open(const std::string& profile_file, int watchdog_ms) {
  std::vector<std::string> log;
  const std::vector<int> channels = session_.channels();
  const int maxch = channels.empty() ? -1 : *std::max_element(channels.begin(), channels.end());
  if (maxch >= port_->channels())
    throw Error("profile " + profile_file + " uses channel " + std::to_string(maxch) + " but " +
                port_->model() + " has " + std::to_string(port_->channels()));
  port_->configure(session_.device_rates());
  if (auto p = port_->read_positions(channels)) {
    session_.set_start_positions(*p);
    log.push_back("read back the present positions for a soft start");
  } else {
    log.push_back(port_->model() + " cannot report positions: starting from home");
  }
  if (watchdog_ms > 0) {
    watchdog_armed_ = port_->arm_watchdog(watchdog_ms);
    log.push_back(watchdog_armed_ ? "device watchdog armed: " + std::to_string(watchdog_ms) + " ms"
                                  : port_->model() +
                                        " has no watchdog: the host holds or frees the servos "
                                        "itself");
  }
  pull_notices();
  return log;
}

void ServoDrive::set_layout(const Layout& layout) { retarget_.emplace(session_.profile(), layout); }

ServoDrive::FrameResult ServoDrive::frame(const Frame& f, double t, double stream_time,
                                          double max_rate, SafeAction on_error) {
  FrameResult r;
  if (failed_) return r;
  if (!retarget_) throw Error("a frame before the layout");
  if (session_.needs_positions() && std::isfinite(t)) {
    // The first frame after a flush that found the servos freed: they resume from where they
    // are, read back now, or not at all.
    try {
      session_.resume(port_->read_positions(session_.channels()), t);
    } catch (const std::exception& e) {
      r.failure = fail(on_error, std::string("cannot resume after the flush: ") + e.what(),
                       "restart the pipeline with the robot at home (" + port_->model() + ")");
      return r;
    }
  }
  session_.set_max_rate(max_rate);
  const std::optional<std::vector<ChannelUnits>> out = session_.frame(retarget_->angles(f), t);
  pull_notices();
  if (!out) return r;  // the rate cap
  try {
    port_->set_targets(*out, stream_time);
  } catch (const std::exception& e) {
    r.failure = fail(on_error, std::string("servo device failed: ") + e.what(), e.what());
    return r;
  }
  pull_notices();
  r.sent = true;
  return r;
}

SafeResult ServoDrive::make_safe(SafeAction action) {
  session_.hold();
  // Holding relaxed servos would drive them back to the last command from wherever they sagged.
  if (session_.relaxed()) return {"servos left relaxed", true, {}};
  try {
    if (action == SafeAction::relax && port_->relax(session_.channels())) {
      session_.set_relaxed(true);
      return {"servos relaxed", true, {}};
    }
    if (!session_.last().empty()) port_->hold(session_.last());
    return {
        action == SafeAction::relax ? "servos held: the device cannot free them" : "servos held",
        true,
        {}};
  } catch (const std::exception& e) {
    return {watchdog_armed_
                ? "the device did not take the safe command: its watchdog stops the servos"
                : "the device did not take the safe command: servos left at their last, in-limit "
                  "command",
            false, e.what()};
  }
}

std::optional<ServoFailure> ServoDrive::fail(SafeAction on_error, const std::string& what,
                                             const std::string& detail) {
  if (failed_) return std::nullopt;
  failed_ = true;
  const SafeResult safe = make_safe(on_error);
  std::string d = detail;
  if (!safe.taken) d += (d.empty() ? "" : "; ") + std::string("the safe command: ") + safe.problem;
  return ServoFailure{what + " (" + safe.done + ")", d};
}

ServoDrive::EosResult ServoDrive::end_of_stream(EosAction action, double home_timeout_s,
                                                const Pacing& pacing, SafeAction on_error) {
  EosResult r;
  if (failed_ || finished_) return r;
  try {
    if (action == EosAction::home) {
      // The session's ramp (home_velocity, see docs/robots.md), one step every
      // home_step_seconds() of wall time.
      const double dt = session_.home_step_seconds();
      while (!session_.at_home()) {
        if (pacing.elapsed() > home_timeout_s) {
          make_safe(SafeAction::hold);
          r.home_timed_out = true;
          break;
        }
        const std::vector<ChannelUnits> step = session_.home_step();  // moves the clock on
        port_->set_targets(step, session_.safety().clock());
        pull_notices();
        if (!pacing.pause(dt)) break;
      }
    } else {
      make_safe(action == EosAction::relax ? SafeAction::relax : SafeAction::hold);
    }
    finished_ = true;
  } catch (const std::exception& e) {
    r.failure = fail(on_error, std::string("at EOS: ") + e.what(), e.what());
  }
  return r;
}

ServoDrive::FlushResult ServoDrive::flush_start(FlushAction action, SafeAction on_error) {
  FlushResult r;
  // A flush before the first command moved nothing and passes quietly.
  if (failed_ || session_.commands() == 0) return r;
  if (action == FlushAction::error) {
    r.failure = fail(on_error,
                     finished_ ? "flush after EOS while driving the robot (on-flush=error)"
                               : "flush (a seek) while driving the robot (on-flush=error)",
                     "a FLUSH_START event interrupted the stream; set on-flush=hold to hold "
                     "through seeks and resume slew limited from the held position");
    return r;
  }
  const SafeResult safe =
      finished_ ? SafeResult{"servos left as at EOS", true, {}} : make_safe(SafeAction::hold);
  if (!safe.taken) {
    // The hold itself failed: the device is gone or broken, so this is an error after all.
    failed_ = true;
    r.failure = ServoFailure{"flush (a seek): " + safe.done,
                             "on-flush=hold, but the device refused the hold: " + safe.problem};
  } else {
    r.warning = "flush (a seek): " + safe.done + "; resuming slew limited from there";
  }
  return r;
}

void ServoDrive::flush_stop(FlushAction action) {
  if (failed_ || action != FlushAction::hold) return;
  session_.flushed();
  finished_ = false;  // a new stream: its EOS runs the EOS action again
}

std::optional<ServoFailure> ServoDrive::gap(SafeAction on_error, long long idle_ms,
                                            unsigned gap_ms) {
  if (failed_ || finished_) return std::nullopt;
  return fail(on_error,
              "no marker buffer for " + std::to_string(idle_ms) + " ms (gap-timeout " +
                  std::to_string(gap_ms) + " ms)",
              "a gap in the stream: the upstream element stalled or stopped");
}

std::optional<SafeResult> ServoDrive::stop(SafeAction on_error) {
  if (failed_ || finished_) return std::nullopt;
  return make_safe(on_error);
}

void ServoDrive::pull_notices() {
  for (std::string& n : session_.take_notices())
    notices_.push_back({ServoNotice::From::timing, std::move(n)});
  for (std::string& n : port_->take_notices())
    notices_.push_back({ServoNotice::From::device, std::move(n)});
}

std::vector<ServoNotice> ServoDrive::take_notices() {
  pull_notices();
  return std::exchange(notices_, {});
}

void ServoDrive::note_latency(double seconds) {
  if (!(seconds >= 0)) return;
  latency_n_++;
  latency_sum_ += seconds;
  latency_max_ = std::max(latency_max_, seconds);
}

ServoStats ServoDrive::stats() const {
  ServoStats s;
  s.commands = session_.commands();
  s.targets = session_.targets_sent();
  s.latency_samples = latency_n_;
  s.latency_mean = latency_n_ ? latency_sum_ / double(latency_n_) : 0.0;
  s.latency_max = latency_max_;
  s.invalid_inputs = session_.safety().invalid_inputs();
  s.rejected_jumps = session_.safety().rejected_jumps();
  s.limit_stops = session_.safety().limit_stops();
  s.timing_faults = session_.safety().timing_faults();
  return s;
}

}  // namespace mimic
