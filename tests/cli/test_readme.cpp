// README.md's quick tour runs as written (issue #14): every command of its code blocks is read
// from the README itself — so the test and the README cannot drift apart — and run in order with
// bash, headless as the README says (autovideosink replaced with fakesink), in a folder laid out
// like the repository after a build (build/, pipelines/, out/). The last line, the demo itself,
// is what `make demo` runs (tests/demo.sh, run by CI); here it is only checked to be that.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cstdlib>
#include <regex>
#include <string>
#include <vector>

#include "run_test_util.hpp"

namespace {

using namespace mimic_run_test;
using ::testing::HasSubstr;

// The indented code lines of the README's section `heading` up to the next "## " heading, with
// backslash continuations joined and comments (whole lines and trailing "  # ...") dropped.
std::vector<std::string> commands(const std::string& readme, const std::string& heading) {
  std::vector<std::string> out;
  const std::size_t at = readme.find("\n" + heading + "\n");
  if (at == std::string::npos) return out;
  std::size_t end = readme.find("\n## ", at + 1);
  const std::string section = readme.substr(at, end == std::string::npos ? end : end - at);
  std::string pending;
  for (const std::string& raw : lines(section)) {
    if (raw.rfind("    ", 0) != 0) continue;
    std::string l = raw.substr(4);
    const std::size_t first = l.find_first_not_of(' ');
    if (first == std::string::npos || l[first] == '#') continue;
    const std::size_t hash = l.find("  #");
    if (hash != std::string::npos) l = l.substr(0, hash);
    while (!l.empty() && l.back() == ' ') l.pop_back();
    const bool more = !l.empty() && l.back() == '\\';
    if (more) l.pop_back();
    pending += (pending.empty() ? "" : " ") + l.substr(l.find_first_not_of(' '));
    if (!more) {
      out.push_back(pending);
      pending.clear();
    }
  }
  return out;
}

// Runs `script` with bash in `dir` (killed after `seconds`), the build's mimic on PATH only
// through the script's own `export PATH=...` line.
Result bash(const std::string& script, const fs::path& dir, int seconds) {
  write(dir / "tour.sh", script);
  const std::string cmd = "cd '" + dir.string() + "' && timeout " + std::to_string(seconds) +
                          " bash tour.sh >tour.out 2>tour.err";
  Result r;
  const int status = std::system(cmd.c_str());
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : 128;
  r.out = slurp(dir / "tour.out");
  r.err = slurp(dir / "tour.err");
  return r;
}

TEST(Readme, QuickTourRunsAsWrittenHeadless) {
  const std::string readme = slurp(fs::path(MIMIC_SOURCE_DIR) / "README.md");
  const std::vector<std::string> cmds =
      commands(readme, "## A quick tour: gst-launch-1.0 and YAML pipelines");
  ASSERT_GE(cmds.size(), 10u) << "the quick tour lost its commands?";
  // The folder a user has after `make demo`: the build, the pipelines, out/.
  const fs::path dir = temp_dir("readme-tour");
  fs::create_directory_symlink(fs::path(MIMIC_BINARY_DIR), dir / "build");
  fs::create_directory_symlink(fs::path(MIMIC_SOURCE_DIR) / "pipelines", dir / "pipelines");
  fs::create_directories(dir / "out");
  std::string script = "set -euo pipefail\n";
  std::size_t run = 0;
  for (std::string c : cmds) {
    if (c.find("demo-train.yaml") != std::string::npos) {
      // make demo's own pipelines: tests/demo.sh runs exactly these two.
      EXPECT_EQ(c, "mimic run pipelines/demo-train.yaml && mimic run pipelines/demo.yaml");
      const std::string demo = slurp(fs::path(MIMIC_SOURCE_DIR) / "tests/demo.sh");
      EXPECT_THAT(demo, HasSubstr("run pipelines/demo-train.yaml"));
      EXPECT_THAT(demo, HasSubstr("run pipelines/demo.yaml"));
      continue;
    }
    c = std::regex_replace(c, std::regex("\\bautovideosink\\b"), "fakesink");
    script += "echo '+ " + std::regex_replace(c, std::regex("'"), "'\\''") + "' >&2\n" + c + "\n";
    ++run;
  }
  EXPECT_GE(run, 10u);
  const Result r = bash(script, dir, 120);
  EXPECT_EQ(r.code, 0) << r.err.substr(r.err.size() > 4000 ? r.err.size() - 4000 : 0);
  // What the commands were meant to leave behind.
  for (const char* f : {"out/tour.csv", "out/tour.mimic", "out/tour-servo.csv",
                        "out/synthesise.mp4", "out/synthesise.csv"})
    EXPECT_TRUE(fs::exists(dir / f)) << f;
  EXPECT_THAT(r.out, HasSubstr("valid: pipeline 'synthesise'"));
  fs::remove_all(dir);
}

}  // namespace
