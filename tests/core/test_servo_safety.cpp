// The safety limiter: unit tests and a randomised property test (deterministic seed) that no
// output ever leaves a position limit or exceeds a velocity or acceleration limit, whatever the
// input: NaN, inf, huge jumps, dropped frames, time going backwards, dt = 0, long pauses.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include "base/error.hpp"
#include "core/servo_safety.hpp"

using namespace mimic;

namespace {
constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kNan = std::numeric_limits<double>::quiet_NaN();

JointLimits joint(double min, double max, double v, double a, double home = 0) {
  JointLimits l;
  l.min = min, l.max = max, l.max_velocity = v, l.max_acceleration = a, l.home = home;
  return l;
}
}  // namespace

TEST(ServoSafety, RefusesBadLimits) {
  EXPECT_THROW(ServoSafety({joint(10, -10, 1, 1)}), Error);
  EXPECT_THROW(ServoSafety({joint(-10, 10, 0, 1)}), Error);
  EXPECT_THROW(ServoSafety({joint(-10, 10, 1, -1)}), Error);
  EXPECT_THROW(ServoSafety({joint(-10, 10, 1, 1, 20)}), Error);
  EXPECT_THROW(ServoSafety({joint(-10, kInf, 1, 1)}), Error);
}

TEST(ServoSafety, ClampsAndRampsWithinVelocity) {
  ServoSafety s({joint(-45, 45, 90, 1e5)});
  s.start(std::vector<double>{0.0}, 0.0);
  double t = 0;
  for (int k = 0; k < 100; ++k) {
    t += 0.01;
    const double before = s.position()[0];
    const double p = s.step(std::vector<double>{1000.0}, t)[0];
    EXPECT_LE(p - before, 90 * 0.01 + 1e-9);
    EXPECT_LE(p, 45.0);
  }
  EXPECT_DOUBLE_EQ(s.position()[0], 45.0);  // reached the clamped target, not 1000
}

TEST(ServoSafety, HoldsLastSafeValueOnInvalidInput) {
  ServoSafety s({joint(-90, 90, 1000, 1e5)});
  s.start(std::vector<double>{0.0}, 0.0);
  s.step(std::vector<double>{10.0}, 0.02);
  for (int k = 0; k < 20; ++k) s.step(std::vector<double>{10.0}, 0.04 + 0.02 * k);
  EXPECT_NEAR(s.position()[0], 10.0, 1e-9);
  s.step(std::vector<double>{kNan}, 1.0);
  s.step(std::vector<double>{kInf}, 1.02);
  s.step(std::vector<double>{-kInf}, 1.04);
  s.step(std::vector<double>{}, 1.06);  // a dropped marker: the joint is missing
  EXPECT_NEAR(s.position()[0], 10.0, 1e-9);
  EXPECT_EQ(s.invalid_inputs(), 4u);
}

TEST(ServoSafety, JumpsNeedConfirming) {
  SafetyOptions o;
  o.jump_threshold = 20;
  o.jump_confirm = 3;
  ServoSafety s({joint(-90, 90, 1000, 1e5)}, o);
  s.start(std::vector<double>{0.0}, 0.0);
  double t = 0;
  auto step = [&](double d) { return s.step(std::vector<double>{d}, t += 0.01)[0]; };
  for (int k = 0; k < 5; ++k) step(0);
  // A one-frame spike (a mis-tracked marker) never moves the joint.
  EXPECT_NEAR(step(80), 0, 1e-9);
  EXPECT_NEAR(step(0), 0, 1e-9);
  // A real move that persists is accepted on its third frame.
  step(70);
  step(71);
  EXPECT_NEAR(s.position()[0], 0, 1e-9);
  for (int k = 0; k < 20; ++k) step(72);
  EXPECT_NEAR(s.position()[0], 72, 1e-6);
}

TEST(ServoSafety, SoftStartFromReadBackAndHomeRamp) {
  SafetyOptions o;
  o.home_velocity = 20;
  ServoSafety s({joint(-30, 30, 100, 1000, 5), joint(-30, 30, 100, 1000, 0)}, o);
  // Joint 0 read back outside its limits: clamped; joint 1 unknown: taken as home.
  s.start(std::vector<double>{50.0, kNan}, 0.0);
  EXPECT_DOUBLE_EQ(s.position()[0], 30.0);
  EXPECT_DOUBLE_EQ(s.position()[1], 0.0);
  double t = 0;
  double prev = s.position()[0];
  for (int k = 0; k < 400 && !s.at_home(1e-6); ++k) {
    s.step_home(t += 0.01);
    EXPECT_LE(std::abs(s.position()[0] - prev), 20 * 0.01 + 1e-9);  // home velocity
    prev = s.position()[0];
  }
  EXPECT_TRUE(s.at_home(1e-6));
  EXPECT_NEAR(s.position()[0], 5, 1e-6);
}

TEST(ServoSafety, TimeThatDoesNotAdvanceGivesNoMotion) {
  ServoSafety s({joint(-90, 90, 100, 1e4)});
  s.start(std::vector<double>{0.0}, 1.0);
  EXPECT_EQ(s.step(std::vector<double>{50.0}, 1.0)[0], 0.0);  // dt = 0
  EXPECT_EQ(s.time_event(), TimeEvent::Duplicate);
  EXPECT_EQ(s.step(std::vector<double>{50.0}, 0.5)[0], 0.0);  // backwards
  EXPECT_EQ(s.time_event(), TimeEvent::Backwards);
  EXPECT_EQ(s.step(std::vector<double>{50.0}, kNan)[0], 0.0);  // no time
  EXPECT_EQ(s.time_event(), TimeEvent::NoTime);
  EXPECT_GT(s.step(std::vector<double>{50.0}, 1.01)[0], 0.0);
  EXPECT_EQ(s.time_event(), TimeEvent::Normal);
  EXPECT_EQ(s.timing_faults(), 2u);
}

namespace {
// A joint running at its top speed toward +80 at 30 fps, from stream time 0.
ServoSafety running(double& t, double v = 90, double a = 300) {
  ServoSafety s({joint(-90, 90, v, a)});
  s.start(std::vector<double>{-80.0}, 0.0);
  t = 0;
  for (int k = 0; k < 30; ++k) s.step(std::vector<double>{80.0}, t += 1 / 30.0);
  return s;
}
}  // namespace

// Issue 17: after 30 frames whose time ran backwards the limiter resumed at the velocity it had
// before (36 degrees/s here, from a servo that stood still for a second: an instant acceleration
// past the limit). Now the joint is held at rest and resumes from rest.
TEST(ServoSafety, TimeRunningBackwardsHoldsThenResumesFromRest) {
  double t;
  ServoSafety s = running(t);
  ASSERT_GT(s.velocity()[0], 80);  // moving fast
  const double held = s.position()[0];
  double tb = t;
  for (int k = 0; k < 30; ++k) {
    EXPECT_EQ(s.step(std::vector<double>{80.0}, tb -= 1 / 30.0)[0], held);
    if (k >= 2) {
      EXPECT_NE(s.time_event(), TimeEvent::Normal);  // (the first could pass as jitter)
    }
  }
  EXPECT_EQ(s.velocity()[0], 0.0);
  // The old time runs on: the first step starts from rest, within a * dt.
  const double dt = 1 / 30.0;
  const double p = s.step(std::vector<double>{80.0}, t + dt)[0];
  EXPECT_LE((p - held) / dt, 300 * dt + 1e-9);
  EXPECT_GT(s.timing_faults(), 25u);
}

// Issue 17: one buffer stamped 10 h ahead froze the robot for the rest of the stream (the clock
// jumped there and every later frame was "in the past"), without a word. Now the frame is held
// off the time line and the stream goes on.
TEST(ServoSafety, AFrameFarAheadIsAnOutlierNotAFreeze) {
  double t;
  ServoSafety s = running(t, 30, 1000);
  const double before = s.position()[0];
  EXPECT_EQ(s.step(std::vector<double>{80.0}, t + 36000)[0], before);
  EXPECT_EQ(s.time_event(), TimeEvent::FarAhead);
  EXPECT_EQ(s.velocity()[0], 0.0);
  for (int k = 0; k < 30; ++k) s.step(std::vector<double>{80.0}, t += 1 / 30.0);
  EXPECT_EQ(s.time_event(), TimeEvent::Normal);
  EXPECT_GT(s.position()[0], before + 10);  // it kept moving
  EXPECT_EQ(s.timing_faults(), 1u);
}

// A stream that really moves to a new time (a new segment without a flush): after
// kResumeFrames agreeing frames the limiter takes it up and moves on from rest.
TEST(ServoSafety, ANewTimeLineIsTakenUpAfterFramesAgree) {
  for (double jump : {-100.0, +3600.0}) {
    double t;
    ServoSafety s = running(t);
    const double held = s.position()[0];
    double tn = t + jump;
    for (int k = 0; k < kResumeFrames; ++k)
      EXPECT_EQ(s.step(std::vector<double>{80.0}, tn += 1 / 30.0)[0], held) << jump;
    EXPECT_EQ(s.time_event(), TimeEvent::Resumed) << jump;
    EXPECT_DOUBLE_EQ(s.clock(), tn);
    const double p = s.step(std::vector<double>{80.0}, tn += 1 / 30.0)[0];
    EXPECT_EQ(s.time_event(), TimeEvent::Normal);
    EXPECT_GT(p, held);
    EXPECT_LE((p - held) * 30, 300 / 30.0 + 1e-9) << jump;  // from rest
  }
}

TEST(ServoSafety, FramesWithoutTimeHoldAtRest) {
  double t;
  ServoSafety s = running(t);
  const double held = s.position()[0];
  for (int k = 0; k < 10; ++k) EXPECT_EQ(s.step(std::vector<double>{80.0}, kNan)[0], held);
  EXPECT_EQ(s.velocity()[0], 0.0);
  const double p = s.step(std::vector<double>{80.0}, t += 1 / 30.0)[0];
  EXPECT_LE((p - held) * 30, 300 / 30.0 + 1e-9);
}

// Issue 17: max_step_interval had no upper bound; with 1e300 a 10 h gap let one command cover
// the whole way (40 degrees in one step). The interval is now at most kMaxStepDtLimit, so the
// first step after any gap starts from rest and stays small.
TEST(ServoSafety, StepIntervalIsBoundedSoAGapNeverBecomesAJump) {
  SafetyOptions o;
  o.max_step_dt = 1e300;
  EXPECT_THROW(ServoSafety({joint(-90, 90, 120, 700)}, o), Error);
  o.max_step_dt = kMaxStepDtLimit + 1e-9;
  EXPECT_THROW(ServoSafety({joint(-90, 90, 120, 700)}, o), Error);
  o.max_step_dt = kMaxStepDtLimit;
  o.max_time_jump = kMaxTimeJumpLimit;
  EXPECT_THROW(ServoSafety({joint(-90, 90, 1e300, 700)}, o), Error);
  EXPECT_THROW(ServoSafety({joint(-90, 90, 120, 1e300)}, o), Error);
  ServoSafety s({joint(-90, 90, 120, 700)}, o);
  s.start(std::vector<double>{0.0}, 0.0);
  for (int k = 0; k < 10; ++k) s.step(std::vector<double>{40.0}, k * 0.01);
  const double before = s.position()[0];
  // 10 h later (a resumed time line, or a pause): at most a * dt^2 from rest.
  double t = 36000;
  for (int k = 0; k < kResumeFrames + 1; ++k) s.step(std::vector<double>{40.0}, t += 0.033);
  EXPECT_LE(std::abs(s.position()[0] - before), 700 * kMaxStepDtLimit * kMaxStepDtLimit + 1e-9);
}

// Issue 17: the home ramp reached 2.9x home_velocity while braking, against docs that promised
// "no more than home_velocity". What it obeys, now stated exactly: every step's speed is at most
// max(home_velocity, |v at the start| - acceleration x elapsed): a joint moving faster first
// brakes to home_velocity at its acceleration limit, then keeps to it; from rest, never above it.
TEST(ServoSafety, HomeRampObeysHomeVelocityAfterBraking) {
  for (double a : {700.0, 2000.0, 5000.0}) {
    SafetyOptions o;
    o.home_velocity = 30;
    ServoSafety s({joint(-85, 85, 150, a)}, o);
    s.start(std::vector<double>{-80.0}, 0.0);
    double t = 0;
    for (int k = 0; k < 12; ++k) s.step(std::vector<double>{80.0}, t += 1 / 30.0);
    const double v0 = std::abs(s.velocity()[0]);
    ASSERT_GT(v0, 100);
    const double t0 = t;
    double prev = s.position()[0];
    bool braked = false;
    for (int k = 0; k < 2000 && !s.at_home(1e-6); ++k) {
      s.step_home(t += 0.02);
      const double v = std::abs(s.position()[0] - prev) / 0.02;
      prev = s.position()[0];
      const double envelope = std::max(30.0, v0 - a * (t - t0));
      EXPECT_LE(v, envelope * (1 + 1e-9) + 1e-9) << "a " << a << " t " << t - t0;
      if (envelope == 30.0) braked = true;
      if (braked) {
        EXPECT_LE(v, 30 * (1 + 1e-9) + 1e-9);
      }
    }
    EXPECT_TRUE(s.at_home(1e-6));
  }
  // From rest: never above home_velocity.
  SafetyOptions o;
  o.home_velocity = 25;
  ServoSafety s({joint(-85, 85, 150, 5000)}, o);
  s.start(std::vector<double>{70.0}, 0.0);
  double t = 0, prev = 70;
  for (int k = 0; k < 2000 && !s.at_home(1e-6); ++k) {
    s.step_home(t += 0.02);
    EXPECT_LE(std::abs(s.position()[0] - prev) / 0.02, 25 * (1 + 1e-9) + 1e-9);
    prev = s.position()[0];
  }
}

// The property: whatever arrives, what leaves is inside every limit.
TEST(ServoSafety, RandomisedInputsNeverBreakALimit) {
  std::mt19937_64 rng(20261212);
  std::uniform_real_distribution<double> u(0, 1);
  std::size_t steps = 0, accel_checked = 0, limit_stops = 0;
  for (int trial = 0; trial < 60; ++trial) {
    const std::size_t n = 1 + rng() % 6;
    std::vector<JointLimits> lim;
    for (std::size_t i = 0; i < n; ++i) {
      const double lo = -10 - 170 * u(rng), hi = 10 + 170 * u(rng);
      lim.push_back(joint(lo, hi, 5 + 500 * u(rng), 10 + 5000 * u(rng), lo + (hi - lo) * u(rng)));
    }
    SafetyOptions o;
    o.max_step_dt = 0.01 + (kMaxStepDtLimit - 0.01) * u(rng);
    o.jump_threshold = u(rng) < 0.5 ? kInf : 5 + 100 * u(rng);
    o.jump_confirm = 1 + int(rng() % 4);
    o.home_velocity = 1 + 100 * u(rng);
    std::vector<double> start(n);
    for (double& x : start) x = u(rng) < 0.2 ? kNan : (u(rng) - 0.5) * 800;  // maybe out of range
    o.max_time_jump = o.max_step_dt + 2 * u(rng);
    ServoSafety s(lim, o);
    double t = (u(rng) - 0.5) * 10, t_last = t, cand_t = 0;
    int cand_n = 0;
    s.start(start, t);
    std::vector<double> prev_p(s.position().begin(), s.position().end());
    std::vector<double> prev_v(n, 0.0);
    bool rested = false;  // brought to rest since the last motion
    for (int k = 0; k < 3000; ++k) {
      // Time: mostly forward, sometimes equal, backwards, NaN or a long pause.
      const double r = u(rng);
      if (r < 0.80)
        t += 0.0005 + 0.03 * u(rng);
      else if (r < 0.85)
        t += 0;
      else if (r < 0.90)
        t -= 0.5 * u(rng);
      else if (r < 0.93)
        t += 1 + 5 * u(rng);
      const double tk = r > 0.99 ? kNan : t;
      // The clock, as docs/robots.md states it (an independent model of ServoSafety's): forward
      // by at most max_time_jump moves; equal or a little back (<= max_step_dt) moves nothing,
      // velocity kept; no time, far back or far ahead moves nothing and brings the joints to
      // rest; kResumeFrames agreeing frames off the time line move the clock there.
      double dt = 0;
      bool at_rest = false;
      if (!std::isfinite(tk)) {
        at_rest = true;
      } else if (tk > t_last && tk - t_last <= o.max_time_jump) {
        dt = tk - t_last;
        t_last = tk;
        cand_n = 0;
      } else if (tk <= t_last && tk >= t_last - o.max_step_dt) {
        // jitter
      } else {
        at_rest = true;
        cand_n = cand_n > 0 && tk > cand_t && tk - cand_t <= o.max_time_jump ? cand_n + 1 : 1;
        cand_t = tk;
        if (cand_n >= kResumeFrames) t_last = tk, cand_n = 0;
      }
      const bool paused = dt > o.max_step_dt;
      const double dte = std::min(dt, o.max_step_dt);
      // Input: smooth, huge, NaN, inf, jumps, dropped joints.
      std::vector<double> d(u(rng) < 0.05 ? rng() % n : n);
      for (std::size_t i = 0; i < d.size(); ++i) {
        const double q = u(rng);
        d[i] = q < 0.05   ? kNan
               : q < 0.08 ? (u(rng) < 0.5 ? kInf : -kInf)
               : q < 0.12 ? (u(rng) - 0.5) * 1e300
               : q < 0.30 ? (u(rng) - 0.5) * 2000
                          : 60 * std::sin(t * (1 + i)) + 5 * u(rng);
      }
      const std::size_t stops_before = s.limit_stops();
      const bool home = u(rng) < 0.1;
      const bool hold = u(rng) < 0.01;
      if (hold) s.hold();
      std::span<const double> p = home ? s.step_home(tk) : s.step(d, tk);
      ++steps;
      const bool stopped = s.limit_stops() != stops_before;
      limit_stops += stopped;
      for (std::size_t i = 0; i < n; ++i) {
        ASSERT_TRUE(std::isfinite(p[i]));
        ASSERT_GE(p[i], lim[i].min) << "trial " << trial << " step " << k;
        ASSERT_LE(p[i], lim[i].max) << "trial " << trial << " step " << k;
        const double dp = std::abs(p[i] - prev_p[i]);
        ASSERT_LE(dp, lim[i].max_velocity * dte + 1e-9) << "trial " << trial << " step " << k;
        if (dte > 0) {
          const double v = (p[i] - prev_p[i]) / dte;
          // After a pause or a hold the joint restarts from rest.
          const double v0 = paused || hold || rested ? 0.0 : prev_v[i];
          // Going home never speeds up beyond the home velocity (it slows into it).
          if (home) {
            ASSERT_LE(std::abs(v), std::max(o.home_velocity, std::abs(v0)) * (1 + 1e-9) + 1e-9);
          }
          if (!stopped) {
            ASSERT_LE(std::abs(v - v0), lim[i].max_acceleration * dte * (1 + 1e-9) + 1e-9)
                << "trial " << trial << " step " << k << " joint " << i;
            ++accel_checked;
          }
          prev_v[i] = v;
        }
      }
      if ((hold || at_rest) && dte == 0) std::fill(prev_v.begin(), prev_v.end(), 0.0);
      rested = dte == 0 && (rested || hold || at_rest);
      prev_p.assign(p.begin(), p.end());
    }
  }
  EXPECT_GT(steps, 100000u);
  EXPECT_GT(accel_checked, steps / 2);
  // Hitting a position limit (the only case where acceleration yields) stays rare.
  EXPECT_LT(limit_stops, steps / 100) << limit_stops << " of " << steps;
}
