#include "core/marker_suggest.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <opencv2/imgproc.hpp>

#include "base/error.hpp"
#include "base/numbers.hpp"

namespace mimic {

namespace {

constexpr int kBins = 180;  // 2-degree hue bins (OpenCV's 8-bit hue)

int circ(int i) { return ((i % kBins) + kBins) % kBins; }

}  // namespace

Suggestion suggest_profile(const cv::Mat& bgr, const SuggestOptions& o) {
  if (bgr.empty() || bgr.type() != CV_8UC3) throw Error("suggest: expected an 8-bit colour image");
  cv::Mat hsv;
  cv::cvtColor(bgr, hsv, cv::COLOR_BGR2HSV);
  const int smin = int(std::ceil(o.min_saturation * 255)), vmin = int(std::ceil(o.min_value * 255));
  cv::Mat sat;
  cv::inRange(hsv, cv::Scalar(0, smin, vmin), cv::Scalar(180, 255, 255), sat);

  // Circular hue histogram of the saturated pixels, smoothed over +-2 bins.
  std::vector<double> hist(kBins, 0), smooth(kBins, 0);
  for (int y = 0; y < hsv.rows; ++y) {
    const cv::Vec3b* row = hsv.ptr<cv::Vec3b>(y);
    const uchar* m = sat.ptr<uchar>(y);
    for (int x = 0; x < hsv.cols; ++x)
      if (m[x]) hist[std::size_t(row[x][0] % kBins)] += 1;
  }
  for (int i = 0; i < kBins; ++i)
    for (int d = -2; d <= 2; ++d)
      smooth[std::size_t(i)] += hist[std::size_t(circ(i + d))] * (3 - std::abs(d));
  // Peaks: local maxima over +-4 bins with enough pixels.
  std::vector<int> peaks;
  for (int i = 0; i < kBins; ++i) {
    const double v = smooth[std::size_t(i)];
    if (v < 9.0 * o.min_area / 2) continue;
    bool peak = true;
    for (int d = -4; d <= 4 && peak; ++d)
      if (d != 0) {
        const double w = smooth[std::size_t(circ(i + d))];
        if (w > v || (w == v && d < 0)) peak = false;
      }
    if (peak) peaks.push_back(i);
  }
  if (peaks.empty())
    throw Error("suggest: no saturated colour blobs (saturation >= " +
                general_text(o.min_saturation) + ", value >= " + general_text(o.min_value) + ")");

  Suggestion out;
  out.hue_clusters = int(peaks.size());
  struct Found {
    SuggestedMarker m;
    HsvRange range;
  };
  std::vector<Found> found;
  const std::size_t np = peaks.size();
  for (std::size_t p = 0; p < np; ++p) {
    const int c = peaks[p];
    // The cluster reaches halfway to its neighbouring peaks (hue bins, circular).
    const int prev = peaks[(p + np - 1) % np], next = peaks[(p + 1) % np];
    const int left = np > 1 ? circ(c - circ(c - prev) / 2) : circ(c - 45);
    const int right = np > 1 ? circ(c + circ(next - c) / 2) : circ(c + 45);
    auto in_cluster = [&](int h) {
      const int dl = circ(h - left), span = circ(right - left);
      return dl <= span;
    };
    cv::Mat mask = cv::Mat::zeros(hsv.size(), CV_8U);
    for (int y = 0; y < hsv.rows; ++y) {
      const cv::Vec3b* row = hsv.ptr<cv::Vec3b>(y);
      const uchar* m = sat.ptr<uchar>(y);
      uchar* o8 = mask.ptr<uchar>(y);
      for (int x = 0; x < hsv.cols; ++x)
        if (m[x] && in_cluster(row[x][0])) o8[x] = 255;
    }
    cv::Mat labels, stats, cents;
    const int n = cv::connectedComponentsWithStats(mask, labels, stats, cents, 8, CV_32S);
    // Pixels of accepted blobs: their hue spread and saturation/value floor set the window.
    std::vector<double> dh, ss, vv;
    std::vector<Found> blobs;
    for (int k = 1; k < n; ++k) {
      const int area = stats.at<int>(k, cv::CC_STAT_AREA);
      if (area < o.min_area || area > o.max_area) continue;
      const int w = stats.at<int>(k, cv::CC_STAT_WIDTH), h = stats.at<int>(k, cv::CC_STAT_HEIGHT);
      const double r = 0.5 * std::max(w, h);
      if (area < o.min_roundness * std::numbers::pi * r * r) continue;
      Found f;
      f.m.area = area;
      f.m.radius = std::sqrt(area / std::numbers::pi);
      double sx = 0, sy = 0, sw = 0, hc = 0;
      const int x0 = stats.at<int>(k, cv::CC_STAT_LEFT), y0 = stats.at<int>(k, cv::CC_STAT_TOP);
      for (int y = y0; y < y0 + h; ++y)
        for (int x = x0; x < x0 + w; ++x) {
          if (labels.at<int>(y, x) != k) continue;
          const cv::Vec3b px = hsv.at<cv::Vec3b>(y, x);
          const double wt = px[1] * px[2] / 255.0;  // chroma: edge pixels weigh by coverage
          sx += wt * (x + 0.5), sy += wt * (y + 0.5), sw += wt;
          int d = int(px[0]) - c;
          if (d > 90) d -= 180;
          if (d < -90) d += 180;
          hc += d;
          dh.push_back(d * 2.0);
          ss.push_back(px[1] / 255.0);
          vv.push_back(px[2] / 255.0);
        }
      f.m.x = sx / sw, f.m.y = sy / sw;
      double hue = c * 2.0 + 2.0 * hc / area;
      f.m.hue = std::fmod(hue + 360.0, 360.0);
      blobs.push_back(f);
    }
    if (blobs.empty()) continue;
    auto pct = [](std::vector<double> v, double q) {
      std::sort(v.begin(), v.end());
      return v[std::size_t(std::clamp(q * double(v.size() - 1), 0.0, double(v.size() - 1)))];
    };
    const double h_lo = c * 2.0 + pct(dh, 0.02) - 6, h_hi = c * 2.0 + pct(dh, 0.98) + 6;
    // Keep clear of the neighbouring clusters.
    const double lim_lo = np > 1 ? c * 2.0 - circ(c - left) * 2.0 : c * 2.0 - 90;
    const double lim_hi = np > 1 ? c * 2.0 + circ(right - c) * 2.0 : c * 2.0 + 90;
    HsvRange r;
    r.h_lo = std::fmod(std::max(h_lo, lim_lo) + 360.0, 360.0);
    r.h_hi = std::fmod(std::min(h_hi, lim_hi) + 360.0, 360.0);
    r.s_lo = std::clamp(std::round((pct(ss, 0.05) - 0.2) * 100) / 100, o.min_saturation * 0.8, 1.0);
    r.s_hi = 1;
    r.v_lo = std::clamp(std::round((pct(vv, 0.05) - 0.35) * 100) / 100, 0.1, 1.0);
    r.v_hi = 1;
    r.h_lo = std::round(r.h_lo * 10) / 10;
    r.h_hi = std::round(r.h_hi * 10) / 10;
    for (auto& b : blobs) {
      b.range = r;
      found.push_back(b);
    }
  }
  if (found.empty())
    throw Error("suggest: saturated colours found, but no round blobs of " +
                std::to_string(o.min_area) + ".." + std::to_string(o.max_area) + " pixels");
  std::sort(found.begin(), found.end(), [](const Found& a, const Found& b) {
    return a.m.y != b.m.y ? a.m.y < b.m.y : a.m.x < b.m.x;
  });
  if (found.size() > 250)
    throw Error("suggest: " + std::to_string(found.size()) +
                " blobs found, more than a profile holds (250)");
  out.profile.frame_height = bgr.rows;
  for (std::size_t i = 0; i < found.size(); ++i) {
    MarkerSpec s;
    s.name = "marker" + std::to_string(i + 1);
    s.hsv = found[i].range;
    s.size = std::round(found[i].m.radius * 10) / 10;
    s.position = std::array<double, 2>{std::round(found[i].m.x / bgr.cols * 1000) / 1000,
                                       std::round(found[i].m.y / bgr.rows * 1000) / 1000};
    out.profile.markers.push_back(s);
    out.markers.push_back(found[i].m);
  }
  return out;
}

}  // namespace mimic
