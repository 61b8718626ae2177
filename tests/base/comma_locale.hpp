// A German locale (decimal comma) for the tests that check mimic's text formats do not follow the
// process's locale, as gst-launch-1.0 and desktop programs set it (setlocale(LC_ALL, "")). The
// build makes it with localedef from Debian's `locales` package into build/test-locale
// (tests/CMakeLists.txt), and the tests' environment names that folder (MIMIC_TEST_LOCPATH).
#pragma once

#include <gtest/gtest.h>

#include <clocale>
#include <cstdio>
#include <cstdlib>
#include <string>

namespace mimic::test {

inline constexpr const char* kCommaLocale = "de_DE.UTF-8";

// The folder holding kCommaLocale, or "" with the reason in *why.
inline std::string comma_locale_path(std::string* why) {
  const char* p = std::getenv("MIMIC_TEST_LOCPATH");
  if (!p || !*p) {
    *why =
        "no de_DE.UTF-8 locale was built for the tests (the build needs localedef and Debian's "
        "`locales` package: make deps installs it)";
    return {};
  }
  return p;
}

// The whole process in kCommaLocale while it lives (LC_ALL, as setlocale(LC_ALL, "") with
// LANG=de_DE.UTF-8 would set it), then back to "C". `ok` is false with `why` when the locale
// cannot be had; a locale that was built but cannot be entered, or that does not write a decimal
// comma, is a test failure.
class ScopedCommaLocale {
 public:
  ScopedCommaLocale() {
    const std::string path = comma_locale_path(&why);
    if (path.empty()) return;
    ::setenv("LOCPATH", path.c_str(), 1);
    if (!std::setlocale(LC_ALL, kCommaLocale)) {
      ADD_FAILURE() << "setlocale(LC_ALL, " << kCommaLocale << ") with LOCPATH=" << path
                    << " failed: the build's test locale is missing";
      why = "locale not found";
      return;
    }
    char b[16];
    std::snprintf(b, sizeof b, "%g", 0.5);
    if (std::string(b) != "0,5") {
      ADD_FAILURE() << kCommaLocale << " writes 0.5 as '" << b << "', not with a decimal comma";
      why = "no decimal comma";
      return;
    }
    ok = true;
  }
  ~ScopedCommaLocale() {
    std::setlocale(LC_ALL, "C");
    ::unsetenv("LOCPATH");
  }
  ScopedCommaLocale(const ScopedCommaLocale&) = delete;
  ScopedCommaLocale& operator=(const ScopedCommaLocale&) = delete;

  bool ok = false;
  std::string why;
};

}  // namespace mimic::test
