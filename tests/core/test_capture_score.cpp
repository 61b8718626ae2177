// The capture benchmark's scoring (core/capture_score.hpp) on hand-made truths: each report is
// counted the way docs/benchmarks.md says (found within max(2.5 px, 0.75 r), a swap when at
// another marker, invented otherwise, hidden reports apart, reappearances met in that frame).
#include <gtest/gtest.h>

#include "core/capture_score.hpp"

using namespace mimic;
using namespace mimic::capture;

namespace {

// Two markers 40 px apart, radius 6 (gate 4.5 px).
FrameTruth two(bool a_visible, bool b_visible, bool bump = false) {
  FrameTruth t;
  t.markers = {MarkerTruth{100, 100, 6, a_visible ? 1.0 : 0.2, a_visible},
               MarkerTruth{140, 100, 6, b_visible ? 1.0 : 0.2, b_visible}};
  t.bump = bump;
  return t;
}

Frame report(std::optional<std::array<double, 2>> a, std::optional<std::array<double, 2>> b) {
  Frame f(2);
  if (a) f.markers[0] = Marker::at((*a)[0], (*a)[1]);
  if (b) f.markers[1] = Marker::at((*b)[0], (*b)[1]);
  return f;
}

}  // namespace

TEST(CaptureScore, FoundSwappedInventedAndHidden) {
  Scorer s;
  s.frame(two(true, true), report({{101, 100}}, {{140, 103}}));   // both found (1 px, 3 px)
  s.frame(two(true, true), report({{140, 101}}, {{100, 100}}));   // both at the other: 2 swaps
  s.frame(two(true, true), report({{110, 100}}, std::nullopt));   // a at nothing, b missed
  s.frame(two(false, true), report({{100, 100}}, {{140, 100}}));  // a hidden yet reported
  const Score& r = s.score();
  EXPECT_EQ(r.frames, 4);
  EXPECT_EQ(r.visible, 7);
  EXPECT_EQ(r.found, 3);
  EXPECT_EQ(r.swaps, 2);
  EXPECT_EQ(r.wrong, 1);
  EXPECT_EQ(r.hidden, 1);
  EXPECT_EQ(r.hidden_reported, 1);
  EXPECT_EQ(r.invented(), 2);
  EXPECT_NEAR(r.mean_error(), (1.0 + 3.0 + 0.0) / 3, 1e-6);
  EXPECT_NEAR(r.percentile(1.0), 3.0, 1e-6);
  EXPECT_NEAR(r.percentile(0.0), 0.0, 1e-6);
  const std::string missed = Targets{}.missed(r);
  EXPECT_NE(missed.find("identity swaps"), std::string::npos) << missed;
  EXPECT_NE(missed.find("found"), std::string::npos) << missed;
}

TEST(CaptureScore, ReappearancesMustBeMetInTheirFrame) {
  Scorer s;
  s.frame(two(true, true), report({{100, 100}}, {{140, 100}}));
  s.frame(two(false, true), report(std::nullopt, {{140, 100}}));
  s.frame(two(true, true), report(std::nullopt, {{140, 100}}));  // a back, missed: not met
  s.frame(two(true, true), report({{100, 100}}, {{140, 100}}));
  s.frame(two(true, true, true), report({{100, 100}}, std::nullopt));  // bump: a met, b not
  const Score& r = s.score();
  EXPECT_EQ(r.reappear, 3);
  EXPECT_EQ(r.reappear_found, 1);
  EXPECT_NE(Targets{}.missed(r).find("reappearances met 1 of 3"), std::string::npos);
}

TEST(CaptureScore, AllTargetsMetIsEmpty) {
  Scorer s;
  for (int i = 0; i < 10; ++i) s.frame(two(true, true), report({{100.1, 100}}, {{140, 100.2}}));
  EXPECT_EQ(Targets{}.missed(s.score()), "");
  Score total;
  total.add(s.score());
  total.add(s.score());
  EXPECT_EQ(total.found, 40);
  EXPECT_EQ(total.errors.size(), 40u);
}
