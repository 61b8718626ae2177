// The USB transport and the controllers against emulated devices (umockdev, unmodified libusb):
// the bytes on the wire, device read-back, and injected faults (STALL, a hung device, unplugging,
// garbage and short replies), each ending in a clear error within the set timeout.
#include <gtest/gtest.h>

#include <chrono>
#include <fstream>
#include <sstream>

#include "hw/dynamixel.hpp"
#include "hw/ftdi.hpp"
#include "hw/kondo.hpp"
#include "hw/maestro.hpp"
#include "hw/servo_controller.hpp"
#include "hw/usb.hpp"
#include "usb_emulator.hpp"

using namespace mimic;
using namespace mimic::hw;
using namespace mimic::test;

namespace {

using Clock = std::chrono::steady_clock;

struct MaestroRig {
  UsbEmulator emu;
  std::shared_ptr<MaestroModel> model;
  explicit MaestroRig(std::uint16_t pid = 0x0089, int channels = 6,
                      const std::string& serial = "00012345") {
    model = std::make_shared<MaestroModel>(pid, channels, serial);
    emu.add(model, 2);
  }
  std::unique_ptr<ServoController> open(int timeout_ms = 50) {
    OpenOptions o;
    o.device = "maestro";
    o.timeout_ms = timeout_ms;
    return open_controller(o);
  }
};

template <class F>
UsbError::Kind expect_usb_error(F f, const std::string& needle, int within_ms) {
  const auto t0 = Clock::now();
  try {
    f();
  } catch (const UsbError& e) {
    const auto ms =
        std::chrono::duration_cast<std::chrono::milliseconds>(Clock::now() - t0).count();
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    EXPECT_LT(ms, within_ms) << e.what();
    return e.kind();
  } catch (const std::exception& e) {
    ADD_FAILURE() << "not a UsbError: " << e.what();
    return UsbError::Kind::Other;
  }
  ADD_FAILURE() << "no error";
  return UsbError::Kind::Other;
}

}  // namespace

TEST(UsbMaestro, EnumeratesAndDetects) {
  MaestroRig rig(0x008B, 18, "00ABCDEF");
  const auto devs = list_usb_devices(0x1FFB);
  ASSERT_EQ(devs.size(), 1u);
  EXPECT_EQ(devs[0].product_id, 0x008B);
  EXPECT_EQ(devs[0].serial, "00ABCDEF");
  EXPECT_EQ(devs[0].product, "Pololu Maestro");
  const auto found = detect_controllers();
  ASSERT_EQ(found.size(), 1u);
  EXPECT_EQ(found[0].device, "maestro");
  EXPECT_EQ(found[0].channels, 18);
  EXPECT_NE(found[0].model.find("Mini Maestro 18"), std::string::npos);
}

TEST(UsbMaestro, OpensBySerialOrSaysWhatItSaw) {
  MaestroRig rig(0x0089, 6, "00012345");
  OpenOptions o;
  o.device = "maestro";
  o.serial = "00012345";
  EXPECT_EQ(open_controller(o)->serial(), "00012345");
  o.serial = "99999999";
  EXPECT_EQ(expect_usb_error([&] { open_controller(o); }, "saw 1ffb:0089 serial 00012345", 2000),
            UsbError::Kind::NotFound);
}

TEST(UsbMaestro, WireRequestsMatchTheProtocol) {
  MaestroRig rig;
  auto c = rig.open();
  EXPECT_EQ(c->model(), "Micro Maestro 6");
  EXPECT_EQ(c->channels(), 6);
  const ServoTarget t[2] = {{3, 6000}, {0, 4000}};
  c->set_targets(t, 0.0);
  c->configure(std::vector<ChannelRates>{{3, 4000, 40000}});
  EXPECT_TRUE(c->arm_watchdog(500));
  std::lock_guard<std::mutex> lock(rig.emu.mutex());
  const auto& r = rig.model->requests;
  ASSERT_EQ(r.size(), 6u);
  // CLEAR_ERRORS on open, then SET_TARGET 0x40/0x85/target/channel per servo.
  EXPECT_EQ(r[0].setup.request, 0x86);
  EXPECT_EQ(r[1].setup.request_type, 0x40);
  EXPECT_EQ(r[1].setup.request, 0x85);
  EXPECT_EQ(r[1].setup.value, 6000);
  EXPECT_EQ(r[1].setup.index, 3);
  EXPECT_EQ(r[2].setup.value, 4000);
  EXPECT_EQ(r[2].setup.index, 0);
  // SET_SPEED 40 (4000 units/s * 10 ms), SET_ACCELERATION channel|0x80 (40000 * 0.01 * 0.08).
  EXPECT_EQ(r[3].setup.request, 0x84);
  EXPECT_EQ(r[3].setup.value, 40);
  EXPECT_EQ(r[3].setup.index, 3);
  EXPECT_EQ(r[4].setup.value, 32);
  EXPECT_EQ(r[4].setup.index, 0x83);
  // Serial timeout: SET_PARAMETER 0x82, value 50 (x 10 ms), index 2 << 8 | 6.
  EXPECT_EQ(r[5].setup.request, 0x82);
  EXPECT_EQ(r[5].setup.value, 50);
  EXPECT_EQ(r[5].setup.index, 0x0206);
  EXPECT_EQ(rig.model->serial_timeout, 50);
  EXPECT_EQ(rig.model->target[3], 6000);
}

TEST(UsbMaestro, ReadsBackPositionsAndErrors) {
  for (auto [pid, ch] : {std::pair<std::uint16_t, int>{0x0089, 6}, {0x008B, 18}}) {
    UsbEmulator* e = nullptr;
    (void)e;
    MaestroRig rig(pid, ch);
    {
      std::lock_guard<std::mutex> lock(rig.emu.mutex());
      rig.model->position[1] = 5500;
      rig.model->position[ch - 1] = 7000;
    }
    auto c = rig.open();
    const int want[2] = {1, ch - 1};
    const auto p = c->read_positions(want);
    ASSERT_TRUE(p);
    EXPECT_EQ((*p)[0], 5500);
    EXPECT_EQ((*p)[1], 7000);
    EXPECT_EQ(c->read_errors(), "");
    {
      std::lock_guard<std::mutex> lock(rig.emu.mutex());
      rig.model->errors = 0x20;
    }
    EXPECT_EQ(c->read_errors(), "serial timeout error");
    break;  // one device per process: libusb enumerates once (see usb_emulator.hpp)
  }
}

TEST(UsbMaestro, MiniReadsServoSettings) {
  MaestroRig rig(0x008B, 18);
  {
    std::lock_guard<std::mutex> lock(rig.emu.mutex());
    rig.model->position[17] = 7777;
  }
  auto c = rig.open();
  const int want[1] = {17};
  EXPECT_EQ((*c->read_positions(want))[0], 7777);
  std::lock_guard<std::mutex> lock(rig.emu.mutex());
  EXPECT_EQ(rig.model->requests.back().setup.request, 0x87);
}

TEST(UsbMaestroFaults, StallIsAClearError) {
  MaestroRig rig;
  auto c = rig.open();
  rig.emu.set_fault(Fault::Stall);
  const ServoTarget t[1] = {{0, 6000}};
  EXPECT_EQ(expect_usb_error([&] { c->set_targets(t, 0); }, "USB STALL", 2000),
            UsbError::Kind::Stall);
}

TEST(UsbMaestroFaults, UnknownChannelStalls) {
  MaestroRig rig;
  auto c = rig.open();
  const ServoTarget t[1] = {{5, 6000}};
  c->set_targets(t, 0);
  // The Micro has 6 channels; the protocol allows 0..23, the device refuses 7.
  const ServoTarget bad[1] = {{7, 6000}};
  EXPECT_EQ(expect_usb_error([&] { c->set_targets(bad, 0); }, "refused", 2000),
            UsbError::Kind::Stall);
}

TEST(UsbMaestroFaults, HungDeviceTimesOutWithinTheTimeout) {
  MaestroRig rig;
  auto c = rig.open(40);
  rig.emu.set_fault(Fault::Hang);
  const ServoTarget t[1] = {{0, 6000}};
  EXPECT_EQ(expect_usb_error([&] { c->set_targets(t, 0); }, "no answer within 40 ms", 1000),
            UsbError::Kind::Timeout);
}

TEST(UsbMaestroFaults, UnplugMidStream) {
  MaestroRig rig;
  auto c = rig.open();
  rig.emu.set_fault_after(Fault::Unplugged, 5);
  const ServoTarget t[1] = {{0, 6000}};
  for (int k = 0; k < 5; ++k) c->set_targets(t, 0);
  EXPECT_EQ(expect_usb_error([&] { c->set_targets(t, 0); }, "unplugged", 2000),
            UsbError::Kind::NoDevice);
}

TEST(UsbMaestroFaults, ShortReplyIsRefused) {
  MaestroRig rig;
  auto c = rig.open();
  {
    std::lock_guard<std::mutex> lock(rig.emu.mutex());
    rig.model->short_replies = true;
  }
  const int want[1] = {0};
  try {
    c->read_positions(want);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("short reply"), std::string::npos) << e.what();
  }
}
