// The servo policy without GStreamer or USB (core/servo_session): calibration both ways, the
// read-back's validation, the soft start, the rate cap, the stream clock's notices, the resume
// after a flush (from the held command, or from positions read back after a relax) and the home
// ramp. servosink's own tests (tests/elements/test_servosink.cpp, tests/hw/test_hw_servosink.cpp)
// check the same on the wire.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "base/error.hpp"
#include "core/servo_session.hpp"

using namespace mimic;

namespace {
constexpr double kNan = std::numeric_limits<double>::quiet_NaN();

// Two joints on a Maestro: 40 units a degree around 6000, one reversed.
const char* kProfile = R"(robot: two
controller: maestro
channels: 6
units: {min: 4000, max: 8000}
safety: {max_step_interval: 0.05, home_velocity: 20}
joints:
  - name: a
    channel: 1
    bone: {from: p, to: q, reference: down}
    calibration: {scale: 40, offset: 6000, direction: 1}
    limits: {min: -40, max: 40, velocity: 90, acceleration: 600}
  - name: b
    channel: 4
    bone: {from: p, to: q, reference: up}
    calibration: {scale: 40, offset: 6000, direction: -1}
    limits: {min: -40, max: 40, velocity: 90, acceleration: 600}
    home: 10
)";

ServoSession session() { return ServoSession(RobotProfile::parse(kProfile, "two.yaml")); }
}  // namespace

TEST(ServoSession, ChannelsRatesAndCalibrationBothWays) {
  const ServoSession s = session();
  EXPECT_EQ(s.channels(), (std::vector<int>{1, 4}));
  const auto r = s.device_rates();
  ASSERT_EQ(r.size(), 2u);
  EXPECT_EQ(r[0].channel, 1);
  EXPECT_DOUBLE_EQ(r[0].units_per_s, 1.25 * 90 * 40);
  EXPECT_DOUBLE_EQ(r[1].units_per_s2, 1.25 * 600 * 40);
  // Read-back: 6400 is +10 degrees on a, -10 on the reversed b; 0 (a Maestro channel that never
  // had a target) is unknown.
  const int units[2] = {6400, 0};
  const auto deg = s.to_degrees(units, false);
  EXPECT_NEAR(deg[0], 10, 1e-12);
  EXPECT_TRUE(std::isnan(deg[1]));
  try {
    s.to_degrees(units, true);
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "the servo on channel 4 reports 0 units, outside 4000..8000");
  }
  const int one[1] = {6400};
  EXPECT_THROW(s.to_degrees(one, true), Error);  // channel 4 missing
}

TEST(ServoSession, SoftStartsFromReadBackAndSendsUnits) {
  ServoSession s = session();
  const int units[2] = {6400, 0};  // a at +10; b unknown: from home (+10 -> 5600 reversed)
  s.set_start_positions(units);
  const double want[2] = {10, 10};
  const auto t = s.frame(want, 0.0);
  ASSERT_TRUE(t);
  EXPECT_EQ(*t, (std::vector<ChannelUnits>{{1, 6400}, {4, 5600}}));
  EXPECT_EQ(s.last(), *t);
  EXPECT_EQ(s.commands(), 1u);
  EXPECT_EQ(s.targets_sent(), 2u);
}

TEST(ServoSession, RateCapSkipsFramesButNotANewTimeLine) {
  ServoSession s = session();
  s.set_max_rate(12);  // every third frame at 30 fps (0.1 s >= 1/12 s > 0.067 s)
  const double want[2] = {0, 10};
  int sent = 0;
  for (int k = 0; k < 30; ++k) sent += bool(s.frame(want, k / 30.0));
  EXPECT_EQ(sent, 10);
  // The time goes back (a new stream without a flush): those frames are not skipped by the cap,
  // so the limiter can take up the new time line; then the cap applies on it.
  for (int k = 0; k < kResumeFrames; ++k) EXPECT_TRUE(s.frame(want, 0.1 + k / 30.0));
  EXPECT_EQ(s.safety().time_event(), TimeEvent::Resumed);
  sent = 0;
  for (int k = kResumeFrames; k < kResumeFrames + 30; ++k)
    sent += bool(s.frame(want, 0.1 + k / 30.0));
  EXPECT_EQ(sent, 10);
}

TEST(ServoSession, ClockFaultsAreNoticedOncePerEpisode) {
  ServoSession s = session();
  const double want[2] = {0, 10};
  double t = 0;
  for (int k = 0; k < 10; ++k) s.frame(want, t += 1 / 30.0);
  EXPECT_TRUE(s.take_notices().empty());
  s.frame(want, t + 36000);  // one frame stamped 10 h ahead
  auto n = s.take_notices();
  ASSERT_EQ(n.size(), 1u);
  EXPECT_NE(n[0].find("jumped ahead from 0.333 s to 36000.333 s"), std::string::npos) << n[0];
  EXPECT_NE(n[0].find("servos held"), std::string::npos) << n[0];
  for (int k = 0; k < 5; ++k) s.frame(want, t += 1 / 30.0);  // the old time runs on
  EXPECT_TRUE(s.take_notices().empty());
  double tb = t;
  for (int k = 0; k < 10; ++k) s.frame(want, tb -= 0.1);  // running backwards: one notice
  n = s.take_notices();
  ASSERT_EQ(n.size(), 1u);
  EXPECT_NE(n[0].find("went back"), std::string::npos) << n[0];
  for (int k = 0; k < kResumeFrames; ++k) s.frame(want, tb += 1 / 30.0);  // a new time line
  n = s.take_notices();
  ASSERT_EQ(n.size(), 1u);
  EXPECT_NE(n[0].find("took up the new time line"), std::string::npos) << n[0];
  for (int k = 0; k < 3; ++k) s.frame(want, kNan);
  n = s.take_notices();
  ASSERT_EQ(n.size(), 1u);
  EXPECT_NE(n[0].find("without a timestamp"), std::string::npos) << n[0];
  EXPECT_GE(s.safety().timing_faults(), 13u);
}

// A flush (on-flush=hold): the next timed frame restarts the clock there, from rest at the held
// command, so the robot never jumps to where the new stream is.
TEST(ServoSession, ResumesAfterAFlushFromTheHeldCommand) {
  ServoSession s = session();
  const double fwd[2] = {30, 10};
  double t = 0;
  for (int k = 0; k < 20; ++k) s.frame(fwd, t += 1 / 30.0);
  s.hold();
  const std::vector<ChannelUnits> held = s.last();
  s.flushed();
  EXPECT_FALSE(s.needs_positions());
  const double back[2] = {-30, 10};
  const auto first = s.frame(back, 0.0);  // the running time restarted at 0
  ASSERT_TRUE(first);
  EXPECT_EQ(*first, held);  // exactly the held command
  int prev = held[0].units;
  for (int k = 1; k < 60; ++k) {
    const auto u = s.frame(back, k / 30.0);
    EXPECT_LE(std::abs(u->at(0).units - prev), 90 * 40 / 30.0 + 1);
    prev = u->at(0).units;
  }
  EXPECT_LT(prev, 6000);  // it went over to the other side
}

// After a relax the servos' positions are unknown: the resume needs them read back, and refuses
// to guess.
TEST(ServoSession, ResumeAfterARelaxNeedsValidPositions) {
  ServoSession s = session();
  const double want[2] = {20, 10};
  for (int k = 0; k < 5; ++k) s.frame(want, k / 30.0);
  s.set_relaxed(true);
  s.flushed();
  EXPECT_TRUE(s.needs_positions());
  EXPECT_THROW(s.frame(want, 0.0), Error);
  try {
    s.resume(std::nullopt, 0.0);
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "the servos were freed and the device cannot report where they are");
  }
  EXPECT_THROW(s.resume(std::vector<int>{6000, 9000}, 0.0), Error);
  s.resume(std::vector<int>{5200, 6000}, 0.0);  // a at -20, b at 0
  EXPECT_FALSE(s.relaxed());
  const auto u = s.frame(want, 1 / 30.0);
  ASSERT_TRUE(u);
  EXPECT_NEAR(u->at(0).units, 5200, 600 * 40 / 900.0 + 1);  // from rest at -20
}

// The way home at EOS: home_velocity, stepped every home_step_seconds() of stream time.
TEST(ServoSession, HomeRampKeepsToHomeVelocity) {
  ServoSession s = session();
  const int units[2] = {7200, 6000};  // a at +30, b at 0
  s.set_start_positions(units);
  EXPECT_DOUBLE_EQ(s.home_step_seconds(), 0.02);
  int prev_a = 7200, prev_b = 6000;
  int steps = 0;
  while (!s.at_home() && steps < 1000) {
    const auto u = s.home_step();
    EXPECT_LE(std::abs(u[0].units - prev_a), 20 * 40 * 0.02 + 1);
    EXPECT_LE(std::abs(u[1].units - prev_b), 20 * 40 * 0.02 + 1);
    prev_a = u[0].units, prev_b = u[1].units;
    ++steps;
  }
  EXPECT_TRUE(s.at_home());
  EXPECT_EQ(prev_a, 6000);
  EXPECT_EQ(prev_b, 5600);                 // b's home: +10 degrees, reversed
  EXPECT_GT(steps, 30 / 20.0 / 0.02 - 5);  // 30 degrees at 20 degrees/s: about 1.5 s
}
