#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>

#include "base/atomic_batch.hpp"
#include "base/atomic_file.hpp"
#include "base/error.hpp"
#include "base/read_file.hpp"

namespace fs = std::filesystem;
constexpr mimic::FileKind kText{"a text file", 1u << 20};

TEST(AtomicBatch, NothingChangesBeforeCommitAndNoTemporariesRemain) {
  fs::path dir = fs::temp_directory_path() / ("mimic-io-batch-" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir / "sub");
  const std::string a = (dir / "a.txt").string(), b = (dir / "sub" / "b.txt").string();
  mimic::write_file_atomically(a, "old");
  {
    mimic::AtomicFileBatch batch;
    batch.add(a, "new a");
    batch.add(b, "new b");
    EXPECT_EQ(batch.size(), 2u);
    EXPECT_EQ(mimic::read_file(a, kText), "old");
    EXPECT_FALSE(fs::exists(b));
    batch.commit();
    EXPECT_EQ(batch.size(), 0u);
  }
  EXPECT_EQ(mimic::read_file(a, kText), "new a");
  EXPECT_EQ(mimic::read_file(b, kText), "new b");
  {
    mimic::AtomicFileBatch abandoned;
    abandoned.add(a, "never");
  }
  EXPECT_EQ(mimic::read_file(a, kText), "new a");
  std::size_t entries = 0;
  for (const auto& e : fs::recursive_directory_iterator(dir)) entries += e.is_regular_file();
  EXPECT_EQ(entries, 2u);  // the temporaries are gone
  mimic::AtomicFileBatch bad;
  EXPECT_THROW(bad.add((dir / "no" / "such" / "c").string(), "x"), mimic::Error);
  fs::remove_all(dir);
}
