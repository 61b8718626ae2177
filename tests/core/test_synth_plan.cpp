// The lda-synth stage's rules without GStreamer (core/lda_synth_plan.hpp): what a sequence is
// learned as, what imitate answers, the blend list, what eos/action play and how it is laid out.
#include <gtest/gtest.h>

#include <random>

#include "core/error.hpp"
#include "core/lda_synth_plan.hpp"
#include "core/playback.hpp"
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
