// Issue 17, "Crash and concurrency safety": a model save killed with SIGKILL at random moments
// never leaves a half-written or unreadable model. A child process learns and saves the model as
// checkpoints (base/checkpoint.hpp, as a learning pipeline does) in a loop; the parent kills
// it at a random moment, then loads what is on disk: it must be a whole model of a generation at
// least as new as the last one seen, holding exactly the sequences that generation learned. The
// temporaries a kill leaves beside the model are removed by the next writer's first save.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <random>
#include <thread>

#include "base/checkpoint.hpp"
#include "base/error.hpp"
#include "core/ipca.hpp"
#include "core_test_support.hpp"
#include "ipca_test_util.hpp"

namespace fs = std::filesystem;
using mimic::CheckpointId;
using mimic::IncrementalPca;

using core_test::fresh_dir;

namespace {

constexpr char kMagic[] = "MIMICPCA";
// Generations of run r are r * kPerRun + j, j = the sequences learned so far (from 1).
constexpr std::uint64_t kPerRun = 1000000;

std::size_t temporaries(const fs::path& dir) {
  std::size_t n = 0;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.path().filename().string().find(".tmp-") != std::string::npos) ++n;
  return n;
}

// The child: learns one sequence after another and saves after each, as generation
// run * kPerRun + updates, until killed (or `saves` saves when not 0). Never returns.
[[noreturn]] void learn_and_save(const std::string& path, std::uint64_t run, int saves) {
  try {
    mimic::CheckpointFile file(path, kMagic, "kill test");
    mimic::Config c;
    c.space = mimic::SampleSpace::kSpatiotemporal;
    c.k = 4;
    c.store_per_class = 8;
    IncrementalPca m(c);
    ipca_test::Generator g(24, 8, 6, unsigned(run));
    const std::uint64_t lineage = mimic::new_lineage();
    for (int i = 0; saves == 0 || i < saves; ++i) {
      m.update(g.next(i % 3 ? "walk" : "wave"));
      const CheckpointId id{run * kPerRun + m.updates(), lineage};
      file.save(m.serialise(id), id);
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "child: %s\n", e.what());
    ::_exit(3);
  }
  ::_exit(0);
}

}  // namespace

TEST(ModelKill, ASaveKilledAtAnyMomentLeavesTheOldOrTheNewModelWhole) {
  const fs::path dir = fresh_dir("kill", "saves");
  const std::string path = (dir / "model.mimic").string();
  std::mt19937 rng(20261217);
  // Odd runs are killed 0-60 ms after the fork (before their first save or in it, or later); even
  // runs once their first save is on disk, 0-20 ms later (inside a save or between two: a save is
  // mostly fsync). Waiting for the first save makes the test independent of the machine's load.
  std::uniform_int_distribution<int> early_us(0, 60000), late_us(0, 20000);
  constexpr int kKills = 60;
  std::uint64_t last = 0;
  int left_temporaries = 0;
  auto generation_on_disk = [&]() -> std::uint64_t {
    if (!fs::exists(path)) return 0;
    const auto id = IncrementalPca::checkpoint_of(mimic::read_file(path, mimic::kModelFileKind));
    return id ? id->generation : 0;
  };
  for (int run = 1; run <= kKills; ++run) {
    const std::uint64_t first = std::uint64_t(run) * kPerRun + 1;
    const pid_t pid = ::fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) learn_and_save(path, std::uint64_t(run), 0);
    const bool late = run % 2 == 0;
    if (late) {
      const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(20);
      while (generation_on_disk() < first && std::chrono::steady_clock::now() < until)
        std::this_thread::sleep_for(std::chrono::microseconds(500));
    }
    std::this_thread::sleep_for(std::chrono::microseconds(late ? late_us(rng) : early_us(rng)));
    ASSERT_EQ(::kill(pid, SIGKILL), 0);
    int status = 0;
    ASSERT_EQ(::waitpid(pid, &status, 0), pid);
    ASSERT_TRUE(WIFSIGNALED(status)) << "the child ended by itself (status " << status << ")";
    if (temporaries(dir) > 0) ++left_temporaries;
    if (!fs::exists(path)) {
      ASSERT_EQ(last, 0u) << "the model disappeared after kill " << run;
      continue;  // killed before any save
    }
    // Whatever the moment of the kill, the file is one whole generation.
    IncrementalPca m;
    ASSERT_NO_THROW(m = IncrementalPca::load(path)) << "after kill " << run;
    const auto id = IncrementalPca::checkpoint_of(mimic::read_file(path, mimic::kModelFileKind));
    ASSERT_TRUE(id);
    EXPECT_GE(id->generation, last) << "after kill " << run;
    if (late) {
      EXPECT_GE(id->generation, first) << "after kill " << run;
    }
    EXPECT_EQ(m.updates(), id->generation % kPerRun) << "after kill " << run;
    last = id->generation;
    const std::string prev = mimic::previous_generation_path(path);
    if (fs::exists(prev)) {
      ASSERT_NO_THROW(IncrementalPca::load(prev)) << "after kill " << run;
    }
  }
  // A run that is not killed: its first save removes what the killed writers left.
  const pid_t pid = ::fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) learn_and_save(path, kKills + 1, 3);
  int status = 0;
  ASSERT_EQ(::waitpid(pid, &status, 0), pid);
  ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << status;
  EXPECT_EQ(temporaries(dir), 0u);
  EXPECT_EQ(IncrementalPca::load(path).updates(), 3u);
  std::printf("%d kills, %d left a temporary (removed by the next save)\n", kKills,
              left_temporaries);
  fs::remove_all(dir);
}
