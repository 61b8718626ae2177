// mimic validate: every mistake in a pipeline file found before anything starts, each reported as
// file:line:column with the exact message, exit status 2.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "run_test_util.hpp"

namespace {

using namespace mimic_run_test;
using ::testing::ElementsAre;
using ::testing::HasSubstr;
using ::testing::Not;

class Validate : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = temp_dir(::testing::UnitTest::GetInstance()->current_test_info()->name());
  }
  // Writes p.yaml and validates it; returns the result.
  Result validate(const std::string& yaml, std::vector<std::string> extra = {}) {
    write(dir_ / "p.yaml", yaml);
    std::vector<std::string> args{"validate", "p.yaml"};
    args.insert(args.end(), extra.begin(), extra.end());
    return mimic(args, dir_);
  }
  // The problem lines (the final count line removed), checking that line and the exit status.
  std::vector<std::string> problems(const Result& r) {
    EXPECT_EQ(r.code, 2) << r.err;
    std::vector<std::string> l = lines(r.err);
    EXPECT_FALSE(l.empty());
    if (l.empty()) return l;
    const std::size_t n = l.size() - 1;
    EXPECT_EQ(l.back(), "mimic: p.yaml: " + std::to_string(n) +
                            (n == 1 ? " problem" : " problems") + ", pipeline not valid");
    l.pop_back();
    return l;
  }
  fs::path dir_;
};

TEST_F(Validate, ValidFileExitsZero) {
  const Result r = validate(R"(name: ok
pipeline:
  - element: videotestsrc
    properties: {num-buffers: 5}
  - caps: video/x-raw,width=320,height=240
  - element: fakesink
)");
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.out, "p.yaml: valid: pipeline 'ok', 3 elements, 2 links\n");
  EXPECT_EQ(r.err, "");
}

TEST_F(Validate, YamlSyntaxError) {
  const Result r = validate("pipeline:\n  - element: fakesink\n   properties: {a: 1}\n");
  EXPECT_THAT(problems(r), ElementsAre("p.yaml:3:4: YAML syntax error: end of sequence not found"));
}

TEST_F(Validate, UnknownElementWithSuggestion) {
  const Result r = validate(R"(pipeline:
  - element: videotestsrcc
  - element: fakesink
)");
  EXPECT_THAT(
      problems(r),
      ElementsAre("p.yaml:2:14: unknown element 'videotestsrcc' (did you mean 'videotestsrc'?)"));
}

TEST_F(Validate, UnknownElementFarFromAnyNameHasNoSuggestion) {
  const Result r = validate("pipeline:\n  - element: qqqqqqqqqqqqzzzz\n");
  EXPECT_THAT(problems(r), ElementsAre("p.yaml:2:14: unknown element 'qqqqqqqqqqqqzzzz'"));
}

TEST_F(Validate, UnknownPropertyWithSuggestion) {
  const Result r = validate(R"(pipeline:
  - element: videotestsrc
    properties:
      num-bufers: 10
  - element: fakesink
)");
  EXPECT_THAT(problems(r), ElementsAre("p.yaml:4:7: element 'videotestsrc' has no property "
                                       "'num-bufers' (did you mean 'num-buffers'?)"));
}

TEST_F(Validate, WrongTypes) {
  const Result r = validate(R"(pipeline:
  - element: videotestsrc
    properties: {num-buffers: ten, is-live: maybe, pattern: bal}
  - element: fakesink
    properties: {ts-offset: 1.5x}
)");
  EXPECT_THAT(
      problems(r),
      ElementsAre(
          "p.yaml:3:31: property 'num-buffers' of 'videotestsrc': 'ten' is not an integer",
          "p.yaml:3:45: property 'is-live' of 'videotestsrc': 'maybe' is not true or false",
          "p.yaml:3:61: property 'pattern' of 'videotestsrc': 'bal' is not a valid value (did you "
          "mean 'ball'?)",
          "p.yaml:5:29: property 'ts-offset' of 'fakesink': '1.5x' is not an integer"));
}

TEST_F(Validate, EnumWithoutCloseValueListsThem) {
  const Result r = validate(R"(pipeline:
  - element: audiotestsrc
    properties: {wave: zzzzzzzzzz}
  - element: fakesink
)");
  const auto p = problems(r);
  ASSERT_EQ(p.size(), 1u);
  EXPECT_THAT(p[0], HasSubstr("p.yaml:3:24: property 'wave' of 'audiotestsrc': 'zzzzzzzzzz' is "
                              "not a valid value (one of: sine, square, saw,"));
}

TEST_F(Validate, OutOfRange) {
  const Result r = validate(R"(pipeline:
  - element: videotestsrc
    properties: {num-buffers: 99999999999}
  - element: identity
    properties: {drop-probability: 1.5, sleep-time: -5}
  - element: fakesink
)");
  EXPECT_THAT(problems(r),
              ElementsAre("p.yaml:3:31: property 'num-buffers' of 'videotestsrc': 99999999999 is "
                          "out of range [-1, 2147483647]",
                          "p.yaml:5:36: property 'drop-probability' of 'identity': 1.5 is out of "
                          "range [0, 1]",
                          "p.yaml:5:53: property 'sleep-time' of 'identity': -5 is out of range "
                          "[0, 4294967295]"));
}

TEST_F(Validate, CapsThatCannotLink) {
  const Result r = validate(R"(pipeline:
  - element: videotestsrc
  - caps: video/x-raw,width=320
  - caps: video/x-raw,width=640
  - element: fakesink
)");
  EXPECT_THAT(problems(r),
              ElementsAre("p.yaml:4:5: cannot link 'capsfilter0' to 'capsfilter1': caps "
                          "video/x-raw, width=(int)320 and video/x-raw, width=(int)640 do not "
                          "intersect"));
}

TEST_F(Validate, ElementsThatCannotLink) {
  const Result r = validate(R"(pipeline:
  - element: videotestsrc
  - element: audioconvert
  - element: fakesink
)");
  EXPECT_THAT(problems(r), ElementsAre("p.yaml:3:5: cannot link 'videotestsrc0' to "
                                       "'audioconvert0': caps video/x-raw; video/x-bayer and "
                                       "audio/x-raw do not intersect"));
}

TEST_F(Validate, InvalidCaps) {
  const Result r = validate(
      "pipeline:\n  - element: videotestsrc\n  - caps: video/x-raw,width=\n"
      "  - element: fakesink\n");
  EXPECT_THAT(problems(r), ElementsAre("p.yaml:3:11: invalid caps 'video/x-raw,width='"));
}

TEST_F(Validate, UndefinedParameter) {
  const Result r = validate(R"(params:
  frames: 10
pipeline:
  - element: videotestsrc
    properties: {num-buffers: "${frame}"}
  - element: fakesink
)");
  EXPECT_THAT(problems(r),
              ElementsAre("p.yaml:5:32: undefined parameter 'frame' (did you mean 'frames'?)"));
}

TEST_F(Validate, BadSet) {
  const std::string yaml = R"(params:
  frames: 10
pipeline:
  - element: videotestsrc
    properties: {num-buffers: "${frames}"}
  - element: fakesink
)";
  EXPECT_THAT(problems(validate(yaml, {"--set", "frmes=3"})),
              ElementsAre("--set frmes=3: unknown parameter 'frmes' (did you mean 'frames'?)"));
  EXPECT_THAT(
      problems(validate(yaml, {"--set", "frames=many"})),
      ElementsAre("--set frames=many: parameter 'frames' is an integer (its default is 10)"));
  EXPECT_THAT(problems(validate(yaml, {"--set", "frames"})),
              ElementsAre("--set frames: expected name=value"));
  // A good --set is used: out of range for num-buffers now.
  EXPECT_THAT(problems(validate(yaml, {"--set", "frames=-7"})),
              ElementsAre("p.yaml:5:31: property 'num-buffers' of 'videotestsrc': -7 is out of "
                          "range [-1, 2147483647]"));
  EXPECT_EQ(validate(yaml, {"--set", "frames=3"}).code, 0);
}

TEST_F(Validate, ParameterWithoutDefaultMustBeSet) {
  const std::string yaml = R"(params:
  out: {path: true}
pipeline:
  - element: videotestsrc
  - element: filesink
    properties: {location: "${out}"}
)";
  EXPECT_THAT(problems(validate(yaml)),
              ElementsAre("p.yaml:2:3: parameter 'out' has no default: give it with --set "
                          "out=VALUE"));
  EXPECT_EQ(validate(yaml, {"--set", "out=x.raw"}).code, 0);
}

TEST_F(Validate, EveryProblemAtOnce) {
  const Result r = validate(R"(name: bad
params:
  frames: 30
pipeline:
  - element: videotestsrcc
  - element: videotestsrc
    properties:
      num-bufers: 10
      pattern: bal
  - element: identity
    properties: {drop-probability: 1.5, silent: "${silnt}"}
  - element: fakesink
    propertes: {}
branches:
  - from: tt
    chain: [ {element: queue} ]
)");
  EXPECT_THAT(
      problems(r),
      ElementsAre(
          "p.yaml:5:14: unknown element 'videotestsrcc' (did you mean 'videotestsrc'?)",
          "p.yaml:8:7: element 'videotestsrc' has no property 'num-bufers' (did you mean "
          "'num-buffers'?)",
          "p.yaml:9:16: property 'pattern' of 'videotestsrc': 'bal' is not a valid value (did you "
          "mean 'ball'?)",
          "p.yaml:11:36: property 'drop-probability' of 'identity': 1.5 is out of range [0, 1]",
          "p.yaml:11:50: undefined parameter 'silnt'",
          "p.yaml:13:5: unknown key 'propertes' in a pipeline item (did you mean 'properties'?)",
          "p.yaml:15:11: no element named 'tt'"));
}

TEST_F(Validate, StructureMistakes) {
  const Result r = validate(R"(nme: x
pipeline:
  - element: tee
    name: t
  - element: fakesink
    name: t
  - from: s
  - element: queue
restart: {policy: on-eror, backoff: soon}
)");
  EXPECT_THAT(
      problems(r),
      ElementsAre("p.yaml:1:1: unknown key 'nme' in the pipeline file (did you mean 'name'?)",
                  "p.yaml:6:11: duplicate element name 't' (first at line 4)",
                  "p.yaml:7:11: no element named 's'",
                  "p.yaml:9:19: unknown restart policy 'on-eror' (one of: never, "
                  "on-error) (did you mean 'on-error'?)",
                  "p.yaml:9:37: 'backoff' must be a duration like 1s or 500ms, not 'soon'"));
}

TEST_F(Validate, TeeBranchesNeedQueues) {
  const Result r = validate(R"(pipeline:
  - element: videotestsrc
  - element: tee
    name: t
  - element: fakesink
  - from: t
  - element: queue
  - element: fakesink
)");
  EXPECT_THAT(problems(r), ElementsAre("p.yaml:5:5: the branch of tee 't' into 'fakesink0' needs "
                                       "a queue first: without one the branches block each other"));
}

TEST_F(Validate, UnlinkedOutput) {
  const Result r = validate(R"(pipeline:
  - element: videotestsrc
  - element: fakesink
branches:
  - chain: [ {element: audiotestsrc} ]
)");
  EXPECT_THAT(problems(r), ElementsAre("p.yaml:5:14: the output of 'audiotestsrc0' (pad 'src') is "
                                       "not linked"));
}

TEST_F(Validate, LaunchUnknownElementsAllReported) {
  const Result r = validate(R"(launch: >
  videotestsrc num-buffers=10 ! videoconvertt ! fakesinkk
)");
  EXPECT_THAT(
      problems(r),
      ElementsAre("p.yaml:2:33: unknown element 'videoconvertt' (did you mean 'videoconvert'?)",
                  "p.yaml:2:49: unknown element 'fakesinkk' (did you mean 'fakesink'?)"));
}

TEST_F(Validate, LaunchPropertyProblems) {
  EXPECT_THAT(problems(validate("launch: \"videotestsrc num-bufers=10 ! fakesink\"\n")),
              ElementsAre("p.yaml:1:23: element 'videotestsrc' has no property 'num-bufers' (did "
                          "you mean 'num-buffers'?)"));
  EXPECT_THAT(problems(validate("launch: \"videotestsrc num-buffers=ten ! fakesink\"\n")),
              ElementsAre("p.yaml:1:23: property 'num-buffers' of 'videotestsrc': 'ten' is not an "
                          "integer"));
  EXPECT_THAT(problems(validate("launch: \"videotestsrc ! audioconvert ! fakesink\"\n")),
              ElementsAre("p.yaml:1:9: cannot link 'videotestsrc0' to 'audioconvert0': caps "
                          "video/x-raw; video/x-bayer and audio/x-raw do not intersect"));
}

TEST_F(Validate, LaunchAndPipelineExclusive) {
  EXPECT_THAT(
      problems(validate("launch: \"fakesrc ! fakesink\"\npipeline:\n  - element: fakesink\n")),
      ElementsAre("p.yaml:1:9: 'launch' replaces 'pipeline' and 'branches': give one or "
                  "the other"));
  EXPECT_THAT(problems(validate("name: nothing\n")),
              ElementsAre("p.yaml:1:1: nothing to run: give 'pipeline' (a list of elements) or "
                          "'launch'"));
}

TEST_F(Validate, MissingFile) {
  const Result r = mimic({"validate", "absent.yaml"}, dir_);
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(r.err,
            "absent.yaml: cannot open: No such file or directory\n"
            "mimic: absent.yaml: 1 problem, pipeline not valid\n");
}

TEST_F(Validate, JsonListsProblems) {
  const Result r = validate("pipeline:\n  - element: videotestsrcc\n", {"--json", "v.json"});
  EXPECT_EQ(r.code, 2);
  const auto j = nlohmann::json::parse(slurp(dir_ / "v.json"));
  EXPECT_EQ(j["valid"], false);
  ASSERT_EQ(j["problems"].size(), 1u);
  EXPECT_EQ(j["problems"][0]["line"], 2);
  EXPECT_EQ(j["problems"][0]["column"], 14);
  EXPECT_EQ(j["problems"][0]["message"],
            "unknown element 'videotestsrcc' (did you mean 'videotestsrc'?)");
}

TEST_F(Validate, ShippedExampleIsValid) {
  const Result r =
      mimic({"validate", std::string(MIMIC_SOURCE_DIR) + "/pipelines/examples/testsrc.yaml"}, dir_);
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("valid: pipeline 'testsrc', 7 elements, 6 links"));
  EXPECT_THAT(r.err, Not(HasSubstr("problem")));
}

}  // namespace

namespace {

using namespace mimic_run_test;

// An undefined ${name} is reported once, not again as an unknown element or reference.
TEST(ValidateEcho, UndefinedParameterIsReportedOnce) {
  const fs::path dir = temp_dir("echo");
  write(dir / "p.yaml", R"(pipeline:
  - element: videotestsrc
  - element: ${sink}
branches:
  - from: ${tee}
    chain: [{element: fakesink}]
)");
  const Result r = mimic({"validate", "p.yaml"}, dir);
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(r.err,
            "p.yaml:3:14: undefined parameter 'sink'\n"
            "p.yaml:5:11: undefined parameter 'tee'\n"
            "mimic: p.yaml: 2 problems, pipeline not valid\n");
}

}  // namespace

namespace {

using namespace mimic_run_test;
using ::testing::ElementsAre;

TEST(ValidateLaunch, UnlinkedSourceInLaunch) {
  const fs::path dir = temp_dir("launch-unlinked");
  write(dir / "p.yaml", "launch: videotestsrc ! fakesink audiotestsrc\n");
  const Result r = mimic({"validate", "p.yaml"}, dir);
  EXPECT_EQ(r.code, 2);
  EXPECT_THAT(lines(r.err),
              ElementsAre("p.yaml:1:9: the output of 'audiotestsrc0' (pad 'src') is not linked",
                          "mimic: p.yaml: 1 problem, pipeline not valid"));
}

}  // namespace
