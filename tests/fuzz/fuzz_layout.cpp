// Layout files (core/layout_file.cpp): a layout that reads is written back and reads the same.
#include "core/layout_file.hpp"
#include "fuzz.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace mimic;
  const std::string text(fuzz::bytes(data, size));
  LayoutFile l;
  if (!fuzz::accepts([&] { l = parse_layout_with_rest(text, "l.yaml"); })) return 0;
  LayoutFile back;
  if (!fuzz::accepts(
          [&] { back = parse_layout_with_rest(layout_yaml(l.layout, l.rest), "again.yaml"); }) ||
      !(back == l))
    fuzz::violated("a layout that was read does not read back the same");
  return 0;
}
