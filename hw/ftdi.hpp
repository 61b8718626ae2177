// FTDI USB-serial chips driven directly with libusb: the vendor requests (reset, purge, baud, line
// format, latency) and the 2 modem-status bytes that start every bulk IN packet. Pure.
//
// The chip family decides the baud-rate divisor, and it is read from the device descriptor's
// bcdDevice as libftdi 1.5 does (ftdi_usb_open_dev): 0x0200 AM (BM when the device has no serial
// number string), 0x0400 BM, 0x0500 FT2232C/D, 0x0600 FT232R, 0x0700 FT2232H, 0x0800 FT4232H,
// 0x0900 FT232H, 0x1000 FT-X (FT230X/FT231X/FT234X). The product ID does not tell: 0x6010 is both
// the FT2232C/D and the FT2232H.
#pragma once

#include <cstdint>
#include <optional>
#include <span>
#include <string>

#include "hw/bytes.hpp"

namespace mimic::hw::ftdi {

inline constexpr std::uint16_t kVendorId = 0x0403;
inline constexpr std::uint16_t kProductFt232r = 0x6001;
inline constexpr std::uint16_t kProductFt2232 = 0x6010;  // FT2232C/D and FT2232H
inline constexpr std::uint16_t kProductFt4232h = 0x6011;
inline constexpr std::uint16_t kProductFt232h = 0x6014;  // U2D2
inline constexpr std::uint16_t kProductFtX = 0x6015;
inline constexpr std::uint8_t kEndpointIn = 0x81, kEndpointOut = 0x02;  // interface A

enum class Chip { AM, BM, FT2232C, R, FT2232H, FT4232H, FT232H, FT230X };
// From bcdDevice (and whether the device has a serial-number string, for the BM's quirk); nullopt
// for a bcdDevice mimic does not know (it refuses such a chip rather than guess its divisor).
std::optional<Chip> chip_from_bcd(std::uint16_t bcd_device, bool has_serial_string);
const char* chip_name(Chip chip);  // "FT232R", "FT2232C/D", ...
// The H chips (FT2232H, FT4232H, FT232H) have the 120 MHz clock and the multi-interface wIndex.
bool is_h_type(Chip chip);

enum class Parity { None = 0, Odd = 1, Even = 2, Mark = 3, Space = 4 };
enum class StopBits { One = 0, OnePointFive = 1, Two = 2 };
struct LineFormat {
  int bits = 8;
  Parity parity = Parity::None;
  StopBits stop = StopBits::One;
  bool operator==(const LineFormat&) const = default;
};
inline constexpr LineFormat k8N1{8, Parity::None, StopBits::One};
inline constexpr LineFormat k8E1{8, Parity::Even, StopBits::One};

// The divisor as libftdi 1.5's ftdi_convert_baudrate computes it (FTDI AN232B-05 / AN_120): a
// 14-bit integer divisor of 3 MHz (48 MHz / 16) with a 3-bit sub-integer code above it; the AM
// chips take only the fractions 0, 1/4, 1/2 and 1/8 and no divisors 9..15; the H chips divide
// 12 MHz (120 MHz / 10, bit 17) whenever the rate allows. `actual_baud` is the rate the chip
// really runs at, as libftdi reports it.
struct BaudEncoding {
  std::uint32_t encoded = 0;
  int actual_baud = 0;
};
BaudEncoding encode_baud(int baud, Chip chip);

// interface: 1 = A (the only one of a single-port chip).
ControlRequest reset(int interface = 1);
ControlRequest purge_rx(int interface = 1);  // 0x00 wValue 2 (as libftdi 1.5 sends it)
ControlRequest purge_tx(int interface = 1);  // 0x00 wValue 1
// SET_BAUDRATE: wValue = encoded & 0xFFFF; wIndex = encoded >> 16, or on the H chips
// ((encoded >> 8) & 0xFF00) | interface, as libftdi 1.5. Throws mimic::Error, naming the chip and
// the nearest rate, when the chip would run more than 3 % off the rate asked for (FTDI has no
// request to read the rate back: what it runs at follows from the divisor and the chip).
ControlRequest set_baud(int baud, Chip chip, int interface = 1);
std::uint16_t line_format_value(const LineFormat& f);  // bits | parity << 8 | stop << 11
ControlRequest set_line_format(const LineFormat& f, int interface = 1);
ControlRequest set_latency(int milliseconds, int interface = 1);  // 1..255

// Appends the payload of `data` (as read from the bulk IN endpoint) to `out`, dropping the two
// status bytes at the start of each `packet_size` packet. Returns the last modem status (b0 | b1
// << 8), or -1 when `data` was empty.
int strip_status(std::span<const std::uint8_t> data, std::size_t packet_size, Bytes& out);

}  // namespace mimic::hw::ftdi
