// Issue 17, "Crash and concurrency safety": a model save killed with SIGKILL at random moments
// never leaves a half-written or unreadable model. A child process learns and saves the model as
// checkpoints (core/base/checkpoint.hpp, as a learning pipeline does) in a loop; the parent kills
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

#include "core/base/checkpoint.hpp"
#include "core/base/error.hpp"
#include "core/ipca.hpp"
#include "ipca_test_util.hpp"

namespace fs = std::filesystem;
using mimic::CheckpointId;
using mimic::IncrementalPca;

namespace {

constexpr char kMagic[] = "MIMICPCA";
// Generations of run r are r * kPerRun + j, j = the sequences learned so far (from 1).
constexpr std::uint64_t kPerRun = 1000000;

fs::path fresh_dir(const std::string& name) {
  const char* t = std::getenv("MIMIC_TEST_TMP");
  fs::path d = fs::path(t ? t : fs::temp_directory_path().string()) /
               ("kill-" + name + "-" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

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
  const fs::path dir = fresh_dir("saves");
  const std::string path = (dir / "model.mimic").string();
  std::mt19937 rng(20261217);
  // A child needs some milliseconds to its first save, and each save is mostly fsync: kill within
  // the first 60 ms, so that kills fall before the first save, inside saves and between them.
  std::uniform_int_distribution<int> delay_us(0, 60000);
  constexpr int kKills = 60;
  std::uint64_t last = 0;
  int changed = 0, left_temporaries = 0;
  for (int run = 1; run <= kKills; ++run) {
    const pid_t pid = ::fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) learn_and_save(path, std::uint64_t(run), 0);
    std::this_thread::sleep_for(std::chrono::microseconds(delay_us(rng)));
    ASSERT_EQ(::kill(pid, SIGKILL), 0);
    int status = 0;
    ASSERT_EQ(::waitpid(pid, &status, 0), pid);
    ASSERT_TRUE(WIFSIGNALED(status)) << "the child ended by itself (status " << status << ")";
    if (temporaries(dir) > 0) ++left_temporaries;
    if (!fs::exists(path)) {
      ASSERT_EQ(last, 0u) << "the model disappeared after kill " << run;
      continue;  // killed before its first save
    }
    // Whatever the moment of the kill, the file is one whole generation.
    IncrementalPca m;
    ASSERT_NO_THROW(m = IncrementalPca::load(path)) << "after kill " << run;
    const auto id = IncrementalPca::checkpoint_of(mimic::read_file(path, mimic::kModelFileKind));
    ASSERT_TRUE(id);
    EXPECT_GE(id->generation, last) << "after kill " << run;
    EXPECT_EQ(m.updates(), id->generation % kPerRun) << "after kill " << run;
    if (id->generation != last) ++changed;
    last = id->generation;
    const std::string prev = mimic::previous_generation_path(path);
    if (fs::exists(prev)) {
      ASSERT_NO_THROW(IncrementalPca::load(prev)) << "after kill " << run;
    }
  }
  // The kills fell at different moments: some runs saved something new before theirs.
  EXPECT_GE(changed, 5);
  // A run that is not killed: its first save removes what the killed writers left.
  const pid_t pid = ::fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) learn_and_save(path, kKills + 1, 3);
  int status = 0;
  ASSERT_EQ(::waitpid(pid, &status, 0), pid);
  ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << status;
  EXPECT_EQ(temporaries(dir), 0u);
  EXPECT_EQ(IncrementalPca::load(path).updates(), 3u);
  std::printf("%d kills, %d left a newer model, %d left a temporary (removed by the next save)\n",
              kKills, changed, left_temporaries);
  fs::remove_all(dir);
}
