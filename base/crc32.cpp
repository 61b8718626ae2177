#include "base/crc32.hpp"

#include <array>

namespace mimic {

namespace {
const std::array<std::uint32_t, 256>& table() {
  static const std::array<std::uint32_t, 256> t = [] {
    std::array<std::uint32_t, 256> r{};
    for (std::uint32_t i = 0; i < 256; ++i) {
      std::uint32_t c = i;
      for (int k = 0; k < 8; ++k) c = (c & 1u) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
      r[i] = c;
    }
    return r;
  }();
  return t;
}
}  // namespace

void Crc32::update(std::string_view bytes) {
  const auto& t = table();
  std::uint32_t c = state_;
  for (unsigned char b : bytes) c = t[(c ^ b) & 0xFFu] ^ (c >> 8);
  state_ = c;
}

std::uint32_t crc32(std::string_view bytes) {
  Crc32 c;
  c.update(bytes);
  return c.value();
}

}  // namespace mimic
