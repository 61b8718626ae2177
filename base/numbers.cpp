#include "base/numbers.hpp"

#include <charconv>
#include <system_error>

namespace mimic {

namespace {

// to_chars writes "inf", "-inf", "nan" (and "-nan") for the special values, as printf does. The
// buffer holds the longest text asked for (fixed with 17 decimals of 1.8e308: 327 characters), so
// it never reports a lack of room.
template <typename... Format>
std::string to_text(double v, Format... format) {
  char b[400];
  return std::string(b, std::to_chars(b, b + sizeof b, v, format...).ptr);
}

}  // namespace

std::string shortest_text(double v) { return to_text(v); }

std::string general_text(double v, int significant) {
  return to_text(v, std::chars_format::general, significant < 1 ? 1 : significant);
}

std::string fixed_text(double v, int decimals) {
  return to_text(v, std::chars_format::fixed, decimals < 0 ? 0 : decimals > 17 ? 17 : decimals);
}

std::optional<double> number_from_text(std::string_view text) {
  if (text.empty()) return std::nullopt;
  const char* b = text.data();
  const char* e = b + text.size();
  // from_chars takes a leading '-' but not '+'; "+-1" stays refused.
  if (*b == '+' && e - b > 1 && b[1] != '-') ++b;
  double v = 0;
  const auto r = std::from_chars(b, e, v, std::chars_format::general);
  if (r.ec != std::errc() || r.ptr != e) return std::nullopt;
  return v;
}

}  // namespace mimic
