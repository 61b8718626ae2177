#include "hw/dynamixel.hpp"

#include <string>

#include "base/error.hpp"

namespace mimic::hw::dynamixel {

std::uint16_t crc16(std::span<const std::uint8_t> bytes) {
  std::uint16_t crc = 0;
  for (std::uint8_t b : bytes) {
    crc ^= std::uint16_t(b << 8);
    for (int i = 0; i < 8; ++i) crc = (crc & 0x8000) ? std::uint16_t(crc << 1 ^ 0x8005) : crc << 1;
  }
  return crc;
}

Bytes stuff(std::span<const std::uint8_t> payload) {
  Bytes out;
  out.reserve(payload.size() + 4);
  for (std::size_t i = 0; i < payload.size(); ++i) {
    out.push_back(payload[i]);
    const std::size_t n = out.size();
    if (n >= 3 && out[n - 3] == 0xFF && out[n - 2] == 0xFF && out[n - 1] == 0xFD)
      out.push_back(0xFD);
  }
  return out;
}

Bytes unstuff(std::span<const std::uint8_t> payload) {
  Bytes out;
  out.reserve(payload.size());
  for (std::size_t i = 0; i < payload.size(); ++i) {
    out.push_back(payload[i]);
    const std::size_t n = out.size();
    if (n >= 3 && out[n - 3] == 0xFF && out[n - 2] == 0xFF && out[n - 1] == 0xFD &&
        i + 1 < payload.size() && payload[i + 1] == 0xFD)
      ++i;  // drop the stuffed byte
  }
  return out;
}

Bytes packet(std::uint8_t id, std::uint8_t instruction, std::span<const std::uint8_t> params) {
  Bytes payload{instruction};
  payload.insert(payload.end(), params.begin(), params.end());
  const Bytes stuffed = stuff(payload);
  const std::size_t len = stuffed.size() + 2;  // + CRC
  if (len > 0xFFFF) throw Error("dynamixel: packet too long");
  Bytes b{0xFF, 0xFF, 0xFD, 0x00, id, std::uint8_t(len & 0xFF), std::uint8_t(len >> 8)};
  b.reserve(b.size() + stuffed.size() + 2);
  for (std::uint8_t x : stuffed) b.push_back(x);
  const std::uint16_t crc = crc16(b);
  b.push_back(std::uint8_t(crc & 0xFF));
  b.push_back(std::uint8_t(crc >> 8));
  return b;
}

Bytes ping(std::uint8_t id) { return packet(id, kPing, {}); }

Bytes write(std::uint8_t id, std::uint16_t address, std::span<const std::uint8_t> data) {
  Bytes p{std::uint8_t(address & 0xFF), std::uint8_t(address >> 8)};
  p.insert(p.end(), data.begin(), data.end());
  return packet(id, kWrite, p);
}

Bytes write_u32(std::uint8_t id, std::uint16_t address, std::uint32_t v) {
  const std::uint8_t d[4] = {std::uint8_t(v), std::uint8_t(v >> 8), std::uint8_t(v >> 16),
                             std::uint8_t(v >> 24)};
  return write(id, address, d);
}

Bytes read(std::uint8_t id, std::uint16_t address, std::uint16_t length) {
  const std::uint8_t p[4] = {std::uint8_t(address), std::uint8_t(address >> 8),
                             std::uint8_t(length), std::uint8_t(length >> 8)};
  return packet(id, kRead, p);
}

Bytes sync_write(std::uint16_t address, int size, std::span<const SyncItem> items) {
  if (size != 1 && size != 2 && size != 4) throw Error("dynamixel: sync write of 1, 2 or 4 bytes");
  if (items.empty()) throw Error("dynamixel: sync write to no servo");
  Bytes p{std::uint8_t(address), std::uint8_t(address >> 8), std::uint8_t(size), 0};
  for (const SyncItem& it : items) {
    if (it.id >= kBroadcast) throw Error("dynamixel: servo id " + std::to_string(it.id));
    p.push_back(it.id);
    for (int k = 0; k < size; ++k) p.push_back(std::uint8_t(it.value >> (8 * k)));
  }
  return packet(kBroadcast, kSyncWrite, p);
}

Bytes sync_read(std::uint16_t address, std::uint16_t length, std::span<const std::uint8_t> ids) {
  Bytes p{std::uint8_t(address), std::uint8_t(address >> 8), std::uint8_t(length),
          std::uint8_t(length >> 8)};
  p.insert(p.end(), ids.begin(), ids.end());
  return packet(kBroadcast, kSyncRead, p);
}

std::uint32_t le32(std::span<const std::uint8_t> b) {
  if (b.size() < 4) throw Error("dynamixel: expected 4 bytes, got " + std::to_string(b.size()));
  return std::uint32_t(b[0]) | std::uint32_t(b[1]) << 8 | std::uint32_t(b[2]) << 16 |
         std::uint32_t(b[3]) << 24;
}

std::optional<Status> parse_status(std::span<const std::uint8_t> bytes, std::size_t* consumed) {
  if (bytes.size() < 7) return std::nullopt;
  if (bytes[0] != 0xFF || bytes[1] != 0xFF || bytes[2] != 0xFD || bytes[3] != 0x00)
    throw Error("dynamixel: status packet with a bad header");
  const std::size_t len = std::size_t(bytes[5]) | std::size_t(bytes[6]) << 8;
  if (len < 4) throw Error("dynamixel: status packet length " + std::to_string(len) + " < 4");
  if (bytes.size() < 7 + len) return std::nullopt;
  const std::uint16_t crc = std::uint16_t(bytes[7 + len - 2] | bytes[7 + len - 1] << 8);
  if (crc16(bytes.first(7 + len - 2)) != crc) throw Error("dynamixel: status packet CRC mismatch");
  const Bytes payload = unstuff(bytes.subspan(7, len - 2));
  if (payload.size() < 2 || payload[0] != kStatus)
    throw Error("dynamixel: expected a status packet (instruction 0x55)");
  Status s;
  s.id = bytes[4];
  s.error = payload[1];
  s.params.assign(payload.begin() + 2, payload.end());
  if (consumed) *consumed = 7 + len;
  return s;
}

std::string describe_error(std::uint8_t error) {
  static const char* names[] = {"no error",         "result fail",      "instruction error",
                                "CRC error",        "data range error", "data length error",
                                "data limit error", "access error"};
  const int n = error & 0x7F;
  std::string s = n < 8 ? names[n] : "error " + std::to_string(n);
  if (error & 0x80) s += " (hardware error alert)";
  return s;
}

std::optional<Status> take_status(Bytes& buf, std::size_t* need, std::size_t* dropped) {
  std::size_t gone = 0;
  auto drop = [&](std::size_t n) {
    buf.erase(buf.begin(), buf.begin() + long(n));
    gone += n;
  };
  for (;;) {
    if (buf.size() < 11) {
      if (need) *need = 11;
      if (dropped) *dropped = gone;
      return std::nullopt;
    }
    std::size_t at = 0;
    while (at + 3 < buf.size() &&
           !(buf[at] == 0xFF && buf[at + 1] == 0xFF && buf[at + 2] == 0xFD && buf[at + 3] != 0xFD))
      ++at;
    if (at) {  // junk (or a stuffed FF FF FD FD) before the header
      drop(at);
      continue;
    }
    const std::size_t len = std::size_t(buf[5]) | std::size_t(buf[6]) << 8;
    if (buf[3] != 0x00 || buf[4] > 0xFC || len < 4 || len > kMaxStatusLength || buf[7] != kStatus) {
      drop(1);  // not a status header after all
      continue;
    }
    if (buf.size() < 7 + len) {
      if (need) *need = 7 + len;
      if (dropped) *dropped = gone;
      return std::nullopt;
    }
    if (dropped) *dropped = gone;
    std::size_t used = 0;
    std::optional<Status> s = parse_status(std::span(buf).first(7 + len), &used);
    buf.erase(buf.begin(), buf.begin() + long(used));
    return s;
  }
}

}  // namespace mimic::hw::dynamixel
