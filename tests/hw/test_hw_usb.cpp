// The USB transport and the controllers against emulated devices (umockdev, unmodified libusb)
// that answer as the boards' references say (emulated_boards.hpp): the bytes on the wire, replies
// per opcode, modes and rates, device read-back, and injected faults (STALL, a hung device,
// unplugging, garbage and short replies, NAKs, a tripped watchdog), each ending in a clear error
// within the set timeout or a recovery that is reported.
#include <gtest/gtest.h>
#include <libftdi1/ftdi.h>

#include <chrono>
#include <fstream>
#include <sstream>
#include <thread>

#include "emulated_boards.hpp"
#include "hw/dynamixel.hpp"
#include "hw/ftdi.hpp"
#include "hw/kondo.hpp"
#include "hw/maestro.hpp"
#include "hw/servo_controller.hpp"
#include "hw/usb.hpp"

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
  // Tests that check a timeout's value pass it; the default leaves room for a loaded machine.
  std::unique_ptr<ServoController> open(int timeout_ms = 200) {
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
  EXPECT_EQ(rig.model->serial_timeout(), 50);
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
// The chip inside Kondo's adapters is not in the references: the emulator gives them an FT232R
// (bcdDevice 0x0600); mimic reads the family from bcdDevice either way.
template <class Bus>
struct FtdiRig {
  UsbEmulator emu;
  std::shared_ptr<Bus> bus;
  std::shared_ptr<FtdiModel> model;
  template <class... A>
  FtdiRig(std::uint16_t vid, std::uint16_t pid, std::uint16_t bcd, A&&... a)
      : bus(std::make_shared<Bus>(std::forward<A>(a)...)),
        model(std::make_shared<FtdiModel>(vid, pid, bcd, "FT123456", bus)) {
    emu.add(model, 3);
  }
  std::unique_ptr<ServoController> open(const std::string& device, int timeout_ms = 200,
                                        int baud = 0) {
    OpenOptions o;
    o.device = device;
    o.timeout_ms = timeout_ms;
    o.baud = baud;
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
  template <class F>
  auto locked(F f) {
    std::lock_guard<std::mutex> lock(emu.mutex());
    return f(*bus);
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

// The RCB-4's answer to its ACK command and the read of its ICS assignment table (iory/rcb4's
// request vectors), which every open sends first.
const char* kRcb4Open = "04 fe 06 08 0a 00 20 00 00 00 44 00 46 b4";
}  // namespace

TEST(UsbRcb1, SetsUpTheChipAndSpeaksRcb1) {
  FtdiRig<Rcb1Bus> rig(kondo::kVendorId, kondo::kProductUsbAdapter, kBcdFt232r);
  auto c = rig.open("rcb1");
  {
    std::lock_guard<std::mutex> lock(rig.emu.mutex());
    expect_ftdi_setup(rig.model->requests, 0x001A, 0, 0x0008);  // 115200 8N1
    EXPECT_NEAR(rig.model->line.baud, 115385, 1);               // what the chip puts on the wire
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
  FtdiRig<Rcb1Bus> rig(kondo::kVendorId, kondo::kProductUsbAdapter, kBcdFt232r);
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

// An RCB-4 answers a move 04 10 06 1a (not 04 fe 06 08), and a servo at OFF moves only after
// servo ON in a packet of its own: the driver sends ON (7fff) for the numbers it has not switched
// on, then the move. Before, every move was refused ("answered 04 10 06 1a instead of ACK").
TEST(UsbRcb4, OpensThenServoOnThenMoves) {
  FtdiRig<Rcb4Bus> rig(kondo::kVendorId, kondo::kProductRcb4Cable, kBcdFt232r);
  rig.locked([](Rcb4Bus& b) {
    b.servo[1].measured = 7400;
    b.servo[2].measured = 7600;
  });
  auto c = rig.open("rcb4");
  {
    std::lock_guard<std::mutex> lock(rig.emu.mutex());
    expect_ftdi_setup(rig.model->requests, 0x001A, 0, 0x0208);  // 115200 8E1
  }
  EXPECT_EQ(to_hex(rig.wire()), kRcb4Open);
  rig.clear_wire();
  const ServoTarget t[2] = {{2, 8000}, {1, 7500}};
  c->set_targets(t, 0);
  const kondo::rcb4::ServoPosition on[2] = {{1, kondo::rcb4::kHold}, {2, kondo::rcb4::kHold}};
  const kondo::rcb4::ServoPosition sp[2] = {{1, 7500}, {2, 8000}};
  EXPECT_EQ(to_hex(rig.wire()), to_hex(kondo::rcb4::multi_servo_same_speed(on, 1)) + " " +
                                    to_hex(kondo::rcb4::multi_servo_same_speed(sp, 1)));
  rig.locked([](Rcb4Bus& b) {
    EXPECT_EQ(b.servo[1].reference, 7500);
    EXPECT_EQ(b.servo[2].reference, 8000);
  });
  rig.clear_wire();
  c->set_targets(t, 0);  // switched on already: the move alone
  EXPECT_EQ(to_hex(rig.wire()), to_hex(kondo::rcb4::multi_servo_same_speed(sp, 1)));
  // Relax (OFF), then a new target: ON comes first again.
  const int ch[1] = {1};
  EXPECT_TRUE(c->relax(ch));
  rig.locked([](Rcb4Bus& b) { EXPECT_EQ(b.servo[1].reference, kondo::rcb4::kFree); });
  rig.clear_wire();
  const ServoTarget one[1] = {{1, 7000}};
  c->set_targets(one, 0);
  const kondo::rcb4::ServoPosition on1[1] = {{1, kondo::rcb4::kHold}};
  const kondo::rcb4::ServoPosition to1[1] = {{1, 7000}};
  EXPECT_EQ(to_hex(rig.wire()), to_hex(kondo::rcb4::multi_servo_same_speed(on1, 1)) + " " +
                                    to_hex(kondo::rcb4::multi_servo_same_speed(to1, 1)));
  rig.locked([](Rcb4Bus& b) { EXPECT_EQ(b.servo[1].reference, 7000); });
}

// The measured pulse of each record (+4) is the soft start's read-back on an RCB-4.
TEST(UsbRcb4, ReadsBackMeasuredPulses) {
  FtdiRig<Rcb4Bus> rig(kondo::kVendorId, kondo::kProductRcb4Cable, kBcdFt232r);
  rig.locked([](Rcb4Bus& b) {
    b.servo[4].measured = 6321;
    b.servo[11].measured = 9876;
  });
  auto c = rig.open("rcb4");
  const int ch[2] = {4, 11};
  EXPECT_EQ(*c->read_positions(ch), (std::vector<int>{6321, 9876}));
  // 0a 00 20 00 00 00 <0x0090 + 20 x 4 + 4 = 0x00e4> 02 sum
  EXPECT_NE(to_hex(rig.wire()).find("0a 00 20 00 00 00 e4 00 02 10"), std::string::npos);
}

// A number the board's assignment table leaves out is refused before anything moves, saying
// what a channel is.
TEST(UsbRcb4, UnassignedIcsNumberIsRefused) {
  FtdiRig<Rcb4Bus> rig(kondo::kVendorId, kondo::kProductRcb4Cable, kBcdFt232r);
  rig.locked([](Rcb4Bus& b) { b.servo[3].assigned = false; });
  auto c = rig.open("rcb4");
  rig.clear_wire();
  const ServoTarget t[2] = {{2, 7500}, {3, 7500}};
  try {
    c->set_targets(t, 0);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("no servo assigned to ICS number 3"), std::string::npos)
        << e.what();
    EXPECT_NE(std::string(e.what()).find("2 x servo ID + port"), std::string::npos) << e.what();
  }
  EXPECT_TRUE(rig.wire().empty());
  const ServoTarget beyond[1] = {{35, 7500}};
  EXPECT_THROW(c->set_targets(beyond, 0), Error);
}

// A refusal (04 01 15 1a) is resent once and reported; two in a row are an error.
TEST(UsbRcb4, NakIsRetriedOnce) {
  FtdiRig<Rcb4Bus> rig(kondo::kVendorId, kondo::kProductRcb4Cable, kBcdFt232r);
  auto c = rig.open("rcb4");
  const ServoTarget t[1] = {{1, 7500}};
  c->set_targets(t, 0);  // servo ON done
  rig.clear_wire();
  rig.locked([](Rcb4Bus& b) { b.nak_next = 1; });
  c->set_targets(t, 0);
  const kondo::rcb4::ServoPosition sp[1] = {{1, 7500}};
  const std::string move = to_hex(kondo::rcb4::multi_servo_same_speed(sp, 1));
  EXPECT_EQ(to_hex(rig.wire()), move + " " + move);
  const auto notes = c->take_notices();
  ASSERT_EQ(notes.size(), 1u);
  EXPECT_NE(notes[0].find("NAK 04 01 15 1a"), std::string::npos) << notes[0];
  rig.locked([](Rcb4Bus& b) { b.nak_next = 2; });
  EXPECT_EQ(expect_usb_error([&] { c->set_targets(t, 0); }, "refused", 1000),
            UsbError::Kind::Protocol);
}

TEST(UsbRcb4, GarbageIsRefused) {
  FtdiRig<Rcb4Bus> rig(kondo::kVendorId, kondo::kProductRcb4Cable, kBcdFt232r);
  auto c = rig.open("rcb4");
  rig.reply(SerialBus::Reply::Garbage);
  const ServoTarget t[1] = {{1, 7500}};
  EXPECT_EQ(expect_usb_error([&] { c->set_targets(t, 0); }, "garbage reply from the RCB-4", 1000),
            UsbError::Kind::Protocol);
}

// The PID 0x6010 is an FT2232C/D as well as an FT2232H: its bcdDevice (0x0500) says it is a 3 MHz
// chip. With the H divisor mimic used to send (0xc068 / 0x0201) an FT2232D runs at 28.6 kbaud and
// the board hears nothing.
TEST(UsbFtdi, Ft2232dGetsItsOwnDivisor) {
  FtdiRig<Rcb4Bus> rig(ftdi::kVendorId, ftdi::kProductFt2232, kBcdFt2232c);
  auto c = rig.open("rcb4");
  {
    std::lock_guard<std::mutex> lock(rig.emu.mutex());
    expect_ftdi_setup(rig.model->requests, 0x001A, 0, 0x0208);
    EXPECT_NEAR(rig.model->line.baud, 115385, 1);
    EXPECT_EQ(rig.bus->misheard, 0);
  }
  const ServoTarget t[1] = {{1, 7500}};
  c->set_targets(t, 0);
}

// The same PID with bcdDevice 0x0700, an FT2232H: the 12 MHz divisor.
TEST(UsbFtdi, Ft2232hGetsTheHDivisor) {
  FtdiRig<Rcb4Bus> rig(ftdi::kVendorId, ftdi::kProductFt2232, kBcdFt2232h);
  auto c = rig.open("rcb4");
  std::lock_guard<std::mutex> lock(rig.emu.mutex());
  expect_ftdi_setup(rig.model->requests, 0xC068, 0x0201, 0x0208);
  EXPECT_NEAR(rig.model->line.baud, 115246, 1);
}

// libftdi 1.5 itself, opening the emulated FT2232D, takes the same family from its descriptor.
TEST(UsbFtdi, LibftdiSeesTheSameFamily) {
  FtdiRig<Rcb4Bus> rig(ftdi::kVendorId, ftdi::kProductFt2232, kBcdFt2232c);
  ftdi_context* f = ftdi_new();
  ASSERT_NE(f, nullptr);
  ASSERT_EQ(ftdi_usb_open(f, ftdi::kVendorId, ftdi::kProductFt2232), 0) << f->error_str;
  EXPECT_EQ(f->type, TYPE_2232C);
  ftdi_usb_close(f);
  ftdi_free(f);
}

TEST(UsbFtdi, UnknownFamilyIsRefused) {
  FtdiRig<Rcb4Bus> rig(ftdi::kVendorId, ftdi::kProductFt232r, 0x2800);
  EXPECT_EQ(expect_usb_error([&] { rig.open("rcb4"); }, "bcdDevice 2800, which mimic does not know",
                             2000),
            UsbError::Kind::Other);
}

// ICS 3.5 manual p.14-15: at 115200 the reply of ID 0 keeps its top bit; at the other rates it
// does not. Before, every reply from ID 0 was refused ("reply from id 0, expected 0").
TEST(UsbIcs, IdZeroAtEveryRate) {
  for (int baud : kondo::ics::kRates) {
    FtdiRig<IcsBus> rig(kondo::kVendorId, kondo::kProductDualUsbHs, kBcdFt232r);
    rig.locked([&](IcsBus& b) { b.baud = baud; });
    auto c = rig.open("ics", 200, baud);
    const ServoTarget t[2] = {{0, 7500}, {5, 11500}};
    c->set_targets(t, 0);
    rig.locked([&](IcsBus& b) {
      EXPECT_EQ(b.pos[0], 7500) << baud;
      EXPECT_EQ(b.pos[5], 11500) << baud;
      EXPECT_EQ(b.misheard, 0) << baud;
    });
    EXPECT_EQ(to_hex(rig.wire()), "80 3a 4c 85 59 6c") << baud;
  }
}

TEST(UsbIcs, EchoReplyRelaxAndFaults) {
  FtdiRig<IcsBus> rig(ftdi::kVendorId, ftdi::kProductFt232r, kBcdFt232r);
  auto c = rig.open("ics");
  {
    std::lock_guard<std::mutex> lock(rig.emu.mutex());
    expect_ftdi_setup(rig.model->requests, 0x001A, 0, 0x0208);
  }
  const ServoTarget t[2] = {{0, 7500}, {5, 11500}};
  c->set_targets(t, 0);
  const int ch[1] = {5};
  EXPECT_TRUE(c->relax(ch));
  EXPECT_EQ(to_hex(rig.wire()), "80 3a 4c 85 59 6c 85 00 00");
  rig.locked([](IcsBus& b) { EXPECT_TRUE(b.free[5]); });
  rig.reply(SerialBus::Reply::Garbage);
  EXPECT_EQ(expect_usb_error([&] { c->set_targets(t, 0); }, "ics: reply", 1000),
            UsbError::Kind::Protocol);
  rig.reply(SerialBus::Reply::Short);
  EXPECT_EQ(expect_usb_error([&] { c->set_targets(t, 0); }, "got 4 of 6 bytes", 1000),
            UsbError::Kind::Timeout);
}

// Servos set to 115200 do not answer at 1.25 Mbaud (iory/rcb4 measured it): a timeout, not a
// wrong position.
TEST(UsbIcs, WrongRateIsSilence) {
  FtdiRig<IcsBus> rig(kondo::kVendorId, kondo::kProductDualUsbHs, kBcdFt232r);
  auto c = rig.open("ics", 40, 1250000);
  const ServoTarget t[1] = {{3, 7500}};
  EXPECT_EQ(expect_usb_error([&] { c->set_targets(t, 0); }, "got 3 of 6 bytes", 1000),
            UsbError::Kind::Timeout);
  rig.locked([](IcsBus& b) { EXPECT_EQ(b.misheard, 1); });
}

TEST(UsbDynamixel, TorqueWatchdogSyncWriteAndReadBack) {
  FtdiRig<DynamixelBus> rig(ftdi::kVendorId, ftdi::kProductFt232h, kBcdFt232h,
                            std::vector<int>{1, 2});
  auto c = rig.open("dynamixel");
  {
    std::lock_guard<std::mutex> lock(rig.emu.mutex());
    // 57600 on an FT232H: 12 MHz / 57600 = 208.33 -> 208 + 3/8 (57588 baud), the H layout.
    expect_ftdi_setup(rig.model->requests, 0x00D0, 0x0301, 0x0008);
    EXPECT_NEAR(rig.model->line.baud, 57588, 1);
  }
  const int ids[2] = {1, 2};
  const auto p = c->read_positions(ids);
  ASSERT_TRUE(p);
  EXPECT_EQ(*p, (std::vector<int>{2048, 2048}));
  EXPECT_TRUE(c->arm_watchdog(100));
  rig.clear_wire();
  const ServoTarget t[2] = {{1, 512}, {2, 3000}};
  c->set_targets(t, 0);
  // Per servo: is a watchdog trip left over (read 98)? torque on, watchdog 5 x 20 ms; then one
  // sync write.
  const std::uint8_t on[1] = {1}, wd[1] = {5};
  Bytes want;
  for (std::uint8_t id : {1, 2}) {
    for (const Bytes& b : {dynamixel::read(id, dynamixel::addr::kBusWatchdog, 1),
                           dynamixel::write(id, dynamixel::addr::kTorqueEnable, on),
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

// A status whose data needs stuffing is longer than 11 + n bytes (its LEN counts the stuffed
// byte), and a stray byte before a status is skipped, as DynamixelSDK's rxPacket does. Before,
// exactly 11 + n bytes were read and both failed.
TEST(UsbDynamixel, StuffedStatusAndStrayByte) {
  FtdiRig<DynamixelBus> rig(ftdi::kVendorId, ftdi::kProductFt232h, kBcdFt232h, std::vector<int>{1});
  rig.locked([](DynamixelBus& b) { b.set_present(1, 0x00FDFFFF); });  // bytes ff ff fd 00
  auto c = rig.open("dynamixel");
  const int ids[1] = {1};
  EXPECT_EQ((*c->read_positions(ids))[0], 0x00FDFFFF);
  rig.locked([](DynamixelBus& b) {
    b.junk = {0x00};
    b.set_present(1, 1234);
  });
  EXPECT_EQ((*c->read_positions(ids))[0], 1234);
}

// e-Manual, Bus Watchdog (98): after no instruction packet for 98 x 20 ms the servo stops, 98
// reads -1 and goal positions are refused until 98 is written 0. Sync writes get no status, so
// mimic looks at 98 after a pause: it clears the trip, sets the profile again, re-arms, and says
// so. Before, every later goal was ignored without a word.
TEST(UsbDynamixel, WatchdogTripIsDetectedAndReArmed) {
  FtdiRig<DynamixelBus> rig(ftdi::kVendorId, ftdi::kProductFt232h, kBcdFt232h,
                            std::vector<int>{1, 2});
  auto c = rig.open("dynamixel");
  c->configure(std::vector<ChannelRates>{{1, 4096, 40960}});
  const ServoTarget a[2] = {{1, 1000}, {2, 1000}};
  c->set_targets(a, 0);
  EXPECT_TRUE(c->arm_watchdog(40));  // 2 x 20 ms
  c->set_targets(a, 0);
  EXPECT_TRUE(c->take_notices().empty());
  std::this_thread::sleep_for(std::chrono::milliseconds(120));  // the host falls silent
  const ServoTarget b[2] = {{1, 1500}, {2, 1600}};
  c->set_targets(b, 0);
  const auto notes = c->take_notices();
  ASSERT_EQ(notes.size(), 2u);
  EXPECT_NE(notes[0].find("id 1: its bus watchdog had tripped"), std::string::npos) << notes[0];
  rig.locked([](DynamixelBus& bus) {
    for (int id : {1, 2}) {
      EXPECT_FALSE(bus.servo[id].tripped);
      EXPECT_EQ(bus.servo[id].table[dynamixel::addr::kBusWatchdog], 2);
    }
    EXPECT_EQ(dynamixel::le32(std::span(bus.servo[1].table + dynamixel::addr::kGoalPosition, 4)),
              1500u);
    EXPECT_EQ(dynamixel::le32(std::span(bus.servo[2].table + dynamixel::addr::kGoalPosition, 4)),
              1600u);
    // The profile the trip zeroed is set again (60 rpm = 262 x 0.229 rpm).
    EXPECT_EQ(dynamixel::le32(std::span(bus.servo[1].table + dynamixel::addr::kProfileVelocity, 4)),
              263u);
  });
}

// A trip left over from an earlier run (98 reads -1 at start) is cleared before torque goes on.
TEST(UsbDynamixel, TripFromAnEarlierRunIsCleared) {
  FtdiRig<DynamixelBus> rig(ftdi::kVendorId, ftdi::kProductFt232h, kBcdFt232h, std::vector<int>{1});
  rig.locked([](DynamixelBus& b) {
    b.servo[1].tripped = true;
    b.servo[1].table[dynamixel::addr::kBusWatchdog] = 0xFF;
  });
  auto c = rig.open("dynamixel");
  const ServoTarget t[1] = {{1, 777}};
  c->set_targets(t, 0);
  EXPECT_EQ(c->take_notices().size(), 1u);
  rig.locked([](DynamixelBus& b) {
    EXPECT_EQ(dynamixel::le32(std::span(b.servo[1].table + dynamixel::addr::kGoalPosition, 4)),
              777u);
  });
}

TEST(UsbDynamixel, MissingServoAndGarbageAreClearErrors) {
  FtdiRig<DynamixelBus> rig(ftdi::kVendorId, ftdi::kProductFt232h, kBcdFt232h, std::vector<int>{1});
  auto c = rig.open("dynamixel", 40);
  const int ids[1] = {7};  // nobody answers
  EXPECT_EQ(expect_usb_error([&] { c->read_positions(ids); }, "no complete reply", 1000),
            UsbError::Kind::Timeout);
  c = rig.open("dynamixel", 40);  // a fresh port: the late bytes are purged
  rig.reply(SerialBus::Reply::Garbage);
  const int one[1] = {1};
  EXPECT_EQ(expect_usb_error([&] { c->read_positions(one); }, "Dynamixel id 1", 1000),
            UsbError::Kind::Timeout);
}

TEST(UsbFtdiFaults, UnplugMidStreamAndHang) {
  FtdiRig<Rcb1Bus> rig(kondo::kVendorId, kondo::kProductUsbAdapter, kBcdFt232r);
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

TEST(UsbCp210x, SetsUpTheChipReadsTheRateBackAndCarriesRcb4) {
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
    // IFC_ENABLE 1, GET_PARTNUM, SET_BAUDRATE (115200 = 00 C2 01 00), GET_BAUDRATE, SET_LINE_CTL
    // 8E1 = 0x0820, PURGE 0x000F.
    const auto& r = model->requests;
    ASSERT_EQ(r.size(), 6u);
    EXPECT_EQ(r[0].request, 0x00);
    EXPECT_EQ(r[0].value, 1);
    EXPECT_EQ(r[1].request, 0xFF);
    EXPECT_EQ(r[1].value, 0x370B);
    EXPECT_EQ(r[2].request, 0x1E);
    EXPECT_EQ(to_hex(model->baud_data), "00 c2 01 00");
    EXPECT_EQ(r[3].request, 0x1D);
    EXPECT_EQ(r[4].request, 0x03);
    EXPECT_EQ(r[4].value, 0x0820);
    EXPECT_EQ(r[5].request, 0x12);
    EXPECT_EQ(r[5].value, 0x000F);
    for (const auto& q : r) EXPECT_EQ(q.index, 0);
    EXPECT_EQ(to_hex(bus->wire), kRcb4Open);  // no header on the data
    bus->wire.clear();
  }
  const ServoTarget t[2] = {{1, 7500}, {2, 8000}};
  c->set_targets(t, 0);
  {
    std::lock_guard<std::mutex> lock(emu.mutex());
    const kondo::rcb4::ServoPosition sp[2] = {{1, 7500}, {2, 8000}};
    EXPECT_NE(to_hex(bus->wire).find(to_hex(kondo::rcb4::multi_servo_same_speed(sp, 1))),
              std::string::npos);
    EXPECT_EQ(bus->servo[2].reference, 8000);
    bus->reply = SerialBus::Reply::Silent;
  }
  EXPECT_EQ(expect_usb_error([&] { c->set_targets(t, 0); }, "no complete reply within 50 ms", 1000),
            UsbError::Kind::Timeout);
  emu.set_fault(Fault::Unplugged);
  EXPECT_EQ(expect_usb_error([&] { c->set_targets(t, 0); }, "unplugged", 1000),
            UsbError::Kind::NoDevice);
}

// A CP2102 runs 625000 at 576000 (AN205 Table 1): ICS servos at 625 k would hear garbage. mimic
// refuses before sending a byte, and says why; a CP2104 reaches 631579 (1.1 % off) and works.
TEST(UsbCp210x, Cp2102RefusesARateItWouldRoundAway) {
  for (std::uint8_t part : {std::uint8_t(0x02), std::uint8_t(0x04)}) {
    UsbEmulator emu;
    auto bus = std::make_shared<IcsBus>();
    bus->baud = 625000;
    auto model = std::make_shared<Cp210xModel>("CP000002", bus, part);
    emu.add(model, 5);
    OpenOptions o;
    o.device = "ics";
    o.baud = 625000;
    o.timeout_ms = 200;
    if (part == 0x02) {
      EXPECT_EQ(expect_usb_error([&] { open_controller(o); }, "it would run at 576000", 2000),
                UsbError::Kind::Other);
      std::lock_guard<std::mutex> lock(emu.mutex());
      EXPECT_TRUE(model->baud_data.empty());  // the rate was never set
    } else {
      auto c = open_controller(o);
      const ServoTarget t[1] = {{3, 8000}};
      c->set_targets(t, 0);
      std::lock_guard<std::mutex> lock(emu.mutex());
      EXPECT_NEAR(model->line.baud, 631579, 1);
      EXPECT_EQ(bus->pos[3], 8000);
    }
  }
}

// Whatever GET_BAUDRATE answers (the rate in effect, or the request), the part's own rounding is
// checked too; and a read-back more than 3 % off is refused.
TEST(UsbCp210x, ReadBackIsChecked) {
  UsbEmulator emu;
  auto bus = std::make_shared<Rcb4Bus>();
  auto model = std::make_shared<Cp210xModel>("CP000003", bus, 0x02);
  model->reports_request = true;
  emu.add(model, 5);
  OpenOptions o;
  o.device = "rcb4";
  o.timeout_ms = 200;
  o.baud = 1000000;  // the CP2102 would run 921600 but report 1000000
  EXPECT_EQ(expect_usb_error([&] { open_controller(o); }, "it would run at 921600", 2000),
            UsbError::Kind::Other);
  // A part that does not say what it is: rounded as a CP2102 below 1 Mbaud.
  {
    std::lock_guard<std::mutex> lock(emu.mutex());
    model->answers_partnum = false;
  }
  o.baud = 625000;
  EXPECT_EQ(expect_usb_error([&] { open_controller(o); }, "part unknown", 2000),
            UsbError::Kind::Other);
}

// ---- Maestro virtual COM port (CDC-ACM) ------------------------------------------------------

// A factory-default Maestro (serial mode UART, detect baud rate) ignores its Command Port (guide
// 5.a): maestro-serial refuses it at open, saying how to change it, instead of sending commands
// into the void. Before, it opened and every target was silently dropped.
TEST(UsbMaestroSerial, FactoryDefaultSerialModeIsRefused) {
  UsbEmulator emu;
  auto m = std::make_shared<MaestroModel>(0x008A, 12, "00C0FFEE");
  emu.add(m, 4);
  OpenOptions o;
  o.device = "maestro-serial";
  o.timeout_ms = 200;
  try {
    open_controller(o);
    FAIL() << "no error";
  } catch (const Error& e) {
    const std::string w = e.what();
    EXPECT_NE(w.find("serial mode UART, detect baud rate"), std::string::npos) << w;
    EXPECT_NE(w.find("Maestro Control Center"), std::string::npos) << w;
    EXPECT_NE(w.find("mimic devices --configure"), std::string::npos) << w;
  }
  std::lock_guard<std::mutex> lock(emu.mutex());
  EXPECT_TRUE(m->command_port.empty());  // nothing was sent
  ASSERT_EQ(m->requests.size(), 2u);
  EXPECT_EQ(m->requests[0].setup.request, 0x81);  // GET_PARAMETER 3 (serial mode), 1 byte
  EXPECT_EQ(m->requests[0].setup.index, 3);
  EXPECT_EQ(m->requests[0].setup.length, 1);
  EXPECT_EQ(m->requests[1].setup.index, 8);  // GET_PARAMETER 8 (CRC)
}

// With configure, the mode is set to USB Dual Port, the Maestro reinitialised, the mode read
// back, and the compact protocol works over the Command Port.
TEST(UsbMaestroSerial, ConfigureSetsUsbDualPortThenSpeaksCompact) {
  UsbEmulator emu;
  auto m = std::make_shared<MaestroModel>(0x008A, 12, "00C0FFEE");
  emu.add(m, 4);
  OpenOptions o;
  o.device = "maestro-serial";
  o.timeout_ms = 200;
  o.configure = true;
  auto c = open_controller(o);
  EXPECT_EQ(c->channels(), 12);
  const ServoTarget t[1] = {{3, 6000}};
  c->set_targets(t, 0);
  const int ch[1] = {3};
  EXPECT_EQ((*c->read_positions(ch))[0], 6000);
  EXPECT_EQ(c->read_errors(), "");
  std::lock_guard<std::mutex> lock(emu.mutex());
  EXPECT_EQ(m->serial_mode, 0);
  EXPECT_EQ(m->reinitialized, 1);
  EXPECT_EQ(m->target[3], 6000);
  // The documented example, then the queries.
  EXPECT_EQ(to_hex(m->command_port), "84 03 70 2e 90 03 a1");
  ASSERT_GE(m->cdc_requests.size(), 2u);
  EXPECT_EQ(m->cdc_requests[0].request, 0x20);  // SET_LINE_CODING 115200 8N1
  EXPECT_EQ(to_hex(m->line_coding), "00 c2 01 00 00 00 08");
  EXPECT_EQ(m->cdc_requests[1].request, 0x22);  // DTR | RTS
  EXPECT_EQ(m->cdc_requests[1].value, 3);
}

// A Maestro already in USB Dual Port (or USB Chained) opens untouched; CRC on is refused too.
TEST(UsbMaestroSerial, UsbModesOpenAndCrcIsRefused) {
  UsbEmulator emu;
  auto m = std::make_shared<MaestroModel>(0x0089, 6, "00000001");
  {
    std::lock_guard<std::mutex> lock(emu.mutex());
    m->params[3] = 1;  // USB Chained
    m->params[8] = 1;  // CRC on
    m->serial_mode = 1;
    m->crc_enabled = true;
  }
  emu.add(m, 4);
  OpenOptions o;
  o.device = "maestro-serial";
  o.timeout_ms = 200;
  EXPECT_THROW(
      {
        try {
          open_controller(o);
        } catch (const Error& e) {
          EXPECT_NE(std::string(e.what()).find("CRC on"), std::string::npos) << e.what();
          throw;
        }
      },
      Error);
  {
    std::lock_guard<std::mutex> lock(emu.mutex());
    m->params[8] = 0;
    m->crc_enabled = false;
  }
  auto c = open_controller(o);
  const ServoTarget t[1] = {{0, 5000}};
  c->set_targets(t, 0);
  std::lock_guard<std::mutex> lock(emu.mutex());
  EXPECT_EQ(m->target[0], 5000);
  EXPECT_EQ(m->reinitialized, 0);
}

// `mimic devices --configure`'s work: every Maestro found is set to USB Dual Port, once.
TEST(UsbMaestroSerial, ConfigureMaestrosReportsWhatItDid) {
  UsbEmulator emu;
  auto m = std::make_shared<MaestroModel>(0x008B, 18, "00ABCDEF");
  emu.add(m, 4);
  auto lines = configure_maestros("", 200);
  ASSERT_EQ(lines.size(), 1u);
  EXPECT_EQ(lines[0],
            "Mini Maestro 18 00ABCDEF: serial mode UART, detect baud rate; set to serial mode "
            "USB Dual Port, CRC off");
  lines = configure_maestros("00ABCDEF", 200);
  EXPECT_EQ(lines[0], "Mini Maestro 18 00ABCDEF: serial mode USB Dual Port");
  EXPECT_THROW(configure_maestros("99999999", 200), UsbError);
}

// The native interface works in every serial mode (the factory default included).
TEST(UsbMaestro, NativeWorksInTheFactorySerialMode) {
  MaestroRig rig(0x0089, 6);
  auto c = rig.open();
  const ServoTarget t[1] = {{2, 7000}};
  c->set_targets(t, 0);
  std::lock_guard<std::mutex> lock(rig.emu.mutex());
  EXPECT_EQ(rig.model->serial_mode, 2);
  EXPECT_EQ(rig.model->target[2], 7000);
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
