// Sequences from frames: resampling by time, gap filling, missing data, normalisation.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>

#include "base/error.hpp"
#include "core/resample.hpp"

using namespace mimic;

namespace {

Frame frame2(double t, std::initializer_list<std::pair<double, double>> pts) {
  Frame f;
  f.time = t;
  for (auto [x, y] : pts) f.markers.push_back(Marker::at(x, y));
  return f;
}

std::string error_of(const std::function<void()>& fn) {
  try {
    fn();
  } catch (const Error& e) {
    return e.what();
  }
  return "(no error)";
}

}  // namespace

TEST(SeqResample, InterpolatesOnTimestampsNotIndices) {
  Layout l({"a"}, 2);
  // x = t^2 sampled at irregular times; between samples the resampler interpolates linearly.
  std::vector<Frame> f = {frame2(0.0, {{0, 0}}), frame2(1.0, {{1, 10}}), frame2(3.0, {{9, 30}})};
  Sequence s = resample(l, f, 3);
  ASSERT_EQ(s.X.cols(), 3);
  EXPECT_DOUBLE_EQ(s.X(0, 0), 0.0);
  // tau = 1.5 lies a quarter of the way from t=1 to t=3: 1 + 0.25 * 8 = 3 (index-based
  // resampling would give the middle sample, 1).
  EXPECT_DOUBLE_EQ(s.X(0, 1), 3.0);
  EXPECT_DOUBLE_EQ(s.X(1, 1), 15.0);
  EXPECT_DOUBLE_EQ(s.X(0, 2), 9.0);
  EXPECT_DOUBLE_EQ(s.t_begin, 0.0);
  EXPECT_DOUBLE_EQ(s.t_end, 3.0);
}

TEST(SeqResample, LinearMotionIsExactAtAnyTimes) {
  Layout l({"a", "b"}, 3);
  const std::vector<double> times = {0.2, 0.21, 0.5, 0.52, 0.9, 1.7, 1.71, 2.2};
  std::vector<Frame> f;
  for (double t : times) {
    Frame fr(2);
    fr.time = t;
    fr.markers[0] = Marker::at(3 * t + 1, -2 * t, 0.5 * t);
    fr.markers[1] = Marker::at(7, 8 * t, 9);
    f.push_back(fr);
  }
  Sequence s = resample(l, f, 16);
  for (int j = 0; j < 16; ++j) {
    const double tau = 0.2 + 2.0 * j / 15.0;
    EXPECT_NEAR(s.X(0, j), 3 * tau + 1, 1e-12);
    EXPECT_NEAR(s.X(1, j), -2 * tau, 1e-12);
    EXPECT_NEAR(s.X(2, j), 0.5 * tau, 1e-12);
    EXPECT_NEAR(s.X(4, j), 8 * tau, 1e-12);
  }
}

TEST(SeqResample, RefusesBadInput) {
  Layout l({"a"}, 2);
  std::vector<Frame> f = {frame2(0.0, {{0, 0}}), frame2(1.0, {{1, 1}})};
  EXPECT_THROW(resample(l, std::span(f).first(1), 4), Error);
  EXPECT_THROW(resample(l, f, 1), Error);
  f[1].time = 0.0;
  EXPECT_EQ(error_of([&] { resample(l, f, 4); }),
            "resample: frame 1 at 0 s is not after frame 0 at 0 s");
  f[1].time = 1.0;
  f[1].markers[0] = Marker{};
  EXPECT_EQ(error_of([&] { resample(l, f, 4); }), "resample: marker 'a' missing in frame 1");
}

TEST(SeqGaps, FillsShortGapsLinearlyInTime) {
  Layout l({"a", "b"}, 2);
  std::vector<Frame> f;
  for (double t : {0.0, 0.1, 0.15, 0.3, 0.4}) f.push_back(frame2(t, {{10 * t, 1}, {5, 5}}));
  f[1].markers[0] = Marker{};  // a missing at 0.1 and 0.15: between sightings at 0 and 0.3
  f[2].markers[0] = Marker{};
  f[0].markers[1] = Marker{};  // b missing at the start: held from 0.1
  f[4].markers[1] = Marker{};  // and at the end: held from 0.3
  auto filled = fill_gaps(l, f, 0.3);
  ASSERT_TRUE(filled);
  EXPECT_NEAR((*filled)[1].markers[0].p[0], 1.0, 1e-12);
  EXPECT_NEAR((*filled)[2].markers[0].p[0], 1.5, 1e-12);
  EXPECT_TRUE((*filled)[2].markers[0].visible);
  EXPECT_EQ((*filled)[2].markers[0].confidence, 0.0);
  EXPECT_EQ((*filled)[0].markers[1].p[0], 5.0);
  EXPECT_EQ((*filled)[4].markers[1].p[1], 5.0);
  EXPECT_EQ((*filled)[3].markers[0].confidence, 1.0);  // seen samples untouched

  std::string why;
  EXPECT_FALSE(fill_gaps(l, f, 0.25, &why));
  EXPECT_EQ(why, "marker 'a' is missing between 0 s and 0.3 s, a gap of 0.3 s (max-gap 0.25 s)");
  f[1].markers[0] = Marker::at(1, 1);
  f[2].markers[0] = Marker::at(1.5, 1);
  f[1].markers[1] = Marker{};
  EXPECT_FALSE(fill_gaps(l, f, 0.12, &why));
  EXPECT_EQ(why, "marker 'b' is missing for the first 0.15 s of the segment (max-gap 0.12 s)");
  for (Frame& fr : f) fr.markers[1] = Marker{};
  EXPECT_FALSE(fill_gaps(l, f, 10, &why));
  EXPECT_EQ(why, "marker 'b' is missing in the whole segment");
}

TEST(SeqPrepare, DropsSegmentsWithTooMuchMissingAndSaysWhy) {
  Layout l({"a", "b"}, 2);
  std::vector<Frame> f;
  for (int j = 0; j < 10; ++j) f.push_back(frame2(j * 0.1, {{double(j), 0}, {0, double(j)}}));
  PrepareConfig c;
  c.frames = 4;
  c.max_gap = 1.0;
  c.max_missing = 0.1;
  f[3].markers[0] = Marker{};
  f[4].markers[0] = Marker{};  // 2 of 20 samples: 10%, allowed
  Prepared p = prepare(l, f, c, "M1");
  ASSERT_TRUE(p.ok()) << p.message;
  EXPECT_DOUBLE_EQ(p.missing_fraction, 0.1);
  EXPECT_EQ(p.sequence->label, "M1");
  EXPECT_NEAR(p.sequence->X(0, 1), 3.0, 1e-12);  // filled a at t=0.3 exactly
  f[5].markers[1] = Marker{};                    // 15%
  p = prepare(l, f, c);
  EXPECT_FALSE(p.ok());
  EXPECT_EQ(p.reason, DropReason::missing);
  EXPECT_EQ(p.message, "15% of the marker samples are missing (max-missing 10%)");
  EXPECT_EQ(error_of([&] { prepare_or_throw(l, f, c); }),
            "too much missing: 15% of the marker samples are missing (max-missing 10%)");
  c.max_missing = 0.5;
  c.max_gap = 0.25;
  p = prepare(l, f, c);
  EXPECT_EQ(p.reason, DropReason::gap);
  p = prepare(l, std::span(f).first(1), c);
  EXPECT_EQ(p.reason, DropReason::too_few_frames);
  EXPECT_EQ(p.message, "1 frame, at least 2 are needed");
}

namespace {

// A 5-marker 2D body moving non-linearly, at irregular times, with a few missing samples.
std::vector<Frame> wobbly_motion(double scale, double dx, double dy) {
  std::vector<Frame> f;
  const double base[5][2] = {{0, 0}, {0, 2}, {-1.5, 3}, {1.5, 3.2}, {0, 5}};
  double t = 0.3;
  for (int j = 0; j < 40; ++j) {
    t += 0.04 + 0.03 * std::sin(1.7 * j) * std::sin(1.7 * j);
    Frame fr;
    fr.time = t;
    for (int k = 0; k < 5; ++k) {
      double x = base[k][0] + 0.4 * std::sin(t * (k + 1)) + 0.3 * t;  // the body travels in x
      double y = base[k][1] + 0.2 * std::cos(2 * t + k);
      fr.markers.push_back(Marker::at(scale * x + dx, scale * y + dy));
    }
    if (j % 7 == 3) fr.markers[j % 5] = Marker{};
    f.push_back(fr);
  }
  return f;
}

}  // namespace

TEST(SeqNormalise, ScaledAndTranslatedMotionGivesTheSameSequence) {
  Layout l({"hip", "neck", "lhand", "rhand", "head"}, 2);
  PrepareConfig c;
  c.frames = 16;
  c.max_gap = 0.5;
  c.normalise = {Normalisation::root_scale, "hip", RootReference::frame, "hip", "head"};
  auto a = wobbly_motion(1.0, 0.0, 0.0);
  auto b = wobbly_motion(37.5, 412.0, -96.25);
  Sequence sa = prepare_or_throw(l, a, c);
  Sequence sb = prepare_or_throw(l, b, c);
  ASSERT_EQ(sa.X.cols(), 16);
  EXPECT_LT((sa.X - sb.X).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_EQ(sa.X.row(0).cwiseAbs().maxCoeff(), 0.0);  // root at the origin in every frame
  // The unnormalised sequences really differ.
  c.normalise.mode = Normalisation::none;
  EXPECT_GT((prepare_or_throw(l, a, c).X - prepare_or_throw(l, b, c).X).cwiseAbs().maxCoeff(), 1);

  // First-frame reference keeps the travel, still invariant.
  c.normalise = {Normalisation::root_scale, "hip", RootReference::first, "hip", "head"};
  sa = prepare_or_throw(l, a, c);
  sb = prepare_or_throw(l, b, c);
  EXPECT_LT((sa.X - sb.X).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_EQ(sa.X(0, 0), 0.0);
  EXPECT_GT(sa.X(0, 15), 0.1);  // the hip travelled right

  // Root only: invariant to translation, not to scale.
  c.normalise = {Normalisation::root, "hip", RootReference::frame, "", ""};
  auto t = wobbly_motion(1.0, -55.0, 1e3);
  EXPECT_LT((prepare_or_throw(l, a, c).X - prepare_or_throw(l, t, c).X).cwiseAbs().maxCoeff(),
            1e-12);
}

TEST(SeqNormalise, ZeroBodyLengthIsDroppedAndConfigErrorsNameTheField) {
  Layout l({"a", "b"}, 2);
  std::vector<Frame> f = {frame2(0, {{1, 1}, {1, 1}}), frame2(1, {{2, 2}, {2, 2}})};
  PrepareConfig c;
  c.normalise = {Normalisation::root_scale, "a", RootReference::frame, "a", "b"};
  Prepared p = prepare(l, f, c);
  EXPECT_EQ(p.reason, DropReason::degenerate);
  EXPECT_EQ(p.message, "body length between 'a' and 'b' is 0");
  c.normalise.root = "hip";
  EXPECT_EQ(error_of([&] { prepare(l, f, c); }),
            "root-marker: marker 'hip' is not in the layout (a,b)");
  c.normalise.root = "a";
  c.normalise.scale_b = "a";
  EXPECT_EQ(error_of([&] { prepare(l, f, c); }),
            "scale-markers: the two markers must differ, both are 'a'");
  c.normalise.mode = Normalisation::none;
  c.frames = 1;
  EXPECT_EQ(error_of([&] { prepare(l, f, c); }), "frames: q must be at least 2, not 1");
}

TEST(SeqNormalise, DenormaliseGivesBackTheStreamsCoordinates) {
  // What lda-synth relies on: prepare()'s transform undoes the normalisation, for every mode and
  // reference, to rounding; the same frames prepared without normalisation are the reference.
  Layout l({"hip", "neck", "lhand", "rhand", "head"}, 2);
  const auto frames = wobbly_motion(37.5, 412.0, -96.25);
  PrepareConfig raw;
  raw.frames = 16;
  raw.max_gap = 0.5;
  const Sequence want = prepare_or_throw(l, frames, raw);
  for (const NormaliseConfig& n : std::vector<NormaliseConfig>{
           {Normalisation::root, "hip", RootReference::frame, "", ""},
           {Normalisation::root, "hip", RootReference::first, "", ""},
           {Normalisation::root_scale, "hip", RootReference::frame, "hip", "head"},
           {Normalisation::root_scale, "hip", RootReference::first, "hip", "head"},
           {Normalisation::centroid_scale, "", RootReference::frame, "", ""},
           {Normalisation::centroid_scale, "", RootReference::first, "", ""}}) {
    PrepareConfig c = raw;
    c.normalise = n;
    Prepared p = prepare(l, frames, c);
    ASSERT_TRUE(p.ok()) << p.message;
    const std::string what =
        std::string(to_string(n.mode)) + " reference " + to_string(n.reference);
    EXPECT_GT((p.sequence->X - want.X).cwiseAbs().maxCoeff(), 1.0) << what;  // really normalised
    EXPECT_FALSE(p.transform.identity()) << what;
    EXPECT_EQ(p.transform.origin.cols(), 16) << what;
    Eigen::MatrixXd X = p.sequence->X;
    denormalise(l, X, p.transform);
    EXPECT_LT((X - want.X).cwiseAbs().maxCoeff(), 1e-9) << what;
  }
  // none: the identity, nothing to undo.
  Prepared p = prepare(l, frames, raw);
  EXPECT_TRUE(p.transform.identity());
  // Shapes that do not fit are refused, naming them.
  PrepareConfig c = raw;
  c.normalise = {Normalisation::centroid_scale, "", RootReference::first, "", ""};
  p = prepare(l, frames, c);
  Eigen::MatrixXd short_X = p.sequence->X.leftCols(8);
  EXPECT_EQ(error_of([&] { denormalise(l, short_X, p.transform); }),
            "denormalise: the origin is 2 x 16, the sequence needs 2 x 8");
}
