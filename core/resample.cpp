#include "core/resample.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "base/error.hpp"
#include "base/numbers.hpp"

namespace mimic {

namespace {

// Times within this of each other are the same instant (GStreamer times are whole nanoseconds).
constexpr double kTimeEps = 1e-9;

std::string num(double v) { return general_text(v); }

void check_times(std::span<const Frame> frames, const char* who) {
  for (std::size_t j = 1; j < frames.size(); ++j)
    if (!(frames[j].time > frames[j - 1].time))
      throw Error(std::string(who) + ": frame " + std::to_string(j) + " at " + num(frames[j].time) +
                  " s is not after frame " + std::to_string(j - 1) + " at " +
                  num(frames[j - 1].time) + " s");
}

void check_markers(const Layout& layout, std::span<const Frame> frames, const char* who) {
  for (std::size_t j = 0; j < frames.size(); ++j)
    if (frames[j].markers.size() != layout.size())
      throw Error(std::string(who) + ": frame " + std::to_string(j) + " has " +
                  std::to_string(frames[j].markers.size()) + " markers, the layout " +
                  std::to_string(layout.size()));
}

std::size_t marker_index(const Layout& layout, const std::string& name, const char* field) {
  auto i = layout.index_of(name);
  if (!i)
    throw Error(std::string(field) + ": marker '" + name + "' is not in the layout (" +
                layout.names_string() + ")");
  return *i;
}

bool usable(const Marker& m, std::size_t dims) {
  if (!m.visible) return false;
  for (std::size_t d = 0; d < dims; ++d)
    if (!std::isfinite(m.p[d])) return false;
  return true;
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

}  // namespace

const char* to_string(DropReason reason) {
  switch (reason) {
    case DropReason::none:
      return "kept";
    case DropReason::too_few_frames:
      return "too few frames";
    case DropReason::too_short:
      return "too short";
    case DropReason::missing:
      return "too much missing";
    case DropReason::gap:
      return "gap too long";
    case DropReason::unlabelled:
      return "unlabelled";
    case DropReason::degenerate:
      return "degenerate body length";
    case DropReason::partial:
      return "partial at end of stream";
  }
  return "?";
}

const char* to_string(Normalisation mode) {
  switch (mode) {
    case Normalisation::none:
      return "none";
    case Normalisation::root:
      return "root";
    case Normalisation::root_scale:
      return "root-scale";
    case Normalisation::centroid_scale:
      return "centroid-scale";
  }
  return "?";
}

const char* to_string(RootReference reference) {
  return reference == RootReference::first ? "first" : "frame";
}

void validate(const Layout& layout, const PrepareConfig& c) {
  if (c.frames < 2) throw Error("frames: q must be at least 2, not " + std::to_string(c.frames));
  if (!(c.max_gap >= 0))  // +inf is allowed: no limit, every gap is filled
    throw Error("max-gap: must be a number of seconds >= 0 (or inf), not " + num(c.max_gap));
  if (!(c.max_missing >= 0 && c.max_missing <= 1))
    throw Error("max-missing: must be a fraction in [0, 1], not " + num(c.max_missing));
  const NormaliseConfig& n = c.normalise;
  if (n.mode == Normalisation::root || n.mode == Normalisation::root_scale) {
    if (n.root.empty()) throw Error("root-marker: normalisation needs a root marker");
    marker_index(layout, n.root, "root-marker");
  }
  if (n.mode == Normalisation::root_scale) {
    if (n.scale_a.empty() || n.scale_b.empty())
      throw Error("scale-markers: root-scale normalisation needs two markers \"a,b\"");
    std::size_t a = marker_index(layout, n.scale_a, "scale-markers");
    std::size_t b = marker_index(layout, n.scale_b, "scale-markers");
    if (a == b)
      throw Error("scale-markers: the two markers must differ, both are '" + n.scale_a + "'");
  }
}

double missing_fraction(const Layout& layout, std::span<const Frame> frames) {
  if (frames.empty() || layout.empty()) return 0.0;
  const std::size_t dims = std::size_t(layout.dims());
  std::size_t missing = 0;
  for (const Frame& f : frames)
    for (std::size_t k = 0; k < layout.size(); ++k)
      if (k >= f.markers.size() || !usable(f.markers[k], dims)) ++missing;
  return double(missing) / double(frames.size() * layout.size());
}

std::optional<std::vector<Frame>> fill_gaps(const Layout& layout, std::span<const Frame> frames,
                                            double max_gap, std::string* why) {
  check_markers(layout, frames, "fill_gaps");
  check_times(frames, "fill_gaps");
  const std::size_t dims = std::size_t(layout.dims());
  std::vector<Frame> out(frames.begin(), frames.end());
  auto fail = [&](const std::string& w) -> std::optional<std::vector<Frame>> {
    if (why) *why = w;
    return std::nullopt;
  };
  const std::size_t n = frames.size();
  if (n == 0) return out;
  for (std::size_t k = 0; k < layout.size(); ++k) {
    const std::string& name = layout.names()[k];
    std::vector<std::size_t> seen;
    for (std::size_t j = 0; j < n; ++j)
      if (usable(frames[j].markers[k], dims)) seen.push_back(j);
    if (seen.empty()) return fail("marker '" + name + "' is missing in the whole segment");
    if (seen.size() == n) continue;
    auto hold = [&](std::size_t from, std::size_t to, std::size_t src) {
      for (std::size_t j = from; j < to; ++j) {
        Marker& m = out[j].markers[k];
        m = frames[src].markers[k];
        m.confidence = 0.0;  // filled, not seen
      }
    };
    const double t0 = frames.front().time, t1 = frames.back().time;
    if (seen.front() > 0) {
      const double g = frames[seen.front()].time - t0;
      if (g > max_gap + kTimeEps)
        return fail("marker '" + name + "' is missing for the first " + num(g) +
                    " s of the segment (max-gap " + num(max_gap) + " s)");
      hold(0, seen.front(), seen.front());
    }
    if (seen.back() + 1 < n) {
      const double g = t1 - frames[seen.back()].time;
      if (g > max_gap + kTimeEps)
        return fail("marker '" + name + "' is missing for the last " + num(g) +
                    " s of the segment (max-gap " + num(max_gap) + " s)");
      hold(seen.back() + 1, n, seen.back());
    }
    for (std::size_t i = 0; i + 1 < seen.size(); ++i) {
      const std::size_t a = seen[i], b = seen[i + 1];
      if (b == a + 1) continue;
      const double ta = frames[a].time, tb = frames[b].time;
      if (tb - ta > max_gap + kTimeEps)
        return fail("marker '" + name + "' is missing between " + num(ta) + " s and " + num(tb) +
                    " s, a gap of " + num(tb - ta) + " s (max-gap " + num(max_gap) + " s)");
      const Marker& ma = frames[a].markers[k];
      const Marker& mb = frames[b].markers[k];
      for (std::size_t j = a + 1; j < b; ++j) {
        const double w = (frames[j].time - ta) / (tb - ta);
        Marker& m = out[j].markers[k];
        m = ma;
        for (std::size_t d = 0; d < dims; ++d) m.p[d] = (1 - w) * ma.p[d] + w * mb.p[d];
        m.confidence = 0.0;
        m.visible = true;
      }
    }
  }
  return out;
}

Sequence resample(const Layout& layout, std::span<const Frame> frames, std::size_t q,
                  std::string label) {
  if (q < 2) throw Error("resample: q must be at least 2");
  if (frames.size() < 2) throw Error("resample: need at least 2 frames");
  check_markers(layout, frames, "resample");
  check_times(frames, "resample");
  const std::size_t dims = std::size_t(layout.dims());
  const std::size_t l = layout.size();
  for (std::size_t j = 0; j < frames.size(); ++j)
    for (std::size_t k = 0; k < l; ++k)
      if (!usable(frames[j].markers[k], dims))
        throw Error("resample: marker '" + layout.names()[k] + "' missing in frame " +
                    std::to_string(j));
  Sequence s;
  s.label = std::move(label);
  s.t_begin = frames.front().time;
  s.t_end = frames.back().time;
  s.X.resize(Eigen::Index(layout.rows()), Eigen::Index(q));
  const double span = s.t_end - s.t_begin;
  std::size_t i = 0;  // frames[i].time <= tau < frames[i+1].time (last interval closed)
  for (std::size_t j = 0; j < q; ++j) {
    const double tau = j + 1 == q ? s.t_end : s.t_begin + span * double(j) / double(q - 1);
    while (i + 2 < frames.size() && frames[i + 1].time <= tau) ++i;
    const Frame& a = frames[i];
    const Frame& b = frames[i + 1];
    const double w = std::clamp((tau - a.time) / (b.time - a.time), 0.0, 1.0);
    for (std::size_t k = 0; k < l; ++k)
      for (std::size_t d = 0; d < dims; ++d) {
        const double va = a.markers[k].p[d], vb = b.markers[k].p[d];
        s.X(Eigen::Index(k * dims + d), Eigen::Index(j)) =
            w == 0.0 ? va : (w == 1.0 ? vb : (1 - w) * va + w * vb);
      }
  }
  return s;
}

bool normalise(const Layout& layout, Sequence& seq, const NormaliseConfig& c, std::string* why,
               NormaliseTransform* transform) {
  if (transform) *transform = {};
  if (c.mode == Normalisation::none) return true;
  const auto dims = Eigen::Index(layout.dims());
  // Records the origin of frame j (and, once, the scale) when the caller wants the transform.
  auto record = [&](Eigen::Index j, const Eigen::VectorXd& origin, double scale) {
    if (!transform) return;
    if (transform->origin.size() == 0) transform->origin.resize(dims, seq.X.cols());
    transform->origin.col(j) = origin;
    transform->scale = scale;
  };
  if (c.mode == Normalisation::centroid_scale) {
    const Eigen::Index q = seq.X.cols(), l = Eigen::Index(layout.size());
    if (seq.X.rows() != Eigen::Index(layout.rows()))
      throw Error("normalise: sequence has " + std::to_string(seq.X.rows()) + " rows, the layout " +
                  std::to_string(layout.rows()));
    Eigen::MatrixXd centre(dims, q);
    std::vector<double> spread(static_cast<std::size_t>(q));
    for (Eigen::Index j = 0; j < q; ++j) {
      centre.col(j) = seq.X.col(j).reshaped(dims, l).rowwise().mean();
      spread[std::size_t(j)] = std::sqrt(
          (seq.X.col(j).reshaped(dims, l).colwise() - centre.col(j)).squaredNorm() / double(l));
    }
    const double body = q > 0 ? median(spread) : 0.0;
    if (!(body > 0) || !std::isfinite(body)) {
      if (why) *why = "the markers' spread about their centroid is " + num(body);
      return false;
    }
    for (Eigen::Index j = 0; j < q; ++j) {
      const Eigen::VectorXd origin = centre.col(c.reference == RootReference::first ? 0 : j);
      record(j, origin, body);
      for (Eigen::Index k = 0; k < l; ++k)
        seq.X.block(k * dims, j, dims, 1) = (seq.X.block(k * dims, j, dims, 1) - origin) / body;
    }
    return true;
  }
  const auto root = Eigen::Index(marker_index(layout, c.root, "root-marker"));
  const Eigen::Index q = seq.X.cols();
  if (seq.X.rows() != Eigen::Index(layout.rows()))
    throw Error("normalise: sequence has " + std::to_string(seq.X.rows()) + " rows, the layout " +
                std::to_string(layout.rows()));
  if (c.mode == Normalisation::root_scale) {
    const auto a = Eigen::Index(marker_index(layout, c.scale_a, "scale-markers"));
    const auto b = Eigen::Index(marker_index(layout, c.scale_b, "scale-markers"));
    std::vector<double> len(static_cast<std::size_t>(q));
    for (Eigen::Index j = 0; j < q; ++j)
      len[std::size_t(j)] =
          (seq.X.block(a * dims, j, dims, 1) - seq.X.block(b * dims, j, dims, 1)).norm();
    const double body = q > 0 ? median(len) : 0.0;
    if (!(body > 0) || !std::isfinite(body)) {
      if (why)
        *why = "body length between '" + c.scale_a + "' and '" + c.scale_b + "' is " + num(body);
      return false;
    }
    // Translate first, then scale, both per column; written so that scaling and translating the
    // input commutes with this to rounding.
    Eigen::VectorXd origin = seq.X.block(root * dims, 0, dims, 1);
    for (Eigen::Index j = 0; j < q; ++j) {
      if (c.reference == RootReference::frame) origin = seq.X.block(root * dims, j, dims, 1);
      record(j, origin, body);
      for (Eigen::Index k = 0; k < Eigen::Index(layout.size()); ++k)
        seq.X.block(k * dims, j, dims, 1) = (seq.X.block(k * dims, j, dims, 1) - origin) / body;
    }
    return true;
  }
  Eigen::VectorXd origin = seq.X.block(root * dims, 0, dims, 1);
  for (Eigen::Index j = 0; j < q; ++j) {
    if (c.reference == RootReference::frame) origin = seq.X.block(root * dims, j, dims, 1);
    record(j, origin, 1.0);
    for (Eigen::Index k = 0; k < Eigen::Index(layout.size()); ++k)
      seq.X.block(k * dims, j, dims, 1) -= origin;
  }
  return true;
}

void denormalise(const Layout& layout, Eigen::MatrixXd& X, const NormaliseTransform& t) {
  const auto dims = Eigen::Index(layout.dims()), l = Eigen::Index(layout.size());
  if (X.rows() != Eigen::Index(layout.rows()))
    throw Error("denormalise: sequence has " + std::to_string(X.rows()) + " rows, the layout " +
                std::to_string(layout.rows()));
  if (t.origin.size() != 0 && (t.origin.rows() != dims || t.origin.cols() != X.cols()))
    throw Error("denormalise: the origin is " + std::to_string(t.origin.rows()) + " x " +
                std::to_string(t.origin.cols()) + ", the sequence needs " + std::to_string(dims) +
                " x " + std::to_string(X.cols()));
  if (!(t.scale > 0) || !std::isfinite(t.scale))
    throw Error("denormalise: scale " + num(t.scale) + " is not a positive number");
  X *= t.scale;
  if (t.origin.size() == 0) return;
  for (Eigen::Index j = 0; j < X.cols(); ++j)
    for (Eigen::Index k = 0; k < l; ++k) X.block(k * dims, j, dims, 1) += t.origin.col(j);
}

Prepared prepare(const Layout& layout, std::span<const Frame> frames, const PrepareConfig& config,
                 std::string label) {
  validate(layout, config);
  check_markers(layout, frames, "prepare");
  check_times(frames, "prepare");
  Prepared p;
  auto drop = [&](DropReason r, std::string msg) {
    p.reason = r;
    p.message = std::move(msg);
    return p;
  };
  if (frames.size() < 2)
    return drop(DropReason::too_few_frames, std::to_string(frames.size()) + " frame" +
                                                (frames.size() == 1 ? "" : "s") +
                                                ", at least 2 are needed");
  p.missing_fraction = missing_fraction(layout, frames);
  if (p.missing_fraction > config.max_missing)
    return drop(DropReason::missing, num(100 * p.missing_fraction) +
                                         "% of the marker samples are missing (max-missing " +
                                         num(100 * config.max_missing) + "%)");
  std::string why;
  std::optional<std::vector<Frame>> filled;
  if (p.missing_fraction > 0) {  // nothing to fill otherwise: no copy
    filled = fill_gaps(layout, frames, config.max_gap, &why);
    if (!filled) return drop(DropReason::gap, why);
  }
  Sequence s = resample(layout, filled ? std::span<const Frame>(*filled) : frames, config.frames,
                        std::move(label));
  if (!normalise(layout, s, config.normalise, &why, &p.transform))
    return drop(DropReason::degenerate, why);
  p.sequence = std::move(s);
  return p;
}

Sequence prepare_or_throw(const Layout& layout, std::span<const Frame> frames,
                          const PrepareConfig& config, std::string label) {
  Prepared p = prepare(layout, frames, config, std::move(label));
  if (!p.ok()) throw Error(std::string(to_string(p.reason)) + ": " + p.message);
  return std::move(*p.sequence);
}

}  // namespace mimic
