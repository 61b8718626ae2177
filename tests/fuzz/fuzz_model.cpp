// The ipca model file (core/model_file.cpp). With libFuzzer, a custom mutator keeps mutated files
// past the CRC: after a mutation it fixes the length field and the CRC-32, so the fuzzer explores
// the fields behind the integrity check instead of the check itself.
#include <Eigen/Core>

#include "core/ipca.hpp"
#include "fuzz.hpp"
#include "fuzz_crc.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace mimic;
  const std::string_view bytes = fuzz::bytes(data, size);
  IncrementalPca m;
  if (!fuzz::accepts([&] { m = IncrementalPca::deserialise(bytes, "f.mimic"); })) return 0;
  // A model that loads can be saved, and saving is a fixed point after one round.
  std::string once;
  if (!fuzz::accepts([&] { once = m.serialise(); })) return 0;  // e.g. an overflow on refresh
  IncrementalPca again;
  if (!fuzz::accepts([&] { again = IncrementalPca::deserialise(once, "again.mimic"); }))
    fuzz::violated("a saved model does not load again");
  if (again.serialise() != once) fuzz::violated("save -> load -> save changed the file");
  // And it can be used: classify and learn a sequence of its shape.
  if (m.rows() > 0 && m.rows() * m.cols() <= (1u << 16)) {
    Sequence s;
    const Eigen::Index rows = Eigen::Index(m.config().space == SampleSpace::kSpatial
                                               ? m.rows()
                                               : m.rows() / std::max<std::size_t>(1, m.frames()));
    s.X = Eigen::MatrixXd::Constant(rows, Eigen::Index(m.frames()), 0.25);
    fuzz::accepts([&] { m.classify(s); });
    s.label = "fuzz";
    fuzz::accepts([&] { m.update(s); });
  }
  return 0;
}

MIMIC_FUZZ_FIX_CRC(/*header_v1=*/true)
