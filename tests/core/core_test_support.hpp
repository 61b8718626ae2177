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

// MSR Action3D's 2D skeletons, read from the data set beside the checkout (never copied into the
// repository); tests that need them skip with the reason when they are absent.
inline const std::string msr_action3d_dir = std::string(MIMIC_SHARED_DIR) + "/data/msr-action3d-2d";
inline bool have_msr_action3d() {
  return std::filesystem::exists(msr_action3d_dir + "/a10_s01_e01_skeleton.txt");
}

}  // namespace core_test

// Skips a test of the capture benchmark's scenes when MSR Action3D is absent.
#define NEED_CAPTURE_DATA()                                                                \
  if (!core_test::have_msr_action3d())                                                     \
  GTEST_SKIP() << "MSR Action3D 2D skeletons not found at " << core_test::msr_action3d_dir \
               << " (the capture benchmark draws their motion)"
