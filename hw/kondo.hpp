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

// RCB-4: 115200 8E1. Every packet, both ways: [length, itself and the checksum included] body...
// [sum of the bytes before it & 0xFF]. Facts and their sources (docs/robots.md, "RCB-4"):
// - a command that returns no data is answered `04 <opcode> 06 <sum>` (librcb4
//   rcb4_send_command; libkondo checks byte 1 == 0x10 after a move; iory/rcb4's recorded
//   RCB-4mini replies: `04 fe 06 08` to the ACK command);
// - the board sometimes refuses a request with `04 <x> 15 <sum>` (x seen 00, 01, 02, 0b) and
//   takes the same request moments later (iory/rcb4, measured on an RCB-4mini): mimic resends
//   once;
// - a servo at OFF (0x8000) is not moved by a target until servo ON (0x7FFF, which copies the
//   measured pulse into the reference) has been sent in a packet of its own (iory/rcb4, measured);
// - the ID mask addresses ICS numbers, and ICS number = 2 x servo ID + port (port 0 = SIO1-4,
//   1 = SIO5-8; iory/rcb4's recorded records, libkondo); the board talks only to the numbers its
//   assignment table at RAM 0x0044 (one u16 per number, 0xFFFF = none) gives a record.
namespace rcb4 {
inline constexpr std::uint16_t kCentre = 7500;
inline constexpr std::uint16_t kHold = 32767;  // servo ON at the measured position
inline constexpr std::uint16_t kFree = 32768;  // servo OFF
inline constexpr double kUnitsPerDegree = 4000.0 / 135.0;
// ICS numbers 0..34: the assignment table at 0x0044 has 35 entries before the servo records at
// 0x0090 (iory/rcb4 ICS_SLOT_COUNT, libkondo MAX_SERVOS; librcb4 says 36, which the RAM map does
// not leave room for).
inline constexpr int kMaxIcs = 34;
inline constexpr std::uint8_t kOpMove = 0x00;       // MOV (RAM reads and writes)
inline constexpr std::uint8_t kOpMultiSame = 0x10;  // many servos, one speed
inline constexpr std::uint8_t kOpAck = 0xFE;
inline constexpr std::uint8_t kAck = 0x06, kNak = 0x15;
inline constexpr std::uint16_t kIcsTable = 0x0044;
inline constexpr std::uint16_t kUnassigned = 0xFFFF;
inline constexpr std::size_t kRecordMeasured = 4;  // u16: the servo's pulse (minus the trim)
std::uint8_t checksum(std::span<const std::uint8_t> bytes);
Bytes ack();  // 04 FE 06 08: the ACK command (liveness check)
// The answer to a command that returns no data.
enum class Reply { Ack, Nak };
inline constexpr std::size_t kReplySize = 4;
// `04 <opcode> 06 <sum>` -> Ack; `04 <any> 15 <sum>` -> Nak; anything else throws mimic::Error
// saying what came and what was expected.
Reply parse_reply(std::uint8_t opcode, std::span<const std::uint8_t> reply);
struct ServoPosition {
  int id;                  // the ICS number
  std::uint16_t position;  // 3500..11500, or kHold / kFree
};
// 0x10: many servos at one speed; numbers must be distinct; they are sent in ascending order.
Bytes multi_servo_same_speed(std::span<const ServoPosition> servos, std::uint8_t speed);
// MOV RAM -> COM: 0A 00 20 00 00 00 addr_lo addr_hi size sum (librcb4, libkondo, iory/rcb4).
Bytes read_ram(std::uint16_t address, std::uint8_t size);
// Its reply: [size + 3] 00 data... sum. Returns the data; throws on another length, opcode or
// checksum (a NAK is refused here: callers check for it first with is_nak()).
Bytes parse_ram_reply(std::span<const std::uint8_t> reply, std::size_t size);
bool is_nak(std::span<const std::uint8_t> reply);
// Validates a packet's length byte and checksum; throws mimic::Error saying what is wrong.
void check_packet(std::span<const std::uint8_t> packet);
}  // namespace rcb4

// ICS 3.5: half duplex 8E1 at 115200, 625000 or 1250000. The line is shared: the host first
// receives what it sent (loopback), then the servo's reply. Kondo ICS 3.5/3.6 software manual,
// p.13-15 (as cited by iory/rcb4): position command 0x80|id, pos >> 7, pos & 0x7F; reply
// R_CMD = command & 0x7F, then the present position in two 7-bit halves; 81 3A 4C -> 01 3A 4C.
// At 115200 a reply from ID 0 keeps the top bit (80 hi lo), for ICS 2.0 compatibility.
namespace ics {
inline constexpr std::uint16_t kMin = 3500, kMax = 11500, kCentre = 7500, kFree = 0;
inline constexpr int kMaxId = 31;
inline constexpr int kRates[3] = {115200, 625000, 1250000};
Bytes set_position(int id, std::uint16_t position);  // 80|id, hi7, lo7
inline constexpr std::size_t kReplySize = 3;
// The servo's reply R_CMD, cur_hi7, cur_lo7 at line rate `baud`: returns the present position;
// throws when R_CMD is not the one for `id` (ID 0 at 115200: 0x80, or 0x00), or a data byte has
// its top bit set.
std::uint16_t parse_position_reply(int id, std::span<const std::uint8_t> reply, int baud);
}  // namespace ics

}  // namespace mimic::hw::kondo
