// Kondo KHR-series controllers: RCB-1 (the KHR-1 board), RCB-4, and the ICS 3.5 servo bus. Pure
// encoders/decoders; the bytes go through an FTDI USB-serial adapter (see ftdi.hpp).
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <span>
#include <vector>

#include "hw/bytes.hpp"

namespace mimic::hw::kondo {

inline constexpr std::uint16_t kVendorId = 0x165C;
inline constexpr std::uint16_t kProductUsbAdapter = 0x0002;
inline constexpr std::uint16_t kProductRcb4Cable = 0x0007;
inline constexpr std::uint16_t kProductDualUsbHs = 0x0008;

// RCB-1: 115200 8N1, 12 channels per board, IDs 0 and 1 give 24 channels. Positions in degrees
// 0..180; 255 leaves a channel unchanged. checksum = sum of the preceding bytes & 0x7F.
// Command and reply layouts from Kondo's "RCB-1 Command Ver1B" as translated by D. Albert
// (2005.02 v1): set positions replies "ID ACK"; SPD is 0..7. The position read reply (ID, 12
// positions, checksum) and the speed's direction (0 fastest, 7 slowest) agree in two
// independent public KHR-1 clients; see docs/robots.md, "What is verified".
namespace rcb1 {
inline constexpr int kChannelsPerBoard = 12;
inline constexpr std::uint8_t kUnused = 255;
inline constexpr std::uint8_t kAck = 0x06;
inline constexpr std::uint8_t kSpeedFastest = 0, kSpeedSlowest = 7;
std::uint8_t checksum(std::span<const std::uint8_t> bytes);
// FD id speed p1..p12 ck. Throws on an id other than 0/1, a speed over 7 or a position over 180
// (not 255).
Bytes set_positions(int id, std::uint8_t speed, std::span<const std::uint8_t, 12> degrees);
// The 2-byte reply to set_positions: the board's id, then ACK. Throws saying what came instead.
inline constexpr std::size_t kAckReplySize = 2;
void check_ack(int id, std::span<const std::uint8_t> reply);
Bytes read_positions(int id);  // FC id ck
inline constexpr std::size_t kReadReplySize = 14;
// The 14-byte reply: the board's id, 12 positions, checksum of the 13 before it. Throws on a
// wrong length, id or checksum, a position over 180 and an all-zero reply (no answer).
std::array<std::uint8_t, 12> parse_positions(int id, std::span<const std::uint8_t> reply);
}  // namespace rcb1

// RCB-4: 115200 8E1, [length incl. itself and the checksum] command ... [sum & 0xFF].
namespace rcb4 {
inline constexpr std::uint16_t kCentre = 7500;
inline constexpr std::uint16_t kHold = 32767;
inline constexpr std::uint16_t kFree = 32768;
inline constexpr double kUnitsPerDegree = 4000.0 / 135.0;
inline constexpr int kMaxId = 35;  // the 5-byte ID mask holds IDs 0..39; the board has 36 servos
std::uint8_t checksum(std::span<const std::uint8_t> bytes);
Bytes ack();  // 04 FE 06 08 (the ACK command and its reply)
bool is_ack(std::span<const std::uint8_t> reply);
struct ServoPosition {
  int id;
  std::uint16_t position;  // 3500..11500, or kHold / kFree
};
// 0x10: many servos at one speed; IDs must be distinct; they are sent in ascending order.
Bytes multi_servo_same_speed(std::span<const ServoPosition> servos, std::uint8_t speed);
// Validates a packet's length byte and checksum; throws mimic::Error saying what is wrong.
void check_packet(std::span<const std::uint8_t> packet);
}  // namespace rcb4

// ICS 3.5: half duplex 8E1. The adapter echoes what is sent, then the servo replies.
namespace ics {
inline constexpr std::uint16_t kMin = 3500, kMax = 11500, kCentre = 7500, kFree = 0;
inline constexpr int kMaxId = 31;
Bytes set_position(int id, std::uint16_t position);  // 80|id, hi7, lo7
inline constexpr std::size_t kReplySize = 3;
// The servo's reply id, cur_hi7, cur_lo7: returns the present position; throws when the id does
// not match or a byte has its top bit set.
std::uint16_t parse_position_reply(int id, std::span<const std::uint8_t> reply);
}  // namespace ics

}  // namespace mimic::hw::kondo
