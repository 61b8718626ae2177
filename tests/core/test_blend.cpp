// Blends: the spec parser, the rest-relative semantics against actual combined performances of a
// synthetic articulated figure, and the accuracy of §6.
#include <gtest/gtest.h>

#include <cstdio>

#include "base/error.hpp"
#include "core/blend.hpp"
#include "core/lda.hpp"
#include "synth_test_data.hpp"

using namespace mimic;
using synth_test::Figure;

namespace {

std::string parse_error(std::string_view spec) {
  try {
    BlendSpec::parse(spec);
  } catch (const ParseError& e) {
    return e.what();
  }
  return "accepted";
}

}  // namespace

TEST(BlendSpec, ParsesLabelsAndWeights) {
  const BlendSpec a = BlendSpec::parse("M2+M5");
  ASSERT_EQ(a.terms.size(), 2u);
  EXPECT_EQ(a.terms[0], (BlendTerm{"M2", 1.0, 1}));
  EXPECT_EQ(a.terms[1], (BlendTerm{"M5", 1.0, 4}));
  const BlendSpec b = BlendSpec::parse(" M1 : 0.5 +M4:-0.25 ");
  ASSERT_EQ(b.terms.size(), 2u);
  EXPECT_EQ(b.terms[0], (BlendTerm{"M1", 0.5, 2}));
  EXPECT_EQ(b.terms[1], (BlendTerm{"M4", -0.25, 12}));
  EXPECT_EQ(b.canonical(), "M1:0.5+M4:-0.25");
  EXPECT_EQ(BlendSpec::parse("a02").canonical(), "a02");
  EXPECT_EQ(BlendSpec::parse("wave_hand.v2+kick-left:2").canonical(), "wave_hand.v2+kick-left:2");
}

TEST(BlendSpec, ErrorsNameTheColumn) {
  EXPECT_EQ(parse_error(""),
            "blend:1:1: empty blend: expected behaviour labels such as 'M2+M5' or "
            "'M1:0.5+M4'");
  EXPECT_EQ(parse_error("M1+"), "blend:1:4: expected a behaviour label after '+'");
  EXPECT_EQ(parse_error("+M1"), "blend:1:1: expected a behaviour label before '+'");
  EXPECT_EQ(parse_error("M1++M2"), "blend:1:4: expected a behaviour label before '+'");
  EXPECT_EQ(parse_error("M1:+M2"), "blend:1:4: expected a weight after ':' for 'M1'");
  EXPECT_EQ(parse_error("M1:abc"), "blend:1:4: weight 'abc' of 'M1' is not a finite number");
  EXPECT_EQ(parse_error("M1:inf"), "blend:1:4: weight 'inf' of 'M1' is not a finite number");
  EXPECT_EQ(parse_error("M1:0.5x+M2"), "blend:1:4: weight '0.5x' of 'M1' is not a finite number");
  EXPECT_EQ(parse_error("M1 M2"),
            "blend:1:4: unexpected character 'M': terms are joined with '+', weights follow ':'");
  EXPECT_EQ(parse_error("M1*2"),
            "blend:1:3: unexpected character '*': terms are joined with '+', weights follow ':'");
  EXPECT_EQ(parse_error("M1+M2+M1"),
            "blend:1:7: behaviour 'M1' appears twice (first at column 1); give it one weight");
  EXPECT_EQ(parse_error("M1+#"),
            "blend:1:4: unexpected character '#': labels are made of [A-Za-z0-9_.-]");
}

namespace {

struct Combined {
  const char* spec;
  int behaviours[2];  // the amplitudes of both are applied at once
};

// Mean accuracy of a synthesis against several actual performances.
struct Scores {
  double paper = 0, displacement = 0;
};
Scores score(const std::vector<Sequence>& actual, const Eigen::MatrixXd& synth,
             const Eigen::VectorXd& rest) {
  Scores s;
  for (const auto& a : actual) {
    s.paper += accuracy(a.X, synth);
    s.displacement += displacement_accuracy(a.X, synth, rest);
  }
  s.paper /= double(actual.size());
  s.displacement /= double(actual.size());
  return s;
}

}  // namespace

class BlendOnFigure : public ::testing::TestWithParam<SampleSpace> {};

TEST_P(BlendOnFigure, DocumentedBlendMatchesActualCombinedPerformances) {
  const Figure fig;
  std::mt19937 rng(2026);
  const int q = 16;
  LdaModel model(LdaOptions{GetParam(), false});
  for (const auto& s : fig.training(5, q, rng)) model.add(s);
  ASSERT_EQ(model.classes(), 6u);

  // The estimated rest pose is the figure's (up to noise and the random body shifts).
  const Eigen::VectorXd rest = model.rest_pose();
  EXPECT_LT((rest - fig.rest).cwiseAbs().maxCoeff(), 3.0);

  const Combined combos[] = {
      {"M2+M5", {2, 5}}, {"M1+M4", {1, 4}}, {"M1+M5", {1, 5}}, {"M3+M6", {3, 6}}};
  for (const Combined& c : combos) {
    // Actual performances of both behaviours at once: the limbs of both move together.
    std::vector<Sequence> actual;
    for (int r = 0; r < 5; ++r) {
      double a[4], b[4];
      Figure::amplitudes_of(c.behaviours[0], a);
      Figure::amplitudes_of(c.behaviours[1], b);
      for (int l = 0; l < 4; ++l) a[l] += b[l];
      actual.push_back(fig.perform(a, q, rng));
    }
    // The noise floor: the noise-free combined performance scored against the same performances.
    Sequence truth;
    {
      double a[4], b[4];
      Figure::amplitudes_of(c.behaviours[0], a);
      Figure::amplitudes_of(c.behaviours[1], b);
      for (int l = 0; l < 4; ++l) a[l] += b[l];
      std::mt19937 unused(0);
      truth = fig.perform(a, q, unused, 0.0, 0.0, 0.0);
    }
    const Scores floor = score(actual, truth.X, fig.rest);
    std::printf("[ synth ] %-14s %-6s noise-free truth  accuracy %.4f (displacement %.4f)\n",
                std::string(to_string(GetParam())).c_str(), c.spec, floor.paper,
                floor.displacement);
    for (SynthesisAnchor anchor : {SynthesisAnchor::kGrandMean, SynthesisAnchor::kClassMean}) {
      BlendOptions opt;
      opt.anchor = anchor;
      const BlendResult blended = blend(model, c.spec, opt);
      EXPECT_EQ(blended.sequence.label, c.spec);
      const Sequence literal = literal_sum(model, BlendSpec::parse(c.spec), opt);
      const Scores sb = score(actual, blended.sequence.X, blended.rest);
      const Scores sl = score(actual, literal.X, blended.rest);
      const char* an = anchor == SynthesisAnchor::kGrandMean ? "grand-mean" : "class-mean";
      std::printf(
          "[ synth ] %-14s %-6s anchor %-10s blend accuracy %.4f (displacement %.4f); "
          "literal sum %.4f (displacement %.4f)\n",
          std::string(to_string(GetParam())).c_str(), c.spec, an, sb.paper, sb.displacement,
          sl.paper, sl.displacement);
      // The documented blend beats adding absolute poses, by far.
      EXPECT_GT(sb.paper, sl.paper + 0.3) << c.spec << " " << an;
      EXPECT_GT(sb.displacement, sl.displacement + 1.0) << c.spec << " " << an;
      if (anchor == SynthesisAnchor::kGrandMean) {
        // And it is close to the noise floor: within 0.01 (paper measure) and 0.1 (displacements)
        // of the noise-free truth itself.
        EXPECT_GT(sb.paper, floor.paper - 0.01) << c.spec;
        EXPECT_GT(sb.displacement, floor.displacement - 0.1) << c.spec;
      }
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Spaces, BlendOnFigure,
                         ::testing::Values(SampleSpace::kSpatial, SampleSpace::kSpatiotemporal),
                         [](const auto& p) { return std::string(to_string(p.param)); });

TEST(Blend, WeightsAreDisplacementsFromRest) {
  const Figure fig;
  std::mt19937 rng(7);
  LdaModel model(LdaOptions{SampleSpace::kSpatiotemporal, false});
  for (const auto& s : fig.training(3, 10, rng)) model.add(s);
  const auto eb = model.eigen_behaviours();
  const Eigen::VectorXd r = model.rest_pose();
  const Eigen::MatrixXd x1 =
      model.synthesise(*model.index_of("M1"), eb, SynthesisAnchor::kGrandMean).X;
  const Eigen::MatrixXd x4 =
      model.synthesise(*model.index_of("M4"), eb, SynthesisAnchor::kGrandMean).X;
  const Eigen::MatrixXd R = r.replicate(1, 10);

  // Weights summing to 1 give the convex combination of the absolute synthesised poses.
  const Eigen::MatrixXd half = blend(model, "M1:0.5+M4:0.5").sequence.X;
  EXPECT_LT((half - (0.5 * x1 + 0.5 * x4)).norm(), 1e-9 * half.norm());
  // "M1:0.5+M4" is the rest plus half of M1's displacement and all of M4's.
  const Eigen::MatrixXd mixed = blend(model, "M1:0.5+M4").sequence.X;
  EXPECT_LT((mixed - (R + 0.5 * (x1 - R) + (x4 - R))).norm(), 1e-9 * mixed.norm());
  // A single behaviour at weight 1 is its synthesis; at weight 0 it is the rest.
  EXPECT_LT((blend(model, "M1").sequence.X - x1).norm(), 1e-9 * x1.norm());
  EXPECT_LT((blend(model, "M1:0").sequence.X - R).norm(), 1e-9 * R.norm());
  // A rest pose can be given instead of estimated.
  BlendOptions opt;
  opt.rest = fig.rest;
  const BlendResult given = blend(model, "M1+M4", opt);
  EXPECT_EQ(given.rest, fig.rest);
  EXPECT_LT((given.sequence.X - (x1 + x4 - fig.rest.replicate(1, 10))).norm(), 1e-9 * x1.norm());
  opt.rest = Eigen::VectorXd::Zero(3);
  EXPECT_THROW(blend(model, "M1", opt), Error);
}

TEST(Blend, UnknownBehaviourIsNamedWithItsColumn) {
  Sequence s;
  s.X = Eigen::MatrixXd::Ones(2, 2);
  LdaModel model;
  model.add(s, "M1");
  s.X *= 2;
  model.add(s, "M2");
  try {
    blend(model, "M1+M9");
    FAIL() << "unknown label accepted";
  } catch (const ParseError& e) {
    EXPECT_STREQ(e.what(), "blend:1:4: unknown behaviour 'M9' (the model knows: M1, M2)");
  }
}

TEST(Accuracy, IsOneMinusRelativeFrobeniusError) {
  Eigen::MatrixXd a(2, 2), s(2, 2);
  a << 3, 0, 0, 4;  // ||a|| = 5
  s << 3, 1, 0, 4;  // error norm 1
  EXPECT_DOUBLE_EQ(accuracy(a, s), 0.8);
  EXPECT_DOUBLE_EQ(accuracy(a, a), 1.0);
  const Eigen::VectorXd rest = Eigen::Vector2d(3, 0);
  // Displacements a - rest = [[0, -3], [0, 4]]: norm 5 as well.
  EXPECT_DOUBLE_EQ(displacement_accuracy(a, s, rest), 0.8);
  EXPECT_THROW(accuracy(a, Eigen::MatrixXd::Zero(2, 3)), Error);
  EXPECT_THROW(accuracy(Eigen::MatrixXd::Zero(2, 2), s), Error);
  EXPECT_THROW(displacement_accuracy(a, s, Eigen::VectorXd::Zero(3)), Error);
  Eigen::MatrixXd n = a;
  n(0, 0) = kNaN;
  EXPECT_THROW(accuracy(n, s), Error);
}
