// A fresh folder per test for the base library's tests (under MIMIC_TEST_TMP when set).
#pragma once

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <string>

namespace mimic::test {

inline std::filesystem::path fresh_dir(const std::string& name) {
  const char* t = std::getenv("MIMIC_TEST_TMP");
  const std::filesystem::path root = t ? t : std::filesystem::temp_directory_path().string();
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  const std::filesystem::path dir =
      root / ("base-" + name + "-" + (info ? std::string(info->name()) : "x") + "-" +
              std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

template <typename F>
std::string error_of(F&& f) {
  try {
    f();
  } catch (const std::exception& e) {
    return e.what();
  }
  return "(no error)";
}

}  // namespace mimic::test
