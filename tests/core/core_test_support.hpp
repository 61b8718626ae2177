// Helpers shared by the core tests: a fresh folder per test process and the message of the error
// a piece of code throws.
#pragma once

#include <unistd.h>

#include <cstdlib>
#include <exception>
#include <filesystem>
#include <string>

#include "base/error.hpp"

namespace core_test {

// An empty folder "<prefix>-<name>-<pid>" under $MIMIC_TEST_TMP (or the system's temporary
// folder), made anew: ctest runs each test in a process of its own.
inline std::filesystem::path fresh_dir(const std::string& prefix, const std::string& name) {
  const char* t = std::getenv("MIMIC_TEST_TMP");
  const std::filesystem::path d =
      std::filesystem::path(t ? t : std::filesystem::temp_directory_path().string()) /
      (prefix + "-" + name + "-" + std::to_string(::getpid()));
  std::filesystem::remove_all(d);
  std::filesystem::create_directories(d);
  return d;
}

// The message of the mimic::Error `f` throws; "(no error)" when it throws none, and "not a
// mimic::Error: ..." for any other exception (which a test then sees as a wrong message).
template <typename F>
std::string error_of(F&& f) {
  try {
    f();
  } catch (const mimic::Error& e) {
    return e.what();
  } catch (const std::exception& e) {
    return std::string("not a mimic::Error: ") + e.what();
  }
  return "(no error)";
}

}  // namespace core_test
