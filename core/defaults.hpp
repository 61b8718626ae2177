// The defaults of recognition, one definition for seqbuffer ! ipca, `mimic eval` and
// `mimic reproduce`: how a segment becomes a sequence (core/preparation.hpp) and how the model
// learns and classifies it. Every value was chosen by leave-one-subject-out on the training
// subjects of MSR Action3D (docs/evaluation.md, "Defaults and why").
#pragma once

#include <cstddef>

#include "core/ipca.hpp"
#include "core/preparation.hpp"

namespace mimic {

// Exemplars kept per class for classification (a uniform random sample of the class beyond).
inline constexpr std::size_t kDefaultStorePerClass = 64;

// The incremental PCA's defaults for recognition: spatial space, non-incremental on-line method,
// k = 16, time-warped nearest neighbour (window 0.2, mirrored matches at 0.9, the displacement
// from the first frame at weight 1, a shortlist of 2 classes by the first 8 coefficients) over at
// most kDefaultStorePerClass exemplars per class, unknown detection on the reconstruction error
// and on the distance. k is at most the frame dimension d: on a smaller layout (fewer than 8
// markers in 2D) the default k is d, decided at the first sequence and recorded in the model; a k
// set explicitly above d is refused.
inline constexpr int kDefaultK = 16;
Config default_model_config();

// The self-training gate of the defaults (ipca's gate-* properties).
Gate default_gate();

}  // namespace mimic
