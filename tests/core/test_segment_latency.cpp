// The segmenter's latency bound (core/segment.hpp, completion_latency_ns): what seqbuffer adds to
// a pipeline's latency. Checked against the Segmenter itself: no segment is ever completed later
// after its first frame than the bound, and some segment takes nearly all of it.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "core/segment.hpp"

using namespace mimic;

namespace {

const Layout kLine({"a", "b"}, 2);
constexpr std::uint64_t kSecond = 1000000000;

// Frames at `fps` with the labels of `runs` (label, frame count) one after another.
std::vector<Frame> labelled_frames(double fps,
                                   const std::vector<std::pair<std::string, int>>& runs) {
  std::vector<Frame> out;
  for (const auto& [label, n] : runs)
    for (int k = 0; k < n; ++k) {
      const std::size_t j = out.size();
      Frame f(2);
      f.time = double(j) / fps;
      f.markers[0] = Marker::at(double(j % 7), 1.0);
      f.markers[1] = Marker::at(1.0, double(j % 5));
      f.label = label;
      out.push_back(f);
    }
  return out;
}

// The longest time, in ns, from a completed segment's first frame to the frame that completed it.
std::uint64_t longest_wait(const SegmentConfig& c, const std::vector<Frame>& frames) {
  Segmenter s(kLine, c);
  double longest = 0.0;
  std::size_t completed = 0;
  for (const Frame& f : frames)
    for (const SegmentResult& r : s.push(f)) {
      longest = std::max(longest, f.time - r.t_begin);
      ++completed;
    }
  EXPECT_GT(completed, 2u);
  return std::uint64_t(std::llround(longest * 1e9));
}

}  // namespace

TEST(SeqLatency, WindowsInSecondsWaitTheirLengthAndOneFrame) {
  SegmentConfig c;
  c.mode = SegmentMode::window;
  c.window.length = 1.0;
  c.window.hop = 0.5;
  c.prepare.frames = 4;
  const std::uint64_t fi = kSecond / 25;
  ASSERT_EQ(completion_latency_ns(c, fi), kSecond + fi);
  EXPECT_EQ(completion_latency_ns(c, 0), kSecond);  // frame interval unknown: counted as 0
  const std::uint64_t wait = longest_wait(c, labelled_frames(25.0, {{"", 250}}));
  EXPECT_LE(wait, *completion_latency_ns(c, fi));
  EXPECT_GE(wait + fi, *completion_latency_ns(c, fi));
}

TEST(SeqLatency, WindowsInFramesWaitAllButOneFrame) {
  SegmentConfig c;
  c.mode = SegmentMode::window;
  c.window.length_frames = 16;
  c.window.hop_frames = 4;
  c.prepare.frames = 4;
  // 25 fps: the interval is a whole number of ns (at 30 fps it is rounded down to 33333333 ns,
  // and the bound of 15 intervals falls 5 ns short of the 0.5 s the frames really take).
  const std::uint64_t fi = kSecond / 25;
  ASSERT_EQ(completion_latency_ns(c, fi), 15 * fi);
  EXPECT_EQ(completion_latency_ns(c, 0), 0u);
  const std::uint64_t wait = longest_wait(c, labelled_frames(25.0, {{"", 200}}));
  EXPECT_EQ(wait, *completion_latency_ns(c, fi));
}

TEST(SeqLatency, LabelledRunsWaitAtMostMaxDurationAndOneFrame) {
  SegmentConfig c;
  c.mode = SegmentMode::labels;
  c.max_duration = 2.0;
  c.min_duration = 0.1;
  c.prepare.frames = 4;
  const std::uint64_t fi = kSecond / 20;
  ASSERT_EQ(completion_latency_ns(c, fi), 2 * kSecond + fi);
  // Long runs are cut at max-duration; short ones end with the next label.
  const std::uint64_t wait =
      longest_wait(c, labelled_frames(20.0, {{"A", 130}, {"B", 10}, {"A", 45}, {"rest", 5}}));
  EXPECT_LE(wait, *completion_latency_ns(c, fi));
  EXPECT_GE(wait + fi, *completion_latency_ns(c, fi));
}

TEST(SeqLatency, NoBoundWithoutMaxDuration) {
  SegmentConfig c;
  c.mode = SegmentMode::motion;
  c.max_duration = 0.0;
  EXPECT_FALSE(completion_latency_ns(c, kSecond / 30).has_value());
  c.mode = SegmentMode::labels;
  EXPECT_FALSE(completion_latency_ns(c, kSecond / 30).has_value());
  c.max_duration = 0.5;
  EXPECT_EQ(completion_latency_ns(c, kSecond / 30), kSecond / 2 + kSecond / 30);
}
