#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <fstream>

#include "base/atomic_file.hpp"
#include "base/error.hpp"
#include "base/read_file.hpp"
#include "base_test_util.hpp"

constexpr mimic::FileKind kText{"a text file", 1u << 20};

TEST(AtomicFile, WritesAndReplacesWithoutLeavingTemporaries) {
  namespace fs = std::filesystem;
  fs::path dir = fs::temp_directory_path() / ("mimic-atomic-" + std::to_string(::getpid()));
  fs::create_directories(dir);
  std::string path = (dir / "a.txt").string();
  mimic::write_file_atomically(path, "first");
  mimic::write_file_atomically(path, "second");
  EXPECT_EQ(mimic::read_file(path, kText), "second");
  EXPECT_EQ(std::distance(fs::directory_iterator(dir), fs::directory_iterator()), 1);
  EXPECT_THROW(mimic::write_file_atomically((dir / "no" / "such" / "b").string(), "x"),
               mimic::Error);
  EXPECT_THROW(mimic::read_file((dir / "missing").string(), kText), mimic::Error);
  fs::remove_all(dir);
}

TEST(AtomicFile, StaleTemporariesOfOnePathAreRemovedAndNothingElse) {
  namespace fs = std::filesystem;
  const fs::path dir = mimic::test::fresh_dir("stale");
  const std::string path = (dir / "model.mimic").string();
  for (const char* n :
       {".model.mimic.tmp-abc123", ".model.mimic.tmp-XyZ789", ".model.mimic.tmp-short",
        ".other.mimic.tmp-abc123", "model.mimic.tmp-abc123", "keep.txt"})
    std::ofstream(dir / n) << "x";
  EXPECT_EQ(mimic::remove_stale_temporaries(path), 2u);
  std::vector<std::string> left;
  for (const auto& e : fs::directory_iterator(dir)) left.push_back(e.path().filename().string());
  std::sort(left.begin(), left.end());
  EXPECT_EQ(left, (std::vector<std::string>{".model.mimic.tmp-short", ".other.mimic.tmp-abc123",
                                            "keep.txt", "model.mimic.tmp-abc123"}));
  fs::remove_all(dir);
}

// Two writers of one file: the second is refused with a message that names the first.
TEST(WriterLock, ASecondWriterIsRefusedUntilTheFirstEnds) {
  namespace fs = std::filesystem;
  const fs::path dir = mimic::test::fresh_dir("lock");
  const std::string path = (dir / "model.mimic").string();
  int to_child[2], to_parent[2];
  ASSERT_EQ(::pipe(to_child), 0);
  ASSERT_EQ(::pipe(to_parent), 0);
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    auto l = mimic::WriterLock::acquire(path, "test writer");
    char c = 'l';
    if (::write(to_parent[1], &c, 1) != 1) ::_exit(2);
    if (::read(to_child[0], &c, 1) != 1) ::_exit(3);
    ::_exit(0);
  }
  char c;
  ASSERT_EQ(::read(to_parent[0], &c, 1), 1);
  const std::string e = mimic::test::error_of([&] { mimic::WriterLock::acquire(path, "second"); });
  EXPECT_NE(e.find(path + " is being written by another process (pid " + std::to_string(child) +
                   ", test writer)"),
            std::string::npos)
      << e;
  c = 'x';
  ASSERT_EQ(::write(to_child[1], &c, 1), 1);
  int status = 0;
  ASSERT_EQ(::waitpid(child, &status, 0), child);
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0);
  // The first writer ended (the kernel released its lock): now it can be taken, and again after.
  { auto l = mimic::WriterLock::acquire(path, "third"); }
  auto l = mimic::WriterLock::acquire(path, "fourth");
  EXPECT_TRUE(l.held());
  fs::remove_all(dir);
}
