// `mimic markers check` and `mimic import msr-action3d`, run as a user would.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "base/atomic_file.hpp"
#include "base/read_file.hpp"
#include "core/layout_file.hpp"
#include "core/marker_csv.hpp"
#include "run_test_util.hpp"

namespace fs = std::filesystem;
using namespace mimic;

namespace {

using RunResult = mimic_run_test::Result;

fs::path temp_dir(const std::string& name) { return mimic_run_test::temp_dir("io-cli-" + name); }

// Runs the built mimic in `dir` (its working directory), stdout and stderr captured.
RunResult run(const std::vector<std::string>& args, const fs::path& dir) {
  return mimic_run_test::mimic(args, dir);
}

const std::string kGood =
    "# mimic markers v1\n# dims: 2\n# markers: a,b\n# bones: a-b\n# fps: 15\n"
    "time,label,a.x,a.y,a.conf,b.x,b.y,b.conf\n"
    "0,wave,1,2,1,3,4,0.5\n"
    "0.5,wave,1.5,-2.5,1,,,\n";

const std::string kDataDir = std::string(MIMIC_SHARED_DIR) + "/data/msr-action3d-2d";

}  // namespace

TEST(IoCli, HelpOnEverySubcommand) {
  fs::path d = temp_dir("help");
  for (std::vector<std::string> args : {std::vector<std::string>{"markers", "--help"},
                                        {"markers", "check", "--help"},
                                        {"import", "--help"},
                                        {"import", "msr-action3d", "--help"}}) {
    RunResult r = run(args, d);
    EXPECT_EQ(r.code, 0) << args[0] << " " << args[1];
    EXPECT_NE(r.out.find("Usage: mimic " + args[0]), std::string::npos) << r.out;
  }
  fs::remove_all(d);
}

TEST(IoCli, UsageErrorsExitTwo) {
  fs::path d = temp_dir("usage");
  RunResult r = run({"markers", "check"}, d);
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("FILE is required"), std::string::npos) << r.err;
  r = run({"import", "msr-action3d", "somewhere"}, d);
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("--output is required"), std::string::npos) << r.err;
  r = run({"markers", "check", "--nope", "x.csv"}, d);
  EXPECT_EQ(r.code, 2);
  fs::remove_all(d);
}

TEST(IoCli, MarkersCheckGoodAndBadFiles) {
  fs::path d = temp_dir("check");
  const std::string good = (d / "good.csv").string(), bad = (d / "bad.csv").string(),
                    json = (d / "report.json").string();
  write_file_atomically(good, kGood);
  write_file_atomically(bad, kGood + "1,wave,1,abc,1,3,4,1\n");

  RunResult r = run({"markers", "check", good}, d);
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.out, good +
                       ": valid, 2 markers (2D, 1 bone), 2 frames over 0.5 s at 15 fps, labels "
                       "wave x2, missing 1 of 4 markers (25%) in 1 frame\n1 file: 1 valid, 0 "
                       "invalid\n");
  EXPECT_EQ(r.err, "");

  r = run({"markers", "check", good, bad, "--json", json}, d);
  EXPECT_EQ(r.code, 1);
  EXPECT_EQ(r.err, bad + ":9:10: expected a number for 'a.y', found 'abc'\n");
  EXPECT_NE(r.out.find(bad + ": invalid\n"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("2 files: 1 valid, 1 invalid\n"), std::string::npos) << r.out;
  nlohmann::json j = nlohmann::json::parse(read_file(json, {"a JSON file", 1u << 26}));
  EXPECT_EQ(j["valid"], 1);
  EXPECT_EQ(j["invalid"], 1);
  EXPECT_EQ(j["files"][0]["frames"], 2);
  EXPECT_EQ(j["files"][0]["missing"], 1);
  EXPECT_EQ(j["files"][0]["labels"]["wave"], 2);
  EXPECT_EQ(j["files"][1]["valid"], false);
  EXPECT_EQ(j["files"][1]["line"], 9);
  EXPECT_EQ(j["files"][1]["column"], 10);

  r = run({"markers", "check", (d / "absent.csv").string()}, d);
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("absent.csv: cannot open"), std::string::npos) << r.err;
  fs::remove_all(d);
}

TEST(IoCli, ImportRefusesBadInputCleanly) {
  fs::path d = temp_dir("import-bad");
  fs::create_directories(d / "empty");
  RunResult r =
      run({"import", "msr-action3d", (d / "empty").string(), "-o", (d / "out").string()}, d);
  EXPECT_EQ(r.code, 1);
  EXPECT_EQ(r.err, "mimic: error: " + (d / "empty").string() +
                       ": no aAA_sSS_eEE_skeleton.txt file (is this the MSR Action3D folder?)\n");

  // One good sequence and one cut short: the good one is written, the bad one named, exit 1.
  fs::create_directories(d / "in");
  std::string frame;
  for (int j = 0; j < 20; ++j) frame += "  1.2000000e+002  8.0000000e+001  6.6900000e+002  1.0\r\n";
  write_file_atomically((d / "in" / "a01_s01_e01_skeleton.txt").string(), frame + frame);
  const std::string bad = (d / "in" / "a02_s01_e01_skeleton.txt").string();
  write_file_atomically(bad, frame + "  1.2000000e+002  8.0000000e+001\r\n");
  r = run({"import", "msr-action3d", (d / "in").string(), "-o", (d / "out").string()}, d);
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("mimic: error: " + bad +
                       ":21:33: expected 4 numbers 'u v d c', found 2; missing d (depth)\n"),
            std::string::npos)
      << r.err;
  EXPECT_NE(r.err.find("1 of 2 input files could not be read"), std::string::npos) << r.err;
  MarkerFile m = read_marker_file((d / "out" / "a01_s01_e01.csv").string());
  EXPECT_EQ(m.frames.size(), 2u);
  EXPECT_EQ(m.frames[0].label, "high_arm_wave");
  EXPECT_FALSE(fs::exists(d / "out" / "a02_s01_e01.csv"));
  // Its joints all at one point: no rest pose can be made, and the layout has none.
  EXPECT_NE(r.out.find("2D, no rest pose: no fully tracked standing frame)"), std::string::npos)
      << r.out;
  EXPECT_TRUE(
      read_layout_with_rest((d / "out" / "msr-action3d.layout.yaml").string()).rest.empty());
  fs::remove_all(d);
}

// The whole dataset (Li, Zhang & Liu, CVPR workshops 2010): counts from its README, and every
// output reads back.
TEST(IoCli, ImportWholeMsrAction3d) {
  if (!fs::exists(kDataDir + "/README.txt"))
    GTEST_SKIP() << "MSR Action3D 2D skeletons not found at " << kDataDir;
  fs::path d = temp_dir("import-msr");
  const fs::path out = d / "out";
  const std::string json = (d / "summary.json").string();
  RunResult r = run({"import", "msr-action3d", kDataDir, "-o", out.string(), "--json", json}, d);
  ASSERT_EQ(r.code, 0) << r.err;
  // Not a terminal: no bar; a slow import (a loaded machine) may print plain progress lines, and
  // nothing else may be on stderr.
  std::istringstream err_lines(r.err);
  for (std::string line; std::getline(err_lines, line);)
    EXPECT_EQ(line.rfind("mimic: importing: ", 0), 0u) << "not a progress line: " << line;
  EXPECT_EQ(r.err.find('\r'), std::string::npos) << "a terminal's bar on a pipe";
  EXPECT_NE(r.out.find("msr-action3d: 567 input files, 567 marker files written"),
            std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("  frames: 22797 "), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("8640 untracked (u = v = 0), 85 out of the frame"), std::string::npos);
  EXPECT_NE(r.out.find("all-zero sequences (written, every marker missing): a13_s09_e02\n"),
            std::string::npos)
      << r.out;
  nlohmann::json j = nlohmann::json::parse(read_file(json, {"a JSON file", 1u << 26}));
  EXPECT_EQ(j["input_files"], 567);
  EXPECT_EQ(j["frames"], 22797);
  EXPECT_EQ(j["missing"], 8725);
  EXPECT_EQ(j["all_zero"], nlohmann::json::array({"a13_s09_e02"}));
  ASSERT_EQ(j["sequences"].size(), 567u);

  // The layout carries the figure at rest (core/msr_action3d.hpp, RestPoseFinder: the sequences'
  // first fully tracked frames), so `markers suggest --layout` names by it; facing the camera, the
  // subject's left at larger x.
  const LayoutFile lf = read_layout_with_rest((out / "msr-action3d.layout.yaml").string());
  const Layout& layout = lf.layout;
  EXPECT_EQ(layout.size(), 20u);
  ASSERT_EQ(lf.rest.size(), 20u);
  EXPECT_GT(lf.rest[*layout.index_of("l_shoulder")][0], lf.rest[*layout.index_of("r_shoulder")][0]);
  EXPECT_LT(lf.rest[*layout.index_of("head")][1], lf.rest[*layout.index_of("l_knee")][1]);
  EXPECT_GE(j["rest_pose_sequences"].get<int>(), 500);
  EXPECT_NE(r.out.find("  layout: " + (out / "msr-action3d.layout.yaml").string() +
                       " (20 joints, 19 bones, 2D, rest pose from "),
            std::string::npos)
      << r.out;
  std::size_t files = 0, frames = 0, missing = 0;
  std::vector<std::string> csvs;
  for (const auto& e : fs::directory_iterator(out)) {
    if (e.path().extension() != ".csv") continue;
    csvs.push_back(e.path().string());
    MarkerFile m = read_marker_file(e.path().string());
    ++files;
    frames += m.frames.size();
    for (const Frame& f : m.frames) missing += f.missing();
    EXPECT_EQ(m.header.layout, layout) << e.path();
    const std::string stem = e.path().stem().string();
    EXPECT_EQ(m.header.get("sequence"), stem);
    EXPECT_EQ(m.header.get("glitch").has_value(), stem == "a13_s09_e02") << stem;
  }
  EXPECT_EQ(files, 567u);
  EXPECT_EQ(frames, 22797u);
  EXPECT_EQ(missing, 8725u);

  std::sort(csvs.begin(), csvs.end());
  std::vector<std::string> args{"markers", "check"};
  args.insert(args.end(), csvs.begin(), csvs.end());
  r = run(args, d);
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("567 files: 567 valid, 0 invalid\n"), std::string::npos);
  EXPECT_NE(r.out.find((out / "a13_s09_e02.csv").string() +
                       ": valid, 20 markers (2D, 19 bones), 38 frames over 2.467 s at 15 fps, "
                       "labels bend x38, missing 760 of 760 markers (100%) in 38 frames, glitch: "
                       "all-zero\n"),
            std::string::npos);
  fs::remove_all(d);
}
