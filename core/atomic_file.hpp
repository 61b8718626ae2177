// Moved to core/base/ (the base library core and hw share); kept so existing includes still work.
#pragma once

#include "core/base/atomic_file.hpp"
#include "core/base/read_file.hpp"
