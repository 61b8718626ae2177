#include "hw/kondo.hpp"

#include <algorithm>
#include <cstdio>
#include <numeric>
#include <string>

#include "base/error.hpp"

namespace mimic::hw::kondo {

namespace {
unsigned sum(std::span<const std::uint8_t> b) { return std::accumulate(b.begin(), b.end(), 0u); }
}  // namespace

namespace rcb1 {
std::uint8_t checksum(std::span<const std::uint8_t> bytes) {
  return std::uint8_t(sum(bytes) & 0x7F);
}

Bytes set_positions(int id, std::uint8_t speed, std::span<const std::uint8_t, 12> degrees) {
  if (id != 0 && id != 1) throw Error("rcb1: board id " + std::to_string(id) + " is not 0 or 1");
  if (speed > kSpeedSlowest)
    throw Error("rcb1: speed " + std::to_string(speed) + " outside 0 (fastest)..7 (slowest)");
  Bytes b{0xFD, std::uint8_t(id), speed};
  for (std::uint8_t d : degrees) {
    if (d > 180 && d != kUnused)
      throw Error("rcb1: position " + std::to_string(d) + " is outside 0..180 degrees");
    b.push_back(d);
  }
  b.push_back(checksum(b));
  return b;
}

void check_ack(int id, std::span<const std::uint8_t> reply) {
  if (reply.size() == kAckReplySize && reply[0] == id && reply[1] == kAck) return;
  const Bytes want{std::uint8_t(id), kAck};
  throw Error("rcb1: board " + std::to_string(id) + " replied " +
              (reply.empty() ? std::string("nothing") : to_hex(reply)) + ", expected " +
              to_hex(want));
}

Bytes read_positions(int id) {
  if (id != 0 && id != 1) throw Error("rcb1: board id " + std::to_string(id) + " is not 0 or 1");
  Bytes b{0xFC, std::uint8_t(id)};
  b.push_back(checksum(b));
  return b;
}

std::array<std::uint8_t, 12> parse_positions(int id, std::span<const std::uint8_t> reply) {
  if (reply.size() != kReadReplySize)
    throw Error("rcb1: position reply has " + std::to_string(reply.size()) + " bytes, expected " +
                std::to_string(kReadReplySize));
  if (std::all_of(reply.begin(), reply.end(), [](std::uint8_t c) { return c == 0; }))
    throw Error("rcb1: all-zero position reply (taken as no answer)");
  if (reply[0] != id)
    throw Error("rcb1: position reply from board " + std::to_string(reply[0]) + ", expected " +
                std::to_string(id));
  if (checksum(reply.first(13)) != reply[13]) throw Error("rcb1: position reply checksum mismatch");
  std::array<std::uint8_t, 12> p{};
  std::copy(reply.begin() + 1, reply.begin() + 13, p.begin());
  for (std::uint8_t d : p)
    if (d > 180) throw Error("rcb1: position reply holds " + std::to_string(d) + " degrees");
  return p;
}
}  // namespace rcb1

namespace rcb4 {
std::uint8_t checksum(std::span<const std::uint8_t> bytes) {
  return std::uint8_t(sum(bytes) & 0xFF);
}

Bytes ack() { return {0x04, kOpAck, kAck, 0x08}; }

bool is_nak(std::span<const std::uint8_t> r) {
  return r.size() == kReplySize && r[0] == kReplySize && r[2] == kNak &&
         checksum(r.first(3)) == r[3];
}

Reply parse_reply(std::uint8_t opcode, std::span<const std::uint8_t> r) {
  if (is_nak(r)) return Reply::Nak;
  const Bytes want{0x04, opcode, kAck, std::uint8_t(0x04 + opcode + kAck)};
  if (r.size() == want.size() && std::equal(want.begin(), want.end(), r.begin())) return Reply::Ack;
  throw Error("rcb4: the board answered " + (r.empty() ? std::string("nothing") : to_hex(r)) +
              " to command " + to_hex(std::span(want).subspan(1, 1)) + ", expected " +
              to_hex(want) + " (ACK) or 04 xx 15 xx (NAK)");
}

Bytes multi_servo_same_speed(std::span<const ServoPosition> servos, std::uint8_t speed) {
  if (servos.empty()) throw Error("rcb4: no servos to move");
  std::vector<ServoPosition> s(servos.begin(), servos.end());
  std::sort(s.begin(), s.end(), [](auto& a, auto& b) { return a.id < b.id; });
  std::array<std::uint8_t, 5> mask{};
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (s[i].id < 0 || s[i].id > kMaxIcs)
      throw Error("rcb4: ICS number " + std::to_string(s[i].id) + " out of range 0.." +
                  std::to_string(kMaxIcs));
    if (i && s[i].id == s[i - 1].id)
      throw Error("rcb4: ICS number " + std::to_string(s[i].id) + " given twice");
    mask[std::size_t(s[i].id / 8)] |= std::uint8_t(1u << (s[i].id % 8));
  }
  const std::size_t len = 1 + 1 + 5 + 1 + 2 * s.size() + 1;
  if (len > 255) throw Error("rcb4: packet too long");
  Bytes b{std::uint8_t(len), kOpMultiSame};
  b.reserve(len);
  for (std::uint8_t m : mask) b.push_back(m);
  b.push_back(speed);
  for (const auto& p : s) {
    b.push_back(std::uint8_t(p.position & 0xFF));
    b.push_back(std::uint8_t(p.position >> 8));
  }
  b.push_back(checksum(b));
  return b;
}

Bytes read_ram(std::uint16_t address, std::uint8_t size) {
  if (size == 0 || size > 252) throw Error("rcb4: a RAM read of 1..252 bytes");
  Bytes b{0x0A,
          kOpMove,
          0x20,
          0x00,
          0x00,
          0x00,
          std::uint8_t(address & 0xFF),
          std::uint8_t(address >> 8),
          size};
  b.push_back(checksum(b));
  return b;
}

Bytes parse_ram_reply(std::span<const std::uint8_t> r, std::size_t size) {
  if (r.size() != size + 3 || r[0] != size + 3 || r[1] != kOpMove ||
      checksum(r.first(r.size() - 1)) != r.back())
    throw Error("rcb4: the board answered " + (r.empty() ? std::string("nothing") : to_hex(r)) +
                " to a RAM read of " + std::to_string(size) + " bytes, expected " +
                std::to_string(size + 3) + " bytes: " + std::to_string(size + 3) +
                " 00 <data> <sum>");
  return Bytes(r.begin() + 2, r.end() - 1);
}

void check_packet(std::span<const std::uint8_t> packet) {
  if (packet.size() < 3) throw Error("rcb4: packet of " + std::to_string(packet.size()) + " bytes");
  if (packet[0] != packet.size())
    throw Error("rcb4: length byte " + std::to_string(packet[0]) + " but packet has " +
                std::to_string(packet.size()) + " bytes");
  if (checksum(packet.first(packet.size() - 1)) != packet.back())
    throw Error("rcb4: checksum mismatch");
}
}  // namespace rcb4

namespace ics {
Bytes set_position(int id, std::uint16_t position) {
  if (id < 0 || id > kMaxId) throw Error("ics: servo id " + std::to_string(id) + " out of 0..31");
  if (position != kFree && (position < kMin || position > kMax))
    throw Error("ics: position " + std::to_string(position) + " outside 3500..11500");
  return {std::uint8_t(0x80 | id), std::uint8_t(position >> 7 & 0x7F),
          std::uint8_t(position & 0x7F)};
}

std::uint16_t parse_position_reply(int id, std::span<const std::uint8_t> reply, int baud) {
  if (reply.size() != kReplySize)
    throw Error("ics: reply of " + std::to_string(reply.size()) + " bytes, expected 3");
  const bool id0_msb = id == 0 && baud == 115200 && reply[0] == 0x80;
  if (reply[0] != id && !id0_msb) {
    char want[32];
    std::snprintf(want, sizeof want, "%02x%s", unsigned(id),
                  id == 0 && baud == 115200 ? " or 80" : "");
    throw Error("ics: reply " + to_hex(reply) + " from id " + std::to_string(reply[0] & 0x1F) +
                (reply[0] & 0xE0 ? " (not a position reply)" : "") + ", expected " + want +
                " xx xx for id " + std::to_string(id) + " at " + std::to_string(baud) + " baud");
  }
  if ((reply[1] | reply[2]) & 0x80) throw Error("ics: reply byte with its top bit set");
  return std::uint16_t(reply[1] << 7 | reply[2]);
}
}  // namespace ics

}  // namespace mimic::hw::kondo
