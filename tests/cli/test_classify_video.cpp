// Your own video, end to end, with shipped commands only (issue #14, "Done when"): two videos of
// the built-in performer at different sizes stand in for a user's footage; `mimic ranges
// from-markers` gives their labels from the ground truth recorded beside them; train-video.yaml
// learns from the first into a new model, classify-video.yaml classifies the second. The
// decisions CSV must have at least 5 of the 6 performances right, and the overlay MP4 must decode
// to one frame per frame of the input video.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "core/decision_csv.hpp"
#include "core/segment.hpp"
#include "run_test_util.hpp"

namespace {

using namespace mimic_run_test;
using mimic_run_test::mimic;  // not the namespace mimic of the core headers
using ::testing::HasSubstr;
using json = nlohmann::json;

const fs::path kPipelines = fs::path(MIMIC_SOURCE_DIR) / "pipelines";

// Frames of a video as GStreamer decodes it.
long decoded_frames(const fs::path& video, const fs::path& dir) {
  write(dir / "decode.yaml",
        "params: {in: {path: true}}\n"
        "launch: filesrc location=${in} ! decodebin ! fakesink name=frames\n");
  const Result r = mimic(
      {"run", "decode.yaml", "--set", "in=" + video.string(), "-q", "--json", "decode.json"}, dir);
  if (r.code != 0) {
    ADD_FAILURE() << "decoding " << video << " failed: " << r.err;
    return -1;
  }
  return json::parse(slurp(dir / "decode.json"))["sinks"]["frames"].get<long>();
}

// humanoidsrc at WxH, encoded with x264 into an MP4, and its ground truth as a marker CSV.
void render(const fs::path& dir, const std::string& name, int w, int h,
            const std::string& humanoid) {
  write(dir / (name + ".yaml"),
        "launch: humanoidsrc " + humanoid + " ! video/x-raw,format=BGR,width=" + std::to_string(w) +
            ",height=" + std::to_string(h) +
            ",framerate=30/1 ! tee name=t "
            "t. ! queue ! videoconvert ! x264enc speed-preset=ultrafast tune=zerolatency ! "
            "mp4mux ! filesink location=" +
            name + ".mp4 t. ! queue ! markerenc meta=truth ! filesink location=" + name + ".csv\n");
  const Result r = mimic({"run", name + ".yaml", "-q"}, dir);
  ASSERT_EQ(r.code, 0) << r.err;
}

TEST(ClassifyVideo, TrainOnOneVideoClassifyAnotherOfAnotherSize) {
  const fs::path dir = temp_dir("classify-video");
  // Training: two rounds of M1..M6 in order at 640x480; test: one round in random order at
  // 320x240, another seed (another performance, other noise).
  render(dir, "train", 640, 480, "repetitions=2 seed=3 duration=2.5 rest-frames=20 noise=2");
  render(dir, "test", 320, 240,
         "behaviours=random repetitions=1 seed=11 duration=2.5 rest-frames=20 noise=2");
  for (const char* n : {"train", "test"}) {
    const Result r = mimic(
        {"ranges", "from-markers", std::string(n) + ".csv", "-o", std::string(n) + ".ranges"}, dir);
    ASSERT_EQ(r.code, 0) << r.err;
  }

  const Result train =
      mimic({"run", (kPipelines / "train-video.yaml").string(), "--set", "video=train.mp4", "--set",
             "ranges=train.ranges", "--set", "model=mine.mimic", "--json", "train.json"},
            dir);
  ASSERT_EQ(train.code, 0) << train.err;
  EXPECT_THAT(train.err, HasSubstr("ipca0: a new model 'mine.mimic'"));
  // The run ends with what it learned, per class: each behaviour twice.
  EXPECT_THAT(train.out, HasSubstr("learned: ipca0: 12 sequences (M1 2, M2 2, M3 2, M4 2, M5 2, "
                                   "M6 2)"));
  const json tj = json::parse(slurp(dir / "train.json"));
  EXPECT_EQ(tj["learned"]["ipca0"]["M3"], 2);

  const Result cls =
      mimic({"run", (kPipelines / "classify-video.yaml").string(), "--set", "video=test.mp4",
             "--set", "model=mine.mimic", "--set", "ranges=test.ranges", "--set",
             "decisions=decisions.csv", "--set", "overlay=overlay.mp4", "--json", "classify.json"},
            dir);
  ASSERT_EQ(cls.code, 0) << cls.err;

  // The decisions CSV, scored per performance: the decision that overlaps the performance's
  // range most must name it.
  bool truth = false;
  const auto decisions =
      mimic::parse_decision_csv(slurp(dir / "decisions.csv"), "decisions.csv", &truth);
  EXPECT_TRUE(truth) << "the ranges file gives true labels: a true_label column";
  const auto ranges = mimic::read_label_ranges((dir / "test.ranges").string());
  int performances = 0, right = 0;
  for (const auto& r : ranges) {
    if (r.label == "rest") continue;
    ++performances;
    const mimic::DecisionRow* best = nullptr;
    double best_overlap = 0;
    for (const auto& d : decisions) {
      const double o = std::min(d.end, r.end) - std::max(d.start, r.start);
      if (o > best_overlap) {
        best_overlap = o;
        best = &d;
      }
    }
    if (best && !best->unknown && best->label == r.label) ++right;
  }
  EXPECT_EQ(performances, 6);
  EXPECT_GE(right, 5) << slurp(dir / "decisions.csv");
  // The closing summary says the same (accuracy and the confusion matrix), in --json too.
  EXPECT_THAT(cls.out, HasSubstr("decisions: "));
  EXPECT_THAT(cls.out, HasSubstr("confusion matrix (rows: true label, columns: decided):"));
  const json cj = json::parse(slurp(dir / "classify.json"));
  EXPECT_EQ(cj["decisions"]["count"].get<std::size_t>(), decisions.size());
  EXPECT_EQ(cj["frames"].get<long>(), decoded_frames(dir / "test.mp4", dir));

  // The overlay: one frame per input frame.
  EXPECT_EQ(decoded_frames(dir / "overlay.mp4", dir), decoded_frames(dir / "test.mp4", dir));
  fs::remove_all(dir);
}

}  // namespace
