// USB CDC-ACM (a virtual COM port) class requests: SET_LINE_CODING and SET_CONTROL_LINE_STATE.
// Pure.
#pragma once

#include <cstdint>

#include "hw/bytes.hpp"

namespace mimic::hw::cdc_acm {

enum class StopBits : std::uint8_t { One = 0, OnePointFive = 1, Two = 2 };
enum class Parity : std::uint8_t { None = 0, Odd = 1, Even = 2, Mark = 3, Space = 4 };

// 0x21 / 0x20, 7 bytes: u32 LE rate, stop bits, parity, data bits.
ControlRequest set_line_coding(std::uint32_t baud, int data_bits = 8, Parity parity = Parity::None,
                               StopBits stop = StopBits::One, int interface = 0);
// 0x21 / 0x22: DTR bit 0, RTS bit 1.
ControlRequest set_control_line_state(bool dtr, bool rts, int interface = 0);

}  // namespace mimic::hw::cdc_acm
