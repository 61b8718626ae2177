// FTDI USB-serial chips driven directly with libusb: the vendor requests (reset, purge, baud, line
// format, latency) and the 2 modem-status bytes that start every bulk IN packet. Pure.
#pragma once

#include <cstdint>
#include <span>

#include "hw/bytes.hpp"

namespace mimic::hw::ftdi {

inline constexpr std::uint16_t kVendorId = 0x0403;
inline constexpr std::uint16_t kProductFt232r = 0x6001;
inline constexpr std::uint16_t kProductFt232h = 0x6014;  // U2D2
inline constexpr std::uint8_t kEndpointIn = 0x81, kEndpointOut = 0x02;

// AM/BM/R chips derive the baud rate from 3 MHz in 1/8 steps; H chips also from 12 MHz (120 MHz
// / 10), which libftdi uses whenever it can.
enum class Chip { R, H };
enum class Parity { None = 0, Odd = 1, Even = 2, Mark = 3, Space = 4 };
enum class StopBits { One = 0, OnePointFive = 1, Two = 2 };
struct LineFormat {
  int bits = 8;
  Parity parity = Parity::None;
  StopBits stop = StopBits::One;
};
inline constexpr LineFormat k8N1{8, Parity::None, StopBits::One};
inline constexpr LineFormat k8E1{8, Parity::Even, StopBits::One};

// The 17/18-bit divisor encoding: (d >> 3) | frac[d & 7] << 14, d = clock/baud in eighths.
struct BaudEncoding {
  std::uint32_t encoded = 0;
  int actual_baud = 0;  // what the chip will really run at
};
BaudEncoding encode_baud(int baud, Chip chip = Chip::R);

// interface: 1 = A (the only one of a single-port chip).
ControlRequest reset(int interface = 1);
ControlRequest purge_rx(int interface = 1);  // 0x00 wValue 2 (as libftdi 1.5 sends it)
ControlRequest purge_tx(int interface = 1);  // 0x00 wValue 1
// R chips: wValue = enc & 0xFFFF, wIndex = enc >> 16. H chips (multi-interface style): wIndex =
// (enc >> 8 & 0xFF00) | interface. Throws mimic::Error when the rate is off by more than 3 %.
ControlRequest set_baud(int baud, Chip chip = Chip::R, int interface = 1);
std::uint16_t line_format_value(const LineFormat& f);  // bits | parity << 8 | stop << 11
ControlRequest set_line_format(const LineFormat& f, int interface = 1);
ControlRequest set_latency(int milliseconds, int interface = 1);  // 1..255

// Appends the payload of `data` (as read from the bulk IN endpoint) to `out`, dropping the two
// status bytes at the start of each `packet_size` packet. Returns the last modem status (b0 | b1
// << 8), or -1 when `data` was empty.
int strip_status(std::span<const std::uint8_t> data, std::size_t packet_size, Bytes& out);

}  // namespace mimic::hw::ftdi
