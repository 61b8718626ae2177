#include "hw/kondo.hpp"

#include <algorithm>
#include <numeric>
#include <string>

#include "core/base/error.hpp"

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

Bytes ack() { return {0x04, 0xFE, 0x06, 0x08}; }

bool is_ack(std::span<const std::uint8_t> reply) {
  const Bytes a = ack();
  return reply.size() == a.size() && std::equal(a.begin(), a.end(), reply.begin());
}

Bytes multi_servo_same_speed(std::span<const ServoPosition> servos, std::uint8_t speed) {
  if (servos.empty()) throw Error("rcb4: no servos to move");
  std::vector<ServoPosition> s(servos.begin(), servos.end());
  std::sort(s.begin(), s.end(), [](auto& a, auto& b) { return a.id < b.id; });
  std::array<std::uint8_t, 5> mask{};
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (s[i].id < 0 || s[i].id > kMaxId)
      throw Error("rcb4: servo id " + std::to_string(s[i].id) + " out of range 0..35");
    if (i && s[i].id == s[i - 1].id)
      throw Error("rcb4: servo id " + std::to_string(s[i].id) + " given twice");
    mask[std::size_t(s[i].id / 8)] |= std::uint8_t(1u << (s[i].id % 8));
  }
  const std::size_t len = 1 + 1 + 5 + 1 + 2 * s.size() + 1;
  if (len > 255) throw Error("rcb4: packet too long");
  Bytes b{std::uint8_t(len), 0x10};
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

std::uint16_t parse_position_reply(int id, std::span<const std::uint8_t> reply) {
  if (reply.size() != kReplySize)
    throw Error("ics: reply of " + std::to_string(reply.size()) + " bytes, expected 3");
  if ((reply[0] & 0x1F) != id || (reply[0] & 0xE0))
    throw Error("ics: reply from id " + std::to_string(reply[0] & 0x1F) + ", expected " +
                std::to_string(id));
  if ((reply[1] | reply[2]) & 0x80) throw Error("ics: reply byte with its top bit set");
  return std::uint16_t(reply[1] << 7 | reply[2]);
}
}  // namespace ics

}  // namespace mimic::hw::kondo
