// `mimic eval classify` and `mimic eval msr-action3d`, run as a user would.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <random>

#include "base/atomic_file.hpp"
#include "base/read_file.hpp"
#include "core/marker_csv.hpp"
#include "run_test_util.hpp"

namespace fs = std::filesystem;

namespace {

using CliRun = mimic_run_test::Result;

fs::path temp_dir(const std::string& name) { return mimic_run_test::temp_dir("eval-cli-" + name); }

// Runs the built mimic in `dir` (its working directory), stdout and stderr captured.
CliRun run(const std::vector<std::string>& args, const fs::path& dir) {
  return mimic_run_test::mimic(args, dir);
}

// A labelled recording: a hand on a class-specific path around a body at a random place and size.
void write_recording(const fs::path& path, int cls, std::mt19937& rng) {
  const mimic::Layout layout({"hip_c", "neck", "hand"}, 2);
  std::uniform_real_distribution<double> shift(0, 200), scale(20, 60);
  std::normal_distribution<double> noise(0, 0.02);
  const double dx = shift(rng), dy = shift(rng), s = scale(rng);
  const char* names[] = {"wave", "punch", "idle"};
  mimic::MarkerFile f;
  f.header.layout = layout;
  f.header.fps = 15;
  for (int i = 0; i < 25; ++i) {
    const double t = i / 24.0;
    mimic::Frame fr(3);
    fr.time = i / 15.0;
    fr.label = names[cls];
    fr.markers[0] = mimic::Marker::at(dx, dy);
    fr.markers[1] = mimic::Marker::at(dx, dy - s);
    double x = 0, y = 0;
    if (cls == 0) x = std::sin(12.0 * t), y = -1.2;
    if (cls == 1) x = 1.5 * t, y = -0.8;
    if (cls == 2) x = 0.2, y = 0.1;
    fr.markers[2] = mimic::Marker::at(dx + s * (x + noise(rng)), dy + s * (y + noise(rng)));
    f.frames.push_back(fr);
  }
  fs::create_directories(path.parent_path());
  mimic::write_marker_file(path.string(), f);
}

// `rounds` rounds of one recording per class: the first 3 rounds in dir/train, the rest in
// dir/test, named r<round>_<class>.csv.
void write_rounds(const fs::path& dir, int rounds, std::mt19937& rng) {
  for (int rep = 0; rep < rounds; ++rep)
    for (int c = 0; c < 3; ++c)
      write_recording(dir / (rep < 3 ? "train" : "test") /
                          ("r" + std::to_string(rep) + "_" + std::to_string(c) + ".csv"),
                      c, rng);
}

const std::string kDataDir = std::string(MIMIC_SHARED_DIR) + "/data/msr-action3d-2d";

}  // namespace

TEST(EvalCli, Help) {
  fs::path d = temp_dir("help");
  for (auto args : std::vector<std::vector<std::string>>{{"eval", "--help"},
                                                         {"eval", "classify", "--help"},
                                                         {"eval", "msr-action3d", "--help"}}) {
    CliRun r = run(args, d);
    EXPECT_EQ(r.code, 0) << args.back();
    EXPECT_NE(r.out.find("Usage"), std::string::npos);
  }
  CliRun r = run({"eval", "classify", "--train", d.string()}, d);
  EXPECT_EQ(r.code, 2);  // --test missing
}

TEST(EvalCli, TheCommandStartsWithoutOpenCvsImageCodecs) {
  // Linked into mimic, libopencv_imgcodecs made every start load about 140 more shared libraries
  // (0.1 s of CPU, 0.2-0.5 s wall: half of a whole `mimic eval msr-action3d` run). They are
  // loaded only by the commands that read or write images (pipelines/cli/image_codec.hpp). The
  // dynamic loader lists what the command loads at start when LD_TRACE_LOADED_OBJECTS is set.
  fs::path d = temp_dir("start");
  ASSERT_EQ(setenv("LD_TRACE_LOADED_OBJECTS", "1", 1), 0);
  CliRun r = run({"--help"}, d);
  unsetenv("LD_TRACE_LOADED_OBJECTS");
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("libopencv_core"), std::string::npos) << r.out;  // the list is there
  EXPECT_EQ(r.out.find("libopencv_imgcodecs"), std::string::npos) << r.out;
  EXPECT_EQ(r.out.find("libgdal"), std::string::npos) << r.out;
}

TEST(EvalCli, ClassifyGeneratedRecordings) {
  fs::path d = temp_dir("classify");
  std::mt19937 rng(3);
  write_rounds(d, 5, rng);
  const std::string json = (d / "out.json").string();
  CliRun r = run({"eval", "classify", "--train", (d / "train").string(), "--test",
                  (d / "test").string(), "--space", "both", "--k", "4", "--json", json},
                 d);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("spatial: accuracy 100.0%"), std::string::npos) << r.out;
  const auto j = nlohmann::json::parse(mimic::read_file(json, {"a JSON file", 1u << 26}));
  EXPECT_EQ(j["train_files"], 9);
  EXPECT_EQ(j["test_files"], 6);
  for (const char* space : {"spatial", "spatiotemporal"}) {
    const auto& s = j["spaces"][space];
    EXPECT_EQ(s["train"], 9);
    EXPECT_EQ(s["test"], 6);
    EXPECT_DOUBLE_EQ(s["accuracy"].get<double>(), 1.0);
    EXPECT_EQ(s["labels"].size(), 3u);
    EXPECT_EQ(s["confusion"][0][0], 2);
    EXPECT_DOUBLE_EQ(s["per_class"]["wave"].get<double>(), 1.0);
  }
  // A missing file is one clear error.
  r = run({"eval", "classify", "--train", (d / "nope").string(), "--test", (d / "test").string()},
          d);
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("nope: no such file or folder"), std::string::npos) << r.err;
}

TEST(EvalCli, AnExplicitKAboveTheFrameDimensionIsRefused) {
  // Three 2D markers: frames of d = 6 values. Without --k the default k (16) becomes min(16, d)
  // and the run succeeds; --k 6 is accepted; --k 7 is the user's k above d: refused, naming k and
  // d, with a non-zero exit (and no JSON written).
  fs::path d = temp_dir("k-above-d");
  std::mt19937 rng(5);
  write_rounds(d, 4, rng);
  const std::vector<std::string> base = {
      "eval", "classify", "--train", (d / "train").string(), "--test", (d / "test").string()};
  auto with = [&](std::vector<std::string> extra) {
    std::vector<std::string> a = base;
    a.insert(a.end(), extra.begin(), extra.end());
    return a;
  };
  const std::string json = (d / "out.json").string();
  CliRun r = run(with({"--json", json}), d);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(nlohmann::json::parse(
                mimic::read_file(json, {"a JSON file", 1u << 26}))["spaces"]["spatial"]["k"],
            6);
  r = run(with({"--k", "6"}), d);
  EXPECT_EQ(r.code, 0) << r.err;
  fs::remove(json);
  r = run(with({"--k", "7", "--json", json}), d);
  EXPECT_NE(r.code, 0);
  EXPECT_NE(r.err.find("k = 7 exceeds the dimension d = 6"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(json));
  // The same in the MSR Action3D command (20 joints in 2D: d = 40).
  if (fs::exists(kDataDir + "/a01_s01_e01_skeleton.txt")) {
    r = run({"eval", "msr-action3d", kDataDir, "--loso", "--k", "41", "-q"}, d);
    EXPECT_NE(r.code, 0);
    EXPECT_NE(r.err.find("k = 41 exceeds the dimension d = 40"), std::string::npos) << r.err;
  }
}

TEST(EvalCli, MsrAction3dLeaveOneSubjectOut) {
  if (!fs::exists(kDataDir + "/a01_s01_e01_skeleton.txt"))
    GTEST_SKIP() << "MSR Action3D 2D skeletons not found in " << kDataDir;
  fs::path d = temp_dir("msr-loso");
  const std::string json = (d / "loso.json").string();
  CliRun r = run({"eval", "msr-action3d", kDataDir, "--loso", "--json", json}, d);
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(mimic::read_file(json, {"a JSON file", 1u << 26}));
  EXPECT_EQ(j["protocol"], "leave-one-subject-out among the training subjects 1,3,5,7,9");
  const auto& s = j["spaces"]["spatial"];
  // Only the training subjects are read: each subset's five folds test every one of them once.
  const std::size_t subset_train[] = {119 + 1, 118, 114};  // a13_s09_e02 (all zero) included
  for (int i = 0; i < 3; ++i) {
    const auto& as = s["AS" + std::to_string(i + 1)];
    EXPECT_EQ(as["subset_test"], subset_train[i]);
    EXPECT_EQ(as["subset_train"], 4 * subset_train[i]);
  }
  for (const auto& dcs : s["decisions"]) {
    const int subject = std::stoi(dcs["sequence"].get<std::string>().substr(5, 2));
    EXPECT_EQ(subject % 2, 1) << dcs["sequence"];
  }
  // The defaults were chosen on this (docs/evaluation.md: 89.5%); a regression guard with a few
  // sequences of slack.
  EXPECT_GE(s["mean_dropped_as_errors"].get<double>(), 0.88);
  // Session 11's defaults (docs/evaluation.md): k 16, the displacement, its shortlist.
  EXPECT_EQ(s["k"], 16);
  EXPECT_EQ(s["warp"]["displacement"], 1.0);
  EXPECT_EQ(s["warp"]["shortlist_rows"], 8);
  EXPECT_EQ(s["warp"]["shortlist_classes"], 2);
}

TEST(EvalCli, MsrAction3dWarpDisplacementIsAnOption) {
  // Session 8's candidate that passed the LOSO rule but not the time target (docs/evaluation.md):
  // the option reaches the classifier and is reported; on the training subjects it gives the
  // documented 92.4% (to within one point).
  if (!fs::exists(kDataDir + "/a01_s01_e01_skeleton.txt"))
    GTEST_SKIP() << "MSR Action3D 2D skeletons not found in " << kDataDir;
  fs::path d = temp_dir("msr-displacement");
  const std::string json = (d / "loso.json").string();
  CliRun r = run({"eval", "msr-action3d", kDataDir, "--loso", "--k", "16", "--warp-displacement",
                  "1", "--json", json, "-q"},
                 d);
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(mimic::read_file(json, {"a JSON file", 1u << 26}));
  const auto& s = j["spaces"]["spatial"];
  EXPECT_EQ(s["warp"]["displacement"], 1.0);
  EXPECT_NEAR(s["mean_dropped_as_errors"].get<double>(), 0.924, 0.01);
  CliRun bad = run({"eval", "msr-action3d", kDataDir, "--warp-displacement", "-1"}, d);
  EXPECT_NE(bad.code, 0);
}

TEST(EvalCli, MsrAction3dWarpShortlistIsAnOption) {
  // The shortlist (docs/evaluation.md, "Session 11") reaches the classifier and is reported;
  // out-of-range values are refused.
  if (!fs::exists(kDataDir + "/a01_s01_e01_skeleton.txt"))
    GTEST_SKIP() << "MSR Action3D 2D skeletons not found in " << kDataDir;
  fs::path d = temp_dir("msr-shortlist");
  const std::string on = (d / "on.json").string(), off = (d / "off.json").string();
  CliRun r =
      run({"eval", "msr-action3d", kDataDir, "--loso", "--k", "16", "--warp-displacement", "1",
           "--warp-shortlist-rows", "8", "--warp-shortlist-classes", "3", "--json", on, "-q"},
          d);
  ASSERT_EQ(r.code, 0) << r.err;
  CliRun x = run({"eval", "msr-action3d", kDataDir, "--loso", "--k", "16", "--warp-displacement",
                  "1", "--warp-shortlist-rows", "0", "--json", off, "-q"},
                 d);
  ASSERT_EQ(x.code, 0) << x.err;
  const auto j = nlohmann::json::parse(mimic::read_file(on, {"a JSON file", 1u << 26}));
  const auto k = nlohmann::json::parse(mimic::read_file(off, {"a JSON file", 1u << 26}));
  EXPECT_EQ(j["spaces"]["spatial"]["warp"]["shortlist_rows"], 8);
  EXPECT_EQ(j["spaces"]["spatial"]["warp"]["shortlist_classes"], 3);
  EXPECT_EQ(k["spaces"]["spatial"]["warp"]["shortlist_rows"], 0);
  // It changes what is compared: the margins (runner-up within the shortlist) are not all the
  // exact search's.
  EXPECT_NE(j["spaces"]["spatial"]["decisions"], k["spaces"]["spatial"]["decisions"]);
  for (const char* bad : {"-1", "x"}) {
    CliRun b = run({"eval", "msr-action3d", kDataDir, "--warp-shortlist-rows", bad}, d);
    EXPECT_NE(b.code, 0) << bad;
  }
  CliRun b = run({"eval", "msr-action3d", kDataDir, "--warp-shortlist-classes", "1"}, d);
  EXPECT_NE(b.code, 0);
}

TEST(EvalCli, MsrAction3dCrossSubjectScoresEveryTestSequence) {
  if (!fs::exists(kDataDir + "/a01_s01_e01_skeleton.txt"))
    GTEST_SKIP() << "MSR Action3D 2D skeletons not found in " << kDataDir;
  fs::path d = temp_dir("msr");
  const std::string json = (d / "msr.json").string();
  CliRun r = run({"eval", "msr-action3d", kDataDir, "--json", json}, d);
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(mimic::read_file(json, {"a JSON file", 1u << 26}));
  ASSERT_TRUE(j["spaces"].contains("spatial"));
  EXPECT_FALSE(j["spaces"].contains("spatiotemporal"));  // the default configuration only
  const auto& s = j["spaces"]["spatial"];
  // Every gap is filled; only recordings with more than half of their joint samples missing are
  // refused (no decision: counted as errors), and the all-zero file a13_s09_e02 (a training file).
  std::size_t refused_test = 0;
  bool all_zero = false;
  for (const auto& dr : s["dropped"]) {
    if (dr["sequence"] == "a13_s09_e02") {
      all_zero = true;
      continue;
    }
    EXPECT_EQ(dr["reason"], "too much missing") << dr.dump();
    const int subject = std::stoi(dr["sequence"].get<std::string>().substr(5, 2));
    refused_test += subject % 2 == 0;
  }
  EXPECT_TRUE(all_zero);
  double sum = 0, sum_all = 0;
  std::size_t decisions = 0, tested = 0, in_subsets = 0;
  for (const char* as : {"AS1", "AS2", "AS3"}) {
    const double a = s[as]["accuracy"].get<double>();
    const double all = s[as]["accuracy_dropped_as_errors"].get<double>();
    EXPECT_LE(all, a) << as;
    EXPECT_NEAR(all * s[as]["subset_test"].get<double>(), a * s[as]["test"].get<double>(), 1e-9);
    sum += a;
    sum_all += all;
    decisions += s[as]["test"].get<std::size_t>();
    tested += s[as]["test"].get<std::size_t>();
    in_subsets += s[as]["subset_test"].get<std::size_t>();
  }
  EXPECT_GE(in_subsets - tested, refused_test > 0 ? 1u : 0u);
  EXPECT_NEAR(s["mean"].get<double>(), sum / 3, 1e-12);
  EXPECT_NEAR(s["mean_dropped_as_errors"].get<double>(), sum_all / 3, 1e-12);
  EXPECT_EQ(s["decisions"].size(), decisions);
  EXPECT_EQ(s["max_gap"], "inf");
  EXPECT_EQ(s["classify_by"], "warped-neighbour");
  EXPECT_NE(r.err.find("a13_s09_e02 dropped"), std::string::npos);
}
