// Numbers as text whatever the process's locale (base/numbers.hpp): the same text as printf and
// strtod write and read in the "C" locale, and still that text under a locale with a decimal
// comma, where printf and strtod themselves change.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <string>

#include "base/numbers.hpp"
#include "tests/base/comma_locale.hpp"

namespace {

using mimic::fixed_text;
using mimic::general_text;
using mimic::number_from_text;
using mimic::shortest_text;

const double kValues[] = {0.0,
                          -0.0,
                          0.5,
                          -0.5,
                          1.0 / 3,
                          2.0 / 3,
                          1e-7,
                          123456789.0,
                          1e21,
                          -1e-300,
                          4.9e-324,
                          1.7976931348623157e308,
                          0.1 + 0.2,
                          90.0,
                          1234.5,
                          -7.25,
                          999999.5,
                          0.000123456,
                          3.14159265358979};

// printf's %.*g (general) or %.*f (fixed) of v.
std::string c_printf(bool general, int precision, double v) {
  char b[512];
  if (general)
    std::snprintf(b, sizeof b, "%.*g", precision, v);
  else
    std::snprintf(b, sizeof b, "%.*f", precision, v);
  return b;
}

// The reference is the C library's own printf in the "C" locale (the tests run in it).
TEST(Numbers, WriteAsPrintfInTheCLocale) {
  for (double v : kValues) {
    for (int p : {1, 3, 6, 10, 17}) EXPECT_EQ(general_text(v, p), c_printf(true, p, v)) << v;
    for (int d : {0, 1, 3, 6}) EXPECT_EQ(fixed_text(v, d), c_printf(false, d, v)) << v;
  }
  EXPECT_EQ(general_text(0.5), "0.5");
  EXPECT_EQ(general_text(1e6), "1e+06");
  EXPECT_EQ(fixed_text(0.5, 3), "0.500");
  const double inf = std::numeric_limits<double>::infinity();
  EXPECT_EQ(general_text(inf), "inf");
  EXPECT_EQ(general_text(-inf), "-inf");
  EXPECT_EQ(fixed_text(-inf, 3), "-inf");
  EXPECT_EQ(shortest_text(std::numeric_limits<double>::quiet_NaN()), "nan");
}

TEST(Numbers, ShortestTextReadsBackExactly) {
  for (double v : kValues) {
    const std::string t = shortest_text(v);
    ASSERT_TRUE(number_from_text(t)) << t;
    EXPECT_EQ(*number_from_text(t), v) << t;
    EXPECT_EQ(std::signbit(*number_from_text(t)), std::signbit(v)) << t;
    EXPECT_EQ(std::strtod(t.c_str(), nullptr), v) << t;  // and as strtod reads it
  }
  EXPECT_EQ(shortest_text(0.1), "0.1");
  EXPECT_EQ(shortest_text(1e-7), "1e-07");
}

TEST(Numbers, ReadTheWholeTextTheCWay) {
  const std::pair<const char*, double> good[] = {{"0", 0},      {"-1.5", -1.5},   {"+2", 2},
                                                 {".5", 0.5},   {"5.", 5},        {"1e-3", 1e-3},
                                                 {"1E3", 1000}, {"-0.25", -0.25}, {"+1e+2", 100}};
  for (const auto& [t, v] : good) {
    ASSERT_TRUE(number_from_text(t)) << t;
    EXPECT_EQ(*number_from_text(t), v) << t;
    EXPECT_EQ(std::strtod(t, nullptr), v) << t;  // the C library agrees
  }
  EXPECT_TRUE(std::isinf(*number_from_text("inf")));
  EXPECT_LT(*number_from_text("-infinity"), 0);
  EXPECT_TRUE(std::isnan(*number_from_text("nan")));
  for (const char* bad : {"", " 1", "1 ", "0,5", "1.5x", "0x10", "+", "-", "+-1", "++1", ".", "1e",
                          "e5", "1e400", "-1e400", "1e-400", "1_000", "\xef\xbc\x91"})
    EXPECT_FALSE(number_from_text(bad)) << "'" << bad << "'";
}

// What a process under a German locale does: printf writes "0,5" and strtod stops at "0.5"'s
// point; these do not change.
TEST(Numbers, AGermanLocaleChangesNothing) {
  const mimic::test::ScopedCommaLocale de;
  if (!de.ok) GTEST_SKIP() << de.why;
  EXPECT_EQ(c_printf(true, 6, 0.5), "0,5");  // the locale is in force
  char* end = nullptr;
  const char* half = "0.5";
  std::strtod(half, &end);
  EXPECT_EQ(end, half + 1) << "strtod stops at the point under de_DE";
  for (double v : kValues) {
    std::setlocale(LC_ALL, "C");
    const std::string g = c_printf(true, 6, v), f = c_printf(false, 3, v);
    std::setlocale(LC_ALL, mimic::test::kCommaLocale);
    EXPECT_EQ(general_text(v), g);
    EXPECT_EQ(fixed_text(v, 3), f);
    EXPECT_EQ(*number_from_text(shortest_text(v)), v);
  }
  EXPECT_EQ(*number_from_text("0.5"), 0.5);
  EXPECT_FALSE(number_from_text("0,5"));
}

}  // namespace
