#include "hw/ftdi.hpp"

#include <cmath>
#include <cstdlib>
#include <string>

#include "core/base/error.hpp"

namespace mimic::hw::ftdi {

namespace {
constexpr std::uint8_t kOut = 0x40;
constexpr std::uint8_t kFrac[8] = {0, 3, 2, 4, 1, 5, 6, 7};

BaudEncoding encode_from(double clock, int baud) {
  // d in eighths, rounded to the nearest.
  long d = std::lround(clock * 8.0 / baud);
  BaudEncoding e;
  if (d < 12) {  // 3 Mbaud at a 3 MHz clock: special values 0 (d=8) and 1 (d=12)
    e.encoded = 0;
    e.actual_baud = int(clock);
    return e;
  }
  if (d < 16) {
    e.encoded = 1;
    e.actual_baud = int(clock / 1.5);
    return e;
  }
  if (d > 0x3FFF * 8 + 7) d = 0x3FFF * 8 + 7;
  e.encoded = std::uint32_t(d >> 3) | std::uint32_t(kFrac[d & 7]) << 14;
  e.actual_baud = int(std::lround(clock * 8.0 / double(d)));
  return e;
}
}  // namespace

BaudEncoding encode_baud(int baud, Chip chip) {
  if (baud <= 0) throw Error("ftdi: baud rate " + std::to_string(baud) + " must be positive");
  if (chip == Chip::H && baud * 10 > 120000000 / 0x3FFF) {
    BaudEncoding e = encode_from(12e6, baud);
    e.encoded |= 1u << 17;  // use the 120 MHz clock
    return e;
  }
  return encode_from(3e6, baud);
}

ControlRequest reset(int interface) { return {kOut, 0x00, 0, std::uint16_t(interface), 0, {}}; }
ControlRequest purge_rx(int interface) { return {kOut, 0x00, 2, std::uint16_t(interface), 0, {}}; }
ControlRequest purge_tx(int interface) { return {kOut, 0x00, 1, std::uint16_t(interface), 0, {}}; }

ControlRequest set_baud(int baud, Chip chip, int interface) {
  const BaudEncoding e = encode_baud(baud, chip);
  if (std::abs(e.actual_baud - baud) * 100 > baud * 3)
    throw Error("ftdi: baud rate " + std::to_string(baud) + " not reachable (nearest " +
                std::to_string(e.actual_baud) + ")");
  const std::uint16_t value = std::uint16_t(e.encoded & 0xFFFF);
  const std::uint16_t index = chip == Chip::R
                                  ? std::uint16_t(e.encoded >> 16)
                                  : std::uint16_t((e.encoded >> 8 & 0xFF00) | unsigned(interface));
  return {kOut, 0x03, value, index, 0, {}};
}

std::uint16_t line_format_value(const LineFormat& f) {
  if (f.bits != 7 && f.bits != 8) throw Error("ftdi: data bits must be 7 or 8");
  return std::uint16_t(f.bits | int(f.parity) << 8 | int(f.stop) << 11);
}

ControlRequest set_line_format(const LineFormat& f, int interface) {
  return {kOut, 0x04, line_format_value(f), std::uint16_t(interface), 0, {}};
}

ControlRequest set_latency(int milliseconds, int interface) {
  if (milliseconds < 1 || milliseconds > 255)
    throw Error("ftdi: latency timer " + std::to_string(milliseconds) + " ms outside 1..255");
  return {kOut, 0x09, std::uint16_t(milliseconds), std::uint16_t(interface), 0, {}};
}

int strip_status(std::span<const std::uint8_t> data, std::size_t packet_size, Bytes& out) {
  int status = -1;
  for (std::size_t at = 0; at < data.size(); at += packet_size) {
    const std::size_t n = std::min(packet_size, data.size() - at);
    if (n >= 2) status = data[at] | data[at + 1] << 8;
    if (n > 2) out.insert(out.end(), data.begin() + long(at) + 2, data.begin() + long(at + n));
  }
  return status;
}

}  // namespace mimic::hw::ftdi
