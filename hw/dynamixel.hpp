// Robotis Dynamixel Protocol 2.0 (X series). Pure encoders/decoders: CRC, byte stuffing,
// instruction and status packets.
#pragma once

#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "hw/bytes.hpp"

namespace mimic::hw::dynamixel {

inline constexpr std::uint8_t kBroadcast = 0xFE;
enum Instruction : std::uint8_t {
  kPing = 0x01,
  kRead = 0x02,
  kWrite = 0x03,
  kStatus = 0x55,
  kSyncRead = 0x82,
  kSyncWrite = 0x83,
};
// X-series control table.
namespace addr {
inline constexpr std::uint16_t kOperatingMode = 11;
inline constexpr std::uint16_t kTorqueEnable = 64;
// Bus watchdog, 1 byte, 20 ms units, 0 = off. When no instruction packet arrives for that long
// the servo stops, the register reads -1 (0xFF) and the goal registers are read-only (a write
// gets a Range Error) until 0 is written to it (ROBOTIS e-Manual, X series, Bus Watchdog (98)).
inline constexpr std::uint16_t kBusWatchdog = 98;
inline constexpr std::uint16_t kProfileAcceleration = 108;
inline constexpr std::uint16_t kProfileVelocity = 112;
inline constexpr std::uint16_t kGoalPosition = 116;  // 4 bytes, 0..4095
inline constexpr std::uint16_t kPresentPosition = 132;
}  // namespace addr
inline constexpr int kPositionMax = 4095;
inline constexpr std::uint8_t kWatchdogTripped = 0xFF;
// Status error numbers (low 7 bits of the error byte, e-Manual Protocol 2.0); bit 7 is the
// hardware-error alert.
inline constexpr std::uint8_t kErrResultFail = 1, kErrInstruction = 2, kErrCrc = 3, kErrRange = 4,
                              kErrLength = 5, kErrLimit = 6, kErrAccess = 7;
std::string describe_error(std::uint8_t error);  // "data range error", "... (hardware alert)"

// CRC-16, polynomial 0x8005, initial value 0, not reflected.
std::uint16_t crc16(std::span<const std::uint8_t> bytes);
// FF FF FD -> FF FF FD FD inside the payload (instruction and parameters).
Bytes stuff(std::span<const std::uint8_t> payload);
Bytes unstuff(std::span<const std::uint8_t> payload);

// An instruction packet: FF FF FD 00 ID LEN_L LEN_H INST params CRC_L CRC_H.
Bytes packet(std::uint8_t id, std::uint8_t instruction, std::span<const std::uint8_t> params);
Bytes ping(std::uint8_t id);
Bytes write(std::uint8_t id, std::uint16_t address, std::span<const std::uint8_t> data);
Bytes write_u32(std::uint8_t id, std::uint16_t address, std::uint32_t value);
Bytes read(std::uint8_t id, std::uint16_t address, std::uint16_t length);
struct SyncItem {
  std::uint8_t id;
  std::uint32_t value;
};
// Sync write of `size` bytes (1, 2 or 4) at `address` to several servos (broadcast ID).
Bytes sync_write(std::uint16_t address, int size, std::span<const SyncItem> items);
Bytes sync_read(std::uint16_t address, std::uint16_t length, std::span<const std::uint8_t> ids);

struct Status {
  std::uint8_t id = 0;
  std::uint8_t error = 0;  // bit 7 alert; low 7 bits: 1 result fail, 2 instruction, 3 CRC, ...
  Bytes params;
};
// Finds one status packet at the start of `bytes` (skipping nothing). Returns the packet length
// in *consumed. Throws mimic::Error on a bad header, length, CRC or instruction; returns nullopt
// when more bytes are needed.
std::optional<Status> parse_status(std::span<const std::uint8_t> bytes, std::size_t* consumed);

// The receiving side as DynamixelSDK's Protocol2PacketHandler::rxPacket does it: wait for the
// 11-byte minimum, find the header FF FF FD (not followed by FD, a stuffed byte) and drop what is
// before it; drop one byte when reserved != 0, ID > 0xFC, LEN is out of range or the instruction
// is not 0x55 (a false header); then wait for LEN + 7 bytes and check the CRC. Returns a status
// packet taken from the front of `buffer` (removing it and any bytes dropped before it, counted
// in *dropped), or nullopt with *need = how many bytes `buffer` must hold before trying again.
// Throws mimic::Error on a CRC mismatch (a whole packet arrived damaged).
inline constexpr std::size_t kMaxStatusLength = 1024;
std::optional<Status> take_status(Bytes& buffer, std::size_t* need, std::size_t* dropped);
std::uint32_t le32(std::span<const std::uint8_t> b);

}  // namespace mimic::hw::dynamixel
