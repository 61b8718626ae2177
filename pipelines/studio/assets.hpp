// The page's files (pipelines/studio/assets/), compiled into the executable by embed.cmake, so an
// installed mimic needs nothing beside it. MIMIC_STUDIO_ASSETS=DIR serves them from DIR instead
// (for work on the page without rebuilding).
#pragma once

#include <string>

namespace mimic::studio {

// The contents of assets/`name`; throws mimic::Error for an unknown name.
std::string asset(const std::string& name);

}  // namespace mimic::studio
