// The shipped pipelines (pipelines/*.yaml): every one validates (hardware ones too, where
// validation needs no device), the hardware-free ones run with small settings, and the video the
// demo writes decodes with as many frames as the synthesis produced.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <nlohmann/json.hpp>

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
  ASSERT_GE(files.size(), 5u);  // demo, synthesise, train-camera, train-video, examples/testsrc
  for (const fs::path& f : files) {
    std::vector<std::string> args{"validate", f.string()};
    // Parameters without a default (the input files) are given placeholder names: validation
    // does not open files.
    if (f.filename() == "train-video.yaml")
      args.insert(args.end(), {"--set", "video=take.mp4", "--set", "ranges=take-ranges.csv"});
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

// demo.yaml with one round and short behaviours: the three outputs exist, the video decodes with
// one frame per synthesised marker frame, the servo log has rows.
TEST_F(DemoPipelines, DemoRunsAndItsVideoDecodes) {
  const Result r =
      mimic({"run", (kPipelines / "demo.yaml").string(), "--set", "repetitions=1", "--set",
             "width=320", "--set", "height=240", "--set", "frames-per-behaviour=6", "--set", "q=8",
             "--set", "out=.", "--json", "run.json"},
            dir_);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("lda-synth-choice"));
  // M2+M5 then the 4 chosen behaviours, 6 frames each, back to back (max-speed 0).
  const std::size_t rows = data_rows(dir_ / "synth.csv");
  EXPECT_EQ(rows, 5u * 6u);
  EXPECT_EQ(decoded_frames(dir_ / "demo.mp4", dir_), static_cast<long>(rows));
  EXPECT_GT(data_rows(dir_ / "servo-log.csv"), 0u);  // servo rows (its header is one line)
  EXPECT_TRUE(fs::exists(dir_ / "model.lda"));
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
