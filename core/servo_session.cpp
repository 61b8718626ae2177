#include "core/servo_session.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

#include "base/error.hpp"
#include "base/numbers.hpp"

namespace mimic {

namespace {
constexpr double kNoTime = -1e300;

std::string seconds(double t) { return fixed_text(t, 3) + " s"; }
}  // namespace

ServoSession::ServoSession(RobotProfile profile)
    : profile_(std::move(profile)),
      safety_(profile_.limits(), profile_.safety),
      start_(profile_.joints.size(), std::numeric_limits<double>::quiet_NaN()) {}

std::vector<int> ServoSession::channels() const {
  std::vector<int> c;
  for (const JointProfile& j : profile_.joints) c.push_back(j.channel);
  return c;
}

std::vector<ChannelRate> ServoSession::device_rates(double margin) const {
  std::vector<ChannelRate> r;
  for (const JointProfile& j : profile_.joints)
    r.push_back({j.channel, margin * j.limits.max_velocity * j.calibration.scale,
                 margin * j.limits.max_acceleration * j.calibration.scale});
  return r;
}

std::vector<double> ServoSession::to_degrees(std::span<const int> units, bool strict) const {
  std::vector<double> deg(profile_.joints.size(), std::numeric_limits<double>::quiet_NaN());
  for (std::size_t j = 0; j < deg.size(); ++j) {
    const bool have = j < units.size();
    const double u = have ? units[j] : 0;
    if (have && u >= profile_.unit_min && u <= profile_.unit_max) {
      deg[j] = profile_.to_degrees(j, u);
    } else if (strict) {
      const std::string range =
          general_text(profile_.unit_min) + ".." + general_text(profile_.unit_max);
      throw Error("the servo on channel " + std::to_string(profile_.joints[j].channel) +
                  (have ? " reports " + std::to_string(int(u)) + " units, outside " + range
                        : " reports no position"));
    }
  }
  return deg;
}

void ServoSession::set_start_positions(std::span<const int> units) {
  start_ = to_degrees(units, false);
}

std::vector<ChannelUnits> ServoSession::to_targets(std::span<const double> deg) const {
  std::vector<ChannelUnits> t;
  for (std::size_t j = 0; j < profile_.joints.size(); ++j)
    t.push_back({profile_.joints[j].channel, profile_.to_units(j, deg[j])});
  return t;
}

std::optional<std::vector<ChannelUnits>> ServoSession::frame(std::span<const double> desired,
                                                             double t) {
  if (resync_ && std::isfinite(t)) {
    if (relaxed_) throw Error("the servos were freed: their positions are needed to resume");
    resync_ = false;
    last_t_ = kNoTime;
    if (safety_.started()) {
      const std::vector<double> held(safety_.position().begin(), safety_.position().end());
      safety_.start(held, t);
    }
  }
  if (max_rate_ > 0 && std::isfinite(t) && t >= last_t_ && t - last_t_ < 1.0 / max_rate_)
    return std::nullopt;
  if (!safety_.started()) safety_.start(start_, std::isfinite(t) ? t : 0.0);
  prev_t_ = safety_.clock();
  const std::span<const double> out = safety_.step(desired, t);
  note_time(t);
  const TimeEvent e = safety_.time_event();
  if (e == TimeEvent::Normal || e == TimeEvent::Resumed) last_t_ = t;
  if (e == TimeEvent::Duplicate) last_t_ = std::max(last_t_, t);
  last_ = to_targets(out);
  ++commands_;
  targets_ += last_.size();
  return last_;
}

void ServoSession::note_time(double t) {
  const TimeEvent e = safety_.time_event();
  const std::string held =
      ": servos held, at rest; they resume from rest when the time runs on from " +
      seconds(prev_t_) + ", or on the new time once " + std::to_string(kResumeFrames) +
      " frames in a row agree";
  switch (e) {
    case TimeEvent::Normal:
      reported_ = TimeEvent::Normal;
      return;
    case TimeEvent::Duplicate:
      return;
    case TimeEvent::NoTime:
      if (reported_ != e) notices_.push_back("a frame without a timestamp" + held);
      break;
    case TimeEvent::Backwards:
      if (reported_ != e)
        notices_.push_back("the frame time went back from " + seconds(prev_t_) + " to " +
                           seconds(t) + held);
      break;
    case TimeEvent::FarAhead:
      if (reported_ != e)
        notices_.push_back("the frame time jumped ahead from " + seconds(prev_t_) + " to " +
                           seconds(t) + " (more than max_time_jump, " +
                           seconds(profile_.safety.max_time_jump) + ")" + held);
      break;
    case TimeEvent::Resumed:
      notices_.push_back("the frame time: took up the new time line at " + seconds(t) +
                         "; servos resume from rest");
      reported_ = TimeEvent::Normal;
      return;
  }
  reported_ = e;
}

std::vector<std::string> ServoSession::take_notices() {
  std::vector<std::string> n;
  n.swap(notices_);
  return n;
}

void ServoSession::flushed() {
  if (safety_.started()) resync_ = true;
}

void ServoSession::resume(const std::optional<std::vector<int>>& units, double t) {
  if (!units) throw Error("the servos were freed and the device cannot report where they are");
  const std::vector<double> present = to_degrees(*units, true);
  safety_.start(present, t);
  relaxed_ = false;
  resync_ = false;
  last_t_ = kNoTime;
}

double ServoSession::home_step_seconds() const {
  return std::min(0.02, profile_.safety.max_step_dt);
}

std::vector<ChannelUnits> ServoSession::home_step() {
  if (!safety_.started()) safety_.start(start_, last_t_ > kNoTime ? last_t_ : 0.0);
  const std::span<const double> out = safety_.step_home(safety_.clock() + home_step_seconds());
  last_ = to_targets(out);
  ++commands_;
  targets_ += last_.size();
  return last_;
}

}  // namespace mimic
