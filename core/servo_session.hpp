// The servo policy between a marker stream and a controller, with no GStreamer and no USB: a
// robot profile's calibration (degrees <-> device units), the safety limiter, the soft start from
// read-back positions (validated), the stream clock's faults (each reported once), the resume
// after a flush, the rate cap and the way home. servosink keeps only the GStreamer side (events,
// messages, the device, wall-clock waits). See docs/robots.md, "Safety semantics".
#pragma once

#include <cstddef>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "core/retarget.hpp"
#include "core/servo_safety.hpp"

namespace mimic {

struct ChannelUnits {
  int channel = 0;
  int units = 0;  // the device's own units
  bool operator==(const ChannelUnits&) const = default;
};

// Device-side rate limits for a channel, in device units per second and per second squared.
struct ChannelRate {
  int channel = 0;
  double units_per_s = 0, units_per_s2 = 0;
};

class ServoSession {
 public:
  // Throws mimic::Error when the profile's limits or safety options are out of bounds.
  explicit ServoSession(RobotProfile profile);

  const RobotProfile& profile() const { return profile_; }
  const ServoSafety& safety() const { return safety_; }
  std::vector<int> channels() const;
  // The profile's velocity and acceleration limits in device units, times `margin` (the device's
  // own limits sit a little above the host's, a second line of defence).
  std::vector<ChannelRate> device_rates(double margin = 1.25) const;

  // Read-back positions (device units, one per joint, in profile order) -> degrees. A value
  // outside the profile's units (a Maestro channel that never had a target reports 0) is
  // unknown (NaN); with `strict`, it throws mimic::Error naming the channel instead.
  std::vector<double> to_degrees(std::span<const int> units, bool strict) const;
  // The soft start's positions (NaN = unknown, started at home), read back at open.
  void set_start_positions(std::span<const int> units);

  // At most `hz` commands per second of stream time (0 = every frame).
  void set_max_rate(double hz) { max_rate_ = hz; }

  // One frame: the joint angles wanted (degrees, NaN = none, from Retargeter::angles) at stream
  // time `t` (seconds; NaN = no timestamp). Returns the targets to send, or nullopt when the rate
  // cap skips the frame. The first frame soft-starts from the read-back positions. Throws
  // mimic::Error when a resume after a flush needs positions first (see resume()).
  std::optional<std::vector<ChannelUnits>> frame(std::span<const double> desired, double t);
  // What the stream clock did that the user should hear of (a frame far ahead, time running
  // backwards, frames without a time, a new time line taken up), once per episode.
  std::vector<std::string> take_notices();

  // The last targets commanded (what a hold keeps).
  const std::vector<ChannelUnits>& last() const { return last_; }
  // Stop: the limiter's target becomes the present command, at rest.
  void hold() { safety_.hold(); }
  // The servos were freed: where they are is unknown until read back.
  void set_relaxed(bool r) { relaxed_ = r; }
  bool relaxed() const { return relaxed_; }

  // A flush ended (FLUSH_STOP): the running time restarts, so at the next timed frame the limiter
  // restarts its clock there, from rest at the held command, or, after the servos were freed,
  // from positions read back then.
  void flushed();
  // True when that resume needs the device's positions: pass them to resume() before the frame.
  bool needs_positions() const { return resync_ && relaxed_; }
  // Resume from positions read back (nullopt: the device cannot tell). Throws mimic::Error,
  // naming the channel, when they are missing or not valid; the servos stay as they are.
  void resume(const std::optional<std::vector<int>>& units, double t);

  // The way home (on EOS): one step of home_step_seconds() of stream time. Every joint's speed is
  // at most the profile's home_velocity, except that a joint moving faster when the ramp starts
  // first brakes to it at its acceleration limit.
  double home_step_seconds() const;
  std::vector<ChannelUnits> home_step();
  bool at_home() const { return safety_.at_home(0.05); }

  std::size_t commands() const { return commands_; }
  std::size_t targets_sent() const { return targets_; }

 private:
  std::vector<ChannelUnits> to_targets(std::span<const double> degrees) const;
  void note_time(double t);

  RobotProfile profile_;
  ServoSafety safety_;
  std::vector<double> start_;  // degrees, NaN = unknown
  std::vector<ChannelUnits> last_;
  double max_rate_ = 0;
  double last_t_ = -1e300;  // stream time of the last command (the rate cap, the home ramp)
  bool relaxed_ = false;
  bool resync_ = false;
  TimeEvent reported_ = TimeEvent::Normal;  // the fault last reported
  double prev_t_ = 0;                       // the limiter's clock before this frame
  std::vector<std::string> notices_;
  std::size_t commands_ = 0, targets_ = 0;
};

}  // namespace mimic
