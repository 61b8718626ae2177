// MSR Action3D 2D skeletons (Li, Zhang & Liu, CVPR workshops 2010): a synthetic file with every
// glitch the dataset's README lists, and the real data when it is present.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <set>

#include "base/error.hpp"
#include "core/marker_csv.hpp"
#include "core/msr_action3d.hpp"

using namespace mimic;

namespace {

const std::string kDataDir = std::string(MIMIC_SHARED_DIR) + "/data/msr-action3d-2d";

// One joint line in the dataset's printf "%e" style.
std::string joint(double u, double v, double d, double c) {
  char buf[128];
  std::snprintf(buf, sizeof buf, "  %.7e  %.7e  %.7e  %.7e\r\n", u, v, d, c);
  return buf;
}

std::string error_of(const std::string& text) {
  try {
    msr::parse_skeleton(text, "s.txt", std::nullopt);
  } catch (const ParseError& e) {
    return e.what();
  }
  return "no error";
}

}  // namespace

TEST(IoMsr, LayoutNamesBonesAndActions) {
  const Layout& l = msr::layout();
  ASSERT_EQ(l.size(), 20u);
  EXPECT_EQ(l.dims(), 2);
  EXPECT_EQ(l.names()[0], "l_shoulder");
  EXPECT_EQ(l.names()[2], "neck");
  EXPECT_EQ(l.names()[6], "hip_c");
  EXPECT_EQ(l.names()[12], "r_hand");
  EXPECT_EQ(l.names()[19], "head");
  ASSERT_EQ(l.bones().size(), 19u);
  EXPECT_EQ(l.bones_string().substr(0, 36), "head-neck,l_shoulder-neck,r_shoulder");
  EXPECT_EQ(msr::layout(3).dims(), 3);
  EXPECT_THROW(msr::layout(4), Error);
  EXPECT_EQ(msr::action_label(1), "high_arm_wave");
  EXPECT_EQ(msr::action_label(12), "side_boxing");
  EXPECT_EQ(msr::action_label(20), "pick_up_and_throw");
  EXPECT_EQ(msr::action_title(20), "pick up & throw");
  EXPECT_EQ(msr::action_of_label("tennis_serve"), 18);
  EXPECT_EQ(msr::action_of_label("nope"), std::nullopt);
  EXPECT_THROW(msr::action_label(0), Error);
  for (int a = 1; a <= 20; ++a) EXPECT_TRUE(valid_marker_label(msr::action_label(a)));
  EXPECT_EQ(msr::action_subset(2)[0], 1);
  EXPECT_EQ(msr::action_subset(3).size(), 8u);
  EXPECT_THROW(msr::action_subset(4), Error);
  EXPECT_TRUE(msr::is_train_subject(9));
  EXPECT_FALSE(msr::is_train_subject(10));
}

TEST(IoMsr, FileNames) {
  auto id = msr::parse_file_name("/x/y/a07_s10_e03_skeleton.txt");
  ASSERT_TRUE(id);
  EXPECT_EQ(*id, (msr::SequenceId{7, 10, 3}));
  EXPECT_EQ(id->stem(), "a07_s10_e03");
  EXPECT_FALSE(msr::parse_file_name("a21_s01_e01_skeleton.txt"));
  EXPECT_FALSE(msr::parse_file_name("a01_s00_e01_skeleton.txt"));
  EXPECT_FALSE(msr::parse_file_name("a01_s01_e01_skeleton.csv"));
  EXPECT_FALSE(msr::parse_file_name("a1_s01_e01_skeleton.txt"));
  EXPECT_FALSE(msr::parse_file_name("README.txt"));
}

TEST(IoMsr, SyntheticFileWithEveryGlitch) {
  // Two frames: frame 0 has joint 3 untracked (u = v = 0) and joint 5 overflowed (v = 2.14748e9);
  // frame 1 has joint 9 far left of the image and joint 20 below it but within the slack.
  std::string text;
  for (int f = 0; f < 2; ++f)
    for (int j = 1; j <= 20; ++j) {
      double u = 100 + j, v = 50 + 5 * j + f, d = 600, c = j % 2 ? 1.0 : 0.25;
      if (f == 0 && j == 3) u = v = 0;
      if (f == 0 && j == 5) v = 2.14748e9;
      if (f == 1 && j == 9) u = -400;
      if (f == 1 && j == 20) v = 383;
      text += joint(u, v, d, c);
    }
  const msr::SequenceId id{1, 2, 3};
  msr::SkeletonFile s = msr::parse_skeleton(text, "s.txt", id);
  EXPECT_EQ(s.stats.frames, 2u);
  EXPECT_EQ(s.stats.untracked, 1u);
  EXPECT_EQ(s.stats.out_of_frame, 2u);
  EXPECT_EQ(s.stats.markers_missing, 3u);
  EXPECT_FALSE(s.stats.all_zero);
  const MarkerFile& m = s.file;
  ASSERT_EQ(m.frames.size(), 2u);
  EXPECT_EQ(m.header.fps, 15.0);
  EXPECT_EQ(m.header.frames, 2u);
  EXPECT_EQ(m.header.get("action_name"), std::optional<std::string>("high_arm_wave"));
  EXPECT_EQ(m.header.get("sequence"), std::optional<std::string>("a01_s02_e03"));
  EXPECT_EQ(m.header.get("subject"), std::optional<std::string>("2"));
  EXPECT_EQ(m.header.get("repetition"), std::optional<std::string>("3"));
  EXPECT_EQ(m.header.get("glitch"), std::nullopt);
  EXPECT_EQ(m.frames[0].label, "high_arm_wave");
  EXPECT_EQ(m.frames[1].time, 1.0 / 15.0);
  EXPECT_FALSE(m.frames[0].markers[2].visible);
  EXPECT_FALSE(m.frames[0].markers[4].visible);
  EXPECT_FALSE(m.frames[1].markers[8].visible);
  EXPECT_TRUE(m.frames[1].markers[19].visible);
  EXPECT_EQ(m.frames[1].markers[19].p[1], 383.0);
  EXPECT_EQ(m.frames[0].markers[0].p[0], 101.0);
  EXPECT_EQ(m.frames[0].markers[1].confidence, 0.25);
  EXPECT_EQ(m.frames[0].missing() + m.frames[1].missing(), 3u);
  // Written and read back as a marker file.
  MarkerFile back = parse_marker_csv(marker_csv(m), "m.csv");
  EXPECT_EQ(back.header, m.header);
  EXPECT_EQ(back.frames[1].markers[19].p[1], 383.0);
  // With depth as the third coordinate.
  msr::SkeletonFile s3 = msr::parse_skeleton(text, "s.txt", id, 3);
  EXPECT_EQ(s3.file.header.layout.dims(), 3);
  EXPECT_EQ(s3.file.frames[0].markers[0].p[2], 600.0);

  // All zeros: flagged, every marker missing.
  std::string zeros;
  for (int j = 0; j < 40; ++j) zeros += joint(0, 0, 0, 0);
  msr::SkeletonFile z = msr::parse_skeleton(zeros, "z.txt", msr::SequenceId{13, 9, 2});
  EXPECT_TRUE(z.stats.all_zero);
  EXPECT_EQ(z.stats.frames, 2u);
  EXPECT_EQ(z.stats.untracked, 40u);
  EXPECT_EQ(z.file.header.get("glitch"), std::optional<std::string>("all-zero"));
  EXPECT_EQ(z.file.frames[1].missing(), 20u);
  EXPECT_NO_THROW(parse_marker_csv(marker_csv(z.file), "z.csv"));
}

TEST(IoMsr, RefusesMalformedSkeletonFiles) {
  const std::string frame = [] {
    std::string t;
    for (int j = 0; j < 20; ++j) t += joint(1, 2, 3, 1);
    return t;
  }();
  EXPECT_EQ(error_of(""), "s.txt:1:1: empty skeleton file");
  EXPECT_EQ(error_of(frame + joint(1, 2, 3, 1)),
            "s.txt:22:1: the file ends after 21 lines; expected a multiple of 20 (one line per "
            "joint, 20 per frame)");
  EXPECT_EQ(error_of(frame + "  1 2 3\n"),
            "s.txt:21:8: expected 4 numbers 'u v d c', found 3; missing c (confidence)");
  EXPECT_EQ(error_of(frame + "  1 2 3 1 5\n"),
            "s.txt:21:11: expected 4 numbers 'u v d c', found more");
  EXPECT_EQ(error_of(frame + "  1 x 3 1\n"),
            "s.txt:21:5: expected a finite number for v (pixel row), found 'x'");
  EXPECT_EQ(error_of(frame + "  1 inf 3 1\n"),
            "s.txt:21:5: expected a finite number for v (pixel row), found 'inf'");
  EXPECT_EQ(error_of(frame + "  1 2 3 1.5\n"), "s.txt:21:9: confidence 1.5 is outside [0, 1]");
  EXPECT_EQ(error_of(frame + "  1 2 -3 1\n"), "s.txt:21:7: depth -3 is outside [0, 1e5]");
  EXPECT_EQ(error_of(std::string("\x89PNG\r\n\x1a\n", 8)),
            "s.txt:1:1: expected a finite number for u (pixel column), found '\\x89PNG'");
}

TEST(IoMsr, RealDataset) {
  if (!std::filesystem::exists(kDataDir + "/README.txt"))
    GTEST_SKIP() << "MSR Action3D 2D skeletons not found at " << kDataDir;
  std::vector<msr::DatasetEntry> all = msr::list_dataset(kDataDir);
  ASSERT_EQ(all.size(), 567u);
  std::size_t frames = 0, untracked = 0, out_of_frame = 0, in_list = 0;
  std::vector<std::string> all_zero;
  std::set<int> subjects;
  for (const msr::DatasetEntry& e : all) {
    msr::SkeletonFile s = msr::read_skeleton_file(e.path);
    frames += s.stats.frames;
    untracked += s.stats.untracked;
    out_of_frame += s.stats.out_of_frame;
    in_list += e.in_cvpr12_list;
    if (s.stats.all_zero) all_zero.push_back(e.id.stem());
    if (e.id.action == 1) subjects.insert(e.id.subject);
    ASSERT_EQ(s.file.frames.size(), s.stats.frames);
    EXPECT_GE(s.stats.frames, 13u);
    EXPECT_LE(s.stats.frames, 255u);
  }
  // The README's numbers: 22797 frames, 8640 rows with u = v = 0, 85 overflowed v values,
  // a13_s09_e02 all zeros, s04 absent for a01. The CVPR'12 list holds 557 ids (567 minus the 10
  // the README names; the README's "556" miscounts its last line, which has no newline).
  EXPECT_EQ(frames, 22797u);
  EXPECT_EQ(untracked, 8640u);
  EXPECT_EQ(out_of_frame, 85u);
  EXPECT_EQ(all_zero, std::vector<std::string>{"a13_s09_e02"});
  EXPECT_EQ(in_list, 557u);
  EXPECT_EQ(subjects.count(4), 0u);
  EXPECT_EQ(subjects.size(), 9u);
  EXPECT_THROW(msr::list_dataset(kDataDir + "/no-such-folder"), Error);
}

// The imported layout's rest pose (mimic import msr-action3d): per sequence its first frame with
// every joint tracked, mirrored to a camera's view, hip centre at x 0, lower foot at y 0, in units
// of the foot-to-head height; the median over the sequences.
TEST(IoMsr, RestPoseFromTheFirstFullyTrackedFrames) {
  // Joint k < 19 at u = 100 + shift + size * (k % 3), v = 50 + size * k; the head (19) at
  // v = 50 - size. So the hip centre (6) is at u = 100 + shift, the lower foot is r_foot (18),
  // the height 19 size.
  auto sequence = [](double shift, double size) {
    MarkerFile f;
    f.header.layout = msr::layout();
    Frame partial(msr::kJoints);  // a joint untracked: skipped
    for (std::size_t k = 1; k < msr::kJoints; ++k) partial.markers[k] = Marker::at(1, 1);
    f.frames.push_back(partial);
    Frame full(msr::kJoints);
    for (std::size_t k = 0; k < msr::kJoints; ++k)
      full.markers[k] = Marker::at(100 + shift + size * double(k % 3),
                                   k == 19 ? 50 - size : 50 + size * double(k));
    f.frames.push_back(full);
    return f;
  };
  msr::RestPoseFinder finder;
  EXPECT_TRUE(finder.pose().empty());
  MarkerFile no_height = sequence(0, 1);
  for (Marker& m : no_height.frames[1].markers) m.p[1] = 7;  // head at the feet's level
  finder.add(no_height);
  MarkerFile other;  // another layout: nothing
  other.header.layout = Layout({"a", "b"}, 2, {});
  other.frames.push_back(Frame(2));
  other.frames[0].markers = {Marker::at(0, 0), Marker::at(0, 9)};
  finder.add(other);
  EXPECT_EQ(finder.sequences(), 0u);
  for (double shift : {0.0, 30.0, -12.5}) finder.add(sequence(shift, 2));
  finder.add(sequence(5, 4));  // a figure twice the size: the same pose
  ASSERT_EQ(finder.sequences(), 4u);
  const RestPose rest = finder.pose();
  ASSERT_EQ(rest.size(), msr::kJoints);
  for (std::size_t k = 0; k < msr::kJoints; ++k) {
    // Mirrored: larger u is smaller x.
    EXPECT_NEAR(rest[k][0], -double(k % 3) / 19, 5e-4) << k;
    EXPECT_NEAR(rest[k][1], k == 19 ? -1.0 : (double(k) - 18) / 19, 5e-4) << k;
  }
}

// The real dataset's rest pose against the world: the subject's left at larger x (facing the
// camera; the dataset's right at larger u, its images mirrored), and the joints' heights above
// the foot as the usual anthropometric fractions of the standing height give them (D. A. Winter,
// "Biomechanics and Motor Control of Human Movement", after Drillis and Contini: shoulder 0.818,
// elbow 0.630, wrist 0.485, knee 0.285), as ratios to the shoulder's height.
TEST(IoMsr, RealDatasetRestPoseIsAStandingFigureFacingTheCamera) {
  if (!std::filesystem::exists(kDataDir + "/README.txt"))
    GTEST_SKIP() << "MSR Action3D 2D skeletons not found at " << kDataDir;
  msr::RestPoseFinder finder;
  for (const msr::DatasetEntry& e : msr::list_dataset(kDataDir))
    finder.add(msr::read_skeleton_file(e.path).file);
  EXPECT_GE(finder.sequences(), 500u);
  const RestPose rest = finder.pose();
  ASSERT_EQ(rest.size(), msr::kJoints);
  const Layout& l = msr::layout();
  auto at = [&](const char* name) { return rest[*l.index_of(name)]; };
  for (const char* part : {"shoulder", "hip", "elbow", "wrist", "hand", "knee", "ankle", "foot"})
    EXPECT_GT(at(("l_" + std::string(part)).c_str())[0], at(("r_" + std::string(part)).c_str())[0])
        << part;
  EXPECT_DOUBLE_EQ(at("head")[1], -1);
  const double shoulder = -0.5 * (at("l_shoulder")[1] + at("r_shoulder")[1]);
  for (const auto& [part, winter] :
       {std::pair{"elbow", 0.630}, std::pair{"wrist", 0.485}, std::pair{"knee", 0.285}}) {
    const double h = -0.5 * (at(("l_" + std::string(part)).c_str())[1] +
                             at(("r_" + std::string(part)).c_str())[1]);
    EXPECT_NEAR(h / shoulder, winter / 0.818, 0.05) << part;
  }
}
