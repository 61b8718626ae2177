// Shared by the fuzz targets (tests/fuzz/fuzz_*.cpp). Each target defines LLVMFuzzerTestOneInput;
// built with clang's -fsanitize=fuzzer by `make fuzz`, and with the normal compiler and
// replay_main.cpp (every kept corpus file fed once) by `make test` / `make test-sanitize`.
//
// The rule every target checks: outside input may be refused only with mimic::Error (one readable
// line). Any other exception (std::bad_alloc, std::length_error, ...), a crash, a sanitizer report,
// a leak or a hang is a finding.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <string_view>

#include "base/error.hpp"

namespace mimic::fuzz {

inline std::string_view bytes(const std::uint8_t* data, std::size_t size) {
  return {reinterpret_cast<const char*>(data), size};
}

// A property the target checks beyond "no crash" failed: abort so the fuzzer keeps the input.
[[noreturn]] inline void violated(const char* what, const std::string& detail = {}) {
  std::fprintf(stderr, "fuzz property violated: %s %s\n", what, detail.c_str());
  std::abort();
}

// Runs `f`, accepting only mimic::Error as a refusal; returns whether it succeeded.
template <typename F>
bool accepts(F&& f) {
  try {
    f();
    return true;
  } catch (const mimic::Error& e) {
    const std::string_view w = e.what();
    if (w.empty() || w.find('\n') != std::string_view::npos)
      violated("an error message must be one non-empty line:", std::string(w));
    return false;
  }
}

// The part of `in` before the first '\0' (and the rest after it).
inline std::string_view take_field(std::string_view& in) {
  const std::size_t z = in.find('\0');
  const std::string_view head = in.substr(0, z);
  in = z == std::string_view::npos ? std::string_view() : in.substr(z + 1);
  return head;
}

}  // namespace mimic::fuzz
