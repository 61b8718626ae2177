// The boards as the USB emulator plays them. Every behaviour here is written from the boards'
// references, not from mimic's encoders (nothing in hw/ but bytes.hpp is used): each class names
// its sources, and what no reference fixes is marked "emulator's choice".
//
// - Pololu Maestro: pololu-usb-sdk (Usc.cs, Usc_protocol.cs) and the Maestro User's Guide (§3
//   default settings, §5.a serial modes, §5.e command protocol).
// - FTDI chips: libftdi 1.5 (bcdDevice families, the divisor layout of ftdi_convert_baudrate and
//   ftdi_set_line_property, two status bytes per IN packet) and FTDI AN232B-05 / AN_120 (the
//   sub-integer divisor codes).
// - Silicon Labs CP210x: AN571 (requests) and AN205 Table 1 as the Linux cp210x driver carries
//   it, and that driver's model of the CP2104/CP2102N divider.
// - Kondo RCB-1: "RCB-1 Command Ver1B" (D. Albert's translation) and two KHR-1 clients.
// - Kondo RCB-4: librcb4 (reply framing), libkondo, and iory/rcb4's references.md and recorded
//   RCB-4mini replies (NAK, OFF -> ON, ICS numbers, RAM map).
// - Kondo ICS 3.5: the ICS 3.5/3.6 software manual as iory/rcb4 cites it (loopback, R_CMD, the ID 0
//   top bit at 115200).
// - Robotis Dynamixel 2.0: the e-Manual (Protocol 2.0 packets and examples, X-series control
//   table, bus watchdog) and DynamixelSDK's status framing.
#pragma once

#include <array>
#include <chrono>
#include <cstdint>
#include <map>
#include <memory>
#include <set>
#include <span>
#include <string>
#include <vector>

#include "usb_emulator.hpp"

namespace mimic::test {

// ---- Pololu Maestro -------------------------------------------------------------------------

// A Maestro as it enumerates: the Command Port and the TTL Port (two CDC-ACM functions) and the
// native interface (vendor class, control requests only). The order, Command Port first and the
// native interface last, follows the MI_00 / MI_02 / MI_04 interface names that public Windows
// code uses for Maestro ports; it is not in the references (emulator's choice where unknown).
//
// Native requests (Usc_protocol.cs): SET_TARGET, SET_SERVO_VARIABLE (speed, acceleration),
// CLEAR_ERRORS, GET/SET_PARAMETER, GET_VARIABLES, GET_SERVO_SETTINGS, REINITIALIZE. Parameters
// start at the factory defaults (guide §3): serial mode 2 (UART, detect baud rate), CRC off,
// serial timeout 0. The serial mode and the CRC setting are init parameters: they take effect at
// REINITIALIZE (or construction). The Command Port runs the compact protocol only in USB Dual
// Port and USB Chained; in the UART modes its bytes are ignored (guide §5.a), and with CRC on a
// command without its CRC byte is dropped with the CRC error bit set (guide §5.d; the CRC
// itself is not emulated). Positions follow targets at once (the emulator does no speed or
// acceleration ramp). A serial timeout sets error bit 5 and turns the servos off, as the default
// "on startup or error, the servos turn off" (guide §3).
class MaestroModel : public DeviceModel {
 public:
  MaestroModel(std::uint16_t pid, int channels, std::string serial);
  Bytes descriptors() const override;
  std::vector<std::string> strings() const override;
  std::optional<Bytes> control(const Setup& s, std::span<const std::uint8_t> out) override;
  void bulk_out(std::uint8_t ep, std::span<const std::uint8_t> data) override;
  std::optional<Bytes> bulk_in(std::uint8_t ep, std::size_t max_len) override;

  struct Request {
    Setup setup;
    Bytes data;
  };
  std::vector<Request> requests;  // every native vendor request received
  std::vector<Setup> cdc_requests;
  std::vector<std::uint16_t> target, position, speed, accel;
  std::uint16_t errors = 0;
  std::map<std::uint8_t, std::uint16_t> params;  // the stored parameters
  std::uint8_t serial_mode = 2;                  // in effect (params[3] at the last init)
  bool crc_enabled = false;                      // in effect
  bool short_replies = false;                    // IN requests answer with half the bytes asked
  std::vector<std::vector<int>> history;         // every target set: {channel, value}
  Bytes command_port;                            // bytes received on the Command Port
  Bytes line_coding;                             // the last SET_LINE_CODING
  int reinitialized = 0;
  std::uint16_t serial_timeout() const;  // parameter 6, 10 ms units

 private:
  void reinit();
  void command(std::uint16_t ch, std::uint16_t v);  // a target from either interface
  void check_timeout();
  std::uint16_t pid_;
  int channels_;
  std::string serial_;
  Bytes pending_, reply_;
  std::chrono::steady_clock::time_point last_command_ = std::chrono::steady_clock::now();
};

// ---- USB-serial chips and the buses behind them -----------------------------------------------

// What a USB-serial chip puts on the wire.
struct Line {
  double baud = 0;
  int bits = 8;
  char parity = 'N';  // N O E M S
  int stop = 1;       // 1, 15 (1.5), 2
  bool operator==(const Line&) const = default;
};
std::string describe(const Line& l);

// The serial side of an adapter: what the devices on the bus do with bytes. A device decodes
// only bytes sent at its own format and within 3 % of its own rate (a UART samples mid-bit;
// emulator's tolerance); others it does not hear, and `misheard` counts them.
class SerialBus {
 public:
  virtual ~SerialBus() = default;
  Bytes feed(std::span<const std::uint8_t> bytes, const Line& line);
  virtual Line listens_at() const = 0;
  Bytes wire;        // every byte received, in order
  int misheard = 0;  // feeds at a line the devices cannot decode
  enum class Reply { Normal, Garbage, Short, Silent } reply = Reply::Normal;

 protected:
  // Bytes the devices heard; returns their replies. `heard` is false for a line they cannot
  // decode (a half-duplex adapter still loops the bytes back).
  virtual Bytes on_bytes(std::span<const std::uint8_t> bytes, bool heard) = 0;
  Bytes mangle(Bytes reply) const;
};

// An FTDI chip (libftdi 1.5's families by bcdDevice). Decodes SET_BAUDRATE as the chip does
// (AN232B-05: 14-bit divisor of 3 MHz, sub-integer code in wValue bits 14-15 and wIndex bit 0;
// AN_120, H chips: the code's third bit in wIndex bit 8, wIndex bit 9 for the 12 MHz clock, the
// port in the low byte; AM: only the codes 0 (0), 1 (1/2), 2 (1/4), 3 (1/8)); divisor values 0
// and 1 are 3 and 2 Mbaud (12 and 8 on the 12 MHz clock). SET_DATA: bits | parity << 8 |
// stop << 11. The FT2232C/D and the H chips with two ports have interfaces A (0x81/0x02) and B
// (0x83/0x04); the bus is behind A. IN packets are max-packet sized (64, or 512 on the H chips
// at high speed), each starting with the two status bytes 01 60.
inline constexpr std::uint16_t kBcdAm = 0x0200, kBcdBm = 0x0400, kBcdFt2232c = 0x0500,
                               kBcdFt232r = 0x0600, kBcdFt2232h = 0x0700, kBcdFt4232h = 0x0800,
                               kBcdFt232h = 0x0900, kBcdFtX = 0x1000;
class FtdiModel : public DeviceModel {
 public:
  FtdiModel(std::uint16_t vid, std::uint16_t pid, std::uint16_t bcd_device, std::string serial,
            std::shared_ptr<SerialBus> bus);
  Bytes descriptors() const override;
  std::vector<std::string> strings() const override;
  int speed_mbps() const override { return high_speed() ? 480 : 12; }
  std::optional<Bytes> control(const Setup& s, std::span<const std::uint8_t> out) override;
  void bulk_out(std::uint8_t ep, std::span<const std::uint8_t> data) override;
  std::optional<Bytes> bulk_in(std::uint8_t ep, std::size_t max_len) override;

  std::vector<Setup> requests;  // vendor requests (reset, purge, baud, line, latency)
  std::shared_ptr<SerialBus> bus;
  Line line;         // what port A puts on the wire (9600 8N1 until set: emulator's choice)
  int latency = 16;  // ms
  Bytes rx;          // waiting to be read by the host

 private:
  bool h_type() const;
  bool high_speed() const { return h_type(); }
  int ports() const;
  std::size_t packet() const { return high_speed() ? 512 : 64; }
  std::uint16_t vid_, pid_, bcd_;
  std::string serial_;
};

// A Silicon Labs CP210x (10c4:ea60): vendor requests 0x41/0xC1 to interface 0 (AN571): IFC_ENABLE,
// SET_LINE_CTL, SET_BAUDRATE, GET_BAUDRATE, PURGE, and GET_PARTNUM (0xC0 / 0xFF / 0x370B, as the
// Linux driver asks). The rate it runs at: CP2101/2/3 per AN205 Table 1 (requests above 1053257
// are undefined there; the emulator then keeps 921600, emulator's choice), CP2104 and CP2102N
// per the divider 48 MHz / (2 x prescale x div). GET_BAUDRATE answers the rate in effect, or,
// with `reports_request`, the rate as asked (what a CP2102 answers is not in the references).
// Data passes only while the interface is enabled; IN data has no header.
class Cp210xModel : public DeviceModel {
 public:
  Cp210xModel(std::string serial, std::shared_ptr<SerialBus> bus, std::uint8_t part = 0x02);
  Bytes descriptors() const override;
  std::vector<std::string> strings() const override;
  std::optional<Bytes> control(const Setup& s, std::span<const std::uint8_t> out) override;
  void bulk_out(std::uint8_t ep, std::span<const std::uint8_t> data) override;
  std::optional<Bytes> bulk_in(std::uint8_t ep, std::size_t max_len) override;

  std::vector<Setup> requests;  // the vendor requests, in order
  Bytes baud_data;              // the last SET_BAUDRATE payload
  std::uint32_t requested = 0;  // the rate asked for
  Line line;                    // what is on the wire
  bool enabled = false;
  bool reports_request = false;
  bool answers_partnum = true;
  std::shared_ptr<SerialBus> bus;
  Bytes rx;

 private:
  std::string serial_;
  std::uint8_t part_;
};

// Kondo RCB-1 (KHR-1): 115200 8N1, boards 0 and 1 of 12 channels; FD id speed p1..p12 ck ->
// "id ACK"; FC id ck -> id p1..p12 ck; ck = sum & 0x7F.
class Rcb1Bus : public SerialBus {
 public:
  Rcb1Bus();
  Line listens_at() const override { return {115200, 8, 'N', 1}; }
  std::uint8_t pos[2][12];

 protected:
  Bytes on_bytes(std::span<const std::uint8_t> bytes, bool heard) override;

 private:
  Bytes buf_;
};

// Kondo RCB-4: 115200 8E1 (configurable). Packets [len] body [sum]. ACK command FE -> 04 FE 06 08;
// multi-servo move 10 -> 04 10 06 1A, applied per ICS number: 0x7FFF (servo ON) copies the
// measured pulse into the reference, 0x8000 is OFF, and a target does nothing to a number whose
// reference is OFF; numbers the assignment table leaves out are not driven. MOV RAM -> COM
// (00 20 ...) answers [size + 3] 00 data sum from a RAM image holding the assignment table at
// 0x0044 and the 20-byte records at 0x0090 (+1 ID, +2 trim, +4 measured, +6 reference, +14/+17
// mixing sources FFFF, +16/+19 ratio 01, as iory/rcb4 recorded). `nak_next` requests are refused
// with 04 01 15 1A. A packet with a bad length or checksum, or an opcode the emulator does not
// know, gets no answer (emulator's choice). Servos move to their targets at once.
class Rcb4Bus : public SerialBus {
 public:
  Rcb4Bus();
  Line listens_at() const override { return {double(baud), 8, 'E', 1}; }
  static constexpr int kNumbers = 35;
  struct Servo {
    bool assigned = true;
    std::uint16_t reference = 0x8000;  // OFF at power up
    std::uint16_t measured = 7500;     // where the horn physically is
    std::int16_t trim = 0;
  };
  std::array<Servo, kNumbers> servo;
  int baud = 115200;
  int nak_next = 0;
  std::vector<Bytes> packets;  // every well-formed request, in order

 protected:
  Bytes on_bytes(std::span<const std::uint8_t> bytes, bool heard) override;

 private:
  Bytes ram() const;
  Bytes buf_;
};

// A Kondo ICS 3.5 bus (a Dual USB Adapter in ICS mode): 8E1 at the servos' rate (115200 here;
// 625000 and 1250000 are the others). The adapter loops back every byte sent; a servo then
// answers a position command 80|id hi lo with R_CMD = command & 0x7F and its present position
// (before it moves), except that at 115200 a servo with ID 0 keeps the top bit (80). Position 0
// frees the servo. Only the IDs in `present` answer; at another rate none does.
class IcsBus : public SerialBus {
 public:
  IcsBus();
  Line listens_at() const override { return {double(baud), 8, 'E', 1}; }
  std::uint16_t pos[32];
  bool free[32] = {};
  std::set<int> present;
  int baud = 115200;

 protected:
  Bytes on_bytes(std::span<const std::uint8_t> bytes, bool heard) override;

 private:
  Bytes buf_;
};

// Robotis Dynamixel X series on Protocol 2.0 (e-Manual): 57600 8N1 by default; FF FF FD 00 ID
// LEN(2) INST params CRC(2), CRC-16 (0x8005), byte stuffing FF FF FD -> FF FF FD FD. A servo
// answers ping (model 1030, firmware 38: 06 04 26, the e-Manual's example), read and write to its
// own ID (status return level 2); broadcast and sync write get no status. Control table: torque
// enable 64, bus watchdog 98, profile acceleration 108, profile velocity 112, goal position 116,
// present position 132 (follows the goal while torque is on; turning torque on holds where the
// servo is: goal = present, emulator's choice). Bus watchdog: with 98 = 1..127,
// no instruction packet for 98 x 20 ms trips it: the servo stops, 98 reads -1 (0xFF), the
// profile registers read 0 ("applied as 0"), and goal writes are refused (a direct write with a
// Range Error status, a sync write silently) until 0 is written to 98. `junk` bytes are sent
// before every status packet (a stray byte on the line).
class DynamixelBus : public SerialBus {
 public:
  explicit DynamixelBus(std::vector<int> ids);
  Line listens_at() const override { return {double(baud), 8, 'N', 1}; }
  struct Servo {
    std::uint8_t table[256] = {};
    bool tripped = false;
    std::chrono::steady_clock::time_point last_rx = std::chrono::steady_clock::now();
  };
  Servo servo[253];
  std::vector<int> ids;
  int packets = 0;
  int baud = 57600;
  Bytes junk;
  // Present positions as 4-byte values (any, e.g. one whose bytes need stuffing).
  void set_present(int id, std::uint32_t v);

 protected:
  Bytes on_bytes(std::span<const std::uint8_t> bytes, bool heard) override;

 private:
  void watchdogs();
  Bytes status(std::uint8_t id, std::uint8_t error, const Bytes& params) const;
  Bytes buf_;
};

}  // namespace mimic::test
