// servosink's run of a robot without GStreamer or USB (core/servo_drive, core/idle_watch): opening
// (channel check, device-side rates, the soft start's read-back, the watchdog), frames through
// retargeting and the limiter to the device, what is done after a problem and said about it, the
// first failure only, a flush (error, hold, after EOS, a refused hold), the resume after a relax,
// the way home (paced, timed out, stopped), a gap, a stop without EOS, the latency statistics, and
// the gap watch's thread. servosink's own tests check the same through GStreamer and on the wire.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <limits>
#include <memory>
#include <stdexcept>
#include <thread>

#include "base/error.hpp"
#include "core/idle_watch.hpp"
#include "core/servo_drive.hpp"

using namespace mimic;

namespace {
constexpr double kNan = std::numeric_limits<double>::quiet_NaN();

// One joint on channel 3 of a Maestro: 40 units a degree around 6000, home at 0.
const char* kArm = R"(robot: arm
controller: maestro
channels: 6
units: {min: 4000, max: 8000}
safety: {max_step_interval: 0.05, home_velocity: 20}
joints:
  - name: elbow
    channel: 3
    bone: {from: p, to: q, reference: down}
    calibration: {scale: 40, offset: 6000, direction: 1}
    limits: {min: -40, max: 40, velocity: 90, acceleration: 600}
)";

// What the drive did to the device, and what the device does back.
struct Wire {
  int channels = 6;
  std::vector<ChannelRate> rates;
  std::vector<std::vector<ChannelUnits>> sent;
  std::vector<double> times;  // the stream time of each
  std::vector<std::vector<ChannelUnits>> holds;
  int relaxes = 0;
  std::optional<std::vector<int>> positions;
  bool can_relax = true, has_watchdog = true;
  bool fail_send = false, fail_hold = false;
  std::vector<std::string> notices;
};

class FakePort final : public ServoPort {
 public:
  explicit FakePort(Wire& w) : w_(w) {}
  std::string model() const override { return "fake"; }
  int channels() const override { return w_.channels; }
  void configure(const std::vector<ChannelRate>& r) override { w_.rates = r; }
  void set_targets(const std::vector<ChannelUnits>& t, double stream_time) override {
    if (w_.fail_send) throw std::runtime_error("unplugged");
    w_.sent.push_back(t);
    w_.times.push_back(stream_time);
  }
  std::optional<std::vector<int>> read_positions(const std::vector<int>&) override {
    return w_.positions;
  }
  bool arm_watchdog(int) override { return w_.has_watchdog; }
  bool relax(const std::vector<int>&) override {
    if (w_.can_relax) ++w_.relaxes;
    return w_.can_relax;
  }
  void hold(const std::vector<ChannelUnits>& c) override {
    if (w_.fail_hold) throw std::runtime_error("no reply");
    w_.holds.push_back(c);
  }
  std::vector<std::string> take_notices() override { return std::exchange(w_.notices, {}); }

 private:
  Wire& w_;
};

ServoDrive drive(Wire& w) {
  ServoDrive d(ServoSession(RobotProfile::parse(kArm, "arm.yaml")), std::make_unique<FakePort>(w));
  d.open("arm.yaml", 500);
  d.set_layout(Layout({"p", "q"}, 2));
  return d;
}

// The bone p -> q pointing straight down, its reference: 0 degrees, 6000 units.
Frame straight() {
  Frame f(2);
  f.markers[0] = Marker::at(100, 100);
  f.markers[1] = Marker::at(100, 150);
  return f;
}

// The way home paced by a fake clock: each pause lets dt go by.
struct FakeClock {
  double now = 0;
  int pauses = 0;
  ServoDrive::Pacing pacing() {
    return {[this] { return now; },
            [this](double dt) {
              now += dt;
              ++pauses;
              return true;
            }};
  }
};
}  // namespace

TEST(ServoDrive, OpenChecksChannelsSetsRatesAndArmsTheWatchdog) {
  Wire w;
  w.channels = 3;  // the profile uses channel 3: a 3-channel device has 0..2
  ServoDrive small(ServoSession(RobotProfile::parse(kArm, "arm.yaml")),
                   std::make_unique<FakePort>(w));
  try {
    small.open("arm.yaml", 500);
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "profile arm.yaml uses channel 3 but fake has 3");
  }
  w.channels = 6;
  ServoDrive d(ServoSession(RobotProfile::parse(kArm, "arm.yaml")), std::make_unique<FakePort>(w));
  const auto log = d.open("arm.yaml", 250);
  ASSERT_EQ(w.rates.size(), 1u);
  EXPECT_EQ(w.rates[0].channel, 3);
  EXPECT_DOUBLE_EQ(w.rates[0].units_per_s, 1.25 * 90 * 40);
  EXPECT_DOUBLE_EQ(w.rates[0].units_per_s2, 1.25 * 600 * 40);
  EXPECT_EQ(log, (std::vector<std::string>{"fake cannot report positions: starting from home",
                                           "device watchdog armed: 250 ms"}));
  EXPECT_TRUE(d.watchdog_armed());
  w.has_watchdog = false;
  w.positions = std::vector<int>{7200};
  ServoDrive n(ServoSession(RobotProfile::parse(kArm, "arm.yaml")), std::make_unique<FakePort>(w));
  EXPECT_EQ(n.open("arm.yaml", 250),
            (std::vector<std::string>{
                "read back the present positions for a soft start",
                "fake has no watchdog: the host holds or frees the servos itself"}));
  EXPECT_FALSE(n.watchdog_armed());
}

TEST(ServoDrive, FramesGoThroughRetargetingToTheDeviceWithTheRateCap) {
  Wire w;
  ServoDrive d = drive(w);
  for (int k = 0; k < 30; ++k) {
    const double t = k / 30.0;
    const auto r = d.frame(straight(), t, t, 12, SafeAction::hold);  // at most 12 a second
    EXPECT_FALSE(r.failure);
    EXPECT_EQ(r.sent, k % 3 == 0) << k;  // every third frame: 0.1 s >= 1/12 s > 0.067 s
  }
  ASSERT_EQ(w.sent.size(), 10u);
  for (const auto& s : w.sent) EXPECT_EQ(s, (std::vector<ChannelUnits>{{3, 6000}}));
  const ServoStats st = d.stats();
  EXPECT_EQ(st.commands, 10u);
  EXPECT_EQ(st.targets, 10u);
}

TEST(ServoDrive, MakesSafeAndSaysHow) {
  Wire w;
  ServoDrive d = drive(w);
  d.frame(straight(), 0, 0, 0, SafeAction::hold);
  EXPECT_EQ(d.make_safe(SafeAction::hold).done, "servos held");
  ASSERT_EQ(w.holds.size(), 1u);
  EXPECT_EQ(w.holds[0], (std::vector<ChannelUnits>{{3, 6000}}));
  w.can_relax = false;
  EXPECT_EQ(d.make_safe(SafeAction::relax).done, "servos held: the device cannot free them");
  w.can_relax = true;
  EXPECT_EQ(d.make_safe(SafeAction::relax).done, "servos relaxed");
  EXPECT_EQ(w.relaxes, 1);
  // Holding relaxed servos would drive them back from wherever they sagged.
  EXPECT_EQ(d.make_safe(SafeAction::hold).done, "servos left relaxed");
  EXPECT_EQ(w.holds.size(), 2u);

  Wire v;
  v.fail_hold = true;
  ServoDrive e = drive(v);  // watchdog armed
  e.frame(straight(), 0, 0, 0, SafeAction::hold);
  const SafeResult r = e.make_safe(SafeAction::hold);
  EXPECT_FALSE(r.taken);
  EXPECT_EQ(r.done, "the device did not take the safe command: its watchdog stops the servos");
  EXPECT_EQ(r.problem, "no reply");
}

TEST(ServoDrive, TheFirstFailureIsReportedAndNothingIsSentAfterIt) {
  Wire w;
  ServoDrive d = drive(w);
  d.frame(straight(), 0, 0, 0, SafeAction::hold);
  w.fail_send = true;
  const auto r = d.frame(straight(), 0.1, 0.1, 0, SafeAction::hold);
  EXPECT_FALSE(r.sent);
  ASSERT_TRUE(r.failure);
  EXPECT_EQ(r.failure->message, "servo device failed: unplugged (servos held)");
  EXPECT_EQ(r.failure->detail, "unplugged");
  EXPECT_TRUE(d.failed());
  EXPECT_EQ(w.holds.size(), 1u);
  w.fail_send = false;
  const auto after = d.frame(straight(), 0.2, 0.2, 0, SafeAction::hold);
  EXPECT_FALSE(after.sent);
  EXPECT_FALSE(after.failure);  // reported once
  EXPECT_EQ(w.sent.size(), 1u);
  EXPECT_FALSE(d.fail(SafeAction::hold, "again", ""));
  EXPECT_FALSE(d.gap(SafeAction::hold, 900, 500));
  EXPECT_FALSE(d.stop(SafeAction::hold));
}

TEST(ServoDrive, FlushErrorHoldAfterEosAndARefusedHold) {
  {
    Wire w;
    ServoDrive d = drive(w);
    // Before the first command a flush moved nothing.
    EXPECT_FALSE(d.flush_start(FlushAction::error, SafeAction::hold).failure);
    d.frame(straight(), 0, 0, 0, SafeAction::hold);
    const auto r = d.flush_start(FlushAction::error, SafeAction::relax);
    ASSERT_TRUE(r.failure);
    EXPECT_EQ(r.failure->message,
              "flush (a seek) while driving the robot (on-flush=error) (servos relaxed)");
  }
  {
    Wire w;
    ServoDrive d = drive(w);
    d.frame(straight(), 0, 0, 0, SafeAction::hold);
    auto r = d.flush_start(FlushAction::hold, SafeAction::hold);
    EXPECT_FALSE(r.failure);
    EXPECT_EQ(r.warning, "flush (a seek): servos held; resuming slew limited from there");
    d.flush_stop(FlushAction::hold);
    EXPECT_TRUE(d.frame(straight(), 0, 0, 0, SafeAction::hold).sent);  // resumed at time 0
    FakeClock c;
    EXPECT_FALSE(d.end_of_stream(EosAction::hold, 10, c.pacing(), SafeAction::hold).failure);
    EXPECT_TRUE(d.finished());
    r = d.flush_start(FlushAction::hold, SafeAction::hold);
    EXPECT_EQ(r.warning, "flush (a seek): servos left as at EOS; resuming slew limited from there");
    d.flush_stop(FlushAction::hold);
    EXPECT_FALSE(d.finished());  // a new stream: its EOS runs the EOS action again
  }
  {
    Wire w;
    w.has_watchdog = false;
    ServoDrive d = drive(w);
    d.frame(straight(), 0, 0, 0, SafeAction::hold);
    w.fail_hold = true;
    const auto r = d.flush_start(FlushAction::hold, SafeAction::hold);
    EXPECT_FALSE(r.warning);
    ASSERT_TRUE(r.failure);
    EXPECT_EQ(r.failure->message,
              "flush (a seek): the device did not take the safe command: servos left at their "
              "last, in-limit command");
    EXPECT_EQ(r.failure->detail, "on-flush=hold, but the device refused the hold: no reply");
    EXPECT_TRUE(d.failed());
  }
}

// Relaxed at EOS, flushed, played again: the servos' positions are needed, and a device that
// cannot tell them is a failure, not a guess.
TEST(ServoDrive, ResumeAfterARelaxReadsThePositionsBackOrFails) {
  for (const bool can_tell : {false, true}) {
    Wire w;
    ServoDrive d = drive(w);
    d.frame(straight(), 0, 0, 0, SafeAction::hold);
    FakeClock c;
    d.end_of_stream(EosAction::relax, 10, c.pacing(), SafeAction::hold);
    EXPECT_EQ(w.relaxes, 1);
    d.flush_start(FlushAction::hold, SafeAction::hold);
    d.flush_stop(FlushAction::hold);
    if (can_tell) w.positions = std::vector<int>{6000};
    const auto r = d.frame(straight(), 0, 0, 0, SafeAction::hold);
    if (can_tell) {
      EXPECT_FALSE(r.failure);
      EXPECT_TRUE(r.sent);
      EXPECT_EQ(w.sent.back(), (std::vector<ChannelUnits>{{3, 6000}}));
    } else {
      ASSERT_TRUE(r.failure);
      EXPECT_EQ(r.failure->message,
                "cannot resume after the flush: the servos were freed and the device cannot "
                "report where they are (servos left relaxed)");
      EXPECT_EQ(r.failure->detail, "restart the pipeline with the robot at home (fake)");
    }
  }
}

// Read back at +30 degrees at open, one frame (the limiter starts there, at rest), then EOS.
TEST(ServoDrive, GoesHomePacedAndHoldsWhenItTakesTooLong) {
  const auto at_30 = [](Wire& w) {
    w.positions = std::vector<int>{7200};
    ServoDrive d = drive(w);
    d.frame(straight(), 0, 0, 0, SafeAction::hold);
    return d;
  };
  Wire w;
  ServoDrive d = at_30(w);
  ASSERT_EQ(w.sent.size(), 1u);
  EXPECT_GT(w.sent[0][0].units, 7100);  // a soft start: from where the servo was
  FakeClock c;
  EXPECT_FALSE(d.end_of_stream(EosAction::home, 10, c.pacing(), SafeAction::hold).home_timed_out);
  EXPECT_TRUE(d.finished());
  EXPECT_EQ(w.sent.back(), (std::vector<ChannelUnits>{{3, 6000}}));
  EXPECT_EQ(c.pauses + 1, int(w.sent.size()));
  EXPECT_NEAR(c.now, 30 / 20.0, 0.15);  // 30 degrees at home_velocity 20 degrees/s
  // Each step is home_step_seconds() of stream time after the one before (the log's times).
  for (std::size_t i = 1; i < w.times.size(); ++i)
    EXPECT_NEAR(w.times[i] - w.times[i - 1], d.session().home_step_seconds(), 1e-9) << i;
  // Once is enough: a second EOS (no flush between) does nothing.
  EXPECT_FALSE(d.end_of_stream(EosAction::home, 10, c.pacing(), SafeAction::hold).failure);
  EXPECT_EQ(c.pauses + 1, int(w.sent.size()));

  Wire v;
  ServoDrive slow = at_30(v);
  FakeClock c2;
  const auto r = slow.end_of_stream(EosAction::home, 0.5, c2.pacing(), SafeAction::hold);
  EXPECT_TRUE(r.home_timed_out);
  EXPECT_FALSE(r.failure);
  EXPECT_NEAR(c2.now, 0.5, 0.05);
  ASSERT_EQ(v.holds.size(), 1u);
  EXPECT_GT(v.holds[0][0].units, 6000 + 200);  // held on the way, well short of home
  EXPECT_EQ(v.holds[0], v.sent.back());

  Wire u;
  ServoDrive stopped = at_30(u);
  const ServoDrive::Pacing unlocked{[] { return 0.0; }, [](double) { return false; }};
  EXPECT_FALSE(stopped.end_of_stream(EosAction::home, 10, unlocked, SafeAction::hold).failure);
  EXPECT_EQ(u.sent.size(), 2u);  // one step, then the sink was unlocked
  EXPECT_TRUE(stopped.finished());

  Wire x;
  ServoDrive broken = at_30(x);
  x.fail_send = true;
  FakeClock c3;
  const auto b = broken.end_of_stream(EosAction::home, 10, c3.pacing(), SafeAction::hold);
  ASSERT_TRUE(b.failure);
  EXPECT_EQ(b.failure->message, "at EOS: unplugged (servos held)");
  EXPECT_FALSE(broken.finished());
}

TEST(ServoDrive, AGapAndAStopWithoutEosMakeTheServosSafe) {
  Wire w;
  ServoDrive d = drive(w);
  d.frame(straight(), 0, 0, 0, SafeAction::hold);
  const auto g = d.gap(SafeAction::relax, 620, 500);
  ASSERT_TRUE(g);
  EXPECT_EQ(g->message, "no marker buffer for 620 ms (gap-timeout 500 ms) (servos relaxed)");
  EXPECT_EQ(g->detail, "a gap in the stream: the upstream element stalled or stopped");

  Wire v;
  ServoDrive e = drive(v);
  e.frame(straight(), 0, 0, 0, SafeAction::hold);
  const auto s = e.stop(SafeAction::hold);
  ASSERT_TRUE(s);
  EXPECT_EQ(s->done, "servos held");
  FakeClock c;
  e.end_of_stream(EosAction::hold, 10, c.pacing(), SafeAction::hold);
  EXPECT_FALSE(e.stop(SafeAction::hold));  // after EOS the servos stay as the EOS action left them
  EXPECT_FALSE(e.gap(SafeAction::hold, 900, 500));
}

TEST(ServoDrive, NoticesSayWhoNoticedAndLatencyIsAveraged) {
  Wire w;
  ServoDrive d = drive(w);
  for (int k = 0; k < 5; ++k) d.frame(straight(), k / 30.0, k / 30.0, 0, SafeAction::hold);
  EXPECT_TRUE(d.take_notices().empty());
  w.notices.push_back("bus watchdog tripped: cleared");
  for (int k = 0; k < 3; ++k) d.frame(straight(), kNan, kNan, 0, SafeAction::hold);  // no time
  const auto n = d.take_notices();
  ASSERT_EQ(n.size(), 2u);
  EXPECT_EQ(n[0].from, ServoNotice::From::timing);
  EXPECT_NE(n[0].text.find("without a timestamp"), std::string::npos) << n[0].text;
  EXPECT_EQ(n[1].from, ServoNotice::From::device);
  EXPECT_EQ(n[1].text, "bus watchdog tripped: cleared");
  EXPECT_TRUE(d.take_notices().empty());
  d.note_latency(0.010);
  d.note_latency(0.030);
  d.note_latency(-0.5);  // the clock's base time moved: left out
  const ServoStats s = d.stats();
  EXPECT_EQ(s.latency_samples, 2u);
  EXPECT_DOUBLE_EQ(s.latency_mean, 0.020);
  EXPECT_DOUBLE_EQ(s.latency_max, 0.030);
  EXPECT_GE(s.timing_faults, 1u);
}

// The gap watch: quiet while inactive, while touched and with timeout 0; idle past the timeout
// while active, it calls on_idle with how long it was idle; stop() returns at once.
TEST(IdleWatch, CallsOnIdleOnlyWhenActiveAndIdlePastTheTimeout) {
  IdleWatch watch;
  std::atomic<unsigned> timeout{60};
  std::atomic<int> calls{0};
  std::atomic<long long> idle{0};
  watch.start([&] { return timeout.load(); },
              [&](long long ms, unsigned) {
                idle = ms;
                ++calls;
              });
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  EXPECT_EQ(calls.load(), 0);  // not active
  watch.set_active(true);
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(5);
  while (calls.load() == 0 && std::chrono::steady_clock::now() < until)
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  ASSERT_GT(calls.load(), 0);
  EXPECT_GE(idle.load(), 60);
  watch.set_active(false);
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  const int before = calls.load();
  timeout = 0;  // never
  watch.set_active(true);
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  EXPECT_LE(calls.load(), before + 1);  // at most the period that was running when it changed
  const auto t0 = std::chrono::steady_clock::now();
  watch.stop();
  EXPECT_FALSE(watch.running());
  EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(1));
}

TEST(IdleWatch, TouchKeepsItQuiet) {
  IdleWatch watch;
  std::atomic<int> calls{0};
  watch.start([] { return 400u; }, [&](long long, unsigned) { ++calls; });
  watch.set_active(true);
  for (int k = 0; k < 60; ++k) {  // 300 ms of activity every 5 ms
    watch.touch();
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  EXPECT_EQ(calls.load(), 0);
  watch.stop();
}
