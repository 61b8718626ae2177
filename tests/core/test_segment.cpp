// Segmentation: fixed windows, motion (rest pose, stillness, hysteresis), labels.
#include <gtest/gtest.h>

#include <array>
#include <cmath>

#include "base/error.hpp"
#include "core/segment.hpp"

using namespace mimic;

namespace {

const Layout kLine({"a", "b"}, 2);

std::vector<Frame> line_frames(std::size_t n, double fps, double t0 = 0.0) {
  std::vector<Frame> f;
  for (std::size_t j = 0; j < n; ++j) {
    Frame fr(2);
    fr.time = t0 + double(j) / fps;
    fr.markers[0] = Marker::at(double(j), 0);
    fr.markers[1] = Marker::at(0, double(j));
    f.push_back(fr);
  }
  return f;
}

std::vector<SegmentResult> run(const Layout& l, const std::vector<Frame>& frames,
                               const SegmentConfig& c, bool flush = true) {
  Segmenter s(l, c);
  std::vector<SegmentResult> out;
  for (const Frame& f : frames)
    for (SegmentResult& r : s.push(f)) out.push_back(std::move(r));
  if (flush)
    for (SegmentResult& r : s.flush()) out.push_back(std::move(r));
  return out;
}

SegmentConfig window_seconds(double length, double hop) {
  SegmentConfig c;
  c.mode = SegmentMode::window;
  c.window.length = length;
  c.window.hop = hop;
  c.prepare.frames = 4;
  return c;
}

}  // namespace

TEST(SeqWindow, SecondsWithoutOverlapGiveExactCounts) {
  auto frames = line_frames(100, 10.0);  // 0 .. 9.9 s
  auto r = run(kLine, frames, window_seconds(2.0, 0.0));
  ASSERT_EQ(r.size(), 5u);  // [0,2) [2,4) [4,6) [6,8) complete, [8,10) cut by the end
  for (std::size_t k = 0; k < 5; ++k) {
    ASSERT_TRUE(r[k].ok()) << r[k].message;
    EXPECT_EQ(r[k].frames, 20u);
    EXPECT_NEAR(r[k].t_begin, 2.0 * double(k), 1e-9);
    EXPECT_NEAR(r[k].t_end, 2.0 * double(k) + 1.9, 1e-9);
    EXPECT_EQ(r[k].partial, k == 4);
  }
  SegmentConfig c = window_seconds(2.0, 0.0);
  c.emit_partial = false;
  r = run(kLine, frames, c);
  ASSERT_EQ(r.size(), 5u);
  EXPECT_EQ(r[4].reason, DropReason::partial);
}

TEST(SeqWindow, SecondsWithHopGiveExactCounts) {
  auto frames = line_frames(100, 10.0);
  Segmenter s(kLine, window_seconds(2.0, 0.5));
  std::size_t complete = 0;
  for (const Frame& f : frames) {
    for (const SegmentResult& r : s.push(f)) {
      EXPECT_NEAR(r.t_begin, 0.5 * double(complete), 1e-9);
      EXPECT_EQ(r.frames, 20u);
      ++complete;
    }
  }
  // Windows start every 0.5 s; the last complete one is [7.5, 9.5) (its end is seen at 9.5).
  EXPECT_EQ(complete, 16u);
  auto last = s.flush();
  ASSERT_EQ(last.size(), 1u);  // only the oldest open window, the others are inside it
  EXPECT_TRUE(last[0].partial);
  EXPECT_NEAR(last[0].t_begin, 8.0, 1e-9);
  EXPECT_EQ(last[0].frames, 20u);
  EXPECT_EQ(s.stats().kept, 17u);
}

TEST(SeqWindow, FramesWithHopGiveExactCounts) {
  auto frames = line_frames(50, 15.0);
  SegmentConfig c;
  c.window.length_frames = 16;
  c.window.hop_frames = 4;
  c.prepare.frames = 16;
  auto r = run(kLine, frames, c);
  ASSERT_EQ(r.size(), 10u);  // floor((50 - 16) / 4) + 1 = 9 complete, one partial
  for (std::size_t k = 0; k < 9; ++k) {
    ASSERT_TRUE(r[k].ok());
    EXPECT_EQ(r[k].frames, 16u);
    EXPECT_FALSE(r[k].partial);
    EXPECT_NEAR(r[k].t_begin, double(4 * k) / 15.0, 1e-12);
    // 16 frames resampled to 16 at the same times: the frames themselves.
    EXPECT_NEAR(r[k].sequence->X(0, 5), double(4 * k + 5), 1e-9);
  }
  EXPECT_TRUE(r[9].partial);
  EXPECT_EQ(r[9].frames, 14u);  // frames 36..49
  // Without hop: 50 / 16 = 3 complete windows, and the partial 2 frames are too short.
  c.window.hop_frames = 0;
  r = run(kLine, frames, c);
  ASSERT_EQ(r.size(), 4u);
  EXPECT_EQ(r[3].reason, DropReason::too_short);
}

TEST(SeqWindow, HopLongerThanTheWindowSkipsFramesBetween) {
  auto r = run(kLine, line_frames(100, 10.0), window_seconds(1.0, 2.0));
  ASSERT_EQ(r.size(), 5u);  // [0,1) [2,3) [4,5) [6,7) [8,9); nothing open at the end
  for (std::size_t k = 0; k < 5; ++k) {
    EXPECT_NEAR(r[k].t_begin, 2.0 * double(k), 1e-9);
    EXPECT_EQ(r[k].frames, 10u);
    EXPECT_FALSE(r[k].partial);
  }
}

TEST(SeqWindow, TimeHolesSkipEmptyWindows) {
  auto frames = line_frames(20, 10.0);                               // 0 .. 1.9
  for (Frame& f : line_frames(20, 10.0, 10.0)) frames.push_back(f);  // 10 .. 11.9
  auto r = run(kLine, frames, window_seconds(1.0, 0.0));
  ASSERT_EQ(r.size(), 4u);
  EXPECT_NEAR(r[0].t_begin, 0.0, 1e-9);
  EXPECT_NEAR(r[1].t_begin, 1.0, 1e-9);
  EXPECT_NEAR(r[2].t_begin, 10.0, 1e-9);
  EXPECT_NEAR(r[3].t_begin, 11.0, 1e-9);
  EXPECT_TRUE(r[3].partial);
}

TEST(SeqWindow, LabelIsTheMajorityAndUnlabelledCanBeDropped) {
  auto frames = line_frames(40, 10.0);
  for (std::size_t j = 0; j < 40; ++j) frames[j].label = j < 8 ? "M1" : (j < 20 ? "M2" : "");
  SegmentConfig c = window_seconds(2.0, 0.0);
  auto r = run(kLine, frames, c);
  ASSERT_EQ(r.size(), 2u);
  EXPECT_EQ(r[0].label, "M2");  // 8 M1, 12 M2
  EXPECT_EQ(r[0].sequence->label, "M2");
  EXPECT_EQ(r[1].label, "");
  c.drop_unlabelled = true;
  r = run(kLine, frames, c);
  EXPECT_EQ(r[1].reason, DropReason::unlabelled);
}

TEST(SeqWindow, SkipsFramesThatGoBackInTime) {
  auto frames = line_frames(30, 10.0);
  frames.insert(frames.begin() + 10, frames[5]);
  Segmenter s(kLine, window_seconds(1.0, 0.0));
  for (const Frame& f : frames) s.push(f);
  EXPECT_EQ(s.stats().frames, 31u);
  EXPECT_EQ(s.stats().frames_skipped, 1u);
  EXPECT_EQ(s.stats().kept, 2u);
}

TEST(SeqWindow, ResetStartsAfresh) {
  auto frames = line_frames(30, 10.0);
  Segmenter s(kLine, window_seconds(1.0, 0.0));
  for (std::size_t j = 0; j < 15; ++j) s.push(frames[j]);  // one window out, one half full
  s.reset();
  std::vector<SegmentResult> r;
  for (const Frame& f : line_frames(25, 10.0, 0.05))
    for (SegmentResult& x : s.push(f)) r.push_back(std::move(x));
  ASSERT_EQ(r.size(), 2u);
  EXPECT_NEAR(r[0].t_begin, 0.05, 1e-9);  // windows restart at the first frame after reset
  EXPECT_EQ(r[0].frames, 10u);
}

// ---------------------------------------------------------------------------------------------
// Motion

namespace {

// A standing figure whose bounding box is 6 x 8 (body size 10); the right hand moves up by d.
const Layout kBody({"head", "hip", "lhand", "rhand", "lfoot", "rfoot"}, 2);

Frame body(double t, double d, double scale = 1.0, double dx = 0.0, double dy = 0.0) {
  const double p[6][2] = {{0, 0}, {0, 4}, {-3, 4}, {3, 4 - d}, {-1, 8}, {1, 8}};
  Frame f;
  f.time = t;
  for (auto& q : p) f.markers.push_back(Marker::at(scale * q[0] + dx, scale * q[1] + dy));
  return f;
}

// Piecewise-linear right-hand height over time: (t, d) knots.
double hand(double t, const std::vector<std::pair<double, double>>& knots) {
  if (t <= knots.front().first) return knots.front().second;
  for (std::size_t i = 1; i < knots.size(); ++i)
    if (t <= knots[i].first) {
      auto [t0, d0] = knots[i - 1];
      auto [t1, d1] = knots[i];
      return d0 + (d1 - d0) * (t - t0) / (t1 - t0);
    }
  return knots.back().second;
}

std::vector<Frame> performance(const std::vector<std::pair<double, double>>& knots, double t_end,
                               double scale = 1.0, double dx = 0.0, double dy = 0.0) {
  std::vector<Frame> f;
  for (int j = 0; j / 20.0 <= t_end + 1e-9; ++j) {
    const double t = j / 20.0;
    f.push_back(body(t, hand(t, knots), scale, dx, dy));
  }
  return f;
}

SegmentConfig motion_config() {
  SegmentConfig c;
  c.mode = SegmentMode::motion;
  c.motion.threshold = 0.1;
  c.motion.hysteresis = 0.5;
  c.motion.still_time = 0.5;
  c.motion.still_threshold = 0.02;
  c.prepare.frames = 8;
  return c;
}

}  // namespace

TEST(SeqMotion, LeavingAndReturningToRestMakesOneSegmentEach) {
  // Rest, raise over 1 s by 3 (0.3 body), lower over 1 s, rest, and again.
  auto f = performance({{1, 0}, {2, 3}, {3, 0}, {4.5, 0}, {5.5, 3}, {6.5, 0}}, 8.0);
  Segmenter s(kBody, motion_config());
  std::vector<SegmentResult> r;
  for (const Frame& fr : f)
    for (SegmentResult& x : s.push(fr)) r.push_back(std::move(x));
  for (SegmentResult& x : s.flush()) r.push_back(std::move(x));
  ASSERT_TRUE(s.rest_pose());
  ASSERT_EQ(r.size(), 2u);
  // Starts at the last frame within the return threshold (0.05 body = 0.5: d <= 0.5 until
  // t = 1 + 1/6), ends at the first frame back within it (t >= 3 - 1/6).
  EXPECT_NEAR(r[0].t_begin, 1.15, 1e-9);
  EXPECT_NEAR(r[0].t_end, 2.85, 1e-9);
  EXPECT_NEAR(r[1].t_begin, 4.65, 1e-9);
  EXPECT_NEAR(r[1].t_end, 6.35, 1e-9);
  ASSERT_TRUE(r[0].ok()) << r[0].message;
  // The right hand's v coordinate (row 7) rises to 1 above the rest and back.
  EXPECT_NEAR(r[0].sequence->X(7, 0), 4 - 0.45, 1e-9);
  EXPECT_LT(r[0].sequence->X(7, 4), 2.0);
}

TEST(SeqMotion, RestPoseIsTheMedianOfTheFirstStillFrames) {
  auto f = performance({{1, 0}, {2, 3}, {3, 0}}, 4.0);
  Segmenter s(kBody, motion_config());
  for (std::size_t j = 0; j < 11; ++j) s.push(f[j]);  // 0 .. 0.5 s still
  ASSERT_TRUE(s.rest_pose());
  EXPECT_DOUBLE_EQ(s.body_size(), 10.0);
  EXPECT_EQ(s.rest_pose()->markers[3].p[1], 4.0);
}

TEST(SeqMotion, BoundariesAreScaleAndTranslationFree) {
  const std::vector<std::pair<double, double>> knots = {{1, 0}, {2, 3}, {3, 0}};
  auto a = segment_all(kBody, performance(knots, 4.0), motion_config());
  auto b = segment_all(kBody, performance(knots, 4.0, 250.0, -1000.0, 33.0), motion_config());
  ASSERT_EQ(a.size(), 1u);
  ASSERT_EQ(b.size(), 1u);
  EXPECT_EQ(a[0].t_begin, b[0].t_begin);
  EXPECT_EQ(a[0].t_end, b[0].t_end);
}

TEST(SeqMotion, AShortHoldIsPartOfTheBehaviour) {
  // Raise by 3 over 1 s, hold 1.5 s (below hold-time, 2 s), lower over 1 s: one behaviour.
  auto f = performance({{1, 0}, {2, 3}, {3.5, 3}, {4.5, 0}}, 5.5);
  SegmentConfig c = motion_config();
  ASSERT_EQ(c.motion.hold_time, 2.0);
  auto r = run(kBody, f, c);
  ASSERT_EQ(r.size(), 1u);
  EXPECT_NEAR(r[0].t_begin, 1.15, 1e-9);
  EXPECT_NEAR(r[0].t_end, 4.35, 1e-9);
  EXPECT_TRUE(r[0].ok()) << r[0].message;
  // With a hold-time shorter than the hold, the hold ends it.
  c.motion.hold_time = 1.0;
  r = run(kBody, f, c);
  ASSERT_GE(r.size(), 1u);
  EXPECT_NEAR(r[0].t_end, 1.95, 1e-9);
}

TEST(SeqMotion, ALongHoldEndsTheSegmentAndBecomesTheRestPose) {
  // Raise by 3 over 1 s, hold 3 s (> hold-time), lower over 1 s, stand 3 s.
  auto f = performance({{1, 0}, {2, 3}, {5, 3}, {6, 0}}, 9.0);
  Segmenter s(kBody, motion_config());
  std::vector<SegmentResult> r;
  for (const Frame& fr : f) {
    for (SegmentResult& x : s.push(fr)) r.push_back(std::move(x));
    // Once the hold has lasted hold-time (it began at 1.95, when every marker stayed within
    // 0.2 = still-threshold * body size), the raised hand is the rest pose.
    if (std::abs(fr.time - 4.5) < 1e-9) {
      ASSERT_TRUE(s.rest_pose());
      EXPECT_NEAR(s.rest_pose()->markers[3].p[1], 4 - 3, 1e-9);
    }
  }
  ASSERT_EQ(r.size(), 2u);
  EXPECT_NEAR(r[0].t_begin, 1.15, 1e-9);
  EXPECT_NEAR(r[0].t_end, 1.95, 1e-9);
  // Lowering leaves that pose (last frame within 0.5 of it: d >= 2.5 until 5.15) and ends with
  // the next hold, at the lowered hand (d <= 0.2 from 5.95 on), which is the rest pose again.
  EXPECT_NEAR(r[1].t_begin, 5.15, 1e-9);
  EXPECT_NEAR(r[1].t_end, 5.95, 1e-9);
  EXPECT_NEAR(s.rest_pose()->markers[3].p[1], 4, 1e-9);
}

TEST(SeqMotion, RestPoseFollowsAShiftedStance) {
  // The figure steps 0.7 to the right at t = 2 (0.07 body sizes: past the back-at-rest threshold,
  // not past the leaving one), stands there, then raises and lowers the hand.
  auto f = performance({{4, 0}, {5, 3}, {6, 0}}, 7.5);
  for (Frame& fr : f)
    if (fr.time >= 2.0 - 1e-9)
      for (Marker& m : fr.markers) m.p[0] += 0.7;
  auto r = run(kBody, f, motion_config());
  // Held still for still-time near rest, the shifted stance is the rest pose: the segment starts
  // just before the raise (not at the step) and ends back at the shifted rest.
  ASSERT_EQ(r.size(), 1u);
  EXPECT_NEAR(r[0].t_begin, 4.15, 1e-9);
  EXPECT_NEAR(r[0].t_end, 5.85, 1e-9);
  EXPECT_TRUE(r[0].ok()) << r[0].message;
}

TEST(SeqMotion, RestFramesDoNotVoteForTheLabel) {
  auto f = performance({{1, 0}, {2, 3}, {3, 0}}, 4.0);
  for (Frame& fr : f) fr.label = fr.time > 1.6 && fr.time < 1.95 ? "M1" : "rest";
  auto r = run(kBody, f, motion_config());
  ASSERT_EQ(r.size(), 1u);  // 1.15 .. 2.85: 7 frames M1, 28 rest
  EXPECT_EQ(r[0].label, "M1");
  ASSERT_TRUE(r[0].ok());
  EXPECT_EQ(r[0].sequence->label, "M1");
  for (Frame& fr : f) fr.label = "rest";  // only rest: unlabelled
  SegmentConfig c = motion_config();
  c.drop_unlabelled = true;
  r = run(kBody, f, c);
  ASSERT_EQ(r.size(), 1u);
  EXPECT_EQ(r[0].reason, DropReason::unlabelled);
}

TEST(SeqMotion, ShortBlipsAreDroppedAndLongMotionIsCut) {
  // A 0.3 s blip, then a long slow wave.
  auto f = performance({{1, 0},
                        {1.15, 3},
                        {1.3, 0},
                        {2.5, 0},
                        {3.5, 3},
                        {4, 3.5},
                        {4.5, 3},
                        {5, 3.5},
                        {5.5, 3},
                        {6, 3.5},
                        {7, 0}},
                       8.0);
  SegmentConfig c = motion_config();
  c.max_duration = 2.0;
  auto r = run(kBody, f, c);
  ASSERT_EQ(r.size(), 4u);
  EXPECT_EQ(r[0].reason, DropReason::too_short);
  EXPECT_EQ(r[0].message, "it lasts 0.3 s (min-duration 0.5 s)");
  // The wave starts at 2.65 and is cut every 2 s while it goes on; it is back at rest at 6.9.
  EXPECT_NEAR(r[1].t_begin, 2.65, 1e-9);
  EXPECT_NEAR(r[1].t_end, 4.65, 1e-9);
  EXPECT_NEAR(r[2].t_begin, 4.65, 1e-9);
  EXPECT_NEAR(r[2].t_end, 6.65, 1e-9);
  EXPECT_TRUE(r[1].ok());
  EXPECT_TRUE(r[2].ok());
  EXPECT_NEAR(r[3].t_end, 6.9, 1e-9);
  EXPECT_EQ(r[3].reason, DropReason::too_short);
}

TEST(SeqMotion, AfterResetWaitsForRestAndPartialAtEndFollowsPolicy) {
  auto f = performance({{1, 0}, {2, 3}, {3, 0}, {4, 0}, {5, 3}}, 5.2);
  SegmentConfig c = motion_config();
  Segmenter s(kBody, c);
  std::size_t j = 0;
  for (; f[j].time < 1.5; ++j) EXPECT_TRUE(s.push(f[j]).empty());
  s.reset();  // mid-motion: the rest pose is kept, the figure is away from it
  std::vector<SegmentResult> r;
  for (; j < f.size(); ++j)
    for (SegmentResult& x : s.push(f[j])) r.push_back(std::move(x));
  // The return to rest at 2.85 only re-arms; the next rise starts a segment the end cuts.
  EXPECT_TRUE(r.empty());
  auto last = s.flush();
  ASSERT_EQ(last.size(), 1u);
  EXPECT_TRUE(last[0].partial);
  EXPECT_TRUE(last[0].ok()) << last[0].message;
  EXPECT_NEAR(last[0].t_begin, 4.15, 1e-9);
  c.emit_partial = false;
  auto dropped = run(kBody, f, c);
  ASSERT_EQ(dropped.size(), 2u);
  EXPECT_TRUE(dropped[0].ok());
  EXPECT_EQ(dropped[1].reason, DropReason::partial);
}

TEST(SeqMotion, GivenRestPoseAndRootRelativeComparison) {
  SegmentConfig c = motion_config();
  c.motion.rest_pose = body(0, 0);
  c.motion.root = "hip";
  // The whole figure walks right at 1 unit/s while raising the hand once: relative to the hip
  // only the hand moves.
  auto f = performance({{1, 0}, {2, 3}, {3, 0}}, 4.0);
  for (Frame& fr : f)
    for (Marker& m : fr.markers) m.p[0] += fr.time;
  auto r = run(kBody, f, c);
  ASSERT_EQ(r.size(), 1u);
  EXPECT_NEAR(r[0].t_begin, 1.15, 1e-9);
  EXPECT_NEAR(r[0].t_end, 2.85, 1e-9);
  c.motion.root = "tail";
  EXPECT_THROW((void)Segmenter(kBody, c), Error);
}

// ---------------------------------------------------------------------------------------------
// Labels

TEST(SeqLabels, RunsOfFrameLabelsSkippingRestAndUnlabelled) {
  auto f = line_frames(70, 10.0);
  auto label = [&](std::size_t from, std::size_t to, const char* l) {
    for (std::size_t j = from; j < to; ++j) f[j].label = l;
  };
  label(0, 10, "rest");
  label(10, 30, "M1");
  label(30, 35, "rest");
  label(35, 55, "M2");
  label(55, 60, "");
  label(60, 70, "M2");
  SegmentConfig c;
  c.mode = SegmentMode::labels;
  c.prepare.frames = 4;
  auto r = run(kLine, f, c);
  ASSERT_EQ(r.size(), 3u);
  EXPECT_EQ(r[0].label, "M1");
  EXPECT_NEAR(r[0].t_begin, 1.0, 1e-9);
  EXPECT_NEAR(r[0].t_end, 2.9, 1e-9);
  EXPECT_FALSE(r[0].partial);
  EXPECT_EQ(r[1].label, "M2");
  EXPECT_EQ(r[1].frames, 20u);
  EXPECT_EQ(r[2].label, "M2");
  EXPECT_TRUE(r[2].partial);
  EXPECT_EQ(r[2].sequence->label, "M2");

  // A different rest label: "rest" runs become behaviours, "idle" ones are skipped.
  label(30, 35, "idle");
  c.rest_label = "idle";
  r = run(kLine, f, c);
  ASSERT_EQ(r.size(), 4u);
  EXPECT_EQ(r[0].label, "rest");
}

TEST(SeqLabels, RangesFileLabelsFramesByTime) {
  auto ranges = parse_label_ranges(
      "# take 1\nstart,end,label\n1.0,3.0,M1\n3.0,3.5,rest\n3.5, 5.5 ,M2\n\n", "take1.csv");
  ASSERT_EQ(ranges.size(), 3u);
  EXPECT_EQ(label_at(ranges, 0.5), "");
  EXPECT_EQ(label_at(ranges, 1.0), "M1");
  EXPECT_EQ(label_at(ranges, 2.999), "M1");
  EXPECT_EQ(label_at(ranges, 3.0), "rest");
  EXPECT_EQ(label_at(ranges, 5.5), "");
  auto f = line_frames(61, 10.0);
  for (Frame& fr : f) fr.label = "ignored";
  SegmentConfig c;
  c.mode = SegmentMode::labels;
  c.ranges = ranges;
  c.prepare.frames = 4;
  auto r = run(kLine, f, c);
  ASSERT_EQ(r.size(), 2u);
  EXPECT_EQ(r[0].label, "M1");
  EXPECT_NEAR(r[0].t_begin, 1.0, 1e-9);
  EXPECT_NEAR(r[0].t_end, 2.9, 1e-9);
  EXPECT_EQ(r[1].label, "M2");
  EXPECT_NEAR(r[1].t_begin, 3.5, 1e-9);
  EXPECT_NEAR(r[1].t_end, 5.4, 1e-9);
  EXPECT_FALSE(r[1].partial);
}

TEST(SeqLabels, LongRunsAreCutAtMaxDuration) {
  auto f = line_frames(50, 10.0);
  for (Frame& fr : f) fr.label = "walk";
  SegmentConfig c;
  c.mode = SegmentMode::labels;
  c.max_duration = 2.0;
  c.prepare.frames = 4;
  auto r = run(kLine, f, c);
  ASSERT_EQ(r.size(), 3u);
  EXPECT_NEAR(r[0].t_end, 2.0, 1e-9);
  EXPECT_NEAR(r[1].t_begin, 2.0, 1e-9);
  EXPECT_NEAR(r[1].t_end, 4.0, 1e-9);
  EXPECT_TRUE(r[2].partial);
  EXPECT_NEAR(r[2].t_end, 4.9, 1e-9);
}

TEST(SeqSegmentAll, SameResultsAsStreaming) {
  auto frames = line_frames(100, 10.0);
  std::vector<SegmentResult> dropped;
  SegmentConfig c = window_seconds(2.0, 0.0);
  c.emit_partial = false;
  auto seqs = segment_all(kLine, frames, c, &dropped);
  ASSERT_EQ(seqs.size(), 4u);
  ASSERT_EQ(dropped.size(), 1u);
  auto r = run(kLine, frames, c);
  for (std::size_t k = 0; k < 4; ++k) EXPECT_EQ(seqs[k].X, r[k].sequence->X);
}

TEST(SeqConfig, BadSettingsNameTheField) {
  SegmentConfig c = window_seconds(0.0, 0.0);
  try {
    Segmenter s(kLine, c);
    FAIL();
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "window: must be a finite number of seconds > 0, not 0");
  }
  c = motion_config();
  c.motion.hysteresis = 1.5;
  EXPECT_THROW((void)Segmenter(kBody, c), Error);
  c = motion_config();
  c.min_duration = 3;
  c.max_duration = 2;
  try {
    Segmenter s(kBody, c);
    FAIL();
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "max-duration: 2 s is below min-duration 3 s");
  }
  c = motion_config();
  c.motion.hold_time = 0.25;
  try {
    Segmenter s(kBody, c);
    FAIL();
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "hold-time: 0.25 s is below still-time 0.5 s");
  }
}

TEST(SeqLabels, RangesLabelWindowsToo) {
  auto f = line_frames(40, 10.0);
  SegmentConfig c = window_seconds(2.0, 0.0);
  c.ranges = parse_label_ranges("0.0,1.2,M1\n1.2,4.0,M3\n", "r.csv");
  auto r = run(kLine, f, c);
  ASSERT_EQ(r.size(), 2u);
  EXPECT_EQ(r[0].label, "M1");  // 12 of 20 frames
  EXPECT_EQ(r[1].label, "M3");
}

TEST(SeqMotion, AMissingMovingMarkerDoesNotLookAtRest) {
  auto f = performance({{1, 0}, {2, 3}, {3, 0}}, 4.0);
  for (Frame& fr : f)  // the raised hand unseen for 0.1 s, then for 0.5 s (> max-gap)
    if ((fr.time > 1.6 && fr.time < 1.75) || (fr.time > 1.95 && fr.time < 2.5))
      fr.markers[3] = Marker{};
  SegmentConfig c = motion_config();
  c.prepare.max_missing = 0.5;
  c.prepare.max_gap = 1.0;
  auto r = run(kBody, f, c);
  ASSERT_EQ(r.size(), 1u);
  EXPECT_NEAR(r[0].t_begin, 1.15, 1e-9);
  EXPECT_NEAR(r[0].t_end, 2.85, 1e-9);
  EXPECT_TRUE(r[0].ok()) << r[0].message;
}

// Random streams through every mode: whatever comes in, what comes out is well formed.
TEST(SeqSegmenter, RandomStreamsGiveWellFormedSequences) {
  std::uint64_t seed = 42;
  auto rnd = [&] {
    seed = seed * 6364136223846793005ull + 1442695040888963407ull;
    return double(seed >> 11) / double(1ull << 53);
  };
  const char* labels[] = {"", "rest", "M1", "M2"};
  std::array<std::size_t, 3> kept_by_mode{}, dropped_by_mode{};
  for (int trial = 0; trial < 30; ++trial) {
    SegmentConfig c;
    c.mode = SegmentMode(trial % 3);
    c.window.length = 0.5 + 2 * rnd();
    c.window.hop = trial % 2 ? 0.0 : 0.1 + rnd();
    if (trial % 5 == 0) c.window.length_frames = 5 + std::size_t(20 * rnd());
    c.min_duration = 0.3 * rnd();
    c.max_duration = trial % 4 ? 3.0 : 0.0;
    c.emit_partial = trial % 2;
    c.prepare.frames = 2 + std::size_t(20 * rnd());
    c.prepare.max_gap = 0.3 * rnd();
    c.prepare.max_missing = rnd();
    if (trial % 3 == 1)
      c.prepare.normalise = {Normalisation::root_scale, "hip", RootReference::frame, "hip", "head"};
    Segmenter s(kBody, c);
    std::vector<SegmentResult> out;
    double t = 0;
    double lift = 0;
    std::string label;
    for (int j = 0; j < 600; ++j) {
      t += rnd() < 0.02 ? -0.1 : 0.01 + 0.09 * rnd();  // jitter, sometimes backwards
      if (rnd() < 0.05) lift = 4 * rnd();
      if (rnd() < 0.03) label = labels[std::size_t(4 * rnd())];
      Frame f = body(t, lift + 0.05 * rnd());
      f.label = label;
      for (Marker& m : f.markers)
        if (rnd() < 0.1) m = Marker{};
      if (rnd() < 0.01) s.reset();
      for (SegmentResult& r : s.push(f)) out.push_back(std::move(r));
    }
    for (SegmentResult& r : s.flush()) out.push_back(std::move(r));
    EXPECT_EQ(s.stats().segments, out.size());
    std::size_t kept = 0;
    for (const SegmentResult& r : out) {
      EXPECT_LE(r.t_begin, r.t_end);
      if (!r.ok()) {
        EXPECT_NE(r.reason, DropReason::none);
        EXPECT_FALSE(r.message.empty());
        continue;
      }
      ++kept;
      const Sequence& q = *r.sequence;
      EXPECT_EQ(q.X.rows(), 12);
      EXPECT_EQ(std::size_t(q.X.cols()), c.prepare.frames);
      EXPECT_TRUE(q.X.allFinite());
      EXPECT_LT(q.t_begin, q.t_end);
      EXPECT_EQ(q.label, r.label);
      if (c.mode == SegmentMode::labels) {
        EXPECT_FALSE(r.label.empty());
        EXPECT_NE(r.label, "rest");
      }
      if (c.mode != SegmentMode::window && c.max_duration > 0) {
        EXPECT_LE(r.t_end - r.t_begin, c.max_duration + 1e-9);
      }
    }
    EXPECT_EQ(s.stats().kept, kept);
    kept_by_mode[std::size_t(c.mode)] += kept;
    dropped_by_mode[std::size_t(c.mode)] += out.size() - kept;
  }
  for (std::size_t m = 0; m < 3; ++m) {  // every mode really produced and dropped segments
    EXPECT_GT(kept_by_mode[m], 10u) << "mode " << m;
    EXPECT_GT(dropped_by_mode[m], 0u) << "mode " << m;
  }
}
