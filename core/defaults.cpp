#include "core/defaults.hpp"

namespace mimic {

Config default_model_config() {
  Config c;
  c.space = SampleSpace::kSpatial;
  c.method = Method::nonincremental_online;
  // k 16 with the displacement and its shortlist (docs/evaluation.md, "Session 11"): k 8 without
  // the displacement until session 11.
  c.k = kDefaultK;
  c.k_at_most_dimension = true;  // min(16, d) where d is known (IncrementalPca::init_shape)
  c.classify_by = ClassifyBy::warped_neighbour;
  c.store_per_class = kDefaultStorePerClass;
  c.warp.window = 0.2;
  c.warp.velocity = 0.0;
  // The motion from the initial pose (docs/evaluation.md, "Session 8"), with the shortlist that
  // brings its classification time within the 1 ms target: the nearest 2 classes by the first 8
  // coefficients, then the exact search over all 32 rows among their exemplars (not exact; the
  // same leave-one-subject-out decisions as the exact search; "Session 11").
  c.warp.displacement = 1.0;
  c.warp.shortlist_rows = 8;
  c.warp.shortlist_classes = 2;
  c.warp.mirror = 0.9;
  c.unknown = Threshold{0.0, true};
  // 2.5 since session 11 (1.25 until then, chosen for k 8 without the displacement): the smallest
  // of its grid for which LOSO flags no more known sequences than session 6's 2.4%
  // (docs/evaluation.md, "Session 11: unknowns under the new defaults").
  c.unknown_distance = Threshold{2.5, true};
  return c;
}

Gate default_gate() {
  Gate g;
  g.min_relative_margin = 0.5;
  return g;
}

}  // namespace mimic
