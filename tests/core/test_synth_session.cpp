// One run of the lda-synth stage without GStreamer (core/lda_synth_plan.hpp, SynthSession): the
// model file loaded and saved, the stream checked against the learned statistics, what is learned
// and what warned about once, the imitate answers, the eos/action programme with the
// relative-trace choice, and the "no training data" report. tests/elements/test_lda_synth.cpp
// checks the same through the element.
#include <gtest/gtest.h>

#include <filesystem>
#include <random>

#include "core/error.hpp"
#include "core/lda_synth_plan.hpp"
#include "core_test_support.hpp"
#include "synth_test_data.hpp"

using namespace mimic;
using synth_test::Figure;

namespace {

// The figure's 11 markers, named m0..m10, with two bones (or others).
Layout figure_layout(const char* bones = "m0-m1,m1-m6") {
  return Layout::from_strings("m0,m1,m2,m3,m4,m5,m6,m7,m8,m9,m10", 2, bones);
}

SynthOptions options(LearnFrom from = LearnFrom::kLabels) {
  SynthOptions o;
  o.lda = LdaOptions{SampleSpace::kSpatiotemporal, false};
  o.learn_from = from;
  o.playback.rate = 30;
  return o;
}

// M1..M6, two performances each, 16 frames spanning 4 s.
SynthSession trained(SynthOptions o = options()) {
  SynthSession s(std::move(o));
  EXPECT_FALSE(s.set_stream(figure_layout(), 16));
  std::mt19937 rng(7);
  for (const Sequence& q : Figure().training(2, 16, rng)) EXPECT_EQ(s.learn(q, {}).as, q.label);
  return s;
}

}  // namespace

TEST(SynthSession, LearnsAsLearnFromSaysAndWarnsOnceAboutNothingToLearnFrom) {
  SynthSession s = trained();
  EXPECT_EQ(s.model().classes(), 6u);
  EXPECT_EQ(s.model().n(), 12u);
  EXPECT_DOUBLE_EQ(s.playback().mean_span, 4.0);
  EXPECT_EQ(s.playback().sequence_frames, 16u);
  EXPECT_EQ(behaviour_frames(s.playback()), 120u);  // 4 s at 30 fps
  Sequence unlabelled = s.model().synthesise(0, SynthesisAnchor::kGrandMean);
  unlabelled.label.clear();
  const auto first = s.learn(unlabelled, {});
  EXPECT_TRUE(first.as.empty());
  EXPECT_EQ(first.warning,
            "learn-from=labels: sequences without a label or a classification are not learned");
  EXPECT_TRUE(s.learn(unlabelled, {}).warning.empty());  // once
  EXPECT_EQ(s.model().n(), 12u);

  SynthSession c(options(LearnFrom::kClassification));
  ASSERT_FALSE(c.set_stream(figure_layout(), 16));
  unlabelled.label = "M1";
  // A classifier's rejection is normal: no warning; a decided, learned one is learned as decided.
  EXPECT_TRUE(c.learn(unlabelled, Decision{"M3", false, false}).warning.empty());
  EXPECT_TRUE(c.learn(unlabelled, Decision{"", true, true}).warning.empty());
  EXPECT_EQ(c.learn(unlabelled, Decision{"M3", true, false}).as, "M3");
  EXPECT_EQ(c.model().labels(), std::vector<std::string>{"M3"});
  EXPECT_EQ(c.learn(unlabelled, std::nullopt).warning,  // no classification at all
            "learn-from=classification: sequences without a classification "
            "(MimicClassificationMeta) from a classifier are not learned");
}

TEST(SynthSession, TheStreamMustFitTheLearnedStatistics) {
  SynthSession s = trained();
  auto p = s.set_stream(figure_layout(), 8);
  ASSERT_TRUE(p);
  EXPECT_EQ(p->message, "Input sequences are 22 x 8 but the learned statistics are 22 x 16");
  EXPECT_EQ(p->detail, "resample upstream (seqbuffer frames=16)");
  p = s.set_stream(Layout::from_strings("a,m1,m2,m3,m4,m5,m6,m7,m8,m9,m10", 2, ""), 16);
  ASSERT_TRUE(p);
  EXPECT_EQ(p->message,
            "Input markers a,m1,m2,m3,m4,m5,m6,m7,m8,m9,m10 differ from the learned statistics' "
            "m0,m1,m2,m3,m4,m5,m6,m7,m8,m9,m10");
  p = s.set_stream(figure_layout("m0-m1"), 16);
  ASSERT_TRUE(p);
  EXPECT_EQ(p->message,
            "Input bones m0-m1 differ from the learned statistics' m0-m1,m1-m6 (the markers are "
            "the same)");
  EXPECT_EQ(p->detail, "model-location=\"\"");
  EXPECT_FALSE(s.set_stream(figure_layout(), 16));
  EXPECT_EQ(s.frames(), 16);
}

TEST(SynthSession, ImitateAnswersTheDecidedClassOrSaysOnceWhatWasNeverLearned) {
  SynthSession s = trained();
  std::string not_learned;
  const auto p = s.answer("M1", Decision{"M2", false, false}, &not_learned);
  ASSERT_TRUE(p);
  EXPECT_TRUE(not_learned.empty());
  ASSERT_EQ(p->items.size(), 1u);
  EXPECT_EQ(p->items[0].label, "M2");
  EXPECT_EQ(p->X.cols(), 120);
  EXPECT_EQ(p->labels, std::vector<std::string>(120, "M2"));
  const Frame f = p->frame(figure_layout(), 7, 1.25);
  EXPECT_EQ(f.label, "M2");
  EXPECT_DOUBLE_EQ(f.time, 1.25);
  ASSERT_EQ(f.markers.size(), 11u);
  EXPECT_DOUBLE_EQ(f.markers[3].p[0], p->X(6, 7));  // marker 3's x is row 6
  EXPECT_DOUBLE_EQ(f.markers[3].p[1], p->X(7, 7));
  EXPECT_FALSE(s.answer("M1", Decision{"M2", false, true}, &not_learned));  // unknown: no answer
  EXPECT_TRUE(not_learned.empty());
  EXPECT_FALSE(s.answer("M9", std::nullopt, &not_learned));
  EXPECT_EQ(not_learned, "M9");
  not_learned.clear();
  EXPECT_FALSE(s.answer("M9", std::nullopt, &not_learned));
  EXPECT_TRUE(not_learned.empty());  // said once
}

TEST(SynthSession, TheConfiguredProgrammeIsTheBlendsThenTheChoice) {
  SynthOptions o = options();
  o.blend = "M2+M5";
  o.select_count = 3;
  o.choice_top = 4;
  o.playback.frames_per_behaviour = 10;
  SynthSession s = trained(o);
  std::optional<SynthChoice> c;
  const Programme p = s.configured(&c);
  ASSERT_TRUE(c);
  EXPECT_EQ(c->count, 3u);
  EXPECT_EQ(c->classes, 6u);
  ASSERT_EQ(c->labels.size(), 3u);
  EXPECT_EQ(c->chosen, c->labels[0] + "-" + c->labels[1] + "-" + c->labels[2]);
  ASSERT_EQ(c->top.size(), 4u);
  EXPECT_EQ(c->top[0], c->chosen);
  EXPECT_DOUBLE_EQ(c->top_relative_trace[0], c->relative_trace);
  for (std::size_t i = 1; i < c->top.size(); ++i)
    EXPECT_LE(c->top_relative_trace[i], c->top_relative_trace[i - 1]);
  EXPECT_NEAR(c->relative_trace, c->between_trace / c->total_trace, 1e-12);
  ASSERT_EQ(p.items.size(), 4u);
  EXPECT_EQ(p.items[0].label, "M2+M5");
  for (std::size_t i = 0; i < 3; ++i) EXPECT_EQ(p.items[i + 1].label, c->labels[i]);
  EXPECT_EQ(p.X.cols(), 40);
  // Without a choice or blends: every learned behaviour, no choice.
  SynthSession every = trained();
  const Programme all = every.configured(&c);
  EXPECT_FALSE(c);
  EXPECT_EQ(all.items.size(), 6u);
  o.blend = "M2+;M5";
  try {
    SynthSession bad(o);
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("(blend part 1, \"M2+\")"), std::string::npos) << e.what();
  }
}

TEST(SynthSession, TheElementsSettingsMakeItsOptions) {
  SynthSettings s;  // lda-synth's defaults
  SynthOptions o = synth_options(s, 25.0);
  EXPECT_EQ(o.lda.space, SampleSpace::kSpatial);
  EXPECT_FALSE(o.lda.keep_scatter);  // the element keeps only the traces unless asked
  EXPECT_EQ(o.learn_from, LearnFrom::kLabels);
  EXPECT_EQ(o.anchor, SynthesisAnchor::kGrandMean);
  EXPECT_EQ(o.select_count, 0u);  // select=none: select-count 4 is not used
  EXPECT_EQ(o.choice_top, kChoiceTop);
  EXPECT_EQ(o.playback.rate, 25.0);
  EXPECT_EQ(o.playback.rest_hold, 0.5);
  EXPECT_TRUE(o.blend.empty() && o.model_location.empty());
  // The settings of the configured-programme test above play what its options play.
  s.space = SampleSpace::kSpatiotemporal;
  s.blend = "M2+M5";
  s.select = SynthSelect::kAuto;
  s.select_count = 3;
  s.frames_per_behaviour = 10;
  o = synth_options(s, 30.0);
  EXPECT_EQ(o.select_count, 3u);
  SynthOptions by_hand = options();
  by_hand.blend = "M2+M5";
  by_hand.select_count = 3;
  by_hand.choice_top = kChoiceTop;
  by_hand.playback.frames_per_behaviour = 10;
  std::optional<SynthChoice> c1, c2;
  SynthSession a = trained(o), b = trained(by_hand);
  const Programme pa = a.configured(&c1), pb = b.configured(&c2);
  ASSERT_TRUE(c1 && c2);
  EXPECT_EQ(c1->chosen, c2->chosen);
  EXPECT_EQ(c1->top, c2->top);
  EXPECT_EQ(pa.X, pb.X);
  EXPECT_EQ(pa.labels, pb.labels);
}

TEST(SynthSession, NoTrainingDataSaysWhy) {
  SynthOptions o = options(LearnFrom::kClassification);
  o.model_location = "never.lda";
  SynthSession s(o);
  const auto p = s.no_training();
  ASSERT_TRUE(p);
  EXPECT_EQ(p->message,
            "No training data: no sequence was learned (learn-from=classification: none that the "
            "classifier learned)");
  EXPECT_EQ(p->detail,
            "model-location=\"never.lda\" did not exist at start: nothing was learned before this "
            "run");
  EXPECT_FALSE(trained().no_training());
}

TEST(SynthSession, TheModelFileIsSavedWithItsLayoutLoadedAndItsSpaceChecked) {
  const auto dir = core_test::fresh_dir("synth-session", "file");
  SynthOptions o = options();
  o.model_location = (dir / "m.lda").string();
  {
    SynthSession fresh(o);
    EXPECT_FALSE(fresh.load());  // not there yet
    fresh.save();                // nothing learned: nothing written
    EXPECT_FALSE(std::filesystem::exists(o.model_location));
    // A session holds the file's writer lock from load() on: a second writer is refused (#17).
    SynthSession second(o);
    EXPECT_NE(
        core_test::error_of([&] { second.load(); }).find("is being written by another process"),
        std::string::npos);
  }
  std::vector<std::string> labels;
  Eigen::MatrixXd third;
  {
    SynthSession s = trained(o);
    s.save();
    labels = s.model().labels();
    third = s.model().synthesise(3, SynthesisAnchor::kGrandMean).X;
  }
  {
    SynthSession again(o);
    ASSERT_TRUE(again.load());
    EXPECT_TRUE(again.loaded());
    EXPECT_EQ(again.model().labels(), labels);
    EXPECT_EQ(again.model().n(), 12u);
    ASSERT_TRUE(again.layout());
    EXPECT_EQ(*again.layout(), figure_layout());
    EXPECT_EQ(again.model().synthesise(3, SynthesisAnchor::kGrandMean).X, third);
  }
  o.lda.space = SampleSpace::kSpatial;
  SynthSession other(o);
  EXPECT_EQ(core_test::error_of([&] { other.load(); }),
            o.model_location + " holds a spatiotemporal model, but space=spatial");
}

// Frame k at base + k / rate, rounded down to the nanosecond (as gst_util_uint64_scale); an answer
// starts when its input ended unless the one before still plays; a hole is announced once
// something was played.
TEST(PlaybackClock, TimesAnswersAndHoles) {
  PlaybackClock c(30, 1);
  EXPECT_EQ(c.pts(0), 0u);
  EXPECT_EQ(c.pts(1), 33333333u);
  EXPECT_EQ(c.pts(3), 100000000u);
  EXPECT_EQ(PlaybackClock(30000, 1001).pts(1), 33366666u);
  EXPECT_FALSE(c.start_at(500000000));  // nothing played yet: no hole, but it starts there
  EXPECT_EQ(c.next(), 500000000u);
  for (int k = 0; k < 3; ++k) c.advance();
  EXPECT_EQ(c.frames(), 3u);
  EXPECT_EQ(c.next(), 600000000u);
  EXPECT_FALSE(c.start_at(550000000));  // still playing: right after it
  EXPECT_EQ(c.next(), 600000000u);
  const auto hole = c.start_at(1000000000);
  ASSERT_TRUE(hole);
  EXPECT_EQ(hole->start, 600000000u);
  EXPECT_EQ(hole->duration, 400000000u);
  EXPECT_EQ(c.frames(), 0u);
  EXPECT_EQ(c.next(), 1000000000u);
  c.restart();
  EXPECT_EQ(c.next(), 0u);
}
