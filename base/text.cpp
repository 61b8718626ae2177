#include "base/text.hpp"

#include <cstdint>
#include <cstdio>

namespace mimic {

namespace {

// Decodes one UTF-8 sequence at s[i]; returns its length (0 when malformed) and the code point.
std::size_t decode(std::string_view s, std::size_t i, std::uint32_t& cp) {
  const auto b0 = static_cast<unsigned char>(s[i]);
  if (b0 < 0x80) {
    cp = b0;
    return 1;
  }
  std::size_t n;
  std::uint32_t min;
  if (b0 >= 0xC2 && b0 <= 0xDF) {
    n = 2;
    cp = b0 & 0x1Fu;
    min = 0x80;
  } else if (b0 >= 0xE0 && b0 <= 0xEF) {
    n = 3;
    cp = b0 & 0x0Fu;
    min = 0x800;
  } else if (b0 >= 0xF0 && b0 <= 0xF4) {
    n = 4;
    cp = b0 & 0x07u;
    min = 0x10000;
  } else {
    return 0;
  }
  if (s.size() - i < n) return 0;
  for (std::size_t k = 1; k < n; ++k) {
    const auto b = static_cast<unsigned char>(s[i + k]);
    if ((b & 0xC0) != 0x80) return 0;
    cp = (cp << 6) | (b & 0x3Fu);
  }
  if (cp < min || cp > 0x10FFFF || (cp >= 0xD800 && cp <= 0xDFFF)) return 0;
  return n;
}

}  // namespace

bool valid_utf8(std::string_view s, std::size_t* bad_at) {
  std::size_t i = 0;
  while (i < s.size()) {
    std::uint32_t cp;
    const std::size_t n = decode(s, i, cp);
    if (n == 0) {
      if (bad_at) *bad_at = i;
      return false;
    }
    i += n;
  }
  return true;
}

std::string label_problem(std::string_view label, std::size_t* at) {
  if (at) *at = 0;
  if (label.empty()) return "a label may not be empty";
  if (label.size() > kMaxLabelBytes)
    return "a label has at most " + std::to_string(kMaxLabelBytes) + " bytes, this one has " +
           std::to_string(label.size());
  std::size_t i = 0;
  while (i < label.size()) {
    std::uint32_t cp;
    const std::size_t n = decode(label, i, cp);
    if (at) *at = i;
    if (n == 0) return "a label must be UTF-8 text; byte " + std::to_string(i + 1) + " is not";
    if (cp < 0x20 || cp == 0x7F || (cp >= 0x80 && cp <= 0x9F)) {
      char buf[16];
      std::snprintf(buf, sizeof buf, "U+%04X", unsigned(cp));
      return std::string("a label may not hold control characters (") + buf + " at byte " +
             std::to_string(i + 1) + ")";
    }
    i += n;
  }
  return {};
}

}  // namespace mimic
