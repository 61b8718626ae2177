#include "hw/ftdi.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "base/error.hpp"
#include "base/numbers.hpp"

namespace mimic::hw::ftdi {

namespace {
constexpr std::uint8_t kOut = 0x40;
// The 3-bit sub-integer code for a divisor's eighths (AN232B-05: code 1 = 1/2, 2 = 1/4, 3 = 1/8,
// 4 = 3/8, 5 = 5/8, 6 = 3/4, 7 = 7/8).
constexpr std::uint32_t kSubCode[8] = {0, 3, 2, 4, 1, 5, 6, 7};

std::uint32_t encode_eighths(long eighths) {
  return std::uint32_t(eighths >> 3) | kSubCode[eighths & 7] << 14;
}

// BM, R, FT2232C/D, FT-X and the H chips: `clock` / `prescale` is the fastest rate (encoded 0);
// 2/3 and 1/2 of it are encoded 1 and 2; below, the divisor in eighths, rounded half up.
BaudEncoding divide(int baud, long clock, long prescale) {
  const long top = clock / prescale;
  if (baud >= top) return {0, int(top)};
  if (baud >= clock / (prescale + prescale / 2)) return {1, int(clock / (prescale + prescale / 2))};
  if (baud >= clock / (2 * prescale)) return {2, int(clock / (2 * prescale))};
  const long sixteenths = clock * 16 / prescale / baud;
  long eighths = sixteenths / 2 + (sixteenths & 1);
  if (eighths > 0x20000) eighths = 0x1FFFF;
  const long rate2 = clock * 16 / prescale / eighths;  // twice the rate
  return {encode_eighths(eighths), int(rate2 / 2 + (rate2 & 1))};
}

// AM: only the fractions 0, 1/8, 1/4 and 1/2 exist, and no divisors between 1 and 2; the nearest
// of the two candidate divisors around 3 MHz / baud wins.
BaudEncoding divide_am(int baud) {
  constexpr long kClock8 = 24000000;  // 3 MHz in eighths
  constexpr int kDown[8] = {0, 0, 0, 1, 0, 1, 2, 3};
  constexpr int kUp[8] = {0, 0, 0, 1, 0, 3, 2, 1};
  long d = kClock8 / baud;
  d -= kDown[d & 7];
  long best = 0, best_rate = 0, best_diff = 0;
  for (int i = 0; i < 2; ++i) {
    long t = d + i;
    if (t <= 8)
      t = 8;
    else if (d < 16)
      t = 16;
    else
      t = std::min<long>(t + kUp[t & 7], 0x1FFF8);
    const long rate = (kClock8 + t / 2) / t;
    const long diff = std::labs(rate - baud);
    if (i == 0 || diff < best_diff) {
      best = t, best_rate = rate, best_diff = diff;
      if (diff == 0) break;
    }
  }
  std::uint32_t e = encode_eighths(best);
  if (e == 1)
    e = 0;  // 3 Mbaud
  else if (e == 0x4001)
    e = 1;  // 2 Mbaud
  return {e, int(best_rate)};
}
}  // namespace

std::optional<Chip> chip_from_bcd(std::uint16_t bcd, bool has_serial_string) {
  switch (bcd) {
    case 0x0200:
      return has_serial_string ? Chip::AM : Chip::BM;  // a BM without a serial reports 0x0200
    case 0x0400:
      return Chip::BM;
    case 0x0500:
      return Chip::FT2232C;
    case 0x0600:
      return Chip::R;
    case 0x0700:
      return Chip::FT2232H;
    case 0x0800:
      return Chip::FT4232H;
    case 0x0900:
      return Chip::FT232H;
    case 0x1000:
      return Chip::FT230X;
    default:
      return std::nullopt;
  }
}

const char* chip_name(Chip c) {
  switch (c) {
    case Chip::AM:
      return "FT8U232AM";
    case Chip::BM:
      return "FT232BM";
    case Chip::FT2232C:
      return "FT2232C/D";
    case Chip::R:
      return "FT232R";
    case Chip::FT2232H:
      return "FT2232H";
    case Chip::FT4232H:
      return "FT4232H";
    case Chip::FT232H:
      return "FT232H";
    case Chip::FT230X:
      return "FT-X";
  }
  return "FTDI";
}

bool is_h_type(Chip c) { return c == Chip::FT2232H || c == Chip::FT4232H || c == Chip::FT232H; }

BaudEncoding encode_baud(int baud, Chip chip) {
  if (baud <= 0) throw Error("ftdi: baud rate " + std::to_string(baud) + " must be positive");
  if (is_h_type(chip)) {
    if (long(baud) * 10 > 120000000L / 0x3FFF) {
      BaudEncoding e = divide(baud, 120000000L, 10);
      e.encoded |= 0x20000;  // the 12 MHz (120 MHz / 10) clock
      return e;
    }
    return divide(baud, 48000000L, 16);
  }
  if (chip == Chip::AM) return divide_am(baud);
  return divide(baud, 48000000L, 16);
}

ControlRequest reset(int interface) { return {kOut, 0x00, 0, std::uint16_t(interface), 0, {}}; }
ControlRequest purge_rx(int interface) { return {kOut, 0x00, 2, std::uint16_t(interface), 0, {}}; }
ControlRequest purge_tx(int interface) { return {kOut, 0x00, 1, std::uint16_t(interface), 0, {}}; }

ControlRequest set_baud(int baud, Chip chip, int interface) {
  const BaudEncoding e = encode_baud(baud, chip);
  if (std::abs(double(e.actual_baud) - baud) > 0.03 * baud) {
    const std::string pct = fixed_text(100.0 * std::abs(double(e.actual_baud) - baud) / baud, 1);
    throw Error(std::string("ftdi: an ") + chip_name(chip) + " cannot run at " +
                std::to_string(baud) + " baud: its nearest rate is " +
                std::to_string(e.actual_baud) + " (" + pct + " % off; at most 3 % is accepted)");
  }
  const std::uint16_t value = std::uint16_t(e.encoded & 0xFFFF);
  const std::uint16_t index = is_h_type(chip)
                                  ? std::uint16_t(((e.encoded >> 8) & 0xFF00) | unsigned(interface))
                                  : std::uint16_t(e.encoded >> 16);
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
