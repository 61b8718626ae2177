// LLVMFuzzerCustomMutator for the state files: mutate, then make the container's length field and
// CRC-32 right again (and, for the text LDA state, its "crc32 XXXXXXXX" line), so most mutated
// inputs pass the integrity check and reach the field parsers. Only in libFuzzer builds
// (MIMIC_LIBFUZZER); the replay driver has no mutator.
#pragma once

#include <cstring>
#include <string>

#include "base/crc32.hpp"

namespace mimic::fuzz {

inline std::size_t fix_container(std::uint8_t* data, std::size_t size, std::size_t max_size) {
  if (size >= 6 && std::memcmp(data, "mimic-lda ", std::min<std::size_t>(size, 10)) == 0) {
    // The text form: replace (or add) the last line with the right crc32 line.
    std::string t(reinterpret_cast<char*>(data), size);
    const std::size_t at = t.rfind("crc32 ");
    std::string body = at == std::string::npos ? t : t.substr(0, at);
    if (!body.empty() && body.back() != '\n') body += '\n';
    char line[32];
    std::snprintf(line, sizeof line, "crc32 %08x\n", mimic::crc32(body));
    t = body + line;
    if (t.size() > max_size) return size;
    std::memcpy(data, t.data(), t.size());
    return t.size();
  }
  if (size < 28) return size;
  const std::uint64_t total = size;
  std::memcpy(data + 16, &total, 8);
  const std::uint32_t crc =
      mimic::crc32(std::string_view(reinterpret_cast<const char*>(data), size - 4));
  std::memcpy(data + size - 4, &crc, 4);
  return size;
}

}  // namespace mimic::fuzz

#ifdef MIMIC_LIBFUZZER
extern "C" std::size_t LLVMFuzzerMutate(std::uint8_t* data, std::size_t size, std::size_t max_size);
#define MIMIC_FUZZ_FIX_CRC(header_v1)                                                       \
  extern "C" std::size_t LLVMFuzzerCustomMutator(std::uint8_t* data, std::size_t size,      \
                                                 std::size_t max_size, unsigned int seed) { \
    (void)(header_v1);                                                                      \
    const std::size_t n = LLVMFuzzerMutate(data, size, max_size);                           \
    /* One mutation in 16 keeps its broken CRC, so the check itself stays covered. */       \
    if (seed % 16 == 0) return n;                                                           \
    return mimic::fuzz::fix_container(data, n, max_size);                                   \
  }
#else
#define MIMIC_FUZZ_FIX_CRC(header_v1)
#endif
