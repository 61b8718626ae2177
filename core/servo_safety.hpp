// The safety core between whatever arrives and what a servo is told: a pure limiter in joint
// space (degrees), no I/O. Per joint it clamps the target to the position limits, limits each
// step to v_max*dt and each change of velocity to a_max*dt (ros2_control joint_limits style),
// holds the last safe target on NaN, inf, missing markers and unconfirmed jumps, ramps home, and
// starts softly from a read-back position. Its clock is the stream's: a frame whose time runs
// backwards, jumps far ahead or is missing holds the joints (at rest) instead of freezing them or
// letting them leap, and the limiter resumes from rest. See docs/robots.md, "Safety semantics".
#pragma once

#include <cstddef>
#include <limits>
#include <span>
#include <vector>

namespace mimic {

struct JointLimits {
  double min = -90.0;             // degrees
  double max = 90.0;              // degrees
  double max_velocity = 90.0;     // degrees per second, > 0
  double max_acceleration = 360;  // degrees per second squared, > 0
  double home = 0.0;              // degrees, inside [min, max]
};

struct SafetyOptions {
  // The longest time one step may use: after a longer pause a step still moves at most
  // v_max * max_step_dt, and the joint restarts from rest.
  double max_step_dt = 0.05;
  // A target further than this from the last accepted one (degrees) is a jump: it is held off
  // until `jump_confirm` consecutive inputs agree with it (within the threshold). inf disables.
  double jump_threshold = std::numeric_limits<double>::infinity();
  int jump_confirm = 3;
  // Going home moves at most this fast (degrees per second), nor faster than a joint's own
  // limit; a joint already moving faster first slows down to it within its acceleration limit.
  double home_velocity = 30.0;
  // A frame more than this far ahead of the limiter's clock (seconds) is off the time line (see
  // TimeEvent::FarAhead).
  double max_time_jump = 1.0;
};

// Upper bounds of the timing fields (robot profiles refuse larger values): one command step may
// cover at most 0.1 s (after a longer pause the joint restarts from rest, so the first step after
// a gap stays small); rates past these are no servo's.
inline constexpr double kMaxStepDtLimit = 0.1;             // s
inline constexpr double kMaxVelocityLimit = 1000.0;        // degrees / s
inline constexpr double kMaxAccelerationLimit = 100000.0;  // degrees / s^2
inline constexpr double kMaxTimeJumpLimit = 10.0;          // s
inline constexpr int kMaxJumpConfirm = 100;                // frames

// What a step's time did to the limiter's clock.
enum class TimeEvent {
  Normal,     // it advanced (by at most max_time_jump): the joints moved
  Duplicate,  // equal, or earlier by no more than max_step_dt (jitter): no motion, velocity kept
  NoTime,     // no time (NaN): no motion, the joints brought to rest
  Backwards,  // earlier by more than max_step_dt: no motion, at rest, off the time line
  FarAhead,   // later by more than max_time_jump: no motion, at rest, off the time line
  Resumed,    // kResumeFrames frames in a row agreed on a new time line: the clock moved there
              // (no motion in this step; the next moves from rest)
};
// Frames that must agree (each later than the one before by at most max_time_jump) before the
// limiter takes up a new time line after a jump back or ahead.
inline constexpr int kResumeFrames = 3;

class ServoSafety {
 public:
  // Throws mimic::Error on inconsistent limits (min > max, home outside, non-positive rates).
  ServoSafety(std::vector<JointLimits> limits, SafetyOptions options = {});

  std::size_t joints() const { return limits_.size(); }
  const std::vector<JointLimits>& limits() const { return limits_; }
  const SafetyOptions& options() const { return options_; }

  // Soft start at time t from positions read back from the device (degrees; NaN or a missing
  // entry = unknown, taken as home). Positions outside the limits are clamped into them.
  void start(std::span<const double> present, double t);
  bool started() const { return started_; }

  // One step at time t toward `desired` (degrees, one per joint; NaN/inf = no valid target,
  // a shorter span = the rest missing). Returns the commanded positions, always inside the limits
  // and slew limited. A time that does not advance (see TimeEvent) gives no motion; what it was
  // is in time_event().
  std::span<const double> step(std::span<const double> desired, double t);
  // One step toward home: speed at most options().home_velocity, except that a joint moving
  // faster when it starts brakes to it at its acceleration limit (|v| <= max(home_velocity,
  // |v_start| - acceleration x elapsed)).
  std::span<const double> step_home(double t);
  // True when every joint is within `tolerance` degrees of home and at rest.
  bool at_home(double tolerance = 0.5) const;
  // Stops: the target becomes the present command (no further motion).
  void hold();

  TimeEvent time_event() const { return event_; }
  double clock() const { return t_; }  // the last time the limiter accepted

  std::span<const double> position() const { return position_; }
  std::span<const double> velocity() const { return velocity_; }
  // Counters for diagnostics.
  std::size_t invalid_inputs() const { return invalid_; }
  std::size_t rejected_jumps() const { return jumps_; }
  std::size_t limit_stops() const { return limit_stops_; }
  std::size_t timing_faults() const { return timing_faults_; }  // NoTime, Backwards, FarAhead

 private:
  double advance(double t);  // effective dt; sets event_
  void move(std::size_t i, double goal, double vcap, double dt);

  std::vector<JointLimits> limits_;
  SafetyOptions options_;
  bool started_ = false;
  double t_ = 0.0;
  std::vector<double> position_, velocity_, target_;
  std::vector<double> pending_;  // a jump being confirmed
  std::vector<int> pending_count_;
  std::vector<bool> have_target_;
  std::size_t invalid_ = 0, jumps_ = 0, limit_stops_ = 0, timing_faults_ = 0;
  TimeEvent event_ = TimeEvent::Normal;
  double candidate_t_ = 0.0;  // the last frame off the time line
  int candidate_count_ = 0;   // how many in a row agree with it
};

}  // namespace mimic
