#include "core/sample_space.hpp"

#include "base/error.hpp"

namespace mimic {

std::string to_string(SampleSpace space) {
  return space == SampleSpace::kSpatial ? "spatial" : "spatiotemporal";
}

SampleSpace parse_sample_space(std::string_view s, std::string_view what) {
  if (s == "spatial") return SampleSpace::kSpatial;
  if (s == "spatiotemporal") return SampleSpace::kSpatiotemporal;
  throw Error(std::string(what) + ": unknown value '" + std::string(s) +
              "' (expected one of spatial, spatiotemporal)");
}

}  // namespace mimic
