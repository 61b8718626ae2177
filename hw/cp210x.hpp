// Silicon Labs CP210x USB-serial chips (CP2101/2/3/4/9, 10c4:ea60) driven directly with libusb:
// the vendor requests of the interface (Silicon Labs AN571, "CP210x Virtual COM Port Interface").
// Unlike FTDI, bulk IN data carries no status header. Pure.
#pragma once

#include <cstdint>
#include <span>
#include <string>

#include "hw/bytes.hpp"
#include "hw/ftdi.hpp"  // LineFormat, Parity, StopBits

namespace mimic::hw::cp210x {

inline constexpr std::uint16_t kVendorId = 0x10C4;
inline constexpr std::uint16_t kProductCp210x = 0xEA60;  // the single-port chips' default PID

// bmRequestType 0x41 (vendor, host to interface), wIndex = the interface number.
inline constexpr std::uint8_t kRequestType = 0x41;
inline constexpr std::uint8_t kIfcEnable = 0x00, kSetLineCtl = 0x03, kPurge = 0x12,
                              kGetBaudrate = 0x1D, kSetBaudrate = 0x1E, kVendorSpecific = 0xFF;
inline constexpr std::uint16_t kGetPartnum = 0x370B;
// PURGE wValue: bits 0/2 clear the transmit queue, bits 1/3 the receive queue; all four, as
// Linux's cp210x driver sends it.
inline constexpr std::uint16_t kPurgeAll = 0x000F;

// The part number (Linux cp210x driver, cp210x_attach: vendor request 0xFF, wValue 0x370B, device
// to host, 1 byte).
enum class Part : std::uint8_t {
  CP2101 = 0x01,
  CP2102 = 0x02,
  CP2103 = 0x03,
  CP2104 = 0x04,
  CP2105 = 0x05,
  CP2108 = 0x08,
  CP2102N_QFN28 = 0x20,
  CP2102N_QFN24 = 0x21,
  CP2102N_QFN20 = 0x22,
  Unknown = 0xFF,
};
std::string part_name(Part p);
ControlRequest get_partnum(int interface = 0);                      // 0xC0 / 0xFF / 0x370B, 1 byte
ControlRequest get_baudrate(int interface = 0);                     // 0xC1 / 0x1D, 4 bytes LE
std::uint32_t parse_baudrate(std::span<const std::uint8_t> reply);  // throws unless 4 bytes

// The rate the chip really runs at when asked for `baud`, as the Linux driver's
// cp210x_change_speed models it. CP2101/2/3 (and CP2108, the CP2105's SCI port, and a part that
// does not say): below 1 Mbaud quantised per Silicon Labs AN205 Table 1 (625000 -> 576000); at
// or above 1 Mbaud AN205 maps up to 1053257 to 921600 and leaves faster requests undefined
// (returned as 0). CP2104, the CP2105's ECI port and CP2102N: 48 MHz / (2 x prescale x div),
// div = round(48 MHz / (2 x prescale x baud)), prescale 4 at or below 365 baud. Over the part's
// top rate (921600 CP2101, 1 M CP2102/3, 2 M CP2104/5/8, 3 M CP2102N): 0.
std::uint32_t actual_rate(Part part, std::uint32_t baud, int interface = 0);

ControlRequest ifc_enable(bool enable, int interface = 0);  // 0x00, wValue 1 / 0
// 0x1E with the rate as 4 bytes LE (115200 -> 00 C2 01 00). Throws on 0 or over 3 Mbaud (the
// CP2102's top rate).
ControlRequest set_baudrate(std::uint32_t baud, int interface = 0);
// wValue: stop bits in bits 0-3 (0 = 1, 1 = 1.5, 2 = 2), parity in 4-7 (0 N, 1 O, 2 E, 3 M,
// 4 S), data bits in 8-15: 8N1 = 0x0800, 8E1 = 0x0820. Throws on data bits outside 5..8.
std::uint16_t line_ctl_value(const ftdi::LineFormat& f);
ControlRequest set_line_ctl(const ftdi::LineFormat& f, int interface = 0);
ControlRequest purge(int interface = 0);  // 0x12, wValue kPurgeAll

}  // namespace mimic::hw::cp210x
