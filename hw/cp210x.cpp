#include "hw/cp210x.hpp"

#include <cmath>
#include <iterator>
#include <string>

#include "base/error.hpp"

namespace mimic::hw::cp210x {

namespace {
// AN205 Table 1 as the Linux driver carries it (cp210x_an205_table1): requests up to `high` run at
// `rate`.
struct An205 {
  std::uint32_t rate, high;
};
constexpr An205 kAn205[] = {
    {300, 300},       {600, 600},       {1200, 1200},     {1800, 1800},        {2400, 2400},
    {4000, 4000},     {4800, 4803},     {7200, 7207},     {9600, 9612},        {14400, 14428},
    {16000, 16062},   {19200, 19250},   {28800, 28912},   {38400, 38601},      {51200, 51558},
    {56000, 56280},   {57600, 58053},   {64000, 64111},   {76800, 77608},      {115200, 117028},
    {128000, 129347}, {153600, 156868}, {230400, 237832}, {250000, 254234},    {256000, 273066},
    {460800, 491520}, {500000, 567138}, {576000, 670254}, {921600, 0xFFFFFFFF}};

std::uint32_t an205(std::uint32_t baud) {
  for (const An205& e : kAn205)
    if (baud <= e.high) return e.rate;
  return kAn205[std::size(kAn205) - 1].rate;
}
}  // namespace

std::string part_name(Part p) {
  switch (p) {
    case Part::CP2101:
      return "CP2101";
    case Part::CP2102:
      return "CP2102";
    case Part::CP2103:
      return "CP2103";
    case Part::CP2104:
      return "CP2104";
    case Part::CP2105:
      return "CP2105";
    case Part::CP2108:
      return "CP2108";
    case Part::CP2102N_QFN28:
    case Part::CP2102N_QFN24:
    case Part::CP2102N_QFN20:
      return "CP2102N";
    case Part::Unknown:
      break;
  }
  return "CP210x (part unknown)";
}

ControlRequest get_partnum(int interface) {
  return {0xC0, kVendorSpecific, kGetPartnum, std::uint16_t(interface), 1, {}};
}

ControlRequest get_baudrate(int interface) {
  return {0xC1, kGetBaudrate, 0, std::uint16_t(interface), 4, {}};
}

std::uint32_t parse_baudrate(std::span<const std::uint8_t> r) {
  if (r.size() != 4)
    throw Error("cp210x: GET_BAUDRATE answered " + std::to_string(r.size()) + " bytes, expected 4");
  return std::uint32_t(r[0]) | std::uint32_t(r[1]) << 8 | std::uint32_t(r[2]) << 16 |
         std::uint32_t(r[3]) << 24;
}

std::uint32_t actual_rate(Part part, std::uint32_t baud, int interface) {
  bool exact_divider = false;
  std::uint32_t top = 2000000, bottom = 300;
  switch (part) {
    case Part::CP2101:
      top = 921600;
      break;
    case Part::CP2102:
    case Part::CP2103:
      top = 1000000;
      break;
    case Part::CP2104:
      exact_divider = true;
      break;
    case Part::CP2105:
      if (interface == 0)
        exact_divider = true;
      else
        top = 921600, bottom = 2400;
      break;
    case Part::CP2102N_QFN28:
    case Part::CP2102N_QFN24:
    case Part::CP2102N_QFN20:
      exact_divider = true, top = 3000000;
      break;
    case Part::CP2108:
    case Part::Unknown:
      break;
  }
  if (baud > top || baud < bottom) return 0;
  if (exact_divider) {
    const std::uint32_t prescale = baud <= 365 ? 4 : 1;
    const double div = std::round(48e6 / (2.0 * prescale * baud));
    return std::uint32_t(std::lround(48e6 / (2.0 * prescale * div)));
  }
  if (baud < 1000000) return an205(baud);
  return baud <= 1053257 ? 921600 : 0;
}

ControlRequest ifc_enable(bool enable, int interface) {
  return {kRequestType, kIfcEnable, std::uint16_t(enable ? 1 : 0), std::uint16_t(interface), 0, {}};
}

ControlRequest set_baudrate(std::uint32_t baud, int interface) {
  if (baud == 0 || baud > 3000000)
    throw Error("cp210x: baud rate " + std::to_string(baud) + " outside 1..3000000");
  ControlRequest r{kRequestType, kSetBaudrate, 0, std::uint16_t(interface), 4, {}};
  r.data = {std::uint8_t(baud), std::uint8_t(baud >> 8), std::uint8_t(baud >> 16),
            std::uint8_t(baud >> 24)};
  return r;
}

std::uint16_t line_ctl_value(const ftdi::LineFormat& f) {
  if (f.bits < 5 || f.bits > 8)
    throw Error("cp210x: data bits " + std::to_string(f.bits) + " outside 5..8");
  return std::uint16_t(f.bits << 8 | int(f.parity) << 4 | int(f.stop));
}

ControlRequest set_line_ctl(const ftdi::LineFormat& f, int interface) {
  return {kRequestType, kSetLineCtl, line_ctl_value(f), std::uint16_t(interface), 0, {}};
}

ControlRequest purge(int interface) {
  return {kRequestType, kPurge, kPurgeAll, std::uint16_t(interface), 0, {}};
}

}  // namespace mimic::hw::cp210x
