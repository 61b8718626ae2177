// Labelled time ranges (core/segment.cpp): ranges that read are sorted, non-overlapping, with
// valid labels.
#include "base/text.hpp"
#include "core/segment.hpp"
#include "fuzz.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace mimic;
  std::vector<LabelRange> r;
  if (!fuzz::accepts([&] { r = parse_label_ranges(fuzz::bytes(data, size), "r.csv"); })) return 0;
  for (std::size_t i = 0; i < r.size(); ++i) {
    if (!(r[i].end > r[i].start)) fuzz::violated("a range ends before it starts");
    if (!label_problem(r[i].label).empty()) fuzz::violated("a label passed that should not");
    if (i && r[i].start < r[i - 1].end - 1e-9) fuzz::violated("ranges overlap");
    (void)label_at(r, r[i].start);
  }
  return 0;
}
