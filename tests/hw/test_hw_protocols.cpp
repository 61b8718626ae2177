// Byte-for-byte tests of the pure protocol encoders/decoders (no USB involved), each against the
// bytes of a named reference: the vendors' documented examples, reference libraries' test
// vectors, and replies recorded from real boards by others. The FTDI divisors are also checked
// against libftdi 1.5 itself.
#include <gtest/gtest.h>
#include <libftdi1/ftdi.h>

#include <array>

#include "base/error.hpp"
#include "hw/cdc_acm.hpp"
#include "hw/cp210x.hpp"
#include "hw/dynamixel.hpp"
#include "hw/ftdi.hpp"
#include "hw/kondo.hpp"
#include "hw/maestro.hpp"

using namespace mimic;
using namespace mimic::hw;

namespace {
void expect_request(const ControlRequest& r, int type, int req, int value, int index) {
  EXPECT_EQ(r.request_type, type);
  EXPECT_EQ(r.request, req);
  EXPECT_EQ(r.value, value);
  EXPECT_EQ(r.index, index);
}
}  // namespace

TEST(Hex, RoundTrip) {
  EXPECT_EQ(to_hex(from_hex("84 03 70 2E")), "84 03 70 2e");
  EXPECT_EQ(from_hex("ff00"), (Bytes{0xFF, 0x00}));
  EXPECT_THROW(from_hex("8g"), Error);
  EXPECT_THROW(from_hex("123"), Error);
}

TEST(Maestro, Models) {
  EXPECT_EQ(maestro::model_for(0x0089)->channels, 6);
  EXPECT_EQ(maestro::model_for(0x008A)->channels, 12);
  EXPECT_EQ(maestro::model_for(0x008B)->channels, 18);
  EXPECT_EQ(maestro::model_for(0x008C)->channels, 24);
  EXPECT_FALSE(maestro::model_for(0x1234));
}

TEST(Maestro, NativeRequests) {
  expect_request(maestro::set_target(3, 6000), 0x40, 0x85, 6000, 3);
  expect_request(maestro::set_speed(5, 20), 0x40, 0x84, 20, 5);
  expect_request(maestro::set_acceleration(5, 4), 0x40, 0x84, 4, 0x85);
  expect_request(maestro::clear_errors(), 0x40, 0x86, 0, 0);
  expect_request(maestro::set_parameter(6, 100, 2), 0x40, 0x82, 100, 0x0206);
  expect_request(maestro::get_parameter(6, 2), 0xC0, 0x81, 0, 6);
  // Serial timeout: parameter 6, 2 bytes, 10 ms units, rounded up.
  expect_request(maestro::set_serial_timeout(500), 0x40, 0x82, 50, 0x0206);
  expect_request(maestro::set_serial_timeout(495), 0x40, 0x82, 50, 0x0206);
  const auto micro = *maestro::model_for(0x0089);
  const auto mini = *maestro::model_for(0x008B);
  expect_request(maestro::get_variables(micro), 0xC0, 0x83, 0, 0);
  EXPECT_EQ(maestro::get_variables(micro).length, 98 + 7 * 6);
  expect_request(maestro::get_servo_settings(mini), 0xC0, 0x87, 0, 0);
  EXPECT_EQ(maestro::get_servo_settings(mini).length, 7 * 18);
  EXPECT_THROW(maestro::set_target(24, 6000), Error);
  EXPECT_THROW(maestro::set_target(-1, 6000), Error);
}

// pololu-usb-sdk Usc.cs: getRawParameter is 0xC0 / REQUEST_GET_PARAMETER (0x81) / 0 / parameter
// with the parameter's size as wLength; setRawParameterNoChecks puts (bytes << 8) + parameter in
// wIndex; reinitialize() is 0x40 / REQUEST_REINITIALIZE (0x90). Usc_protocol.cs:
// PARAMETER_SERIAL_MODE = 3 (1 byte), PARAMETER_SERIAL_ENABLE_CRC = 8, SERIAL_MODE_* 0..3.
TEST(Maestro, SerialModeRequests) {
  EXPECT_EQ(maestro::get_serial_mode(), (ControlRequest{0xC0, 0x81, 0, 3, 1, {}}));
  EXPECT_EQ(maestro::set_serial_mode(maestro::SerialMode::UsbDualPort),
            (ControlRequest{0x40, 0x82, 0, 0x0103, 0, {}}));
  EXPECT_EQ(maestro::set_serial_mode(maestro::SerialMode::UsbChained),
            (ControlRequest{0x40, 0x82, 1, 0x0103, 0, {}}));
  EXPECT_EQ(maestro::get_crc_enabled(), (ControlRequest{0xC0, 0x81, 0, 8, 1, {}}));
  EXPECT_EQ(maestro::set_crc_enabled(false), (ControlRequest{0x40, 0x82, 0, 0x0108, 0, {}}));
  EXPECT_EQ(maestro::reinitialize(), (ControlRequest{0x40, 0x90, 0, 0, 0, {}}));
  // Guide 5.a: the Command Port takes commands in USB Dual Port and USB Chained only.
  EXPECT_TRUE(maestro::command_port_works(maestro::SerialMode::UsbDualPort));
  EXPECT_TRUE(maestro::command_port_works(maestro::SerialMode::UsbChained));
  EXPECT_FALSE(maestro::command_port_works(maestro::SerialMode::UartDetectBaudRate));
  EXPECT_FALSE(maestro::command_port_works(maestro::SerialMode::UartFixedBaudRate));
  EXPECT_EQ(maestro::describe(maestro::SerialMode::UartDetectBaudRate), "UART, detect baud rate");
  EXPECT_EQ(maestro::parse_u8_parameter(from_hex("02"), "serial mode"), 2);
  EXPECT_THROW(maestro::parse_u8_parameter(Bytes{}, "serial mode"), Error);
}

TEST(Maestro, ParsesServoStatusAndErrors) {
  const auto micro = *maestro::model_for(0x0089);
  Bytes v(98 + 7 * 6, 0);
  v[2] = 0x21;  // signal error | serial timeout
  // servo 2: position 6000 (0x1770), target 7000 (0x1B58), speed 10, accel 3
  const std::size_t at = 98 + 2 * 7;
  v[at] = 0x70, v[at + 1] = 0x17, v[at + 2] = 0x58, v[at + 3] = 0x1B, v[at + 4] = 10, v[at + 6] = 3;
  const auto s = maestro::parse_servos(micro, v);
  ASSERT_EQ(s.size(), 6u);
  EXPECT_EQ(s[2].position, 6000);
  EXPECT_EQ(s[2].target, 7000);
  EXPECT_EQ(s[2].speed, 10);
  EXPECT_EQ(s[2].acceleration, 3);
  EXPECT_EQ(maestro::parse_errors(v), 0x21);
  EXPECT_EQ(maestro::describe_errors(0x21), "signal error, serial timeout error");
  v.resize(100);
  EXPECT_THROW(maestro::parse_servos(micro, v), Error);
  EXPECT_THROW(maestro::parse_errors(Bytes{1, 2}), Error);
}

TEST(Maestro, CompactProtocol) {
  // Documented: channel 3 at 1500 us -> 84 03 70 2E.
  EXPECT_EQ(maestro::compact::set_target(3, 6000), from_hex("84 03 70 2E"));
  EXPECT_EQ(maestro::compact::set_speed(3, 140), from_hex("87 03 0C 01"));
  EXPECT_EQ(maestro::compact::set_acceleration(3, 4), from_hex("89 03 04 00"));
  EXPECT_EQ(maestro::compact::get_position(3), from_hex("90 03"));
  EXPECT_EQ(maestro::compact::get_errors(), from_hex("A1"));
  EXPECT_EQ(maestro::compact::go_home(), from_hex("A2"));
  const std::uint16_t t[2] = {6000, 7000};
  EXPECT_EQ(maestro::compact::set_multiple_targets(3, t), from_hex("9F 02 03 70 2E 58 36"));
  EXPECT_EQ(maestro::compact::parse_u16(from_hex("70 17")), 6000);
  EXPECT_THROW(maestro::compact::parse_u16(from_hex("70")), Error);
  EXPECT_THROW(maestro::compact::set_target(3, 0x4000), Error);
}

TEST(Rcb1, SetAndReadPositions) {
  std::array<std::uint8_t, 12> p;
  p.fill(90);
  p[11] = kondo::rcb1::kUnused;
  const Bytes b = kondo::rcb1::set_positions(0, 5, p);
  ASSERT_EQ(b.size(), 16u);
  // FD + 0 + 5 + 11*90 + 255 = 253 + 5 + 990 + 255 = 1503 = 0x5DF -> 0x5F
  EXPECT_EQ(to_hex(b), "fd 00 05 5a 5a 5a 5a 5a 5a 5a 5a 5a 5a 5a ff 5f");
  EXPECT_EQ(kondo::rcb1::read_positions(1), from_hex("FC 01 7D"));
  // The command reference's own checksum example (Set RCB-1 ID): (FF + 5A + 02) & 7F = 5B.
  EXPECT_EQ(kondo::rcb1::checksum(from_hex("FF 5A 02")), 0x5B);
  p[0] = 181;
  EXPECT_THROW(kondo::rcb1::set_positions(0, 5, p), Error);
  p[0] = 90;
  EXPECT_THROW(kondo::rcb1::set_positions(2, 5, p), Error);
  // SPD is 0 (fastest) .. 7 (slowest).
  EXPECT_NO_THROW(kondo::rcb1::set_positions(1, 7, p));
  EXPECT_THROW(kondo::rcb1::set_positions(1, 8, p), Error);
}

TEST(Rcb1, RepliesCarryTheBoardId) {
  // Set positions: "ID ACK".
  EXPECT_NO_THROW(kondo::rcb1::check_ack(0, from_hex("00 06")));
  EXPECT_NO_THROW(kondo::rcb1::check_ack(1, from_hex("01 06")));
  try {
    kondo::rcb1::check_ack(1, from_hex("00 06"));
    ADD_FAILURE() << "a reply from the other board was accepted";
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "rcb1: board 1 replied 00 06, expected 01 06");
  }
  EXPECT_THROW(kondo::rcb1::check_ack(0, from_hex("06")), Error);  // a bare ACK
  EXPECT_THROW(kondo::rcb1::check_ack(0, from_hex("00 15")), Error);

  // Read positions: ID, 12 positions, (sum of the 13) & 7F. Board 1 at 80..91 degrees:
  // 1 + (80 + 91) * 6 = 1027 = 0x403 -> 0x03.
  const Bytes reply = from_hex("01 50 51 52 53 54 55 56 57 58 59 5A 5B 03");
  const auto pos = kondo::rcb1::parse_positions(1, reply);
  EXPECT_EQ(pos[0], 80);
  EXPECT_EQ(pos[11], 91);
  EXPECT_THROW(kondo::rcb1::parse_positions(0, reply), Error);  // from the other board
  Bytes bad = reply;
  bad[13] ^= 1;
  EXPECT_THROW(kondo::rcb1::parse_positions(1, bad), Error);
  bad = reply;
  bad.pop_back();
  EXPECT_THROW(kondo::rcb1::parse_positions(1, bad), Error);
  // The old reading (a command echo FC first) is refused: FC is not a board id.
  bad = reply;
  bad[0] = 0xFC;
  bad[13] = kondo::rcb1::checksum(std::span(bad).first(13));
  EXPECT_THROW(kondo::rcb1::parse_positions(1, bad), Error);
  // An all-zero reply passes the checksum but is no answer.
  EXPECT_THROW(kondo::rcb1::parse_positions(0, Bytes(14, 0)), Error);
  // A special (non-degree) value.
  bad = reply;
  bad[3] = 0xDD;
  bad[13] = kondo::rcb1::checksum(std::span(bad).first(13));
  EXPECT_THROW(kondo::rcb1::parse_positions(1, bad), Error);
}

TEST(Rcb4, DocumentedExamples) {
  EXPECT_EQ(kondo::rcb4::ack(), from_hex("04 FE 06 08"));
  // IDs 1 and 2 to 7500 and 8000, given out of order: sorted on the wire.
  const kondo::rcb4::ServoPosition s[2] = {{2, 8000}, {1, 7500}};
  const Bytes b = kondo::rcb4::multi_servo_same_speed(s, 0x7F);
  EXPECT_EQ(b, from_hex("0D 10 06 00 00 00 00 7F 4C 1D 40 1F 6A"));
  EXPECT_NO_THROW(kondo::rcb4::check_packet(b));
  Bytes bad = b;
  bad[8] ^= 1;
  EXPECT_THROW(kondo::rcb4::check_packet(bad), Error);
  const kondo::rcb4::ServoPosition dup[2] = {{1, 7500}, {1, 8000}};
  EXPECT_THROW(kondo::rcb4::multi_servo_same_speed(dup, 1), Error);
  const kondo::rcb4::ServoPosition high[1] = {{33, 7500}};
  EXPECT_EQ(kondo::rcb4::multi_servo_same_speed(high, 1)[6], 0x02);  // bit 1 of byte 4
  const kondo::rcb4::ServoPosition beyond[1] = {{35, 7500}};         // the table has numbers 0..34
  EXPECT_THROW(kondo::rcb4::multi_servo_same_speed(beyond, 1), Error);
  EXPECT_NEAR(kondo::rcb4::kUnitsPerDegree * 135, 4000, 1e-9);
}

// iory/rcb4 tests/rcb4_tests/test_protocol_rcb4mini.py and test_protocol_framing.py: vectors
// captured from rcb4's RCB4Interface (ICS numbers, hold 32767 and free 32768 in the pulse field).
TEST(Rcb4, MovesMatchIoryRcb4) {
  const kondo::rcb4::ServoPosition a[6] = {{2, 7500},   {5, 8000},   {8, 7000},
                                           {10, 32767}, {18, 32768}, {30, 11500}};
  EXPECT_EQ(to_hex(kondo::rcb4::multi_servo_same_speed(a, 6)),
            to_hex(from_hex("15102405044000064c1d401f581bff7f0080ec2ce9")));
  const kondo::rcb4::ServoPosition b[5] = {
      {0, 7500}, {1, 8000}, {5, 7000}, {23, 32767}, {30, 32768}};
  EXPECT_EQ(to_hex(kondo::rcb4::multi_servo_same_speed(b, 127)),
            to_hex(from_hex("131023008040007f4c1d401f581bff7f0080be")));
  const kondo::rcb4::ServoPosition c[3] = {{5, 7000}, {0, 7500}, {1, 8000}};  // sorted by number
  EXPECT_EQ(to_hex(kondo::rcb4::multi_servo_same_speed(c, 1)),
            to_hex(from_hex("0f102300000000014c1d401f581b7e")));
  // RAM reads (MOV RAM -> COM), same source.
  EXPECT_EQ(to_hex(kondo::rcb4::read_ram(0x0000, 2)), to_hex(from_hex("0a00200000000000022c")));
  EXPECT_EQ(to_hex(kondo::rcb4::read_ram(0x0044, 70)), to_hex(from_hex("0a0020000000440046b4")));
  EXPECT_EQ(to_hex(kondo::rcb4::read_ram(0x0092, 126)), to_hex(from_hex("0a002000000092007e3a")));
}

// The board's answer to a command without data is 04 <opcode> 06 <sum>: librcb4
// rcb4_send_command reads "0x04, CMD, ACK|NAK, SUM" and checks byte 1 against the command;
// libkondo's kondo_send_ics_pos checks byte 1 == 0x10 (RCB4_CMD_ICS); iory/rcb4 recorded 04 fe 06
// 08 to the ACK command and [00, 06] (04 00 06 0a) to a RAM write. A refusal is 04 <x> 15 <sum>,
// x seen 00, 01, 02 and 0b on an RCB-4mini (iory/rcb4 references.md).
TEST(Rcb4, RepliesEchoTheOpcode) {
  using R = kondo::rcb4::Reply;
  EXPECT_EQ(kondo::rcb4::parse_reply(0x10, from_hex("04 10 06 1A")), R::Ack);
  EXPECT_EQ(kondo::rcb4::parse_reply(0xFE, from_hex("04 FE 06 08")), R::Ack);
  EXPECT_EQ(kondo::rcb4::parse_reply(0x00, from_hex("04 00 06 0A")), R::Ack);
  // What mimic used to expect after every packet is the ACK command's reply, not a move's.
  try {
    kondo::rcb4::parse_reply(0x10, from_hex("04 FE 06 08"));
    ADD_FAILURE() << "the ACK command's reply was taken for a move's";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("expected 04 10 06 1a"), std::string::npos) << e.what();
  }
  for (const char* nak : {"04 00 15 19", "04 01 15 1A", "04 02 15 1B", "04 0B 15 24"})
    EXPECT_EQ(kondo::rcb4::parse_reply(0x10, from_hex(nak)), R::Nak) << nak;
  EXPECT_TRUE(kondo::rcb4::is_nak(from_hex("04 01 15 1A")));
  EXPECT_FALSE(kondo::rcb4::is_nak(from_hex("04 01 15 1B")));  // checksum
  EXPECT_THROW(kondo::rcb4::parse_reply(0x10, from_hex("04 10 06 1B")), Error);
  EXPECT_THROW(kondo::rcb4::parse_reply(0x10, from_hex("04 10 06")), Error);
  EXPECT_THROW(kondo::rcb4::parse_reply(0x10, Bytes{}), Error);
}

// Replies recorded from an RCB-4mini (iory/rcb4 test_protocol_rcb4mini.py): the config word, the
// ICS assignment table (ICS numbers 2, 5, 8, 10, 18, 30 assigned, records at 0x0090 + 20 n) and
// the record of ICS 2 (ID 1, trim 0, measured 0x27C2, reference 0x8000 = OFF).
TEST(Rcb4, ParsesRecordedRamReplies) {
  EXPECT_EQ(kondo::rcb4::parse_ram_reply(from_hex("05009bc363"), 2), from_hex("9b c3"));
  const Bytes table = kondo::rcb4::parse_ram_reply(
      from_hex("4900ffffffffb800fffffffff400ffffffff3001ffff5801ffffffffffffffff"
               "fffffffffffff801ffffffffffffffffffffffffffffffffffffffffffffe802"
               "ffffffffffffffff28"),
      70);
  ASSERT_EQ(table.size(), 70u);
  for (int n = 0; n < 35; ++n) {
    const unsigned entry = table[std::size_t(2 * n)] | table[std::size_t(2 * n + 1)] << 8;
    const bool assigned = n == 2 || n == 5 || n == 8 || n == 10 || n == 18 || n == 30;
    EXPECT_EQ(entry, assigned ? 0x0090u + 20u * unsigned(n) : kondo::rcb4::kUnassigned) << n;
  }
  const Bytes rec =
      kondo::rcb4::parse_ram_reply(from_hex("170000010000c227008000c227000000ffff01ffff0168"), 20);
  EXPECT_EQ(rec[1], 1);  // ICS 2 = 2 x ID 1 + port 0
  EXPECT_EQ(rec[kondo::rcb4::kRecordMeasured] | rec[kondo::rcb4::kRecordMeasured + 1] << 8, 0x27C2);
  EXPECT_EQ(rec[6] | rec[7] << 8, kondo::rcb4::kFree);
  EXPECT_THROW(kondo::rcb4::parse_ram_reply(from_hex("05009bc364"), 2), Error);  // checksum
  EXPECT_THROW(kondo::rcb4::parse_ram_reply(from_hex("05009bc363"), 3), Error);  // length
  EXPECT_THROW(kondo::rcb4::parse_ram_reply(from_hex("04011519"), 2), Error);    // a NAK
}

// Kondo ICS 3.5/3.6 software manual (Ver 2.6) p.13-15, as iory/rcb4 cites and tests it: ID 1 to
// 7500 is 81 3A 4C, answered 01 3A 4C (R_CMD = command & 0x7F); at 115.2 kbit/s a position reply
// from ID 0 keeps its top bit.
TEST(Ics, PositionCommandAndReply) {
  EXPECT_EQ(kondo::ics::set_position(1, 7500), from_hex("81 3A 4C"));
  EXPECT_EQ(kondo::ics::set_position(0, 7500), from_hex("80 3A 4C"));
  EXPECT_EQ(kondo::ics::set_position(5, 11500), from_hex("85 59 6C"));
  EXPECT_EQ(kondo::ics::set_position(5, 0), from_hex("85 00 00"));
  EXPECT_THROW(kondo::ics::set_position(5, 3499), Error);
  EXPECT_THROW(kondo::ics::set_position(32, 7500), Error);
  for (int baud : kondo::ics::kRates) {
    EXPECT_EQ(kondo::ics::parse_position_reply(1, from_hex("01 3A 4C"), baud), 7500) << baud;
    EXPECT_EQ(kondo::ics::parse_position_reply(0, from_hex("00 3A 4C"), baud), 7500) << baud;
    // iory/rcb4 test_bad_position_replies_raise: another servo's reply, a read reply.
    EXPECT_THROW(kondo::ics::parse_position_reply(1, from_hex("02 3A 4C"), baud), Error);
    EXPECT_THROW(kondo::ics::parse_position_reply(1, from_hex("21 3A 4C"), baud), Error);
    EXPECT_THROW(kondo::ics::parse_position_reply(1, from_hex("01 3A"), baud), Error);
    EXPECT_THROW(kondo::ics::parse_position_reply(1, from_hex("01 BA 4C"), baud), Error);
  }
  // ID 0: 80 3A 4C at 115200 (it used to be refused: "reply from id 0, expected 0"), and only
  // there.
  EXPECT_EQ(kondo::ics::parse_position_reply(0, from_hex("80 3A 4C"), 115200), 7500);
  EXPECT_THROW(kondo::ics::parse_position_reply(0, from_hex("80 3A 4C"), 625000), Error);
  EXPECT_THROW(kondo::ics::parse_position_reply(0, from_hex("80 3A 4C"), 1250000), Error);
  EXPECT_THROW(kondo::ics::parse_position_reply(1, from_hex("81 3A 4C"), 115200), Error);
}

TEST(Dynamixel, DocumentedExamples) {
  EXPECT_EQ(dynamixel::ping(1), from_hex("FF FF FD 00 01 03 00 01 19 4E"));
  EXPECT_EQ(dynamixel::write_u32(1, dynamixel::addr::kGoalPosition, 512),
            from_hex("FF FF FD 00 01 09 00 03 74 00 00 02 00 00 CA 89"));
}

// ROBOTIS e-Manual, Protocol 2.0 examples: Read Present Position of ID 1, its status (position
// 166), Sync Read of IDs 1 and 2, ID 2's status in it (0x081F), and the ping status of an XM430
// (model 1030, firmware 38).
TEST(Dynamixel, EManualReadAndStatusPackets) {
  EXPECT_EQ(dynamixel::read(1, dynamixel::addr::kPresentPosition, 4),
            from_hex("FF FF FD 00 01 07 00 02 84 00 04 00 1D 15"));
  const std::uint8_t ids[2] = {1, 2};
  EXPECT_EQ(dynamixel::sync_read(dynamixel::addr::kPresentPosition, 4, ids),
            from_hex("FF FF FD 00 FE 09 00 82 84 00 04 00 01 02 CE FA"));
  std::size_t used = 0;
  auto s = dynamixel::parse_status(from_hex("FF FF FD 00 01 08 00 55 00 A6 00 00 00 8C C0"), &used);
  ASSERT_TRUE(s);
  EXPECT_EQ(used, 15u);
  EXPECT_EQ(dynamixel::le32(s->params), 166u);
  s = dynamixel::parse_status(from_hex("FF FF FD 00 02 08 00 55 00 1F 08 00 00 BA BE"), &used);
  ASSERT_TRUE(s);
  EXPECT_EQ(s->id, 2);
  EXPECT_EQ(dynamixel::le32(s->params), 0x081Fu);
  s = dynamixel::parse_status(from_hex("FF FF FD 00 01 07 00 55 00 06 04 26 65 5D"), &used);
  ASSERT_TRUE(s);
  EXPECT_EQ(s->params, from_hex("06 04 26"));
}

// DynamixelSDK Protocol2PacketHandler::rxPacket: wait for 11 bytes, find FF FF FD not followed by
// FD, drop what is before it, drop one byte when reserved/ID/LEN/instruction do not fit, wait for
// LEN + 7 bytes, check the CRC. A status carries LEN over its stuffed bytes (e-Manual, byte
// stuffing: FF FF FD in the payload is sent FF FF FD FD), so it is longer than 11 + n.
TEST(Dynamixel, TakesStatusAfterJunkAndWithStuffing) {
  const Bytes e_manual = from_hex("FF FF FD 00 01 08 00 55 00 A6 00 00 00 8C C0");
  std::size_t need = 0, dropped = 0;
  // One stray leading byte, a false header (FF FF FD FD is a stuffed sequence, not a header),
  // and a header-like run with a bad reserved byte, then the e-Manual's status.
  Bytes buf = from_hex("00 FF FF FD FD 42 FF FF FD 01");
  buf.insert(buf.end(), e_manual.begin(), e_manual.end());
  auto s = dynamixel::take_status(buf, &need, &dropped);
  ASSERT_TRUE(s);
  EXPECT_EQ(dropped, 10u);
  EXPECT_EQ(dynamixel::le32(s->params), 166u);
  EXPECT_TRUE(buf.empty());
  // Too short yet: how much is needed.
  buf = Bytes(e_manual.begin(), e_manual.begin() + 9);
  EXPECT_FALSE(dynamixel::take_status(buf, &need, &dropped));
  EXPECT_EQ(need, 11u);
  buf = Bytes(e_manual.begin(), e_manual.begin() + 12);
  EXPECT_FALSE(dynamixel::take_status(buf, &need, &dropped));
  EXPECT_EQ(need, 15u);
  // A present position whose bytes are FF FF FD 00: the status is stuffed to 16 bytes (LEN 9),
  // built by the e-Manual's rule with the CRC above (pinned to the e-Manual's examples).
  Bytes stuffed = from_hex("FF FF FD 00 01 09 00 55 00 FF FF FD FD 00");
  const std::uint16_t crc = dynamixel::crc16(stuffed);
  stuffed.push_back(std::uint8_t(crc)), stuffed.push_back(std::uint8_t(crc >> 8));
  EXPECT_EQ(dynamixel::packet(1, dynamixel::kStatus, from_hex("00 FF FF FD 00")), stuffed);
  buf = stuffed;
  s = dynamixel::take_status(buf, &need, &dropped);
  ASSERT_TRUE(s);
  EXPECT_EQ(s->params, from_hex("FF FF FD 00"));
  EXPECT_EQ(dynamixel::le32(s->params), 0x00FDFFFFu);
  // A whole packet with a bad CRC is an error, not a resync.
  buf = e_manual;
  buf.back() ^= 1;
  EXPECT_THROW(dynamixel::take_status(buf, &need, &dropped), Error);
}

TEST(Dynamixel, StuffingRoundTrips) {
  const Bytes payload = from_hex("03 FF FF FD 01 FF FF FD FD");
  const Bytes s = dynamixel::stuff(payload);
  EXPECT_EQ(s, from_hex("03 FF FF FD FD 01 FF FF FD FD FD"));
  EXPECT_EQ(dynamixel::unstuff(s), payload);
  // The packet's LEN counts the stuffed bytes.
  const std::uint8_t data[3] = {0xFF, 0xFF, 0xFD};
  const Bytes p = dynamixel::write(1, 0x0100, data);
  EXPECT_EQ(p[5], 3 + 2 + 3 + 1);  // inst + addr + data + stuffed FD + ... (LEN = params + 3)
  EXPECT_EQ(p[5] + 7u, p.size());
}

TEST(Dynamixel, SyncWriteAndStatus) {
  const dynamixel::SyncItem items[2] = {{1, 0x010203}, {2, 2048}};
  const Bytes b = dynamixel::sync_write(dynamixel::addr::kGoalPosition, 4, items);
  EXPECT_EQ(b[4], 0xFE);
  EXPECT_EQ(b[7], 0x83);
  EXPECT_EQ(to_hex(std::span(b).subspan(8, 14)), "74 00 04 00 01 03 02 01 00 02 00 08 00 00");
  // A status packet built with the same framing parses back.
  const std::uint8_t params[5] = {0x00, 0x00, 0x02, 0x00, 0x00};  // error 0, position 512
  Bytes st = dynamixel::packet(1, dynamixel::kStatus, params);
  std::size_t used = 0;
  auto s = dynamixel::parse_status(st, &used);
  ASSERT_TRUE(s);
  EXPECT_EQ(used, st.size());
  EXPECT_EQ(s->id, 1);
  EXPECT_EQ(s->error, 0);
  EXPECT_EQ(dynamixel::le32(s->params), 512u);
  EXPECT_FALSE(dynamixel::parse_status(std::span(st).first(8), &used));
  st[st.size() - 1] ^= 0xFF;
  EXPECT_THROW(dynamixel::parse_status(st, &used), Error);
  EXPECT_THROW(dynamixel::parse_status(from_hex("FF FF FE 00 01 03 00 55"), &used), Error);
  EXPECT_EQ(dynamixel::describe_error(0x04), "data range error");
  EXPECT_EQ(dynamixel::describe_error(0x80), "no error (hardware error alert)");
}

TEST(Ftdi, BaudDivisors) {
  using C = ftdi::Chip;
  // Documented: 115200 -> wValue 0x001A, wIndex 0; 1250000 -> 0x0002 / 1 (3 MHz chips).
  expect_request(ftdi::set_baud(115200, C::R), 0x40, 0x03, 0x001A, 0);
  expect_request(ftdi::set_baud(1250000, C::R), 0x40, 0x03, 0x0002, 1);
  // 625000: 24e6/625000 = 38.4 eighths -> 38 = 4 + 6/8 -> code 6 -> 0x18004.
  expect_request(ftdi::set_baud(625000, C::R), 0x40, 0x03, 0x8004, 1);
  // 57600: 416.67 -> 417 = 52 + 1/8 -> code 3 -> 0xC034.
  expect_request(ftdi::set_baud(57600, C::R), 0x40, 0x03, 0xC034, 0);
  // An FT2232D is a 3 MHz chip: the same divisors, not the H chips' (wIndex as libftdi 1.5).
  expect_request(ftdi::set_baud(115200, C::FT2232C), 0x40, 0x03, 0x001A, 0);
  // An FT2232H at 115200: 12 MHz / 115200 = 104.17 -> 104 + 1/8: wValue 0xC068, wIndex bit 9
  // (the 12 MHz clock) | port A.
  expect_request(ftdi::set_baud(115200, C::FT2232H), 0x40, 0x03, 0xC068, 0x0201);
  EXPECT_EQ(ftdi::encode_baud(3000000, C::R).encoded, 0u);
  EXPECT_EQ(ftdi::encode_baud(2000000, C::R).encoded, 1u);
  EXPECT_EQ(ftdi::encode_baud(115200, C::R).actual_baud, 115385);  // libftdi rounds up
  EXPECT_THROW(ftdi::set_baud(0, C::R), Error);
  // 2.5 Mbaud is neither 3 nor 2 (both 20 % off): refused, saying the nearest.
  try {
    ftdi::set_baud(2500000, C::R);
    ADD_FAILURE() << "2.5 Mbaud accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("nearest rate is 2000000"), std::string::npos) << e.what();
  }
}

// libftdi 1.5 ftdi_usb_open_dev: the family from bcdDevice, a BM without a serial number
// reporting 0x0200.
TEST(Ftdi, ChipFromBcdDeviceAsLibftdi) {
  using C = ftdi::Chip;
  EXPECT_EQ(ftdi::chip_from_bcd(0x0200, true), C::AM);
  EXPECT_EQ(ftdi::chip_from_bcd(0x0200, false), C::BM);
  EXPECT_EQ(ftdi::chip_from_bcd(0x0400, true), C::BM);
  EXPECT_EQ(ftdi::chip_from_bcd(0x0500, true), C::FT2232C);
  EXPECT_EQ(ftdi::chip_from_bcd(0x0600, true), C::R);
  EXPECT_EQ(ftdi::chip_from_bcd(0x0700, true), C::FT2232H);
  EXPECT_EQ(ftdi::chip_from_bcd(0x0800, true), C::FT4232H);
  EXPECT_EQ(ftdi::chip_from_bcd(0x0900, true), C::FT232H);
  EXPECT_EQ(ftdi::chip_from_bcd(0x1000, true), C::FT230X);
  EXPECT_FALSE(ftdi::chip_from_bcd(0x2800, true));
  EXPECT_FALSE(ftdi::chip_from_bcd(0x0100, true));
}

// Every family, every rate from 100 baud to 12 Mbaud in small steps: wValue, wIndex and the
// actual rate equal libftdi 1.5's own ftdi_convert_baudrate (exported for its unit tests as
// convert_baudrate_UT_export), port A.
extern "C" int convert_baudrate_UT_export(int baudrate, struct ftdi_context* ftdi,
                                          unsigned short* value, unsigned short* index);
TEST(Ftdi, DivisorsEqualLibftdi15ForEveryChip) {
  const std::pair<ftdi_chip_type, ftdi::Chip> types[] = {
      {TYPE_AM, ftdi::Chip::AM},         {TYPE_BM, ftdi::Chip::BM},
      {TYPE_2232C, ftdi::Chip::FT2232C}, {TYPE_R, ftdi::Chip::R},
      {TYPE_2232H, ftdi::Chip::FT2232H}, {TYPE_4232H, ftdi::Chip::FT4232H},
      {TYPE_232H, ftdi::Chip::FT232H},   {TYPE_230X, ftdi::Chip::FT230X}};
  int compared = 0;
  for (const auto& [lib_type, chip] : types) {
    ftdi_context* f = ftdi_new();
    ASSERT_NE(f, nullptr);
    f->type = lib_type;
    f->index = INTERFACE_A;
    for (int b = 100; b <= 12000000; b = b < 3000 ? b + 7 : int(b * 1.003) + 1) {
      unsigned short value = 0, index = 0;
      const int actual = convert_baudrate_UT_export(b, f, &value, &index);
      const ftdi::BaudEncoding e = ftdi::encode_baud(b, chip);
      ASSERT_EQ(e.actual_baud, actual) << ftdi::chip_name(chip) << " at " << b;
      if (std::abs(double(actual) - b) <= 0.03 * b) {
        const ControlRequest r = ftdi::set_baud(b, chip);
        ASSERT_EQ(r.value, value) << ftdi::chip_name(chip) << " at " << b;
        ASSERT_EQ(r.index, index) << ftdi::chip_name(chip) << " at " << b;
      } else {
        EXPECT_THROW(ftdi::set_baud(b, chip), Error) << ftdi::chip_name(chip) << " at " << b;
      }
      ++compared;
    }
    ftdi_free(f);
  }
  EXPECT_GT(compared, 20000);
}

TEST(Ftdi, LineFormatLatencyPurge) {
  EXPECT_EQ(ftdi::line_format_value(ftdi::k8E1), 0x0208);
  EXPECT_EQ(ftdi::line_format_value(ftdi::k8N1), 0x0008);
  expect_request(ftdi::set_line_format(ftdi::k8E1), 0x40, 0x04, 0x0208, 1);
  expect_request(ftdi::set_latency(1), 0x40, 0x09, 1, 1);
  expect_request(ftdi::reset(), 0x40, 0x00, 0, 1);
  expect_request(ftdi::purge_rx(), 0x40, 0x00, 2, 1);
  expect_request(ftdi::purge_tx(), 0x40, 0x00, 1, 1);
  EXPECT_THROW(ftdi::set_latency(0), Error);
}

TEST(Ftdi, StripsTwoStatusBytesPerPacket) {
  Bytes out;
  // Two 4-byte packets: [31 60 aa bb] [31 60 cc]
  EXPECT_EQ(ftdi::strip_status(from_hex("31 60 AA BB 31 60 CC"), 4, out), 0x6031);
  EXPECT_EQ(out, from_hex("AA BB CC"));
  out.clear();
  EXPECT_EQ(ftdi::strip_status(from_hex("31 60"), 64, out), 0x6031);
  EXPECT_TRUE(out.empty());
  EXPECT_EQ(ftdi::strip_status({}, 64, out), -1);
}

TEST(CdcAcm, LineCodingAndControlLines) {
  const ControlRequest r = cdc_acm::set_line_coding(115200, 8, cdc_acm::Parity::Even);
  expect_request(r, 0x21, 0x20, 0, 0);
  EXPECT_EQ(r.data, from_hex("00 C2 01 00 00 02 08"));
  expect_request(cdc_acm::set_control_line_state(true, true), 0x21, 0x22, 3, 0);
  expect_request(cdc_acm::set_control_line_state(true, false, 2), 0x21, 0x22, 1, 2);
}

// Silicon Labs AN571 requests; 8E1 = 0x0820 as in the protocol notes.
TEST(Cp210x, VendorRequests) {
  EXPECT_EQ(cp210x::ifc_enable(true), (ControlRequest{0x41, 0x00, 1, 0, 0, {}}));
  EXPECT_EQ(cp210x::ifc_enable(false), (ControlRequest{0x41, 0x00, 0, 0, 0, {}}));
  EXPECT_EQ(cp210x::set_baudrate(115200),
            (ControlRequest{0x41, 0x1E, 0, 0, 4, {0x00, 0xC2, 0x01, 0x00}}));
  EXPECT_EQ(to_hex(cp210x::set_baudrate(1250000).data), "d0 12 13 00");
  EXPECT_EQ(cp210x::line_ctl_value(ftdi::k8E1), 0x0820);
  EXPECT_EQ(cp210x::line_ctl_value(ftdi::k8N1), 0x0800);
  EXPECT_EQ(cp210x::line_ctl_value({7, ftdi::Parity::Odd, ftdi::StopBits::Two}), 0x0712);
  EXPECT_EQ(cp210x::set_line_ctl(ftdi::k8E1, 1), (ControlRequest{0x41, 0x03, 0x0820, 1, 0, {}}));
  EXPECT_EQ(cp210x::purge(), (ControlRequest{0x41, 0x12, 0x000F, 0, 0, {}}));
  EXPECT_THROW(cp210x::set_baudrate(0), Error);
  EXPECT_THROW(cp210x::set_baudrate(4000000), Error);
  EXPECT_THROW(cp210x::line_ctl_value({9, ftdi::Parity::None, ftdi::StopBits::One}), Error);
  // Linux cp210x driver: GET_BAUDRATE 0x1D (interface to host, 4 bytes); GET_PARTNUM vendor
  // request 0xFF, wValue 0x370B, device to host, 1 byte.
  EXPECT_EQ(cp210x::get_baudrate(), (ControlRequest{0xC1, 0x1D, 0, 0, 4, {}}));
  EXPECT_EQ(cp210x::get_partnum(), (ControlRequest{0xC0, 0xFF, 0x370B, 0, 1, {}}));
  EXPECT_EQ(cp210x::parse_baudrate(from_hex("00 C2 01 00")), 115200u);
  EXPECT_THROW(cp210x::parse_baudrate(from_hex("00 C2 01")), Error);
}

// Silicon Labs AN205 Table 1 as the Linux driver carries it (cp210x_an205_table1) for the
// CP2101/2/3, and the driver's CP2104 / CP2102N divider (48 MHz / (2 x prescale x div)).
TEST(Cp210x, ActualRatesPerAn205) {
  using P = cp210x::Part;
  EXPECT_EQ(cp210x::actual_rate(P::CP2102, 115200), 115200u);
  EXPECT_EQ(cp210x::actual_rate(P::CP2102, 117028), 115200u);  // a range's top
  EXPECT_EQ(cp210x::actual_rate(P::CP2102, 117029), 128000u);
  EXPECT_EQ(cp210x::actual_rate(P::CP2102, 57600), 57600u);
  EXPECT_EQ(cp210x::actual_rate(P::CP2102, 625000), 576000u);   // ICS at 625 k: 7.8 % slow
  EXPECT_EQ(cp210x::actual_rate(P::CP2102, 1000000), 921600u);  // Dynamixel at 1 M: 7.8 % slow
  EXPECT_EQ(cp210x::actual_rate(P::CP2102, 1250000), 0u);       // over the CP2102's top rate
  EXPECT_EQ(cp210x::actual_rate(P::CP2101, 1000000), 0u);
  EXPECT_EQ(cp210x::actual_rate(P::Unknown, 625000), 576000u);
  // CP2104: round(48e6 / (2 x 1.25e6)) = 19 -> 48e6 / 38 = 1263158 (1.1 % off).
  EXPECT_EQ(cp210x::actual_rate(P::CP2104, 1250000), 1263158u);
  EXPECT_EQ(cp210x::actual_rate(P::CP2104, 625000), 631579u);
  EXPECT_EQ(cp210x::actual_rate(P::CP2104, 1000000), 1000000u);
  EXPECT_EQ(cp210x::actual_rate(P::CP2102N_QFN28, 3000000), 3000000u);
  EXPECT_EQ(cp210x::actual_rate(P::CP2104, 300), 300u);  // prescale 4
}
