#include "core/playback.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "base/error.hpp"
#include "base/numbers.hpp"

namespace mimic {

namespace {

void check_sequence(const Sequence& s, const char* what) {
  if (s.X.size() == 0) throw Error(std::string(what) + ": the sequence is empty");
  if (!s.X.allFinite())
    throw Error(std::string(what) + ": sequence '" + s.label + "' has non-finite values");
}

// PCHIP slopes (per frame) for every coordinate, Fritsch-Butland interior, shape-preserving ends.
Eigen::MatrixXd pchip_slopes(const Eigen::MatrixXd& X) {
  const Eigen::Index q = X.cols();
  Eigen::MatrixXd D = Eigen::MatrixXd::Zero(X.rows(), q);
  if (q < 2) return D;
  const Eigen::MatrixXd delta = X.rightCols(q - 1) - X.leftCols(q - 1);
  if (q == 2) {
    D.col(0) = delta.col(0);
    D.col(1) = delta.col(0);
    return D;
  }
  for (Eigen::Index r = 0; r < X.rows(); ++r) {
    for (Eigen::Index i = 1; i < q - 1; ++i) {
      const double a = delta(r, i - 1), b = delta(r, i);
      D(r, i) = (a * b > 0) ? 2.0 * a * b / (a + b) : 0.0;
    }
    const auto end = [](double d0, double d1) {
      double d = (3.0 * d0 - d1) / 2.0;
      if (d * d0 <= 0) return 0.0;
      if (d0 * d1 < 0 && std::abs(d) > 3.0 * std::abs(d0)) return 3.0 * d0;
      return d;
    };
    D(r, 0) = end(delta(r, 0), delta(r, 1));
    D(r, q - 1) = end(delta(r, q - 2), delta(r, q - 3));
  }
  return D;
}

double profile_value(TransitionProfile p, double t) {
  if (p == TransitionProfile::kCosine) return 0.5 * (1.0 - std::cos(std::numbers::pi * t));
  return t * t * t * (10.0 + t * (-15.0 + 6.0 * t));
}

double profile_peak_rate(TransitionProfile p) {
  return p == TransitionProfile::kCosine ? std::numbers::pi / 2.0 : 1.875;
}

// Largest per-marker Euclidean distance between two poses.
double max_marker_distance(const Eigen::VectorXd& a, const Eigen::VectorXd& b, int dims) {
  double m = 0;
  for (Eigen::Index k = 0; k + dims <= a.size(); k += dims)
    m = std::max(m, (a.segment(k, dims) - b.segment(k, dims)).norm());
  return m;
}

void check_dims(Eigen::Index rows, int dims, const char* what) {
  if (dims != 2 && dims != 3) throw Error(std::string(what) + ": dims must be 2 or 3");
  if (rows % dims != 0)
    throw Error(std::string(what) + ": " + std::to_string(rows) +
                " rows is not a whole number of " + std::to_string(dims) + "-D markers");
}

}  // namespace

Sequence resample(const Sequence& s, std::size_t frames, double duration,
                  Interpolation interpolation) {
  check_sequence(s, "resample");
  if (frames == 0) throw Error("resample: the frame count must be at least 1");
  if (!std::isfinite(duration)) throw Error("resample: the duration must be finite");
  const Eigen::Index q = s.X.cols(), M = Eigen::Index(frames);
  Sequence out;
  out.label = s.label;
  out.t_begin = s.t_begin;
  out.t_end = duration < 0 ? s.t_end : s.t_begin + duration;
  out.X.resize(s.X.rows(), M);
  if (q == 1) {
    out.X = s.X.col(0).replicate(1, M);
    return out;
  }
  const Eigen::MatrixXd D =
      interpolation == Interpolation::kCubic ? pchip_slopes(s.X) : Eigen::MatrixXd();
  for (Eigen::Index j = 0; j < M; ++j) {
    const double u = M == 1 ? 0.0 : double(j) / double(M - 1);
    const double pos = u * double(q - 1);
    const Eigen::Index i = std::min<Eigen::Index>(Eigen::Index(std::floor(pos)), q - 2);
    const double t = pos - double(i);
    if (interpolation == Interpolation::kLinear) {
      out.X.col(j) = (1.0 - t) * s.X.col(i) + t * s.X.col(i + 1);
    } else {
      const double t2 = t * t, t3 = t2 * t;
      out.X.col(j) = (2 * t3 - 3 * t2 + 1) * s.X.col(i) + (t3 - 2 * t2 + t) * D.col(i) +
                     (-2 * t3 + 3 * t2) * s.X.col(i + 1) + (t3 - t2) * D.col(i + 1);
    }
  }
  return out;
}

Sequence resample_at_rate(const Sequence& s, double rate, double duration,
                          Interpolation interpolation) {
  check_sequence(s, "resample");
  if (!(rate > 0) || !std::isfinite(rate))
    throw Error("resample: the rate must be a positive number of frames per second");
  double span = duration >= 0 ? duration : s.t_end - s.t_begin;
  if (duration < 0 && !(span > 0)) span = double(s.X.cols() - 1) / rate;
  if (!std::isfinite(span)) throw Error("resample: the duration must be finite");
  const double count = std::round(span * rate);
  if (count > 1e8) throw Error("resample: more than 1e8 frames requested");
  const std::size_t frames = std::size_t(count) + 1;
  return resample(s, frames, double(frames - 1) / rate, interpolation);
}

double max_marker_speed(const Eigen::MatrixXd& X, int dims, double rate) {
  check_dims(X.rows(), dims, "marker speed");
  double m = 0;
  for (Eigen::Index j = 1; j < X.cols(); ++j)
    m = std::max(m, max_marker_distance(X.col(j - 1), X.col(j), dims));
  return m * rate;
}

Eigen::MatrixXd transition(const Eigen::VectorXd& a, const Eigen::VectorXd& b, double rate,
                           double max_speed, int dims, TransitionProfile profile,
                           double min_duration) {
  if (a.size() != b.size()) throw Error("transition: poses of different sizes");
  check_dims(a.size(), dims, "transition");
  if (!(rate > 0) || !(max_speed > 0) || !std::isfinite(rate) || !std::isfinite(max_speed))
    throw Error("transition: rate and max_speed must be positive");
  if (!a.allFinite() || !b.allFinite()) throw Error("transition: non-finite pose");
  const double dist = max_marker_distance(a, b, dims);
  // Step k moves a marker by dist * (s(k/N) - s((k-1)/N)) <= dist * peak / N, i.e. speed
  // <= dist * peak * rate / N.
  double n = std::ceil(dist * profile_peak_rate(profile) * rate / max_speed);
  n = std::max(n, std::ceil(std::max(0.0, min_duration) * rate - 1e-9));
  if (n > 1e8) throw Error("transition: more than 1e8 frames needed; raise max_speed");
  auto N = Eigen::Index(n);
  if (dist == 0 && N == 0) return Eigen::MatrixXd(a.size(), 0);
  for (;;) {  // rounding guard: the bound above is analytic, check it on the frames themselves
    Eigen::MatrixXd T(a.size(), std::max<Eigen::Index>(N, 1));
    N = T.cols();
    for (Eigen::Index k = 1; k <= N; ++k)
      T.col(k - 1) = a + profile_value(profile, double(k) / double(N)) * (b - a);
    T.col(N - 1) = b;
    Eigen::MatrixXd with_a(a.size(), N + 1);
    with_a << a, T;
    if (max_marker_speed(with_a, dims, rate) <= max_speed) return T;
    ++N;
  }
}

ChainResult chain(const Eigen::VectorXd& rest, const std::vector<Sequence>& behaviours,
                  const ChainOptions& o) {
  check_dims(rest.size(), o.dims, "chain");
  if (!(o.rate > 0) || !std::isfinite(o.rate)) throw Error("chain: rate must be positive");
  if (!(o.max_speed > 0) || !std::isfinite(o.max_speed))
    throw Error("chain: max_speed must be a positive speed (units per second)");
  if (!rest.allFinite()) throw Error("chain: the rest pose has non-finite values");
  for (std::size_t b = 0; b < behaviours.size(); ++b) {
    check_sequence(behaviours[b], "chain");
    if (behaviours[b].X.rows() != rest.size())
      throw Error("chain: behaviour " + std::to_string(b + 1) + " ('" + behaviours[b].label +
                  "') has " + std::to_string(behaviours[b].X.rows()) +
                  " rows but the rest pose has " + std::to_string(rest.size()));
  }

  std::vector<Eigen::MatrixXd> parts;
  ChainResult res;
  std::size_t at = 0;
  const auto push = [&](Eigen::MatrixXd M, ChainSegment seg) {
    if (M.cols() == 0) return;
    seg.first = at;
    seg.frames = std::size_t(M.cols());
    at += seg.frames;
    parts.push_back(std::move(M));
    res.segments.push_back(std::move(seg));
  };
  const auto hold = [&](const Eigen::VectorXd& pose, Eigen::Index frames) {
    push(pose.replicate(1, frames), ChainSegment{ChainSegment::Kind::kRest, {}, 0, 0, 1.0});
  };
  const auto move = [&](const Eigen::VectorXd& a, const Eigen::VectorXd& b) {
    push(transition(a, b, o.rate, o.max_speed, o.dims, o.profile, o.min_transition),
         ChainSegment{ChainSegment::Kind::kTransition, {}, 0, 0, 1.0});
  };
  const Eigen::Index hold_frames = Eigen::Index(std::round(std::max(0.0, o.hold_rest) * o.rate));

  hold(rest, 1 + hold_frames);  // the first frame is the rest pose itself
  Eigen::VectorXd pose = rest;
  std::string label;
  for (std::size_t b = 0; b < behaviours.size(); ++b) {
    const Sequence& s = behaviours[b];
    double span = s.t_end - s.t_begin;
    if (!(span > 0)) span = double(s.X.cols() - 1) / o.rate;
    double stretch = 1.0;
    Sequence r = resample_at_rate(s, o.rate, span, o.interpolation);
    for (int iter = 0;; ++iter) {
      const double v = max_marker_speed(r.X, o.dims, o.rate);
      if (v <= o.max_speed) break;
      if (!o.stretch_to_speed)
        throw Error("chain: behaviour '" + s.label + "' moves a marker at " + general_text(v) +
                    " units/s, faster than max_speed " + general_text(o.max_speed));
      if (iter > 60) throw Error("chain: could not slow behaviour '" + s.label + "' down enough");
      stretch *= std::max(1.01, v / o.max_speed * 1.001);
      r = resample_at_rate(s, o.rate, span * stretch, o.interpolation);
    }
    const Eigen::VectorXd first = r.X.col(0);
    move(pose, first);
    push(r.X.rightCols(r.X.cols() - 1),
         ChainSegment{ChainSegment::Kind::kBehaviour, s.label, 0, 0, stretch});
    pose = r.X.col(r.X.cols() - 1);
    label += (label.empty() ? "" : ">") + s.label;
    const bool last = b + 1 == behaviours.size();
    if (o.via_rest || last) {
      move(pose, rest);
      pose = rest;
      hold(rest, hold_frames);
    }
  }
  Eigen::MatrixXd X(rest.size(), Eigen::Index(at));
  Eigen::Index c = 0;
  for (const auto& P : parts) {
    X.middleCols(c, P.cols()) = P;
    c += P.cols();
  }
  res.sequence.X = std::move(X);
  res.sequence.label = label;
  res.sequence.t_begin = 0.0;
  res.sequence.t_end = double(at - 1) / o.rate;
  return res;
}

}  // namespace mimic
