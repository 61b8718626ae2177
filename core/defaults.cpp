#include "core/defaults.hpp"

namespace mimic {

Config default_model_config() {
  Config c;
  c.space = SampleSpace::kSpatial;
  c.method = Method::nonincremental_online;
  c.k = 8;
  c.classify_by = ClassifyBy::warped_neighbour;
  c.store_per_class = kDefaultStorePerClass;
  c.warp.window = 0.2;
  c.warp.velocity = 0.0;
  // Off: it passes the leave-one-subject-out rule at k 16 but quadruples the classification time
  // beyond the 1 ms target (docs/evaluation.md, "Session 8").
  c.warp.displacement = 0.0;
  c.warp.mirror = 0.9;
  c.unknown = Threshold{0.0, true};
  c.unknown_distance = Threshold{1.25, true};
  return c;
}

Gate default_gate() {
  Gate g;
  g.min_relative_margin = 0.5;
  return g;
}

}  // namespace mimic
