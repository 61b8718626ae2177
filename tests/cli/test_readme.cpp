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
#include <map>
#include <nlohmann/json.hpp>
#include <regex>
#include <string>
#include <vector>

#include "core/marker_profile.hpp"
#include "run_test_util.hpp"
#include "tests/base/comma_locale.hpp"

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
  // The studio's deadlines in bash(), in seconds: to print its URL (GStreamer's start and the
  // plugin: a fraction of a second in Release, seconds under AddressSanitizer on a busy machine),
  // and to stop once Ctrl-C'ed (it interrupts the video's indexing and joins it).
  static constexpr int kStudioStart = 60, kStudioStop = 20;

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
        // A server: it must come up and say where; then it is stopped as a user would (Ctrl-C),
        // only once it has said so (its start takes seconds under a sanitizer). Each wait has a
        // deadline that fails with what the studio said, so a studio that does not start or does
        // not stop fails here by name, not by the block's timeout.
        script +=
            c +
            " >studio.out 2>&1 &\npid=$!\nSECONDS=0\n"
            "until grep -q 'open http' studio.out; do\n"
            "  if ! kill -0 $pid 2>/dev/null || ((SECONDS > " +
            std::to_string(kStudioStart) +
            ")); then\n"
            "    echo \"mimic studio printed no URL in $SECONDS s:\" >&2; cat studio.out >&2\n"
            "    kill -KILL $pid 2>/dev/null || true; exit 1\n  fi\n  sleep 0.1\ndone\n"
            "kill -INT $pid\nSECONDS=0\n"
            "while kill -0 $pid 2>/dev/null; do\n"
            "  if ((SECONDS > " +
            std::to_string(kStudioStop) +
            ")); then\n"
            "    echo \"mimic studio did not stop within $SECONDS s of SIGINT:\" >&2\n"
            "    cat studio.out >&2; kill -KILL $pid; exit 1\n  fi\n  sleep 0.1\ndone\n"
            "rc=0; wait $pid || rc=$?\ncat studio.out >&2\n"
            "echo \"mimic studio exit status $rc\" >&2\n";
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

  // The classes of a model and how many sequences each learned (mimic model show --json).
  std::map<std::string, double> classes_of(const std::string& model) {
    const Result r = bash({"mimic model show " + model + " --json model.json"}, 30);
    EXPECT_EQ(r.code, 0) << r.err;
    std::map<std::string, double> out;
    if (r.code != 0) return out;
    const nlohmann::json info = nlohmann::json::parse(slurp(dir_ / "model.json"));
    for (const auto& c : info.at("classes")) out[c.at("label")] = c.at("n").get<double>();
    return out;
  }

  // The behaviours of a ranges file (start,end,label) and how many ranges each has, the rest
  // between them left out.
  std::map<std::string, double> behaviours_in(const std::string& ranges) {
    std::map<std::string, double> out;
    for (const std::string& l : lines(slurp(dir_ / ranges))) {
      if (l.empty() || l[0] == '#' || l == "start,end,label") continue;
      const std::string label = l.substr(l.rfind(',') + 1);
      if (label != "rest") out[label] += 1;
    }
    return out;
  }

  // A servo log (servosink device=log: time,channel,target,raw) against the robot profile it was
  // written for: every target inside its joint's limits (degrees from the profile's calibration:
  // device = offset + scale * direction * angle), only the profile's channels; returns how far
  // each channel went from its centre (the offset).
  std::map<int, double> check_servo_log(const std::string& log, const std::string& profile) {
    struct Joint {
      double lo = 0, hi = 0, centre = 0;
    };
    std::map<int, Joint> joints;
    int channel = -1;
    double scale = 1, offset = 0, direction = 1;
    const std::regex num("(-?[0-9.]+)");
    const auto field = [&](const std::string& l, const std::string& key) {
      const std::size_t at = l.find(key + ": ");
      std::smatch m;
      const std::string rest = l.substr(at + key.size() + 2);
      return std::regex_search(rest, m, num) ? std::stod(m[1]) : 0.0;
    };
    for (const std::string& l : lines(slurp(fs::path(MIMIC_SOURCE_DIR) / profile))) {
      if (l.find("    channel: ") == 0) channel = int(field(l, "channel"));
      if (l.find("calibration: {") != std::string::npos) {
        scale = field(l, "scale");
        offset = field(l, "offset");
        direction = field(l, "direction");
      }
      if (l.find("limits: {") != std::string::npos && channel >= 0) {
        const double a = offset + scale * direction * field(l, "min");
        const double b = offset + scale * direction * field(l, "max");
        joints[channel] = {std::min(a, b), std::max(a, b), offset};
        channel = -1;
      }
    }
    EXPECT_EQ(joints.size(), 10u) << profile << ": the KHR-1's ten joints";
    std::map<int, double> reach;
    std::size_t rows = 0;
    for (const std::string& l : lines(slurp(dir_ / log))) {
      if (l == "time,channel,target,raw" || l.empty() || l[0] == ',') continue;  // safety rows
      // time,channel,target,raw: the raw bytes are hex pairs with spaces, so three commas.
      EXPECT_EQ(std::count(l.begin(), l.end(), ','), 3) << log << ": " << l;
      const std::size_t c1 = l.find(','), c2 = l.find(',', c1 + 1), c3 = l.find(',', c2 + 1);
      const int ch = std::stoi(l.substr(c1 + 1, c2 - c1 - 1));
      const double target = std::stod(l.substr(c2 + 1, c3 - c2 - 1));
      ++rows;
      const auto j = joints.find(ch);
      if (j == joints.end()) {
        ADD_FAILURE() << log << ": channel " << ch << " is not in " << profile;
        continue;
      }
      EXPECT_GE(target, j->second.lo) << log << ": " << l;
      EXPECT_LE(target, j->second.hi) << log << ": " << l;
      reach[ch] = std::max(reach[ch], std::abs(target - j->second.centre));
    }
    EXPECT_GT(rows, 0u) << log;
    return reach;
  }

  // The labels of a marker CSV's frames in the order they come, each run once, rest left out.
  std::vector<std::string> performed_in(const std::string& csv) {
    std::vector<std::string> out;
    for (const std::string& l : lines(slurp(dir_ / csv))) {
      if (l.empty() || l[0] == '#' || l.rfind("time,", 0) == 0) continue;
      const std::size_t c1 = l.find(','), c2 = l.find(',', c1 + 1);
      const std::string label = l.substr(c1 + 1, c2 - c1 - 1);
      if (!label.empty() && label != "rest" && (out.empty() || out.back() != label))
        out.push_back(label);
    }
    return out;
  }

  std::string tail(const std::string& s) const {
    return s.substr(s.size() > 4000 ? s.size() - 4000 : 0);
  }

  // What the gst-launch block's comments say each command does, against what humanoidsrc
  // performed and the robot's profile: "one round of M1..M6" recorded; the model learned one
  // sequence of each; the replay kept every servo inside the KHR-1's limits, and the arms and legs
  // moved (M1-M3 raise the hands, M4-M6 the legs: shoulders and hips turn far from their centres).
  // The files are read here in the "C" locale (and the model by `mimic model show`).
  void check_tour_outputs() {
    const std::vector<std::string> round{"M1", "M2", "M3", "M4", "M5", "M6"};
    EXPECT_EQ(performed_in("out/tour.csv"), round);
    const std::map<std::string, double> one_each{{"M1", 1}, {"M2", 1}, {"M3", 1},
                                                 {"M4", 1}, {"M5", 1}, {"M6", 1}};
    EXPECT_EQ(classes_of("out/tour.mimic"), one_each);
    std::map<int, double> reach =
        check_servo_log("out/tour-servo.csv", "pipelines/profiles/khr1-rcb1.yaml");
    for (int shoulder : {1, 4}) EXPECT_GE(reach[shoulder], 45) << "channel " << shoulder;
    for (int hip : {13, 19}) EXPECT_GE(reach[hip], 20) << "channel " << hip;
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
  const Result r = bash(block_with("mimic studio"), kStudioStart + kStudioStop + 20);
  EXPECT_EQ(r.code, 0) << tail(r.err);
  EXPECT_THAT(r.err, HasSubstr("mimic studio: open http://127.0.0.1:8765/?token="));
  // Ctrl-C stopped it, and it ended well.
  EXPECT_THAT(r.err, HasSubstr("mimic studio: stopping (SIGINT)"));
  EXPECT_THAT(r.err, HasSubstr("mimic studio exit status 0"));
  const Result t = bash(block_with("model=my-video.mimic"), 120);
  EXPECT_EQ(t.code, 0) << tail(t.err);
  // The model learned the behaviours humanoidsrc performed: one sequence per range of each
  // behaviour in the ranges (made from its ground truth), the rest between them not a class.
  const std::map<std::string, double> performed = behaviours_in("my-video.ranges.csv");
  EXPECT_EQ(performed.size(), 6u) << "humanoidsrc's default round is M1..M6";
  EXPECT_EQ(classes_of("my-video.mimic"), performed);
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
  check_tour_outputs();
}

// The same block where gst-launch-1.0 runs under a German locale (decimal comma), as on many
// users' desktops: gst-launch-1.0 calls setlocale(LC_ALL, ""), so the elements run in it. Before
// base/numbers.hpp, seqbuffer refused its own max-missing ("'0.5' is not a number") and the servo
// log wrote "0,000000" into its time column. The files must be what the C locale writes: checked
// as above, read in the "C" locale.
TEST_F(Readme, GstLaunchBlockUnderAGermanLocale) {
  std::string why;
  const std::string locpath = mimic::test::comma_locale_path(&why);
  if (locpath.empty()) GTEST_SKIP() << why;
  Block commands{"export LOCPATH='" + locpath + "' LC_ALL=" + mimic::test::kCommaLocale,
                 "locale decimal_point >locale.txt"};
  for (const std::string& c : block_with("gst-inspect-1.0 mimic")) commands.push_back(c);
  const Result r = bash(commands, 150, /*prelude=*/false);
  EXPECT_EQ(r.code, 0) << tail(r.err);
  ASSERT_EQ(slurp(dir_ / "locale.txt"), ",\n")
      << "the block did not run under " << mimic::test::kCommaLocale;
  check_tour_outputs();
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
  EXPECT_TRUE(fs::exists(dir_ / "out/synthesise.mp4"));
  // The synthesis plays the blend the pipeline asks for (blend: M2+M5) and behaviours it learned.
  const std::vector<std::string> played = performed_in("out/synthesise.csv");
  EXPECT_THAT(played, ::testing::Contains("M2+M5"));
  // The robot dry run: inside the profile's limits.
  check_servo_log("out/tour-servo.csv", "pipelines/profiles/khr1-rcb1.yaml");
}

TEST_F(Readme, YourOwnVideoBlock) {
  video("take1", "repetitions=2 seed=3 duration=2.0 rest-frames=15", "take1.ranges");
  video("take2", "behaviours=random repetitions=1 seed=11 duration=2.0 rest-frames=15",
        "take2.ranges");
  const Result r = bash(block_with("classify-video.yaml"), 150);
  EXPECT_EQ(r.code, 0) << tail(r.err);
  // The model learned what take1's ranges (humanoidsrc's truth) say was performed: two rounds.
  const std::map<std::string, double> learned = classes_of("out/mine.mimic");
  EXPECT_EQ(learned, behaviours_in("take1.ranges"));
  // The decisions CSV as the README's comment says, each a class the model knows (or unknown).
  const std::vector<std::string> decisions = lines(slurp(dir_ / "out/classify-video.csv"));
  ASSERT_GE(decisions.size(), 2u);
  EXPECT_EQ(decisions[0], "start,end,label,distance,margin,unknown");
  for (std::size_t i = 1; i < decisions.size(); ++i) {
    const std::string& d = decisions[i];
    const std::size_t c2 = d.find(',', d.find(',') + 1);
    const std::string label = d.substr(c2 + 1, d.find(',', c2 + 1) - c2 - 1);
    EXPECT_TRUE(learned.count(label) || label.empty()) << d;
  }
  EXPECT_TRUE(fs::exists(dir_ / "out/classify-video.mp4"));
  EXPECT_THAT(r.out, HasSubstr("decisions: "));
}

}  // namespace
