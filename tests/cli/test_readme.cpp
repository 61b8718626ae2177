// README.md's quick tour runs as written (issue #14): every command of its code blocks is read
// from the README itself — so the test and the README cannot drift apart — and run with bash,
// headless as the README says (autovideosink replaced with fakesink), in a folder laid out like
// the repository after `make demo` (build/, pipelines/, out/). The user's own files the tour
// names (my-video.mp4, take1.mp4, ...) are made here first: humanoidsrc videos with their ranges
// from `mimic ranges from-markers`. One test per code block. The demo line itself is what
// `make demo` runs (tests/demo.sh, run by CI); here it is only checked to be that.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>
#include <regex>
#include <string>
#include <vector>

#include "core/marker_profile.hpp"
#include "run_test_util.hpp"

namespace {

using namespace mimic_run_test;
using ::testing::HasSubstr;

using Block = std::vector<std::string>;

// The code blocks (lines indented by 4 spaces) of the README's section `heading` up to the next
// "## " heading; in each, backslash continuations joined and comments (whole lines and trailing
// "  # ...") dropped.
std::vector<Block> blocks(const std::string& readme, const std::string& heading) {
  std::vector<Block> out;
  const std::size_t at = readme.find("\n" + heading + "\n");
  if (at == std::string::npos) return out;
  const std::size_t end = readme.find("\n## ", at + 1);
  const std::string section = readme.substr(at, end == std::string::npos ? end : end - at);
  std::string pending;
  bool in_block = false;
  for (const std::string& raw : lines(section)) {
    const bool code = raw.rfind("    ", 0) == 0;
    if (!code) {
      if (!raw.empty()) in_block = false;  // a blank line does not end a block
      continue;
    }
    if (!in_block) out.emplace_back();
    in_block = true;
    std::string l = raw.substr(4);
    const std::size_t first = l.find_first_not_of(' ');
    if (first == std::string::npos || l[first] == '#') continue;
    const std::size_t hash = l.find("  #");
    if (hash != std::string::npos) l = l.substr(0, hash);
    while (!l.empty() && l.back() == ' ') l.pop_back();
    const bool more = !l.empty() && l.back() == '\\';
    if (more) l.pop_back();
    while (!l.empty() && l.back() == ' ') l.pop_back();
    pending += (pending.empty() ? "" : " ") + l.substr(l.find_first_not_of(' '));
    if (!more) {
      out.back().push_back(pending);
      pending.clear();
    }
  }
  std::erase_if(out, [](const Block& b) { return b.empty(); });
  return out;
}

class Readme : public ::testing::Test {
 protected:
  void SetUp() override {
    const std::string readme = slurp(fs::path(MIMIC_SOURCE_DIR) / "README.md");
    blocks_ = blocks(readme, "## A quick tour");
    // The folder a user has after `make demo`: the build, the pipelines, out/.
    dir_ = temp_dir(::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::create_directory_symlink(fs::path(MIMIC_BINARY_DIR), dir_ / "build");
    fs::create_directory_symlink(fs::path(MIMIC_SOURCE_DIR) / "pipelines", dir_ / "pipelines");
    fs::create_directories(dir_ / "out");
  }
  void TearDown() override {
    if (!HasFailure()) fs::remove_all(dir_);
  }

  // The block whose commands include `needle`.
  Block block_with(const std::string& needle) {
    for (const Block& b : blocks_)
      for (const std::string& c : b)
        if (c.find(needle) != std::string::npos) return b;
    ADD_FAILURE() << "no quick-tour block runs '" << needle << "'";
    return {};
  }

  // Runs commands with bash in the folder (killed after `seconds`). The build's mimic and plugin
  // come from the environment a user sets with the tour's first lines (included by `prelude`).
  Result bash(const Block& commands, int seconds, bool prelude = true) {
    std::string script = "set -euo pipefail\n";
    if (prelude) {
      const Block first = block_with("export GST_PLUGIN_PATH=");
      for (const std::string& c : first)
        if (c.rfind("export ", 0) == 0) script += c + "\n";
    }
    for (std::string c : commands) {
      c = std::regex_replace(c, std::regex("\\bautovideosink\\b"), "fakesink");
      if (c.rfind("mimic studio", 0) == 0) {
        // A server: it must come up and say where; then it is stopped as a user would (Ctrl-C).
        script += c +
                  " >studio.out 2>&1 &\npid=$!\nfor i in $(seq 100); do grep -q 'open http' "
                  "studio.out && break; sleep 0.1; done\nkill -INT $pid; wait $pid || true\n"
                  "grep 'open http' studio.out >&2\n";
        continue;
      }
      script += "echo '+ " + std::regex_replace(c, std::regex("'"), "'\\''") + "' >&2\n" + c + "\n";
    }
    write(dir_ / "tour.sh", script);
    const std::string cmd = "cd '" + dir_.string() + "' && timeout " + std::to_string(seconds) +
                            " bash tour.sh >tour.out 2>tour.err";
    Result r;
    const int status = std::system(cmd.c_str());
    r.code = WIFEXITED(status) ? WEXITSTATUS(status) : 128;
    r.out = slurp(dir_ / "tour.out");
    r.err = slurp(dir_ / "tour.err");
    return r;
  }

  // A humanoidsrc video standing in for a user's (320x240, MP4) with its ranges file.
  void video(const std::string& name, const std::string& humanoid, const std::string& ranges) {
    const Result r =
        bash({"gst-launch-1.0 -q humanoidsrc " + humanoid +
                  " ! video/x-raw,format=BGR,width=320,height=240,framerate=30/1 ! tee name=t "
                  "t. ! queue ! videoconvert ! x264enc speed-preset=ultrafast tune=zerolatency ! "
                  "mp4mux ! filesink location=" +
                  name + ".mp4 t. ! queue ! markerenc meta=truth ! filesink location=" + name +
                  "-truth.csv",
              "mimic ranges from-markers " + name + "-truth.csv -o " + ranges},
             120);
    ASSERT_EQ(r.code, 0) << r.err;
  }

  std::string tail(const std::string& s) const {
    return s.substr(s.size() > 4000 ? s.size() - 4000 : 0);
  }

  std::vector<Block> blocks_;
  fs::path dir_;
};

TEST_F(Readme, TheTourHasItsBlocks) {
  ASSERT_GE(blocks_.size(), 4u);
  std::size_t commands = 0;
  for (const Block& b : blocks_) commands += b.size();
  EXPECT_GE(commands, 15u) << "the quick tour lost its commands?";
  // The demo line is make demo's own two pipelines: tests/demo.sh runs exactly these.
  const Block b = block_with("demo-train.yaml");
  EXPECT_THAT(b, ::testing::Contains(
                     "mimic run pipelines/demo-train.yaml && mimic run pipelines/demo.yaml"));
  const std::string demo = slurp(fs::path(MIMIC_SOURCE_DIR) / "tests/demo.sh");
  EXPECT_THAT(demo, HasSubstr("run pipelines/demo-train.yaml"));
  EXPECT_THAT(demo, HasSubstr("run pipelines/demo.yaml"));
}

// `mimic studio my-video.mp4` (it comes up; stopped with Ctrl-C), then the training from the files
// the page saves.
TEST_F(Readme, StudioBlock) {
  video("my-video", "repetitions=1 duration=2.0 rest-frames=10", "my-video.ranges.csv");
  fs::copy_file(fs::path(MIMIC_SOURCE_DIR) / "pipelines/profiles/humanoid-markers.yaml",
                dir_ / "my-video.profile.yaml");  // what the page saves for the built-in figure
  const Result r = bash(block_with("mimic studio"), 60);
  EXPECT_EQ(r.code, 0) << tail(r.err);
  EXPECT_THAT(r.err, HasSubstr("open http"));
  const Result t = bash(block_with("model=my-video.mimic"), 120);
  EXPECT_EQ(t.code, 0) << tail(t.err);
  EXPECT_TRUE(fs::exists(dir_ / "my-video.mimic"));
}

// `mimic markers suggest my-video.mp4 --layout humanoid`: the profile names the built-in figure's
// 11 markers where humanoidsrc draws them standing (pipelines/profiles/humanoid-markers.yaml, the
// figure's own positions, as fractions of the frame); it loads as markertrack loads a profile.
TEST_F(Readme, RegisterBlock) {
  video("my-video", "repetitions=1 duration=2.0 rest-frames=10", "my-video.ranges.csv");
  const Result r = bash(block_with("mimic markers suggest"), 60);
  ASSERT_EQ(r.code, 0) << tail(r.err);
  const mimic::MarkerProfile p =
      mimic::MarkerProfile::load((dir_ / "my-video.profile.yaml").string());
  const mimic::MarkerProfile figure = mimic::MarkerProfile::load(
      std::string(MIMIC_SOURCE_DIR) + "/pipelines/profiles/humanoid-markers.yaml");
  ASSERT_EQ(p.markers.size(), figure.markers.size());
  for (const auto& want : figure.markers) {
    const auto it = std::find_if(p.markers.begin(), p.markers.end(),
                                 [&](const auto& m) { return m.name == want.name; });
    ASSERT_NE(it, p.markers.end()) << want.name;
    ASSERT_TRUE(it->position && want.position) << want.name;
    EXPECT_NEAR((*it->position)[0], (*want.position)[0], 0.02) << want.name;
    EXPECT_NEAR((*it->position)[1], (*want.position)[1], 0.02) << want.name;
  }
  EXPECT_EQ(p.bones, figure.bones);
}

TEST_F(Readme, GstLaunchBlock) {
  const Result r = bash(block_with("gst-inspect-1.0 mimic"), 150, /*prelude=*/false);
  EXPECT_EQ(r.code, 0) << tail(r.err);
  for (const char* f : {"out/tour.csv", "out/tour.mimic", "out/tour-servo.csv"})
    EXPECT_TRUE(fs::exists(dir_ / f)) << f;
}

TEST_F(Readme, YamlBlock) {
  // out/tour.csv as the tour's gst-launch block records it.
  Block record;
  for (const std::string& c : block_with("gst-inspect-1.0 mimic"))
    if (c.find("location=out/tour.csv") != std::string::npos &&
        c.find("markerenc") != std::string::npos)
      record.push_back(c);
  ASSERT_EQ(record.size(), 1u);
  ASSERT_EQ(bash(record, 60).code, 0);
  Block yaml;
  for (const std::string& c : block_with("mimic validate pipelines/synthesise.yaml"))
    if (c.find("demo-train.yaml") == std::string::npos) yaml.push_back(c);
  const Result r = bash(yaml, 120);
  EXPECT_EQ(r.code, 0) << tail(r.err);
  EXPECT_THAT(r.out, HasSubstr("valid: pipeline 'synthesise'"));
  for (const char* f : {"out/synthesise.mp4", "out/synthesise.csv", "out/tour-servo.csv"})
    EXPECT_TRUE(fs::exists(dir_ / f)) << f;
}

TEST_F(Readme, YourOwnVideoBlock) {
  video("take1", "repetitions=2 seed=3 duration=2.0 rest-frames=15", "take1.ranges");
  video("take2", "behaviours=random repetitions=1 seed=11 duration=2.0 rest-frames=15",
        "take2.ranges");
  const Result r = bash(block_with("classify-video.yaml"), 150);
  EXPECT_EQ(r.code, 0) << tail(r.err);
  EXPECT_TRUE(fs::exists(dir_ / "out/mine.mimic"));
  EXPECT_TRUE(fs::exists(dir_ / "out/classify-video.csv"));
  EXPECT_TRUE(fs::exists(dir_ / "out/classify-video.mp4"));
  EXPECT_THAT(r.out, HasSubstr("decisions: "));
}

}  // namespace
