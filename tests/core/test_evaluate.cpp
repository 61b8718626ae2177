// core/evaluate.hpp: confusion matrix and accuracy with known answers, sequences through
// prepare(), evaluation on synthetic classes, and the MSR Action3D cross-subject split.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <set>

#include "base/error.hpp"
#include "core/defaults.hpp"
#include "core/evaluate.hpp"
#include "core_test_support.hpp"

using namespace mimic;

TEST(EvalConfusion, CountsAccuracyAndPerClass) {
  Confusion c;
  c.add("a", "a");
  c.add("a", "b");
  c.add("a", "a");
  c.add("b", "b");
  c.add("c", "a");
  ASSERT_EQ(c.labels(), (std::vector<std::string>{"a", "b", "c"}));
  EXPECT_EQ(c.total(), 5u);
  EXPECT_EQ(c.correct(), 3u);
  EXPECT_DOUBLE_EQ(c.accuracy(), 0.6);
  EXPECT_EQ(c.counts()(0, 0), 2);
  EXPECT_EQ(c.counts()(0, 1), 1);
  EXPECT_EQ(c.counts()(2, 0), 1);
  EXPECT_EQ(c.counts()(2, 2), 0);
  const std::vector<double> per = c.per_class();
  EXPECT_DOUBLE_EQ(per[0], 2.0 / 3.0);
  EXPECT_DOUBLE_EQ(per[1], 1.0);
  EXPECT_DOUBLE_EQ(per[2], 0.0);
}

TEST(EvalConfusion, PredictedOnlyClassHasNoRecall) {
  Confusion c;
  c.add("a", "z");
  EXPECT_EQ(c.labels().size(), 2u);
  EXPECT_TRUE(std::isnan(c.per_class()[1]));
  EXPECT_DOUBLE_EQ(c.accuracy(), 0.0);
  Confusion empty;
  EXPECT_DOUBLE_EQ(empty.accuracy(), 0.0);
}

TEST(EvalSequence, AutoNormaliseIsCentroidScale) {
  // Every layout of two markers or more, whatever its names: the centroid and the spread of all
  // markers, from the first frame.
  for (const Layout& layout :
       {msr::layout(2), Layout({"neck", "waist", "r_hand"}, 2), Layout({"a", "b"}, 2)}) {
    const NormaliseConfig n = auto_normalise(layout);
    EXPECT_EQ(n.mode, Normalisation::centroid_scale);
    EXPECT_EQ(n.reference, RootReference::first);
    EXPECT_TRUE(n.root.empty());
  }
  EXPECT_EQ(auto_normalise(Layout({"a"}, 2)).mode, Normalisation::none);
}

TEST(EvalSequence, LabelFromFramesThenMetadata) {
  MarkerFile f;
  f.frames.resize(3);
  f.frames[0].label = "x";
  f.frames[1].label = "y";
  f.frames[2].label = "y";
  EXPECT_EQ(recording_label(f), "y");
  MarkerFile g;
  g.frames.resize(2);
  g.header.meta.emplace_back("action_name", "wave");
  EXPECT_EQ(recording_label(g), "wave");
}

namespace {

// Two markers moving on class-specific trajectories (circle / line / still) with noise, shifted
// and scaled per recording so that only body normalisation makes them comparable.
std::vector<Frame> recording(int cls, std::mt19937& rng, std::size_t n = 30) {
  std::normal_distribution<double> noise(0.0, 0.01);
  std::uniform_real_distribution<double> shift(-50, 50), scale(0.5, 3.0);
  const double dx = shift(rng), dy = shift(rng), s = scale(rng);
  std::vector<Frame> frames;
  for (std::size_t i = 0; i < n; ++i) {
    const double t = double(i) / double(n - 1);
    Frame f(3);
    f.time = double(i) / 15.0;
    f.markers[0] = Marker::at(dx, dy);      // root
    f.markers[1] = Marker::at(dx, dy + s);  // neck, one body length above
    double x = 0, y = 0;
    if (cls == 0) x = std::cos(6.28 * t), y = std::sin(6.28 * t);
    if (cls == 1) x = 2 * t - 1, y = 0.5;
    if (cls == 2) x = 0.3, y = -0.3;
    f.markers[2] = Marker::at(dx + s * (x + noise(rng)), dy + s * (y + noise(rng)));
    frames.push_back(f);
  }
  return frames;
}

}  // namespace

TEST(EvalEvaluate, SeparableClassesAreAllRight) {
  const Layout layout({"hip_c", "neck", "hand"}, 2);
  std::mt19937 rng(7);
  for (SampleSpace space : {SampleSpace::kSpatial, SampleSpace::kSpatiotemporal}) {
    for (ClassifyBy by :
         {ClassifyBy::warped_neighbour, ClassifyBy::nearest_neighbour, ClassifyBy::class_mean}) {
      EvalConfig cfg = default_eval_config();
      cfg.prepare.normalise = auto_normalise(layout);
      cfg.model.space = space;
      cfg.model.classify_by = by;
      cfg.model.k = 4;
      std::vector<Sequence> train, test;
      const char* names[] = {"circle", "line", "still"};
      for (int rep = 0; rep < 6; ++rep)
        for (int c = 0; c < 3; ++c) {
          Prepared p = make_sequence(layout, recording(c, rng), cfg, names[c]);
          ASSERT_TRUE(p.ok()) << p.message;
          (rep < 4 ? train : test).push_back(*p.sequence);
        }
      const EvalResult r = evaluate(train, test, cfg.model);
      EXPECT_EQ(r.train, 12u);
      EXPECT_EQ(r.test, 6u);
      EXPECT_EQ(r.confusion.correct(), 6u) << to_string(space) << " " << to_string(by);
    }
  }
}

TEST(EvalEvaluate, WithoutNormalisationScaleConfusesTheClasses) {
  // The same data without normalisation: a large random shift dominates, so the classifier is
  // not perfect any more (checks that normalisation is really applied above).
  const Layout layout({"hip_c", "neck", "hand"}, 2);
  std::mt19937 rng(7);
  EvalConfig cfg = default_eval_config();
  cfg.prepare.normalise = NormaliseConfig{};
  cfg.model.k = 4;
  std::vector<Sequence> train, test;
  const char* names[] = {"circle", "line", "still"};
  for (int rep = 0; rep < 10; ++rep)
    for (int c = 0; c < 3; ++c) {
      Prepared p = make_sequence(layout, recording(c, rng), cfg, names[c]);
      (rep < 5 ? train : test).push_back(*p.sequence);
    }
  EXPECT_LT(evaluate(train, test, cfg.model).confusion.accuracy(), 0.9);
}

// A hobbyist's robot of 6 markers in 2D: d = 12 values per frame, below the default k (16). The
// defaults learn and classify it at k = d, recorded in the saved model; an explicit k above d is
// refused with the dimension named.
TEST(EvalEvaluate, DefaultsWorkOnASixMarkerLayout) {
  const Layout layout({"m0", "m1", "m2", "m3", "m4", "m5"}, 2);
  ASSERT_LT(12, kDefaultK);
  std::mt19937 rng(11);
  std::normal_distribution<double> noise(0.0, 0.01);
  EvalConfig cfg = default_eval_config();
  const char* names[] = {"circle", "line", "still"};
  std::vector<Sequence> train, test;
  for (int rep = 0; rep < 6; ++rep)
    for (int c = 0; c < 3; ++c) {
      std::vector<Frame> frames;
      for (int i = 0; i < 30; ++i) {
        const double t = i / 29.0;
        Frame f(6);
        f.time = i / 15.0;
        for (int m = 0; m < 6; ++m) {
          double x = m, y = 0;
          if (c == 0 && m >= 3) x += std::cos(6.28 * t), y += std::sin(6.28 * t);
          if (c == 1 && m >= 3) x += 2 * t - 1;
          if (c == 2 && m >= 3) y -= 0.3 * m;
          f.markers[std::size_t(m)] = Marker::at(x + noise(rng), y + noise(rng));
        }
        frames.push_back(f);
      }
      Prepared p = make_sequence(layout, frames, cfg, names[c]);
      ASSERT_TRUE(p.ok()) << p.message;
      ASSERT_EQ(p.sequence->X.rows(), 12);
      (rep < 4 ? train : test).push_back(*p.sequence);
    }
  const EvalResult r = evaluate(train, test, cfg.model);  // the defaults, k untouched
  EXPECT_EQ(r.k, 12);
  EXPECT_EQ(r.confusion.correct(), 6u);

  IncrementalPca m(default_model_config());
  for (const Sequence& s : train) m.update(s);
  EXPECT_EQ(m.k(), 12);
  EXPECT_EQ(m.config().k, 12);  // the k used, in the model (and so in its file)
  EXPECT_EQ(m.classify(test[0]).label, test[0].label);
  const auto path = core_test::fresh_dir("eval", "six-markers") / "m.mimic";
  m.save(path.string());
  const IncrementalPca back = IncrementalPca::load(path.string());
  EXPECT_EQ(back.config().k, 12);
  EXPECT_EQ(back.k(), 12);

  Config explicit_k = default_model_config();
  explicit_k.k_at_most_dimension = false;  // k set by the user (ipca's k, `mimic eval --k`)
  EXPECT_EQ(core_test::error_of([&] { (void)evaluate(train, test, explicit_k); }),
            "ipca: k = 16 exceeds the dimension d = 12 of the spatial scatter");
}

TEST(EvalEvaluate, RefusesEmptyOrUnlabelled) {
  Sequence s;
  s.X = Eigen::MatrixXd::Ones(2, 3);
  EXPECT_THROW(evaluate({}, {s}, default_eval_config().model), Error);
  EXPECT_THROW(evaluate({s}, {s}, default_eval_config().model), Error);  // no label
}

TEST(EvalMsr, CrossSubjectSplit) {
  std::vector<msr::DatasetEntry> entries;
  for (int a = 1; a <= 20; ++a)
    for (int s = 1; s <= 10; ++s)
      for (int e = 1; e <= 3; ++e) entries.push_back({{a, s, e}, "x", true});
  for (int subset = 1; subset <= 3; ++subset) {
    const MsrSplit split = msr_cross_subject(entries, subset);
    EXPECT_EQ(split.train.size(), 8u * 5 * 3);
    EXPECT_EQ(split.test.size(), 8u * 5 * 3);
    const auto actions = msr::action_subset(subset);
    const std::set<int> want(actions.begin(), actions.end());
    for (const auto& e : split.train) {
      EXPECT_TRUE(e.id.subject % 2 == 1);
      EXPECT_TRUE(want.count(e.id.action));
    }
    for (const auto& e : split.test) {
      EXPECT_TRUE(e.id.subject % 2 == 0);
      EXPECT_TRUE(want.count(e.id.action));
    }
  }
  EXPECT_THROW(msr_cross_subject(entries, 4), Error);
}
