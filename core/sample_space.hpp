// The two sample spaces of the method (docs/learning.md, "Sample spaces"), shared by the
// incremental PCA (core/ipca.hpp) and the LDA synthesis (core/lda.hpp): one name per idea.
#pragma once

#include <string>
#include <string_view>

namespace mimic {

enum class SampleSpace {
  // The paper's form: X_i a (dims*l) x q matrix, mean (dims*l) x q, scatter (dims*l) x (dims*l),
  // S = sum (X_i - m)(X_i - m)^T.
  kSpatial,
  // vec(X_i), dims*l*q values; scatter (dims*l*q) x (dims*l*q).
  kSpatiotemporal,
};

std::string to_string(SampleSpace space);  // "spatial" / "spatiotemporal"
// Throws mimic::Error "WHAT: unknown value 'S' (expected one of spatial, spatiotemporal)".
SampleSpace parse_sample_space(std::string_view s, std::string_view what = "space");

}  // namespace mimic
