// Bytes on the wire and the USB control request they travel in. Pure: no libusb here.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <vector>

namespace mimic::hw {

using Bytes = std::vector<std::uint8_t>;

// "84 03 70 2e": lower-case hex, one space between bytes.
std::string to_hex(std::span<const std::uint8_t> bytes);
// Parses "84 03 70 2E" or "8403702e"; throws mimic::Error on a bad digit.
Bytes from_hex(std::string_view hex);

// A USB control transfer, as the device sees it (bmRequestType, bRequest, wValue, wIndex). For an
// OUT request `data` is what is sent; for an IN request `length` is how much is asked for.
struct ControlRequest {
  std::uint8_t request_type = 0;
  std::uint8_t request = 0;
  std::uint16_t value = 0;
  std::uint16_t index = 0;
  std::uint16_t length = 0;
  Bytes data;
  bool is_in() const { return (request_type & 0x80) != 0; }
  bool operator==(const ControlRequest&) const = default;
};

}  // namespace mimic::hw
