// core/lda_synth_plan.hpp: the lda-synth stage without GStreamer. Its rules: what a sequence is
// learned as, what imitate answers, the blend list, what eos/action play and how it is laid out
// (SynthPlan); one run of the stage (SynthSession): the model file loaded and saved, the stream
// checked against the learned statistics, what is learned and what warned about once, the
// imitate answers, the eos/action programme with the relative-trace choice, the "no training
// data" report and the element's settings made options; and the output's time line
// (PlaybackClock). tests/elements/test_lda_synth.cpp checks the same through the element.
#include <gtest/gtest.h>

#include <filesystem>
#include <random>

#include "base/error.hpp"
#include "core/lda_synth_plan.hpp"
#include "core/playback.hpp"
#include "core_test_support.hpp"
#include "synth_test_data.hpp"

using namespace mimic;
using synth_test::Figure;

namespace {

Decision decision(const std::string& label, bool learned, bool unknown = false) {
  return Decision{label, learned, unknown};
}

LdaModel figure_model() {
  const Figure fig;
  std::mt19937 rng(12);
  LdaModel model(LdaOptions{SampleSpace::kSpatiotemporal, false});
  for (const auto& s : fig.training(3, 16, rng)) model.add(s);
  return model;
}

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

// docs/elements.md, lda-synth learn-from: labels never read a classification; classification
// learns only what the classifier learned and decided; both chooses per sequence.
TEST(SynthPlan, LearnAsFollowsLearnFrom) {
  const std::optional<Decision> none;
  const auto learned = decision("M3", true);
  const auto kept_out = decision("M3", false);  // classified, not learned (the gate said no)
  const auto unknown = decision("M3", true, true);
  EXPECT_EQ(learn_as(LearnFrom::kLabels, "M1", none), "M1");
  EXPECT_EQ(learn_as(LearnFrom::kLabels, "M1", learned), "M1");
  EXPECT_EQ(learn_as(LearnFrom::kLabels, "", learned), "");
  EXPECT_EQ(learn_as(LearnFrom::kClassification, "M1", learned), "M3");
  EXPECT_EQ(learn_as(LearnFrom::kClassification, "M1", kept_out), "");
  EXPECT_EQ(learn_as(LearnFrom::kClassification, "M1", unknown), "");
  EXPECT_EQ(learn_as(LearnFrom::kClassification, "M1", none), "");
  EXPECT_EQ(learn_as(LearnFrom::kClassification, "M1", decision("", true)), "");
  EXPECT_EQ(learn_as(LearnFrom::kBoth, "M1", none), "M1");
  EXPECT_EQ(learn_as(LearnFrom::kBoth, "M1", learned), "M3");
  EXPECT_EQ(learn_as(LearnFrom::kBoth, "M1", kept_out), "");  // a decision is never overridden
  EXPECT_STREQ(to_string(LearnFrom::kBoth), "both");
  EXPECT_STREQ(to_string(LearnFrom::kClassification), "classification");
  EXPECT_STREQ(to_string(LearnFrom::kLabels), "labels");
}

// A rejection by the classifier is normal; a sequence with nothing to learn from is not.
TEST(SynthPlan, NothingToLearnFromOnlyWhenTheMetaIsMissing) {
  const std::optional<Decision> none;
  EXPECT_TRUE(nothing_to_learn_from(LearnFrom::kClassification, "M1", none));
  EXPECT_FALSE(nothing_to_learn_from(LearnFrom::kClassification, "M1", decision("M3", false)));
  EXPECT_FALSE(nothing_to_learn_from(LearnFrom::kClassification, "M1", decision("M3", true)));
  EXPECT_TRUE(nothing_to_learn_from(LearnFrom::kLabels, "", none));
  EXPECT_FALSE(nothing_to_learn_from(LearnFrom::kLabels, "M1", none));
  EXPECT_FALSE(nothing_to_learn_from(LearnFrom::kBoth, "", decision("M3", false)));
  EXPECT_TRUE(nothing_to_learn_from(LearnFrom::kBoth, "", none));
}

// imitate answers with the decided class; an unknown is not answered; without a classifier the
// sequence's own label is the answer.
TEST(SynthPlan, ImitationAnswer) {
  EXPECT_EQ(imitation_answer("M1", decision("M3", false)), "M3");
  EXPECT_EQ(imitation_answer("M1", decision("M3", true, true)), "");
  EXPECT_EQ(imitation_answer("M1", std::nullopt), "M1");
  EXPECT_EQ(imitation_answer("", std::nullopt), "");
}

TEST(SynthPlan, BlendsAreSemicolonSeparatedWithThePartNamedInErrors) {
  const std::vector<BlendSpec> b = parse_blends("M2+M5; ;M1:0.5+M4;");
  ASSERT_EQ(b.size(), 2u);
  EXPECT_EQ(b[0].canonical(), "M2+M5");
  EXPECT_EQ(b[1].canonical(), "M1:0.5+M4");
  EXPECT_TRUE(parse_blends("").empty());
  EXPECT_TRUE(parse_blends("  ;\t").empty());
  try {
    parse_blends("M1;M2++M5");
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(),
                 "blend:1:4: expected a behaviour label before '+' (blend part 2, \"M2++M5\")");
  }
}

TEST(SynthPlan, ConfiguredBehavioursAreBlendsThenTheChoiceElseEveryClass) {
  const LdaModel model = figure_model();
  ASSERT_GE(model.classes(), 3u);
  const auto anchor = SynthesisAnchor::kGrandMean;
  const std::vector<Sequence> all = configured_behaviours(model, {}, std::nullopt, anchor);
  ASSERT_EQ(all.size(), model.classes());
  for (std::size_t i = 0; i < all.size(); ++i) {
    EXPECT_EQ(all[i].label, model.labels()[i]);
    EXPECT_EQ(all[i].X, model.synthesise(i, anchor).X);
  }
  const std::vector<BlendSpec> blends = parse_blends("M2+M5");
  const std::vector<Sequence> some =
      configured_behaviours(model, blends, std::vector<std::size_t>{2, 0}, anchor);
  ASSERT_EQ(some.size(), 3u);
  EXPECT_EQ(some[0].X, blend(model, blends[0]).sequence.X);
  EXPECT_EQ(some[1].X, model.synthesise(2, anchor).X);
  EXPECT_EQ(some[2].X, model.synthesise(0, anchor).X);
  EXPECT_EQ(configured_behaviours(model, blends, std::nullopt, anchor).size(), 1u);
  EXPECT_TRUE(configured_behaviours(model, {}, std::vector<std::size_t>{}, anchor).empty());
}

TEST(SynthPlan, ChoiceRefusesMoreBehavioursThanLearned) {
  const LdaModel model = figure_model();
  const ClassScalars sc = ClassScalars::from_model(model);
  const std::vector<SubsetScore> r = choose_behaviours(sc, 2, 3);
  ASSERT_FALSE(r.empty());
  EXPECT_EQ(r.front().members().size(), 2u);
  EXPECT_EQ(r.front().relative_trace, rank_subsets(sc, 2).front().relative_trace);
  try {
    choose_behaviours(sc, sc.classes() + 1, 3);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()), "select-count=" + std::to_string(sc.classes() + 1) +
                                         " but only " + std::to_string(sc.classes()) +
                                         " behaviours were learned");
  }
}

// frames-per-behaviour, else behaviour-duration, else the mean learned span, else q.
TEST(SynthPlan, BehaviourFramesPrecedence) {
  PlaybackOptions o;
  o.rate = 25.0;
  o.sequence_frames = 32;
  EXPECT_EQ(behaviour_frames(o), 32u);
  o.mean_span = 2.0;
  EXPECT_EQ(behaviour_frames(o), 50u);
  o.behaviour_duration = 1.0;
  EXPECT_EQ(behaviour_frames(o), 25u);
  o.frames_per_behaviour = 7;
  EXPECT_EQ(behaviour_frames(o), 7u);
  PlaybackOptions tiny;
  tiny.rate = 30.0;
  tiny.behaviour_duration = 0.001;
  EXPECT_EQ(behaviour_frames(tiny), 1u);
}

TEST(SynthPlan, BackToBackPlaybackKeepsEachBehavioursEnds) {
  const LdaModel model = figure_model();
  const std::vector<Sequence> b =
      configured_behaviours(model, {}, std::nullopt, SynthesisAnchor::kGrandMean);
  PlaybackOptions o;
  o.rate = 30.0;
  o.frames_per_behaviour = 40;
  const Programme p = plan_playback(b, model.rows(), Eigen::VectorXd(), o);
  ASSERT_EQ(p.X.cols(), Eigen::Index(40 * b.size()));
  ASSERT_EQ(p.items.size(), b.size());
  ASSERT_EQ(p.labels.size(), std::size_t(p.X.cols()));
  for (std::size_t i = 0; i < b.size(); ++i) {
    const Programme::Item& it = p.items[i];
    EXPECT_EQ(it.label, b[i].label);
    EXPECT_EQ(it.first, 40 * i);
    EXPECT_EQ(it.frames, 40u);
    EXPECT_EQ(p.labels[it.first], b[i].label);
    EXPECT_EQ(p.labels[it.first + 39], b[i].label);
    // Resampling keeps the first and last frames of each behaviour.
    EXPECT_LT((p.X.col(Eigen::Index(it.first)) - b[i].X.col(0)).norm(), 1e-9);
    EXPECT_LT((p.X.col(Eigen::Index(it.first + 39)) - b[i].X.col(b[i].X.cols() - 1)).norm(), 1e-9);
  }
  Sequence wrong;
  wrong.X = Eigen::MatrixXd::Zero(model.rows() + 2, 4);
  EXPECT_THROW(plan_playback({wrong}, model.rows(), Eigen::VectorXd(), o), Error);
}

TEST(SynthPlan, ChainedPlaybackStartsAndEndsAtRestWithinTheSpeed) {
  const LdaModel model = figure_model();
  const std::vector<Sequence> b = configured_behaviours(model, parse_blends("M2+M5;M3"),
                                                        std::nullopt, SynthesisAnchor::kGrandMean);
  PlaybackOptions o;
  o.rate = 25.0;
  o.behaviour_duration = 2.0;
  o.max_speed = 120.0;
  o.rest_hold = 0.4;
  const Eigen::VectorXd rest = model.rest_pose();
  const Programme p = plan_playback(b, model.rows(), rest, o);
  EXPECT_EQ(Eigen::VectorXd(p.X.col(0)), rest);
  EXPECT_EQ(Eigen::VectorXd(p.X.col(p.X.cols() - 1)), rest);
  EXPECT_LE(max_marker_speed(p.X, 2, o.rate), o.max_speed * (1 + 1e-12));
  ASSERT_EQ(p.items.size(), 2u);
  EXPECT_EQ(p.items[0].label, "M2+M5");
  EXPECT_EQ(p.items[1].label, "M3");
  // At least rest_hold at rest first; the labels mark exactly the behaviours' frames.
  EXPECT_GE(p.items[0].first, std::size_t(0.4 * 25));
  EXPECT_GE(p.items[1].first, p.items[0].first + p.items[0].frames);
  std::size_t labelled = 0;
  for (const std::string& l : p.labels) labelled += !l.empty();
  EXPECT_EQ(labelled, p.items[0].frames + p.items[1].frames);
  EXPECT_EQ(p.labels.front(), "");
  EXPECT_EQ(p.labels.back(), "");
}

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
  EXPECT_EQ(o.criterion, ChoiceCriterion::kRelativeTrace);
  {
    SynthSettings d;
    d.criterion = ChoiceCriterion::kDeterminant;  // needs the class scatters: kept
    const SynthOptions od = synth_options(d, 25.0);
    EXPECT_EQ(od.criterion, ChoiceCriterion::kDeterminant);
    EXPECT_TRUE(od.lda.keep_scatter);
  }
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
