// The warping kernels of core/classifier.hpp (DTW in a band, LB_Keogh envelopes and bounds) and
// the nearest-class searches of core/warp_search.hpp.
#include "core/warp_search.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string>
#include <utility>
#include <vector>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "base/error.hpp"

namespace mimic {

namespace {

using Eigen::Index;
using Eigen::MatrixXd;

constexpr double kInf = std::numeric_limits<double>::infinity();

// ---- per-frame kernels, the frame size D a template parameter for the usual k (4, 8, 16: k and
// 2k with velocity); D = 0: `dim` values.

template <int D>
double frame_cost(const double* a, const double* b, int dim) {
  const int n = D > 0 ? D : dim;
  double s = 0;
  for (int d = 0; d < n; ++d) {
    const double t = a[d] - b[d];
    s += t * t;
  }
  return s;
}

// The squared LB_Keogh term of frame x against an envelope frame: the part of each value above
// the upper envelope or below the lower one (at most one of the two is positive). Branch-free:
// with branches (what std::max compiles to here) the mispredictions cost more than the sums.
template <int D>
double outside(const double* x, const double* up, const double* lo, int dim) {
#if defined(__SSE2__)
  if constexpr (D > 0 && D % 2 == 0) {
    const __m128d zero = _mm_setzero_pd();
    __m128d acc = zero;
    for (int d = 0; d < D; d += 2) {
      const __m128d v = _mm_loadu_pd(x + d);
      const __m128d t = _mm_add_pd(_mm_max_pd(_mm_sub_pd(v, _mm_loadu_pd(up + d)), zero),
                                   _mm_max_pd(_mm_sub_pd(_mm_loadu_pd(lo + d), v), zero));
      acc = _mm_add_pd(acc, _mm_mul_pd(t, t));
    }
    return _mm_cvtsd_f64(acc) + _mm_cvtsd_f64(_mm_unpackhi_pd(acc, acc));
  }
#endif
  const int n = D > 0 ? D : dim;
  double f = 0;
  for (int d = 0; d < n; ++d) {
    const double t = std::max(x[d] - up[d], 0.0) + std::max(lo[d] - x[d], 0.0);
    f += t * t;
  }
  return f;
}

// Calls f.template operator()<D>() with D the unrolled size for dim, else 0.
template <class F>
decltype(auto) by_dim(int dim, F&& f) {
  switch (dim) {
    case 4:
      return f.template operator()<4>();
    case 8:
      return f.template operator()<8>();
    case 16:
      return f.template operator()<16>();
    case 32:
      return f.template operator()<32>();
    default:
      return f.template operator()<0>();
  }
}

// Two rows of the cost matrix for q frames (index 0: the border column j = -1), as dtw_rows
// reads them: on the stack for the usual lengths, not initialised (dtw_rows writes every cell it
// reads).
struct Rows {
  explicit Rows(int q) {
    const std::size_t n = 2 * std::size_t(q + 1);
    if (n > small.size()) {
      big.resize(n);
      data = big.data();
    } else {
      data = small.data();
    }
  }
  std::array<double, 2 * 129> small;
  std::vector<double> big;
  double* data = nullptr;
};

// The DTW recurrence in the band |i - j| <= radius (radius >= 1) of q x q frames: fill(i, lo,
// hi) returns the local costs of row i (frame i of the query against the candidate's frames
// lo..hi), cost[j] for j = lo..hi. The squared cost is abandoned (+inf) as soon as every cell of a
// row, its cost so far plus what a path through it must still pay, exceeds `limit`: at least
// rest_a[i + 1] (the query's frames after i, each matched at least once) and at least
// rest_b[j + 1] (the candidate's frames after j); with Rest false both are null (nothing known),
// with Rest true neither is. `rows` holds 2 * (q + 1) values (any: only what a row writes is
// read). Returns the squared cost.
template <bool Rest, class Fill>
[[gnu::always_inline]] inline double dtw_rows(int q, int radius, double limit, const double* rest_a,
                                              const double* rest_b, double* rows,
                                              const Fill& fill) {
  // D[i][j] for |i - j| <= radius, indexed by j + 1 (index 0: the border column j = -1). A row
  // reads the row before at lo .. hi + 1: each row writes lo (+inf: outside the band), the band
  // lo + 1 .. hi + 1, and hi + 2 (+inf: outside the band, read by the next row) when within the
  // row; the row before the first, D[-1][*], is 0 at -1 and +inf where the first row reads it.
  double* prev = rows;
  double* cur = rows + q + 1;
  prev[0] = 0.0;  // D[-1][-1]
  for (int j = 1; j <= std::min(q, radius + 1); ++j) prev[j] = kInf;
  for (int i = 0; i < q; ++i) {
    const int lo = std::max(0, i - radius), hi = std::min(q - 1, i + radius);
    const double* cost = fill(i, lo, hi);
    cur[lo] = kInf;
    if (hi + 2 <= q) cur[hi + 2] = kInf;
    const double after_a = Rest ? rest_a[i + 1] : 0.0;
    double left = kInf;  // D[i][j - 1]
    double row_min = kInf;
    // (The band's full rows at the default radius 3, seven cells, unrolled: no loop exit to
    // predict on the rows' changing widths; the same operations in the same order. Session 13:
    // 3.9% fewer instructions per search, 1-5% less time.)
    if (hi - lo == 6) {
#pragma GCC unroll 7
      for (int t = 0; t < 7; ++t) {
        const int j = lo + t;
        const double v = cost[j] + std::min(std::min(prev[j], prev[j + 1]), left);
        cur[j + 1] = v;
        left = v;
        row_min = std::min(row_min, v + (Rest ? std::max(after_a, rest_b[j + 1]) : after_a));
      }
    } else {
      for (int j = lo; j <= hi; ++j) {
        const double v = cost[j] + std::min(std::min(prev[j], prev[j + 1]), left);
        cur[j + 1] = v;
        left = v;
        row_min = std::min(row_min, v + (Rest ? std::max(after_a, rest_b[j + 1]) : after_a));
      }
    }
    if (row_min > limit) return kInf;
    std::swap(prev, cur);
  }
  return prev[q] > limit ? kInf : prev[q];
}

// Scratch for one row's costs: on the stack for the usual lengths.
struct RowCosts {
  explicit RowCosts(int q) {
    if (std::size_t(q) > small.size()) {
      big.resize(std::size_t(q));
      data = big.data();
    } else {
      data = small.data();
    }
  }
  std::array<double, 128> small;
  std::vector<double> big;
  double* data = nullptr;
};

// DTW of query a (frames of `dim` values, frame i at a + i*dim) and candidate b (frame j at
// b + j*bstride), as dtw_rows.
template <int D>
double band(const double* a, const double* b, std::size_t bstride, int dim, int q, int radius,
            double limit, const double* rest_a, const double* rest_b) {
  const std::size_t astep = D > 0 ? std::size_t(D) : std::size_t(dim);
  RowCosts cost(q);
  Rows rows(q);
  double* c = cost.data;
  auto fill = [&](int i, int lo, int hi) {
    const double* ai = a + std::size_t(i) * astep;
    for (int j = lo; j <= hi; ++j) c[j] = frame_cost<D>(ai, b + std::size_t(j) * bstride, dim);
    return static_cast<const double*>(c);
  };
  if (rest_a && rest_b) return dtw_rows<true>(q, radius, limit, rest_a, rest_b, rows.data, fill);
  if (!rest_a && !rest_b)
    return dtw_rows<false>(q, radius, limit, nullptr, nullptr, rows.data, fill);
  // One of the two known: the other nothing (zeros).
  RowCosts zeros(q + 1);
  std::fill_n(zeros.data, q + 1, 0.0);
  return dtw_rows<true>(q, radius, limit, rest_a ? rest_a : zeros.data,
                        rest_b ? rest_b : zeros.data, rows.data, fill);
}

// The squared warped distance (see band()), any radius.
double warp_squared(const double* a, const double* b, std::size_t bstride, int dim, int q,
                    int radius, double limit, const double* rest_a, const double* rest_b) {
  if (q <= 0) return 0.0;
  if (radius <= 0) {  // no warping: the diagonal path
    return by_dim(dim, [&]<int D>() {
      double s = 0;
      for (int j = 0; j < q; ++j) {
        s +=
            frame_cost<D>(a + std::size_t(j) * std::size_t(dim), b + std::size_t(j) * bstride, dim);
        const double after = std::max(rest_a ? rest_a[j + 1] : 0.0, rest_b ? rest_b[j + 1] : 0.0);
        if (s + after > limit) return kInf;
      }
      return s;
    });
  }
  radius = std::min(radius, q - 1);
  return by_dim(
      dim, [&]<int D>() { return band<D>(a, b, bstride, dim, q, radius, limit, rest_a, rest_b); });
}

// Suffix sums in place: per-frame terms t[0..q-1] -> t[j] = sum of t[j..q-1], t[q] = 0.
[[gnu::always_inline]] inline void suffix_sums(double* t, int q) {
  t[q] = 0;
  for (int j = q - 1; j >= 0; --j) t[j] += t[j + 1];
}

// LB_Keogh of x's frames (stride xstride) against an envelope (frame j's upper values at
// up + j*estride, lower at lo + j*estride), the first and last frames replaced by their exact
// cost to y's (every path starts at (0, 0) and ends at (q - 1, q - 1)): `ends` is that exact part,
// already computed. Per-frame terms into t (q + 1 values, then suffix sums). Returns the squared
// bound, +inf once it exceeds `limit`.
template <int D>
double bound_ends(const double* x, std::size_t xstride, const double* up, const double* lo,
                  std::size_t estride, int dim, int q, double first, double last, double limit,
                  double* t) {
  double s = first + last;
  if (s > limit) return kInf;
  if (t) {
    t[0] = first;
    t[q - 1] = last;
  }
  for (int j = 1; j < q - 1; ++j) {
    const std::size_t xe = std::size_t(j) * xstride, ee = std::size_t(j) * estride;
    const double f = outside<D>(x + xe, up + ee, lo + ee, dim);
    s += f;
    if (t) t[j] = f;
    if (s > limit) return kInf;
  }
  if (t) suffix_sums(t, q);
  return s;
}

// exemplars: dim x (q * n * parts) for n exemplars of the query's shape.
void check_shape(const MatrixXd& query, const MatrixXd& exemplars, Index parts, std::size_t n) {
  const Index q = query.cols();
  if (exemplars.rows() != query.rows() || exemplars.cols() != Index(n) * q * parts)
    throw Error("classifier: " + std::to_string(n) + " exemplars of " +
                std::to_string(query.rows()) + " x " + std::to_string(q) +
                (parts > 1 ? " packed with their envelopes" : "") + " expected, got " +
                std::to_string(exemplars.rows()) + " x " + std::to_string(exemplars.cols()));
}

int check_class(int c, int classes) {
  if (c < 0 || c >= classes) throw Error("classifier: exemplar of class " + std::to_string(c));
  return c;
}

// A result with every class at +inf.
NearestClasses no_classes(int classes) {
  NearestClasses out;
  out.distance.assign(std::size_t(std::max(classes, 0)), kInf);
  return out;
}

// best and second of per-class distances: the two smallest finite ones (ties: lower index).
void nearest_two(NearestClasses& out) {
  for (std::size_t c = 0; c < out.distance.size(); ++c) {
    const double d = out.distance[c];
    if (!std::isfinite(d)) continue;
    if (out.best < 0 || d < out.distance[std::size_t(out.best)]) {
      out.second = out.best;
      out.best = int(c);
    } else if (out.second < 0 || d < out.distance[std::size_t(out.second)]) {
      out.second = int(c);
    }
  }
}

}  // namespace

// ---- core/classifier.hpp ------------------------------------------------------------------------

double warped_distance(const double* a, const double* b, int dim, int q, int radius, double abandon,
                       const double* remaining) {
  const double limit = abandon == kInf ? kInf : abandon * abandon;
  const double s = warp_squared(a, b, std::size_t(dim), dim, q, radius, limit, nullptr, remaining);
  return s == kInf ? kInf : std::sqrt(s);
}

Envelope envelope(const MatrixXd& F, int radius) {
  const Index dim = F.rows(), q = F.cols();
  Envelope e{MatrixXd(dim, q), MatrixXd(dim, q)};
  for (Index j = 0; j < q; ++j) {
    const Index lo = std::max<Index>(0, j - radius), hi = std::min<Index>(q - 1, j + radius);
    e.upper.col(j) = F.middleCols(lo, hi - lo + 1).rowwise().maxCoeff();
    e.lower.col(j) = F.middleCols(lo, hi - lo + 1).rowwise().minCoeff();
  }
  return e;
}

double lb_keogh(const Envelope& query, const double* b, double abandon, double* remaining) {
  const int dim = int(query.upper.rows()), q = int(query.upper.cols());
  const double limit = abandon == kInf ? kInf : abandon * abandon;
  const double* up = query.upper.data();
  const double* lo = query.lower.data();
  double s = 0;
  for (int j = 0; j < q; ++j) {
    const std::size_t at = std::size_t(j) * std::size_t(dim);
    const double f = outside<0>(b + at, up + at, lo + at, dim);
    s += f;
    if (remaining) remaining[j] = f;
    if (s > limit && !remaining) return kInf;
  }
  if (remaining) suffix_sums(remaining, q);
  return s > limit ? kInf : std::sqrt(s);
}

double lb_keogh_ends(const double* query, const Envelope& envelope, const double* b, double abandon,
                     double* remaining) {
  const int dim = int(envelope.upper.rows()), q = int(envelope.upper.cols());
  if (q < 2) return lb_keogh(envelope, b, abandon, remaining);
  const double limit = abandon == kInf ? kInf : abandon * abandon;
  const std::size_t last = std::size_t(q - 1) * std::size_t(dim);
  const double s = by_dim(dim, [&]<int D>() {
    return bound_ends<D>(b, std::size_t(dim), envelope.upper.data(), envelope.lower.data(),
                         std::size_t(dim), dim, q, frame_cost<D>(query, b, dim),
                         frame_cost<D>(query + last, b + last, dim), limit, remaining);
  });
  return s == kInf ? kInf : std::sqrt(s);
}

NearestClasses nearest_classes(const MatrixXd& query, const MatrixXd& exemplars,
                               std::span<const int> cls, int classes, int radius, double ceiling) {
  check_shape(query, exemplars, 1, cls.size());
  const int q = int(query.cols());
  radius = std::clamp(radius, 0, std::max(q - 1, 0));
  return nearest_classes_packed(query, pack_exemplars(exemplars, q, radius), cls, classes, radius,
                                ceiling);
}

// ---- core/warp_search.hpp -----------------------------------------------------------------------

namespace {

// ---- the pruned search's kernels, on trajectories stored dimension by dimension ("dim-major":
// value d of frame j at [d * q + j]), so that neighbouring frames lie side by side and W cells of
// a row, or W frames of a bound, are computed at once in the lanes of a vector (W = 2 with the
// baseline's SSE2, 4 in the AVX2 build of the search, 8 in the AVX-512 one, chosen at run time).
// Each lane sums its dimensions in order, as frame_cost() does, and no multiply-add is fused (AVX2
// has no FMA; AVX-512F has, and this file is compiled with -ffp-contract=off for it): the costs
// are bit for bit those of the frame-major kernels (and of the brute force). The kernels are
// always inlined so that they are compiled for the search that calls them, and pass no vector by
// value (the AVX2 one would change the calling convention of the baseline's copies).

template <int W>
struct Lanes;
template <>
struct Lanes<2> {
  using type = double __attribute__((vector_size(16)));
};
template <>
struct Lanes<4> {
  using type = double __attribute__((vector_size(32)));
};
template <>
struct Lanes<8> {
  using type = double __attribute__((vector_size(64)));
};

// One chunk of W costs: frame i of a against b's frames j0 .. j0 + W - 1 (j0 + W <= q) into
// cost[j0 ..], each lane the dimensions summed in order, as cost_t. No multiply-add is fused only
// because this file is compiled with -ffp-contract=off (core/CMakeLists.txt): GCC contracts
// separate statements too in C++ modes, and AVX-512F has FMA.
template <int D, int W>
[[gnu::always_inline]] inline void chunk_costs(const double* a, int i, const double* b, int q,
                                               int dim, int j0, double* cost) {
  using V = typename Lanes<W>::type;
  const int n = D > 0 ? D : dim;
  const std::size_t sq = std::size_t(q);
  V acc = {};
  for (int d = 0; d < n; ++d) {
    V x;
    std::memcpy(&x, b + std::size_t(d) * sq + std::size_t(j0), sizeof x);
    const V t = a[std::size_t(d) * sq + std::size_t(i)] - x;
    const V t2 = t * t;
    acc = acc + t2;
  }
  std::memcpy(cost + j0, &acc, sizeof acc);
}

// The cost of frame i of dim-major a against frame j of dim-major b (q frames each).
template <int D>
[[gnu::always_inline]] inline double cost_t(const double* a, int i, const double* b, int j, int q,
                                            int dim) {
  const int n = D > 0 ? D : dim;
  double s = 0;
  for (int d = 0; d < n; ++d) {
    const double t = a[std::size_t(d) * std::size_t(q) + std::size_t(i)] -
                     b[std::size_t(d) * std::size_t(q) + std::size_t(j)];
    s += t * t;
  }
  return s;
}

// Calls f(j0, j1) for pairs of W-frame chunks starting at j0 and j1 that together cover frames
// lo..hi (hi - lo + 1 >= W): lo, lo + W, ..., the last one starting at hi - W + 1 (so it may
// overlap the one before it, and j1 == j0 when there is only one). Two chunks at a time are two
// independent sums in flight: each lane's sum over the dimensions is a chain of dependent adds,
// and one chain alone leaves the processor waiting on the adds' latency.
template <int W, class F>
[[gnu::always_inline]] inline void chunk_pairs(int lo, int hi, const F& f) {
  const int last = hi - W + 1;
  for (int j = lo;; j += 2 * W) {
    const int j0 = std::min(j, last), j1 = std::min(j + W, last);
    f(j0, j1);
    if (j1 == last) break;
  }
}

// cost[j] for j = lo..hi: frame i of a against the frames of b (each lane the dimensions summed
// in order, as cost_t).
template <int D, int W>
[[gnu::always_inline]] inline void row_costs(const double* a, int i, const double* b, int q,
                                             int dim, int lo, int hi, double* cost) {
  using V = typename Lanes<W>::type;
  const int n = D > 0 ? D : dim;
  const std::size_t sq = std::size_t(q);
  if (hi - lo + 1 <= W && q >= W) {
    // One chunk (the frames of it outside lo..hi computed in vain, cost[] has room for them).
    chunk_costs<D, W>(a, i, b, q, dim, std::min(lo, q - W), cost);
    return;
  }
  if (hi - lo + 1 < W) {
    for (int j = lo; j <= hi; ++j) cost[j] = cost_t<D>(a, i, b, j, q, dim);
    return;
  }
  chunk_pairs<W>(lo, hi, [&](int j0, int j1) {
    V acc0 = {}, acc1 = {};
    for (int d = 0; d < n; ++d) {
      const double* bd = b + std::size_t(d) * sq;
      const double ad = a[std::size_t(d) * sq + std::size_t(i)];
      V x0, x1;
      std::memcpy(&x0, bd + j0, sizeof x0);
      std::memcpy(&x1, bd + j1, sizeof x1);
      const V t0 = ad - x0, t1 = ad - x1;
      acc0 = acc0 + t0 * t0;
      acc1 = acc1 + t1 * t1;
    }
    std::memcpy(cost + j0, &acc0, sizeof acc0);
    std::memcpy(cost + j1, &acc1, sizeof acc1);
  });
}

// The part of a value outside an envelope, per lane, from above = v - up and below = lo - v:
// max(above, 0) + max(below, 0), the same value computed with one clamp: the envelope's upper
// value is never below its lower one, so at most one of the two is positive, and the sum is that
// one (x + 0 is x exactly) or 0.
// (Into `o`: a vector returned by value would change the calling convention of the baseline's
// copies.)
template <class V>
[[gnu::always_inline]] inline void outside_of(const V& above, const V& below, const V& zero, V& o) {
  const V m = above > below ? above : below;
  o = m > zero ? m : zero;
}

// The LB_Keogh terms of x's frames 1 .. q-2 against an envelope (all dim-major) into t[1 .. q-2].
// With the usual lengths the terms are summed four dimensions at a time, and given up (returns
// false, t unspecified) as soon as `ends` (the exact end cells) plus the terms so far reach
// `limit`: a partial sum of the bound's terms is a bound too, and an exemplar far from the query
// is then read only in part. Returns true when every term is in t.
template <int D, int W>
[[gnu::always_inline]] inline bool outside_terms(const double* x, const double* up,
                                                 const double* lo, int q, int dim, double* t,
                                                 double ends, double limit) {
  using V = typename Lanes<W>::type;
  const int n = D > 0 ? D : dim;
  const std::size_t sq = std::size_t(q);
  const V zero = {};
  // acc += the squared part of x's lanes at `at` outside the envelope there.
  auto add = [&](V& acc, std::size_t at) {  // by reference: no vector passed by value
    V v, u, l;
    std::memcpy(&v, x + at, sizeof v);
    std::memcpy(&u, up + at, sizeof u);
    std::memcpy(&l, lo + at, sizeof l);
    const V above = v - u, below = l - v;
    V o;
    outside_of(above, below, zero, o);
    acc = acc + o * o;
  };
  if constexpr (W >= 8) {
    if (q - 2 >= W && q - 2 <= 2 * W) {
      // Two chunks (the usual q = 16: frames 1 and 7 on, overlapping by two frames), the
      // partial sums over the first and the second's frames after it.
      const int j0 = 1, j1 = q - 2 - W + 1, skip = j0 + W - j1;
      V s0 = {}, s1 = {};
      for (int k = 0; k < n; ++k) {
        const int d = n % 2 ? k : (k % 2 ? n / 2 + k / 2 : k / 2);
        const std::size_t at = std::size_t(d) * sq;
        add(s0, at + std::size_t(j0));
        add(s1, at + std::size_t(j1));
        if (k % 4 == 3 && k + 1 < n) {
          double partial = ends;
          for (int l = 0; l < W; ++l) partial += s0[l];
          for (int l = skip; l < W; ++l) partial += s1[l];
          if (partial >= limit) return false;
        }
      }
      std::memcpy(t + j0, &s0, sizeof s0);
      std::memcpy(t + j1, &s1, sizeof s1);
      return true;
    }
  }
  if (q - 2 >= W && q - 2 <= 4 * W) {
    // Up to four chunks (the usual q = 16: frames 1, 5, 9 and 11 on), four sums in flight.
    const int last = q - 2 - W + 1;
    const int j0 = 1, j1 = std::min(1 + W, last), j2 = std::min(1 + 2 * W, last), j3 = last;
    V s0 = {}, s1 = {}, s2 = {}, s3 = {};
    // The chunks that do not overlap the one before (the last one usually does): their lanes are
    // distinct frames, so their sum is a partial sum of the bound.
    const bool use1 = j1 >= j0 + W, use2 = use1 && j2 >= j1 + W, use3 = use2 && j3 >= j2 + W;
    for (int k = 0; k < n; ++k) {
      const int d = n % 2 ? k : (k % 2 ? n / 2 + k / 2 : k / 2);
      const std::size_t at = std::size_t(d) * sq;
      add(s0, at + std::size_t(j0));
      add(s1, at + std::size_t(j1));
      add(s2, at + std::size_t(j2));
      add(s3, at + std::size_t(j3));
      if (k % 4 == 3 && k + 1 < n) {
        V p = s0;
        if (use1) p = p + s1;
        if (use2) p = p + s2;
        if (use3) p = p + s3;
        double partial = ends;
        for (int l = 0; l < W; ++l) partial += p[l];
        if (partial >= limit) return false;
      }
    }
    std::memcpy(t + j0, &s0, sizeof s0);
    std::memcpy(t + j1, &s1, sizeof s1);
    std::memcpy(t + j2, &s2, sizeof s2);
    std::memcpy(t + j3, &s3, sizeof s3);
    return true;
  }
  if (q - 2 >= W) {
    chunk_pairs<W>(1, q - 2, [&](int j0, int j1) {
      V acc0 = {}, acc1 = {};
      for (int d = 0; d < n; ++d) {
        const std::size_t at = std::size_t(d) * sq;
        add(acc0, at + std::size_t(j0));
        add(acc1, at + std::size_t(j1));
      }
      std::memcpy(t + j0, &acc0, sizeof acc0);
      std::memcpy(t + j1, &acc1, sizeof acc1);
    });
    return true;
  }
  for (int j = 1; j <= q - 2; ++j) {
    double f = 0;
    for (int d = 0; d < n; ++d) {
      const std::size_t at = std::size_t(d) * sq + std::size_t(j);
      const double o = std::max(x[at] - up[at], 0.0) + std::max(lo[at] - x[at], 0.0);
      f += o * o;
    }
    t[j] = f;
  }
  return true;
}

// A bound from its per-frame terms (t[0] and t[q-1] the exact end cells): the squared total, and
// t turned into its suffix sums.
[[gnu::always_inline]] inline double total_of(double* t, int q) {
  suffix_sums(t, q);
  return t[0];
}

// The costs of two rows at once (rows i and i + 1 into c0 and c1), when each is one or two chunks
// of W frames: four independent sums in flight instead of two. Returns false (nothing written)
// for other widths.
template <int D, int W>
[[gnu::always_inline]] inline bool two_row_costs(const double* a, int i, const double* b, int q,
                                                 int dim, int lo0, int hi0, int lo1, int hi1,
                                                 double* c0, double* c1) {
  using V = typename Lanes<W>::type;
  const int w0 = hi0 - lo0 + 1, w1 = hi1 - lo1 + 1;
  const int n = D > 0 ? D : dim;
  const std::size_t sq = std::size_t(q);
  if (w0 <= W && w1 <= W && q >= W) {
    // One chunk per row (eight lanes and the default band's rows of at most seven cells).
    const int j0 = std::min(lo0, q - W), j1 = std::min(lo1, q - W);
    V s0 = {}, s1 = {};
    for (int d = 0; d < n; ++d) {
      const double* bd = b + std::size_t(d) * sq;
      const double* ad = a + std::size_t(d) * sq + std::size_t(i);
      V x0, x1;
      std::memcpy(&x0, bd + j0, sizeof x0);
      std::memcpy(&x1, bd + j1, sizeof x1);
      const V t0 = ad[0] - x0, t1 = ad[1] - x1;
      const V u0 = t0 * t0, u1 = t1 * t1;
      s0 = s0 + u0;
      s1 = s1 + u1;
    }
    std::memcpy(c0 + j0, &s0, sizeof s0);
    std::memcpy(c1 + j1, &s1, sizeof s1);
    return true;
  }
  if (w0 < W || w1 < W || w0 > 2 * W || w1 > 2 * W) return false;
  const int j00 = lo0, j01 = hi0 - W + 1, j10 = lo1, j11 = hi1 - W + 1;
  V s00 = {}, s01 = {}, s10 = {}, s11 = {};
  for (int d = 0; d < n; ++d) {
    const double* bd = b + std::size_t(d) * sq;
    const double* ad = a + std::size_t(d) * sq + std::size_t(i);
    const double a0 = ad[0], a1 = ad[1];
    V x00, x01, x10, x11;
    std::memcpy(&x00, bd + j00, sizeof x00);
    std::memcpy(&x01, bd + j01, sizeof x01);
    std::memcpy(&x10, bd + j10, sizeof x10);
    std::memcpy(&x11, bd + j11, sizeof x11);
    const V t00 = a0 - x00, t01 = a0 - x01, t10 = a1 - x10, t11 = a1 - x11;
    s00 = s00 + t00 * t00;
    s01 = s01 + t01 * t01;
    s10 = s10 + t10 * t10;
    s11 = s11 + t11 * t11;
  }
  std::memcpy(c0 + j00, &s00, sizeof s00);
  std::memcpy(c0 + j01, &s01, sizeof s01);
  std::memcpy(c1 + j10, &s10, sizeof s10);
  std::memcpy(c1 + j11, &s11, sizeof s11);
  return true;
}

// One row's costs for dtw_rows: dim-major a against dim-major b. Rows are computed two at a time
// where two_row_costs can (the second into `next`, returned by the following call: at most one
// row is computed in vain, when the warping is abandoned after the first).
template <int D, int W>
struct DimMajorRow {
  const double* a;
  const double* b;
  int q, dim, radius;
  double* cost;  // q values
  double* next;  // q values
  mutable int ready = -1;
  [[gnu::always_inline]] const double* operator()(int i, int lo, int hi) const {
    if (ready == i) return next;
    if (i + 1 < q && two_row_costs<D, W>(a, i, b, q, dim, lo, hi, std::max(0, i + 1 - radius),
                                         std::min(q - 1, i + 1 + radius), cost, next)) {
      ready = i + 1;
      return cost;
    }
    row_costs<D, W>(a, i, b, q, dim, lo, hi, cost);
    return cost;
  }
};

// The no-warping distance of dim-major a and b, abandoned likewise.
template <int D>
[[gnu::always_inline]] inline double diagonal_t(const double* a, const double* b, int dim, int q,
                                                double limit, const double* rest_a,
                                                const double* rest_b) {
  double s = 0;
  for (int j = 0; j < q; ++j) {
    s += cost_t<D>(a, j, b, j, q, dim);
    if (s + std::max(rest_a[j + 1], rest_b[j + 1]) > limit) return kInf;
  }
  return s;
}

// A dim x q block (frame-major) into q x dim (dim-major) at out.
void transpose_into(const Eigen::Ref<const MatrixXd>& frames, double* out) {
  Eigen::Map<MatrixXd>(out, frames.cols(), frames.rows()) = frames.transpose();
}

}  // namespace

namespace {
// Columns of the block of end frames: 2 * dim values per exemplar, in columns of q.
Index end_columns(Index dim, Index q, Index n) { return (2 * dim * n + q - 1) / q; }
}  // namespace

MatrixXd pack_exemplars(const MatrixXd& exemplars, int q, int radius) {
  MatrixXd packed;
  pack_exemplars(exemplars, q, radius, packed);
  return packed;
}

void pack_exemplars(const MatrixXd& exemplars, int q, int radius, MatrixXd& packed) {
  const Index dim = exemplars.rows();
  if (q <= 0 || exemplars.cols() % q != 0)
    throw Error("classifier: " + std::to_string(exemplars.cols()) +
                " columns are not whole exemplars of " + std::to_string(q) + " frames");
  const Index n = exemplars.cols() / q;
  packed.setZero(q, 3 * dim * n + end_columns(dim, q, n));  // no allocation when the shape holds
  double* ends = packed.data() + 3 * dim * n * q;
  for (Index e = 0; e < n; ++e) {
    const auto x = exemplars.middleCols(e * q, q);
    const Envelope env = envelope(x, radius);
    transpose_into(x, packed.col(e * dim).data());
    transpose_into(env.upper, packed.col((n + e) * dim).data());
    transpose_into(env.lower, packed.col((2 * n + e) * dim).data());
    Eigen::Map<Eigen::VectorXd>(ends + 2 * dim * e, dim) = x.col(0);
    Eigen::Map<Eigen::VectorXd>(ends + 2 * dim * e + dim, dim) = x.col(q - 1);
  }
}

namespace {

// What one pruned search reads.
struct SearchInput {
  const double* query;  // frame-major (for the end bound, as frame_cost sums)
  const double* Q;      // the query dim-major, then its upper and lower envelopes
  const double* QU;
  const double* QL;
  const double* features;  // the packed store's blocks (pack_exemplars)
  const double* uppers;
  const double* lowers;
  const double* end_frames;
  std::span<const int> cls;
  int classes = 0, dim = 0, q = 0, radius = 0;
  std::size_t n = 0, size = 0;              // exemplars, values per exemplar
  double cap2 = kInf;                       // the ceiling, squared
  int keep = 2;                             // the nearest classes kept exact
  std::span<const unsigned char> searched;  // per class; empty: all
  std::span<const std::size_t> first;       // visited first; empty: by the end bound
};

// The search's running state: the `keep` smallest class distances so far (squared, ascending:
// top_d[0..count)), their classes, dk the keep-th (+inf while fewer), and the bounds' records.
struct SearchState {
  std::vector<double>* dist2 = nullptr;
  std::vector<std::size_t>* nearest = nullptr;  // per class: the exemplar of dist2[c]
  double* rest_a = nullptr;
  double* rest_b = nullptr;
  double* cost = nullptr;             // two rows' costs (2 * (q + 1))
  double* rows = nullptr;             // dtw_rows' two rows of the cost matrix (2 * (q + 1))
  const double* zeros = nullptr;      // q + 1 zeros: rest_a while the second bound is off
  const double* end_cells = nullptr;  // per exemplar its two end cells (the first pass's sums)
  std::array<double, kMaxShortlistClasses> top_d{};
  std::array<int, kMaxShortlistClasses> top_c{};
  int keep = 2, count = 0;
  double dk = kInf;
  std::size_t tried = 0, pruned = 0;    // the second bound: tried, and pruned by it
  std::size_t tried1 = 0, pruned1 = 0;  // the first likewise
  // Class c's distance is now d (below its own and below dk): into the nearest `keep`.
  void record(int c, double d) {
    int at = 0;
    while (at < count && top_c[std::size_t(at)] != c) ++at;
    if (at == count) {
      if (count < keep)
        ++count;
      else
        at = keep - 1;  // d < dk: the keep-th drops out
      top_c[std::size_t(at)] = c;
    }
    top_d[std::size_t(at)] = d;
    for (; at > 0 && top_d[std::size_t(at)] < top_d[std::size_t(at - 1)]; --at) {
      std::swap(top_d[std::size_t(at)], top_d[std::size_t(at - 1)]);
      std::swap(top_c[std::size_t(at)], top_c[std::size_t(at - 1)]);
    }
    dk = count == keep ? top_d[std::size_t(keep - 1)] : kInf;
  }
};

// One exemplar: skipped by its bounds, or warped; its class's distance and the nearest two
// updated.
template <int D, int W>
[[gnu::always_inline]] inline void visit(const SearchInput& in, SearchState& st,
                                         NearestClasses& out, double ends, std::size_t e) {
  const int q = in.q, dim = in.dim;
  std::vector<double>& dist2 = *st.dist2;
  double* rest_b = st.rest_b;
  const double* rest_a = st.rest_a;  // st.zeros while the second bound is off
  const int c = in.cls[e];
  // An exemplar matters only when it can lower its class's distance and bring that class into
  // the nearest two (`keep`).
  const double limit = std::min({dist2[std::size_t(c)], st.dk, in.cap2});
  if (ends >= limit) {
    out.bounded += 1;
    return;
  }
  const double* b = in.features + e * in.size;
  if (q >= 2) {
    // The end cells, as the first pass summed them from the compact copy of the end frames (the
    // same sums as cost_t's, read in one place instead of one cache line per dimension).
    const double first = st.end_cells[2 * e], last = st.end_cells[2 * e + 1];
    rest_b[0] = first;
    rest_b[q - 1] = last;
    // The first bound costs about a quarter of a warping: tried on the first exemplars, and kept
    // only where it prunes one in eight at least (on a store where every class lies at about the
    // same distance it prunes almost nothing); without it the warping is abandoned on the end
    // cells' share alone.
    if (st.tried1 < 64 || 8 * st.pruned1 >= st.tried1) {
      ++st.tried1;
      if (!outside_terms<D, W>(b, in.QU, in.QL, q, dim, rest_b, first + last, limit) ||
          !(total_of(rest_b, q) < limit)) {
        ++st.pruned1;
        out.bounded += 1;
        return;
      }
    } else {
      // The end cells alone, as their suffix sums (total_of of zero terms between them), written
      // directly: a zero fill here compiled to a call of memset per exemplar (6% of classify).
      for (int j = 1; j < q; ++j) rest_b[j] = last;
      rest_b[q] = 0.0;
      rest_b[0] = first + last;
    }
    // The second bound reads the exemplar's envelopes (twice its size): tried on the first
    // exemplars, and kept only where it prunes one in eight at least.
    if (st.tried < 64 || 8 * st.pruned >= st.tried) {
      ++st.tried;
      double* ra = st.rest_a;
      ra[0] = first;
      ra[q - 1] = last;
      if (!outside_terms<D, W>(in.Q, in.uppers + e * in.size, in.lowers + e * in.size, q, dim, ra,
                               first + last, limit) ||
          !(total_of(ra, q) < limit)) {
        ++st.pruned;
        out.bounded += 1;
        return;
      }
    } else {
      rest_a = st.zeros;  // nothing known (a zero fill here was a call of memset per exemplar)
    }
  } else {
    rest_a = st.zeros;
    rest_b[0] = rest_b[1] = 0.0;
  }
  out.compared += 1;
  const double d =
      in.radius > 0
          ? dtw_rows<true>(q, in.radius, limit, rest_a, rest_b, st.rows,
                           DimMajorRow<D, W>{in.Q, b, q, dim, in.radius, st.cost, st.cost + q + 1})
          : diagonal_t<D>(in.Q, b, dim, q, limit, rest_a, rest_b);
  if (!(d < limit)) return;
  dist2[std::size_t(c)] = d;
  (*st.nearest)[std::size_t(c)] = e;
  st.record(c, d);
}

// The search (see nearest_classes_packed), frames of D values (0: in.dim), W lanes.
template <int D, int W>
[[gnu::always_inline]] inline void search(const SearchInput& in, NearestClasses& out) {
  // The cheapest bound first, for every exemplar in memory order (the store is megabytes: read in
  // order, it streams): every path's two end cells. Then, per class, the exemplar of the smallest
  // end bound, nearest first: their distances give the nearest two classes' distances a first
  // value. Then every other exemplar in memory order again, skipped as soon as a bound reaches
  // what it must beat (its own class's best and the runner-up's distance so far; both only
  // decrease, so a skip stays right): the end bound, then LB_Keogh of its frames against the
  // query's envelope, then of the query's frames against its cached envelope (both with the end
  // cells exact), and only then the warping, abandoned with both bounds' suffix sums.
  const int q = in.q, dim = in.dim;
  const std::size_t n = in.n;
  thread_local std::vector<double> ends;       // squared, per exemplar; -1 once visited
  thread_local std::vector<double> end_cells;  // per exemplar: the first and the last cell
  thread_local std::vector<std::size_t> lead;
  thread_local std::vector<double> scratch, dist2;
  thread_local std::vector<std::size_t> nearest;
  ends.resize(n);
  end_cells.resize(2 * n);
  // rest_a, rest_b, two rows of costs, q + 1 zeros (never written), two rows of the matrix.
  scratch.assign(7 * (std::size_t(q) + 1), 0.0);
  dist2.assign(out.distance.size(), kInf);
  nearest.assign(out.distance.size(), SIZE_MAX);
  SearchState st;
  st.dist2 = &dist2;
  st.nearest = &nearest;
  st.rest_a = scratch.data();
  st.rest_b = scratch.data() + q + 1;
  st.cost = scratch.data() + 2 * (q + 1);
  st.zeros = scratch.data() + 4 * (q + 1);
  st.rows = scratch.data() + 5 * (q + 1);
  st.end_cells = end_cells.data();
  st.keep = in.keep;
  const bool all = in.searched.empty();
  const bool given = !in.first.empty();
  lead.assign(given ? 0 : std::size_t(in.classes), n);
  const double* last = in.query + std::size_t(q - 1) * std::size_t(dim);
  for (std::size_t e = 0; e < n; ++e) {
    if (!all && !in.searched[std::size_t(in.cls[e])]) {
      ends[e] = -1;  // not searched: as if visited
      continue;
    }
    // The same sums as cost_t's (dimensions in order), from the compact copy of the end frames.
    const double* b = in.end_frames + 2 * std::size_t(dim) * e;
    const double first_cell = frame_cost<D>(in.query, b, dim);
    const double last_cell = q >= 2 ? frame_cost<D>(last, b + dim, dim) : 0.0;
    const double bound = first_cell + last_cell;
    end_cells[2 * e] = first_cell;
    end_cells[2 * e + 1] = last_cell;
    ends[e] = bound;
    if (given) continue;
    std::size_t& l = lead[std::size_t(in.cls[e])];
    if (bound < in.cap2 && (l == n || bound < ends[l])) l = e;
  }
  if (given) {
    for (const std::size_t e : in.first)
      if (e < n && ends[e] >= 0) lead.push_back(e);
  } else {
    lead.erase(std::remove(lead.begin(), lead.end(), n), lead.end());
    std::sort(lead.begin(), lead.end(), [](std::size_t x, std::size_t y) {
      return ends[x] < ends[y] || (ends[x] == ends[y] && x < y);
    });
  }
  for (const std::size_t e : lead) {
    if (ends[e] < 0) continue;  // listed twice
    visit<D, W>(in, st, out, ends[e], e);
    ends[e] = -1;  // visited (a bound is never negative)
  }
  for (std::size_t e = 0; e < n; ++e)
    if (ends[e] >= 0) visit<D, W>(in, st, out, ends[e], e);
  for (std::size_t c = 0; c < dist2.size(); ++c)
    out.distance[c] = dist2[c] == kInf ? kInf : std::sqrt(dist2[c]);
  out.exemplar.assign(nearest.begin(), nearest.end());
  out.ranked.assign(st.top_c.begin(), st.top_c.begin() + st.count);
  out.best = st.count > 0 ? st.top_c[0] : -1;
  out.second = st.count > 1 ? st.top_c[1] : -1;
}

template <int D>
void search_baseline(const SearchInput& in, NearestClasses& out) {
  search<D, 2>(in, out);
}

#if defined(__x86_64__) && defined(__GNUC__)
#define MIMIC_WARP_AVX2 1
template <int D>
__attribute__((target("avx2"))) void search_avx2(const SearchInput& in, NearestClasses& out) {
  search<D, 4>(in, out);
}
#endif

#if defined(MIMIC_WARP_AVX2)
#define MIMIC_WARP_AVX512 1
template <int D>
__attribute__((target("avx512f"))) void search_avx512(const SearchInput& in, NearestClasses& out) {
  search<D, 8>(in, out);
}
#endif

bool have_avx512() {
#ifdef MIMIC_WARP_AVX512
  static const bool yes = __builtin_cpu_supports("avx512f");
  return yes;
#else
  return false;
#endif
}

bool have_avx2() {
#ifdef MIMIC_WARP_AVX2
  static const bool yes = __builtin_cpu_supports("avx2");
  return yes;
#else
  return false;
#endif
}

}  // namespace

bool warp_kernels_wide() { return have_avx2(); }

int warp_kernel_lanes() { return have_avx512() ? 8 : have_avx2() ? 4 : 2; }

NearestClasses nearest_classes_packed(const MatrixXd& query, const MatrixXd& packed,
                                      std::span<const int> cls, int classes, int radius,
                                      double ceiling, WarpKernels kernels) {
  SearchOptions o;
  o.ceiling = ceiling;
  o.kernels = kernels;
  return nearest_classes_packed(query, packed, cls, classes, radius, o);
}

NearestClasses nearest_classes_packed(const MatrixXd& query, const MatrixXd& packed,
                                      std::span<const int> cls, int classes, int radius,
                                      const SearchOptions& options) {
  const double ceiling = options.ceiling;
  const WarpKernels kernels = options.kernels;
  if (options.keep < 2 || options.keep > kMaxShortlistClasses)
    throw Error("classifier: the search keeps 2 to " + std::to_string(kMaxShortlistClasses) +
                " classes, not " + std::to_string(options.keep));
  if (!options.classes_searched.empty() && options.classes_searched.size() != std::size_t(classes))
    throw Error("classifier: " + std::to_string(options.classes_searched.size()) +
                " classes to search given for " + std::to_string(classes));
  NearestClasses out = no_classes(classes);
  out.exemplar.assign(out.distance.size(), SIZE_MAX);
  const int dim = int(query.rows()), q = int(query.cols());
  const std::size_t n = cls.size();
  const Index columns = 3 * dim * Index(n) + end_columns(dim, q, Index(n));
  if (packed.rows() != query.cols() || packed.cols() != columns)
    throw Error("classifier: " + std::to_string(n) + " exemplars of " + std::to_string(dim) +
                " x " + std::to_string(q) + " packed with their envelopes (" + std::to_string(q) +
                " x " + std::to_string(columns) + ") expected, got " +
                std::to_string(packed.rows()) + " x " + std::to_string(packed.cols()));
  if (n == 0 || q == 0) return out;
  for (const int c : cls) check_class(c, classes);
  // The query and its envelope, dim-major.
  const int r = std::clamp(radius, 0, std::max(q - 1, 0));
  const Envelope env = envelope(query, r);
  thread_local std::vector<double> qbuf;
  const std::size_t size = std::size_t(q) * std::size_t(dim);  // one exemplar
  qbuf.resize(3 * size);
  transpose_into(query, qbuf.data());
  transpose_into(env.upper, qbuf.data() + size);
  transpose_into(env.lower, qbuf.data() + 2 * size);
  SearchInput in;
  in.query = query.data();
  in.Q = qbuf.data();
  in.QU = in.Q + size;
  in.QL = in.Q + 2 * size;
  in.features = packed.data();
  in.uppers = in.features + n * size;
  in.lowers = in.uppers + n * size;
  in.end_frames = in.lowers + n * size;
  in.cls = cls;
  in.classes = classes;
  in.dim = dim;
  in.q = q;
  in.radius = r;
  in.n = n;
  in.size = size;
  in.cap2 = ceiling < kInf ? ceiling * ceiling : kInf;
  in.keep = options.keep;
  in.searched = options.classes_searched;
  in.first = options.first;
  const bool widest = kernels == WarpKernels::best && have_avx512();
  const bool wide =
      (kernels == WarpKernels::best || kernels == WarpKernels::four_lanes) && have_avx2();
  by_dim(dim, [&]<int D>() {
#ifdef MIMIC_WARP_AVX512
    if (widest) return search_avx512<D>(in, out);
#endif
#ifdef MIMIC_WARP_AVX2
    if (wide) return search_avx2<D>(in, out);
#endif
    (void)widest;
    (void)wide;
    search_baseline<D>(in, out);
  });
  return out;
}

NearestClasses nearest_classes_shortlist(const MatrixXd& query, const MatrixXd& packed,
                                         const MatrixXd& packed_lead, std::span<const int> cls,
                                         int classes, int radius, int rows, int keep,
                                         double ceiling, WarpKernels kernels) {
  if (rows < 1 || rows > query.rows())
    throw Error("classifier: a shortlist over " + std::to_string(rows) + " of " +
                std::to_string(query.rows()) + " feature rows");
  // Stage 1: the leading rows (their values exactly, so every warping costs at most the full
  // one: the ceiling holds for them too).
  const MatrixXd lead = query.topRows(rows);
  SearchOptions first;
  first.ceiling = ceiling;
  first.kernels = kernels;
  first.keep = keep;
  const NearestClasses one = nearest_classes_packed(lead, packed_lead, cls, classes, radius, first);
  // Stage 2: the shortlisted classes in full, each from its stage-1 nearest exemplar.
  thread_local std::vector<unsigned char> searched;
  thread_local std::vector<std::size_t> order;
  searched.assign(std::size_t(std::max(classes, 0)), 0);
  order.clear();
  for (const int c : one.ranked) {
    searched[std::size_t(c)] = 1;
    order.push_back(one.exemplar[std::size_t(c)]);
  }
  SearchOptions second;
  second.ceiling = ceiling;
  second.kernels = kernels;
  second.classes_searched = searched;
  second.first = order;
  NearestClasses out;
  if (one.ranked.empty()) {
    out = no_classes(classes);  // nothing below the ceiling even over the leading rows
    out.exemplar.assign(out.distance.size(), SIZE_MAX);
  } else {
    out = nearest_classes_packed(query, packed, cls, classes, radius, second);
  }
  out.compared += one.compared;
  out.bounded += one.bounded;
  out.shortlist = one.ranked;
  // Every class left out is at least stage 1's keep-th distance away over the leading rows, so
  // at least that far over all of them (below the ceiling: every class with a chance is in when
  // stage 1 found fewer than `keep`; and none is left out when every class with exemplars is in).
  bool full = int(one.ranked.size()) < keep;
  if (!full) {
    for (const int c : cls) searched[std::size_t(c)] |= 2;  // 2: has exemplars
    full = std::none_of(searched.begin(), searched.end(), [](unsigned char v) { return v == 2; });
  }
  const double left_out = full ? kInf : one.distance[std::size_t(one.ranked.back())];
  // (An exact search holds only distances below the ceiling; ties are not proven.)
  const double runner_up = out.second >= 0 ? out.distance[std::size_t(out.second)] : kInf;
  out.proven_exact = full || runner_up < left_out || ceiling <= left_out;
  return out;
}

NearestClasses nearest_classes_exhaustive(const MatrixXd& query, const MatrixXd& exemplars,
                                          std::span<const int> cls, int classes, int radius,
                                          double ceiling) {
  NearestClasses out = no_classes(classes);
  out.exemplar.assign(out.distance.size(), SIZE_MAX);
  check_shape(query, exemplars, 1, cls.size());
  const int dim = int(query.rows()), q = int(query.cols());
  radius = std::clamp(radius, 0, std::max(q - 1, 0));
  const std::size_t size = std::size_t(q) * std::size_t(dim);
  for (std::size_t e = 0; e < cls.size(); ++e) {
    const int c = check_class(cls[e], classes);
    const double d =
        std::sqrt(warp_squared(query.data(), exemplars.data() + e * size, std::size_t(dim), dim, q,
                               radius, kInf, nullptr, nullptr));
    out.compared += 1;
    if (d < ceiling && d < out.distance[std::size_t(c)]) {
      out.distance[std::size_t(c)] = d;
      out.exemplar[std::size_t(c)] = e;
    }
  }
  nearest_two(out);
  if (out.best >= 0) out.ranked.push_back(out.best);
  if (out.second >= 0) out.ranked.push_back(out.second);
  return out;
}

}  // namespace mimic
