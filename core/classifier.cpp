// Warping settings, frame features and mirroring of core/classifier.hpp (its DTW kernels, bounds
// and nearest-class search: core/warp_search.cpp).
#include "core/classifier.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>

#include "base/error.hpp"
#include "base/numbers.hpp"

namespace mimic {

namespace {

using Eigen::Index;
using Eigen::MatrixXd;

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
    throw Error("warp-window: must be a fraction >= 0, not " + general_text(window));
  if (q < 2) return 0;
  return int(std::lround(std::min(window, 1.0) * double(q - 1)));
}

namespace {

MatrixXd with_velocity(const MatrixXd& A, double velocity) {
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

}  // namespace

MatrixXd frame_features(const MatrixXd& A, double velocity, double displacement) {
  if (displacement == 0.0 || A.cols() < 2) return with_velocity(A, velocity);
  const MatrixXd F = with_velocity(A, velocity);
  MatrixXd G(2 * F.rows(), F.cols());
  G.topRows(F.rows()) = F;
  G.bottomRows(F.rows()) = (F.colwise() - F.col(0)) * displacement;
  return G;
}

Index frame_feature_rows(Index k, Index q, double velocity, double displacement) {
  if (q < 2) return k;
  return k * (velocity != 0.0 ? 2 : 1) * (displacement != 0.0 ? 2 : 1);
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
