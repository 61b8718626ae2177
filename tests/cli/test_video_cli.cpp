// Your own video, end to end (issue #14): `mimic ranges from-markers`, the checks `mimic run` and
// `mimic validate` make before anything starts (each must fail with a non-zero status, name the
// property and the path, and do so within 2 s), the closing summary, and the progress display.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <chrono>
#include <cstdlib>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "model_test_util.hpp"
#include "run_test_util.hpp"

namespace {

using namespace mimic_run_test;
using ::testing::HasSubstr;
using ::testing::Not;
using json = nlohmann::json;
using Clock = std::chrono::steady_clock;

class VideoCli : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = temp_dir(::testing::UnitTest::GetInstance()->current_test_info()->name());
  }
  // Runs mimic and records how long it took beyond mimic's own start-up: the time of a trivial
  // `mimic validate` (GStreamer and the plugin loaded, a pipeline built) run just before, so
  // that a machine busy with other work does not fail a check that is about not processing the
  // stream. seconds_ is what the failing run cost more than that, started_ the start-up itself.
  Result timed(const std::vector<std::string>& args) {
    write(dir_ / "trivial.yaml", "launch: fakesrc num-buffers=1 ! fakesink\n");
    auto t0 = Clock::now();
    mimic({"validate", "trivial.yaml"}, dir_);
    started_ = std::chrono::duration<double>(Clock::now() - t0).count();
    t0 = Clock::now();
    Result r = mimic(args, dir_);
    seconds_ = std::chrono::duration<double>(Clock::now() - t0).count() - started_;
    return r;
  }
  fs::path dir_;
  double seconds_ = 0, started_ = 0;
};

const char* kLabelled =
    "# mimic markers v1\n# dims: 2\n# markers: a\n# fps: 10\n"
    "time,label,a.x,a.y,a.conf\n"
    "0,rest,1,1,1\n0.1,rest,1,1,1\n0.2,M1,1,1,1\n0.3,M1,1,1,1\n0.4,,1,1,1\n0.5,M2,1,1,1\n";

TEST_F(VideoCli, RangesFromMarkersWritesOneRangePerRunOfALabel) {
  write(dir_ / "take.csv", kLabelled);
  const Result r =
      mimic({"ranges", "from-markers", "take.csv", "-o", "take.ranges", "--json", "r.json"}, dir_);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.out,
            "take.csv: 3 ranges from 0.000 to 0.550 s: M1 x1, M2 x1, rest x1; 1 unlabelled "
            "frames in no range -> take.ranges\n");
  EXPECT_EQ(slurp(dir_ / "take.ranges"),
            "# labelled time ranges of take.csv (mimic ranges from-markers)\n"
            "start,end,label\n0,0.15000000000000002,rest\n0.15000000000000002,0.35,M1\n"
            "0.45,0.55,M2\n");
  const json j = json::parse(slurp(dir_ / "r.json"));
  EXPECT_EQ(j["ranges"].size(), 3u);
  EXPECT_EQ(j["labels"]["M1"]["ranges"], 1);
  // To stdout with '-'; the summary then goes to stderr.
  const Result out = mimic({"ranges", "from-markers", "take.csv", "-o", "-"}, dir_);
  EXPECT_EQ(out.code, 0);
  EXPECT_EQ(out.out, slurp(dir_ / "take.ranges"));
  EXPECT_THAT(out.err, HasSubstr("take.csv: 3 ranges"));
}

TEST_F(VideoCli, RangesFromMarkersRefusesUnlabelledAndBrokenFiles) {
  write(dir_ / "plain.csv",
        "# mimic markers v1\n# dims: 2\n# markers: a\ntime,label,a.x,a.y,a.conf\n0,,1,1,1\n");
  const Result r = mimic({"ranges", "from-markers", "plain.csv", "-o", "p.ranges"}, dir_);
  EXPECT_EQ(r.code, 1);
  EXPECT_THAT(r.err, HasSubstr("plain.csv: no labelled frames"));
  EXPECT_FALSE(fs::exists(dir_ / "p.ranges"));
  write(dir_ / "bad.csv", "not a marker file\n");
  const Result b = mimic({"ranges", "from-markers", "bad.csv", "-o", "b.ranges"}, dir_);
  EXPECT_EQ(b.code, 1);
  EXPECT_THAT(b.err, HasSubstr("bad.csv:1:1:"));
  EXPECT_EQ(mimic({"ranges", "from-markers", "take.csv"}, dir_).code, 2);  // -o is required
}

const char* kClassify = R"(name: classify-test
params:
  mode: classify
  model: {default: model.mimic, path: true}
  q: 16
pipeline:
  - element: humanoidsrc
    properties: {repetitions: 1}
  - caps: video/x-raw,format=BGR,width=160,height=120,framerate=30/1
  - element: markertrack
  - element: seqbuffer
    properties: {mode: labels, frames: "${q}"}
  - element: ipca
    properties: {mode: "${mode}", model-location: "${model}"}
  - element: fakesink
)";

TEST_F(VideoCli, InitialLocationStandsInForTheModel) {
  // ipca initial-location (the paper's off-line start): classify runs without a model file, from
  // a labelled marker recording of the same figure; preflight notes it instead of refusing.
  write(dir_ / "rec.yaml",
        "launch: humanoidsrc repetitions=1 ! video/x-raw,format=BGR,width=160,height=120,"
        "framerate=30/1 ! markerenc meta=truth ! filesink location=initial.csv\n");
  ASSERT_EQ(mimic({"run", "rec.yaml", "-q"}, dir_).code, 0);
  std::string yaml = kClassify;
  const std::string model = "model-location: \"${model}\"";
  yaml.replace(yaml.find(model), model.size(), model + ", initial-location: initial.csv");
  write(dir_ / "i.yaml", yaml);
  const Result r = timed({"run", "i.yaml", "--set", "model=none.mimic"});
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_THAT(r.err, HasSubstr("ipca0: the off-line start from 'initial.csv'"));
  EXPECT_FALSE(fs::exists(dir_ / "none.mimic"));  // classify: nothing written
}

TEST_F(VideoCli, MissingModelInClassifyOrSelfTrainModeFailsBeforeStart) {
  write(dir_ / "c.yaml", kClassify);
  for (const char* mode : {"classify", "self-train"}) {
    const Result r = timed({"run", "c.yaml", "--set", std::string("mode=") + mode, "--set",
                            "model=nowhere/none.mimic"});
    EXPECT_EQ(r.code, 2) << mode << ": " << r.err;
    EXPECT_THAT(r.err, HasSubstr("c.yaml:14:51: property 'model-location' of 'ipca0': the model "
                                 "'nowhere/none.mimic' does not exist; mode=" +
                                 std::string(mode) + " starts from a learned model"))
        << r.err;
    EXPECT_LT(seconds_, 2.0) << "start-up " << started_ << " s";
    EXPECT_THAT(r.err, Not(HasSubstr("playing")));  // nothing started
    const Result v = mimic({"validate", "c.yaml", "--set", std::string("mode=") + mode, "--set",
                            "model=nowhere/none.mimic"},
                           dir_);
    EXPECT_EQ(v.code, 2);
    EXPECT_THAT(v.err, HasSubstr("the model 'nowhere/none.mimic' does not exist"));
  }
  // Training into a model that does not exist yet is fine (it is created at the end) and says so.
  const Result v = mimic({"validate", "c.yaml", "--set", "mode=train"}, dir_);
  EXPECT_EQ(v.code, 0) << v.err;
  EXPECT_THAT(v.err, HasSubstr("ipca0: a new model 'model.mimic' (mode=train, saved at the end)"));
  // Without model-location the refusal names the mode, in the element's words
  // (core/ipca_stream.hpp, refuse_without_model).
  std::string no_location = kClassify;
  const std::string property = ", model-location: \"${model}\"";
  no_location.erase(no_location.find(property), property.size());
  write(dir_ / "n.yaml", no_location);
  const Result n = mimic({"validate", "n.yaml"}, dir_);
  EXPECT_EQ(n.code, 2);
  EXPECT_THAT(n.err, HasSubstr("n.yaml:14:24: property 'mode' of 'ipca0': mode=classify needs a "
                               "model: set model-location to a model learned with mode=train (or "
                               "initial-location to labelled recordings)"))
      << n.err;
}

TEST_F(VideoCli, ModelTrainedWithOtherFramesNamesTheFix) {
  make_model(dir_ / "model.mimic", 32);
  write(dir_ / "c.yaml", kClassify);
  const Result r = timed({"run", "c.yaml"});
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_THAT(r.err, HasSubstr("c.yaml:12:40: 'seqbuffer0' cuts sequences of frames=16, but the "
                               "model 'model.mimic' (ipca0) was trained with frames=32: set "
                               "seqbuffer frames=32 (--set q=32)"))
      << r.err;
  EXPECT_LT(seconds_, 2.0) << "start-up " << started_ << " s";
  EXPECT_EQ(mimic({"validate", "c.yaml"}, dir_).code, 2);
  // With the fix, the pipeline is valid.
  EXPECT_EQ(mimic({"validate", "c.yaml", "--set", "q=32"}, dir_).code, 0);
}

TEST_F(VideoCli, DamagedModelIsRefusedBeforeStart) {
  write(dir_ / "model.mimic", "not a model");
  write(dir_ / "c.yaml", kClassify);
  const Result r = timed({"run", "c.yaml"});
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_THAT(r.err, HasSubstr("c.yaml:14:51: property 'model-location' of 'ipca0': the model "
                               "cannot be loaded: "));
  EXPECT_LT(seconds_, 2.0) << "start-up " << started_ << " s";
}

// gst-launch-1.0 is the system's, built without sanitizers: it cannot load a plugin built with
// one.
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
constexpr bool kSanitized = true;
#else
constexpr bool kSanitized = false;
#endif

// The text of a line of `text` after `prefix` (to the end of that line); "" when there is none.
std::string after(const std::string& text, const std::string& prefix) {
  const std::size_t at = text.find(prefix);
  if (at == std::string::npos) return "";
  const std::size_t from = at + prefix.size();
  return text.substr(from, text.find('\n', from) - from);
}

std::string replaced(std::string s, const std::string& from, const std::string& to) {
  const std::size_t at = s.find(from);
  if (at != std::string::npos) s.replace(at, from.size(), to);
  return s;
}

// What `mimic run` refuses before start is what ipca itself refuses when it is started without
// mimic (gst-launch-1.0, the same pipeline): one text (core/ipca_stream.hpp), each program
// naming the place its way (mimic run the property's place in the file and the path as written,
// the element its name, the property and the path it was given).
TEST_F(VideoCli, MimicRunRefusesInTheElementsOwnWords) {
  if (kSanitized) GTEST_SKIP() << "gst-launch-1.0 cannot load a plugin built with a sanitizer";
  const std::string model = (dir_ / "model.mimic").string();
  const std::string initial = (dir_ / "initial.csv").string();
  write(initial, kLabelled);
  const auto element_error = [&](const std::string& ipca) {
    const std::string cmd = "cd '" + dir_.string() +
                            "' && timeout 60 gst-launch-1.0 humanoidsrc repetitions=1 ! "
                            "video/x-raw,format=BGR,width=160,height=120,framerate=30/1 ! "
                            "markertrack ! seqbuffer mode=labels frames=16 ! ipca " +
                            ipca + " ! fakesink >launch.out 2>&1";
    const int status = std::system(cmd.c_str());
    const std::string out = slurp(dir_ / "launch.out");
    EXPECT_NE(WEXITSTATUS(status), 0) << out;
    EXPECT_NE(WEXITSTATUS(status), 124) << "hung: " << out;
    return after(out, "ERROR: from element /GstPipeline:pipeline0/GstIpca:ipca0: ");
  };
  // mimic run's refusal before anything starts (exit status 2): its text after `prefix`.
  const auto refusal = [&](const std::vector<std::string>& args, const std::string& prefix) {
    const Result r = mimic(args, dir_);
    EXPECT_EQ(r.code, 2) << r.err;
    EXPECT_THAT(r.err, Not(HasSubstr("playing")));
    return after(r.err, prefix);
  };
  write(dir_ / "c.yaml", kClassify);

  // A damaged model: the reader's own words, after the same sentence.
  write(model, "not a model");
  std::string reason =
      refusal({"run", "c.yaml"}, "c.yaml:14:51: property 'model-location' of 'ipca0': ");
  EXPECT_THAT(reason, HasSubstr("the model cannot be loaded: "));
  EXPECT_THAT(reason, HasSubstr(model)) << "the reader names the file";
  EXPECT_EQ(element_error("mode=classify model-location=" + model),
            "ipca model-location \"" + model + "\": " + reason);

  // A model of 32-frame sequences (make_model: four learned) under a seqbuffer cutting 16.
  make_model(model, 32);
  reason = refusal({"run", "c.yaml"}, "c.yaml:12:40: 'seqbuffer0' cuts ");
  EXPECT_EQ(reason,
            "sequences of frames=16, but the model 'model.mimic' (ipca0) was trained with "
            "frames=32: set seqbuffer frames=32 (--set q=32)");
  EXPECT_EQ(element_error("mode=classify model-location=" + model),
            "Input " + replaced(replaced(reason, "'model.mimic' (ipca0)", "\"" + model + "\""),
                                " (--set q=32)", "."));

  // initial-location against that model, which has learned four sequences: refused by both.
  std::string yaml = kClassify;
  const std::string property = "model-location: \"${model}\"";
  yaml.replace(yaml.find(property), property.size(), property + ", initial-location: initial.csv");
  write(dir_ / "i.yaml", yaml);
  reason = refusal({"run", "i.yaml", "--set", "q=32"}, "property 'initial-location' of 'ipca0': ");
  EXPECT_EQ(reason,
            "the model 'model.mimic' has already learned 4 sequences; the off-line start begins "
            "a new model (unset initial-location, or name a new model-location)");
  EXPECT_EQ(element_error("mode=classify model-location=" + model + " initial-location=" + initial),
            "ipca initial-location \"" + initial +
                "\": " + replaced(reason, "'model.mimic'", "\"" + model + "\""));
}

TEST_F(VideoCli, TrainingIntoAnExistingModelSaysSoAtStart) {
  make_model(dir_ / "model.mimic", 16);
  write(dir_ / "c.yaml", kClassify);
  const Result v = mimic({"validate", "c.yaml", "--set", "mode=train"}, dir_);
  EXPECT_EQ(v.code, 0) << v.err;
  EXPECT_THAT(v.err, HasSubstr("mimic: classify-test: ipca0: adding to 'model.mimic': 4 "
                               "sequences of 2 classes (M1 2, M2 2); mode=train learns more "
                               "into it"));
}

const char* kWrite = R"(name: write-test
params:
  out: {default: out/a.raw, path: true}
pipeline:
  - element: videotestsrc
    properties: {num-buffers: 2}
  - caps: video/x-raw,width=16,height=16
  - element: filesink
    properties: {location: "${out}"}
)";

TEST_F(VideoCli, MissingOutputFolderIsCreatedWhenItsParentExists) {
  write(dir_ / "w.yaml", kWrite);
  const Result v = mimic({"validate", "w.yaml"}, dir_);
  EXPECT_EQ(v.code, 0) << v.err;
  EXPECT_THAT(v.err, HasSubstr("the folder 'out' (property 'location' of 'filesink0') does not "
                               "exist: mimic run will create it"));
  EXPECT_FALSE(fs::exists(dir_ / "out"));
  const Result r = mimic({"run", "w.yaml"}, dir_);
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_THAT(r.err, HasSubstr("mimic: write-test: created the folder 'out' for property "
                               "'location' of 'filesink0'"));
  EXPECT_TRUE(fs::exists(dir_ / "out/a.raw"));
}

TEST_F(VideoCli, MissingOutputFolderIsRefusedWhenMoreIsMissing) {
  write(dir_ / "w.yaml", kWrite);
  for (const char* cmd : {"run", "validate"}) {
    const Result r = timed({cmd, "w.yaml", "--set", "out=typo/deeper/a.raw"});
    EXPECT_EQ(r.code, 2) << r.err;
    EXPECT_THAT(r.err, HasSubstr("w.yaml:9:28: property 'location' of 'filesink0': the folder "
                                 "'typo/deeper' does not exist, nor does 'typo', so "
                                 "'typo/deeper/a.raw' could not be written"))
        << r.err;
    EXPECT_LT(seconds_, 2.0) << "start-up " << started_ << " s";
    EXPECT_FALSE(fs::exists(dir_ / "typo"));
  }
}

TEST_F(VideoCli, MissingModelFolderIsFoundBeforeTraining) {
  write(dir_ / "c.yaml", kClassify);
  const Result r = timed({"run", "c.yaml", "--set", "mode=train", "--set", "model=a/b/m.mimic"});
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_THAT(r.err, HasSubstr("property 'model-location' of 'ipca0': the folder 'a/b' does not "
                               "exist, nor does 'a'"));
  EXPECT_LT(seconds_, 2.0) << "start-up " << started_ << " s";
}

// A file a mimic element reads (marked an input path) must exist: found before start, at its place.
TEST_F(VideoCli, MissingInputFileIsFoundBeforeStart) {
  write(dir_ / "i.yaml", R"(name: input-test
pipeline:
  - element: videotestsrc
    properties: {num-buffers: 2}
  - element: markertrack
    properties: {profile: nope.yaml}
  - element: fakesink
)");
  for (const char* cmd : {"run", "validate"}) {
    const Result r = timed({cmd, "i.yaml"});
    EXPECT_EQ(r.code, 2) << r.err;
    EXPECT_THAT(r.err, HasSubstr("i.yaml:6:27: property 'profile' of 'markertrack0': 'nope.yaml' "
                                 "does not exist"))
        << r.err;
    EXPECT_LT(seconds_, 2.0) << "start-up " << started_ << " s";
  }
}

// Off a terminal the progress is a plain line every few seconds (here every 0.2 s); --quiet
// turns it off.
TEST_F(VideoCli, ProgressLinesOffATerminalAndQuiet) {
  write(dir_ / "p.yaml", R"(name: slow
pipeline:
  - element: videotestsrc
    properties: {num-buffers: 30}
  - caps: video/x-raw,width=16,height=16,framerate=30/1
  - element: fakesink
    properties: {sync: true}
)");
  setenv("MIMIC_PROGRESS_INTERVAL", "0.2", 1);
  const Result r = mimic({"run", "p.yaml"}, dir_);
  const Result q = mimic({"run", "p.yaml", "-q"}, dir_);
  unsetenv("MIMIC_PROGRESS_INTERVAL");
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_THAT(r.err, HasSubstr("mimic: slow: "));
  EXPECT_THAT(r.err, HasSubstr(" elapsed, "));
  EXPECT_THAT(r.err, HasSubstr(" frames"));
  EXPECT_THAT(r.err, Not(HasSubstr("\033[K")));
  EXPECT_EQ(q.code, 0);
  EXPECT_THAT(q.err, Not(HasSubstr("elapsed")));
}

}  // namespace
