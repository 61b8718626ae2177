// core/classifier.hpp, core/warp_search.hpp and ClassifyBy::warped_neighbour: DTW against a
// literal full-matrix reference, LB_Keogh never above DTW, the pruned search equal to the brute
// force bit for bit (random stores, and MSR Action3D: W. Li, Z. Zhang, Z. Liu, CVPR workshops 2010,
// ../shared/data/msr-action3d-2d, skipped when absent) and classify() equal to it, robustness to
// speed and phase, mirrored matches for left-handed performers, distance-based unknowns.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include "base/error.hpp"
#include "core/classifier.hpp"
#include "core/defaults.hpp"
#include "core/evaluate.hpp"
#include "core/ipca.hpp"
#include "core/msr_action3d.hpp"
#include "core/warp_search.hpp"

using namespace mimic;
using Eigen::MatrixXd;

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// The textbook DTW: the full (q+1) x (q+1) cost matrix, cells outside the band infinite.
double reference_dtw(const MatrixXd& a, const MatrixXd& b, int radius) {
  const int q = int(a.cols());
  MatrixXd D = MatrixXd::Constant(q + 1, q + 1, kInf);
  D(0, 0) = 0;
  for (int i = 1; i <= q; ++i)
    for (int j = 1; j <= q; ++j) {
      if (std::abs(i - j) > radius) continue;
      const double c = (a.col(i - 1) - b.col(j - 1)).squaredNorm();
      D(i, j) = c + std::min({D(i - 1, j - 1), D(i - 1, j), D(i, j - 1)});
    }
  return std::sqrt(D(q, q));
}

MatrixXd random_matrix(int rows, int cols, std::mt19937& rng) {
  std::normal_distribution<double> n(0, 1);
  MatrixXd m(rows, cols);
  for (int i = 0; i < m.size(); ++i) m.data()[i] = n(rng);
  return m;
}

}  // namespace

TEST(ClassifyWarp, DistanceEqualsTheFullMatrixReference) {
  std::mt19937 rng(3);
  for (int trial = 0; trial < 200; ++trial) {
    const int dim = 1 + trial % 5, q = 2 + trial % 19;
    const MatrixXd a = random_matrix(dim, q, rng), b = random_matrix(dim, q, rng);
    for (int r : {0, 1, 2, 5, q}) {
      const double want = reference_dtw(a, b, r);
      EXPECT_NEAR(warped_distance(a.data(), b.data(), dim, q, r), want, 1e-12 * (1 + want))
          << "dim " << dim << " q " << q << " r " << r;
    }
  }
}

TEST(ClassifyWarp, NoWarpingIsTheFrobeniusDistance) {
  std::mt19937 rng(4);
  const MatrixXd a = random_matrix(3, 16, rng), b = random_matrix(3, 16, rng);
  EXPECT_NEAR(warped_distance(a.data(), b.data(), 3, 16, 0), (a - b).norm(), 1e-12);
  EXPECT_EQ(warp_radius(16, 0.0), 0);
  EXPECT_EQ(warp_radius(32, 0.15), 5);  // round(0.15 * 31)
  EXPECT_EQ(warp_radius(16, 2.0), 15);  // at most the whole sequence
  EXPECT_THROW(warp_radius(16, -0.1), Error);
}

TEST(ClassifyWarp, AbandonsOnlyAboveTheLimit) {
  std::mt19937 rng(5);
  for (int trial = 0; trial < 100; ++trial) {
    const MatrixXd a = random_matrix(4, 12, rng), b = random_matrix(4, 12, rng);
    const double d = warped_distance(a.data(), b.data(), 4, 12, 3);
    EXPECT_EQ(warped_distance(a.data(), b.data(), 4, 12, 3, d * 1.0000001), d);
    EXPECT_EQ(warped_distance(a.data(), b.data(), 4, 12, 3, d * 0.999), kInf);
  }
}

TEST(ClassifyWarp, LowerBoundNeverExceedsTheDistance) {
  std::mt19937 rng(6);
  for (int trial = 0; trial < 300; ++trial) {
    const int dim = 1 + trial % 4, q = 3 + trial % 30, r = trial % 6;
    const MatrixXd a = random_matrix(dim, q, rng), b = random_matrix(dim, q, rng);
    const Envelope e = envelope(a, r);
    const double lb = lb_keogh(e, b.data()), d = warped_distance(a.data(), b.data(), dim, q, r);
    EXPECT_LE(lb, d * (1 + 1e-12)) << "dim " << dim << " q " << q << " r " << r;
    // With the end cells exact: tighter, still below the distance.
    const double ends = lb_keogh_ends(a.data(), e, b.data());
    EXPECT_GE(ends, lb * (1 - 1e-12));
    EXPECT_LE(ends, d * (1 + 1e-12)) << "dim " << dim << " q " << q << " r " << r;
    // Abandoned only above the limit; the suffix sums add up to the bound.
    std::vector<double> rem(std::size_t(q) + 1);
    EXPECT_EQ(lb_keogh_ends(a.data(), e, b.data(), ends * 1.0000001, rem.data()), ends);
    EXPECT_NEAR(std::sqrt(rem[0]), ends, 1e-9);
    EXPECT_EQ(rem[std::size_t(q)], 0.0);
    if (ends > 0) {
      EXPECT_EQ(lb_keogh_ends(a.data(), e, b.data(), ends * 0.999), kInf);
    }
  }
  // A sequence inside its own envelope has bound 0.
  const MatrixXd a = random_matrix(2, 10, rng);
  EXPECT_EQ(lb_keogh(envelope(a, 2), a.data()), 0.0);
}

TEST(ClassifyWarp, PrunedSearchFindsTheExhaustiveNearestTwo) {
  std::mt19937 rng(7);
  for (int trial = 0; trial < 60; ++trial) {
    const int dim = 3, q = 16, classes = 2 + trial % 6, n = 5 + trial % 40, r = trial % 5;
    std::uniform_int_distribution<int> pick(0, classes - 1);
    MatrixXd ex(dim, q * n);
    std::vector<int> cls(static_cast<std::size_t>(n));
    for (int e = 0; e < n; ++e) {
      cls[std::size_t(e)] = pick(rng);
      ex.middleCols(e * q, q) =
          random_matrix(dim, q, rng) + MatrixXd::Constant(dim, q, cls[std::size_t(e)]);
    }
    const MatrixXd query = random_matrix(dim, q, rng) + MatrixXd::Constant(dim, q, pick(rng));
    std::vector<double> want(std::size_t(classes), kInf);
    for (int e = 0; e < n; ++e)
      want[std::size_t(cls[std::size_t(e)])] = std::min(
          want[std::size_t(cls[std::size_t(e)])], reference_dtw(query, ex.middleCols(e * q, q), r));
    std::vector<int> order(static_cast<std::size_t>(classes));
    for (int c = 0; c < classes; ++c) order[std::size_t(c)] = c;
    std::sort(order.begin(), order.end(),
              [&](int x, int y) { return want[std::size_t(x)] < want[std::size_t(y)]; });
    const NearestClasses got = nearest_classes(query, ex, cls, classes, r);
    ASSERT_EQ(got.best, order[0]);
    EXPECT_NEAR(got.distance[std::size_t(got.best)], want[std::size_t(order[0])], 1e-9);
    if (std::isfinite(want[std::size_t(order[1])])) {
      ASSERT_EQ(got.second, order[1]);
      EXPECT_NEAR(got.distance[std::size_t(got.second)], want[std::size_t(order[1])], 1e-9);
    }
    for (int c = 0; c < classes; ++c) {  // the others: never below the runner-up
      if (c != got.best && c != got.second && got.second >= 0) {
        EXPECT_GE(got.distance[std::size_t(c)], got.distance[std::size_t(got.second)]);
      }
    }
    EXPECT_EQ(got.compared + got.bounded, std::size_t(n));
    // Below a ceiling between the nearest two only the nearest is found; below the nearest,
    // nothing.
    if (std::isfinite(want[std::size_t(order[1])])) {
      const double mid = 0.5 * (want[std::size_t(order[0])] + want[std::size_t(order[1])]);
      const NearestClasses capped = nearest_classes(query, ex, cls, classes, r, mid);
      ASSERT_EQ(capped.best, order[0]);
      EXPECT_NEAR(capped.distance[std::size_t(capped.best)], want[std::size_t(order[0])], 1e-9);
      EXPECT_EQ(capped.second, -1);
      EXPECT_EQ(capped.compared + capped.bounded, std::size_t(n));
      const NearestClasses none =
          nearest_classes(query, ex, cls, classes, r, 0.999 * want[std::size_t(order[0])]);
      EXPECT_EQ(none.best, -1);
    }
  }
}

TEST(ClassifyWarp, VelocityFeaturesAreScaledDifferences) {
  MatrixXd a(1, 4);
  a << 0, 1, 4, 9;
  const MatrixXd f = frame_features(a, 0.5);
  ASSERT_EQ(f.rows(), 2);
  // dA/dt over unit sequence time = difference per frame times (q - 1) = 3; weighted by 0.5.
  EXPECT_DOUBLE_EQ(f(1, 0), 0.5 * 3 * 1.0);
  EXPECT_DOUBLE_EQ(f(1, 1), 0.5 * 3 * 2.0);
  EXPECT_DOUBLE_EQ(f(1, 2), 0.5 * 3 * 4.0);
  EXPECT_DOUBLE_EQ(f(1, 3), 0.5 * 3 * 5.0);
  EXPECT_EQ(frame_features(a, 0.0), a);
}

TEST(ClassifyWarp, DisplacementFeaturesAreTheMotionFromTheFirstFrame) {
  MatrixXd a(2, 4);
  a << 0, 1, 4, 9,  //
      5, 5, 3, 8;
  // Without velocity: [A; w (A_j - A_0)].
  const MatrixXd f = frame_features(a, 0.0, 2.0);
  ASSERT_EQ(f.rows(), 4);
  ASSERT_EQ(f.cols(), 4);
  EXPECT_EQ(f.topRows(2), a);
  for (int j = 0; j < 4; ++j) {
    EXPECT_DOUBLE_EQ(f(2, j), 2.0 * (a(0, j) - a(0, 0)));
    EXPECT_DOUBLE_EQ(f(3, j), 2.0 * (a(1, j) - a(1, 0)));
  }
  // With velocity: the displacement of the velocity-extended features, after them.
  const MatrixXd v = frame_features(a, 0.5);
  const MatrixXd g = frame_features(a, 0.5, 1.0);
  ASSERT_EQ(g.rows(), 8);
  EXPECT_EQ(g.topRows(4), v);
  EXPECT_TRUE(g.bottomRows(4).isApprox(v.colwise() - v.col(0)));
  // A translation of the whole trajectory (a constant offset, as E^T mu) leaves it unchanged.
  const MatrixXd shifted = a.colwise() + Eigen::Vector2d(3, -7);
  EXPECT_TRUE(frame_features(shifted, 0.0, 2.0).bottomRows(2).isApprox(f.bottomRows(2)));
  EXPECT_EQ(frame_features(a, 0.0, 0.0), a);
  EXPECT_EQ(frame_feature_rows(2, 4, 0.0, 2.0), 4);
  EXPECT_EQ(frame_feature_rows(2, 4, 0.5, 1.0), 8);
  EXPECT_EQ(frame_feature_rows(2, 4, 0.5, 0.0), 4);
  EXPECT_EQ(frame_feature_rows(2, 1, 0.5, 1.0), 2);  // one column: nothing to add
  EXPECT_EQ(frame_features(MatrixXd::Ones(2, 1), 0.5, 1.0).rows(), 2);
}

TEST(ClassifyWarp, MirrorMapPairsTheSides) {
  const Layout& msr = msr::layout(2);
  const std::vector<std::size_t> map = mirror_map(msr);
  ASSERT_EQ(map.size(), msr.size());
  EXPECT_EQ(msr.names()[map[*msr.index_of("l_hand")]], "r_hand");
  EXPECT_EQ(msr.names()[map[*msr.index_of("r_foot")]], "l_foot");
  EXPECT_EQ(map[*msr.index_of("head")], *msr.index_of("head"));
  EXPECT_EQ(mirror_map(Layout({"left_arm", "right_arm", "top"}, 2)),
            (std::vector<std::size_t>{1, 0, 2}));
  EXPECT_EQ(mirror_map(Layout({"arm_l", "arm_r"}, 2)), (std::vector<std::size_t>{1, 0}));
  EXPECT_TRUE(mirror_map(Layout({"a", "b"}, 2)).empty());
  // Mirroring twice gives the sequence back; the root stays where it is.
  std::mt19937 rng(8);
  const MatrixXd X = random_matrix(int(msr.rows()), 8, rng);
  const int root = int(*msr.index_of("hip_c"));
  const MatrixXd M = mirror_sequence(X, 2, map, root);
  EXPECT_TRUE(M.row(2 * root).isApprox(X.row(2 * root)));
  EXPECT_TRUE(M.row(2 * root + 1).isApprox(X.row(2 * root + 1)));
  EXPECT_TRUE(mirror_sequence(M, 2, map, root).isApprox(X, 1e-12));
  const int lh = int(*msr.index_of("l_hand")), rh = int(*msr.index_of("r_hand"));
  EXPECT_NEAR(M(2 * lh, 0), 2 * X(2 * root, 0) - X(2 * rh, 0), 1e-12);
  EXPECT_EQ(M(2 * lh + 1, 0), X(2 * rh + 1, 0));
}

namespace {

// A two-armed figure (5 markers: root, head, each hand and elbow) performing "wave" (one arm up
// and down twice), "raise" (one arm up and held) or "swing" (one arm out sideways and back), with
// the arm chosen by `left`; `speed` < 1 ends the motion early and holds (a faster performer),
// `phase` delays its start.
const Layout& arms_layout() {
  static const Layout l({"hip_c", "head", "l_hand", "r_hand", "l_elbow", "r_elbow"}, 2);
  return l;
}

Sequence perform(int behaviour, bool left, double speed, double phase, std::mt19937& rng,
                 std::size_t q = 32) {
  std::normal_distribution<double> noise(0, 0.01);
  Sequence s;
  s.X.resize(12, Eigen::Index(q));
  for (std::size_t j = 0; j < q; ++j) {
    const double t = std::clamp((double(j) / double(q - 1) - phase) / speed, 0.0, 1.0);
    double up = 0, out = 0;
    if (behaviour == 0) up = 0.5 - 0.5 * std::cos(4 * std::numbers::pi * t);
    if (behaviour == 1) up = std::min(1.0, 2 * t);
    if (behaviour == 2) out = std::sin(std::numbers::pi * t);
    const double side = left ? -1 : 1;
    const double rest[6][2] = {{0, 0}, {0, -3}, {-1, 0}, {1, 0}, {-1, -1}, {1, -1}};
    for (int m = 0; m < 6; ++m) {
      double x = rest[m][0], y = rest[m][1];
      const bool moving = left ? (m == 2 || m == 4) : (m == 3 || m == 5);
      if (moving) {
        const double reach = m >= 4 ? 0.5 : 1.0;
        y -= reach * 3 * up;
        x += side * reach * 2 * out;
      }
      s.X(2 * m, Eigen::Index(j)) = x + noise(rng);
      s.X(2 * m + 1, Eigen::Index(j)) = y + noise(rng);
    }
  }
  return s;
}

const char* kNames[] = {"wave", "raise", "swing"};

IncrementalPca train_arms(const Config& c, std::mt19937& rng) {
  IncrementalPca m(c);
  m.set_layout(arms_layout());
  PrepareConfig p;
  p.normalise.mode = Normalisation::root;
  p.normalise.root = "hip_c";
  m.set_preparation(p);
  for (int rep = 0; rep < 4; ++rep)
    for (int b = 0; b < 3; ++b) {
      Sequence s = perform(b, false, 1.0, 0.0, rng);
      s.label = kNames[b];
      m.update(s);
    }
  return m;
}

}  // namespace

TEST(ClassifyWarp, FasterAndShiftedPerformancesStayInTheirClass) {
  std::mt19937 rng(9);
  Config c = default_model_config();
  c.k = 4;
  c.warp.displacement =
      0;  // the same features as the frame-by-frame peer: only the warping differs
  Config frobenius = c;
  frobenius.classify_by = ClassifyBy::nearest_neighbour;
  IncrementalPca warped = train_arms(c, rng);
  std::mt19937 rng2(9);
  IncrementalPca plain = train_arms(frobenius, rng2);
  int warped_right = 0, plain_right = 0, n = 0;
  double warped_distance_sum = 0, plain_distance_sum = 0;
  for (double speed : {0.75, 0.85})
    for (double phase : {0.05, 0.1})
      for (int b = 0; b < 3; ++b) {
        const Sequence s = perform(b, false, speed, phase, rng);
        const Classification w = warped.classify(s), p = plain.classify(s);
        warped_right += w.label == kNames[b];
        plain_right += p.label == kNames[b];
        warped_distance_sum += w.distance;
        plain_distance_sum += p.distance;
        ++n;
      }
  EXPECT_EQ(warped_right, n);
  EXPECT_EQ(plain_right, n);  // these classes are far apart: both decide right, but
  // the warped distance to the own class stays near the noise level while the frame-by-frame one
  // grows with the change of timing.
  EXPECT_LT(warped_distance_sum, 0.5 * plain_distance_sum)
      << warped_distance_sum << " vs " << plain_distance_sum;
  // A performance as timed as the training ones is as near under both.
  const Sequence same = perform(0, false, 1.0, 0.0, rng);
  EXPECT_NEAR(warped.classify(same).distance, plain.classify(same).distance,
              0.3 * plain.classify(same).distance);
}

TEST(ClassifyWarp, LeftHandedPerformerIsRecognisedByTheMirroredMatch) {
  std::mt19937 rng(10);
  Config c = default_model_config();
  c.k = 4;
  Config no_mirror = c;
  no_mirror.warp.mirror = 0;
  IncrementalPca with = train_arms(c, rng);
  std::mt19937 rng2(10);
  IncrementalPca without = train_arms(no_mirror, rng2);
  int right_with = 0, right_without = 0, mirrored = 0;
  for (int rep = 0; rep < 3; ++rep)
    for (int b = 0; b < 3; ++b) {
      const Sequence s = perform(b, true, 1.0, 0.0, rng);  // left arm
      const Classification r = with.classify(s);
      right_with += r.label == kNames[b];
      mirrored += r.mirrored;
      right_without += without.classify(s).label == kNames[b];
    }
  EXPECT_EQ(right_with, 9);
  EXPECT_EQ(mirrored, 9);
  EXPECT_LT(right_without, 9);
  // Right-handed performances are still decided directly.
  const Classification r = with.classify(perform(0, false, 1.0, 0.0, rng));
  EXPECT_EQ(r.label, "wave");
  EXPECT_FALSE(r.mirrored);
}

TEST(ClassifyWarp, MirrorPairsAsClassesAreNotConfused) {
  // When left and right versions are different classes (the paper's M1 raise right hand, M2 raise
  // left hand), each is matched directly: a mirrored match is only taken when clearly better.
  std::mt19937 rng(11);
  Config c = default_model_config();
  c.k = 4;
  IncrementalPca m(c);
  m.set_layout(arms_layout());
  for (int rep = 0; rep < 5; ++rep)
    for (bool left : {false, true}) {
      Sequence s = perform(1, left, 1.0, 0.0, rng);
      s.label = left ? "raise_left" : "raise_right";
      m.update(s);
    }
  for (int rep = 0; rep < 10; ++rep)
    for (bool left : {false, true})
      EXPECT_EQ(m.classify(perform(1, left, 1.0, 0.0, rng)).label,
                left ? "raise_left" : "raise_right");
}

TEST(ClassifyWarp, FarSequencesAreUnknownByDistance) {
  std::mt19937 rng(12);
  Config c = default_model_config();
  c.k = 4;
  IncrementalPca m = train_arms(c, rng);
  const Classification known = m.classify(perform(0, false, 1.0, 0.0, rng));
  EXPECT_FALSE(known.unknown);
  EXPECT_LT(known.distance_relative, c.unknown_distance.value);
  // Both arms swinging wildly: unlike every class. The reference spread is at least the
  // between-class spread (docs/evaluation.md, session 6), so "far" is far from every class, not
  // only from the classes' tight repetitions: every other frame five times as large.
  Sequence odd = perform(2, false, 1.0, 0.0, rng);
  for (Eigen::Index j = 0; j < odd.X.cols(); ++j) odd.X.col(j) *= 1.0 + 4.0 * double(j % 2);
  const Classification far = m.classify(odd);
  EXPECT_GT(far.distance_relative, c.unknown_distance.value);
  EXPECT_TRUE(far.unknown);
}

TEST(ClassifyWarp, ReferenceSpreadIsAtLeastTheBetweenClassSpread) {
  // Repetitions of one performer (noise 0.01) give a within-class spread far below the distance
  // between classes; distance_relative is then measured against the between-class spread, so a
  // slower, later performance of a known behaviour is not unknown (docs/evaluation.md, session
  // 6). The reference is recomputed here from the class statistics.
  std::mt19937 rng(21);
  Config c = default_model_config();
  c.k = 4;
  // Session 6's threshold, where these performances are unknown without the floor (at the
  // default 2.5 since session 11 they are not: 1.9 and 2.2 times the within-class spread).
  c.unknown_distance.value = 1.25;
  IncrementalPca m = train_arms(c, rng);
  double n = 0, trace = 0;
  Eigen::MatrixXd grand = Eigen::MatrixXd::Zero(m.mean().rows(), m.mean().cols());
  for (const ClassSummary& k : m.classes()) {
    n += k.n;
    trace += k.trace;
    grand += k.n * k.mean;
  }
  grand /= n;
  double between = 0;
  for (const ClassSummary& k : m.classes()) between += k.n * (k.mean - grand).squaredNorm();
  const double within_spread = std::sqrt(2 * trace / n),
               between_spread = std::sqrt(2 * between / n);
  ASSERT_LT(within_spread, 0.2 * between_spread);  // the degenerate case
  for (int b = 0; b < 3; ++b) {
    const Classification x = m.classify(perform(b, false, 0.8, 0.1, rng));
    EXPECT_EQ(x.label, kNames[b]);
    EXPECT_NEAR(x.distance_relative, x.distance / between_spread, 1e-9 * x.distance_relative);
    EXPECT_GT(x.distance / within_spread, c.unknown_distance.value);  // unknown without the floor
    EXPECT_FALSE(x.unknown);
  }
}

TEST(ClassifyWarp, NoWarpingEqualsNearestNeighbour) {
  // warped-neighbour with window 0 is the Frobenius nearest neighbour of the same store.
  std::mt19937 rng(13);
  Config c = default_model_config();
  c.k = 4;
  c.warp.window = 0;
  c.warp.mirror = 0;
  c.warp.displacement = 0;  // nearest-neighbour compares the coefficients only
  Config nn = c;
  nn.classify_by = ClassifyBy::nearest_neighbour;
  std::mt19937 rng2 = rng;
  IncrementalPca a = train_arms(c, rng), b = train_arms(nn, rng2);
  for (int i = 0; i < 12; ++i) {
    const Sequence s = perform(i % 3, false, 0.8 + 0.02 * i, 0.01 * i, rng);
    const Classification x = a.classify(s), y = b.classify(s);
    EXPECT_EQ(x.label, y.label);
    EXPECT_NEAR(x.distance, y.distance, 1e-9 * (1 + y.distance));
    EXPECT_NEAR(x.margin, y.margin, 1e-9 * (1 + y.distance));
  }
}

TEST(ClassifyWarp, SpatioTemporalSamplesHaveNoVelocityFeatures) {
  // In the spatio-temporal space a sequence is one column (the whole behaviour): there is no
  // frame-to-frame velocity, and the velocity weight changes nothing (it threw "exemplars of 2 x 1
  // expected, got 4 x 8" when the exemplar cache doubled the rows anyway).
  Config c = default_model_config();
  c.space = SampleSpace::kSpatiotemporal;
  c.k = 4;
  c.warp.mirror = 0;
  c.warp.velocity = 0.75;
  Config still = c;
  still.warp.velocity = 0;
  std::mt19937 rng(14), rng2(14);
  IncrementalPca a = train_arms(c, rng), b = train_arms(still, rng2);
  for (int i = 0; i < 9; ++i) {
    const Sequence s = perform(i % 3, false, 0.85 + 0.03 * (i % 4), 0.02 * (i % 3), rng);
    const Classification x = a.classify(s), y = b.classify(s);
    EXPECT_EQ(x.label, kNames[i % 3]);
    EXPECT_EQ(x.label, y.label);
    EXPECT_EQ(x.distance, y.distance);
  }
}

// ---- core/warp_search.hpp: the pruned search is the brute force's, bit for bit ----------------

namespace {

// The pruned search's result equals the brute force's: the same two classes, the same distances
// (exactly), and every other class at least the runner-up's distance.
void expect_same(const NearestClasses& pruned, const NearestClasses& brute,
                 const std::string& what) {
  ASSERT_EQ(pruned.best, brute.best) << what;
  ASSERT_EQ(pruned.second, brute.second) << what;
  if (brute.best >= 0) {
    EXPECT_EQ(pruned.distance[std::size_t(brute.best)], brute.distance[std::size_t(brute.best)])
        << what;
  }
  if (brute.second >= 0) {
    EXPECT_EQ(pruned.distance[std::size_t(brute.second)], brute.distance[std::size_t(brute.second)])
        << what;
    for (std::size_t c = 0; c < pruned.distance.size(); ++c)
      if (int(c) != brute.best && int(c) != brute.second) {
        EXPECT_GE(pruned.distance[c], brute.distance[std::size_t(brute.second)]) << what;
      }
  }
}

// A class's exemplars around a random centre trajectory; queries near one class or far from all.
struct RandomStore {
  MatrixXd exemplars;
  std::vector<int> cls;
  int classes = 0;
};

RandomStore random_store(int dim, int q, int classes, int per_class, double spread,
                         std::mt19937& rng) {
  std::normal_distribution<double> n(0, 1);
  RandomStore s;
  s.classes = classes;
  std::vector<MatrixXd> centres;
  for (int c = 0; c < classes; ++c) {
    MatrixXd m(dim, q);
    for (int i = 0; i < m.size(); ++i) m.data()[i] = 2 * n(rng);
    centres.push_back(m);
  }
  s.exemplars.resize(dim, q * classes * per_class);
  for (int e = 0; e < classes * per_class; ++e) {
    const int c = e % classes;
    MatrixXd x = centres[std::size_t(c)];
    for (int i = 0; i < x.size(); ++i) x.data()[i] += spread * n(rng);
    s.exemplars.middleCols(e * q, q) = x;
    s.cls.push_back(c);
  }
  return s;
}

}  // namespace

TEST(WarpSearch, ExhaustiveIsTheTextbookDtwPerClass) {
  std::mt19937 rng(21);
  for (int trial = 0; trial < 40; ++trial) {
    const int dim = 1 + trial % 9, q = 2 + trial % 17, r = trial % 5;
    const RandomStore s = random_store(dim, q, 3, 4, 1.0, rng);
    const MatrixXd query = s.exemplars.middleCols(0, q) + MatrixXd::Constant(dim, q, 0.3);
    const NearestClasses x = nearest_classes_exhaustive(query, s.exemplars, s.cls, 3, r);
    std::vector<double> want(3, kInf);
    for (std::size_t e = 0; e < s.cls.size(); ++e)
      want[std::size_t(s.cls[e])] =
          std::min(want[std::size_t(s.cls[e])],
                   reference_dtw(query, s.exemplars.middleCols(Eigen::Index(e) * q, q), r));
    for (int c = 0; c < 3; ++c)
      EXPECT_NEAR(x.distance[std::size_t(c)], want[std::size_t(c)], 1e-12 * (1 + want[0]));
    EXPECT_EQ(x.compared, s.cls.size());
  }
}

TEST(WarpSearch, PrunedEqualsBruteForceOnRandomStores) {
  std::mt19937 rng(22);
  std::normal_distribution<double> n(0, 1);
  std::size_t compared = 0, total = 0;
  // Every unrolled frame size (4, 8, 16, 32: k 16 with the displacement) and others, short and
  // long sequences, no warping to warping over the whole sequence, tight and loose classes,
  // queries near a class and far.
  for (int trial = 0; trial < 280; ++trial) {
    const int dims[] = {4, 8, 16, 32, 3, 5, 1};
    const int dim = dims[trial % 7], q = 1 + (trial * 7) % 24;
    const int radius = std::vector<int>{0, 1, 2, 3, 5, q}[std::size_t(trial % 6)];
    const int classes = 2 + trial % 9, per_class = 1 + trial % 13;
    const double spread = trial % 3 == 0 ? 0.1 : trial % 3 == 1 ? 1.0 : 3.0;
    const RandomStore s = random_store(dim, q, classes, per_class, spread, rng);
    MatrixXd query = s.exemplars.middleCols((trial % int(s.cls.size())) * q, q);
    for (int i = 0; i < query.size(); ++i) query.data()[i] += (trial % 4 == 3 ? 5.0 : 0.5) * n(rng);
    const std::string what = "trial " + std::to_string(trial);
    const MatrixXd packed = pack_exemplars(s.exemplars, q, radius);
    const NearestClasses brute =
        nearest_classes_exhaustive(query, s.exemplars, s.cls, classes, radius);
    const NearestClasses pruned = nearest_classes_packed(query, packed, s.cls, classes, radius);
    expect_same(pruned, brute, what);
    EXPECT_EQ(pruned.compared + pruned.bounded, s.cls.size()) << what;
    // The baseline's two lanes and AVX2's four give the same as the widest kernels (AVX-512's
    // eight where present).
    expect_same(
        nearest_classes_packed(query, packed, s.cls, classes, radius, kInf, WarpKernels::baseline),
        brute, what + " baseline kernels");
    expect_same(nearest_classes_packed(query, packed, s.cls, classes, radius, kInf,
                                       WarpKernels::four_lanes),
                brute, what + " four-lane kernels");
    compared += pruned.compared;
    total += s.cls.size();
    // The old entry point (packs on the fly) is the same search.
    expect_same(nearest_classes(query, s.exemplars, s.cls, classes, radius), brute, what);
    // With a ceiling (the mirrored search's): only distances below it, still exact.
    if (brute.second >= 0) {
      const double d1 = brute.distance[std::size_t(brute.best)],
                   d2 = brute.distance[std::size_t(brute.second)];
      for (double ceiling : {0.5 * (d1 + d2), 0.999 * d1, 1.5 * d2}) {
        const NearestClasses a =
            nearest_classes_packed(query, packed, s.cls, classes, radius, ceiling);
        const NearestClasses b =
            nearest_classes_exhaustive(query, s.exemplars, s.cls, classes, radius, ceiling);
        expect_same(a, b, what + " ceiling " + std::to_string(ceiling));
      }
    }
  }
  // The bounds do prune: on these stores most exemplars never get the full warping.
  EXPECT_LT(double(compared), 0.8 * double(total));
}

TEST(WarpSearch, PackedFramesHoldTheExemplarAndItsEnvelope) {
  std::mt19937 rng(23);
  const RandomStore s = random_store(3, 10, 2, 2, 1.0, rng);
  const MatrixXd packed = pack_exemplars(s.exemplars, 10, 2);
  ASSERT_EQ(packed.rows(), 10);  // q
  // 3 blocks of dim 3 x 4 exemplars, then the end frames (2 x 3 values each) in columns of 10.
  ASSERT_EQ(packed.cols(), 3 * 3 * 4 + 3);
  for (int e = 0; e < 4; ++e) {
    const MatrixXd x = s.exemplars.middleCols(e * 10, 10);
    const Envelope env = envelope(x, 2);
    EXPECT_EQ(packed.middleCols(e * 3, 3), x.transpose());
    EXPECT_EQ(packed.middleCols(12 + e * 3, 3), env.upper.transpose());
    EXPECT_EQ(packed.middleCols(24 + e * 3, 3), env.lower.transpose());
    const double* ends = packed.data() + 36 * 10 + 6 * e;
    for (int d = 0; d < 3; ++d) {
      EXPECT_EQ(ends[d], x(d, 0));
      EXPECT_EQ(ends[3 + d], x(d, 9));
    }
  }
  EXPECT_THROW(pack_exemplars(s.exemplars, 7, 2), Error);  // 40 columns: not whole exemplars
  EXPECT_THROW(nearest_classes_packed(s.exemplars.middleCols(0, 10), s.exemplars, s.cls, 2, 2),
               Error);  // not packed: 10 x 12 where 10 x 39 is expected
}

// The classifier's cache is packed again after every learned sequence (core/ipca_classify.cpp):
// into the same matrix, without allocating when the store's shape holds (the soak's flat memory,
// docs/reliability.md), and the same values as a fresh pack whatever the matrix held before.
TEST(WarpSearch, PackingIntoAMatrixOfTheRightShapeReusesItsMemory) {
  std::mt19937 rng(29);
  const RandomStore a = random_store(3, 10, 2, 2, 1.0, rng);
  const RandomStore b = random_store(3, 10, 2, 2, 1.0, rng);
  MatrixXd packed = pack_exemplars(a.exemplars, 10, 2);
  packed.setConstant(7.0);  // the ends block's padding too
  const double* memory = packed.data();
  pack_exemplars(b.exemplars, 10, 2, packed);
  EXPECT_EQ(packed.data(), memory);
  EXPECT_EQ(packed, pack_exemplars(b.exemplars, 10, 2));
  // Another store size: the matrix takes the new shape.
  const RandomStore c = random_store(3, 10, 3, 2, 1.0, rng);
  pack_exemplars(c.exemplars, 10, 2, packed);
  EXPECT_EQ(packed, pack_exemplars(c.exemplars, 10, 2));
  EXPECT_THROW(pack_exemplars(c.exemplars, 7, 2, packed), Error);
}

namespace {

const std::string kMsrDir = std::string(MIMIC_SHARED_DIR) + "/data/msr-action3d-2d";

// MSR Action3D, the 20 actions, prepared as mimic eval prepares them, in two sets: by default
// the training subjects' recordings (train) and the test subjects' (test); `which(subject)` says
// 0 for train, 1 for test, -1 for neither.
struct Msr {
  std::vector<Sequence> train, test;
};

int train_or_test(int subject) { return msr::is_train_subject(subject) ? 0 : 1; }

Msr read_msr(int (*which)(int subject) = train_or_test) {
  Msr out;
  const Layout& layout = msr::layout(2);
  const EvalConfig config = default_eval_config(layout);
  for (const auto& e : msr::list_dataset(kMsrDir)) {
    const int set = which(e.id.subject);
    if (set < 0) continue;
    const msr::SkeletonFile f = msr::read_skeleton_file(e.path, 2);
    if (f.stats.all_zero) continue;
    Prepared p =
        make_sequence(layout, f.file.frames, config, std::string(msr::action_label(e.id.action)));
    if (!p.ok()) continue;
    (set == 0 ? out.train : out.test).push_back(std::move(*p.sequence));
  }
  return out;
}

// A model's stored exemplars as classify() compares them (core/ipca_classify.cpp), from the
// public model: the basis, the frames and band radius, every exemplar's frame features side by
// side (column block e = exemplar e) and its class index.
struct Store {
  MatrixXd E;
  int q = 0, radius = 0;
  MatrixXd features;
  std::vector<int> cls;
};
Store store_of(IncrementalPca& m) {
  const WarpConfig& w = m.config().warp;
  Store out;
  out.E = m.basis();
  const MatrixXd offset = out.E.transpose() * m.representation_mean();
  out.q = int(m.frames());
  out.radius = warp_radius(std::size_t(out.q), w.window);
  const auto classes = m.classes();
  std::vector<MatrixXd> all;
  for (std::size_t k = 0; k < classes.size(); ++k)
    for (const MatrixXd& a : m.stored_coefficients(classes[k].label)) {
      all.push_back(frame_features(a + offset, w.velocity, w.displacement));
      out.cls.push_back(int(k));
    }
  out.features.resize(all.front().rows(), out.q * Eigen::Index(all.size()));
  for (std::size_t e = 0; e < all.size(); ++e)
    out.features.middleCols(Eigen::Index(e) * out.q, out.q) = all[e];
  return out;
}

// The frame features classify() compares for a sequence X: as it is and mirrored left to right.
struct Probe {
  MatrixXd direct, flipped;
};
Probe probe_of(const Store& store, const MatrixXd& X, const std::vector<std::size_t>& map,
               double velocity, double displacement) {
  return {frame_features(store.E.transpose() * X, velocity, displacement),
          frame_features(store.E.transpose() * mirror_sequence(X, 2, map), velocity, displacement)};
}

// classify()'s decision, runner-up, distance and margin are those of the search result `want`.
template <typename Classes>
void expect_decides_as(const Classification& got, const NearestClasses& want,
                       const Classes& classes, const std::string& what) {
  ASSERT_GE(want.second, 0) << what;
  EXPECT_EQ(got.label, classes[std::size_t(want.best)].label) << what;
  EXPECT_EQ(got.runner_up, classes[std::size_t(want.second)].label) << what;
  EXPECT_EQ(got.distance, want.distance[std::size_t(want.best)]) << what;
  EXPECT_EQ(got.margin,
            want.distance[std::size_t(want.second)] - want.distance[std::size_t(want.best)])
      << what;
}

}  // namespace

TEST(WarpSearch, ClassifyIsTheBruteForceOnMsrAction3D) {
  if (!std::filesystem::is_directory(kMsrDir))
    GTEST_SKIP() << kMsrDir << " absent: MSR Action3D test";
  const Msr data = read_msr();
  ASSERT_GT(data.train.size(), 250u);
  ASSERT_GT(data.test.size(), 250u);
  const Layout& layout = msr::layout(2);
  for (const auto& [velocity, displacement] :
       {std::pair{0.0, 0.0}, std::pair{0.5, 0.0}, std::pair{0.0, 1.0}}) {
    Config c = default_model_config();
    c.warp.velocity = velocity;
    c.warp.displacement = displacement;
    c.warp.shortlist_rows = 0;  // the exact search (the shortlist: the test below)
    IncrementalPca m(c);
    m.set_layout(layout);
    m.set_preparation(default_eval_config(layout).prepare);
    for (const auto& s : data.train) m.update(s);
    const Store store = store_of(m);
    const int q = store.q, radius = store.radius;
    const auto classes = m.classes();
    const std::vector<int>& cls = store.cls;
    const MatrixXd packed = pack_exemplars(store.features, q, radius);
    const std::vector<std::size_t> map = mirror_map(layout);
    std::size_t right = 0, mirrored = 0;
    for (std::size_t i = 0; i < data.test.size(); ++i) {
      const Sequence& s = data.test[i];
      const std::string what = "test sequence " + std::to_string(i) + " velocity " +
                               std::to_string(velocity) + " displacement " +
                               std::to_string(displacement);
      const auto [direct, flipped] = probe_of(store, s.X, map, velocity, displacement);
      const NearestClasses brute =
          nearest_classes_exhaustive(direct, store.features, cls, int(classes.size()), radius);
      const NearestClasses brute_mirror =
          nearest_classes_exhaustive(flipped, store.features, cls, int(classes.size()), radius);
      expect_same(nearest_classes_packed(direct, packed, cls, int(classes.size()), radius), brute,
                  what);
      expect_same(nearest_classes_packed(direct, packed, cls, int(classes.size()), radius, kInf,
                                         WarpKernels::baseline),
                  brute, what + " baseline kernels");
      expect_same(nearest_classes_packed(direct, packed, cls, int(classes.size()), radius, kInf,
                                         WarpKernels::four_lanes),
                  brute, what + " four-lane kernels");
      expect_same(nearest_classes_packed(flipped, packed, cls, int(classes.size()), radius),
                  brute_mirror, what + " mirrored");
      // classify(): its decision, distance and margin are the brute force's, on the direct
      // sequence or (when it decided so) on the mirrored one.
      const Classification got = m.classify(s);
      const NearestClasses& want = got.mirrored ? brute_mirror : brute;
      mirrored += got.mirrored;
      expect_decides_as(got, want, classes, what);
      if (got.mirrored) {  // taken only below `mirror` times the direct distance
        EXPECT_LT(got.distance, c.warp.mirror * brute.distance[std::size_t(brute.best)]) << what;
      }
      right += got.label == s.label;
    }
    // A sanity check of the data, not a target: most of the 20 actions are recognised.
    EXPECT_GT(double(right), 0.6 * double(data.test.size())) << "velocity " << velocity;
    (void)mirrored;
  }
}

// ---- the restricted search and the shortlist (WarpConfig::shortlist_rows) -----------------------

namespace {

// The brute force over the exemplars of the classes `searched` only (the others as if they had
// none).
NearestClasses brute_over(const MatrixXd& query, const RandomStore& s,
                          const std::vector<unsigned char>& searched, int q, int radius) {
  std::vector<int> cls;
  std::vector<Eigen::Index> at;
  for (std::size_t e = 0; e < s.cls.size(); ++e)
    if (searched[std::size_t(s.cls[e])]) {
      cls.push_back(s.cls[e]);
      at.push_back(Eigen::Index(e));
    }
  MatrixXd ex(s.exemplars.rows(), q * Eigen::Index(cls.size()));
  for (std::size_t i = 0; i < at.size(); ++i)
    ex.middleCols(Eigen::Index(i) * q, q) = s.exemplars.middleCols(at[i] * q, q);
  return nearest_classes_exhaustive(query, ex, cls, s.classes, radius);
}

}  // namespace

TEST(WarpSearch, AMaskedSearchIsTheBruteForceOverTheSameClasses) {
  std::mt19937 rng(41);
  std::normal_distribution<double> n(0, 1);
  int restricted = 0;
  for (int trial = 0; trial < 120; ++trial) {
    const int dims[] = {4, 8, 32, 3};
    const int dim = dims[trial % 4], q = 2 + (trial * 5) % 20;
    const int radius = std::vector<int>{0, 1, 3, q}[std::size_t(trial % 4)];
    const int classes = 3 + trial % 7, per_class = 1 + trial % 6;
    const RandomStore s = random_store(dim, q, classes, per_class, trial % 2 ? 0.3 : 1.5, rng);
    MatrixXd query = s.exemplars.middleCols((trial % int(s.cls.size())) * q, q);
    for (int i = 0; i < query.size(); ++i) query.data()[i] += 0.7 * n(rng);
    std::vector<unsigned char> searched(std::size_t(classes), 0);
    for (int c = 0; c < classes; ++c) searched[std::size_t(c)] = (c + trial) % 3 != 0;
    restricted += int(std::count(searched.begin(), searched.end(), 0) > 0);
    const MatrixXd packed = pack_exemplars(s.exemplars, q, radius);
    const NearestClasses brute = brute_over(query, s, searched, q, radius);
    SearchOptions o;
    o.classes_searched = searched;
    const std::string what = "trial " + std::to_string(trial);
    const NearestClasses got = nearest_classes_packed(query, packed, s.cls, classes, radius, o);
    expect_same(got, brute, what);
    std::size_t in = 0;
    for (const int c : s.cls) in += searched[std::size_t(c)];
    EXPECT_EQ(got.compared + got.bounded, in) << what;
    for (int c = 0; c < classes; ++c)
      if (!searched[std::size_t(c)]) {
        EXPECT_EQ(got.distance[std::size_t(c)], kInf) << what;
      }
    // The nearest classes' exemplars are the brute force's (the one its distance came from).
    for (const int c : got.ranked)
      EXPECT_EQ(got.exemplar[std::size_t(c)], [&] {
        // brute_over numbers the searched exemplars apart: map back.
        std::size_t i = 0;
        for (std::size_t e = 0; e < s.cls.size(); ++e)
          if (searched[std::size_t(s.cls[e])] && i++ == brute.exemplar[std::size_t(c)]) return e;
        return std::size_t(-1);
      }()) << what;
    // Any order of visit gives the same result (here: the exemplars backwards).
    std::vector<std::size_t> backwards(s.cls.size());
    for (std::size_t e = 0; e < backwards.size(); ++e) backwards[e] = backwards.size() - 1 - e;
    o.first = backwards;
    expect_same(nearest_classes_packed(query, packed, s.cls, classes, radius, o), brute,
                what + " backwards");
    // Keeping more classes: the ranked ones are the brute force's nearest, exactly.
    o.first = {};
    o.classes_searched = {};
    o.keep = std::min(classes, 5);
    const NearestClasses all =
        nearest_classes_exhaustive(query, s.exemplars, s.cls, classes, radius);
    const NearestClasses kept = nearest_classes_packed(query, packed, s.cls, classes, radius, o);
    std::vector<std::pair<double, int>> want;
    for (int c = 0; c < classes; ++c) want.emplace_back(all.distance[std::size_t(c)], c);
    std::sort(want.begin(), want.end());
    ASSERT_EQ(kept.ranked.size(), std::size_t(o.keep)) << what;
    for (int i = 0; i < o.keep; ++i) {
      EXPECT_EQ(kept.distance[std::size_t(kept.ranked[std::size_t(i)])], want[std::size_t(i)].first)
          << what << " rank " << i;
    }
  }
  EXPECT_GT(restricted, 100);
  // A mask of the wrong size, a keep out of range: refused.
  std::mt19937 rng2(1);
  const RandomStore s = random_store(4, 6, 3, 2, 1.0, rng2);
  const MatrixXd packed = pack_exemplars(s.exemplars, 6, 1);
  const std::vector<unsigned char> two(2, 1);
  SearchOptions bad;
  bad.classes_searched = two;
  EXPECT_THROW(nearest_classes_packed(s.exemplars.middleCols(0, 6), packed, s.cls, 3, 1, bad),
               Error);
  SearchOptions one;
  one.keep = 1;
  EXPECT_THROW(nearest_classes_packed(s.exemplars.middleCols(0, 6), packed, s.cls, 3, 1, one),
               Error);
}

TEST(WarpSearch, AShortlistOfEveryClassIsTheExactSearch) {
  // When the shortlist keeps every class, its second stage searches every exemplar: the exact
  // search's decision and distances, bit for bit (and so proven).
  std::mt19937 rng(43);
  std::normal_distribution<double> n(0, 1);
  for (int trial = 0; trial < 80; ++trial) {
    const int dim = trial % 2 ? 32 : 16, q = 4 + trial % 16, rows = dim / 4 * (1 + trial % 3);
    const int radius = std::vector<int>{0, 1, 3}[std::size_t(trial % 3)];
    const int classes = 2 + trial % 9;
    const RandomStore s = random_store(dim, q, classes, 1 + trial % 8, 1.0, rng);
    MatrixXd query = s.exemplars.middleCols((trial % int(s.cls.size())) * q, q);
    for (int i = 0; i < query.size(); ++i) query.data()[i] += 0.8 * n(rng);
    const MatrixXd packed = pack_exemplars(s.exemplars, q, radius);
    const MatrixXd lead = pack_exemplars(s.exemplars.topRows(rows), q, radius);
    const NearestClasses brute =
        nearest_classes_exhaustive(query, s.exemplars, s.cls, classes, radius);
    const std::string what = "trial " + std::to_string(trial);
    const NearestClasses got = nearest_classes_shortlist(query, packed, lead, s.cls, classes,
                                                         radius, rows, std::max(classes, 2));
    expect_same(got, brute, what);
    EXPECT_TRUE(got.proven_exact) << what;
    EXPECT_EQ(got.shortlist.size(), std::size_t(classes)) << what;
  }
}

TEST(WarpSearch, AShortlistIsExactOnlyWhereItIsProven) {
  // Shortlists of 2 and 3 classes on random stores whose rows weigh less and less (as eigen
  // coefficients do, the leading ones carrying most of the variance): where the result says it
  // is proven exact it is the brute force's; where it differs from the brute force it never says
  // so. Both happen.
  std::mt19937 rng(47);
  std::normal_distribution<double> n(0, 1);
  int proven = 0, differ = 0, same_unproven = 0;
  for (int trial = 0; trial < 300; ++trial) {
    const int dim = 32, q = 8 + trial % 9, rows = trial % 2 ? 8 : 4;
    const int radius = 1 + trial % 3;
    const int classes = 5 + trial % 6, keep = 2 + trial % 2;
    RandomStore s = random_store(dim, q, classes, 2 + trial % 4, trial % 3 ? 1.0 : 2.5, rng);
    const double decay = trial % 4 < 2 ? 0.5 : 0.8;  // per row
    for (int r = 0; r < dim; ++r) s.exemplars.row(r) *= std::pow(decay, r);
    MatrixXd query = s.exemplars.middleCols((trial % int(s.cls.size())) * q, q);
    for (int r = 0; r < dim; ++r)
      for (int j = 0; j < q; ++j) query(r, j) += 1.5 * n(rng) * std::pow(decay, r);
    const MatrixXd packed = pack_exemplars(s.exemplars, q, radius);
    const MatrixXd lead = pack_exemplars(s.exemplars.topRows(rows), q, radius);
    const NearestClasses brute =
        nearest_classes_exhaustive(query, s.exemplars, s.cls, classes, radius);
    const NearestClasses got =
        nearest_classes_shortlist(query, packed, lead, s.cls, classes, radius, rows, keep);
    const std::string what = "trial " + std::to_string(trial);
    ASSERT_EQ(got.shortlist.size(), std::size_t(keep)) << what;
    // Within the shortlist it is exact: the brute force over the shortlisted classes.
    std::vector<unsigned char> searched(std::size_t(classes), 0);
    for (const int c : got.shortlist) searched[std::size_t(c)] = 1;
    expect_same(got, brute_over(query, s, searched, q, radius), what + " within the shortlist");
    const bool same =
        got.best == brute.best && got.second == brute.second &&
        got.distance[std::size_t(got.best)] == brute.distance[std::size_t(brute.best)] &&
        got.distance[std::size_t(got.second)] == brute.distance[std::size_t(brute.second)];
    if (got.proven_exact) {
      ++proven;
      expect_same(got, brute, what + " proven");
    } else if (!same) {
      ++differ;
    } else {
      ++same_unproven;
    }
  }
  EXPECT_GT(proven, 0);
  EXPECT_GT(differ, 0);
  std::printf("[ shortlist ] proven exact %d, differs %d, same but not proven %d of 300\n", proven,
              differ, same_unproven);
}

TEST(WarpSearch, AShortlistThatLeavesOutTheNearestClassSaysSo) {
  // Over the leading 2 of 4 rows classes 0 and 1 are nearest; over all 4 class 2 is, far: the
  // shortlist of 2 decides class 0 where the exact search decides class 2, and does not claim
  // to be exact.
  const int q = 8;
  MatrixXd query = MatrixXd::Zero(4, q);
  MatrixXd ex(4, 3 * q);
  const double lead[] = {0.0, 1.0, 3.0}, rest[] = {10.0, 10.0, 0.0};
  for (int c = 0; c < 3; ++c) {
    ex.block(0, c * q, 2, q).setConstant(lead[c]);
    ex.block(2, c * q, 2, q).setConstant(rest[c]);
  }
  const std::vector<int> cls{0, 1, 2};
  const MatrixXd packed = pack_exemplars(ex, q, 1),
                 packed_lead = pack_exemplars(ex.topRows(2), q, 1);
  const NearestClasses exact = nearest_classes_packed(query, packed, cls, 3, 1);
  const NearestClasses got = nearest_classes_shortlist(query, packed, packed_lead, cls, 3, 1, 2, 2);
  EXPECT_EQ(exact.best, 2);
  EXPECT_EQ(exact.distance[2], std::sqrt(9.0 * 2 * q));
  EXPECT_EQ(got.shortlist, (std::vector<int>{0, 1}));
  EXPECT_EQ(got.best, 0);
  EXPECT_EQ(got.second, 1);
  EXPECT_EQ(got.distance[0], std::sqrt(100.0 * 2 * q));
  EXPECT_EQ(got.distance[2], kInf);  // left out
  EXPECT_FALSE(got.proven_exact);
  // Keeping 3 classes it is the exact search, and proven.
  const NearestClasses three =
      nearest_classes_shortlist(query, packed, packed_lead, cls, 3, 1, 2, 3);
  expect_same(three, exact, "keep 3");
  EXPECT_TRUE(three.proven_exact);
  EXPECT_THROW(nearest_classes_shortlist(query, packed, packed_lead, cls, 3, 1, 5, 2), Error);
}

TEST(WarpSearch, ClassifyWithAShortlistIsTheShortlistSearchOnMsrAction3D) {
  // classify() with WarpConfig::shortlist_rows (k 16, displacement 1, shortlist of 2 classes by
  // the leading 8 rows): its decision, runner-up, distance and margin are those of
  // nearest_classes_shortlist over the exemplars as classify compares them, on the direct or the
  // mirrored sequence; unknown and the gate read them. Training subjects only: 1, 3, 5 learned,
  // 7 and 9 classified. Also counted: how often it differs from the exact search, and that its
  // margin is never below the exact one where the decision is the same.
  if (!std::filesystem::is_directory(kMsrDir))
    GTEST_SKIP() << kMsrDir << " absent: MSR Action3D test";
  const Layout& layout = msr::layout(2);
  const EvalConfig config = default_eval_config(layout);
  const auto [train, probe] = read_msr(
      [](int subject) { return msr::is_train_subject(subject) ? (subject <= 5 ? 0 : 1) : -1; });
  ASSERT_GT(train.size(), 150u);
  ASSERT_GT(probe.size(), 100u);
  Config c = default_model_config();
  c.k = 16;
  c.warp.displacement = 1.0;
  c.warp.shortlist_rows = 8;
  c.warp.shortlist_classes = 2;
  Config exact_config = c;
  exact_config.warp.shortlist_rows = 0;
  IncrementalPca m(c), exact(exact_config);
  for (IncrementalPca* x : {&m, &exact}) {
    x->set_layout(layout);
    x->set_preparation(config.prepare);
    for (const auto& s : train) x->update(s);
  }
  const Store store = store_of(m);
  const int q = store.q, radius = store.radius;
  const auto classes = m.classes();
  const std::vector<int>& cls = store.cls;
  ASSERT_EQ(store.features.rows(), 32);
  const MatrixXd packed = pack_exemplars(store.features, q, radius);
  const MatrixXd lead = pack_exemplars(store.features.topRows(8), q, radius);
  const std::vector<std::size_t> map = mirror_map(layout);
  const int n = int(classes.size());
  int differ = 0, unproven = 0, wider = 0;
  for (std::size_t i = 0; i < probe.size(); ++i) {
    const Sequence& s = probe[i];
    const std::string what = "sequence " + std::to_string(i);
    const auto [direct, flipped] = probe_of(store, s.X, map, 0.0, 1.0);
    const Classification got = m.classify(s);
    const NearestClasses want = nearest_classes_shortlist(got.mirrored ? flipped : direct, packed,
                                                          lead, cls, n, radius, 8, 2);
    expect_decides_as(got, want, classes, what);
    const Classification x = exact.classify(s);
    unproven += !want.proven_exact;
    if (x.label != got.label || x.runner_up != got.runner_up || x.distance != got.distance) {
      ++differ;
    } else {
      EXPECT_EQ(x.mirrored, got.mirrored) << what;
      EXPECT_EQ(x.unknown, got.unknown) << what;
    }
    if (x.label == got.label && x.mirrored == got.mirrored) {
      EXPECT_GE(got.margin, x.margin) << what;
      wider += got.margin > x.margin;
    }
  }
  std::printf(
      "[ shortlist ] %zu sequences: %d differ from the exact search (label, runner-up or "
      "distance), %d not proven exact, %d with a wider margin\n",
      probe.size(), differ, unproven, wider);
}
