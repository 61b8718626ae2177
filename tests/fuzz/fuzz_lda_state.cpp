// The LDA state file (core/lda.cpp): the container and the text form of mimic 0.1. The custom
// mutator fixes the container's length and CRC after each mutation (and the text form's crc32
// line), so mutations reach the fields behind the integrity checks.
#include "core/lda.hpp"
#include "fuzz.hpp"
#include "fuzz_crc.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace mimic;
  const std::string_view bytes = fuzz::bytes(data, size);
  LdaModel m;
  if (!fuzz::accepts([&] { m = LdaModel::deserialise(bytes, "f.lda"); })) return 0;
  std::string once;
  if (!fuzz::accepts([&] { once = m.serialise(); }))
    fuzz::violated("a loaded state cannot be saved");
  LdaModel again;
  if (!fuzz::accepts([&] { again = LdaModel::deserialise(once, "again.lda"); }))
    fuzz::violated("a saved state does not load again");
  if (again.serialise() != once) fuzz::violated("save -> load -> save changed the file");
  if (again.to_text() != m.to_text()) fuzz::violated("the text form changed on a round trip");
  // It can be used: synthesis from every class.
  if (m.classes() > 0 && m.rows() * m.frames() <= (1 << 14) && m.scatter_size() <= 512) {
    fuzz::accepts([&] {
      const auto eb = m.eigen_behaviours();
      for (std::size_t i = 0; i < m.classes(); ++i)
        m.synthesise(i, eb, SynthesisAnchor::kGrandMean);
    });
  }
  return 0;
}

MIMIC_FUZZ_FIX_CRC(/*header_v1=*/false)
