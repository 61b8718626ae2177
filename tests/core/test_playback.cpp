// Playback: resampling by time, transitions and chains whose marker speed is bounded.
#include <gtest/gtest.h>

#include <cmath>

#include "base/error.hpp"
#include "core/blend.hpp"
#include "core/lda.hpp"
#include "core/playback.hpp"
#include "synth_test_data.hpp"

using namespace mimic;
using synth_test::Figure;

namespace {

Sequence ramp(int frames, double t_end) {
  Sequence s;
  s.X.resize(2, frames);
  for (int j = 0; j < frames; ++j) {
    s.X(0, j) = 10.0 + 2.0 * j;
    s.X(1, j) = -5.0 * j;
  }
  s.t_end = t_end;
  s.label = "ramp";
  return s;
}

}  // namespace

TEST(Resample, LinearDataStaysExactWithBothInterpolations) {
  const Sequence s = ramp(5, 2.0);
  for (Interpolation in : {Interpolation::kLinear, Interpolation::kCubic}) {
    const Sequence r = resample(s, 17, -1.0, in);
    ASSERT_EQ(r.X.cols(), 17);
    EXPECT_EQ(r.t_begin, 0.0);
    EXPECT_EQ(r.t_end, 2.0);
    EXPECT_EQ(r.label, "ramp");
    for (int j = 0; j < 17; ++j) {
      const double pos = 4.0 * j / 16.0;  // in input frames
      EXPECT_NEAR(r.X(0, j), 10.0 + 2.0 * pos, 1e-12);
      EXPECT_NEAR(r.X(1, j), -5.0 * pos, 1e-12);
    }
    // Same count is the identity; one frame holds the first.
    EXPECT_LT((resample(s, 5, -1.0, in).X - s.X).norm(), 1e-12);
    EXPECT_EQ(resample(s, 1, -1.0, in).X, s.X.col(0));
  }
}

TEST(Resample, CubicPassesThroughFramesAndNeverOvershoots) {
  Sequence s;
  s.X.resize(1, 6);
  s.X << 0, 0, 10, 10, 10, 0;  // a step: a plain cubic spline would overshoot both plateaus
  s.t_end = 1.0;
  const Sequence r = resample(s, 51, -1.0, Interpolation::kCubic);
  for (int j = 0; j < 6; ++j) EXPECT_NEAR(r.X(0, 10 * j), s.X(0, j), 1e-12);
  EXPECT_GE(r.X.minCoeff(), 0.0);
  EXPECT_LE(r.X.maxCoeff(), 10.0);
  // Monotone between frames 1 and 2.
  for (int j = 11; j <= 20; ++j) EXPECT_GE(r.X(0, j), r.X(0, j - 1));
}

TEST(Resample, AtRateAndDuration) {
  const Sequence s = ramp(16, 4.0);  // 16 frames over 4 s
  const Sequence r = resample_at_rate(s, 30.0);
  EXPECT_EQ(r.X.cols(), 121);
  EXPECT_DOUBLE_EQ(r.t_end, 4.0);
  const Sequence fast = resample_at_rate(s, 25.0, 2.0);  // twice as fast
  EXPECT_EQ(fast.X.cols(), 51);
  EXPECT_DOUBLE_EQ(fast.t_end, 2.0);
  EXPECT_NEAR(fast.X(0, 50), s.X(0, 15), 1e-12);
  const Sequence longer = resample(s, 40, 10.0);
  EXPECT_DOUBLE_EQ(longer.t_end, 10.0);
  EXPECT_THROW(resample(s, 0), Error);
  EXPECT_THROW(resample_at_rate(s, 0.0), Error);
  Sequence bad = s;
  bad.X(0, 3) = kNaN;
  EXPECT_THROW(resample(bad, 10), Error);
  EXPECT_THROW(resample(Sequence{}, 10), Error);
}

TEST(Transition, BoundedSpeedAndExactEnds) {
  const Eigen::Vector4d a(0, 0, 100, 100), b(30, 40, 100, 100);  // marker 0 moves 50 units
  for (TransitionProfile p : {TransitionProfile::kMinimumJerk, TransitionProfile::kCosine}) {
    const Eigen::MatrixXd T = transition(a, b, 50.0, 20.0, 2, p);
    const double peak = p == TransitionProfile::kMinimumJerk ? 1.875 : M_PI / 2;
    // The shortest duration allowed by the bound, to a frame.
    EXPECT_EQ(T.cols(), Eigen::Index(std::ceil(50.0 * peak * 50.0 / 20.0)));
    EXPECT_EQ(Eigen::Vector4d(T.col(T.cols() - 1)), b);
    Eigen::MatrixXd with_a(4, T.cols() + 1);
    with_a << a, T;
    EXPECT_LE(max_marker_speed(with_a, 2, 50.0), 20.0);
    EXPECT_GT(max_marker_speed(with_a, 2, 50.0), 0.9 * 20.0);  // not needlessly slow
    // Starts and ends gently: the first and last steps are much smaller than the peak one.
    EXPECT_LT((with_a.col(1) - with_a.col(0)).norm(), 0.1 * 20.0 / 50.0);
    EXPECT_LT((with_a.col(T.cols()) - with_a.col(T.cols() - 1)).norm(), 0.1 * 20.0 / 50.0);
  }
  EXPECT_EQ(transition(a, a, 50.0, 20.0, 2, TransitionProfile::kCosine).cols(), 0);
  EXPECT_EQ(transition(a, a, 50.0, 20.0, 2, TransitionProfile::kCosine, 0.5).cols(), 25);
  EXPECT_THROW(transition(a, b, 50.0, 0.0, 2, TransitionProfile::kCosine), Error);
  EXPECT_THROW(transition(a, b, 50.0, 1.0, 3, TransitionProfile::kCosine), Error);  // 4 rows
}

TEST(Chain, StartsAndEndsAtRestWithBoundedSpeed) {
  const Figure fig;
  std::mt19937 rng(5);
  std::vector<Sequence> behaviours;
  for (int b : {2, 5, 3}) {
    double a[4];
    Figure::amplitudes_of(b, a);
    Sequence s = fig.perform(a, 16, rng, 0.5);
    s.label = "M" + std::to_string(b);
    // Start them away from the rest pose so a transition is needed.
    s.X.array() += 15.0;
    behaviours.push_back(std::move(s));
  }
  ChainOptions o;
  o.rate = 30.0;
  o.max_speed = 200.0;  // px/s
  o.hold_rest = 0.5;
  const ChainResult r = chain(fig.rest, behaviours, o);
  const Eigen::MatrixXd& X = r.sequence.X;
  EXPECT_EQ(r.sequence.label, "M2>M5>M3");
  EXPECT_EQ(Eigen::VectorXd(X.col(0)), fig.rest);
  EXPECT_EQ(Eigen::VectorXd(X.col(X.cols() - 1)), fig.rest);
  EXPECT_LE(max_marker_speed(X, 2, o.rate), o.max_speed);
  EXPECT_NEAR(r.sequence.t_end, double(X.cols() - 1) / 30.0, 1e-12);
  // Segments tile the sequence; every behaviour appears, between transitions.
  std::size_t next = 0, seen = 0;
  for (std::size_t k = 0; k < r.segments.size(); ++k) {
    const auto& seg = r.segments[k];
    EXPECT_EQ(seg.first, next);
    next += seg.frames;
    if (seg.kind == ChainSegment::Kind::kBehaviour) {
      EXPECT_EQ(seg.label, behaviours[seen].label);
      EXPECT_EQ(r.segments[k - 1].kind, ChainSegment::Kind::kTransition);
      EXPECT_EQ(r.segments[k + 1].kind, ChainSegment::Kind::kTransition);
      EXPECT_GE(seg.stretch, 1.0);
      ++seen;
    }
  }
  EXPECT_EQ(next, std::size_t(X.cols()));
  EXPECT_EQ(seen, 3u);
}

TEST(Chain, SlowsDownBehavioursFasterThanTheBound) {
  const Figure fig;
  std::mt19937 rng(9);
  double a[4];
  Figure::amplitudes_of(3, a);
  Sequence s = fig.perform(a, 16, rng, 0.0);
  s.label = "M3";
  s.t_end = 1.0;  // both arms up and down in one second: far too fast for 60 px/s
  ChainOptions o;
  o.max_speed = 60.0;
  const double native = max_marker_speed(resample_at_rate(s, o.rate).X, 2, o.rate);
  ASSERT_GT(native, o.max_speed);
  const ChainResult r = chain(fig.rest, {s}, o);
  EXPECT_LE(max_marker_speed(r.sequence.X, 2, o.rate), o.max_speed);
  const auto it = std::find_if(r.segments.begin(), r.segments.end(), [](const ChainSegment& g) {
    return g.kind == ChainSegment::Kind::kBehaviour;
  });
  ASSERT_NE(it, r.segments.end());
  EXPECT_GT(it->stretch, native / o.max_speed * 0.95);
  o.stretch_to_speed = false;
  EXPECT_THROW(chain(fig.rest, {s}, o), Error);
}

TEST(Chain, DirectTransitionsWhenNotViaRest) {
  Sequence a = ramp(5, 1.0), b = ramp(5, 1.0);
  b.X.array() += 50.0;
  b.label = "b";
  ChainOptions o;
  o.max_speed = 40.0;
  o.via_rest = false;
  o.min_transition = 0.0;
  const Eigen::Vector2d rest(10.0, 0.0);  // a starts at rest
  const ChainResult r = chain(rest, {a, b}, o);
  int transitions = 0;
  for (const auto& g : r.segments) transitions += g.kind == ChainSegment::Kind::kTransition;
  EXPECT_EQ(transitions, 2);  // a's end -> b's start, b's end -> rest (a starts at rest)
  EXPECT_LE(max_marker_speed(r.sequence.X, 2, o.rate), o.max_speed);
  EXPECT_EQ(Eigen::VectorXd(r.sequence.X.col(r.sequence.X.cols() - 1)), rest);
  // Bad input.
  EXPECT_THROW(chain(Eigen::VectorXd::Zero(3), {a}, o), Error);
  EXPECT_THROW(chain(Eigen::VectorXd::Zero(4), {a}, o), Error);  // rows differ
  o.max_speed = 0.0;
  EXPECT_THROW(chain(rest, {a}, o), Error);
}

TEST(Chain, PlaysSynthesisedBlendsAtAnyRate) {
  // From the model to playback: blends of the figure's behaviours, resampled to 25 fps and
  // chained from and back to the model's own rest pose under a 120 px/s bound.
  const Figure fig;
  std::mt19937 rng(12);
  LdaModel model(LdaOptions{SampleSpace::kSpatiotemporal, false});
  for (const auto& s : fig.training(3, 16, rng)) model.add(s);
  std::vector<Sequence> parts;
  for (const char* spec : {"M2+M5", "M1:0.5+M4", "M3"}) {
    Sequence s = blend(model, spec).sequence;
    s.t_end = 4.0;  // the training sequences' span
    parts.push_back(resample(s, 61, 4.0));
  }
  ChainOptions o;
  o.rate = 25.0;
  o.max_speed = 120.0;
  const Eigen::VectorXd rest = model.rest_pose();
  const ChainResult r = chain(rest, parts, o);
  EXPECT_EQ(r.sequence.label, "M2+M5>M1:0.5+M4>M3");
  EXPECT_LE(max_marker_speed(r.sequence.X, 2, o.rate), o.max_speed);
  EXPECT_EQ(Eigen::VectorXd(r.sequence.X.col(0)), rest);
  EXPECT_EQ(Eigen::VectorXd(r.sequence.X.col(r.sequence.X.cols() - 1)), rest);
  // About 3 x 4 s of behaviour at 25 fps plus transitions.
  EXPECT_GE(r.sequence.X.cols(), 3 * 100);
}
