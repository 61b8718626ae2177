// Marker profiles (core/marker_profile.cpp) and robot profiles (core/retarget.cpp): the first
// byte chooses which, the rest is the YAML.
#include "core/marker_profile.hpp"
#include "core/retarget.hpp"
#include "fuzz.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace mimic;
  if (size == 0) return 0;
  const std::string text(fuzz::bytes(data + 1, size - 1));
  if (data[0] & 1)
    fuzz::accepts([&] { RobotProfile::parse(text, "robot.yaml"); });
  else
    fuzz::accepts([&] { MarkerProfile::parse(text, "markers.yaml"); });
  return 0;
}
