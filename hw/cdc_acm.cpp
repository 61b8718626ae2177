#include "hw/cdc_acm.hpp"

#include <string>

#include "base/error.hpp"

namespace mimic::hw::cdc_acm {

ControlRequest set_line_coding(std::uint32_t baud, int data_bits, Parity parity, StopBits stop,
                               int interface) {
  if (data_bits < 5 || (data_bits > 8 && data_bits != 16))
    throw Error("cdc-acm: data bits " + std::to_string(data_bits) + " not in 5..8 or 16");
  ControlRequest r{0x21, 0x20, 0, std::uint16_t(interface), 7, {}};
  r.data = {std::uint8_t(baud),       std::uint8_t(baud >> 8), std::uint8_t(baud >> 16),
            std::uint8_t(baud >> 24), std::uint8_t(stop),      std::uint8_t(parity),
            std::uint8_t(data_bits)};
  return r;
}

ControlRequest set_control_line_state(bool dtr, bool rts, int interface) {
  return {0x21, 0x22, std::uint16_t((dtr ? 1 : 0) | (rts ? 2 : 0)), std::uint16_t(interface),
          0,    {}};
}

}  // namespace mimic::hw::cdc_acm
