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
// The vector kernels it uses: `best` the widest the processor offers (AVX2's four lanes when
// present, chosen at run time; the build targets baseline x86-64), `baseline` SSE2's two lanes
// (for the tests of both). Either gives the same result, bit for bit.
enum class WarpKernels { best, baseline };
NearestClasses nearest_classes_packed(const Eigen::MatrixXd& query_features,
                                      const Eigen::MatrixXd& packed, std::span<const int> cls,
                                      int classes, int radius,
                                      double ceiling = std::numeric_limits<double>::infinity(),
                                      WarpKernels kernels = WarpKernels::best);
// Whether WarpKernels::best is wider than the baseline on this processor.
bool warp_kernels_wide();

// The brute force: the full warping of every exemplar, no bound, no abandoning. distance[c] is
// exact for every class (+inf without exemplars, or at or above a finite `ceiling`); best and
// second the two nearest (ties: the lower class index). The reference of the pruned search in the
// tests and its peer in the benchmark.
NearestClasses nearest_classes_exhaustive(const Eigen::MatrixXd& query_features,
                                          const Eigen::MatrixXd& exemplars,
                                          std::span<const int> cls, int classes, int radius,
                                          double ceiling = std::numeric_limits<double>::infinity());

}  // namespace mimic
