// Byte-for-byte tests of the pure protocol encoders/decoders against every example documented in
// servo-protocols.md (no USB involved).
#include <gtest/gtest.h>

#include <array>

#include "core/base/error.hpp"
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
  EXPECT_TRUE(kondo::rcb4::is_ack(from_hex("04 FE 06 08")));
  EXPECT_FALSE(kondo::rcb4::is_ack(from_hex("04 FE 15 17")));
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
  EXPECT_NEAR(kondo::rcb4::kUnitsPerDegree * 135, 4000, 1e-9);
}

TEST(Ics, PositionCommandAndReply) {
  EXPECT_EQ(kondo::ics::set_position(0, 7500), from_hex("80 3A 4C"));
  EXPECT_EQ(kondo::ics::set_position(5, 11500), from_hex("85 59 6C"));
  EXPECT_EQ(kondo::ics::set_position(5, 0), from_hex("85 00 00"));
  EXPECT_THROW(kondo::ics::set_position(5, 3499), Error);
  EXPECT_THROW(kondo::ics::set_position(32, 7500), Error);
  EXPECT_EQ(kondo::ics::parse_position_reply(5, from_hex("05 3A 4C")), 7500);
  EXPECT_THROW(kondo::ics::parse_position_reply(4, from_hex("05 3A 4C")), Error);
  EXPECT_THROW(kondo::ics::parse_position_reply(5, from_hex("05 3A")), Error);
  EXPECT_THROW(kondo::ics::parse_position_reply(5, from_hex("05 BA 4C")), Error);
}

TEST(Dynamixel, DocumentedExamples) {
  EXPECT_EQ(dynamixel::ping(1), from_hex("FF FF FD 00 01 03 00 01 19 4E"));
  EXPECT_EQ(dynamixel::write_u32(1, dynamixel::addr::kGoalPosition, 512),
            from_hex("FF FF FD 00 01 09 00 03 74 00 00 02 00 00 CA 89"));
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
}

TEST(Ftdi, BaudDivisors) {
  // Documented: 115200 -> wValue 0x001A, wIndex 0; 1250000 -> 0x0002 / 1.
  expect_request(ftdi::set_baud(115200), 0x40, 0x03, 0x001A, 0);
  expect_request(ftdi::set_baud(1250000), 0x40, 0x03, 0x0002, 1);
  // 625000: 24e6/625000 = 38.4 eighths -> 38 = 4 + 6/8 -> frac[6] = 6 -> 0x18004.
  expect_request(ftdi::set_baud(625000), 0x40, 0x03, 0x8004, 1);
  // 57600: 416.67 -> 417 = 52 + 1/8 -> frac[1] = 3 -> 0xC034.
  expect_request(ftdi::set_baud(57600), 0x40, 0x03, 0xC034, 0);
  EXPECT_EQ(ftdi::encode_baud(3000000).encoded, 0u);
  EXPECT_EQ(ftdi::encode_baud(2000000).encoded, 1u);
  EXPECT_NEAR(ftdi::encode_baud(115200).actual_baud, 115384, 1);
  EXPECT_THROW(ftdi::set_baud(0), Error);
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
}
