// core/preparation.hpp: the defaults, centroid normalisation, comparing two preparations (the
// message a model gives for a stream prepared differently) and the seqbuffer properties both ways.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "base/error.hpp"
#include "core/humanoid.hpp"
#include "core/msr_action3d.hpp"
#include "core/preparation.hpp"
#include "tests/base/comma_locale.hpp"

using namespace mimic;

namespace {

std::vector<Frame> moving(const Layout& layout, double dx, double dy, double s,
                          std::size_t n = 20) {
  std::vector<Frame> frames;
  for (std::size_t i = 0; i < n; ++i) {
    Frame f(layout.size());
    f.time = double(i) / 10.0;
    for (std::size_t k = 0; k < layout.size(); ++k)
      f.markers[k] = Marker::at(dx + s * (double(k) + std::sin(0.3 * double(i + k))),
                                dy + s * (double(k * k) * 0.1 + std::cos(0.2 * double(i))));
    frames.push_back(f);
  }
  return frames;
}

}  // namespace

TEST(SeqPreparation, DefaultsAreBodyNormalised) {
  const PrepareConfig m = default_preparation(msr::layout(2));
  EXPECT_EQ(m.frames, kDefaultFrames);
  EXPECT_EQ(m.normalise.mode, Normalisation::centroid_scale);
  EXPECT_EQ(m.normalise.reference, RootReference::first);
  EXPECT_TRUE(std::isinf(m.max_gap));
  EXPECT_EQ(m.max_missing, kDefaultMaxMissing);
  const PrepareConfig h = default_preparation(humanoid::layout());
  EXPECT_EQ(h.normalise.mode, Normalisation::centroid_scale);
  // One marker has no spread to divide by: not normalised.
  EXPECT_EQ(default_preparation(Layout({"a"}, 2)).normalise.mode, Normalisation::none);
}

TEST(SeqPreparation, CentroidScaleRemovesPositionAndSize) {
  const Layout layout({"a", "b", "c", "d"}, 2);
  PrepareConfig p = default_preparation(layout);
  ASSERT_EQ(p.normalise.mode, Normalisation::centroid_scale);
  for (RootReference ref : {RootReference::first, RootReference::frame}) {
    p.normalise.reference = ref;
    const Prepared a = prepare(layout, moving(layout, 0, 0, 1), p);
    const Prepared b = prepare(layout, moving(layout, 300, -40, 2.5), p);
    ASSERT_TRUE(a.ok() && b.ok());
    EXPECT_TRUE(a.sequence->X.isApprox(b.sequence->X, 1e-10));
    // The first frame's centroid is at the origin.
    EXPECT_NEAR(a.sequence->X.col(0).reshaped(2, 4).rowwise().mean().norm(), 0.0, 1e-12);
  }
  // Every marker at one point: no spread to divide by, refused with the reason.
  std::vector<Frame> still = moving(layout, 0, 0, 0);
  const Prepared d = prepare(layout, still, p);
  EXPECT_FALSE(d.ok());
  EXPECT_EQ(d.reason, DropReason::degenerate);
  EXPECT_NE(d.message.find("spread"), std::string::npos) << d.message;
}

TEST(SeqPreparation, DifferencesNameTheSeqbufferPropertyThatFixesThem) {
  const Layout& layout = humanoid::layout();
  PrepareConfig model = default_preparation(layout);
  EXPECT_TRUE(preparation_differences(model, model).empty());
  EXPECT_TRUE(same_preparation(model, model));
  PrepareConfig stream = model;
  stream.normalise = NormaliseConfig{};  // normalise=none
  stream.frames = 32;
  const std::vector<std::string> d = preparation_differences(model, stream);
  ASSERT_EQ(d.size(), 2u);
  EXPECT_EQ(d[0],
            "frames: the model was trained with 16, the stream has 32: set seqbuffer frames=16");
  EXPECT_EQ(d[1],
            "normalise: the model was trained with centroid-scale, the stream has none: set "
            "seqbuffer normalise=centroid-scale");
  // Only what makes the sequences differ counts: not the gap limits.
  stream = model;
  stream.max_gap = 0.2;
  stream.max_missing = 0.1;
  EXPECT_TRUE(same_preparation(model, stream));
  // A model trained on root-scale sequences: its markers count too.
  model.normalise = {Normalisation::root_scale, "waist", RootReference::first, "waist", "head"};
  stream = model;
  stream.normalise.scale_b = "neck";
  ASSERT_EQ(preparation_differences(model, stream).size(), 1u);
  EXPECT_NE(
      preparation_differences(model, stream)[0].find("set seqbuffer scale-markers=waist,head"),
      std::string::npos);
  stream = model;
  stream.normalise.reference = RootReference::frame;
  ASSERT_EQ(preparation_differences(model, stream).size(), 1u);
  EXPECT_NE(preparation_differences(model, stream)[0].find("root-reference=first"),
            std::string::npos);
}

// seqbuffer passes its preparation on as these properties inside gst-launch-1.0, which takes the
// user's locale: under a German one they are the same text and read back (before base/numbers.hpp
// seqbuffer refused its own max-missing there: "'0.5' is not a number").
TEST(SeqPreparation, PropertiesBothWaysUnderAGermanLocale) {
  const Layout& layout = msr::layout(2);
  PrepareConfig p = default_preparation(layout);
  p.max_gap = 0.25;
  const auto c = seqbuffer_properties(p);
  const mimic::test::ScopedCommaLocale de;
  if (!de.ok) GTEST_SKIP() << de.why;
  const auto props = seqbuffer_properties(p);
  EXPECT_EQ(props, c);
  EXPECT_EQ(props[5].second, "0.25");
  EXPECT_EQ(props[6].second, "0.5");
  EXPECT_TRUE(same_preparation(preparation_from_properties(props, layout), p));
  EXPECT_THROW(preparation_from_properties({{"max-missing", "0,5"}}, layout), Error);
}

TEST(SeqPreparation, PropertiesBothWays) {
  const Layout& layout = msr::layout(2);
  const PrepareConfig p = default_preparation(layout);
  const auto props = seqbuffer_properties(p);
  ASSERT_EQ(props.size(), 7u);
  EXPECT_EQ(props[0], (std::pair<std::string, std::string>{"frames", "16"}));
  EXPECT_EQ(props[1].second, "centroid-scale");
  EXPECT_EQ(props[2].second, "");
  EXPECT_EQ(props[3].second, "first");
  EXPECT_EQ(props[4].second, "");
  EXPECT_EQ(props[5].second, "inf");
  const PrepareConfig back = preparation_from_properties(props, layout);
  EXPECT_TRUE(same_preparation(p, back));
  EXPECT_TRUE(std::isinf(back.max_gap));
  // normalise=auto resolves with the layout, as seqbuffer does.
  EXPECT_TRUE(same_preparation(preparation_from_properties({{"normalise", "auto"}}, layout), p));
  const PrepareConfig none =
      preparation_from_properties({{"normalise", "none"}, {"frames", "24"}}, layout);
  EXPECT_EQ(none.normalise.mode, Normalisation::none);
  EXPECT_EQ(none.frames, 24u);
  EXPECT_THROW(preparation_from_properties({{"normalise", "sideways"}}, layout), Error);
  EXPECT_THROW(preparation_from_properties({{"frames", "1"}}, layout), Error);
  EXPECT_THROW(preparation_from_properties({{"colour", "red"}}, layout), Error);
  try {
    preparation_from_properties({{"normalise", "root"}, {"root-marker", "tail"}}, layout);
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("root-marker: marker 'tail' is not in the layout"),
              std::string::npos)
        << e.what();
  }
  EXPECT_EQ(describe(p), "q 16, centroid-scale (first frame), max-gap inf s, max-missing 50%");
  PrepareConfig r = p;
  r.normalise = {Normalisation::root_scale, "hip_c", RootReference::first, "hip_c", "head"};
  const auto rp = seqbuffer_properties(r);
  EXPECT_EQ(rp[4].second, "hip_c,head");
  EXPECT_TRUE(same_preparation(preparation_from_properties(rp, layout), r));
  EXPECT_EQ(describe(r),
            "q 16, root-scale (root hip_c, first frame; length hip_c-head), max-gap inf s, "
            "max-missing 50%");
}
