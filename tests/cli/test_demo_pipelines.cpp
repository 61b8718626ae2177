// The shipped pipelines (pipelines/*.yaml): every one validates (hardware ones too, where
// validation needs no device), the hardware-free ones run with small settings (train-video.yaml on
// a video rendered here), and the video the demo writes decodes with as many frames as the
// synthesis produced.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "model_test_util.hpp"
#include "run_test_util.hpp"

namespace {

using namespace mimic_run_test;
using ::testing::HasSubstr;
using json = nlohmann::json;

const fs::path kPipelines = fs::path(MIMIC_SOURCE_DIR) / "pipelines";

class DemoPipelines : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = temp_dir(::testing::UnitTest::GetInstance()->current_test_info()->name());
  }
  fs::path dir_;
};

// Data rows of a marker CSV (lines that are not comments and not the column header).
std::size_t data_rows(const fs::path& csv) {
  std::size_t n = 0;
  bool header = false;
  for (const std::string& l : lines(slurp(csv))) {
    if (l.empty() || l[0] == '#') continue;
    if (!header) {
      header = true;  // the column names
      continue;
    }
    ++n;
  }
  return n;
}

// Decodes an MP4 with GStreamer (through mimic run and a launch description) and returns the
// number of decoded video frames.
long decoded_frames(const fs::path& mp4, const fs::path& dir) {
  write(dir / "decode.yaml",
        "params: {in: {path: true}}\n"
        "launch: filesrc location=${in} ! qtdemux ! avdec_h264 ! "
        "fakesink name=frames\n");
  const Result r = mimic(
      {"run", "decode.yaml", "--set", "in=" + mp4.string(), "-q", "--json", "decode.json"}, dir);
  if (r.code != 0) {
    ADD_FAILURE() << "decoding " << mp4 << " failed: " << r.err;
    return -1;
  }
  return json::parse(slurp(dir / "decode.json"))["sinks"]["frames"].get<long>();
}

}  // namespace

TEST_F(DemoPipelines, EveryShippedPipelineValidates) {
  std::vector<fs::path> files;
  for (const fs::path& d : {kPipelines, kPipelines / "examples"})  // not profiles/: robot files
    for (const auto& e : fs::directory_iterator(d))
      if (e.path().extension() == ".yaml") files.push_back(e.path());
  std::sort(files.begin(), files.end());
  ASSERT_GE(files.size(), 9u);  // demo(-train), synthesise, train-*, classify*, testsrc
  // Validation reads the models a pipeline starts from (it refuses a missing or mismatched one),
  // so the classifying pipelines get one of the shape they cut: q = 32, the humanoid's markers.
  make_model(dir_ / "model.mimic", 32);
  // The ranges files the training pipelines read (validation checks that what they read exists).
  for (const char* r : {"take-ranges.csv", "script.csv"}) write(dir_ / r, "0,1,M1\n");
  for (const fs::path& f : files) {
    std::vector<std::string> args{"validate", f.string()};
    // Parameters without a default (the input files) are given placeholders: validation does
    // not read the video.
    const std::string name = f.filename().string();
    if (name == "train-video.yaml")
      args.insert(args.end(), {"--set", "video=take.mp4", "--set", "ranges=take-ranges.csv",
                               "--set", "model=new.mimic"});
    if (name == "train-camera.yaml")
      args.insert(args.end(), {"--set", "ranges=script.csv", "--set", "model=new.mimic"});
    if (name == "classify-video.yaml")
      args.insert(args.end(), {"--set", "video=take.mp4", "--set", "model=model.mimic"});
    if (name == "classify.yaml" || name == "classify-live.yaml")
      args.insert(args.end(), {"--set", "model=model.mimic"});
    if (name == "demo.yaml") args.insert(args.end(), {"--set", "out=."});
    const Result r = mimic(args, dir_);
    EXPECT_EQ(r.code, 0) << f << ":\n" << r.err;
    EXPECT_THAT(r.out, HasSubstr(": valid: pipeline '")) << f;
  }
  // Both values of synthesise.yaml's sink, and a wrong one refused with the choices.
  const fs::path synth = kPipelines / "synthesise.yaml";
  const Result robot = mimic({"validate", synth.string(), "--set", "sink=robot"}, dir_);
  EXPECT_EQ(robot.code, 0) << robot.err;
  const Result bad = mimic({"validate", synth.string(), "--set", "sink=robto"}, dir_);
  EXPECT_EQ(bad.code, 2);
  EXPECT_THAT(bad.err, HasSubstr("--set sink=robto: parameter 'sink' is one of: file, robot "
                                 "(did you mean 'robot'?)"));
}

// Per-class sequence counts of an LDA state, as `mimic model show FILE --json` gives them.
std::map<std::string, long> lda_counts(const fs::path& file) {
  const fs::path j = file.parent_path() / (file.filename().string() + ".json");
  const Result r =
      mimic({"model", "show", file.string(), "--json", j.string()}, file.parent_path());
  std::map<std::string, long> n;
  if (r.code != 0) {
    ADD_FAILURE() << r.err;
    return n;
  }
  const json shown = json::parse(slurp(j));
  for (const json& c : shown["classes"]) n[c["label"]] = c["n"].get<long>();
  return n;
}

// make demo's two steps with one round and short behaviours: demo-train.yaml learns from the
// labelled performances; demo.yaml classifies new ones while learning (ipca self-train) and
// lda-synth learns exactly ipca's accepted decisions (learn-from=classification) before it
// synthesises; the three outputs exist and the video decodes with one frame per synthesised frame.
TEST_F(DemoPipelines, DemoTrainsThenLearnsWhileClassifyingThenSynthesises) {
  const Result train = mimic({"run", (kPipelines / "demo-train.yaml").string(), "--set",
                              "repetitions=1", "--set", "q=8", "--set", "out=.", "-q"},
                             dir_);
  ASSERT_EQ(train.code, 0) << train.err;
  ASSERT_TRUE(fs::exists(dir_ / "model.mimic"));
  ASSERT_TRUE(fs::exists(dir_ / "model.lda"));
  EXPECT_FALSE(fs::exists(dir_ / "demo.mp4")) << "step 1 only learns";
  const std::map<std::string, long> before = lda_counts(dir_ / "model.lda");
  EXPECT_EQ(before.size(), 6u);
  // classify.yaml (not part of the demo) classifies with that model; on a copy, since
  // demo.yaml goes on from the model of step 1.
  fs::copy_file(dir_ / "model.mimic", dir_ / "classify.mimic");
  const Result cls = mimic(
      {"run", (kPipelines / "classify.yaml").string(), "--set", "model=classify.mimic", "--set",
       "mode=classify", "--set", "repetitions=1", "--set", "q=8", "-q", "--json", "classify.json"},
      dir_);
  ASSERT_EQ(cls.code, 0) << cls.err;
  EXPECT_GT(json::parse(slurp(dir_ / "classify.json"))["messages"]["element"].value(
                "ipca-classification", 0),
            0);

  const Result r =
      mimic({"run", (kPipelines / "demo.yaml").string(), "--set", "repetitions=1", "--set",
             "frames-per-behaviour=6", "--set", "q=8", "--set", "out=.", "--json", "run.json"},
            dir_);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("lda-synth-choice"));
  // What ipca learned (its decisions, not the true labels) is what lda-synth added.
  const json run = json::parse(slurp(dir_ / "run.json"));
  std::map<std::string, long> decided;
  long classified = 0;
  for (const json& m : run["element_messages"])
    if (m["name"] == "ipca-classification") {
      ++classified;
      if (m["learned"].get<bool>()) ++decided[m["label"].get<std::string>()];
    }
  EXPECT_EQ(classified, 6);
  long learned = 0;
  for (const auto& [label, n] : decided) learned += n;
  EXPECT_GT(learned, 0) << "self-training learned nothing: the check below would be empty";
  const std::map<std::string, long> after = lda_counts(dir_ / "model.lda");
  std::map<std::string, long> added;
  for (const auto& [label, n] : after)
    if (n != (before.count(label) ? before.at(label) : 0))
      added[label] = n - (before.count(label) ? before.at(label) : 0);
  EXPECT_EQ(added, decided);
  // M2+M5 then the 4 chosen behaviours, 6 frames each, back to back (max-speed 0).
  const std::size_t rows = data_rows(dir_ / "synth.csv");
  EXPECT_EQ(rows, 5u * 6u);
  EXPECT_EQ(decoded_frames(dir_ / "demo.mp4", dir_), static_cast<long>(rows));
  EXPECT_GT(data_rows(dir_ / "servo-log.csv"), 0u);  // servo rows (its header is one line)
}

// train-video.yaml on a video rendered here: humanoidsrc performs one round, encoded with x264
// into an MP4; its ground truth gives a ranges file whose labels are renamed (V1..V6), so the
// classes of the model can only come from the ranges file (the video carries no labels).
TEST_F(DemoPipelines, TrainVideoLearnsFromAVideoAndARangesFile) {
  write(dir_ / "render.yaml",
        "launch: humanoidsrc repetitions=1 seed=5 duration=2.0 rest-frames=10 ! "
        "video/x-raw,format=BGR,width=320,height=240,framerate=30/1 ! tee name=t "
        "t. ! queue ! videoconvert ! x264enc speed-preset=ultrafast tune=zerolatency ! mp4mux ! "
        "filesink location=take.mp4 "
        "t. ! queue ! markerenc meta=truth ! filesink location=truth.csv\n");
  const Result render = mimic({"run", "render.yaml", "-q"}, dir_);
  ASSERT_EQ(render.code, 0) << render.err;
  // Runs of the truth's labels (rest included: seqbuffer drops rest-label segments).
  std::string ranges = "# rendered by the test: runs of humanoidsrc's labels, renamed\n";
  std::string run_label;
  double run_start = 0, last = 0;
  bool header = false;
  int behaviours = 0;
  auto close_run = [&](double end) {
    if (run_label.empty()) return;
    const bool rest = run_label == "rest";
    ranges += std::to_string(run_start) + "," + std::to_string(end) + "," +
              (rest ? "rest" : "V" + run_label.substr(1)) + "\n";
    behaviours += rest ? 0 : 1;
  };
  for (const std::string& l : lines(slurp(dir_ / "truth.csv"))) {
    if (l.empty() || l[0] == '#') continue;
    if (!header) {
      header = true;
      continue;
    }
    const std::size_t c1 = l.find(','), c2 = l.find(',', c1 + 1);
    const double t = std::stod(l.substr(0, c1));
    const std::string label = l.substr(c1 + 1, c2 - c1 - 1);
    if (label != run_label) {
      close_run(t);
      run_label = label;
      run_start = t;
    }
    last = t;
  }
  close_run(last + 1.0 / 30.0);
  ASSERT_EQ(behaviours, 6) << ranges;
  write(dir_ / "take-ranges.csv", ranges);

  const Result r = mimic({"run", (kPipelines / "train-video.yaml").string(), "--set",
                          "video=take.mp4", "--set", "ranges=take-ranges.csv", "--set",
                          "model=model.mimic", "--set", "markers=train.csv", "--set", "q=8", "-q"},
                         dir_);
  ASSERT_EQ(r.code, 0) << r.err;
  ASSERT_TRUE(fs::exists(dir_ / "model.mimic"));
  ASSERT_EQ(mimic({"model", "show", "model.mimic", "--json", "model.json"}, dir_).code, 0);
  const json model = json::parse(slurp(dir_ / "model.json"));
  std::vector<std::string> classes;
  for (const json& c : model["classes"]) classes.push_back(c["label"].get<std::string>());
  std::sort(classes.begin(), classes.end());
  EXPECT_EQ(classes, (std::vector<std::string>{"V1", "V2", "V3", "V4", "V5", "V6"}));
  EXPECT_EQ(model["updates"].get<long>(), 6);  // one sequence per performance
  EXPECT_EQ(model["frames"].get<long>(), 8);
  // The tracked markers are recorded too: one row per decoded frame.
  EXPECT_EQ(data_rows(dir_ / "train.csv"), data_rows(dir_ / "truth.csv"));
}

// synthesise.yaml, both sinks, from the truth of a short humanoid take (recorded here).
TEST_F(DemoPipelines, SynthesiseToFileAndToTheLogRobot) {
  write(dir_ / "rec.yaml",
        "launch: humanoidsrc repetitions=1 ! "
        "video/x-raw,width=160,height=120,framerate=30/1 ! "
        "markerenc meta=truth ! filesink location=train.csv\n");
  ASSERT_EQ(mimic({"run", "rec.yaml", "-q"}, dir_).code, 0);
  const std::string synth = (kPipelines / "synthesise.yaml").string();
  const std::vector<std::string> common{"--set", "input=train.csv", "--set",
                                        "q=8",   "--set",           "frames-per-behaviour=4",
                                        "--set", "max-speed=0",     "-q"};
  std::vector<std::string> file{"run", synth, "--set", "video=s.mp4", "--set", "markers=s.csv"};
  file.insert(file.end(), common.begin(), common.end());
  const Result f = mimic(file, dir_);
  ASSERT_EQ(f.code, 0) << f.err;
  EXPECT_EQ(data_rows(dir_ / "s.csv"), 5u * 4u);
  EXPECT_EQ(decoded_frames(dir_ / "s.mp4", dir_), 20);
  EXPECT_FALSE(fs::exists(dir_ / "log.csv"));

  std::vector<std::string> robot{"run",   synth,        "--set", "sink=robot",
                                 "--set", "device=log", "--set", "log=log.csv"};
  robot.insert(robot.end(), common.begin(), common.end());
  const Result rb = mimic(robot, dir_);
  ASSERT_EQ(rb.code, 0) << rb.err;
  EXPECT_GT(data_rows(dir_ / "log.csv"), 0u);
}
