// Checks on text that comes from outside: UTF-8 validity and behaviour labels.
#pragma once

#include <cstddef>
#include <string>
#include <string_view>

namespace mimic {

// A behaviour label (ranges files, model and LDA state files, learned classes) has at most this
// many bytes.
inline constexpr std::size_t kMaxLabelBytes = 256;

// Whether `text` is well-formed UTF-8 (no overlong forms, surrogates or code points past
// U+10FFFF). When not, *bad_at is the offset of the first byte that is wrong.
bool valid_utf8(std::string_view text, std::size_t* bad_at = nullptr);

// What is wrong with `label` as a behaviour label, or "" when nothing is: empty, longer than
// kMaxLabelBytes, not UTF-8, or holding a control character (C0 including tab and line breaks,
// DEL, C1: no terminal escape sequence can ride in a label). *at is the byte offset of the problem.
std::string label_problem(std::string_view label, std::size_t* at = nullptr);

}  // namespace mimic
