// A robot driven from a stream, without GStreamer and without USB: a ServoSession (the profile's
// calibration, limiter, soft start, resume and way home) commanding a ServoPort (the controller),
// and what servosink does around the frames: opening (device-side rates, the soft start's
// read-back, the device's watchdog), making the servos safe after a problem (hold, or relax where
// the device can, and what was done, in words), the first failure (after it nothing more is sent),
// a flush (error, or hold and resume), the end of the stream (home, hold or relax), a stop without
// EOS, a gap in the stream, and the latency statistics. servosink keeps only the GStreamer side:
// caps, buffers, events, the clock, the gap thread, messages. See docs/robots.md, "Safety
// semantics".
#pragma once

#include <cstddef>
#include <functional>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "core/markers.hpp"
#include "core/retarget.hpp"
#include "core/servo_session.hpp"

namespace mimic {

// What a ServoDrive needs of a servo controller, in the device's own units.
class ServoPort {
 public:
  virtual ~ServoPort() = default;
  virtual std::string model() const = 0;
  virtual int channels() const = 0;
  virtual void configure(const std::vector<ChannelRate>& rates) = 0;
  virtual void set_targets(const std::vector<ChannelUnits>& targets, double stream_time) = 0;
  // nullopt: the device cannot tell.
  virtual std::optional<std::vector<int>> read_positions(const std::vector<int>& channels) = 0;
  virtual bool arm_watchdog(int milliseconds) = 0;           // false: the device has none
  virtual bool relax(const std::vector<int>& channels) = 0;  // false: the device cannot
  virtual void hold(const std::vector<ChannelUnits>& current) = 0;
  virtual std::vector<std::string> take_notices() = 0;
};

// A ServoPort over a controller class with the same calls in its own types (hw::ServoController:
// its Target and Rates are {channel, value} and {channel, units/s, units/s^2} aggregates).
template <class Controller, class Target, class Rates>
class ControllerPort final : public ServoPort {
 public:
  explicit ControllerPort(std::unique_ptr<Controller> c) : c_(std::move(c)) {}
  Controller& controller() { return *c_; }
  std::string model() const override { return c_->model(); }
  int channels() const override { return c_->channels(); }
  void configure(const std::vector<ChannelRate>& rates) override {
    std::vector<Rates> r;
    for (const ChannelRate& x : rates) r.push_back({x.channel, x.units_per_s, x.units_per_s2});
    c_->configure(r);
  }
  void set_targets(const std::vector<ChannelUnits>& targets, double stream_time) override {
    c_->set_targets(convert(targets), stream_time);
  }
  std::optional<std::vector<int>> read_positions(const std::vector<int>& channels) override {
    return c_->read_positions(channels);
  }
  bool arm_watchdog(int ms) override { return c_->arm_watchdog(ms); }
  bool relax(const std::vector<int>& channels) override { return c_->relax(channels); }
  void hold(const std::vector<ChannelUnits>& current) override { c_->hold(convert(current)); }
  std::vector<std::string> take_notices() override { return c_->take_notices(); }

 private:
  static std::vector<Target> convert(const std::vector<ChannelUnits>& u) {
    std::vector<Target> t;
    for (const ChannelUnits& c : u) t.push_back({c.channel, c.units});
    return t;
  }
  std::unique_ptr<Controller> c_;
};

enum class SafeAction { hold, relax };  // on-error (and EOS hold / relax)
enum class FlushAction { error, hold };
enum class EosAction { home, hold, relax };

// How the servos were made safe: `done` in words for the user ("servos held", ...); `taken` false
// when the device refused the safe command (`problem` says why).
struct SafeResult {
  std::string done;
  bool taken = true;
  std::string problem;
};

// A failure to report as an element error (message, detail). After it nothing more is sent.
struct ServoFailure {
  std::string message, detail;
};

// A notice for the user: the stream clock's or the driver's.
struct ServoNotice {
  enum class From { timing, device } from;
  std::string text;
};

struct ServoStats {
  std::size_t commands = 0, targets = 0;
  double latency_mean = 0, latency_max = 0;  // seconds, buffer time -> transfer done
  std::size_t latency_samples = 0;
  std::size_t invalid_inputs = 0, rejected_jumps = 0, limit_stops = 0, timing_faults = 0;
};

class ServoDrive {
 public:
  ServoDrive(ServoSession session, std::unique_ptr<ServoPort> port);

  const ServoSession& session() const { return session_; }
  ServoPort& port() { return *port_; }
  bool failed() const { return failed_; }
  bool finished() const { return finished_; }  // the EOS action ran
  bool watchdog_armed() const { return watchdog_armed_; }

  // After opening: checks the profile's channels against the device's (mimic::Error naming
  // `profile_file`), sets the device-side rate limits (1.25 times the host's), reads back the
  // positions for the soft start, arms the device's watchdog (watchdog_ms > 0). Returns what it
  // did, for the log.
  std::vector<std::string> open(const std::string& profile_file, int watchdog_ms);

  // The layout of the frames to come (caps). Throws mimic::Error naming the joint and marker the
  // layout lacks.
  void set_layout(const Layout& layout);
  bool has_layout() const { return retarget_.has_value(); }

  struct FrameResult {
    bool sent = false;  // false: the rate cap skipped it, or the failure
    std::optional<ServoFailure> failure;
  };
  // One frame at running time `t` and stream time `stream_time` (seconds; NaN = none): the resume
  // after a flush (positions read back when the servos were freed), the rate cap (max_rate Hz, 0
  // = none), the session's limits, the device. After a failure nothing is sent.
  FrameResult frame(const Frame& f, double t, double stream_time, double max_rate,
                    SafeAction on_error);

  // Holds (or relaxes, where the device can) after a problem; never throws.
  SafeResult make_safe(SafeAction action);
  // The first failure: the servos made safe as `on_error` says, and the error to post ("what
  // (what was done)", detail). nullopt when the drive had failed already.
  std::optional<ServoFailure> fail(SafeAction on_error, const std::string& what,
                                   const std::string& detail);

  // How the way home waits between steps: elapsed() wall seconds since it started, pause(dt)
  // lets dt seconds go by (false: stop going home, e.g. the sink was unlocked).
  struct Pacing {
    std::function<double()> elapsed;
    std::function<bool(double)> pause;
  };
  struct EosResult {
    bool home_timed_out = false;  // held after home_timeout_s: worth a warning
    std::optional<ServoFailure> failure;
  };
  // The end of the stream: home (the session's ramp, at most home_timeout_s, then held), hold or
  // relax. Does nothing after a failure or when it ran already (until a flush).
  EosResult end_of_stream(EosAction action, double home_timeout_s, const Pacing& pacing,
                          SafeAction on_error);

  // A flush started. Nothing happens before the first command or after a failure; on-flush=error
  // is a failure; on-flush=hold holds (after EOS the servos stay as they are) and returns the
  // warning to post, or the failure when the device refused the hold.
  struct FlushResult {
    std::optional<std::string> warning;
    std::optional<ServoFailure> failure;
  };
  FlushResult flush_start(FlushAction action, SafeAction on_error);
  // The flush ended: with on-flush=hold the session resumes at the next timed frame, and a new
  // EOS runs the EOS action again.
  void flush_stop(FlushAction action);

  // A gap of idle_ms without a buffer (gap-timeout gap_ms) while playing: a failure, unless the
  // drive failed or finished already.
  std::optional<ServoFailure> gap(SafeAction on_error, long long idle_ms, unsigned gap_ms);

  // Stopped: without EOS (or after a failure) the servos are made safe as on an error. nullopt
  // when nothing was to be done.
  std::optional<SafeResult> stop(SafeAction on_error);

  // What the session and the driver noticed since the last call.
  std::vector<ServoNotice> take_notices();

  // A command's latency (buffer running time to transfer done, seconds); negative ones are left
  // out (the clock's base time moved).
  void note_latency(double seconds);
  ServoStats stats() const;

 private:
  void pull_notices();

  ServoSession session_;
  std::unique_ptr<ServoPort> port_;
  std::optional<Retargeter> retarget_;
  bool failed_ = false, finished_ = false, watchdog_armed_ = false;
  std::vector<ServoNotice> notices_;
  std::size_t latency_n_ = 0;
  double latency_sum_ = 0, latency_max_ = 0;
};

}  // namespace mimic
