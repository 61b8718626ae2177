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

// When the device cannot be asked for its string descriptors (no permission to open it, or an
// emulated bus without an ioctl handler, as under `umockdev-run -d`), the serial number, maker and
// product come from the kernel's sysfs copy (the device's serial, manufacturer, product files).
TEST(UsbMaestro, SerialFromSysfsWhenTheStringRequestsFail) {
  MaestroRig rig(0x0089, 6, "00C0FFEE");
  rig.emu.set_fault(Fault::Stall);  // every transfer, the GET_DESCRIPTOR(string) ones too
  const auto devs = list_usb_devices(0x1FFB);
  rig.emu.set_fault(Fault::None);
  ASSERT_EQ(devs.size(), 1u);
  EXPECT_EQ(devs[0].serial, "00C0FFEE");
  EXPECT_EQ(devs[0].manufacturer, "Pololu Corporation");
  EXPECT_EQ(devs[0].product, "Pololu Maestro");
}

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

TEST(UsbMaestro, SendsOnlyChangedTargetsButAlwaysOne) {
  MaestroRig rig;
  auto c = rig.open();
  const ServoTarget a[2] = {{0, 6000}, {1, 6000}};
  const ServoTarget b[2] = {{0, 6000}, {1, 6100}};
  c->set_targets(a, 0);
  c->set_targets(b, 0);  // only channel 1 changed
  c->set_targets(b, 0);  // nothing changed: channel 0 again, for the watchdog
  c->hold(b);            // hold sends everything
  std::lock_guard<std::mutex> lock(rig.emu.mutex());
  EXPECT_EQ(rig.model->history,
            (std::vector<std::vector<int>>{
                {0, 6000}, {1, 6000}, {1, 6100}, {0, 6000}, {0, 6000}, {1, 6100}}));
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

// ---- FTDI adapters with servo buses behind them ------------------------------------------------

namespace {
template <class Bus>
struct FtdiRig {
  UsbEmulator emu;
  std::shared_ptr<Bus> bus;
  std::shared_ptr<FtdiModel> model;
  template <class... A>
  FtdiRig(std::uint16_t vid, std::uint16_t pid, A&&... a)
      : bus(std::make_shared<Bus>(std::forward<A>(a)...)),
        model(std::make_shared<FtdiModel>(vid, pid, "FT123456", bus)) {
    emu.add(model, 3);
  }
  std::unique_ptr<ServoController> open(const std::string& device, int timeout_ms = 50) {
    OpenOptions o;
    o.device = device;
    o.timeout_ms = timeout_ms;
    return open_controller(o);
  }
  Bytes wire() {
    std::lock_guard<std::mutex> lock(emu.mutex());
    return bus->wire;
  }
  void clear_wire() {
    std::lock_guard<std::mutex> lock(emu.mutex());
    bus->wire.clear();
  }
  void reply(SerialBus::Reply r) {
    std::lock_guard<std::mutex> lock(emu.mutex());
    bus->reply = r;
  }
};

void expect_ftdi_setup(const std::vector<Setup>& r, std::uint16_t baud_value,
                       std::uint16_t baud_index, std::uint16_t line) {
  ASSERT_GE(r.size(), 6u);
  EXPECT_EQ(r[0].request, 0x00);  // reset
  EXPECT_EQ(r[0].value, 0);
  EXPECT_EQ(r[1].request, 0x03);  // baud
  EXPECT_EQ(r[1].value, baud_value);
  EXPECT_EQ(r[1].index, baud_index);
  EXPECT_EQ(r[2].request, 0x04);  // line format
  EXPECT_EQ(r[2].value, line);
  EXPECT_EQ(r[3].request, 0x09);  // latency 1 ms
  EXPECT_EQ(r[3].value, 1);
  EXPECT_EQ(r[4].request, 0x00);  // purge RX, then TX (as libftdi 1.5)
  EXPECT_EQ(r[4].value, 2);
  EXPECT_EQ(r[5].value, 1);
}
}  // namespace

TEST(UsbRcb1, SetsUpTheChipAndSpeaksRcb1) {
  FtdiRig<Rcb1Bus> rig(kondo::kVendorId, kondo::kProductUsbAdapter);
  auto c = rig.open("rcb1");
  {
    std::lock_guard<std::mutex> lock(rig.emu.mutex());
    expect_ftdi_setup(rig.model->requests, 0x001A, 0, 0x0008);  // 115200 8N1
  }
  const ServoTarget t[3] = {{0, 100}, {2, 45}, {13, 120}};
  c->set_targets(t, 0);
  std::array<std::uint8_t, 12> b0, b1;
  b0.fill(255), b1.fill(255);
  b0[0] = 100, b0[2] = 45, b1[1] = 120;
  Bytes want = kondo::rcb1::set_positions(0, 0, b0);
  const Bytes p1 = kondo::rcb1::set_positions(1, 0, b1);
  want.insert(want.end(), p1.begin(), p1.end());
  EXPECT_EQ(to_hex(rig.wire()), to_hex(want));
  {
    std::lock_guard<std::mutex> lock(rig.emu.mutex());
    EXPECT_EQ(rig.bus->pos[0][2], 45);
    EXPECT_EQ(rig.bus->pos[1][1], 120);
  }
  const int ch[3] = {0, 2, 13};
  const auto p = c->read_positions(ch);
  ASSERT_TRUE(p);
  EXPECT_EQ(*p, (std::vector<int>{100, 45, 120}));
  EXPECT_FALSE(c->relax(ch));  // RCB-1 cannot free its servos: the caller holds
}

TEST(UsbRcb1, GarbageAndSilenceAreClearErrors) {
  FtdiRig<Rcb1Bus> rig(kondo::kVendorId, kondo::kProductUsbAdapter);
  auto c = rig.open("rcb1", 40);
  const ServoTarget t[1] = {{0, 90}};
  rig.reply(SerialBus::Reply::Garbage);
  EXPECT_EQ(expect_usb_error([&] { c->set_targets(t, 0); }, "garbage reply", 1000),
            UsbError::Kind::Protocol);
  rig.reply(SerialBus::Reply::Silent);
  EXPECT_EQ(expect_usb_error([&] { c->set_targets(t, 0); }, "no complete reply within 40 ms", 1000),
            UsbError::Kind::Timeout);
  rig.reply(SerialBus::Reply::Short);
  const int ch[1] = {0};
  EXPECT_EQ(expect_usb_error([&] { c->read_positions(ch); }, "got 7 of 14 bytes", 1000),
            UsbError::Kind::Timeout);
}

TEST(UsbRcb4, AckThenMultiServoPackets) {
  FtdiRig<Rcb4Bus> rig(kondo::kVendorId, kondo::kProductRcb4Cable);
  auto c = rig.open("rcb4");
  {
    std::lock_guard<std::mutex> lock(rig.emu.mutex());
    expect_ftdi_setup(rig.model->requests, 0x001A, 0, 0x0208);  // 115200 8E1
  }
  EXPECT_EQ(to_hex(rig.wire()), "04 fe 06 08");  // the ACK check on open
  rig.clear_wire();
  const ServoTarget t[2] = {{2, 8000}, {1, 7500}};
  c->set_targets(t, 0);
  const kondo::rcb4::ServoPosition sp[2] = {{1, 7500}, {2, 8000}};
  EXPECT_EQ(to_hex(rig.wire()), to_hex(kondo::rcb4::multi_servo_same_speed(sp, 1)));
  {
    std::lock_guard<std::mutex> lock(rig.emu.mutex());
    EXPECT_EQ(rig.bus->pos[1], 7500);
    EXPECT_EQ(rig.bus->pos[2], 8000);
  }
  const int ch[2] = {1, 2};
  EXPECT_TRUE(c->relax(ch));
  std::lock_guard<std::mutex> lock(rig.emu.mutex());
  EXPECT_EQ(rig.bus->pos[1], kondo::rcb4::kFree);
}

TEST(UsbRcb4, GarbageIsRefused) {
  FtdiRig<Rcb4Bus> rig(kondo::kVendorId, kondo::kProductRcb4Cable);
  auto c = rig.open("rcb4");
  rig.reply(SerialBus::Reply::Garbage);
  const ServoTarget t[1] = {{1, 7500}};
  EXPECT_EQ(expect_usb_error([&] { c->set_targets(t, 0); }, "instead of ACK", 1000),
            UsbError::Kind::Protocol);
}

TEST(UsbIcs, EchoAndReplyPerServo) {
  FtdiRig<IcsBus> rig(ftdi::kVendorId, ftdi::kProductFt232r);
  auto c = rig.open("ics");
  {
    std::lock_guard<std::mutex> lock(rig.emu.mutex());
    expect_ftdi_setup(rig.model->requests, 0x001A, 0, 0x0208);
  }
  const ServoTarget t[2] = {{0, 7500}, {5, 11500}};
  c->set_targets(t, 0);
  EXPECT_EQ(to_hex(rig.wire()), "80 3a 4c 85 59 6c");
  const int ch[1] = {5};
  EXPECT_TRUE(c->relax(ch));
  EXPECT_EQ(to_hex(rig.wire()), "80 3a 4c 85 59 6c 85 00 00");
  rig.reply(SerialBus::Reply::Garbage);
  EXPECT_EQ(expect_usb_error([&] { c->set_targets(t, 0); }, "ics: reply", 1000),
            UsbError::Kind::Protocol);
  rig.reply(SerialBus::Reply::Short);
  EXPECT_EQ(expect_usb_error([&] { c->set_targets(t, 0); }, "got 4 of 6 bytes", 1000),
            UsbError::Kind::Timeout);
}

TEST(UsbDynamixel, TorqueWatchdogSyncWriteAndReadBack) {
  FtdiRig<DynamixelBus> rig(ftdi::kVendorId, ftdi::kProductFt232h, std::vector<int>{1, 2});
  auto c = rig.open("dynamixel");
  {
    std::lock_guard<std::mutex> lock(rig.emu.mutex());
    // 57600 on an FT232H (12 MHz clock): the H encoding, interface 1 in the index.
    const ControlRequest b = ftdi::set_baud(57600, ftdi::Chip::H);
    expect_ftdi_setup(rig.model->requests, b.value, b.index, 0x0008);
  }
  const int ids[2] = {1, 2};
  const auto p = c->read_positions(ids);
  ASSERT_TRUE(p);
  EXPECT_EQ(*p, (std::vector<int>{2048, 2048}));
  EXPECT_TRUE(c->arm_watchdog(100));
  rig.clear_wire();
  const ServoTarget t[2] = {{1, 512}, {2, 3000}};
  c->set_targets(t, 0);
  // Torque on and watchdog (5 x 20 ms) per servo, then one sync write.
  const std::uint8_t on[1] = {1}, wd[1] = {5};
  Bytes want;
  for (std::uint8_t id : {1, 2}) {
    for (const Bytes& b : {dynamixel::write(id, dynamixel::addr::kTorqueEnable, on),
                           dynamixel::write(id, dynamixel::addr::kBusWatchdog, wd)})
      want.insert(want.end(), b.begin(), b.end());
  }
  const dynamixel::SyncItem items[2] = {{1, 512}, {2, 3000}};
  const Bytes sw = dynamixel::sync_write(dynamixel::addr::kGoalPosition, 4, items);
  want.insert(want.end(), sw.begin(), sw.end());
  EXPECT_EQ(to_hex(rig.wire()), to_hex(want));
  {
    std::lock_guard<std::mutex> lock(rig.emu.mutex());
    EXPECT_EQ(rig.bus->servo[1].table[dynamixel::addr::kBusWatchdog], 5);
    EXPECT_EQ(rig.bus->servo[2].table[dynamixel::addr::kGoalPosition], 3000 & 0xFF);
  }
  EXPECT_EQ((*c->read_positions(ids))[1], 3000);
  EXPECT_TRUE(c->relax(ids));
  std::lock_guard<std::mutex> lock(rig.emu.mutex());
  EXPECT_EQ(rig.bus->servo[1].table[dynamixel::addr::kTorqueEnable], 0);
}

TEST(UsbDynamixel, MissingServoAndGarbageAreClearErrors) {
  FtdiRig<DynamixelBus> rig(ftdi::kVendorId, ftdi::kProductFt232h, std::vector<int>{1});
  auto c = rig.open("dynamixel", 40);
  const int ids[1] = {7};  // nobody answers
  EXPECT_EQ(expect_usb_error([&] { c->read_positions(ids); }, "no complete reply", 1000),
            UsbError::Kind::Timeout);
  c = rig.open("dynamixel", 40);  // a fresh port: the late bytes are purged
  rig.reply(SerialBus::Reply::Garbage);
  const int one[1] = {1};
  EXPECT_EQ(expect_usb_error([&] { c->read_positions(one); }, "dynamixel: status packet", 1000),
            UsbError::Kind::Protocol);
}

TEST(UsbFtdiFaults, UnplugMidStreamAndHang) {
  FtdiRig<Rcb1Bus> rig(kondo::kVendorId, kondo::kProductUsbAdapter);
  auto c = rig.open("rcb1", 40);
  const ServoTarget t[1] = {{0, 90}};
  c->set_targets(t, 0);
  rig.emu.set_fault(Fault::Hang);
  EXPECT_EQ(expect_usb_error([&] { c->set_targets(t, 0); }, "within 40 ms", 1000),
            UsbError::Kind::Timeout);
  rig.emu.set_fault(Fault::Unplugged);
  EXPECT_EQ(expect_usb_error([&] { c->set_targets(t, 0); }, "unplugged", 1000),
            UsbError::Kind::NoDevice);
}

// ---- Silicon Labs CP210x ------------------------------------------------------------------------

TEST(UsbCp210x, SetsUpTheChipAndCarriesRcb4) {
  UsbEmulator emu;
  auto bus = std::make_shared<Rcb4Bus>();
  auto model = std::make_shared<Cp210xModel>("CP000001", bus);
  emu.add(model, 5);
  const auto found = detect_controllers();
  ASSERT_EQ(found.size(), 1u);
  EXPECT_EQ(found[0].device, "rcb1|rcb4|ics|dynamixel");
  EXPECT_NE(found[0].model.find("Silicon Labs CP210x"), std::string::npos) << found[0].model;
  EXPECT_EQ(found[0].serial, "CP000001");

  OpenOptions o;
  o.device = "rcb4";
  o.timeout_ms = 50;
  auto c = open_controller(o);
  EXPECT_EQ(c->serial(), "CP000001");
  {
    std::lock_guard<std::mutex> lock(emu.mutex());
    // IFC_ENABLE 1, SET_BAUDRATE (115200 = 00 C2 01 00), SET_LINE_CTL 8E1 = 0x0820, PURGE 0x000F.
    const auto& r = model->requests;
    ASSERT_EQ(r.size(), 4u);
    EXPECT_EQ(r[0].request, 0x00);
    EXPECT_EQ(r[0].value, 1);
    EXPECT_EQ(r[1].request, 0x1E);
    EXPECT_EQ(to_hex(model->baud_data), "00 c2 01 00");
    EXPECT_EQ(r[2].request, 0x03);
    EXPECT_EQ(r[2].value, 0x0820);
    EXPECT_EQ(r[3].request, 0x12);
    EXPECT_EQ(r[3].value, 0x000F);
    for (const auto& q : r) EXPECT_EQ(q.index, 0);
    EXPECT_EQ(to_hex(bus->wire), "04 fe 06 08");  // the ACK check on open, no header
    bus->wire.clear();
  }
  const ServoTarget t[2] = {{1, 7500}, {2, 8000}};
  c->set_targets(t, 0);
  {
    std::lock_guard<std::mutex> lock(emu.mutex());
    const kondo::rcb4::ServoPosition sp[2] = {{1, 7500}, {2, 8000}};
    EXPECT_EQ(to_hex(bus->wire), to_hex(kondo::rcb4::multi_servo_same_speed(sp, 1)));
    EXPECT_EQ(bus->pos[2], 8000);
    bus->reply = SerialBus::Reply::Silent;
  }
  EXPECT_EQ(expect_usb_error([&] { c->set_targets(t, 0); }, "no complete reply within 50 ms", 1000),
            UsbError::Kind::Timeout);
  emu.set_fault(Fault::Unplugged);
  EXPECT_EQ(expect_usb_error([&] { c->set_targets(t, 0); }, "unplugged", 1000),
            UsbError::Kind::NoDevice);
}

// ---- Maestro virtual COM port (CDC-ACM) ------------------------------------------------------

TEST(UsbMaestroSerial, CompactProtocolOverCdcAcm) {
  UsbEmulator emu;
  auto m = std::make_shared<MaestroCdcModel>(0x008A, 12, "00C0FFEE");
  emu.add(m, 4);
  OpenOptions o;
  o.device = "maestro-serial";
  o.timeout_ms = 50;
  auto c = open_controller(o);
  EXPECT_EQ(c->channels(), 12);
  const ServoTarget t[1] = {{3, 6000}};
  c->set_targets(t, 0);
  const int ch[1] = {3};
  EXPECT_EQ((*c->read_positions(ch))[0], 6000);
  EXPECT_EQ(c->read_errors(), "");
  std::lock_guard<std::mutex> lock(emu.mutex());
  EXPECT_EQ(to_hex(m->wire), "84 03 70 2e 90 03 a1");  // the documented example, then queries
  ASSERT_EQ(m->requests.size(), 2u);
  EXPECT_EQ(m->requests[0].request, 0x20);  // SET_LINE_CODING 115200 8N1
  EXPECT_EQ(to_hex(m->line_coding), "00 c2 01 00 00 00 08");
  EXPECT_EQ(m->requests[1].request, 0x22);  // DTR | RTS
  EXPECT_EQ(m->requests[1].value, 3);
}

// ---- The log backend
// -----------------------------------------------------------------------------

TEST(LogBackend, WritesEveryCommandWithItsBytes) {
  const std::string path =
      std::string(getenv("MIMIC_TEST_TMP") ? getenv("MIMIC_TEST_TMP") : "/tmp") +
      "/hw_log_backend.csv";
  std::system(("mkdir -p \"$(dirname '" + path + "')\"").c_str());
  {
    auto c = make_log_backend(path, "maestro-serial", 6);
    const ServoTarget t[2] = {{3, 6000}, {1, 4000}};
    c->set_targets(t, 1.25);
  }
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  EXPECT_EQ(ss.str(),
            "time,channel,target,raw\n1.250000,3,6000,84 03 70 2e\n1.250000,1,4000,84 01 20 1f\n");
  EXPECT_THROW(make_log_backend("/nonexistent/dir/x.csv", "maestro", 6), Error);
  EXPECT_THROW(make_log_backend(path, "servotron", 6), Error);
}
