// Silicon Labs CP210x USB-serial chips (CP2101/2/3/4/9, 10c4:ea60) driven directly with libusb:
// the vendor requests of the interface (Silicon Labs AN571, "CP210x Virtual COM Port Interface").
// Unlike FTDI, bulk IN data carries no status header. Pure.
#pragma once

#include <cstdint>

#include "hw/bytes.hpp"
#include "hw/ftdi.hpp"  // LineFormat, Parity, StopBits

namespace mimic::hw::cp210x {

inline constexpr std::uint16_t kVendorId = 0x10C4;
inline constexpr std::uint16_t kProductCp210x = 0xEA60;  // the single-port chips' default PID

// bmRequestType 0x41 (vendor, host to interface), wIndex = the interface number.
inline constexpr std::uint8_t kRequestType = 0x41;
inline constexpr std::uint8_t kIfcEnable = 0x00, kSetLineCtl = 0x03, kPurge = 0x12,
                              kSetBaudrate = 0x1E;
// PURGE wValue: bits 0/2 clear the transmit queue, bits 1/3 the receive queue; all four, as
// Linux's cp210x driver sends it.
inline constexpr std::uint16_t kPurgeAll = 0x000F;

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
