// core/segment_stream.hpp: seqbuffer's settings, latency and reports without GStreamer. The
// settings must make the segmentation and preparation `mimic eval` makes (core/segment.hpp's
// segment_all with default_preparation), the latency must follow completion_latency_ns as a
// GStreamer LATENCY answer adds it (upstream's min and max plus ours), and each drop for missing
// data is reported once, then counted.
#include <gtest/gtest.h>

#include <cstdint>
#include <string>
#include <vector>

#include "base/error.hpp"
#include "core/preparation.hpp"
#include "core/segment_stream.hpp"

using namespace mimic;

namespace {

const Layout kLine({"a", "b", "c"}, 2);
constexpr std::uint64_t kMs = 1000000;
constexpr std::uint64_t kNone = SegmentLatency::kNone;

// `n` frames at 10 fps with label `label`, the markers moving; marker c missing from frame
// `hide_from` on when given.
std::vector<Frame> frames(std::size_t n, const std::string& label, double t0 = 0.0,
                          std::size_t hide_from = SIZE_MAX) {
  std::vector<Frame> out;
  for (std::size_t j = 0; j < n; ++j) {
    Frame f(3);
    f.time = t0 + double(j) / 10.0;
    f.markers[0] = Marker::at(double(j % 7), 1.0);
    f.markers[1] = Marker::at(1.0, double(j % 5));
    if (j < hide_from) f.markers[2] = Marker::at(2.0 + 0.1 * double(j), 3.0);
    f.label = label;
    out.push_back(f);
  }
  return out;
}

std::vector<SegmentResult> push_all(SegmentStream& s, const std::vector<Frame>& fs) {
  std::vector<SegmentResult> out;
  for (const Frame& f : fs) {
    SegmentStream::Pushed p = s.push(f, false);
    for (SegmentResult& r : p.results) out.push_back(std::move(r));
  }
  for (SegmentResult& r : s.flush()) out.push_back(std::move(r));
  return out;
}

}  // namespace

TEST(SegmentStream, DefaultSettingsAreTheCoreDefaults) {
  const SegmentConfig c = segment_config(SegmentSettings{});
  const SegmentConfig d;
  EXPECT_EQ(c.mode, d.mode);
  EXPECT_EQ(c.window.length, d.window.length);
  EXPECT_EQ(c.window.hop, d.window.hop);
  EXPECT_EQ(c.min_duration, d.min_duration);
  EXPECT_EQ(c.max_duration, d.max_duration);
  EXPECT_EQ(c.motion.threshold, d.motion.threshold);
  EXPECT_EQ(c.motion.hysteresis, d.motion.hysteresis);
  EXPECT_EQ(c.motion.still_time, d.motion.still_time);
  EXPECT_EQ(c.motion.still_threshold, d.motion.still_threshold);
  EXPECT_EQ(c.motion.hold_time, d.motion.hold_time);
  EXPECT_EQ(c.rest_label, d.rest_label);
  EXPECT_EQ(c.emit_partial, d.emit_partial);
  // The preparation is `mimic eval`'s default for every layout.
  for (const Layout& layout : {kLine, Layout({"a"}, 2), Layout({"hip_c", "head", "hand_l"}, 3)}) {
    const PrepareConfig p =
        preparation_from_properties(preparation_properties(SegmentSettings{}), layout);
    EXPECT_TRUE(same_preparation(p, default_preparation(layout))) << describe(p);
  }
}

TEST(SegmentStream, PreparationPropertiesReadBack) {
  SegmentSettings s;
  s.frames = 24;
  s.max_gap = 0.1;  // not exactly representable: must read back as the same double
  s.max_missing = 0.3;
  s.normalise = NormaliseSetting::root_scale;
  s.root_marker = "a";
  s.root_reference = ReferenceSetting::first;
  s.scale_markers = "a,c";
  const PrepareConfig p = preparation_from_properties(preparation_properties(s), kLine);
  EXPECT_EQ(p.frames, 24u);
  EXPECT_EQ(p.max_gap, 0.1);
  EXPECT_EQ(p.max_missing, 0.3);
  EXPECT_EQ(p.normalise.mode, Normalisation::root_scale);
  EXPECT_EQ(p.normalise.root, "a");
  EXPECT_EQ(p.normalise.reference, RootReference::first);
  EXPECT_EQ(p.normalise.scale_a, "a");
  EXPECT_EQ(p.normalise.scale_b, "c");
  // And the way back: seqbuffer_properties() of it gives the same preparation.
  EXPECT_TRUE(same_preparation(preparation_from_properties(seqbuffer_properties(p), kLine), p));
}

TEST(SegmentStream, ScaleMarkersMustBeTwoNames) {
  SegmentSettings s;
  EXPECT_FALSE(settings_problem(s));
  s.scale_markers = "a,b";
  EXPECT_FALSE(settings_problem(s));
  for (const char* bad : {"a", "a,b,c"}) {
    s.scale_markers = bad;
    const auto problem = settings_problem(s);
    ASSERT_TRUE(problem);
    EXPECT_NE(problem->find(std::string("got '") + bad + "'"), std::string::npos) << *problem;
  }
}

TEST(SegmentStream, CutsWhatSegmentAllCuts) {
  SegmentSettings s;
  s.mode = SegmentMode::labels;
  s.frames = 8;
  std::vector<Frame> fs = frames(12, "wave");
  for (const Frame& f : frames(9, "rest", 1.2)) fs.push_back(f);
  for (const Frame& f : frames(15, "kick", 2.1)) fs.push_back(f);
  SegmentStream stream(s, {});
  EXPECT_THROW(stream.push(fs[0], false), Error);  // no layout yet
  stream.start(kLine);
  ASSERT_TRUE(stream.started());
  const std::vector<SegmentResult> got = push_all(stream, fs);
  SegmentConfig c = segment_config(s);
  c.prepare = preparation_from_properties(preparation_properties(s), kLine);
  const std::vector<Sequence> want = segment_all(kLine, fs, c);
  ASSERT_EQ(want.size(), 2u);
  ASSERT_EQ(got.size(), want.size());
  for (std::size_t i = 0; i < want.size(); ++i) {
    ASSERT_TRUE(got[i].ok());
    EXPECT_EQ(got[i].sequence->label, want[i].label);
    EXPECT_EQ(got[i].sequence->X, want[i].X);
  }
  EXPECT_TRUE(stream.end_notices().empty());
}

TEST(SegmentStream, ADiscontinuityDiscardsTheSegmentInProgress) {
  SegmentSettings s;
  s.mode = SegmentMode::labels;
  SegmentStream stream(s, {});
  stream.start(kLine);
  const std::vector<Frame> fs = frames(20, "wave");
  for (std::size_t j = 0; j < 10; ++j) EXPECT_FALSE(stream.push(fs[j], j == 0).discarded);
  EXPECT_TRUE(stream.push(fs[10], true).discarded);
  // What is left is frames 10..19: one second, one segment.
  std::vector<SegmentResult> rest;
  for (std::size_t j = 11; j < fs.size(); ++j)
    for (SegmentResult& r : stream.push(fs[j], false).results) rest.push_back(std::move(r));
  for (SegmentResult& r : stream.flush()) rest.push_back(std::move(r));
  ASSERT_EQ(rest.size(), 1u);
  EXPECT_EQ(rest[0].frames, 10u);
  EXPECT_DOUBLE_EQ(rest[0].t_begin, fs[10].time);
}

TEST(SegmentStream, AFrameBackInTimeIsSkippedWithOneWarning) {
  SegmentStream stream(SegmentSettings{}, {});
  stream.start(kLine);
  const std::vector<Frame> fs = frames(5, "");
  EXPECT_FALSE(stream.push(fs[3], false).warning);
  const SegmentStream::Pushed p = stream.push(fs[1], false);
  ASSERT_TRUE(p.warning);
  EXPECT_EQ(p.warning->message, "Frames whose time does not increase are skipped");
  EXPECT_EQ(p.warning->detail, "first at 0.100000 s");
  EXPECT_FALSE(stream.push(fs[2], false).warning);
}

TEST(SegmentStream, MissingDataIsWarnedOncePerReasonThenSummed) {
  SegmentSettings s;
  s.mode = SegmentMode::labels;
  s.max_missing = 0.2;
  SegmentStream stream(s, {});
  stream.start(kLine);
  std::vector<Frame> fs;
  // Three segments with marker c missing from their third frame on (8 of 30 samples, over
  // max-missing), one good.
  for (int k = 0; k < 3; ++k)
    for (const Frame& f : frames(10, "m" + std::to_string(k), 1.0 * k, 2)) fs.push_back(f);
  for (const Frame& f : frames(10, "ok", 3.0)) fs.push_back(f);
  std::vector<std::string> warnings;
  std::size_t kept = 0;
  for (const SegmentResult& r : push_all(stream, fs)) {
    if (r.ok()) {
      ++kept;
      continue;
    }
    EXPECT_EQ(r.reason, DropReason::missing);
    if (const auto n = stream.dropped(r)) warnings.push_back(n->message + " | " + n->detail);
  }
  EXPECT_EQ(kept, 1u);
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_EQ(warnings[0].rfind("Dropped the segment 0.000-0.900 s: ", 0), 0u) << warnings[0];
  EXPECT_NE(warnings[0].find("| reason: too much missing"), std::string::npos) << warnings[0];
  EXPECT_EQ(stream.dropped(DropReason::missing), 3u);
  const std::vector<SegmentNotice> end = stream.end_notices();
  ASSERT_EQ(end.size(), 1u);
  EXPECT_EQ(end[0].message,
            "Dropped 3 of 4 segments for missing data: 3 with more than max-missing, 0 with a gap "
            "longer than max-gap, 0 with no body length");
  // A drop that is not for missing data (too short) is counted but not warned of.
  SegmentResult short_one;
  short_one.reason = DropReason::too_short;
  EXPECT_FALSE(stream.dropped(short_one));
  EXPECT_EQ(stream.dropped(DropReason::too_short), 1u);
}

TEST(SegmentStream, LabelsModeWithoutLabelsSaysSo) {
  SegmentSettings s;
  s.mode = SegmentMode::labels;
  s.rest_label = "idle";
  SegmentStream stream(s, {});
  stream.start(kLine);
  EXPECT_TRUE(push_all(stream, frames(30, "")).empty());
  const std::vector<SegmentNotice> end = stream.end_notices();
  ASSERT_EQ(end.size(), 1u);
  EXPECT_EQ(end[0].message, "mode=labels, but no frame had a behaviour label: no sequences");
  EXPECT_EQ(end[0].detail.rfind("30 frames; ", 0), 0u) << end[0].detail;
  EXPECT_NE(end[0].detail.find("rest-label is 'idle'"), std::string::npos);
  // Stopped (a new layout coming): nothing to say of frames no segmenter holds.
  stream.stop();
  EXPECT_FALSE(stream.started());
  EXPECT_TRUE(stream.end_notices().empty());
}

TEST(SegmentStream, VideoTakesItsLayoutFromTheFirstMeta) {
  SegmentStream stream(SegmentSettings{}, {});
  const SegmentStream::MetaSource source{"MimicTruthMeta", "meta=truth"};
  // Before any meta: skipped, said once, and at the end if no meta ever came.
  SegmentStream::VideoFrame v = stream.video_frame(nullptr, Frame(), 0.0, "", source);
  EXPECT_FALSE(v.frame);
  ASSERT_TRUE(v.warning);
  EXPECT_EQ(v.warning->message,
            "Video buffers without MimicTruthMeta are skipped until one carries the layout");
  EXPECT_EQ(v.warning->detail, "meta=truth");
  EXPECT_FALSE(stream.video_frame(nullptr, Frame(), 0.04, "", source).warning);
  std::vector<SegmentNotice> end = stream.end_notices();
  ASSERT_EQ(end.size(), 1u);
  EXPECT_EQ(end[0].message, "No video buffer carried marker meta: no sequences");
  EXPECT_EQ(end[0].detail, "2 buffers skipped");
  // The first meta's layout starts the stream; its frame gets the label meta when it has none.
  stream.start(kLine);
  Frame f = frames(1, "")[0];
  v = stream.video_frame(&kLine, f, 0.08, "wave", source);
  ASSERT_TRUE(v.frame);
  EXPECT_EQ(v.frame->label, "wave");
  EXPECT_EQ(v.frame->markers[0].p[0], f.markers[0].p[0]);
  EXPECT_EQ(v.frame->markers[0].p[1], f.markers[0].p[1]);
  f.label = "own";
  EXPECT_EQ(stream.video_frame(&kLine, f, 0.08, "wave", source).frame->label, "own");
  // A buffer without meta: every marker missing, at the buffer's time.
  v = stream.video_frame(nullptr, Frame(), 0.12, "", source);
  ASSERT_TRUE(v.frame);
  EXPECT_EQ(v.frame->markers.size(), 3u);
  EXPECT_FALSE(v.frame->markers[0].visible || v.frame->markers[2].visible);
  EXPECT_DOUBLE_EQ(v.frame->time, 0.12);
  // Another layout within the stream is an error naming both.
  const Layout other({"x", "y"}, 2);
  v = stream.video_frame(&other, Frame(2), 0.16, "", source);
  EXPECT_FALSE(v.frame);
  ASSERT_TRUE(v.error);
  EXPECT_EQ(v.error->detail, "was a,b,c, now x,y");
  EXPECT_TRUE(stream.end_notices().empty());  // a layout came
}

TEST(SegmentStream, StartRefusesSettingsTheLayoutCannotMeet) {
  SegmentSettings s;
  s.normalise = NormaliseSetting::root;
  s.root_marker = "tail";
  SegmentStream stream(s, {});
  EXPECT_THROW(stream.start(kLine), Error);
  EXPECT_FALSE(stream.started());
}

TEST(SegmentLatency, AddsOursToUpstreams) {
  SegmentSettings s;
  s.mode = SegmentMode::motion;
  s.max_duration = 2.0;
  SegmentLatency l(segment_config(s));
  EXPECT_FALSE(l.set_interval(40 * kMs));  // nothing reported yet
  // max-duration + one frame, on top of upstream's 10 ms .. 500 ms.
  const SegmentLatency::Answer a = l.answer(10 * kMs, 500 * kMs);
  EXPECT_EQ(a.own, 2040 * kMs);
  EXPECT_EQ(a.min, 2050 * kMs);
  EXPECT_EQ(a.max, 2540 * kMs);
  // Upstream without a maximum stays without one.
  EXPECT_EQ(l.answer(0, kNone).max, kNone);
}

TEST(SegmentLatency, WindowsInFramesNeedTheirFrames) {
  SegmentSettings s;
  s.window_frames = 30;
  SegmentLatency l(segment_config(s));
  EXPECT_FALSE(l.set_interval(kMs * 100));
  EXPECT_EQ(l.own(), 29 * 100 * kMs);  // complete with its last frame
}

TEST(SegmentLatency, UnboundedSegmentsMakeTheMaximumUnlimited) {
  SegmentSettings s;
  s.mode = SegmentMode::labels;
  s.max_duration = 0.0;
  SegmentLatency l(segment_config(s));
  const SegmentLatency::Answer a = l.answer(10 * kMs, 500 * kMs);
  EXPECT_EQ(a.own, kNone);
  EXPECT_EQ(a.min, 10 * kMs);  // nothing can be added
  EXPECT_EQ(a.max, kNone);
}

TEST(SegmentLatency, AChangedIntervalAfterAnAnswerAsksForANewOne) {
  SegmentSettings s;
  s.mode = SegmentMode::motion;
  s.max_duration = 1.0;
  SegmentLatency l(segment_config(s));
  EXPECT_FALSE(l.set_interval(100 * kMs));
  EXPECT_EQ(l.answer(0, kNone).own, 1100 * kMs);
  EXPECT_FALSE(l.set_interval(100 * kMs));  // the same interval
  EXPECT_TRUE(l.set_interval(50 * kMs));    // 1100 ms reported, 1050 ms now
  EXPECT_EQ(l.own(), 1050 * kMs);
  // A new run forgets what was reported and the interval.
  l.restart(segment_config(s));
  EXPECT_EQ(l.interval(), kNone);
  EXPECT_FALSE(l.set_interval(20 * kMs));
  EXPECT_EQ(l.own(), 1020 * kMs);
}
