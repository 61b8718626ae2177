#include "core/capture_score.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "base/numbers.hpp"

namespace mimic::capture {

double Score::mean_error() const {
  if (errors.empty()) return 0;
  double s = 0;
  for (float e : errors) s += e;
  return s / double(errors.size());
}

double Score::percentile(double q) const {
  if (errors.empty()) return 0;
  std::vector<float> v = errors;
  const std::size_t k = std::min(
      v.size() - 1,
      std::size_t(std::ceil(std::clamp(q, 0.0, 1.0) * double(v.size())) - (q > 0 ? 1 : 0)));
  std::nth_element(v.begin(), v.begin() + long(k), v.end());
  return v[k];
}

void Score::add(const Score& o) {
  frames += o.frames;
  visible += o.visible, found += o.found;
  swaps += o.swaps, wrong += o.wrong;
  hidden += o.hidden, hidden_reported += o.hidden_reported;
  reappear += o.reappear, reappear_found += o.reappear_found;
  errors.insert(errors.end(), o.errors.begin(), o.errors.end());
}

std::string Score::summary() const {
  char b[320];
  std::snprintf(b, sizeof b,
                "%ld frames: found %.2f%% of %ld visible, error mean %.3f px p99 %.3f px, swaps "
                "%ld, invented %ld (hidden reported %ld of %ld = %.3f%%), reappearances met %ld "
                "of %ld",
                frames, 100 * found_rate(), visible, mean_error(), percentile(0.99), swaps,
                invented(), hidden_reported, hidden, 100 * hidden_rate(), reappear_found, reappear);
  return b;
}

std::string Targets::missed(const Score& s) const {
  std::string out;
  auto add = [&](const std::string& text) { out += (out.empty() ? "" : "; ") + text; };
  const auto f = [](double v, int decimals) { return fixed_text(v, decimals); };
  if (s.found_rate() < found)
    add("found " + f(100 * s.found_rate(), 2) + "% < " + f(100 * found, 2) + "%");
  if (s.mean_error() > mean)
    add("mean error " + f(s.mean_error(), 3) + " px > " + f(mean, 2) + " px");
  if (s.percentile(0.99) > p99)
    add("p99 error " + f(s.percentile(0.99), 3) + " px > " + f(p99, 2) + " px");
  if (s.swaps > swaps) add(std::to_string(s.swaps) + " identity swaps");
  if (s.hidden_rate() > hidden)
    add("hidden reported " + f(100 * s.hidden_rate(), 3) + "% > " + f(100 * hidden, 2) + "%");
  if (s.reappear_rate() < reappear)
    add("reappearances met " + std::to_string(s.reappear_found) + " of " +
        std::to_string(s.reappear));
  return out;
}

void Scorer::frame(const FrameTruth& t, const Frame& f) {
  const std::size_t n = t.markers.size();
  if (was_visible_.size() != n) was_visible_.assign(n, 0);
  ++score_.frames;
  const bool jumped = t.bump || t.dropped_before > 0;
  for (std::size_t k = 0; k < n; ++k) {
    const MarkerTruth& m = t.markers[k];
    const Marker r = k < f.markers.size() ? f.markers[k] : Marker{};
    const bool reported = r.visible && std::isfinite(r.p[0]) && std::isfinite(r.p[1]);
    const bool event = m.visible && score_.frames > 1 && (!was_visible_[k] || jumped);
    was_visible_[k] = m.visible ? 1 : 0;
    if (!m.visible) {
      ++score_.hidden;
      if (reported) ++score_.hidden_reported;
      continue;
    }
    ++score_.visible;
    if (event) ++score_.reappear;
    if (!reported) continue;
    const double gate = std::max(2.5, 0.75 * m.radius);
    const double e = std::hypot(r.p[0] - m.x, r.p[1] - m.y);
    if (e <= gate) {
      ++score_.found;
      score_.errors.push_back(float(e));
      if (event) ++score_.reappear_found;
      continue;
    }
    bool other = false;
    for (std::size_t j = 0; j < n && !other; ++j)
      if (j != k && std::hypot(r.p[0] - t.markers[j].x, r.p[1] - t.markers[j].y) <=
                        std::max(2.5, 0.75 * t.markers[j].radius))
        other = true;
    ++(other ? score_.swaps : score_.wrong);
  }
}

}  // namespace mimic::capture
