// servosink driving an emulated Maestro (umockdev, unmodified libusb): soft start from the
// read-back position, the serial-timeout watchdog armed, device-side speed/acceleration, and
// faults mid-stream (STALL, a hung device, unplugging) each ending in an element error within
// the set timeout, with every command that reached the device inside the limits. Then the
// element on the emulated RCB-1, ICS, RCB-4 and Dynamixel buses and the Maestro's Command Port,
// each answering as its references say (emulated_boards.hpp).
#include <gst/check/gstharness.h>
#include <gst/gst.h>
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <fstream>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "core/retarget.hpp"
#include "elements/elements.hpp"
#include "elements/streams.hpp"
#include "emulated_boards.hpp"

using namespace mimic;
using namespace mimic::test;

namespace {
// The gap watchdog runs on wall-clock time: on a loaded machine the harness can stall past the
// default 500 ms between two pushes, so tests that are not about gaps switch it off.
std::string no_gap_unless_set(const std::string& extra) {
  return extra.find("gap-timeout") == std::string::npos ? " gap-timeout=0" : "";
}
// Tests that check a timeout's value set timeout=40; the others get room for a loaded machine
// (the emulated device answers from a thread of the test process).
std::string transfer_timeout(const std::string& extra) {
  return (" " + extra).find(" timeout=") == std::string::npos ? " timeout=200" : "";
}
}  // namespace

namespace {

const char* kProfile = R"(robot: test3
controller: maestro
channels: 6
units: {min: 3968, max: 8000}
safety: {max_step_interval: 0.05, home_velocity: 400}
joints:
  - name: r_shoulder
    channel: 1
    bone: {from: neck, to: r_elbow, reference: down}
    calibration: {scale: 44.444, offset: 6000, direction: 1}
    limits: {min: -40, max: 40, velocity: 120, acceleration: 2000}
  - name: head
    channel: 0
    bone: {from: neck, to: head, reference: up}
    calibration: {scale: 44.444, offset: 6000, direction: 1}
    limits: {min: -30, max: 30, velocity: 90, acceleration: 2000}
)";

std::string write_profile(const std::string& name, const std::string& text) {
  const char* t = std::getenv("MIMIC_TEST_TMP");
  const std::string d = std::string(t ? t : "/tmp") + "/hw_servosink";
  g_mkdir_with_parents(d.c_str(), 0755);
  const std::string p = d + "/" + name;
  std::ofstream(p) << text;
  return p;
}

std::string profile_path() { return write_profile("maestro3.yaml", kProfile); }

Frame pose(double t, double shoulder_deg) {
  const Layout l(humanoid_marker_names(), 2);
  Frame f(l.size());
  for (std::size_t k = 0; k < l.size(); ++k) f.markers[k] = Marker::at(50, 50 + double(k));
  const double a = shoulder_deg * M_PI / 180;
  f.markers[1] = Marker::at(50, 20);                                        // neck
  f.markers[0] = Marker::at(50, 10);                                        // head, straight up
  f.markers[2] = Marker::at(50 - 15 * std::sin(a), 20 + 15 * std::cos(a));  // r_elbow
  f.time = t;
  return f;
}

// A servosink under GstHarness with a bus of its own, fed humanoid marker frames at 30 fps. The
// rig that holds the emulated device calls close() in its destructor, before the emulator goes.
struct SinkHarness {
  GstHarness* h = nullptr;
  GstBus* gbus = nullptr;
  // `options`: everything after "servosink " but the gap watch (off unless set).
  void open(const std::string& options) {
    static bool once = [] {
      gst_init(nullptr, nullptr);
      return GST_ELEMENT_REGISTER(servosink, nullptr);
    }();
    (void)once;
    const std::string d = "servosink " + options + no_gap_unless_set(options);
    h = gst_harness_new_parse(d.c_str());
    gbus = gst_bus_new();
    gst_element_set_bus(h->element, gbus);
    gst_harness_set_src_caps(h, gst::markers_caps(Layout(humanoid_marker_names(), 2), 30, 1));
  }
  void close() {
    if (h) gst_harness_teardown(h);
    h = nullptr;
    if (gbus) gst_object_unref(gbus);
    gbus = nullptr;
  }
  GstFlowReturn push(const Frame& f) {
    GstBuffer* b = gst::frame_to_buffer(Layout(humanoid_marker_names(), 2), f);
    GST_BUFFER_PTS(b) = GstClockTime(f.time * GST_SECOND);
    return gst_harness_push(h, b);
  }
  std::string error() {
    GstMessage* m = gst_bus_timed_pop_filtered(gbus, 2 * GST_SECOND, GST_MESSAGE_ERROR);
    if (!m) return "";
    GError* e = nullptr;
    gst_message_parse_error(m, &e, nullptr);
    std::string text = e->message;
    g_error_free(e);
    gst_message_unref(m);
    return text;
  }
  // The next warning on the bus ("" when none within `wait`), with its domain and code.
  std::string warning(GstClockTime wait = 0, GQuark* domain = nullptr, int* code = nullptr) {
    GstMessage* m = gst_bus_timed_pop_filtered(gbus, wait, GST_MESSAGE_WARNING);
    if (!m) return "";
    GError* e = nullptr;
    gst_message_parse_warning(m, &e, nullptr);
    std::string text = e->message;
    if (domain) *domain = e->domain;
    if (code) *code = e->code;
    g_error_free(e);
    gst_message_unref(m);
    return text;
  }
};

struct Rig : SinkHarness {
  UsbEmulator emu;
  std::shared_ptr<MaestroModel> model = std::make_shared<MaestroModel>(0x0089, 6, "00012345");
  Rig() { emu.add(model, 2); }
  ~Rig() { close(); }
  void start(const std::string& extra) {
    open("name=servo device=maestro sync=false" + transfer_timeout(extra) + " profile=\"" +
         profile_path() + "\" " + extra);
  }
  std::vector<std::vector<int>> history() {
    std::lock_guard<std::mutex> l(emu.mutex());
    return model->history;
  }
  // Every target that reached the device is inside the profile's limits.
  void expect_all_within_limits() {
    const RobotProfile p = RobotProfile::parse(kProfile);
    for (const auto& hv : history()) {
      for (std::size_t j = 0; j < p.joints.size(); ++j) {
        if (p.joints[j].channel != hv[0]) continue;
        EXPECT_GE(hv[1], p.to_units(j, p.joints[j].limits.min));
        EXPECT_LE(hv[1], p.to_units(j, p.joints[j].limits.max));
      }
    }
  }
};

using Clock = std::chrono::steady_clock;

// A servosink on its own with a bus, taken READY -> PAUSED (start: the device is opened):
// whether that worked, and the first message of `type` (text, debug detail) it posted.
struct Started {
  bool ok = false;
  std::string text, detail;
};
Started start_alone(const std::vector<std::pair<const char*, std::string>>& properties,
                    GstMessageType type) {
  gst_init(nullptr, nullptr);
  GST_ELEMENT_REGISTER(servosink, nullptr);
  GstElement* e = gst_element_factory_make("servosink", nullptr);
  GstBus* bus = gst_bus_new();
  gst_element_set_bus(e, bus);
  for (const auto& [name, value] : properties)
    gst_util_set_object_arg(G_OBJECT(e), name, value.c_str());
  Started r;
  r.ok = gst_element_set_state(e, GST_STATE_PAUSED) != GST_STATE_CHANGE_FAILURE;
  if (GstMessage* m = gst_bus_pop_filtered(bus, type)) {
    GError* err = nullptr;
    gchar* dbg = nullptr;
    if (type == GST_MESSAGE_ERROR)
      gst_message_parse_error(m, &err, &dbg);
    else
      gst_message_parse_warning(m, &err, &dbg);
    r.text = err->message;
    r.detail = dbg ? dbg : "";
    g_error_free(err);
    g_free(dbg);
    gst_message_unref(m);
  }
  gst_element_set_state(e, GST_STATE_NULL);
  gst_object_unref(e);
  gst_object_unref(bus);
  return r;
}

}  // namespace

TEST(ServoSinkMaestro, SoftStartFromReadBackAndWatchdog) {
  Rig rig;
  {
    std::lock_guard<std::mutex> l(rig.emu.mutex());
    rig.model->position[1] = 7000;  // r_shoulder at 22.5 degrees
    rig.model->position[0] = 6000;
  }
  rig.start("watchdog=300 on-eos=home");
  {
    std::lock_guard<std::mutex> l(rig.emu.mutex());
    EXPECT_EQ(rig.model->serial_timeout(), 30);  // 300 ms in 10 ms units
    EXPECT_GT(rig.model->speed[1], 0);           // device-side limits configured
    EXPECT_GT(rig.model->accel[1], 0);
  }
  for (int k = 0; k < 40; ++k) ASSERT_EQ(rig.push(pose(k / 30.0, 0.0)), GST_FLOW_OK);
  const auto h = rig.history();
  // At least one SET_TARGET per frame (it restarts the watchdog); unchanged targets are not resent.
  ASSERT_GE(h.size(), 40u);
  ASSERT_LT(h.size(), 80u);
  // The first command starts from where the servo was (7000), not from home (6000).
  EXPECT_EQ(h[0][0], 1);
  EXPECT_NEAR(h[0][1], 7000, 120 * 44.444 * 0.05 + 1);
  EXPECT_GT(h[0][1], 6700);
  // ... and it ramps towards the target (0 degrees = 6000).
  int last = 0;
  for (const auto& x : h)
    if (x[0] == 1) last = x[1];
  EXPECT_NEAR(last, 6000, 2);
  gst_harness_push_event(rig.h, gst_event_new_eos());
  rig.expect_all_within_limits();
}

TEST(ServoSinkMaestro, StallMidStreamIsAnElementError) {
  Rig rig;
  rig.start("");
  for (int k = 0; k < 5; ++k) ASSERT_EQ(rig.push(pose(k / 30.0, 20.0)), GST_FLOW_OK);
  rig.emu.set_fault(Fault::Stall);
  EXPECT_EQ(rig.push(pose(0.2, 20.0)), GST_FLOW_ERROR);
  const std::string e = rig.error();
  EXPECT_NE(e.find("USB STALL"), std::string::npos) << e;
  // The hold is refused too (everything stalls): the armed watchdog is what stops the servos.
  EXPECT_NE(e.find("its watchdog stops the servos"), std::string::npos) << e;
  const std::size_t n = rig.history().size();
  rig.emu.set_fault(Fault::None);
  EXPECT_EQ(rig.push(pose(0.25, 20.0)), GST_FLOW_ERROR);  // nothing more is sent after an error
  EXPECT_EQ(rig.history().size(), n);
  rig.expect_all_within_limits();
}

namespace {
void flush(GstHarness* h) {
  gst_harness_push_event(h, gst_event_new_flush_start());
  gst_harness_push_event(h, gst_event_new_flush_stop(TRUE));
  GstSegment seg;
  gst_segment_init(&seg, GST_FORMAT_TIME);
  gst_harness_push_event(h, gst_event_new_segment(&seg));
}
}  // namespace

// A seek across the motion with on-flush=hold, on the wire of the emulated Maestro: the first
// target after the flush is the held one, every step after it within the slew limit.
TEST(ServoSinkMaestro, FlushHoldResumesFromTheHeldTarget) {
  Rig rig;
  rig.start("on-flush=hold on-eos=hold");
  for (int k = 0; k < 20; ++k) ASSERT_EQ(rig.push(pose(k / 30.0, 30.0)), GST_FLOW_OK);
  const std::size_t before = rig.history().size();
  flush(rig.h);
  for (int k = 0; k < 30; ++k) ASSERT_EQ(rig.push(pose(k / 30.0, -30.0)), GST_FLOW_OK);
  int errors = 0, warnings = 0;
  while (GstMessage* m = gst_bus_pop_filtered(
             rig.gbus, GstMessageType(GST_MESSAGE_ERROR | GST_MESSAGE_WARNING))) {
    (GST_MESSAGE_TYPE(m) == GST_MESSAGE_ERROR ? errors : warnings)++;
    gst_message_unref(m);
  }
  EXPECT_EQ(errors, 0);
  EXPECT_EQ(warnings, 1);  // the flush's
  const auto h = rig.history();
  int held = -1;
  for (std::size_t i = 0; i < before; ++i)
    if (h[i][0] == 1) held = h[i][1];
  ASSERT_GT(std::abs(held - 6000), 500);  // the shoulder went some way towards 30 degrees
  std::vector<int> after;
  for (std::size_t i = before; i < h.size(); ++i)
    if (h[i][0] == 1) after.push_back(h[i][1]);
  ASSERT_GE(after.size(), 10u);
  int prev = held;
  const double step = 120 * 44.444 / 30.0 + 1;
  for (int v : after) {
    EXPECT_LE(std::abs(v - prev), step) << "from " << prev << " to " << v;
    prev = v;
  }
  // ... and after the flush it went over to the other side.
  EXPECT_GT(std::abs(after.back() - 6000), 500);
  EXPECT_NE(after.back() > 6000, held > 6000) << "held " << held << ", last " << after.back();
  rig.expect_all_within_limits();
}

// A flush that meets a hung device: on-flush=error still ends in an element error, quickly.
TEST(ServoSinkMaestro, FlushOnAHungDeviceErrorsWithoutHanging) {
  Rig rig;
  rig.start("");
  for (int k = 0; k < 3; ++k) ASSERT_EQ(rig.push(pose(k / 30.0, 10.0)), GST_FLOW_OK);
  rig.emu.set_fault(Fault::Hang);
  const auto t0 = Clock::now();
  flush(rig.h);
  const std::string e = rig.error();
  EXPECT_LT(std::chrono::duration_cast<std::chrono::milliseconds>(Clock::now() - t0).count(), 1000);
  EXPECT_NE(e.find("flush (a seek) while driving the robot"), std::string::npos) << e;
  EXPECT_NE(e.find("its watchdog stops the servos"), std::string::npos) << e;
  rig.emu.set_fault(Fault::None);
}

// With on-flush=hold a hold the device refuses is an error after all, and nothing more is sent.
TEST(ServoSinkMaestro, FlushHoldThatTheDeviceRefusesIsAnError) {
  Rig rig;
  rig.start("on-flush=hold");
  for (int k = 0; k < 3; ++k) ASSERT_EQ(rig.push(pose(k / 30.0, 10.0)), GST_FLOW_OK);
  rig.emu.set_fault(Fault::Unplugged);
  flush(rig.h);
  const std::string e = rig.error();
  EXPECT_NE(e.find("flush (a seek): the device did not take the safe command"), std::string::npos)
      << e;
  rig.emu.set_fault(Fault::None);
  const std::size_t n = rig.history().size();
  EXPECT_EQ(rig.push(pose(0.0, 10.0)), GST_FLOW_ERROR);
  EXPECT_EQ(rig.history().size(), n);
}

TEST(ServoSinkMaestro, HungDeviceErrorsWithinTheTimeout) {
  Rig rig;
  rig.start("timeout=40");
  ASSERT_EQ(rig.push(pose(0, 10.0)), GST_FLOW_OK);
  rig.emu.set_fault(Fault::Hang);
  const auto t0 = Clock::now();
  EXPECT_EQ(rig.push(pose(0.04, 10.0)), GST_FLOW_ERROR);
  const auto ms = std::chrono::duration_cast<std::chrono::milliseconds>(Clock::now() - t0).count();
  // One timed-out transfer (40 ms), then the attempt to hold (another 40 ms): never a hang.
  EXPECT_LT(ms, 1000);
  const std::string e = rig.error();
  EXPECT_NE(e.find("no answer within 40 ms"), std::string::npos) << e;
  rig.expect_all_within_limits();
}

TEST(ServoSinkMaestro, UnplugMidStream) {
  Rig rig;
  rig.start("on-error=relax");
  for (int k = 0; k < 3; ++k) ASSERT_EQ(rig.push(pose(k / 30.0, -10.0)), GST_FLOW_OK);
  rig.emu.set_fault(Fault::Unplugged);
  EXPECT_EQ(rig.push(pose(0.1, -10.0)), GST_FLOW_ERROR);
  const std::string e = rig.error();
  EXPECT_NE(e.find("unplugged"), std::string::npos) << e;
  rig.expect_all_within_limits();
}

TEST(ServoSinkMaestro, RefusesAProfileForAnotherController) {
  Rig rig;
  const std::string prof =
      std::string(MIMIC_SOURCE_DIR) + "/pipelines/profiles/khr1-rcb1.yaml";  // degrees 0..180
  const Started r = start_alone({{"profile", prof}, {"device", "maestro"}}, GST_MESSAGE_ERROR);
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.text.find("written for controller 'rcb1'"), std::string::npos) << r.text;
  std::lock_guard<std::mutex> l(rig.emu.mutex());
  EXPECT_TRUE(rig.model->history.empty());  // not a single target was sent
}

TEST(ServoSinkMaestro, CannotOpenIsAClearError) {
  Rig rig;
  rig.emu.set_fault(Fault::Stall);
  const Started r =
      start_alone({{"profile", profile_path()}, {"device", "maestro"}}, GST_MESSAGE_ERROR);
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.text.find("cannot open the servo controller (device=maestro)"), std::string::npos)
      << r.text;
}

// ---- servosink on FTDI buses --------------------------------------------------------------------

namespace {
template <class Bus>
struct BusRig : SinkHarness {
  UsbEmulator emu;
  std::shared_ptr<Bus> bus;
  // `bcd`: the chip's bcdDevice (FT232R in Kondo's adapters, as the emulator assumes); `args`:
  // the bus's.
  template <class... A>
  BusRig(std::uint16_t vid, std::uint16_t pid, std::uint16_t bcd = kBcdFt232r, A&&... args)
      : bus(std::make_shared<Bus>(std::forward<A>(args)...)) {
    emu.add(std::make_shared<FtdiModel>(vid, pid, bcd, "FT000001", bus), 3);
  }
  ~BusRig() { close(); }
  void start(const std::string& device, const std::string& profile, const std::string& extra) {
    open("device=" + device + " sync=false" + transfer_timeout(extra) + " profile=\"" + profile +
         "\" " + extra);
  }
  void reply(SerialBus::Reply r) {
    std::lock_guard<std::mutex> l(emu.mutex());
    bus->reply = r;
  }
};
}  // namespace

TEST(ServoSinkRcb1, Khr1ProfileThenGarbageMidStream) {
  BusRig<Rcb1Bus> rig(0x165C, 0x0002);
  {
    std::lock_guard<std::mutex> l(rig.emu.mutex());
    rig.bus->pos[0][1] = 120;  // r_shoulder (channel 1) read back at 30 degrees
  }
  rig.start("rcb1", std::string(MIMIC_SOURCE_DIR) + "/pipelines/profiles/khr1-rcb1.yaml",
            "on-error=relax");
  for (int k = 0; k < 10; ++k) ASSERT_EQ(rig.push(pose(k / 30.0, 0.0)), GST_FLOW_OK);
  {
    // Soft start: the shoulder moved down from 120 (read back), at most 120 deg/s * 1/30 s a frame.
    std::lock_guard<std::mutex> l(rig.emu.mutex());
    EXPECT_LT(rig.bus->pos[0][1], 120);
    EXPECT_GT(rig.bus->pos[0][1], 120 - 10 * 4 - 1);
  }
  rig.reply(SerialBus::Reply::Garbage);
  const auto t0 = Clock::now();
  EXPECT_EQ(rig.push(pose(0.4, 0.0)), GST_FLOW_ERROR);
  EXPECT_LT(std::chrono::duration_cast<std::chrono::milliseconds>(Clock::now() - t0).count(), 1000);
  const std::string e = rig.error();
  EXPECT_NE(e.find("garbage reply"), std::string::npos) << e;
  // The hold gets garbage back too; RCB-1 has no watchdog.
  EXPECT_NE(e.find("servos left at their last, in-limit command"), std::string::npos) << e;
}

TEST(ServoSinkRcb1, RelaxFallsBackToHoldOnAGap) {
  BusRig<Rcb1Bus> rig(0x165C, 0x0002);
  rig.start("rcb1", std::string(MIMIC_SOURCE_DIR) + "/pipelines/profiles/khr1-rcb1.yaml",
            "on-error=relax gap-timeout=100");
  for (int k = 0; k < 3; ++k) ASSERT_EQ(rig.push(pose(k / 30.0, 0.0)), GST_FLOW_OK);
  std::size_t before;
  {
    std::lock_guard<std::mutex> l(rig.emu.mutex());
    before = rig.bus->wire.size();
  }
  const std::string e = rig.error();
  EXPECT_NE(e.find("no marker buffer for"), std::string::npos) << e;
  // RCB-1 cannot free its servos: relax falls back to holding, which the board acknowledged.
  EXPECT_NE(e.find("servos held: the device cannot free them"), std::string::npos) << e;
  std::lock_guard<std::mutex> l(rig.emu.mutex());
  EXPECT_EQ(rig.bus->wire.size(), before + 2 * 16);  // one set-positions packet per board
}

TEST(ServoSinkIcs, SilentServoIsATimeoutError) {
  BusRig<IcsBus> rig(0x165C, 0x0008);
  const std::string prof = write_profile("ics1.yaml", R"(robot: ics1
controller: ics
joints:
  - name: head
    channel: 3
    bone: {from: neck, to: head, reference: up}
    calibration: {scale: 29.63, offset: 7500}
    limits: {min: -30, max: 30, velocity: 90, acceleration: 900}
)");
  rig.start("ics", prof, "timeout=40");
  for (int k = 0; k < 5; ++k) ASSERT_EQ(rig.push(pose(k / 30.0, 0.0)), GST_FLOW_OK);
  {
    std::lock_guard<std::mutex> l(rig.emu.mutex());
    EXPECT_NEAR(rig.bus->pos[3], 7500, 2);  // straight head = centre
  }
  rig.reply(SerialBus::Reply::Silent);
  EXPECT_EQ(rig.push(pose(0.2, 0.0)), GST_FLOW_ERROR);
  const std::string e = rig.error();
  EXPECT_NE(e.find("no complete reply within 40 ms"), std::string::npos) << e;
  EXPECT_NE(e.find("servos left at their last, in-limit command"), std::string::npos) << e;
}

// r_shoulder on ICS number 5 (ID 2 on SIO5-8) of an RCB-4.
const char* const kRcb4Profile = R"(robot: rcb4-1
controller: rcb4
joints:
  - name: r_shoulder
    channel: 5
    bone: {from: neck, to: r_elbow, reference: down}
    calibration: {scale: 29.63, offset: 7500}
    limits: {min: -40, max: 40, velocity: 90, acceleration: 900}
)";

// servosink on an RCB-4 (emulated from iory/rcb4's and librcb4's replies): the soft start reads
// the records' measured pulses, servo ON goes out in its own packet before the first move, and
// the first move starts from where the servo is, not from home.
TEST(ServoSinkRcb4, SoftStartsFromTheRecordsAndSwitchesServosOnFirst) {
  BusRig<Rcb4Bus> rig(0x165C, 0x0007);
  const std::string prof = write_profile("rcb4-1.yaml", kRcb4Profile);
  {
    std::lock_guard<std::mutex> l(rig.emu.mutex());
    rig.bus->servo[5].measured = 8093;  // about +20 degrees
  }
  rig.start("rcb4", prof, "");
  for (int k = 0; k < 5; ++k) ASSERT_EQ(rig.push(pose(k / 30.0, 0.0)), GST_FLOW_OK);
  std::lock_guard<std::mutex> l(rig.emu.mutex());
  std::vector<Bytes> moves;
  for (const Bytes& p : rig.bus->packets)
    if (p[1] == 0x10) moves.push_back(p);
  ASSERT_GE(moves.size(), 3u);
  // 0b 10 20 00 00 00 00 01 ff 7f sum: servo ON for ICS number 5, alone.
  EXPECT_EQ(hw::to_hex(moves[0]), "0b 10 20 00 00 00 00 01 ff 7f ba");
  const int first = moves[1][8] | moves[1][9] << 8;
  EXPECT_NEAR(first, 8093, 90 * 29.63 / 30 + 2);  // one step from the read-back position
  EXPECT_LT(rig.bus->servo[5].reference, first);  // on its way to 0 degrees (7500)
  EXPECT_GT(rig.bus->servo[5].reference, 7500);
}

// iory/rcb4 recorded the board refusing a request with 04 xx 15 sum (NAK). The driver resends it
// once; servosink says so with a RESOURCE/WRITE warning and the stream goes on moving the servo.
TEST(ServoSinkRcb4, ANakIsResentAndWarnedOfAndTheServoMovesOn) {
  BusRig<Rcb4Bus> rig(0x165C, 0x0007);
  const std::string prof = write_profile("rcb4-1.yaml", kRcb4Profile);
  rig.start("rcb4", prof, "on-eos=hold");
  for (int k = 0; k < 3; ++k) ASSERT_EQ(rig.push(pose(k / 30.0, 0.0)), GST_FLOW_OK);
  {
    std::lock_guard<std::mutex> l(rig.emu.mutex());
    rig.bus->nak_next = 1;
  }
  for (int k = 3; k < 30; ++k) ASSERT_EQ(rig.push(pose(k / 30.0, 20.0)), GST_FLOW_OK);
  GQuark domain = 0;
  int code = 0;
  const std::string w = rig.warning(GST_SECOND, &domain, &code);
  EXPECT_NE(w.find("the RCB-4 refused a request (NAK 04 01 15 1a); sent it again"),
            std::string::npos)
      << w;
  EXPECT_EQ(domain, GST_RESOURCE_ERROR);
  EXPECT_EQ(code, GST_RESOURCE_ERROR_WRITE);
  EXPECT_EQ(rig.warning(), "");  // one NAK, one warning
  std::lock_guard<std::mutex> l(rig.emu.mutex());
  // r_shoulder down the body (0 degrees) is 7500; the pose now asks for +20 degrees (8093), which
  // 27 frames at 90 degrees/s reach.
  EXPECT_NEAR(rig.bus->servo[5].reference, 7500 + 20 * 29.63, 2);
}

// A Dynamixel X servo's bus watchdog (e-Manual, Bus Watchdog (98)) trips when no instruction
// packet arrives for 98 x 20 ms: it stops, and its goal registers refuse writes until 98 is
// written 0. Sync writes get no status, so a stalled upstream used to leave the robot deaf for
// the rest of the run. servosink's driver notices the trip after the pause, clears and re-arms
// it, servosink warns, and the next frames move the servo again.
TEST(ServoSinkDynamixel, ABusWatchdogTripIsClearedWarnedOfAndTheServoMovesOn) {
  BusRig<DynamixelBus> rig(0x0403, 0x6014, kBcdFt232h, std::vector<int>{1});  // a U2D2
  const std::string prof = write_profile("dxl1.yaml", R"(robot: dxl1
controller: dynamixel
joints:
  - name: r_shoulder
    channel: 1
    bone: {from: neck, to: r_elbow, reference: down}
    calibration: {scale: 11.378, offset: 2048}
    limits: {min: -40, max: 40, velocity: 90, acceleration: 900}
)");
  rig.start("dynamixel", prof, "watchdog=100 on-eos=hold");  // 98 = 5 (x 20 ms)
  for (int k = 0; k < 10; ++k) ASSERT_EQ(rig.push(pose(k / 30.0, 0.0)), GST_FLOW_OK);
  EXPECT_EQ(rig.warning(), "");
  {
    std::lock_guard<std::mutex> l(rig.emu.mutex());
    EXPECT_EQ(rig.bus->servo[1].table[98], 5);
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(300));  // upstream stalls: it trips
  for (int k = 10; k < 45; ++k) ASSERT_EQ(rig.push(pose(k / 30.0, 20.0)), GST_FLOW_OK);
  GQuark domain = 0;
  int code = 0;
  const std::string w = rig.warning(GST_SECOND, &domain, &code);
  EXPECT_NE(w.find("id 1: its bus watchdog had tripped"), std::string::npos) << w;
  EXPECT_EQ(domain, GST_RESOURCE_ERROR);
  EXPECT_EQ(code, GST_RESOURCE_ERROR_WRITE);
  std::lock_guard<std::mutex> l(rig.emu.mutex());
  EXPECT_FALSE(rig.bus->servo[1].tripped);
  EXPECT_EQ(rig.bus->servo[1].table[98], 5);              // re-armed
  const std::uint8_t* g = rig.bus->servo[1].table + 116;  // goal position, 4 bytes LE
  const int goal = g[0] | g[1] << 8 | g[2] << 16 | g[3] << 24;
  EXPECT_NEAR(goal, 2048 + 20 * 11.378, 2);  // the +20 degrees of the frames after the trip
}

// A factory-default Maestro (serial mode "UART, detect baud rate") ignores its Command Port
// (Maestro User's Guide 5.a): device=maestro-serial refuses to start, naming the ways out, and
// sends nothing; with configure-device=true it sets USB Dual Port, says so, and drives the servos.
TEST(ServoSinkMaestroSerial, FactoryDefaultIsRefusedUnlessConfigureDevice) {
  UsbEmulator emu;
  auto m = std::make_shared<MaestroModel>(0x0089, 6, "00C0FFEE");
  emu.add(m, 4);
  auto start = [&](const char* configure, GstMessageType type) {
    return start_alone({{"profile", profile_path()},
                        {"device", "maestro-serial"},
                        {"timeout", "200"},
                        {"gap-timeout", "0"},
                        {"configure-device", configure}},
                       type);
  };
  const Started refused = start("false", GST_MESSAGE_ERROR);
  EXPECT_FALSE(refused.ok);
  EXPECT_NE(refused.text.find("serial mode UART, detect baud rate"), std::string::npos)
      << refused.text;
  EXPECT_NE(refused.text.find("mimic devices --configure"), std::string::npos) << refused.text;
  EXPECT_NE(refused.detail.find("configure-device=true"), std::string::npos) << refused.detail;
  {
    std::lock_guard<std::mutex> l(emu.mutex());
    EXPECT_TRUE(m->command_port.empty());  // nothing was sent
    EXPECT_EQ(m->serial_mode, 2);          // left as it was
  }
  const Started set = start("true", GST_MESSAGE_WARNING);
  EXPECT_TRUE(set.ok);
  EXPECT_NE(
      set.text.find("was serial mode UART, detect baud rate; set to serial mode USB Dual Port"),
      std::string::npos)
      << set.text;
  {
    std::lock_guard<std::mutex> l(emu.mutex());
    EXPECT_EQ(m->serial_mode, 0);  // USB Dual Port, stored in the Maestro
    EXPECT_EQ(m->reinitialized, 1);
  }
  // Now the Command Port drives the servos.
  SinkHarness s;
  s.open("device=maestro-serial sync=false timeout=200 on-eos=hold profile=\"" + profile_path() +
         "\"");
  for (int k = 0; k < 30; ++k) ASSERT_EQ(s.push(pose(k / 30.0, 10.0)), GST_FLOW_OK);
  {
    std::lock_guard<std::mutex> l(emu.mutex());
    // r_shoulder (channel 1) at +10 degrees: 6000 + 444 quarter-microseconds.
    EXPECT_NEAR(m->target[1], 6000 + 10 * 44.444, 2);
  }
  s.close();
}
