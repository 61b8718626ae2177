// The pipeline YAML and its parameters (pipelines/spec/spec.cpp): the file's text, then after a
// '\0' the command line's --set arguments, one per line.
#include <vector>

#include "fuzz.hpp"
#include "pipelines/spec/spec.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace mimic;
  std::string_view in = fuzz::bytes(data, size);
  const std::string text(fuzz::take_field(in));
  std::vector<std::string> sets;
  while (!in.empty()) {
    const std::size_t nl = in.find('\n');
    sets.emplace_back(in.substr(0, nl));
    in = nl == std::string_view::npos ? std::string_view() : in.substr(nl + 1);
    if (sets.size() > 64) break;
  }
  pipelines::Diagnostics diag("/fuzz/p.yaml");
  fuzz::accepts([&] { pipelines::parse_spec("/fuzz/p.yaml", text, sets, diag); });
  (void)diag.sorted();
  return 0;
}
