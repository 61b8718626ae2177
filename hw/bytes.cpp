#include "hw/bytes.hpp"

#include <cstdio>

#include "base/error.hpp"

namespace mimic::hw {

std::string to_hex(std::span<const std::uint8_t> bytes) {
  std::string s;
  s.reserve(bytes.size() * 3);
  char b[4];
  for (std::size_t i = 0; i < bytes.size(); ++i) {
    std::snprintf(b, sizeof b, "%02x", unsigned(bytes[i]));
    if (i) s += ' ';
    s += b;
  }
  return s;
}

Bytes from_hex(std::string_view hex) {
  Bytes out;
  int nib = -1;
  for (char c : hex) {
    int v;
    if (c >= '0' && c <= '9')
      v = c - '0';
    else if (c >= 'a' && c <= 'f')
      v = c - 'a' + 10;
    else if (c >= 'A' && c <= 'F')
      v = c - 'A' + 10;
    else if (c == ' ' || c == ':' || c == '\n')
      continue;
    else
      throw Error(std::string("hex: '") + c + "' is not a hex digit");
    if (nib < 0) {
      nib = v;
    } else {
      out.push_back(std::uint8_t(nib << 4 | v));
      nib = -1;
    }
  }
  if (nib >= 0) throw Error("hex: odd number of digits");
  return out;
}

}  // namespace mimic::hw
