// Issue 17, "Crash and concurrency safety": a learning pipeline killed with SIGKILL at random
// moments, 50 times and more (during saves too). ipca saves its model every sequence
// (save-interval=1) and lda-synth its LDA state at each of the model's checkpoints (the pair:
// base/checkpoint.hpp, elements/checkpoint_pair.hpp). After each kill, what the next start
// loads (ipca first takes back a checkpoint lda-synth never reached: core rewind_leader, run here
// on a copy of the files) must be a whole model and a whole state of the same checkpoint, holding
// the same sequences; a checkpoint never goes back beyond one seen before. A last run that is not
// killed ends with the pair consistent and no temporary file beside them. And two learning
// pipelines on one model: the second is refused (the model's writer lock).
#include <fcntl.h>
#include <gst/gst.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <optional>
#include <random>
#include <sstream>
#include <thread>
#include <vector>

#include "base/checkpoint.hpp"
#include "base/error.hpp"
#include "core/ipca.hpp"
#include "core/lda.hpp"
#include "element_test_support.hpp"

namespace fs = std::filesystem;

namespace {

// gst-launch-1.0 is the system's, built without sanitizers: it cannot load a plugin built with
// one (make test-sanitize, make test-tsan).
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
#define SKIP_UNDER_SANITIZER() GTEST_SKIP() << "the plugin is built with a sanitizer"
#else
#define SKIP_UNDER_SANITIZER() (void)0
#endif

// Three markers at 10 fps; `segments` labelled behaviours of 12 frames each (wave, walk, bend in
// turn), each a different motion with a little variation from segment to segment.
std::string marker_csv(int segments) {
  std::ostringstream o;
  o << "# mimic markers v1\n# dims: 2\n# markers: a,b,c\n# bones: a-b,b-c\n# fps: 10\n"
       "time,label,a.x,a.y,a.conf,b.x,b.y,b.conf,c.x,c.y,c.conf\n";
  const char* labels[] = {"wave", "walk", "bend"};
  int frame = 0;
  for (int s = 0; s < segments; ++s) {
    const int kind = s % 3;
    for (int j = 0; j < 12; ++j, ++frame) {
      const double t = j / 11.0, v = 1.0 + 0.05 * (s % 7);
      const double a = kind == 0 ? std::sin(6.283 * t) * 20 * v : kind == 1 ? t * 30 * v : 0;
      const double b = kind == 1 ? std::cos(6.283 * t) * 15 * v : kind == 2 ? t * t * 25 * v : 3;
      o << frame / 10.0 << ',' << labels[kind] << ',' << 100 + a << ',' << 50 + b << ",1,"
        << 100 + b << ',' << 80 + a * 0.5 << ",1," << 100 - a << ',' << 110 + b * 0.3 << ",1\n";
    }
  }
  return o.str();
}

std::size_t temporaries(const fs::path& dir) {
  std::size_t n = 0;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.path().filename().string().find(".tmp-") != std::string::npos) ++n;
  return n;
}

std::vector<std::string> words(const std::string& s) {
  std::istringstream in(s);
  std::vector<std::string> w;
  for (std::string x; in >> x;) w.push_back(x);
  return w;
}

[[noreturn]] void exec_gst_launch(const std::vector<std::string>& args) {
  const int null = ::open("/dev/null", O_WRONLY);
  if (null >= 0) {
    ::dup2(null, 1);
    ::dup2(null, 2);
  }
  std::vector<char*> argv;
  static std::string prog = "gst-launch-1.0", quiet = "-q";
  argv.push_back(prog.data());
  argv.push_back(quiet.data());
  for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  ::execvp(argv[0], argv.data());
  ::_exit(127);
}

std::optional<mimic::CheckpointId> model_id(const std::string& path) {
  if (!fs::exists(path)) return std::nullopt;
  try {
    return mimic::IncrementalPca::checkpoint_of(mimic::read_file(path, mimic::kModelFileKind));
  } catch (const mimic::Error&) {
    return std::nullopt;
  }
}

// What the next start would load, from a copy of the files in `check` (the originals stay for the
// next run): after rewind_leader, the model and the state. Returns the checkpoint (generation 0
// when there is no model yet) and whether a checkpoint had to be taken back.
struct Loaded {
  std::uint64_t generation = 0;
  bool rewound = false;
};
Loaded load_as_the_next_start(const fs::path& dir, const fs::path& check,
                              const std::string& follower_named, const std::string& where) {
  Loaded out;
  fs::remove_all(check);
  fs::create_directories(check);
  for (const char* f : {"m.mimic", "m.mimic.prev", "s.lda", "s.lda.prev"})
    if (fs::exists(dir / f)) fs::copy_file(dir / f, check / f);
  const std::string m = (check / "m.mimic").string(), s = (check / "s.lda").string();
  {
    auto lock = mimic::WriterLock::acquire(m, "check");
    const std::string said = mimic::rewind_leader(
        lock, "MIMICPCA", s, "MIMICLDA", mimic::kModelFileKind,
        [&](std::string_view b) { return mimic::partner_in(b, "MIMICPCA", m) == follower_named; });
    out.rewound = !said.empty();
    EXPECT_EQ(said.find("apart"), std::string::npos) << where << ": " << said;
  }
  if (!fs::exists(m)) {
    EXPECT_FALSE(fs::exists(s)) << where << ": a state without its model";
    return out;
  }
  mimic::IncrementalPca model;
  mimic::LdaModel lda;
  std::string mb, sb;
  EXPECT_NO_THROW(mb = mimic::read_file(m, mimic::kModelFileKind)) << where;
  EXPECT_NO_THROW(model = mimic::IncrementalPca::deserialise(mb, m)) << where;
  EXPECT_TRUE(fs::exists(s)) << where << ": a model checkpoint without its state";
  if (!fs::exists(s)) return out;
  EXPECT_NO_THROW(sb = mimic::read_file(s, mimic::kLdaStateFileKind)) << where;
  EXPECT_NO_THROW(lda = mimic::LdaModel::deserialise(sb, s)) << where;
  const auto mid = mimic::IncrementalPca::checkpoint_of(mb);
  const auto sid = mimic::LdaModel::checkpoint_of(sb);
  EXPECT_TRUE(mid && sid && *mid == *sid) << where << ": model at " << (mid ? mid->generation : 0)
                                          << ", state at " << (sid ? sid->generation : 0);
  // The same checkpoint holds the same sequences: every labelled one, learned by both.
  EXPECT_EQ(model.updates(), lda.n()) << where;
  EXPECT_EQ(mimic::partner_in(sb, "MIMICLDA", s),
            fs::absolute(dir / "m.mimic").lexically_normal().string())
      << where;
  out.generation = mid ? mid->generation : 0;
  return out;
}

}  // namespace

TEST(CheckpointKill, ALearningPipelineKilledAtAnyMomentLeavesAModelAndStateOfOneCheckpoint) {
  SKIP_UNDER_SANITIZER();
  mimic_test::init_gst();  // the environment the children inherit: this build's plugin
  const fs::path dir = mimic_test::temp_dir("checkpoint-kill");
  fs::remove_all(dir);
  fs::create_directories(dir);
  const fs::path check = dir / "check";
  const std::string csv = mimic_test::write_file((dir / "in.csv").string(), marker_csv(45));
  // As lda-synth and ipca name each other in the files: absolute.
  const std::string model = fs::absolute(dir / "m.mimic").lexically_normal().string();
  const std::string state = fs::absolute(dir / "s.lda").lexically_normal().string();
  const std::vector<std::string> pipeline =
      words("filesrc location=" + csv +
            " ! markerparse ! seqbuffer mode=labels frames=8 ! ipca mode=train k=2 "
            "save-interval=1 model-location=" +
            model + " ! lda-synth learn-from=labels model-location=" + state + " ! fakesink");
  std::mt19937 rng(20261217);
  // Odd runs are killed 0-150 ms after the fork (while gst-launch starts, or in its first saves);
  // even runs once they saved a checkpoint, 0-30 ms later (inside one of the two saves of a
  // checkpoint or between them: a save is mostly fsync). Waiting for a save keeps the test
  // independent of the machine's load.
  std::uniform_int_distribution<int> early_us(0, 150000), late_us(0, 30000);
  constexpr int kKills = 50;
  std::uint64_t last = 0;
  int kills = 0, left_temporaries = 0, rewound = 0, before_any = 0, ended = 0;
  for (int run = 1; kills < kKills; ++run) {
    ASSERT_LE(run, 2 * kKills) << "most runs ended before their kill: the CSV is too short";
    const auto before = model_id(model);
    const pid_t pid = ::fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) exec_gst_launch(pipeline);
    const bool late = run % 2 == 0;
    if (late) {
      const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(20);
      while (model_id(model) == before && std::chrono::steady_clock::now() < until)
        std::this_thread::sleep_for(std::chrono::microseconds(500));
    }
    std::this_thread::sleep_for(std::chrono::microseconds(late ? late_us(rng) : early_us(rng)));
    ASSERT_EQ(::kill(pid, SIGKILL), 0);
    int status = 0;
    ASSERT_EQ(::waitpid(pid, &status, 0), pid);
    if (WIFSIGNALED(status)) {
      ++kills;
    } else {
      ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << "run " << run << ": " << status;
      ++ended;  // finished before its kill: checked all the same
    }
    if (temporaries(dir) > 0) ++left_temporaries;
    const std::string where = "after run " + std::to_string(run);
    const Loaded l = load_as_the_next_start(dir, check, state, where);
    if (HasFailure()) return;
    if (l.rewound) ++rewound;
    if (l.generation == 0) ++before_any;
    EXPECT_GE(l.generation, last) << where;
    last = l.generation;
  }
  // A run that is not killed: its saves remove what the killed ones left, and it ends with the pair
  // at one checkpoint (ipca took back an unfinished one at its start when there was one).
  const auto r = mimic_test::gst_launch(
      [&] {
        std::string p;
        for (const auto& w : pipeline) p += w + " ";
        return p;
      }(),
      60);
  EXPECT_EQ(r.status, 0) << r.output;
  EXPECT_EQ(temporaries(dir), 0u);
  const Loaded end = load_as_the_next_start(dir, check, state, "after the last run");
  EXPECT_FALSE(end.rewound);
  EXPECT_GT(end.generation, last);
  std::printf(
      "%d kills (%d more runs ended before theirs): %d left a temporary (removed by the next "
      "save), %d stopped between the two saves of a checkpoint (the next start took the model "
      "back), %d before any checkpoint\n",
      kills, ended, left_temporaries, rewound, before_any);
  fs::remove_all(dir);
}

// Issue 17: two processes writing the same model both exited 0, and one run's learning was lost
// (60 sequences in the model instead of 90). Now the second learning pipeline is refused at start,
// naming the file and the process that writes it, while the first learns on and saves everything.
// The first reads its markers from a FIFO that this test writes, so it is certainly still running
// (holding the model's writer lock) when the second starts.
TEST(CheckpointKill, ASecondPipelineLearningIntoTheSameModelIsRefused) {
  SKIP_UNDER_SANITIZER();
  mimic_test::init_gst();
  const fs::path dir = mimic_test::temp_dir("two-writers");
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string fifo = (dir / "in.fifo").string();
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0644), 0);
  const std::string csv = mimic_test::write_file((dir / "in.csv").string(), marker_csv(30));
  const std::string model = (dir / "m.mimic").string();
  const std::string learn =
      " ! markerparse ! seqbuffer mode=labels frames=8 ! ipca mode=train k=2 model-location=" +
      model + " ! fakesink";
  const pid_t first = ::fork();
  ASSERT_GE(first, 0);
  if (first == 0) exec_gst_launch(words("filesrc location=" + fifo + learn));
  // O_RDWR: opens at once (no reader needed yet); filesrc sees the end when this is closed.
  const int w = ::open(fifo.c_str(), O_RDWR);
  ASSERT_GE(w, 0);
  // The first holds the lock once its lock file names it.
  const std::string held = "pid " + std::to_string(first) + ",";
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  auto lock_text = [&] {
    std::ifstream in(mimic::WriterLock::lock_path(model));
    std::string s;
    std::getline(in, s);
    return s;
  };
  while (lock_text().rfind(held, 0) != 0 && std::chrono::steady_clock::now() < until)
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  ASSERT_EQ(lock_text().rfind(held, 0), 0u) << "the first pipeline never took the lock";

  const auto second = mimic_test::gst_launch("filesrc location=" + csv + learn, 30);
  EXPECT_NE(second.status, 0) << second.output;
  EXPECT_NE(second.status, 124) << "hung: " << second.output;
  EXPECT_NE(second.output.find("ERROR: from element /GstPipeline:pipeline0/GstIpca:ipca0"),
            std::string::npos)
      << second.output;
  EXPECT_NE(second.output.find(model + " is being written by another process (" + held),
            std::string::npos)
      << second.output;

  // The first one learns all it is given and ends well.
  const std::string text = marker_csv(30);
  ASSERT_EQ(::write(w, text.data(), text.size()), ssize_t(text.size()));
  ::close(w);
  int status = 0;
  ASSERT_EQ(::waitpid(first, &status, 0), first);
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << status;
  const auto m = mimic::IncrementalPca::load(model);
  EXPECT_EQ(m.updates(), 30u);
  fs::remove_all(dir);
}
