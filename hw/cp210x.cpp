#include "hw/cp210x.hpp"

#include <string>

#include "core/base/error.hpp"

namespace mimic::hw::cp210x {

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
