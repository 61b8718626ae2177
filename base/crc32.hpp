// CRC-32 (IEEE 802.3, reflected polynomial 0xEDB88320, as zlib's crc32 and PNG): the one checksum
// of every mimic state file (base/container.hpp).
#pragma once

#include <cstdint>
#include <string_view>

namespace mimic {

// CRC-32 of a byte string. crc32("123456789") == 0xCBF43926.
std::uint32_t crc32(std::string_view bytes);

// The same, fed in pieces: Crc32 c; c.update(a); c.update(b); c.value() == crc32(a + b).
class Crc32 {
 public:
  void update(std::string_view bytes);
  std::uint32_t value() const { return state_ ^ 0xFFFFFFFFu; }

 private:
  std::uint32_t state_ = 0xFFFFFFFFu;
};

}  // namespace mimic
