#include "core/servo_safety.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "base/error.hpp"
#include "base/numbers.hpp"

namespace mimic {

ServoSafety::ServoSafety(std::vector<JointLimits> limits, SafetyOptions options)
    : limits_(std::move(limits)), options_(options) {
  for (std::size_t i = 0; i < limits_.size(); ++i) {
    const JointLimits& l = limits_[i];
    const std::string j = "joint " + std::to_string(i) + ": ";
    if (!std::isfinite(l.min) || !std::isfinite(l.max) || l.min > l.max)
      throw Error(j + "position limits must be finite with min <= max");
    if (!(l.max_velocity > 0) || !(l.max_velocity <= kMaxVelocityLimit))
      throw Error(j + "max velocity must be in (0, " + general_text(kMaxVelocityLimit) + "]");
    if (!(l.max_acceleration > 0) || !(l.max_acceleration <= kMaxAccelerationLimit))
      throw Error(j + "max acceleration must be in (0, " + general_text(kMaxAccelerationLimit) +
                  "]");
    if (!(l.home >= l.min && l.home <= l.max)) throw Error(j + "home is outside the limits");
  }
  if (!(options_.max_step_dt > 0) || !(options_.max_step_dt <= kMaxStepDtLimit))
    throw Error("safety: max step interval must be in (0, " + general_text(kMaxStepDtLimit) +
                "] s");
  if (!(options_.home_velocity > 0) || !(options_.home_velocity <= kMaxVelocityLimit))
    throw Error("safety: home velocity must be in (0, " + general_text(kMaxVelocityLimit) +
                "] degrees/s");
  if (!(options_.max_time_jump >= options_.max_step_dt) ||
      !(options_.max_time_jump <= kMaxTimeJumpLimit))
    throw Error("safety: max time jump must be in [max step interval, " +
                general_text(kMaxTimeJumpLimit) + "] s");
  if (options_.jump_confirm < 1) options_.jump_confirm = 1;
  const std::size_t n = limits_.size();
  position_.assign(n, 0.0);
  velocity_.assign(n, 0.0);
  target_.assign(n, 0.0);
  pending_.assign(n, 0.0);
  pending_count_.assign(n, 0);
  have_target_.assign(n, false);
}

void ServoSafety::start(std::span<const double> present, double t) {
  for (std::size_t i = 0; i < limits_.size(); ++i) {
    const JointLimits& l = limits_[i];
    const double p = i < present.size() && std::isfinite(present[i]) ? present[i] : l.home;
    position_[i] = std::clamp(p, l.min, l.max);
    velocity_[i] = 0.0;
    target_[i] = position_[i];
    have_target_[i] = false;
    pending_count_[i] = 0;
  }
  t_ = std::isfinite(t) ? t : 0.0;
  started_ = true;
  candidate_count_ = 0;
  event_ = TimeEvent::Normal;
}

double ServoSafety::advance(double t) {
  if (!started_) start({}, t);
  auto rest = [&] { std::fill(velocity_.begin(), velocity_.end(), 0.0); };
  if (!std::isfinite(t)) {
    // No time: nothing moves, so the joints come to rest.
    event_ = TimeEvent::NoTime;
    ++timing_faults_;
    rest();
    return 0.0;
  }
  const bool on_line = t > t_ && t - t_ <= options_.max_time_jump;
  if (!on_line && t <= t_ && t >= t_ - options_.max_step_dt) {
    event_ = TimeEvent::Duplicate;  // the same time, or a little jitter back
    return 0.0;
  }
  if (!on_line) {
    // Off the time line (far back, or far ahead): hold, at rest. If the next frames agree on the
    // new time, take it up; if they come back to the old one, this frame was an outlier.
    if (candidate_count_ > 0 && t > candidate_t_ && t - candidate_t_ <= options_.max_time_jump)
      ++candidate_count_;
    else
      candidate_count_ = 1;
    candidate_t_ = t;
    ++timing_faults_;
    rest();
    if (candidate_count_ >= kResumeFrames) {
      t_ = t;
      candidate_count_ = 0;
      event_ = TimeEvent::Resumed;
    } else {
      event_ = t < t_ ? TimeEvent::Backwards : TimeEvent::FarAhead;
    }
    return 0.0;
  }
  event_ = TimeEvent::Normal;
  candidate_count_ = 0;
  double dt = t - t_;
  t_ = t;
  if (dt > options_.max_step_dt) {
    // A pause: the servo sat at its last command, so it restarts from rest.
    std::fill(velocity_.begin(), velocity_.end(), 0.0);
    dt = options_.max_step_dt;
  }
  return dt;
}

void ServoSafety::move(std::size_t i, double goal, double vcap, double dt) {
  const JointLimits& l = limits_[i];
  const double a = l.max_acceleration;
  const double g = std::clamp(goal, l.min, l.max);
  const double p = position_[i], v0 = velocity_[i];
  const double e = g - p;
  const double d = std::abs(e);
  // The fastest speed from which decelerating by a*dt per step of dt still stops within d.
  const double ad = a * dt;
  const double brake = ad * (std::sqrt(0.25 + 2.0 * d / (ad * dt)) - 0.5);
  double vdes = std::min({vcap, l.max_velocity, brake, d / dt});
  vdes = e < 0 ? -vdes : vdes;
  double v = std::clamp(vdes, v0 - ad, v0 + ad);
  v = std::clamp(v, -l.max_velocity, l.max_velocity);
  double np = p + v * dt;
  if (np < l.min || np > l.max) {
    // Position limits win over the acceleration limit.
    np = std::clamp(np, l.min, l.max);
    v = (np - p) / dt;
    ++limit_stops_;
  }
  position_[i] = np;
  velocity_[i] = v;
}

std::span<const double> ServoSafety::step(std::span<const double> desired, double t) {
  const double dt = advance(t);
  for (std::size_t i = 0; i < limits_.size(); ++i) {
    const double d = i < desired.size() ? desired[i] : std::numeric_limits<double>::quiet_NaN();
    if (!std::isfinite(d)) {
      ++invalid_;
    } else if (!have_target_[i]) {
      target_[i] = d;
      have_target_[i] = true;
    } else if (std::abs(d - target_[i]) <= options_.jump_threshold) {
      target_[i] = d;
      pending_count_[i] = 0;
    } else {
      // A jump: accept it only once confirmed by consecutive agreeing inputs.
      if (pending_count_[i] > 0 && std::abs(d - pending_[i]) <= options_.jump_threshold)
        ++pending_count_[i];
      else
        pending_count_[i] = 1;
      pending_[i] = d;
      if (pending_count_[i] >= options_.jump_confirm) {
        target_[i] = d;
        pending_count_[i] = 0;
      } else {
        ++jumps_;
      }
    }
    if (dt > 0) move(i, target_[i], limits_[i].max_velocity, dt);
  }
  return position_;
}

std::span<const double> ServoSafety::step_home(double t) {
  const double dt = advance(t);
  for (std::size_t i = 0; i < limits_.size(); ++i) {
    target_[i] = limits_[i].home;
    have_target_[i] = true;
    pending_count_[i] = 0;
    if (dt > 0) move(i, limits_[i].home, options_.home_velocity, dt);
  }
  return position_;
}

bool ServoSafety::at_home(double tolerance) const {
  for (std::size_t i = 0; i < limits_.size(); ++i)
    if (std::abs(position_[i] - limits_[i].home) > tolerance || std::abs(velocity_[i]) > 1e-9)
      return false;
  return true;
}

void ServoSafety::hold() {
  for (std::size_t i = 0; i < limits_.size(); ++i) {
    target_[i] = position_[i];
    velocity_[i] = 0.0;
    pending_count_[i] = 0;
  }
}

}  // namespace mimic
