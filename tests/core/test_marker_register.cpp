// Registration from a clip (core/marker_register.hpp, `mimic markers suggest CLIP --layout`):
// the markers found and only those, named as the figure's truth names them, the bones carried,
// hue groups split where the markers are, and markertrack tracking with the profile unedited.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <opencv2/imgproc.hpp>
#include <string_view>

#include "base/error.hpp"
#include "core/capture_scene.hpp"
#include "core/capture_score.hpp"
#include "core/humanoid.hpp"
#include "core/layout_file.hpp"
#include "core/marker_detect.hpp"
#include "core/marker_register.hpp"

using namespace mimic;

namespace {

// The humanoid figure raising both arms (its legs stay still) among still stray blobs in marker
// colours: the clip, and the truth of every frame.
struct HumanoidClip {
  std::vector<cv::Mat> frames;
  std::vector<Frame> truth;
};
HumanoidClip humanoid_clip(std::size_t n, int clutter, const char* behaviour = "M3") {
  humanoid::SceneOptions scene;
  scene.noise = 2;
  scene.clutter = clutter;
  scene.seed = 5;
  humanoid::PerformerOptions perf;
  perf.behaviours = {behaviour};
  perf.rest_frames = 5;
  perf.variation = 0;
  humanoid::Renderer r(scene);
  humanoid::Performer p(perf, humanoid::Body::standard(scene.width, scene.height));
  HumanoidClip c;
  for (std::size_t i = 0; i < n; ++i) {
    auto st = p.next();
    if (!st) break;
    cv::Mat m;
    c.truth.push_back(r.render(st->body, st->pose, st->occluder, st->frame, m));
    c.frames.push_back(m);
  }
  return c;
}

// Markers whose first sighting lies on the truth of the marker of the same name.
int named_right(const Registration& reg, const Layout& layout, const std::vector<Frame>& truth) {
  int right = 0;
  for (std::size_t k : reg.kept) {
    const ClipTrack& t = reg.tracks[k];
    const auto li = layout.index_of(t.name);
    if (!li) continue;
    const Marker& m = truth[t.first].markers[*li];
    if (m.visible && std::hypot(t.x0 - m.p[0], t.y0 - m.p[1]) < 3) ++right;
  }
  return right;
}

// The kept track the naming gave `name` (each layout name is given to one track at most), or
// nullptr.
const ClipTrack* kept_named(const Registration& reg, std::string_view name) {
  for (std::size_t k : reg.kept)
    if (reg.tracks[k].name == name) return &reg.tracks[k];
  return nullptr;
}

// The capture benchmark's MSR Action3D folder, or "" when it is absent.
constexpr const char* kNoMsr =
    "MSR Action3D 2D skeletons not found beside the checkout (the capture benchmark draws their "
    "motion)";
std::string msr_dir() {
  const std::string dir = std::string(MIMIC_SHARED_DIR) + "/data/msr-action3d-2d";
  return std::filesystem::exists(dir + "/a10_s01_e01_skeleton.txt") ? dir : "";
}
// One development take per MSR training subject (1, 3, 5, 7, 9), no conditions.
std::vector<capture::TakeSpec> dev_takes(const std::string& dir) {
  return capture::benchmark_takes(dir, capture::Split::Development, 1, capture::Conditions::none());
}

// The suit's layout file (pipelines/profiles/body13.layout.yaml: names, bones, rest pose).
LayoutFile body13() {
  return read_layout_with_rest(std::string(MIMIC_SOURCE_DIR) +
                               "/pipelines/profiles/body13.layout.yaml");
}
// Development take `index` under `conditions`, registered from its first 60 frames with the suit's
// layout file, and those frames' truth.
struct Registered {
  std::string take;
  std::vector<Frame> truth;
  std::vector<capture::FrameTruth> marks;  // the same frames' truth with hidden markers' places
  Registration reg;
};
Registered register_dev_take(const std::string& dir, std::size_t index, const char* conditions,
                             int per_subject = 1) {
  capture::TakeSpec s = capture::benchmark_takes(dir, capture::Split::Development, per_subject,
                                                 capture::Conditions::none())
                            .at(index);
  s.conditions = capture::Conditions::parse(conditions);
  s.max_frames = 60;
  const capture::Take take(s, dir);
  std::vector<cv::Mat> clip(take.frames());
  Registered r;
  r.take = s.name();
  for (std::size_t i = 0; i < clip.size(); ++i) {
    r.marks.push_back(take.render(i, clip[i]));
    r.truth.push_back(r.marks.back().frame());
  }
  const LayoutFile lf = body13();
  r.reg = register_markers(clip, &lf.layout, 0, {}, lf.rest);
  return r;
}

}  // namespace

TEST(TrackRegister, HumanoidClipIsNamedByTheLayoutsBones) {
  const HumanoidClip clip = humanoid_clip(60, 8);
  const Layout& layout = humanoid::layout();
  const Registration reg = register_markers(clip.frames, &layout, 0);
  EXPECT_TRUE(reg.missing.empty());
  EXPECT_FALSE(reg.search_exhausted);
  ASSERT_EQ(reg.profile.markers.size(), layout.size());
  EXPECT_EQ(named_right(reg, layout, clip.truth), int(layout.size()));
  // The profile carries the layout (names and bones) as it is.
  EXPECT_EQ(reg.profile.layout(), layout);
  // 11 colours 360/11 degrees apart: 11 windows, none overlapping.
  EXPECT_EQ(reg.colours, 11);
  EXPECT_TRUE(window_overlaps(reg.profile.markers).empty());
  // Each window holds its marker's true hue.
  for (std::size_t k = 0; k < layout.size(); ++k) {
    const auto& spec = humanoid::kMarkers[k];
    double h, s, v;
    rgb_to_hsv(spec.bgr[2], spec.bgr[1], spec.bgr[0], h, s, v);
    EXPECT_TRUE(reg.profile.markers[k].hsv.contains(h, s, v)) << spec.name;
  }
  // The still clutter is not a marker: only 11 of the tracks are kept.
  EXPECT_GT(reg.tracks.size(), layout.size());
}

TEST(TrackRegister, HumanoidProfileTracksAsIs) {
  const HumanoidClip clip = humanoid_clip(150, 8);
  const std::vector<cv::Mat> first(clip.frames.begin(), clip.frames.begin() + 60);
  const Registration reg = register_markers(first, &humanoid::layout(), 0);
  ASSERT_EQ(reg.profile.markers.size(), humanoid::kMarkerCount);
  // Through the YAML a user gets, unedited.
  MarkerDetector det(MarkerProfile::parse(reg.profile.to_yaml(), "suggested.yaml"));
  long visible = 0, found = 0, wrong = 0;
  for (std::size_t i = 0; i < clip.frames.size(); ++i) {
    const cv::Mat& m = clip.frames[i];
    const auto& res =
        det.detect(packed_view(PixelFormat::BGR, m.data, m.cols, m.rows, int(m.step)));
    for (std::size_t k = 0; k < res.size(); ++k) {
      const Marker& t = clip.truth[i].markers[k];
      if (!t.visible) continue;
      ++visible;
      if (!res[k].visible) continue;
      ++found;
      if (std::hypot(res[k].x - t.p[0], res[k].y - t.p[1]) > 3) ++wrong;
    }
  }
  std::printf("suggested profile on the humanoid clip: %ld of %ld found, %ld wrong\n", found,
              visible, wrong);
  EXPECT_GE(double(found), 0.995 * double(visible));
  EXPECT_EQ(wrong, 0);
}

TEST(TrackRegister, MarkerCountKeepsTheMovingBlobs) {
  const HumanoidClip clip = humanoid_clip(60, 8, "M3");
  // Both arms move (4 markers), the rest of the figure stands still among still clutter: with a
  // count of 4 the four arm markers are kept, named top to bottom.
  const Registration reg = register_markers(clip.frames, nullptr, 4);
  ASSERT_EQ(reg.profile.markers.size(), 4u);
  EXPECT_TRUE(reg.profile.bones.empty());
  const Layout& l = humanoid::layout();
  for (std::size_t k : reg.kept) {
    const ClipTrack& t = reg.tracks[k];
    bool arm = false;
    for (const char* n : {"r_elbow", "r_hand", "l_elbow", "l_hand"}) {
      const Marker& m = clip.truth[t.first].markers[*l.index_of(n)];
      arm = arm || std::hypot(t.x0 - m.p[0], t.y0 - m.p[1]) < 3;
    }
    EXPECT_TRUE(arm) << t.name << " at " << t.x0 << ", " << t.y0;
  }
  EXPECT_EQ(reg.profile.markers[0].name, "marker1");
}

TEST(TrackRegister, HueGroupsSplitWhereTheMarkersAre) {
  // Two moving markers 10 degrees apart (hue 40 and 50) and still clutter at 45: two windows,
  // each holding its marker's hue and not the other's.
  std::vector<cv::Mat> frames;
  auto bgr = [](double h) {
    double r, g, b;
    hsv_to_rgb(h, 0.9, 0.9, r, g, b);
    return cv::Scalar(b, g, r);
  };
  for (int t = 0; t < 30; ++t) {
    cv::Mat m(240, 320, CV_8UC3, cv::Scalar(120, 120, 120));
    cv::circle(m, {40, 40}, 6, bgr(45), -1, cv::LINE_AA);
    cv::circle(m, {280, 200}, 6, bgr(45), -1, cv::LINE_AA);
    cv::circle(m, {100 + 2 * t, 120}, 6, bgr(40), -1, cv::LINE_AA);
    cv::circle(m, {130 + 2 * t, 150 - t}, 6, bgr(50), -1, cv::LINE_AA);
    frames.push_back(m);
  }
  const Layout two({"a", "b"}, 2, {{0, 1}});
  const Registration reg = register_markers(frames, &two, 0);
  ASSERT_EQ(reg.profile.markers.size(), 2u);
  EXPECT_EQ(reg.colours, 2);
  const HsvRange &a = reg.profile.markers[0].hsv, &b = reg.profile.markers[1].hsv;
  const bool a40 = a.contains(40, 0.9, 0.9);
  EXPECT_NE(a40, a.contains(50, 0.9, 0.9));
  EXPECT_NE(b.contains(40, 0.9, 0.9), b.contains(50, 0.9, 0.9));
  EXPECT_NE(a40, b.contains(40, 0.9, 0.9));
  EXPECT_TRUE(window_overlaps(reg.profile.markers).empty());
}

TEST(TrackRegister, RefusesWhatItCannotUse) {
  EXPECT_THROW(register_markers({}, nullptr, 0), Error);
  std::vector<cv::Mat> two{cv::Mat(10, 10, CV_8UC3, cv::Scalar(0, 0, 0)),
                           cv::Mat(12, 10, CV_8UC3, cv::Scalar(0, 0, 0))};
  try {
    register_markers(two, nullptr, 0);
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("frame 1"), std::string::npos) << e.what();
  }
  const std::vector<cv::Mat> grey(3, cv::Mat(40, 40, CV_8UC3, cv::Scalar(90, 90, 90)));
  EXPECT_THROW(register_markers(grey, nullptr, 0), Error);
  const HumanoidClip clip = humanoid_clip(10, 0);
  try {
    register_markers(clip.frames, nullptr, 40);
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("40 markers asked for"), std::string::npos) << e.what();
  }
}

// The capture benchmark's takes (MSR Action3D motion drawn unlike humanoidsrc): suggest from the
// first 60 frames with the suit's layout, then markertrack with that profile unedited.
TEST(TrackRegister, CaptureTakeSuggestThenTrack) {
  const std::string dir = msr_dir();
  if (dir.empty()) GTEST_SKIP() << kNoMsr;
  // A development take (MSR training subject 1), no conditions: the clutter-free case.
  const auto specs = dev_takes(dir);
  capture::TakeSpec s = specs.front();
  s.max_frames = 150;
  const capture::Take take(s, dir);
  std::vector<cv::Mat> clip(60);
  std::vector<Frame> truth;
  for (std::size_t i = 0; i < clip.size(); ++i) truth.push_back(take.render(i, clip[i]).frame());
  const Registration reg = register_markers(clip, &capture::layout(), 0);
  EXPECT_EQ(named_right(reg, capture::layout(), truth), int(capture::kMarkerCount));
  EXPECT_EQ(reg.profile.layout(), capture::layout());
  MarkerDetector det(reg.profile);
  capture::Scorer scorer;
  cv::Mat bgr;
  for (std::size_t i = 0; i < take.frames(); ++i) {
    const capture::FrameTruth t = take.render(i, bgr);
    const auto& res =
        det.detect(packed_view(PixelFormat::BGR, bgr.data, bgr.cols, bgr.rows, int(bgr.step)));
    Frame f(res.size());
    for (std::size_t k = 0; k < res.size(); ++k)
      if (res[k].visible) f.markers[k] = Marker::at(res[k].x, res[k].y);
    scorer.frame(t, f);
  }
  const capture::Score sc = scorer.score();
  std::printf("suggest then markertrack, %s: %s\n", s.name().c_str(), sc.summary().c_str());
  EXPECT_GE(sc.found_rate(), 0.995);
  EXPECT_EQ(sc.swaps, 0);
}

// The camera's shift that registration takes out (Registration::camera) against the truth, on a
// development take of the capture benchmark, 16 frames around a bump: a cluttered room with every
// condition (shake, the 60-90 px bump, noise, lighting drift, blur), and a plain room (no still
// blob) with bumps only.
// Phase correlation, used before, was pixels off under shake and tens of pixels off on the
// clutter's stripes; with it every marker of these takes was named wrong.
TEST(TrackRegister, CameraShiftFollowsShakeAndBumps) {
  const std::string dir = msr_dir();
  if (dir.empty()) GTEST_SKIP() << kNoMsr;
  const auto specs = dev_takes(dir);
  // s03's first bump (within its first 90 frames; dropped frames move it), and 8 frames either
  // side of it: shake before and after, the bump between.
  for (const char* cond : {"all", "jumps"}) {
    capture::TakeSpec s = specs.at(1);
    s.conditions = capture::Conditions::parse(cond);
    s.max_frames = 90;
    const capture::Take take(s, dir);
    std::size_t bump = 0;
    for (std::size_t i = 1; i < take.frames() && !bump; ++i)
      if (take.truth(i).bump) bump = i;
    ASSERT_TRUE(bump >= 8 && bump + 8 <= take.frames())
        << cond << ": s03's first 90 frames should hold a bump";
    std::vector<cv::Mat> clip(16);
    std::vector<capture::FrameTruth> truth;
    for (std::size_t i = 0; i < clip.size(); ++i)
      truth.push_back(take.render(bump - 8 + i, clip[i]));
    ASSERT_TRUE(truth[8].bump) << cond;
    ASSERT_GE(
        std::hypot(truth[8].camera_x - truth[7].camera_x, truth[8].camera_y - truth[7].camera_y),
        50)
        << cond;
    // The shift is found before any naming and depends on the figure's marker count only (more
    // still blobs than the figure has markers), so the count of the suit's markers gives the
    // shift a layout gives, without the naming's search (most of the time with the layout).
    const Registration reg = register_markers(clip, nullptr, capture::kMarkerCount);
    ASSERT_EQ(reg.camera.size(), clip.size());
    double sum = 0, worst = 0;
    for (std::size_t i = 0; i < clip.size(); ++i) {
      const double e = std::hypot(reg.camera[i].x - (truth[i].camera_x - truth[0].camera_x),
                                  reg.camera[i].y - (truth[i].camera_y - truth[0].camera_y));
      sum += e, worst = std::max(worst, e);
    }
    const double mean = sum / double(clip.size());
    std::printf("%s: camera shift error mean %.3f px, worst %.3f px\n", cond, mean, worst);
    EXPECT_LE(mean, 0.3) << cond;
    // In the plain room the figure's own motion between frames limits the jump's estimate.
    EXPECT_LE(worst, 2.5) << cond;
  }
}

// Two development takes the first version named wrong, for two causes found there: (s03) the head
// and neck markers sit on skin of a near hue that is saturated enough to join them into one blob
// that is not round, so neither was followed (now: the blob's saturated cores); (s09) the neck and
// a shoulder were named the other way round (now: a marker of neither side joined to two twins
// lies between them). Their clips are still (the figure hardly moves in the first 60 frames), so
// the bones' rigidity tells little. (s03's ankles, crossed in those frames: the next test.)
TEST(TrackRegister, CaptureTakesHeadNeckAndShouldersNamedRight) {
  const std::string dir = msr_dir();
  if (dir.empty()) GTEST_SKIP() << kNoMsr;
  const auto specs = dev_takes(dir);
  const Layout& l = capture::layout();
  for (std::size_t take_index : {1, 4}) {
    capture::TakeSpec s = specs.at(take_index);
    s.max_frames = 60;
    const capture::Take take(s, dir);
    std::vector<cv::Mat> clip(take.frames());
    std::vector<Frame> truth;
    for (std::size_t i = 0; i < clip.size(); ++i) truth.push_back(take.render(i, clip[i]).frame());
    const Registration reg = register_markers(clip, &l, 0);
    for (const char* name : {"head", "neck", "l_shoulder", "r_shoulder"}) {
      const ClipTrack* kt = kept_named(reg, name);
      ASSERT_NE(kt, nullptr) << s.name() << ": " << name << " not kept";
      const ClipTrack& t = *kt;
      const Marker& m = truth[t.first].markers[*l.index_of(name)];
      EXPECT_LT(std::hypot(t.x0 - m.p[0], t.y0 - m.p[1]), 3) << s.name() << ": " << name;
    }
  }
}

// A nearly still clip: DEV s09 (MSR subject 9) with camera noise, whose figure hardly moves in the
// first 60 frames, so the bones' rigidity tells little and, by the bones alone, the markers were
// named shifted along the chains (0 of 13 right). The layout file's rest pose (the suit's,
// pipelines/profiles/body13.layout.yaml: a person standing upright facing the camera) tells up
// from down and one chain from another: every marker is named as the truth names it.
TEST(TrackRegister, AStillCaptureTakeIsNamedRightByTheRestPose) {
  const std::string dir = msr_dir();
  if (dir.empty()) GTEST_SKIP() << kNoMsr;
  ASSERT_EQ(body13().layout, capture::layout());
  const Registered r = register_dev_take(dir, 4, "noise");
  EXPECT_TRUE(r.reg.missing.empty());
  EXPECT_EQ(named_right(r.reg, capture::layout(), r.truth), int(capture::kMarkerCount)) << r.take;
  EXPECT_EQ(r.reg.profile.layout(), capture::layout());
}

// A figure standing with its shins crossed: DEV s03 (MSR subject 3, "two hand wave") has its left
// ankle beside the right knee and its right ankle beside the left knee through the whole clip (the
// shins drawn crossing). The bones' lengths, the side each marker is on and the rest pose all put
// the ankles the other way round; the shins between the knees and the ankles do not. Named as the
// benchmark's truth names them, also with the body hiding markers and camera noise.
TEST(TrackRegister, CrossedShinsAreNamedByTheLimbsBetweenTheMarkers) {
  const std::string dir = msr_dir();
  if (dir.empty()) GTEST_SKIP() << kNoMsr;
  const Layout& l = capture::layout();
  const std::size_t la = *l.index_of("l_ankle"), ra = *l.index_of("r_ankle"),
                    lk = *l.index_of("l_knee"), rk = *l.index_of("r_knee");
  for (const char* cond : {"none", "occlusion+noise"}) {
    const Registered r = register_dev_take(dir, 1, cond);
    // The premise: crossed in every frame the four are seen (facing the camera, the left knee at
    // larger x than the right one, the left ankle at smaller x than the right one).
    for (const Frame& f : r.truth) {
      const auto& m = f.markers;
      if (!m[la].visible || !m[ra].visible || !m[lk].visible || !m[rk].visible) continue;
      ASSERT_GT(m[lk].p[0], m[rk].p[0]) << r.take;
      ASSERT_LT(m[la].p[0], m[ra].p[0]) << r.take;
    }
    EXPECT_EQ(named_right(r.reg, l, r.truth), int(capture::kMarkerCount)) << r.take << " " << cond;
    for (const char* name : {"l_ankle", "r_ankle"}) {
      const ClipTrack* kt = kept_named(r.reg, name);
      ASSERT_NE(kt, nullptr) << r.take << ": " << name << " not kept";
      const ClipTrack& t = *kt;
      const Marker& m = r.truth[t.first].markers[*l.index_of(name)];
      EXPECT_LT(std::hypot(t.x0 - m.p[0], t.y0 - m.p[1]), 3)
          << r.take << " " << cond << ": " << name;
    }
  }
}

// The humanoid figure with its rest pose (what `--layout humanoid` uses: standing, limbs
// hanging), also when seen from behind (mirrored frames, `--mirror`).
TEST(TrackRegister, HumanoidClipIsNamedWithItsRestPoseAlsoMirrored) {
  const HumanoidClip clip = humanoid_clip(60, 8);
  const Layout& layout = humanoid::layout();
  RestPose rest;
  for (const cv::Point2d& p :
       humanoid::pose_skeleton(humanoid::Body::standard(640, 480), {}).markers)
    rest.push_back({p.x, p.y});
  EXPECT_EQ(named_right(register_markers(clip.frames, &layout, 0, {}, rest), layout, clip.truth),
            int(layout.size()));
  // Mirrored: the figure's left side at smaller x; the truth mirrored with it.
  std::vector<cv::Mat> mirrored(clip.frames.size());
  std::vector<Frame> truth = clip.truth;
  for (std::size_t i = 0; i < mirrored.size(); ++i) {
    cv::flip(clip.frames[i], mirrored[i], 1);
    for (Marker& m : truth[i].markers) m.p[0] = clip.frames[i].cols - m.p[0];
  }
  RegisterOptions behind;
  behind.facing_camera = false;
  EXPECT_EQ(named_right(register_markers(mirrored, &layout, 0, behind, rest), layout, truth),
            int(layout.size()));
}

// Two markers of near hues that pass each other: DEV s07 (MSR subject 7) swings a golf club in
// its first frames, the wrists (hues 46 and 58 degrees) meeting. Each keeps its own blobs through
// the clip, so each gets a window around its own colour (when the wrists were followed as one,
// both windows sat between the two hues and markertrack missed both wrists in every frame).
namespace {
// Every marker named right, and its window holds the suit's true hue.
void expect_named_right_with_true_hues(const Registered& r) {
  const Layout& l = capture::layout();
  EXPECT_EQ(named_right(r.reg, l, r.truth), int(capture::kMarkerCount)) << r.take;
  for (const auto& m : r.reg.profile.markers) {
    const auto k = l.index_of(m.name);
    ASSERT_TRUE(k) << m.name;
    const capture::SuitMarker& c = capture::suit()[*k];
    EXPECT_TRUE(m.hsv.contains(c.hue, m.hsv.s_lo, m.hsv.v_hi))
        << r.take << ": " << m.name << " true hue " << c.hue << ", window " << m.hsv.h_lo << ".."
        << m.hsv.h_hi;
  }
}
}  // namespace

TEST(TrackRegister, NearHuesPassingEachOtherKeepTheirOwnWindows) {
  const std::string dir = msr_dir();
  if (dir.empty()) GTEST_SKIP() << kNoMsr;
  expect_named_right_with_true_hues(register_dev_take(dir, 3, "none"));
  // With camera noise the blobs' hues scatter by a few degrees, and the two tracks took each
  // other's blobs where the wrists are together on the club (hues 49 and 53: both windows missed
  // both wrists); a blob now goes to the track nearest in position and colour.
  expect_named_right_with_true_hues(register_dev_take(dir, 3, "noise"));
}

// A marker beside something of a near hue and less saturated: DEV s03 waves both hands, and the
// left wrist's blob (46 degrees, saturation 0.9) takes in the hand's skin (36 degrees, 0.48, just
// above the saturated threshold) in 39 of the 44 frames it is seen in. The blob's saturated core
// is the marker, and a track's colour comes from the frames it is seen at its most saturated, so
// the window holds the marker's hue (it was a window around 37 degrees that missed the marker in
// every frame: 92 % of the take's markers found). In clutter the skin-coloured right wrist looked
// like the left one and the left wrist was left unnamed.
TEST(TrackRegister, AWristBesideItsHandKeepsTheMarkersColour) {
  const std::string dir = msr_dir();
  if (dir.empty()) GTEST_SKIP() << kNoMsr;
  expect_named_right_with_true_hues(register_dev_take(dir, 1, "none"));
  expect_named_right_with_true_hues(register_dev_take(dir, 1, "clutter"));
}

// A marker that is one component with a large patch of clutter of another hue: DEV s09 seed 1091
// (`--per-subject 6`, MSR subject 9's second take) stands in clutter with its head and neck on a
// tilted ochre rectangle. The rectangle, the head and the neck were one blob, round enough to be
// taken whole, so the head was never followed and the naming shifted along the chains (8 of 13
// named right, 61.5 % of the take's markers found). A round blob of widely spread hues is split
// by its hue modes.
TEST(TrackRegister, AMarkerOnClutterOfAnotherHueIsSplitFromIt) {
  const std::string dir = msr_dir();
  if (dir.empty()) GTEST_SKIP() << kNoMsr;
  const Registered r = register_dev_take(dir, 25, "clutter", 6);
  ASSERT_EQ(r.take, "s09-a18-a07-a11-seed1091");
  expect_named_right_with_true_hues(r);
}

// A marker on a patch of clutter far larger than itself: DEV s03 seed 1032 (`--per-subject 6`)
// stands in clutter in front of a green rectangle, and its left wrist (63 px) is one component
// with it (8,900 px): 0.7 % of the blob's pixels, too few to widen its hue spread, so the blob was
// taken whole, the wrist never followed, and the left arm named shifted along the chain (8 of 13
// named right, in clutter and with every condition). A blob with a marker's worth of pixels far
// from its hue is split by its hue modes too.
TEST(TrackRegister, AMarkerOnAFarLargerPatchIsSplitFromIt) {
  const std::string dir = msr_dir();
  if (dir.empty()) GTEST_SKIP() << kNoMsr;
  for (const char* conditions : {"clutter", "all"}) {
    const Registered r = register_dev_take(dir, 8, conditions, 6);
    ASSERT_EQ(r.take, "s03-a10-a06-a14-seed1032");
    EXPECT_EQ(named_right(r.reg, capture::layout(), r.truth), int(capture::kMarkerCount))
        << conditions;
  }
}

// The room is what does not move. Under shake, noise and blur the camera's shift found from like
// blobs was a pixel or a few off (DEV s01 seed 1012 with every condition: 2 px on average, 6 px at
// worst), so every still thing seemed to move by 2-5 px, as much as the figure's slowest
// markers; a patch of speckle in the markers' hues (still, so perfectly rigid, and small) was
// then named as the whole figure: 0 of 13 named right on DEV s01 seed 1012, s05 seed 1053 and
// s09 seed 1092 (`--per-subject 6`) with every condition. What is left of the camera's motion is
// now the median offset of the room's many lasting blobs.
TEST(TrackRegister, TheRoomsStillBlobsStayStillUnderShake) {
  const std::string dir = msr_dir();
  if (dir.empty()) GTEST_SKIP() << kNoMsr;
  capture::TakeSpec s =
      capture::benchmark_takes(dir, capture::Split::Development, 6, capture::Conditions::none())
          .at(2);
  ASSERT_EQ(s.name(), "s01-a10-a03-a06-seed1012");
  s.conditions = capture::Conditions::parse("all");
  s.max_frames = 60;
  const capture::Take take(s, dir);
  std::vector<cv::Mat> clip(take.frames());
  std::vector<capture::FrameTruth> truth;
  for (std::size_t i = 0; i < clip.size(); ++i) truth.push_back(take.render(i, clip[i]));
  const Registration reg = register_markers(clip, nullptr, capture::kMarkerCount);
  double sum = 0, worst = 0;
  for (std::size_t i = 0; i < clip.size(); ++i) {
    const double e = std::hypot(reg.camera[i].x - (truth[i].camera_x - truth[0].camera_x),
                                reg.camera[i].y - (truth[i].camera_y - truth[0].camera_y));
    sum += e, worst = std::max(worst, e);
  }
  std::printf("camera shift error mean %.3f px, worst %.3f px\n", sum / double(clip.size()), worst);
  EXPECT_LE(sum / double(clip.size()), 0.5);
  EXPECT_LE(worst, 1.5);
}

// The three takes of that: 0 of 13 before. (s09 seed 1092's hip was then still taken for a still
// disc of the knees' colour beside it, whose bones to the knees are shorter: see the last test.)
TEST(TrackRegister, ASpecklePatchOfTheMarkersHuesIsNotTheFigure) {
  const std::string dir = msr_dir();
  if (dir.empty()) GTEST_SKIP() << kNoMsr;
  for (const std::size_t index : {2, 15, 26}) {
    const Registered r = register_dev_take(dir, index, "all", 6);
    EXPECT_GE(named_right(r.reg, capture::layout(), r.truth),
              int(capture::kMarkerCount) - (index == 26 ? 1 : 0))
        << r.take;
  }
}

// The figure's two sides are mirror images: twin bones are of about one length. DEV s09 seed 1092
// with every condition was named with a still disc of the knees' colour near the hip as its
// right knee and the right knee as its right ankle (thighs of 16 and 62 px; the pale right
// ankle left out).
TEST(TrackRegister, TwinBonesAreOfAboutOneLength) {
  const std::string dir = msr_dir();
  if (dir.empty()) GTEST_SKIP() << kNoMsr;
  const Registered r = register_dev_take(dir, 26, "all", 6);
  ASSERT_EQ(r.take, "s09-a05-a19-a18-seed1092");
  const Layout& l = capture::layout();
  for (const char* name : {"r_knee", "r_ankle", "l_knee", "l_ankle"}) {
    const ClipTrack* t = kept_named(r.reg, name);
    if (!t) {
      ADD_FAILURE() << name << " not kept";
      continue;
    }
    const Marker& m = r.truth[t->first].markers[*l.index_of(name)];
    EXPECT_TRUE(m.visible && std::hypot(t->x0 - m.p[0], t->y0 - m.p[1]) < 3) << name;
  }
}

// A suit's markers are told apart by colour: a second marker of a named marker's colour (other
// than its twin) is clutter. On main 361040f the naming took a blob of clutter of another
// marker's colour for a marker whose own blob, of a colour no other marker has, was followed:
// DEV s07 seed 1073 in clutter (the hip on a blob of the left ankle's hue), s09 seed 1092 with
// every condition (the hip on a disc of the knees' hue beside it: shorter thighs) and s05 seed
// 1052 with every condition (the pale right ankle left for a small red blob near the head's
// hue): 12 of 13 each.
TEST(TrackRegister, ASecondMarkerOfAMarkersColourIsClutter) {
  const std::string dir = msr_dir();
  if (dir.empty()) GTEST_SKIP() << kNoMsr;
  const std::pair<std::size_t, const char*> takes[] = {{21, "clutter"}, {26, "all"}, {14, "all"}};
  const char* names[] = {"s07-a19-a02-a01-seed1073", "s09-a05-a19-a18-seed1092",
                         "s05-a04-a10-a11-seed1052"};
  for (std::size_t i = 0; i < 3; ++i) {
    const Registered r = register_dev_take(dir, takes[i].first, takes[i].second, 6);
    ASSERT_EQ(r.take, names[i]);
    EXPECT_EQ(named_right(r.reg, capture::layout(), r.truth), int(capture::kMarkerCount))
        << r.take << " " << takes[i].second;
    EXPECT_EQ(r.reg.colours, 12) << r.take;
  }
}

// A marker beside a still patch of a near hue: DEV s03 seed 1035 (`--per-subject 6`) with every
// condition; its right elbow (127 degrees) is beside a still green rectangle (120) for most of
// the clip's first 60 frames, their hues overlapping under the conditions. The elbow had no track
// of its own (its track and the rectangle's, 3 times its radius, took each other's blobs), the
// left elbow's track was named the right one and clutter the left one: 10 of 13 named right. A
// track takes no blob far larger or smaller than its last.
TEST(TrackRegister, AMarkerBesideAStillPatchOfANearHueKeepsItsOwnTrack) {
  const std::string dir = msr_dir();
  if (dir.empty()) GTEST_SKIP() << kNoMsr;
  const Registered r = register_dev_take(dir, 11, "all", 6);
  ASSERT_EQ(r.take, "s03-a12-a02-a04-seed1035");
  const Layout& layout = capture::layout();
  for (const char* name : {"l_elbow", "r_elbow"}) {
    const ClipTrack* t = kept_named(r.reg, name);
    if (!t) {
      ADD_FAILURE() << name << " not kept";
      continue;
    }
    // As the capture benchmark scores it: where it was first seen, seen whole or in part.
    const capture::MarkerTruth& m = r.marks[t->first].markers[*layout.index_of(name)];
    EXPECT_LE(std::hypot(t->x0 - m.x, t->y0 - m.y), std::max(3.0, m.radius)) << name;
  }
}
