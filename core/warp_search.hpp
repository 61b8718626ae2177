// The exact nearest-class search of the time-warped nearest neighbour (core/classifier.hpp), and
// its brute-force peer.
//
// The pruned search gives the nearest class and the runner-up with their exact distances (what
// the class decision, the margin, the unknown threshold and the self-training gate read), bit for
// bit those of the exhaustive search, while skipping most of the warping: a cascade of lower
// bounds (every path's two end cells, from a compact copy of the end frames; LB_Keogh of the
// exemplar against the query's envelope; LB_Keogh of the query against the exemplar's cached
// envelope; the end cells exact in both), per class the exemplar of the smallest end bound first
// (to give the nearest two classes a first distance), then every exemplar in memory order, and the
// warping abandoned as soon as every cell's cost so far plus what the rest of its path must still
// pay (both bounds' suffix sums) exceeds what the exemplar must beat: its own class's best so far
// and the runner-up's distance. An exemplar is skipped only when it can neither improve its class
// nor bring it into the nearest two, so the two come out exact. The costs are summed in the same
// order as the brute force's (several cells at a time in the lanes of a vector, each in order),
// so the distances are equal, not only close.
#pragma once

#include <Eigen/Core>
#include <limits>
#include <span>

#include "core/classifier.hpp"

namespace mimic {

// Exemplars packed with their LB_Keogh envelopes for nearest_classes_packed: `exemplars` is
// dim x q*n (exemplar e in columns [e*q, (e+1)*q), column j its frame j); the result is q x
// 3*dim*n, each trajectory stored dimension by dimension (transposed: columns [e*dim, (e+1)*dim)
// hold exemplar e's frames as rows), the n exemplars first, then their upper envelopes, then their
// lower ones (frame j's maximum and minimum over frames j - radius .. j + radius). The search reads
// the first block in order, and the envelopes of the few exemplars that get that far.
Eigen::MatrixXd pack_exemplars(const Eigen::MatrixXd& exemplars, int q, int radius);
// The same into `packed`, reusing its memory when its shape is already the result's (the
// classifier's cache, rebuilt after every learned sequence, so allocates nothing once the store is
// full).
void pack_exemplars(const Eigen::MatrixXd& exemplars, int q, int radius, Eigen::MatrixXd& packed);

// nearest_classes() (core/classifier.hpp) over packed exemplars; `radius` must be the one they
// were packed with. The same result: best, second and their distances exact, the other classes
// at least distance[second] (or +inf), and with a finite `ceiling` only distances below it.
// The vector kernels it uses: `best` the widest the processor offers (AVX-512's eight lanes when
// present, else AVX2's four, chosen at run time; the build targets baseline x86-64),
// `four_lanes` AVX2's four when present (else the baseline), `baseline` SSE2's two lanes (for the
// tests of each). Any gives the same result, bit for bit.
enum class WarpKernels { best, baseline, four_lanes };
NearestClasses nearest_classes_packed(const Eigen::MatrixXd& query_features,
                                      const Eigen::MatrixXd& packed, std::span<const int> cls,
                                      int classes, int radius,
                                      double ceiling = std::numeric_limits<double>::infinity(),
                                      WarpKernels kernels = WarpKernels::best);
// The same search with the options of a restricted search (the shortlist's second stage):
struct SearchOptions {
  double ceiling = std::numeric_limits<double>::infinity();
  WarpKernels kernels = WarpKernels::best;
  // The nearest classes whose distances come out exact (NearestClasses::ranked), 2 ..
  // kMaxShortlistClasses: an exemplar is skipped only when it can neither improve its class nor
  // bring it into the nearest `keep`.
  int keep = 2;
  // When not empty (one value per class): only the exemplars of the classes with a nonzero value
  // are searched, as if the others had none (their distance +inf; compared + bounded counts only
  // the searched ones).
  std::span<const unsigned char> classes_searched;
  // When not empty: these exemplars are visited first, in this order (those of classes not
  // searched are ignored), instead of each class's exemplar of the smallest end bound, nearest
  // first. The result does not depend on the order, only the time.
  std::span<const std::size_t> first;
};
NearestClasses nearest_classes_packed(const Eigen::MatrixXd& query_features,
                                      const Eigen::MatrixXd& packed, std::span<const int> cls,
                                      int classes, int radius, const SearchOptions& options);

// The shortlist (WarpConfig::shortlist_rows, shortlist_classes): stage 1, the exact pruned search
// over the leading `rows` rows of the features (`packed_lead`: pack_exemplars of the exemplars'
// top `rows` rows), keeping the `keep` nearest classes; stage 2, the exact pruned search over all
// the rows (`packed`) restricted to those classes' exemplars, each class's stage-1 nearest
// exemplar visited first (stage 1's nearest class first). The result is stage 2's: best, second
// and their distances exact among the shortlisted classes; the classes left out +inf; compared
// and bounded summed over both stages; `shortlist` the stage-1 classes, nearest first.
//
// Not exact: a class left out can be nearer over all the rows than the shortlisted ones. It is
// provably not when stage 2's runner-up is below stage 1's distance of the keep-th class (or when
// stage 1 found fewer than `keep` classes): a warping over fewer rows never costs more (the
// squared costs are sums of non-negative terms, summed in the same order), so a class left out is
// at least that far over all the rows. `proven_exact` says so; false does not mean that the
// result differs, only that it was not proven equal.
NearestClasses nearest_classes_shortlist(const Eigen::MatrixXd& query_features,
                                         const Eigen::MatrixXd& packed,
                                         const Eigen::MatrixXd& packed_lead,
                                         std::span<const int> cls, int classes, int radius,
                                         int rows, int keep,
                                         double ceiling = std::numeric_limits<double>::infinity(),
                                         WarpKernels kernels = WarpKernels::best);

// Whether WarpKernels::best is wider than the baseline on this processor, and its lanes (8, 4
// or 2).
bool warp_kernels_wide();
int warp_kernel_lanes();

// The brute force: the full warping of every exemplar, no bound, no abandoning. distance[c] is
// exact for every class (+inf without exemplars, or at or above a finite `ceiling`); best and
// second the two nearest (ties: the lower class index). The reference of the pruned search in the
// tests and its peer in the benchmark.
NearestClasses nearest_classes_exhaustive(const Eigen::MatrixXd& query_features,
                                          const Eigen::MatrixXd& exemplars,
                                          std::span<const int> cls, int classes, int radius,
                                          double ceiling = std::numeric_limits<double>::infinity());

}  // namespace mimic
