// Ranges made from a labelled frame stream (mimic ranges from-markers): one per run of a label,
// boundaries halfway between frames, and a file that reads back as the same ranges.
#include <gtest/gtest.h>

#include "base/error.hpp"
#include "core/label_ranges.hpp"

using namespace mimic;

namespace {

std::vector<Frame> frames_with(const std::vector<std::string>& labels, double fps,
                               double t0 = 0.0) {
  std::vector<Frame> out;
  for (std::size_t i = 0; i < labels.size(); ++i) {
    Frame f(1);
    f.time = t0 + double(i) / fps;
    f.label = labels[i];
    out.push_back(f);
  }
  return out;
}

}  // namespace

TEST(LabelRanges, OneRangePerRunBoundariesHalfwayBetweenFrames) {
  // 10 fps: rest rest M1 M1 M1 "" M2 M2
  const auto f = frames_with({"rest", "rest", "M1", "M1", "M1", "", "M2", "M2"}, 10.0);
  const auto r = label_ranges_from_frames(f, 10.0);
  ASSERT_EQ(r.size(), 3u);
  EXPECT_EQ(r[0].label, "rest");
  EXPECT_DOUBLE_EQ(r[0].start, 0.0);  // half a frame before 0 is clamped to 0
  EXPECT_DOUBLE_EQ(r[0].end, 0.15);
  EXPECT_EQ(r[1].label, "M1");
  EXPECT_DOUBLE_EQ(r[1].start, 0.15);
  EXPECT_DOUBLE_EQ(r[1].end, 0.45);  // the unlabelled frame at 0.5 is in no range
  EXPECT_EQ(r[2].label, "M2");
  EXPECT_DOUBLE_EQ(r[2].start, 0.55);
  EXPECT_DOUBLE_EQ(r[2].end, 0.75);  // last frame 0.7 + half an interval
  // Every frame gets its own label back through label_at, also with its time nudged by less
  // than half a frame (a video's rounded timestamps).
  for (const Frame& fr : f)
    for (double nudge : {0.0, -0.04, 0.04}) {
      if (fr.time + nudge < 0) continue;
      EXPECT_EQ(std::string(label_at(r, fr.time + nudge)), fr.label) << fr.time << " " << nudge;
    }
}

TEST(LabelRanges, IntervalFromTheFramesWhenFpsIsUnknown) {
  const auto f = frames_with({"a", "a", "b"}, 4.0, 1.0);  // 1.0, 1.25, 1.5
  const auto r = label_ranges_from_frames(f, 0.0);
  ASSERT_EQ(r.size(), 2u);
  EXPECT_DOUBLE_EQ(r[0].start, 0.875);
  EXPECT_DOUBLE_EQ(r[0].end, 1.375);
  EXPECT_DOUBLE_EQ(r[1].end, 1.625);
}

TEST(LabelRanges, NoLabelsGiveNoRanges) {
  EXPECT_TRUE(label_ranges_from_frames(frames_with({"", ""}, 10.0), 10.0).empty());
  EXPECT_TRUE(label_ranges_from_frames({}, 10.0).empty());
}

TEST(LabelRanges, TextReadsBackExactly) {
  const auto f = frames_with({"M1", "M1", "M2+M5", "rest"}, 30.0, 0.1);
  const auto r = label_ranges_from_frames(f, 30.0);
  const std::string text = label_ranges_text(r, "made by a test\nsecond line");
  EXPECT_EQ(text.rfind("# made by a test\n# second line\nstart,end,label\n", 0), 0u) << text;
  const auto back = parse_label_ranges(text, "r.csv");
  ASSERT_EQ(back.size(), r.size());
  for (std::size_t i = 0; i < r.size(); ++i) {
    EXPECT_EQ(back[i].start, r[i].start);  // bit for bit
    EXPECT_EQ(back[i].end, r[i].end);
    EXPECT_EQ(back[i].label, r[i].label);
  }
}

TEST(LabelRanges, TextRefusesWhatTheReaderWouldRefuse) {
  EXPECT_THROW(label_ranges_text(std::vector<LabelRange>{{0, 1, "a,b", 0}}), Error);
  EXPECT_THROW(label_ranges_text(std::vector<LabelRange>{{1, 1, "a", 0}}), Error);
  EXPECT_THROW(label_ranges_text(std::vector<LabelRange>{{0, 2, "a", 0}, {1, 3, "b", 0}}), Error);
  EXPECT_THROW(label_ranges_text(std::vector<LabelRange>{{0, 1, "", 0}}), Error);
}
