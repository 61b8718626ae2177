#include "core/classifier.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>

#include "core/error.hpp"

namespace mimic {

namespace {

using Eigen::Index;
using Eigen::MatrixXd;

constexpr double kInf = std::numeric_limits<double>::infinity();

template <int D>
double squared_fixed(const double* a, const double* b) {
  double s = 0;
  for (int d = 0; d < D; ++d) {
    const double t = a[d] - b[d];
    s += t * t;
  }
  return s;
}

double squared(const double* a, const double* b, int dim) {
  switch (dim) {  // the usual k (and 2k with velocity): unrolled
    case 4:
      return squared_fixed<4>(a, b);
    case 8:
      return squared_fixed<8>(a, b);
    case 16:
      return squared_fixed<16>(a, b);
    default:
      break;
  }
  double s = 0;
  for (int d = 0; d < dim; ++d) {
    const double t = a[d] - b[d];
    s += t * t;
  }
  return s;
}

// The name of the marker mirroring `name`, or empty.
std::string partner(const std::string& name) {
  static constexpr std::pair<const char*, const char*> kPrefixes[] = {
      {"l_", "r_"}, {"left_", "right_"}, {"L_", "R_"}, {"Left", "Right"}};
  static constexpr std::pair<const char*, const char*> kSuffixes[] = {
      {"_l", "_r"}, {"_left", "_right"}, {"_L", "_R"}};
  for (const auto& [a, b] : kPrefixes)
    for (int flip = 0; flip < 2; ++flip) {
      const std::string from = flip ? b : a, to = flip ? a : b;
      if (name.size() > from.size() && name.compare(0, from.size(), from) == 0)
        return to + name.substr(from.size());
    }
  for (const auto& [a, b] : kSuffixes)
    for (int flip = 0; flip < 2; ++flip) {
      const std::string from = flip ? b : a, to = flip ? a : b;
      if (name.size() > from.size() &&
          name.compare(name.size() - from.size(), from.size(), from) == 0)
        return name.substr(0, name.size() - from.size()) + to;
    }
  return {};
}

}  // namespace

int warp_radius(std::size_t q, double window) {
  if (!(window >= 0) || !std::isfinite(window))
    throw Error("warp-window: must be a fraction >= 0, not " + std::to_string(window));
  if (q < 2) return 0;
  return int(std::lround(std::min(window, 1.0) * double(q - 1)));
}

MatrixXd frame_features(const MatrixXd& A, double velocity) {
  if (velocity == 0.0 || A.cols() < 2) return A;
  const Index k = A.rows(), q = A.cols();
  MatrixXd F(2 * k, q);
  F.topRows(k) = A;
  const double per = velocity * double(q - 1);
  for (Index j = 0; j < q; ++j) {
    const Index a = std::max<Index>(j - 1, 0), b = std::min<Index>(j + 1, q - 1);
    F.block(k, j, k, 1) = (A.col(b) - A.col(a)) * (per / double(b - a));
  }
  return F;
}

namespace {

// The local cost of frames of D values (D = 0: `dim` values).
template <int D>
double frame_cost(const double* a, const double* b, int dim) {
  if constexpr (D > 0)
    return squared_fixed<D>(a, b);
  else
    return squared(a, b, dim);
}

// warped_distance's band (radius >= 1), its frame size a template parameter for the usual k.
template <int D>
double warp_band(const double* a, const double* b, int dim, int q, int radius, double limit,
                 const double* remaining) {
  const std::size_t step = D > 0 ? std::size_t(D) : std::size_t(dim);
  // Two rows of the cost matrix, D[i][j] for |i - j| <= radius, indexed by j + 1 (index 0 is the
  // border column j = -1). Only the band is written; the cells a row reads outside its band are
  // infinite (index lo, reset per row; beyond hi + 1, never written by the rows that use it).
  thread_local std::vector<double> rows;
  rows.assign(2 * std::size_t(q + 1), kInf);
  double* prev = rows.data();
  double* cur = rows.data() + q + 1;
  prev[0] = 0.0;  // D[-1][-1]
  for (int i = 0; i < q; ++i) {
    const int lo = std::max(0, i - radius), hi = std::min(q - 1, i + radius);
    cur[lo] = kInf;
    double row_min = kInf;
    const double* ai = a + std::size_t(i) * step;
    double left = kInf;  // D[i][j - 1]
    for (int j = lo; j <= hi; ++j) {
      const double c = frame_cost<D>(ai, b + std::size_t(j) * step, dim);
      const double v = c + std::min(std::min(prev[j], prev[j + 1]), left);
      cur[j + 1] = v;
      left = v;
      row_min = std::min(row_min, v);
    }
    // Every path still has to match the candidate's frames after hi, each at least its bound.
    if (row_min + (remaining && hi + 1 < q ? remaining[hi + 1] : 0.0) > limit) return kInf;
    std::swap(prev, cur);
  }
  const double total = prev[q];
  return total > limit ? kInf : std::sqrt(total);
}

}  // namespace

double warped_distance(const double* a, const double* b, int dim, int q, int radius, double abandon,
                       const double* remaining) {
  if (q <= 0) return 0.0;
  const double limit = abandon == kInf ? kInf : abandon * abandon;
  if (radius <= 0) {  // no warping: the diagonal path
    double s = 0;
    for (int j = 0; j < q; ++j) {
      s += squared(a + std::size_t(j) * dim, b + std::size_t(j) * dim, dim);
      if (s + (remaining ? remaining[j + 1] : 0.0) > limit) return kInf;
    }
    return std::sqrt(s);
  }
  radius = std::min(radius, q - 1);
  switch (dim) {
    case 4:
      return warp_band<4>(a, b, dim, q, radius, limit, remaining);
    case 8:
      return warp_band<8>(a, b, dim, q, radius, limit, remaining);
    case 16:
      return warp_band<16>(a, b, dim, q, radius, limit, remaining);
    default:
      return warp_band<0>(a, b, dim, q, radius, limit, remaining);
  }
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

namespace {

// The squared LB_Keogh of frame b (dim values) against an envelope frame: the part of each value
// above the upper envelope or below the lower one (branch-free: at most one of the two is
// positive).
template <int D>
double outside_fixed(const double* b, const double* up, const double* lo) {
  double f = 0;
  for (int d = 0; d < D; ++d) {
    const double t = std::max(b[d] - up[d], 0.0) + std::max(lo[d] - b[d], 0.0);
    f += t * t;
  }
  return f;
}

double outside(const double* b, const double* up, const double* lo, int dim) {
  switch (dim) {  // the usual k (and 2k with velocity): unrolled
    case 4:
      return outside_fixed<4>(b, up, lo);
    case 8:
      return outside_fixed<8>(b, up, lo);
    case 16:
      return outside_fixed<16>(b, up, lo);
    default:
      break;
  }
  double f = 0;
  for (int d = 0; d < dim; ++d) {
    const double t = std::max(b[d] - up[d], 0.0) + std::max(lo[d] - b[d], 0.0);
    f += t * t;
  }
  return f;
}

}  // namespace

double lb_keogh(const Envelope& query, const double* b, double abandon, double* remaining) {
  const int dim = int(query.upper.rows()), q = int(query.upper.cols());
  const double limit = abandon == kInf ? kInf : abandon * abandon;
  const double* up = query.upper.data();
  const double* lo = query.lower.data();
  double s = 0;
  for (int j = 0; j < q; ++j) {
    const std::size_t at = std::size_t(j) * std::size_t(dim);
    const double f = outside(b + at, up + at, lo + at, dim);
    s += f;
    if (remaining) remaining[j] = f;
    if (s > limit && !remaining) return kInf;
  }
  if (remaining) {  // per frame -> suffix sums, remaining[q] = 0
    remaining[q] = 0;
    for (int j = q - 1; j >= 0; --j) remaining[j] += remaining[j + 1];
  }
  return s > limit ? kInf : std::sqrt(s);
}

namespace {

// The squared LB_Keogh term of frame b against an envelope frame, D values (D = 0: `dim`).
template <int D>
double outside_of(const double* b, const double* up, const double* lo, int dim) {
  if constexpr (D > 0)
    return outside_fixed<D>(b, up, lo);
  else
    return outside(b, up, lo, dim);
}

template <int D>
double lb_ends(const double* query, const double* up, const double* lo, const double* b, int dim,
               int q, double limit, double* remaining) {
  const std::size_t step = D > 0 ? std::size_t(D) : std::size_t(dim);
  const std::size_t last = std::size_t(q - 1) * step;
  // Every path starts at (0, 0) and ends at (q - 1, q - 1): those two cells exactly, first (they
  // decide most abandons), then the frames between against the envelope.
  const double first = frame_cost<D>(query, b, dim);
  const double end = frame_cost<D>(query + last, b + last, dim);
  double s = first + end;
  if (s > limit) return kInf;
  if (remaining) {
    remaining[0] = first;
    remaining[q - 1] = end;
  }
  for (int j = 1; j < q - 1; ++j) {
    const std::size_t at = std::size_t(j) * step;
    const double f = outside_of<D>(b + at, up + at, lo + at, dim);
    s += f;
    if (remaining) remaining[j] = f;
    if (s > limit) return kInf;
  }
  if (remaining) {
    remaining[q] = 0;
    for (int j = q - 1; j >= 0; --j) remaining[j] += remaining[j + 1];
  }
  return std::sqrt(s);
}

// The squared distance of the first frames plus that of the last frames (every path's two end
// cells): the first bound of the cascade.
template <int D>
double ends_of(const double* query, const double* b, int dim, std::size_t last) {
  return frame_cost<D>(query, b, dim) + frame_cost<D>(query + last, b + last, dim);
}

double ends(const double* query, const double* b, int dim, std::size_t last) {
  switch (dim) {
    case 4:
      return ends_of<4>(query, b, dim, last);
    case 8:
      return ends_of<8>(query, b, dim, last);
    case 16:
      return ends_of<16>(query, b, dim, last);
    default:
      return ends_of<0>(query, b, dim, last);
  }
}

}  // namespace

double lb_keogh_ends(const double* query, const Envelope& envelope, const double* b, double abandon,
                     double* remaining) {
  const int dim = int(envelope.upper.rows()), q = int(envelope.upper.cols());
  if (q < 2) return lb_keogh(envelope, b, abandon, remaining);
  const double limit = abandon == kInf ? kInf : abandon * abandon;
  const double* up = envelope.upper.data();
  const double* lo = envelope.lower.data();
  switch (dim) {
    case 4:
      return lb_ends<4>(query, up, lo, b, dim, q, limit, remaining);
    case 8:
      return lb_ends<8>(query, up, lo, b, dim, q, limit, remaining);
    case 16:
      return lb_ends<16>(query, up, lo, b, dim, q, limit, remaining);
    default:
      return lb_ends<0>(query, up, lo, b, dim, q, limit, remaining);
  }
}

NearestClasses nearest_classes(const MatrixXd& query, const MatrixXd& exemplars,
                               std::span<const int> cls, int classes, int radius, double ceiling) {
  NearestClasses out;
  out.distance.assign(std::size_t(std::max(classes, 0)), kInf);
  const int dim = int(query.rows()), q = int(query.cols());
  const std::size_t n = cls.size();
  if (exemplars.rows() != query.rows() || exemplars.cols() != Index(n) * q)
    throw Error("classifier: " + std::to_string(n) + " exemplars of " +
                std::to_string(query.rows()) + " x " + std::to_string(q) + " expected, got " +
                std::to_string(exemplars.rows()) + " x " + std::to_string(exemplars.cols()));
  if (n == 0) return out;
  radius = std::clamp(radius, 0, std::max(q - 1, 0));
  const Envelope env = envelope(query, radius);
  const std::size_t size = std::size_t(q) * std::size_t(dim);
  auto exemplar = [&](std::size_t e) { return exemplars.data() + e * size; };
  // A cascade of lower bounds. First the cheapest, every path's two end cells (the frames farthest
  // apart), for all exemplars; then the exemplars in increasing end bound, taken from a heap (the
  // two nearest classes are usually settled by the first ones, and the rest are never sorted):
  // each gets the full bound (lb_keogh_ends) abandoned at what it must beat, and only then the
  // warping, abandoned with the bound's suffix sums.
  const std::size_t stride = std::size_t(q) + 1;
  const std::size_t last = std::size_t(std::max(q - 1, 0)) * std::size_t(dim);
  const double cap2 = ceiling < kInf ? ceiling * ceiling : kInf;
  thread_local std::vector<std::pair<double, std::size_t>> order;
  order.clear();
  for (std::size_t e = 0; e < n; ++e) {
    const double* b = exemplar(e);
    const double bound = q >= 2 ? ends(query.data(), b, dim, last) : 0.0;
    if (bound < cap2)
      order.emplace_back(std::sqrt(bound), e);
    else
      out.bounded += 1;
  }
  const auto later = [](const auto& x, const auto& y) { return x > y; };  // min-heap
  std::make_heap(order.begin(), order.end(), later);
  thread_local std::vector<double> suffix;
  suffix.resize(stride);
  // d1 <= d2: the two smallest class distances so far, and their classes.
  double d1 = kInf, d2 = kInf;
  int c1 = -1, c2 = -1;
  while (!order.empty()) {
    std::pop_heap(order.begin(), order.end(), later);
    const auto [bound, e] = order.back();
    order.pop_back();
    // The bounds come in increasing order: once one cannot enter the nearest two, none after it
    // can.
    if (bound >= std::min(d2, ceiling)) {
      out.bounded += order.size() + 1;
      break;
    }
    const int c = cls[e];
    if (c < 0 || c >= classes) throw Error("classifier: exemplar of class " + std::to_string(c));
    // An exemplar matters only when it can lower its class's distance and bring that class
    // into the nearest two.
    const double threshold = std::min({out.distance[std::size_t(c)], d2, ceiling});
    if (bound >= threshold) {
      out.bounded += 1;
      continue;
    }
    if (!(lb_keogh_ends(query.data(), env, exemplar(e), threshold, suffix.data()) < threshold)) {
      out.bounded += 1;
      continue;
    }
    out.compared += 1;
    const double d =
        warped_distance(query.data(), exemplar(e), dim, q, radius, threshold, suffix.data());
    if (!(d < out.distance[std::size_t(c)])) continue;
    out.distance[std::size_t(c)] = d;
    if (c == c1) {
      d1 = d;
    } else if (c == c2) {
      d2 = d;
      if (d2 < d1) {
        std::swap(d1, d2);
        std::swap(c1, c2);
      }
    } else if (d < d1) {
      d2 = d1;
      c2 = c1;
      d1 = d;
      c1 = c;
    } else if (d < d2) {
      d2 = d;
      c2 = c;
    }
  }
  out.best = c1;
  out.second = c2;
  return out;
}

std::vector<std::size_t> mirror_map(const Layout& layout) {
  std::vector<std::size_t> map(layout.size());
  std::iota(map.begin(), map.end(), std::size_t(0));
  bool any = false;
  for (std::size_t i = 0; i < layout.size(); ++i) {
    const std::string p = partner(layout.names()[i]);
    if (p.empty()) continue;
    if (auto j = layout.index_of(p)) {
      map[i] = *j;
      any = true;
    }
  }
  if (!any) return {};
  return map;
}

MatrixXd mirror_sequence(const MatrixXd& X, int dims, std::span<const std::size_t> map, int root) {
  const Index l = Index(map.size());
  if (dims < 1 || X.rows() != l * dims)
    throw Error("mirror: the sequence has " + std::to_string(X.rows()) + " rows, not " +
                std::to_string(l) + " markers x " + std::to_string(dims) + " dims");
  MatrixXd M(X.rows(), X.cols());
  for (Index j = 0; j < X.cols(); ++j) {
    double centre = 0;
    if (root >= 0 && root < l) {
      centre = X(root * dims, j);
    } else {
      for (Index i = 0; i < l; ++i) centre += X(i * dims, j);
      centre /= double(std::max<Index>(l, 1));
    }
    for (Index i = 0; i < l; ++i) {
      const Index from = Index(map[std::size_t(i)]);
      M.block(i * dims, j, dims, 1) = X.block(from * dims, j, dims, 1);
      M(i * dims, j) = 2 * centre - X(from * dims, j);
    }
  }
  return M;
}

}  // namespace mimic
