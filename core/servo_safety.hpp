// The safety core between whatever arrives and what a servo is told: a pure limiter in joint
// space (degrees), no I/O. Per joint it clamps the target to the position limits, limits each
// step to v_max*dt and each change of velocity to a_max*dt (ros2_control joint_limits style),
// holds the last safe target on NaN, inf, missing markers and unconfirmed jumps, ramps home, and
// starts softly from a read-back position. See docs/robots.md, "Safety semantics".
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
};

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
  // and slew limited. A time that does not advance (dt <= 0, NaN) gives no motion.
  std::span<const double> step(std::span<const double> desired, double t);
  // One step toward home, at most options().home_velocity.
  std::span<const double> step_home(double t);
  // True when every joint is within `tolerance` degrees of home and at rest.
  bool at_home(double tolerance = 0.5) const;
  // Stops: the target becomes the present command (no further motion).
  void hold();

  std::span<const double> position() const { return position_; }
  std::span<const double> velocity() const { return velocity_; }
  // Counters for diagnostics.
  std::size_t invalid_inputs() const { return invalid_; }
  std::size_t rejected_jumps() const { return jumps_; }
  std::size_t limit_stops() const { return limit_stops_; }

 private:
  double advance(double t);  // effective dt
  void move(std::size_t i, double goal, double vcap, double dt);

  std::vector<JointLimits> limits_;
  SafetyOptions options_;
  bool started_ = false;
  double t_ = 0.0;
  std::vector<double> position_, velocity_, target_;
  std::vector<double> pending_;  // a jump being confirmed
  std::vector<int> pending_count_;
  std::vector<bool> have_target_;
  std::size_t invalid_ = 0, jumps_ = 0, limit_stops_ = 0;
};

}  // namespace mimic
