// mimic run: to EOS (exit 0), runtime errors (exit 1, the element's message), Ctrl-C (EOS, clean
// exit; twice: abort, 130), restart policy, --dot, --json, paths relative to the file, progress
// on a terminal only.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <chrono>
#include <cstdint>
#include <cstring>
#include <nlohmann/json.hpp>
#include <thread>

#include "run_test_util.hpp"

namespace {

using namespace mimic_run_test;
using ::testing::HasSubstr;
using ::testing::Not;
using json = nlohmann::json;

class Run : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = temp_dir(::testing::UnitTest::GetInstance()->current_test_info()->name());
  }
  fs::path dir_;
};

TEST_F(Run, RunsToEndOfStream) {
  write(dir_ / "p.yaml", R"(name: two
params:
  frames: 25
pipeline:
  - element: videotestsrc
    properties: {num-buffers: "${frames}"}
  - caps: video/x-raw,width=64,height=48
  - element: tee
    name: t
  - element: queue
  - element: fakesink
    name: a
branches:
  - from: t
    chain: [ {element: queue}, {element: fakesink, name: b} ]
)");
  const Result r = mimic({"run", "p.yaml", "--set", "frames=12", "--json", "s.json"}, dir_);
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_THAT(r.err, HasSubstr("mimic: two: playing\n"));
  // The stream's time (12 frames at videotestsrc's 30 fps reach 0.4 s), then the wall time.
  EXPECT_THAT(r.err, HasSubstr("mimic: two: done: 12 frames, 0:00:00.400 of stream in "));
  EXPECT_THAT(r.err, Not(HasSubstr("\033[K")));  // no progress line when not on a terminal
  const json j = json::parse(slurp(dir_ / "s.json"));
  EXPECT_EQ(j["status"], "eos");
  EXPECT_EQ(j["exit_code"], 0);
  EXPECT_EQ(j["frames"], 12);
  EXPECT_EQ(j["sinks"]["a"], 12);
  EXPECT_EQ(j["sinks"]["b"], 12);
  EXPECT_EQ(j["messages"]["eos"], 1);
  EXPECT_EQ(j["restarts"], 0);
}

TEST_F(Run, ShippedExampleRuns) {
  const Result r = mimic({"run", std::string(MIMIC_SOURCE_DIR) + "/pipelines/examples/testsrc.yaml",
                          "--set", "frames=5", "--set", "out=rec/test.raw", "--json", "s.json"},
                         (fs::create_directories(dir_ / "rec"), dir_));
  EXPECT_EQ(r.code, 0) << r.err;
  // --set paths are relative to the current directory; 5 frames of I420 320x240.
  EXPECT_EQ(fs::file_size(dir_ / "rec/test.raw"), 5u * 320 * 240 * 3 / 2);
  EXPECT_EQ(json::parse(slurp(dir_ / "s.json"))["sinks"]["counter"], 5);
}

TEST_F(Run, PathsInTheFileAreRelativeToIt) {
  write(dir_ / "sub/p.yaml", R"(pipeline:
  - element: videotestsrc
    properties: {num-buffers: 2}
  - caps: video/x-raw,format=GRAY8,width=16,height=16
  - element: filesink
    properties: {location: frames.raw}
)");
  const Result r = mimic({"run", "sub/p.yaml"}, dir_);
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(fs::file_size(dir_ / "sub/frames.raw"), 2u * 16 * 16);
  EXPECT_FALSE(fs::exists(dir_ / "frames.raw"));
}

TEST_F(Run, LaunchDescription) {
  write(dir_ / "p.yaml", "params: {n: 7}\nlaunch: videotestsrc num-buffers=${n} ! fakesink\n");
  const Result r = mimic({"run", "p.yaml", "--json", "-"}, dir_);
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(json::parse(r.out)["frames"], 7);
}

TEST_F(Run, InvalidPipelineIsNotStarted) {
  write(dir_ / "p.yaml", "pipeline:\n  - element: videotestsrcc\n  - element: fakesink\n");
  const Result r = mimic({"run", "p.yaml"}, dir_);
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(r.err,
            "p.yaml:2:14: unknown element 'videotestsrcc' (did you mean 'videotestsrc'?)\n"
            "mimic: p.yaml: 1 problem, pipeline not valid\n");
}

TEST_F(Run, RuntimeErrorExitsOneWithTheElementsMessage) {
  write(dir_ / "p.yaml", R"(name: err
pipeline:
  - element: videotestsrc
    properties: {num-buffers: 100}
  - element: identity
    name: boom
    properties: {error-after: 5}
  - element: fakesink
)");
  const Result r = mimic({"run", "p.yaml", "--json", "s.json"}, dir_);
  EXPECT_EQ(r.code, 1);
  EXPECT_THAT(r.err, HasSubstr("mimic: error: boom (p.yaml:5:5): Failed after iterations as "
                               "requested.\n"));
  EXPECT_THAT(r.err, HasSubstr("mimic: err: failed: 4 frames"));
  const json j = json::parse(slurp(dir_ / "s.json"));
  EXPECT_EQ(j["status"], "error");
  EXPECT_EQ(j["errors"][0]["element"], "boom");
}

TEST_F(Run, MissingInputFile) {
  write(dir_ / "p.yaml", R"(pipeline:
  - element: filesrc
    properties: {location: nothing-here.raw}
  - element: fakesink
)");
  const Result r = mimic({"run", "p.yaml"}, dir_);
  EXPECT_EQ(r.code, 1);
  EXPECT_THAT(r.err, HasSubstr("mimic: error: filesrc0 (p.yaml:2:5): Resource not found.\n"
                               "  debug: No such file \"" +
                               (dir_ / "nothing-here.raw").string() + "\"\n"));
}

// Ctrl-C: end-of-stream goes through, so wavenc rewrites its header with the real sizes.
TEST_F(Run, SigintSendsEosAndFinishesCleanly) {
  write(dir_ / "p.yaml", R"(name: rec
pipeline:
  - element: audiotestsrc
    properties: {is-live: true, samplesperbuffer: 441}
  - element: wavenc
  - element: filesink
    properties: {location: rec.wav}
)");
  Child c({"run", "p.yaml"}, dir_);
  ASSERT_TRUE(c.wait_for_stderr("mimic: rec: playing\n"));
  c.signal(SIGINT);
  const Result r = c.wait();
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_THAT(r.err, HasSubstr("mimic: rec: interrupted: sending end-of-stream to finish cleanly "
                               "(Ctrl-C again to abort)\n"));
  EXPECT_THAT(r.err, HasSubstr("mimic: rec: done: "));
  const std::string wav = slurp(dir_ / "rec.wav");
  ASSERT_GT(wav.size(), 44u);
  std::uint32_t riff = 0;
  std::memcpy(&riff, wav.data() + 4, 4);
  EXPECT_EQ(wav.substr(0, 4), "RIFF");
  EXPECT_EQ(riff + 8u, wav.size());  // written at EOS only
}

TEST_F(Run, SecondSigintAborts) {
  // identity sleeps 5 s per buffer in the streaming thread, so EOS cannot get through quickly once
  // the first buffer is in it. "playing" can come before that buffer (a loaded machine: the EOS
  // then went straight through and the run ended cleanly, 0 frames), so the first Ctrl-C waits 1 s.
  write(dir_ / "p.yaml", R"(name: stuck
pipeline:
  - element: videotestsrc
    properties: {is-live: true}
  - element: identity
    properties: {sleep-time: 5000000}
  - element: fakesink
    properties: {async: false}
)");
  Child c({"run", "p.yaml"}, dir_);
  ASSERT_TRUE(c.wait_for_stderr("mimic: stuck: playing\n"));
  std::this_thread::sleep_for(std::chrono::seconds(1));
  c.signal(SIGINT);
  ASSERT_TRUE(c.wait_for_stderr("interrupted: sending end-of-stream"));
  c.signal(SIGINT);
  const Result r = c.wait();
  EXPECT_EQ(r.code, 130) << r.err;
  EXPECT_THAT(r.err, HasSubstr("mimic: stuck: interrupted again: aborting\n"));
}

TEST_F(Run, DotWritesGraphs) {
  write(dir_ / "p.yaml",
        "name: g\npipeline:\n  - element: videotestsrc\n    properties: "
        "{num-buffers: 3}\n  - element: fakesink\n");
  const Result r = mimic({"run", "p.yaml", "--dot", "dots"}, dir_);
  EXPECT_EQ(r.code, 0) << r.err;
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(dir_ / "dots")) names.push_back(e.path().filename());
  std::sort(names.begin(), names.end());
  EXPECT_THAT(
      names, ::testing::ElementsAre("00-g-null.dot", "01-g-null-ready.dot", "02-g-ready-paused.dot",
                                    "03-g-paused-playing.dot", "04-g-eos.dot"));
  const std::string dot = slurp(dir_ / "dots/03-g-paused-playing.dot");
  EXPECT_THAT(dot, HasSubstr("digraph"));
  EXPECT_THAT(dot, HasSubstr("videotestsrc0"));
  // validate --dot dumps the built graph too.
  EXPECT_EQ(mimic({"validate", "p.yaml", "--dot", "vdots"}, dir_).code, 0);
  EXPECT_TRUE(fs::exists(dir_ / "vdots/00-g-validate.dot"));
}

TEST_F(Run, RestartOnErrorWithBackoff) {
  write(dir_ / "p.yaml", R"(name: flaky
restart: {policy: on-error, max: 2, backoff: 20ms}
pipeline:
  - element: videotestsrc
  - element: identity
    properties: {error-after: 3}
  - element: fakesink
)");
  const Result r = mimic({"run", "p.yaml", "--json", "s.json"}, dir_);
  EXPECT_EQ(r.code, 1);
  EXPECT_THAT(r.err, HasSubstr("mimic: flaky: restarting in 0.02 s (restart 1 of 2)\n"));
  EXPECT_THAT(r.err, HasSubstr("mimic: flaky: restarting in 0.04 s (restart 2 of 2)\n"));
  EXPECT_THAT(r.err, HasSubstr("mimic: flaky: giving up after 2 restarts\n"));
  const json j = json::parse(slurp(dir_ / "s.json"));
  EXPECT_EQ(j["restarts"], 2);
  EXPECT_EQ(j["messages"]["error"], 3);
  EXPECT_EQ(j["frames"], 6);  // 2 frames reach the sink in each of the 3 runs
}

TEST_F(Run, ElementMessagesArePrinted) {
  write(dir_ / "p.yaml", R"(pipeline:
  - element: audiotestsrc
    properties: {num-buffers: 5, samplesperbuffer: 4410}
  - element: level
    properties: {interval: 100000000}
  - element: fakesink
)");
  const Result r = mimic({"run", "p.yaml", "--json", "s.json"}, dir_);
  EXPECT_EQ(r.code, 0) << r.err;
  // One line per message: [running time] element: structure fields (timestamps left out).
  EXPECT_THAT(r.out, HasSubstr("] level0: level rms="));
  EXPECT_THAT(r.out, Not(HasSubstr("running-time=")));
  EXPECT_GE(json::parse(slurp(dir_ / "s.json"))["messages"]["element"]["level"], 4);
  // --quiet leaves them out.
  const Result q = mimic({"run", "p.yaml", "-q"}, dir_);
  EXPECT_EQ(q.code, 0);
  EXPECT_EQ(q.out, "");
}

TEST_F(Run, ProgressLineOnTerminal) {
  write(dir_ / "p.yaml", R"(name: tty
pipeline:
  - element: videotestsrc
    properties: {num-buffers: 30}
  - element: fakesink
    properties: {sync: true}
)");
  Child c({"run", "p.yaml"}, dir_, /*tty_stderr=*/true);
  const Result r = c.wait();
  EXPECT_EQ(r.code, 0) << r.err;
  // The bar of pipelines/cli/progress.hpp: the stream's time of its length (videotestsrc knows
  // it from num-buffers), the wall time and the ETA, the frame count.
  EXPECT_THAT(r.err, HasSubstr("\r\033[Ktty  ["));
  EXPECT_THAT(r.err, HasSubstr(" of 0:01.0  "));
  EXPECT_THAT(r.err, HasSubstr(", ETA "));
  EXPECT_THAT(r.err, HasSubstr(" frames"));
}

}  // namespace

namespace {

using namespace mimic_run_test;
using ::testing::HasSubstr;
using json = nlohmann::json;

// decodebin's pads appear at run time: the link is made then, or a warning says why not.
TEST(RunDynamic, PadsLinkWhenTheyAppear) {
  const fs::path dir = temp_dir("dynamic");
  write(dir / "make.yaml",
        "launch: audiotestsrc num-buffers=8 samplesperbuffer=1000 ! wavenc ! filesink "
        "location=in.wav\n");
  ASSERT_EQ(mimic({"run", "make.yaml"}, dir).code, 0);
  write(dir / "p.yaml", R"(params: {sink: audioconvert}
pipeline:
  - element: filesrc
    properties: {location: in.wav}
  - element: decodebin
  - element: ${sink}
  - element: fakesink
)");
  const Result v = mimic({"validate", "p.yaml"}, dir);
  EXPECT_EQ(v.out, "p.yaml: valid: pipeline 'p', 4 elements, 2 links (+1 when pads appear)\n");
  const Result r = mimic({"run", "p.yaml", "--json", "-"}, dir);
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_GT(json::parse(r.out)["frames"].get<int>(), 0);  // wavparse chooses its buffer sizes
  const Result bad = mimic({"run", "p.yaml", "--set", "sink=videoconvert"}, dir);
  EXPECT_EQ(bad.code, 1);
  EXPECT_THAT(bad.err, HasSubstr("mimic: warning: decodebin0 (p.yaml:5:5): cannot link its new "
                                 "pad 'src_0' (audio/x-raw, format=(string)S16LE"));
}

}  // namespace

namespace {

using namespace mimic_run_test;
using json = nlohmann::json;

TEST(RunDynamic, LaunchWithDecodebin) {
  const fs::path dir = temp_dir("launch-dynamic");
  write(dir / "make.yaml",
        "launch: audiotestsrc num-buffers=4 ! wavenc ! filesink location=in.wav\n");
  ASSERT_EQ(mimic({"run", "make.yaml"}, dir).code, 0);
  write(dir / "p.yaml", "launch: filesrc location=in.wav ! decodebin ! audioconvert ! fakesink\n");
  const Result r = mimic({"run", "p.yaml", "--json", "-"}, dir);
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_GT(json::parse(r.out)["frames"].get<int>(), 0);
}

// A --set value that ends up in a path property is relative to the current directory, even when
// the parameter is not declared `path: true`; the default is relative to the file.
TEST(RunPaths, SetValuesAreRelativeToTheCurrentDirectory) {
  const fs::path dir = temp_dir("set-paths");
  write(dir / "conf/p.yaml", R"(params: {out: default.raw}
pipeline:
  - element: videotestsrc
    properties: {num-buffers: 1}
  - caps: video/x-raw,format=GRAY8,width=8,height=8
  - element: filesink
    properties: {location: "${out}"}
)");
  ASSERT_EQ(mimic({"run", "conf/p.yaml"}, dir).code, 0);
  EXPECT_EQ(fs::file_size(dir / "conf/default.raw"), 64u);
  ASSERT_EQ(mimic({"run", "conf/p.yaml", "--set", "out=given.raw"}, dir).code, 0);
  EXPECT_EQ(fs::file_size(dir / "given.raw"), 64u);
  EXPECT_FALSE(fs::exists(dir / "conf/given.raw"));
}

}  // namespace
