// "Did you mean ...?": the closest of a set of names.
#pragma once

#include <cstddef>
#include <string>
#include <string_view>
#include <vector>

namespace mimic::pipelines {

// Edit distance (insertions, deletions, substitutions, swaps of neighbours), case-insensitive;
// '_' equals '-'.
std::size_t edit_distance(std::string_view a, std::string_view b);

// The candidate closest to `name`, if close enough to be a likely typo (at most a third of the
// letters differ, at least one, never all); ties go to the alphabetically first. Empty when none.
std::string closest(std::string_view name, const std::vector<std::string>& candidates);

// " (did you mean 'x'?)" or "".
std::string did_you_mean(std::string_view name, const std::vector<std::string>& candidates);

}  // namespace mimic::pipelines
