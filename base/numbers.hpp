// Numbers as text, the same in every process whatever its locale. gst-launch-1.0, GTK and most
// desktop programs call setlocale(LC_ALL, ""); under a German or French locale printf("%g", 0.5)
// then writes "0,5" (a broken CSV field, a model record another process cannot read) and strtod
// stops at the point of "0.5". mimic's elements and libraries run inside such processes, so every
// number they write or read as text goes through these, which use std::to_chars / from_chars
// (they never look at the locale).
#pragma once

#include <optional>
#include <string>
#include <string_view>

namespace mimic {

// The shortest text that reads back as exactly `v` ("0.5", "1e-07", "inf", "-inf", "nan").
std::string shortest_text(double v);
// As printf("%.*g", significant, v) in the C locale ("0.5", "1e+06", "inf").
std::string general_text(double v, int significant = 6);
// As printf("%.*f", decimals, v) in the C locale ("0.500", "-12.0", "inf").
std::string fixed_text(double v, int decimals);

// The whole of `text` as a number written the C way: an optional sign, digits with an optional
// point, an optional exponent ("-1.5", "+2", ".5", "5.", "1e-3"), or "inf"/"infinity"/"nan" in
// any case. nullopt for anything else: empty, a decimal comma, hexadecimal, surrounding spaces,
// trailing text, or a value beyond double's range (1e400, and 1e-400, which would read as 0).
std::optional<double> number_from_text(std::string_view text);

}  // namespace mimic
