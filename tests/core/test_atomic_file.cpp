#include <gtest/gtest.h>

#include <filesystem>

#include "core/atomic_file.hpp"
#include "core/error.hpp"

TEST(AtomicFile, WritesAndReplacesWithoutLeavingTemporaries) {
  namespace fs = std::filesystem;
  fs::path dir = fs::temp_directory_path() / ("mimic-atomic-" + std::to_string(::getpid()));
  fs::create_directories(dir);
  std::string path = (dir / "a.txt").string();
  mimic::write_file_atomically(path, "first");
  mimic::write_file_atomically(path, "second");
  EXPECT_EQ(mimic::read_file(path), "second");
  EXPECT_EQ(std::distance(fs::directory_iterator(dir), fs::directory_iterator()), 1);
  EXPECT_THROW(mimic::write_file_atomically((dir / "no" / "such" / "b").string(), "x"),
               mimic::Error);
  EXPECT_THROW(mimic::read_file((dir / "missing").string()), mimic::Error);
  fs::remove_all(dir);
}
