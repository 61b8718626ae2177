// Classification in the eigenspace by time-warped nearest neighbour (docs/learning.md,
// "Classification"; docs/evaluation.md for how its settings were chosen).
//
// A sequence X_i (dims*l x q) is projected frame by frame into the spatial eigenspace,
// A = E^T X (k x q: the trajectory of the behaviour through the eigen poses), optionally extended
// with the velocity of that trajectory, and compared with every stored exemplar of every class by
// dynamic time warping (DTW) inside a Sakoe-Chiba band, so that a behaviour performed faster,
// slower or shifted in phase within its segment still lies near its class. LB_Keogh lower bounds
// and early abandoning skip the exemplars that cannot change the two nearest classes, so the
// result (nearest class, runner-up, their distances) is exactly that of the full search.
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <limits>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "core/markers.hpp"

namespace mimic {

// How sequences are compared (Config::warp; used by ClassifyBy::warped).
struct WarpConfig {
  // Sakoe-Chiba band radius as a fraction of the sequence length: frame i of one sequence may be
  // matched with frames i - r .. i + r of the other, r = round(window * (q - 1)). 0 = no warping
  // (frame by frame, the Frobenius distance of ClassifyBy::nearest_neighbour).
  double window = 0.1;
  // Weight of the velocity of the coefficient trajectory (per unit of sequence time: the
  // central difference times q - 1) appended to every frame's coefficients. 0 = positions only.
  double velocity = 0.0;
  // Left-handed performers: when > 0, the sequence mirrored left to right (core/classifier.hpp
  // mirror_map) is classified too, and its decision replaces the direct one when its distance is
  // below `mirror` times the direct distance. 0 = off. Needs a layout whose marker names pair the
  // sides (l_/r_, left_/right_, _l/_r, _left/_right).
  double mirror = 0.0;
  // Weight of the trajectory's displacement from its first frame, A - A_0 (the motion from the
  // initial pose, EigenJoints' f_ci seen in the eigenspace; docs/evaluation.md, "Session 8"),
  // appended to every frame's features after the velocity (last here, so that the
  // brace-initialised {window, velocity, mirror} of older code keeps its meaning). 0 = off. It
  // doubles the values the warping compares, and so about doubles the classification time.
  double displacement = 0.0;
  // A shortlist in front of the search (core/warp_search.hpp, nearest_classes_shortlist): when
  // 0 < shortlist_rows < the frame features' rows, the exact pruned search over only the leading
  // `shortlist_rows` rows of every frame's features (with displacement at k 16, shortlist_rows 8:
  // the first 8 eigen coefficients, what a k 8 model without displacement compares) picks the
  // `shortlist_classes` nearest classes (a class's distance: its nearest exemplar's), and the
  // exact search over all the rows decides among their exemplars only. NOT exact: a class left
  // out of the shortlist is never the decision nor the runner-up, so the decision can differ from
  // the full search's and the margin (runner-up: the second nearest class of the shortlist) is at
  // least the full search's when the decision is the same. 0 = off, the exact search (the
  // default until session 11, and what a model file without these fields means).
  int shortlist_rows = 0;
  int shortlist_classes = 2;  // 2 .. kMaxShortlistClasses, read only when shortlist_rows > 0
  bool operator==(const WarpConfig&) const = default;
};

// The largest WarpConfig::shortlist_classes.
inline constexpr int kMaxShortlistClasses = 64;

// Band radius for q frames.
int warp_radius(std::size_t q, double window);

// Per-frame features of a coefficient trajectory A (k x q): A itself, with velocity > 0 followed by
// velocity * dA/dt (central differences inside, one-sided at the ends, times q - 1), then with
// displacement > 0 by displacement * (F_j - F_0) of those features F (frame j's minus the first
// frame's), so (k, 2k or 4k) x q.
Eigen::MatrixXd frame_features(const Eigen::MatrixXd& coefficients, double velocity,
                               double displacement = 0.0);
// The rows frame_features gives for k coefficients and q frames.
Eigen::Index frame_feature_rows(Eigen::Index k, Eigen::Index q, double velocity,
                                double displacement);

// DTW of two feature sequences of `dim` x q values each (column-major, column j = frame j):
// steps (1,0), (0,1), (1,1), local cost the squared Euclidean distance, |i - j| <= radius.
// Returns the square root of the cheapest path's cost; +inf as soon as every partial path
// exceeds `abandon` (a distance, not squared). `remaining`, when given, holds q + 1 values:
// remaining[j] a lower bound of the squared cost of matching b's frames j.. (lb_keogh's suffix
// sums against a's envelope), so a path is abandoned as soon as it plus what it must still pay
// exceeds `abandon`.
double warped_distance(const double* a, const double* b, int dim, int q, int radius,
                       double abandon = std::numeric_limits<double>::infinity(),
                       const double* remaining = nullptr);

// The LB_Keogh envelope of a feature sequence: per frame and dimension the maximum and minimum
// over frames j - radius .. j + radius.
struct Envelope {
  Eigen::MatrixXd upper, lower;  // dim x q
};
Envelope envelope(const Eigen::MatrixXd& features, int radius);
// Lower bound of warped_distance(query, b) for the query whose envelope this is; returns +inf
// once it exceeds `abandon`. With `remaining` (q + 1 values): also the bound's suffix sums per
// frame of b, remaining[j] = the squared bound of b's frames j.., remaining[q] = 0 (for
// warped_distance's `remaining`).
double lb_keogh(const Envelope& query, const double* b,
                double abandon = std::numeric_limits<double>::infinity(),
                double* remaining = nullptr);

// A tighter bound of the same cost: every warping path starts at (0, 0) and ends at (q - 1, q - 1),
// so b's first and last frames count their exact squared distance to the query's (`query`,
// dim x q values), the frames between their LB_Keogh term. At least lb_keogh(envelope, b), at most
// warped_distance(query, b). Returns +inf once it exceeds `abandon`; `remaining` as for lb_keogh
// (filled only when the result is finite).
double lb_keogh_ends(const double* query, const Envelope& envelope, const double* b,
                     double abandon = std::numeric_limits<double>::infinity(),
                     double* remaining = nullptr);

// The nearest classes of a query among exemplars. Exemplar e is columns [e*q, (e+1)*q) of
// `exemplars` (dim x q*n) and belongs to class cls[e] (0 <= cls[e] < classes).
struct NearestClasses {
  // Per class: the distance to its nearest exemplar, exact for `best` and `second`; for the other
  // classes a value >= distance[second] (their exemplars were skipped once they could not come
  // nearer), +inf for a class without exemplars.
  std::vector<double> distance;
  int best = -1, second = -1;  // -1 when there are fewer classes with exemplars
  // The nearest classes, nearest first, whose distances are exact: best, second and, for a search
  // asked to keep more (core/warp_search.hpp, SearchOptions::keep), the next ones.
  std::vector<int> ranked;
  // Per class: the exemplar whose distance is distance[c] (SIZE_MAX where none was computed).
  std::vector<std::size_t> exemplar;
  std::size_t compared = 0;  // exemplars whose DTW was computed (possibly abandoned)
  std::size_t bounded = 0;   // exemplars skipped by their lower bound
  // The shortlist's search (core/warp_search.hpp): the classes it searched in full (empty for the
  // exact search), and whether its best and second are provably the exact search's (always true
  // for the exact search; see nearest_classes_shortlist).
  std::vector<int> shortlist;
  bool proven_exact = true;
};
// With a finite `ceiling`, exemplars farther than it are of no interest: the result holds only
// distances below it (a class whose exemplars are all farther is +inf).
NearestClasses nearest_classes(const Eigen::MatrixXd& query_features,
                               const Eigen::MatrixXd& exemplars, std::span<const int> cls,
                               int classes, int radius,
                               double ceiling = std::numeric_limits<double>::infinity());

// Left/right pairs of a layout by marker name (l_x/r_x, left_x/right_x, x_l/x_r, x_left/x_right):
// map[i] is the marker that mirrors marker i (i itself for a marker without a partner). Empty
// when the layout has no pair.
std::vector<std::size_t> mirror_map(const Layout& layout);
// X mirrored left to right: every marker swapped with its partner and its first coordinate
// reflected, per frame, about the root marker's (which stays where it was), or about the mean
// of all markers when root < 0. `map` from mirror_map().
Eigen::MatrixXd mirror_sequence(const Eigen::MatrixXd& X, int dims,
                                std::span<const std::size_t> map, int root = -1);

}  // namespace mimic
