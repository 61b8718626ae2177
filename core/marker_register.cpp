#include "core/marker_register.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <map>
#include <numbers>
#include <numeric>
#include <opencv2/imgproc.hpp>
#include <optional>

#include "base/error.hpp"
#include "base/numbers.hpp"

namespace mimic {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
// A track's colour and size come from its blobs at most this much less saturated than its most
// saturated one.
constexpr double kTrackSaturation = 0.15;
// Following blobs: px a degree of hue from a track's colour counts as.
constexpr double kHueCost = 1.0;
// A marker's blob keeps about its size from frame to frame (the following's size gate).
constexpr double kSizeGate = 2.5;

double wrap360(double h) {
  h = std::fmod(h, 360.0);
  return h < 0 ? h + 360.0 : h;
}
// Signed hue difference a - b in (-180, 180].
// The mean of hues (degrees) on the circle: the direction of the sum of their unit vectors,
// each weighted. degrees() is in (-180, 180]; wrap360 it for [0, 360).
struct HueMean {
  double c = 0, s = 0;
  void add(double hue, double w = 1) {
    const double a = hue * std::numbers::pi / 180;
    c += w * std::cos(a), s += w * std::sin(a);
  }
  double degrees() const { return std::atan2(s, c) * 180 / std::numbers::pi; }
};

double hue_diff(double a, double b) {
  double d = std::fmod(a - b, 360.0);
  if (d > 180) d -= 360;
  if (d <= -180) d += 360;
  return d;
}

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  const std::size_t m = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + std::ptrdiff_t(m), v.end());
  return v[m];
}
double quantile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[std::size_t(std::clamp(q * double(v.size() - 1), 0.0, double(v.size() - 1)))];
}

struct Blob {
  double x = 0, y = 0, r = 0;
  double hue = 0, sat = 0, val = 0;
  double h_lo = 0, h_hi = 0;  // hue spread of its pixels around `hue` (5th, 95th percentile)
  double sat_hi = 0;          // 90th percentile of its pixels' saturation
  int far = 0;                // its pixels more than kHueSpread from `hue`
  bool pale = false;
};

// Round blobs of one mask (cut at saturation `level`). A component that is not round is a marker
// touching something: first its saturated cores are looked for (the mask cut again at `level` +
// 0.1, up to 0.95: a marker on skin or cloth of a near hue, which is less saturated than the
// marker), then, when there is none, it is split once by its hue modes (two markers touching).
// A blob's median saturation this far below its most saturated tenth's is two things.
constexpr double kCoreGap = 0.2;
// A round blob whose pixels' hues spread wider than this (5th to 95th percentile, degrees), or
// with at least min_area of its pixels farther than this from its hue, is split by its hue modes
// when it has two or more (a marker's own spread is a few degrees).
// Its modes are looked for in finer bins than a non-round blob's (a marker beside another of a
// hue 13 degrees away, DEV 1091's head and neck, makes one 10-degree mode).
constexpr double kHueSpread = 15;
constexpr int kSpreadBin = 5;
constexpr double kSpreadReach = 7;
constexpr double kPatch = 4;
void find_blobs(const cv::Mat& hsv, const cv::Mat& mask, bool pale, const RegisterOptions& o,
                std::vector<Blob>& out, double level) {
  cv::Mat labels, stats, cents;
  const int n = cv::connectedComponentsWithStats(mask, labels, stats, cents, 8, CV_32S);
  auto measure = [&](const cv::Rect& box, auto&& in) -> std::optional<Blob> {
    int area = 0;
    double sx = 0, sy = 0, sw = 0;
    HueMean hue;
    std::vector<double> hs, ss, vs;
    for (int y = box.y; y < box.y + box.height; ++y)
      for (int x = box.x; x < box.x + box.width; ++x) {
        if (!in(x, y)) continue;
        const cv::Vec3f p = hsv.at<cv::Vec3f>(y, x);
        const double w = std::max(1e-3, double(p[1]) * double(p[2]));
        ++area;
        sx += w * (x + 0.5), sy += w * (y + 0.5), sw += w;
        hue.add(double(p[0]), w);
        hs.push_back(p[0]), ss.push_back(p[1]), vs.push_back(p[2]);
      }
    if (area < o.min_area || area > o.max_area) return std::nullopt;
    const double r = 0.5 * std::max(box.width, box.height);
    if (area < o.min_roundness * std::numbers::pi * r * r) return std::nullopt;
    Blob b;
    b.x = sx / sw, b.y = sy / sw;
    b.r = std::sqrt(area / std::numbers::pi);
    b.hue = wrap360(hue.degrees());
    for (double& h : hs) h = hue_diff(h, b.hue), b.far += std::abs(h) > kHueSpread;
    b.h_lo = quantile(hs, 0.05), b.h_hi = quantile(hs, 0.95);
    b.sat = median(ss), b.val = median(vs);
    b.sat_hi = quantile(ss, 0.9);
    b.pale = pale;
    return b;
  };
  for (int k = 1; k < n; ++k) {
    const int area = stats.at<int>(k, cv::CC_STAT_AREA);
    if (area < o.min_area) continue;
    const cv::Rect box(stats.at<int>(k, cv::CC_STAT_LEFT), stats.at<int>(k, cv::CC_STAT_TOP),
                       stats.at<int>(k, cv::CC_STAT_WIDTH), stats.at<int>(k, cv::CC_STAT_HEIGHT));
    auto whole = measure(box, [&](int x, int y) { return labels.at<int>(y, x) == k; });
    // Its saturated cores (the mask cut at level + 0.1).
    auto cores = [&]() {
      std::vector<Blob> found;
      if (level + 0.1 > 0.95) return found;
      cv::Mat sat, core;
      cv::extractChannel(hsv(box), sat, 1);
      cv::bitwise_and(labels(box) == k, sat >= level + 0.1, core);
      find_blobs(hsv(box), core, false, o, found, level + 0.1);
      for (Blob& b : found) b.x += box.x, b.y += box.y;
      return found;
    };
    // Its hue modes: `bin`-degree bins, modes with enough pixels, the round parts of the pixels
    // within `reach` degrees of a mode (two markers touching, a marker on clutter of another hue).
    auto hue_parts = [&](int bin, double reach) {
      std::vector<Blob> found;
      const int nb = 360 / bin;
      std::vector<double> hist(std::size_t(nb), 0);
      for (int y = box.y; y < box.y + box.height; ++y)
        for (int x = box.x; x < box.x + box.width; ++x)
          if (labels.at<int>(y, x) == k)
            hist[std::size_t(int(hsv.at<cv::Vec3f>(y, x)[0] / bin) % nb)] += 1;
      for (int b = 0; b < nb; ++b) {
        const double v = hist[std::size_t(b)];
        if (v < o.min_area || v < hist[std::size_t((b + nb - 1) % nb)] ||
            v <= hist[std::size_t((b + 1) % nb)])
          continue;
        const double centre = (b + 0.5) * bin;
        cv::Mat sub = cv::Mat::zeros(box.size(), CV_8U);
        for (int y = box.y; y < box.y + box.height; ++y)
          for (int x = box.x; x < box.x + box.width; ++x)
            if (labels.at<int>(y, x) == k &&
                std::abs(hue_diff(hsv.at<cv::Vec3f>(y, x)[0], centre)) <= reach)
              sub.at<uchar>(y - box.y, x - box.x) = 255;
        cv::Mat l2, s2, c2;
        const int n2 = cv::connectedComponentsWithStats(sub, l2, s2, c2, 8, CV_32S);
        for (int j = 1; j < n2; ++j) {
          const cv::Rect bb(box.x + s2.at<int>(j, cv::CC_STAT_LEFT),
                            box.y + s2.at<int>(j, cv::CC_STAT_TOP),
                            s2.at<int>(j, cv::CC_STAT_WIDTH), s2.at<int>(j, cv::CC_STAT_HEIGHT));
          auto part =
              measure(bb, [&](int x, int y) { return l2.at<int>(y - box.y, x - box.x) == j; });
          if (part) found.push_back(*part);
        }
      }
      return found;
    };
    if (whole) {
      // Round, but mostly less saturated than its most saturated tenth: a marker and the hand
      // beside it (DEV s03's wrists in a two-hand wave: the blob took the skin's hue, so the right
      // wrist's blob looked like the left one's). Its core when that is one blob of at least a
      // third of its area (clutter's speckle falls apart into specks instead).
      if (!pale && whole->sat_hi - whole->sat > kCoreGap) {
        const std::vector<Blob> c = cores();
        if (c.size() == 1 && c[0].r >= 0.55 * whole->r) {
          out.push_back(c[0]);
          continue;
        }
      }
      // Round, but of many hues, one large patch and small things: a marker that is one
      // component with a large patch of clutter of another hue (DEV s09 seed 1091 in clutter: the
      // head and neck on a tilted ochre rectangle, taken whole as one round blob, so the head was
      // never followed). Its hue modes, when the largest is kPatch times the next one's radius
      // (not a marker and the skin beside it, whose parts are of a size). A marker on a far larger
      // patch is too few of its pixels to widen the spread (DEV s03 seed 1032 in clutter: its
      // left wrist, 63 px, one component with a green rectangle of 8,900 px, 0.7 % of it, so the
      // wrist was never followed and the left arm was named shifted along the chain, 8 of 13):
      // so also when a marker's worth of pixels (min_area) lie far from the blob's hue.
      const bool far_part = whole->far >= o.min_area;
      if (!pale && (whole->h_hi - whole->h_lo > kHueSpread || far_part)) {
        std::vector<Blob> parts = hue_parts(kSpreadBin, kSpreadReach);
        std::sort(parts.begin(), parts.end(),
                  [](const Blob& a, const Blob& b) { return a.r > b.r; });
        if (parts.size() >= 2 && parts[0].r >= kPatch * parts[1].r) {
          out.insert(out.end(), parts.begin(), parts.end());
          continue;
        }
      }
      out.push_back(*whole);
      continue;
    }
    if (pale || area > 8 * o.max_area) continue;
    if (const std::vector<Blob> c = cores(); !c.empty()) {
      out.insert(out.end(), c.begin(), c.end());
      continue;
    }
    if (const std::vector<Blob> c = hue_parts(10, 9); !c.empty())
      out.insert(out.end(), c.begin(), c.end());
  }
}

// The camera's shift (bumps of any size, shake) from the still blobs. A shift moves every still
// blob by the same offset, so the offsets between like blobs (one colour, one size) of two frames
// pile up at the camera's shift while the figure's markers spread theirs. Phase correlation of the
// whole image is no good here: a pixel and more off on noise, lighting drift and the figure's
// motion, and tens of pixels off on stripes (a period's alias) or when the figure dominates a
// plain room.
bool alike(const Blob& a, const Blob& b) {
  return a.pale == b.pale && std::abs(hue_diff(a.hue, b.hue)) < 8 && std::abs(a.r - b.r) < 1.5;
}
// The densest offset from `ref`'s blobs to `now`'s: a 1-px grid, each cell counting its 3x3
// neighbourhood.
cv::Point2d densest_offset(const std::vector<Blob>& ref, const std::vector<Blob>& now) {
  std::map<std::pair<long, long>, int> cells;
  for (const Blob& b : now)
    for (const Blob& a : ref)
      if (alike(a, b)) ++cells[{std::lround(b.x - a.x), std::lround(b.y - a.y)}];
  cv::Point2d best_at(0, 0);
  int best = 0;
  for (const auto& [c, n] : cells) {
    int k = 0;
    for (long dy = -1; dy <= 1; ++dy)
      for (long dx = -1; dx <= 1; ++dx)
        if (auto it = cells.find({c.first + dx, c.second + dy}); it != cells.end()) k += it->second;
    if (k > best) best = k, best_at = {double(c.first), double(c.second)};
  }
  return best_at;
}
// How many of `now`'s blobs the shift `sh` puts within `tol` px of a like blob of `ref`, and
// (`mean`) their mean offset.
int shift_support(const std::vector<Blob>& ref, const std::vector<Blob>& now, cv::Point2d sh,
                  double tol, cv::Point2d* mean = nullptr) {
  int k = 0;
  cv::Point2d sum(0, 0);
  for (const Blob& b : now) {
    double bd = tol;
    cv::Point2d off;
    for (const Blob& a : ref) {
      if (!alike(a, b)) continue;
      const double e = std::hypot(b.x - sh.x - a.x, b.y - sh.y - a.y);
      if (e < bd) bd = e, off = {b.x - a.x, b.y - a.y};
    }
    if (bd < tol) ++k, sum += off;
  }
  if (mean && k) *mean = sum / double(k);
  return k;
}
// How unlike frame `now` is to frame `first` moved by `sh` (rounded to a pixel): the mean of the
// grey levels' absolute differences, each cut at 24 (what the figure, noise and lighting add),
// on a 4-px grid of the pixels both frames see. The room is most of the frame, so the camera's
// shift makes the frames less unlike than no shift; a layer of specks moving alone (noise) or the
// figure moving as a whole does not.
double unlike(const cv::Mat& first, const cv::Mat& now, cv::Point2d sh) {
  const int dx = int(std::lround(sh.x)), dy = int(std::lround(sh.y));
  double sum = 0;
  long n = 0;
  for (int y = std::max(0, dy); y < std::min(now.rows, first.rows + dy); y += 4) {
    const uchar* a = first.ptr<uchar>(y - dy);
    const uchar* b = now.ptr<uchar>(y);
    for (int x = std::max(0, dx); x < std::min(now.cols, first.cols + dx); x += 4)
      sum += std::min(24.0, std::fabs(double(b[x]) - double(a[x - dx]))), ++n;
  }
  return n ? sum / double(n) : kInf;
}

// Per frame, the shift against the first frame. The camera is taken to have kept still since the
// previous frame unless the blobs say otherwise:
//  - against the first frame (no drift): a candidate (the densest offset against the first frame,
//    or the previous shift plus the densest offset against the previous frame) that puts more
//    blobs on like blobs of the first frame than the figure has markers (`figure`; so the figure
//    moving as a whole cannot pass for the camera) and clearly more than the previous shift
//    does; the shift taken (also the previous one) is refined to the mean offset of those blobs;
//  - failing that (a plain room, the figure's markers the only blobs), a jump: the densest offset
//    against the previous frame, when it is longer than the blob tracks can follow (20 px) and
//    moves at least half the figure's markers alike (a jump moves everything; the chance
//    coincidences of noise specks and of the figure's own colours do not reach that), clearly more
//    blobs than no motion does. A plain room's shake (a few px) is left in:
//    the tracks follow it, and it cannot be told from the figure's own motion there;
// and in both cases the room must agree (`unlike`).
std::vector<cv::Point2d> camera_shifts(const std::vector<std::vector<Blob>>& blobs,
                                       const std::vector<cv::Mat>& grey, std::size_t figure) {
  const std::size_t T = blobs.size();
  std::vector<cv::Point2d> cam(T, cv::Point2d(0, 0));
  constexpr double kTol = 1.0, kFigure = 3.0, kJump = 20;
  const int still_bar = std::max(3, int(figure) + 1), jump_bar = std::max(3, int(figure + 1) / 2);
  auto clearly_more = [](int k, int than) { return k > than + std::max(2, than / 2); };
  // Only blobs that persist: a like blob within 6 px in the frame before or after (a still thing
  // under shake, a marker), not a speck of camera noise, which comes and goes.
  std::vector<std::vector<Blob>> kept(T);
  for (std::size_t t = 0; t < T; ++t)
    for (const Blob& b : blobs[t]) {
      bool persists = T == 1;
      for (std::size_t u : {t - 1, t + 1}) {
        if (u >= T) continue;  // t - 1 wraps for t == 0
        for (const Blob& c : blobs[u])
          if (alike(b, c) && std::hypot(b.x - c.x, b.y - c.y) < 6) persists = true;
      }
      if (persists) kept[t].push_back(b);
    }
  for (std::size_t t = 1; t < T; ++t) {
    const auto &first = kept[0], &prev = kept[t - 1], &now = kept[t];
    const cv::Point2d still = cam[t - 1], step = densest_offset(prev, now);
    const cv::Point2d cands[] = {still, still + step, densest_offset(first, now)};
    int s0[3];
    for (int i = 0; i < 3; ++i) s0[i] = shift_support(first, now, cands[i], kTol);
    const double u_still = unlike(grey[0], grey[t], still);
    auto room_agrees = [&](cv::Point2d c) { return unlike(grey[0], grey[t], c) < u_still; };
    int pick = 0;
    for (int i = 1; i < 3; ++i)
      if (clearly_more(s0[i], s0[0]) && s0[i] > s0[pick] && room_agrees(cands[i])) pick = i;
    cam[t] = still;
    if (s0[pick] >= still_bar) {
      cv::Point2d m = cands[pick];
      shift_support(first, now, cands[pick], kTol, &m);
      shift_support(first, now, m, kTol, &m);
      cam[t] = m;
    } else if (std::hypot(step.x, step.y) > kJump) {
      // The figure moves on between the frames: matched within kFigure px.
      const int k = shift_support(prev, now, step, kFigure);
      if (k >= jump_bar && clearly_more(k, shift_support(prev, now, {0, 0}, kFigure)) &&
          room_agrees(still + step)) {
        cv::Point2d m = step;
        shift_support(prev, now, step, kFigure, &m);
        cam[t] = still + m;
      }
    }
  }
  return cam;
}

struct Obs {
  bool seen = false;
  Blob b;
  double sx = 0, sy = 0;  // camera motion taken out
};

struct Track {
  std::vector<Obs> obs;  // one per frame
  std::size_t last = 0, count = 0;
  double vx = 0, vy = 0;  // stabilised velocity, px/frame
  HueMean hues;           // of its blobs
  double hue() const { return hues.degrees(); }
};

// "l_elbow" -> {+1, "elbow"}, "right_hand" -> {-1, "hand"}, "hip" -> {0, "hip"}.
std::pair<int, std::string> side_of(const std::string& name) {
  std::string n;
  for (char c : name) n += char(std::tolower(static_cast<unsigned char>(c)));
  const std::pair<const char*, int> prefixes[] = {{"left_", 1},  {"right_", -1}, {"left", 1},
                                                  {"right", -1}, {"l_", 1},      {"r_", -1}};
  for (const auto& [p, s] : prefixes)
    if (n.size() > std::strlen(p) && n.compare(0, std::strlen(p), p) == 0)
      return {s, n.substr(std::strlen(p))};
  const std::pair<const char*, int> suffixes[] = {
      {"_left", 1}, {"_right", -1}, {"_l", 1}, {"_r", -1}};
  for (const auto& [p, s] : suffixes)
    if (n.size() > std::strlen(p) && n.compare(n.size() - std::strlen(p), std::strlen(p), p) == 0)
      return {s, n.substr(0, n.size() - std::strlen(p))};
  return {0, n};
}

// The camera's motion left over after `camera_shifts`, per frame (see register_markers): the
// median offset of the lasting tracks (seen in at least `min_presence` of the clip) from their own
// median positions, when at least kRoomTracks of them (and more than twice the figure's markers)
// are seen in the frame; then once more over those of them that are still after that
// (motion under kRoomStill still_motions; again at least that many). Zero where there are fewer:
// in a plain room the figure's markers would be the majority and its motion taken for the
// camera's. Every track's stabilised positions are corrected in place.
constexpr std::size_t kRoomTracks = 8;
constexpr double kRoomStill = 1.5;
std::vector<cv::Point2d> room_residual(std::vector<Track>& tracks, std::size_t T,
                                       std::size_t figure, const RegisterOptions& o) {
  std::vector<cv::Point2d> total(T, cv::Point2d(0, 0));
  if (T < 3) return total;
  const std::size_t need = std::max(kRoomTracks, 2 * figure + 1);
  std::vector<std::size_t> room;
  for (std::size_t i = 0; i < tracks.size(); ++i)
    if (double(tracks[i].count) >= o.min_presence * double(T)) room.push_back(i);
  auto centre = [&](const Track& tr) {
    std::vector<double> xs, ys;
    for (const Obs& ob : tr.obs)
      if (ob.seen) xs.push_back(ob.sx), ys.push_back(ob.sy);
    return cv::Point2d(median(xs), median(ys));
  };
  for (int pass = 0; pass < 2 && room.size() >= need; ++pass) {
    std::vector<cv::Point2d> c(room.size());
    for (std::size_t k = 0; k < room.size(); ++k) c[k] = centre(tracks[room[k]]);
    std::vector<cv::Point2d> res(T, cv::Point2d(0, 0));
    for (std::size_t t = 0; t < T; ++t) {
      std::vector<double> dx, dy;
      for (std::size_t k = 0; k < room.size(); ++k) {
        const Obs& ob = tracks[room[k]].obs[t];
        if (ob.seen) dx.push_back(ob.sx - c[k].x), dy.push_back(ob.sy - c[k].y);
      }
      if (dx.size() >= need) res[t] = {median(dx), median(dy)};
    }
    for (Track& tr : tracks)
      for (std::size_t t = 0; t < T; ++t)
        if (tr.obs[t].seen) tr.obs[t].sx -= res[t].x, tr.obs[t].sy -= res[t].y;
    for (std::size_t t = 0; t < T; ++t) total[t] += res[t];
    // The still ones for the second pass.
    std::vector<std::size_t> still;
    for (std::size_t i : room) {
      const cv::Point2d m = centre(tracks[i]);
      std::vector<double> dev;
      for (const Obs& ob : tracks[i].obs)
        if (ob.seen) dev.push_back(std::hypot(ob.sx - m.x, ob.sy - m.y));
      if (quantile(dev, 0.9) < kRoomStill * o.still_motion) still.push_back(i);
    }
    room = std::move(still);
  }
  return total;
}

}  // namespace

Registration register_markers(const std::vector<cv::Mat>& frames, const Layout* layout,
                              std::size_t count, const RegisterOptions& o, const RestPose& rest) {
  if (frames.empty()) throw Error("registration: the clip has no frame");
  if (layout && !rest.empty() && rest.size() != layout->size())
    throw Error("registration: the rest pose has " + std::to_string(rest.size()) +
                " points for the layout's " + std::to_string(layout->size()) + " markers");
  const cv::Size size = frames.front().size();
  for (std::size_t t = 0; t < frames.size(); ++t)
    if (frames[t].type() != CV_8UC3 || frames[t].size() != size)
      throw Error("registration: frame " + std::to_string(t) +
                  " is not an 8-bit BGR image of the first frame's size");
  const std::size_t T = frames.size();

  // Blobs of every frame, and the camera's motion.
  std::vector<std::vector<Blob>> blobs(T);
  std::vector<cv::Mat> grey(T);
  const bool pale_on = o.pale_value > 0 && o.pale_value < 1;
  for (std::size_t t = 0; t < T; ++t) {
    cv::Mat f, hsv;
    frames[t].convertTo(f, CV_32F, 1.0 / 255);
    cv::cvtColor(f, hsv, cv::COLOR_BGR2HSV);
    cv::cvtColor(frames[t], grey[t], cv::COLOR_BGR2GRAY);
    cv::Mat sat, pale;
    cv::inRange(hsv, cv::Scalar(0, o.min_saturation, o.min_value), cv::Scalar(361, 1.01, 1.01),
                sat);
    find_blobs(hsv, sat, false, o, blobs[t], o.min_saturation);
    if (pale_on) {
      cv::inRange(hsv, cv::Scalar(0, o.pale_saturation, o.pale_value),
                  cv::Scalar(361, o.min_saturation, 1.01), pale);
      pale &= ~sat;
      find_blobs(hsv, pale, true, o, blobs[t], o.pale_saturation);
    }
  }
  const std::size_t figure_of = layout ? layout->size() : count;
  std::vector<cv::Point2d> cam = camera_shifts(blobs, grey, figure_of);

  // Follow the blobs: nearest compatible blob to each track's prediction, closest pairs first.
  std::vector<Track> tracks;
  for (std::size_t t = 0; t < T; ++t) {
    struct Pair {
      double d;
      std::size_t tr, b;
    };
    std::vector<Pair> pairs;
    const auto& bs = blobs[t];
    for (std::size_t i = 0; i < tracks.size(); ++i) {
      const Track& tr = tracks[i];
      const std::size_t gap = t - tr.last;
      if (gap > 30) continue;
      const Obs& l = tr.obs[tr.last];
      const double px = l.sx + tr.vx * double(gap), py = l.sy + tr.vy * double(gap);
      const double gate = std::min(90.0, 20 + 3 * l.b.r + 12.0 * double(gap));
      for (std::size_t j = 0; j < bs.size(); ++j) {
        const Blob& b = bs[j];
        if (b.pale != l.b.pale) continue;
        // One marker's hue changes little from frame to frame; 8 degrees keeps two markers 10-15
        // degrees apart from taking each other's blobs where they pass (DEV s07's wrists in a
        // golf swing were followed as one, so both got the mean hue and windows that missed them).
        if (std::abs(hue_diff(b.hue, l.b.hue)) > (b.pale ? 30 : 8)) continue;
        // Nor does its size change much: a blob kSizeGate times larger or smaller than the track's
        // last is another thing (DEV s03 seed 1035 with every condition: the right elbow, 127
        // degrees, beside a still green rectangle, 120, whose blobs are 3 times its radius; the
        // elbow's and the rectangle's tracks took each other's blobs, so the elbow had no track
        // of its own and was named from the left elbow's).
        if (std::max(b.r, l.b.r) > kSizeGate * std::min(b.r, l.b.r)) continue;
        const double d = std::hypot(b.x - cam[t].x - px, b.y - cam[t].y - py);
        // Closest first, a degree of hue away from the track's own colour counting as a pixel:
        // where two markers of near hues are together (DEV s07's wrists on a golf club, 12
        // degrees apart, under camera noise) the blobs go to the tracks of their colour.
        if (d <= gate) pairs.push_back({d + kHueCost * std::abs(hue_diff(b.hue, tr.hue())), i, j});
      }
    }
    std::sort(pairs.begin(), pairs.end(), [](const Pair& a, const Pair& b) { return a.d < b.d; });
    std::vector<char> tr_used(tracks.size(), 0), b_used(bs.size(), 0);
    auto put = [&](Track& tr, const Blob& b) {
      Obs& ob = tr.obs[t];
      ob.seen = true, ob.b = b, ob.sx = b.x - cam[t].x, ob.sy = b.y - cam[t].y;
      tr.hues.add(b.hue);
      if (tr.count) {
        const Obs& l = tr.obs[tr.last];
        const double g = double(t - tr.last);
        const double vx = (ob.sx - l.sx) / g, vy = (ob.sy - l.sy) / g;
        tr.vx = tr.count > 1 ? 0.5 * (tr.vx + vx) : vx;
        tr.vy = tr.count > 1 ? 0.5 * (tr.vy + vy) : vy;
      }
      tr.last = t;
      ++tr.count;
    };
    for (const Pair& p : pairs) {
      if (tr_used[p.tr] || b_used[p.b]) continue;
      tr_used[p.tr] = b_used[p.b] = 1;
      put(tracks[p.tr], bs[p.b]);
    }
    for (std::size_t j = 0; j < bs.size(); ++j)
      if (!b_used[j]) {
        Track tr;
        tr.obs.resize(T);
        put(tr, bs[j]);
        tracks.push_back(std::move(tr));
      }
    if (tracks.size() > 5000)
      throw Error(
          "registration: more than 5000 colour blobs followed; is the clip a video of "
          "markers? (raise --min-area or --min-saturation)");
  }

  // The room's rest: what is left of the camera's motion. The shift found above from like blobs
  // is a pixel or a few off under shake, noise and blur (DEV s01 seed 1012 with every condition:
  // 2 px on average, 6 px at worst), so every still thing of the room seemed to move by 2-5 px,
  // as much as a standing figure's ankles, and a patch of speckle in the markers' hues (still,
  // perfectly rigid) was named as the figure (DEV s01 1012, s05 1053, s09 1092: 0 of 13). Where
  // the room has many lasting blobs, far more than the figure has markers, the still ones are
  // most of them: per frame, the median of the lasting tracks' offsets from their own median
  // positions is the camera's motion left over, taken out of every track; then again from the
  // tracks that are still after that (kRoomStill).
  const std::vector<cv::Point2d> rest_of_camera = room_residual(tracks, T, figure_of, o);
  // (against the first frame, as `cam` is)
  for (std::size_t t = 0; t < T; ++t) cam[t] += rest_of_camera[t] - rest_of_camera[0];

  // What each track is.
  Registration out;
  out.frames = T;
  out.camera = cam;
  std::vector<std::size_t> idx;  // tracks considered
  for (std::size_t i = 0; i < tracks.size(); ++i) {
    const Track& tr = tracks[i];
    ClipTrack c;
    c.presence = double(tr.count) / double(T);
    if (c.presence < o.min_presence) continue;
    std::vector<double> xs, ys, ss;
    bool first = true;
    for (std::size_t t = 0; t < T; ++t) {
      const Obs& ob = tr.obs[t];
      if (!ob.seen) continue;
      if (first) c.first = t, c.x0 = ob.b.x, c.y0 = ob.b.y, first = false;
      xs.push_back(ob.sx), ys.push_back(ob.sy), ss.push_back(ob.b.sat);
    }
    const double mx = median(xs), my = median(ys);
    std::vector<double> dev;
    for (std::size_t k = 0; k < xs.size(); ++k) dev.push_back(std::hypot(xs[k] - mx, ys[k] - my));
    c.motion = quantile(dev, 0.9);
    // Its colour and size from the frames it is seen at its most saturated: a marker's blob that
    // took in something of a near hue and less saturated beside it (the hand by a wrist: DEV s03's
    // two-hand wave, where the wrist's blob was mostly skin, hue 36 degrees for the marker's 46,
    // in 39 of the 44 frames it was seen in) is the marker in the others.
    const double s_top = *std::max_element(ss.begin(), ss.end()) - kTrackSaturation;
    std::vector<double> ts, vs, rs;
    HueMean hue;
    for (const Obs& ob : tr.obs) {
      if (!ob.seen || ob.b.sat < s_top) continue;
      ts.push_back(ob.b.sat), vs.push_back(ob.b.val), rs.push_back(ob.b.r);
      hue.add(ob.b.hue);
    }
    c.hue = wrap360(hue.degrees());
    c.saturation = median(ts), c.value = median(vs), c.radius = median(rs);
    c.pale = tr.obs[c.first].b.pale;
    out.tracks.push_back(c);
    idx.push_back(i);
  }
  const std::size_t m = out.tracks.size();
  if (m == 0)
    throw Error("registration: no colour blob was seen in " +
                std::to_string(int(std::round(o.min_presence * 100))) +
                " % of the clip's frames (saturation >= " + general_text(o.min_saturation) +
                ", area " + std::to_string(o.min_area) + ".." + std::to_string(o.max_area) +
                " px)");
  const bool clip_moves = T > 1 && std::any_of(out.tracks.begin(), out.tracks.end(),
                                               [&](auto& c) { return c.motion >= o.still_motion; });
  auto moving = [&](std::size_t i) {
    return !clip_moves || out.tracks[i].motion >= o.still_motion;
  };

  // Distances between every two tracks over the frames both were seen in, and (with a rest pose)
  // the mean unit vector from one to the other (shorter than 1 when the direction changes).
  const bool with_rest = layout && !rest.empty();
  std::vector<double> dmean(m * m, 0), drel(m * m, kInf);
  std::vector<cv::Point2d> dir(with_rest ? m * m : 0, cv::Point2d(0, 0));
  for (std::size_t a = 0; a < m; ++a)
    for (std::size_t b = a + 1; b < m; ++b) {
      double s = 0, s2 = 0;
      cv::Point2d u(0, 0);
      int n = 0;
      for (std::size_t t = 0; t < T; ++t) {
        const Obs& oa = tracks[idx[a]].obs[t];
        const Obs& ob = tracks[idx[b]].obs[t];
        if (!oa.seen || !ob.seen) continue;
        const double d = std::hypot(oa.b.x - ob.b.x, oa.b.y - ob.b.y);
        s += d, s2 += d * d, ++n;
        if (with_rest && d > 0) u += cv::Point2d(ob.b.x - oa.b.x, ob.b.y - oa.b.y) / d;
      }
      if (n == 0) continue;
      const double mean = s / n, sd = std::sqrt(std::max(0.0, s2 / n - mean * mean));
      dmean[a * m + b] = dmean[b * m + a] = mean;
      if (with_rest) dir[a * m + b] = u / n, dir[b * m + a] = -u / n;
      if (std::size_t(n) >= std::min<std::size_t>(5, T))
        drel[a * m + b] = drel[b * m + a] = sd / std::max(mean, 1.0);
    }
  std::vector<double> radii;
  for (std::size_t a = 0; a < m; ++a)
    if (moving(a) && !out.tracks[a].pale) radii.push_back(out.tracks[a].radius);
  // The figure's scale, what a bone's length is measured in: six marker radii (markers are sized
  // to the figure; the median over the moving blobs).
  const double rmed = radii.empty() ? 4.0 : median(radii);
  const double scale = 6 * rmed;

  auto node_cost = [&](std::size_t i) {
    const ClipTrack& c = out.tracks[i];
    double cost = (1 - c.presence);
    if (!moving(i)) cost += 2.0;
    if (c.pale) cost += 1.0;
    cost += 1.5 * std::max(0.0, std::abs(std::log(c.radius / rmed)) - 0.4);
    return cost;
  };
  // A bone joins neighbours (short, in units of the figure's scale) rigidly (their distance
  // changes little through the clip).
  auto bone_cost = [&](std::size_t a, std::size_t b) {
    const double rel = drel[a * m + b];
    if (!std::isfinite(rel)) return 4.0;
    return dmean[a * m + b] / scale + 3 * std::min(rel, 0.5);
  };

  std::vector<std::size_t> chosen;  // track per kept marker, in profile order
  std::vector<std::string> names;
  std::vector<Bone> bones;
  if (layout) {
    const std::size_t n = layout->size();
    std::vector<std::vector<std::size_t>> adj(n);
    for (const Bone& b : layout->bones()) adj[b.a].push_back(b.b), adj[b.b].push_back(b.a);
    // Order: breadth first from the best-connected marker of each connected part; parent[k] is
    // the marker k was reached from (a spanning forest of the bones).
    std::vector<std::size_t> order;
    const std::size_t none = n;
    std::vector<std::size_t> parent(n, none);
    std::vector<char> placed(n, 0);
    while (order.size() < n) {
      std::size_t root = n;
      for (std::size_t k = 0; k < n; ++k)
        if (!placed[k] && (root == n || adj[k].size() > adj[root].size())) root = k;
      std::vector<std::size_t> q{root};
      placed[root] = 1;
      for (std::size_t h = 0; h < q.size(); ++h) {
        order.push_back(q[h]);
        for (std::size_t nb : adj[q[h]])
          if (!placed[nb]) placed[nb] = 1, parent[nb] = q[h], q.push_back(nb);
      }
    }
    std::vector<std::size_t> pos(n);
    for (std::size_t k = 0; k < n; ++k) pos[order[k]] = k;
    std::vector<std::vector<std::size_t>> children(n);
    for (std::size_t k = 0; k < n; ++k)
      if (parent[k] != none) children[parent[k]].push_back(k);
    // Twins (l_x, r_x): the left one at larger x when the figure faces the camera.
    std::vector<std::pair<std::size_t, std::size_t>> twins;  // (left, right)
    for (std::size_t a = 0; a < n; ++a)
      for (std::size_t b = 0; b < n; ++b) {
        const auto sa = side_of(layout->names()[a]), sb = side_of(layout->names()[b]);
        if (sa.first == 1 && sb.first == -1 && sa.second == sb.second) twins.push_back({a, b});
      }
    // Middles: a marker of neither side joined by bones to both twins (the neck to the shoulders,
    // the hip to the knees) lies between them, the mirror image of itself.
    struct Middle {
      std::size_t c, l, r;
    };
    std::vector<Middle> middles;
    auto joined = [&](std::size_t a, std::size_t b) {
      return std::find(adj[a].begin(), adj[a].end(), b) != adj[a].end();
    };
    for (const auto& [l, r] : twins)
      for (std::size_t c = 0; c < n; ++c)
        if (side_of(layout->names()[c]).first == 0 && joined(c, l) && joined(c, r))
          middles.push_back({c, l, r});
    // Twin bones (l_shoulder-l_elbow and r_shoulder-r_elbow; neck-l_shoulder and
    // neck-r_shoulder): the figure's two sides are mirror images, so their bones are of about one
    // length in the clip (a limb pointing at the camera is shorter in the image, hence the
    // tolerance). A naming that takes a blob near the hip for a knee and the knee for its ankle
    // (DEV s09 seed 1092 with every condition: thighs 16 and 62 px) has one short thigh.
    struct BonePair {
      std::size_t a, b, c, d;  // bone a-b and its mirror image c-d
    };
    std::vector<BonePair> bone_pairs;
    {
      auto mirror = [&](std::size_t k) -> std::size_t {
        for (const auto& [l, r] : twins)
          if (l == k)
            return r;
          else if (r == k)
            return l;
        return k;
      };
      const auto& lb = layout->bones();
      for (std::size_t e = 0; e < lb.size(); ++e) {
        const std::size_t c = mirror(lb[e].a), d = mirror(lb[e].b);
        for (std::size_t f = e + 1; f < lb.size(); ++f)
          if ((lb[f].a == c && lb[f].b == d) || (lb[f].a == d && lb[f].b == c))
            bone_pairs.push_back({lb[e].a, lb[e].b, c, d});
      }
    }
    constexpr double kTwinBone = 1.0, kTwinBoneTol = 0.405;  // log(1.5)
    // A suit's markers are told apart by colour: two named markers of one kind (saturated or
    // pale) within kShareHue of each other cost kShare, unless they are twins (l_knee and
    // r_knee may be of one colour: the side tells them apart). A blob of clutter in a named
    // marker's colour taken for another marker (DEV s07 seed 1073 in clutter: the hip on a blob
    // of the left ankle's hue; s09 seed 1092 with every condition: the hip on one of the knees'
    // hue) is a second marker of that colour, where the marker's own blob is of a colour no
    // other marker has.
    constexpr double kShare = 1.0, kShareHue = 8.0;
    std::vector<char> may_share(n * n, 0);
    for (const auto& [l, r] : twins) may_share[l * n + r] = may_share[r * n + l] = 1;
    auto shares = [&](std::size_t i, std::size_t j) {
      const ClipTrack &a = out.tracks[i], &b = out.tracks[j];
      return a.pale == b.pale && std::abs(hue_diff(a.hue, b.hue)) <= kShareHue;
    };
    // kTwin: twins at one height; with a rest pose, which tells left from right itself, half as
    // much (an arm raised alone, DEV s09's throw, is no mirror image).
    constexpr double kMiss = 2.0, kBoneMiss = 4.0, kSide = 0.3;
    const double kTwin = with_rest ? 0.25 : 0.5;
    // The rest pose's weights (chosen on the development takes): per bone's direction, per
    // marker's miss of the fitted rest pose, the miss's cap, the figure's largest tilt.
    constexpr double kDirection = 1.0, kFit = 1.0, kFitCap = 1.0;
    constexpr double kMaxTilt = 20 * std::numbers::pi / 180;
    constexpr int kRefits = 2;
    std::vector<double> medx(m, 0);
    for (std::size_t i = 0; i < m; ++i) {
      std::vector<double> xs;
      for (const Obs& ob : tracks[idx[i]].obs)
        if (ob.seen) xs.push_back(ob.b.x);
      medx[i] = median(xs);
    }
    // The rest pose (when the layout has one): each bone's direction on the figure at rest, and
    // where every marker sits. Facing the camera the rest pose is as given; seen from behind
    // (--mirror), mirrored.
    const double flip = o.facing_camera ? 1.0 : -1.0;
    std::vector<cv::Point2d> rest_at(with_rest ? n : 0), rdir(with_rest ? n * n : 0);
    std::vector<cv::Point2d> med_at(with_rest ? m : 0);
    double rest_rms = 1;
    if (with_rest) {
      cv::Point2d c(0, 0);
      for (std::size_t k = 0; k < n; ++k)
        rest_at[k] = {flip * rest[k][0], rest[k][1]}, c += rest_at[k];
      c /= double(n);
      double ss = 0;
      for (const cv::Point2d& q : rest_at) ss += (q - c).dot(q - c);
      rest_rms = std::max(1e-9, std::sqrt(ss / double(n)));
      for (std::size_t a = 0; a < n; ++a)
        for (std::size_t b = 0; b < n; ++b) {
          const cv::Point2d d = rest_at[b] - rest_at[a];
          const double len = std::hypot(d.x, d.y);
          rdir[a * n + b] = len > 0 ? d / len : cv::Point2d(0, 0);
        }
      for (std::size_t i = 0; i < m; ++i) {
        std::vector<double> xs, ys;
        for (const Obs& ob : tracks[idx[i]].obs)
          if (ob.seen) xs.push_back(ob.sx), ys.push_back(ob.sy);
        med_at[i] = {median(xs), median(ys)};
      }
    }
    // A bone from marker a on track i to marker b on track j: rigid and short (bone_cost) and,
    // with a rest pose, pointing the way it points at rest (1 - cos of the angle between the
    // rest direction and the clip's mean direction; a limb that swings through the clip has a
    // short mean direction, so costs about 1 whichever way it points).
    auto edge = [&](std::size_t a, std::size_t i, std::size_t b, std::size_t j) {
      double c = bone_cost(i, j);
      if (with_rest) c += kDirection * (1 - dir[i * m + j].dot(rdir[a * n + b]));
      return c;
    };
    // The naming against the rest pose: a similarity (scale, position, a rotation of at most
    // kMaxTilt) fitted to the named tracks' median positions, refitted without the markers it
    // misses by more than kFitCap (a raised arm); a marker's miss is in units of the rest pose's
    // size.
    struct Similarity {
      bool ok = false;
      cv::Point2d pc, qc;
      double sc = 0, ct = 1, st = 0;
    };
    auto miss_of = [&](const Similarity& f, std::size_t k, cv::Point2d at) {
      if (!f.ok) return kFitCap;
      const cv::Point2d Q = rest_at[k] - f.qc;
      const cv::Point2d e =
          at - f.pc - f.sc * cv::Point2d(f.ct * Q.x - f.st * Q.y, f.st * Q.x + f.ct * Q.y);
      return std::min(kFitCap, std::hypot(e.x, e.y) / (f.sc * rest_rms));
    };
    auto fit_rest = [&](const std::vector<int>& assign) {
      Similarity f;
      std::vector<char> use(n, 0);
      for (std::size_t k = 0; k < n; ++k) use[k] = assign[k] >= 0;
      for (int pass = 0; pass < 2; ++pass) {
        Similarity g;
        double w = 0;
        for (std::size_t k = 0; k < n; ++k)
          if (use[k]) g.pc += med_at[std::size_t(assign[k])], g.qc += rest_at[k], w += 1;
        if (w < 3) break;
        g.pc /= w, g.qc /= w;
        double a = 0, b = 0, qq = 0;
        for (std::size_t k = 0; k < n; ++k) {
          if (!use[k]) continue;
          const cv::Point2d P = med_at[std::size_t(assign[k])] - g.pc, Q = rest_at[k] - g.qc;
          a += P.dot(Q), b += Q.x * P.y - Q.y * P.x, qq += Q.dot(Q);
        }
        const double th = std::clamp(std::atan2(b, a), -kMaxTilt, kMaxTilt);
        g.sc = (a * std::cos(th) + b * std::sin(th)) / std::max(qq, 1e-12);
        g.ct = std::cos(th), g.st = std::sin(th);
        g.ok = g.sc > 0;
        if (!g.ok) break;
        f = g;
        for (std::size_t k = 0; k < n; ++k)
          if (assign[k] >= 0) use[k] = miss_of(f, k, med_at[std::size_t(assign[k])]) < kFitCap;
      }
      return f;
    };
    auto rest_fit = [&](const std::vector<int>& assign) {
      const Similarity f = fit_rest(assign);
      double cost = 0;
      for (std::size_t k = 0; k < n; ++k)
        if (assign[k] >= 0) cost += miss_of(f, k, med_at[std::size_t(assign[k])]);
      return kFit * cost;
    };
    // Twins are mirror images: at about one height (the median over the clip of their height
    // difference, in units of the figure's scale).
    std::vector<double> twin_dy(m * m, 0);
    if (!twins.empty())
      for (std::size_t a = 0; a < m; ++a)
        for (std::size_t b = a + 1; b < m; ++b) {
          std::vector<double> dy;
          for (std::size_t t = 0; t < T; ++t) {
            const Obs& oa = tracks[idx[a]].obs[t];
            const Obs& ob = tracks[idx[b]].obs[t];
            if (oa.seen && ob.seen) dy.push_back(std::abs(oa.b.y - ob.b.y));
          }
          twin_dy[a * m + b] = twin_dy[b * m + a] =
              dy.empty() ? 3.0 : std::min(3.0, median(dy) / scale);
        }
    // A marker left without a track costs kMiss, and each of its bones kBoneMiss (more than a
    // long bone), so that leaving a marker out never pays for itself by dropping its bones.
    constexpr std::size_t kBranch = 6;
    std::vector<double> ncost(m);
    for (std::size_t i = 0; i < m; ++i) ncost[i] = node_cost(i);
    // Marker k on track j: ncost[j] + unary[k * m + j] (the miss of a fitted rest pose).
    std::vector<double> unary(n * m, 0);
    auto node = [&](std::size_t k, std::size_t j) { return ncost[j] + unary[k * m + j]; };

    // One exact search over which track each marker is (or none), given which tracks each marker
    // may take. Bound: the forest's dynamic programme without the one-track-per-marker rule
    // (sub[k][j]: the best of k's subtree with k on track j), which never overestimates.
    std::vector<int> best_assign(n, -1);
    double best_cost = kInf;
    auto search = [&](const std::vector<std::vector<char>>& allowed) {
      std::vector<std::vector<double>> sub(n, std::vector<double>(m, kInf));
      std::vector<double> sub_miss(n, 0), free_best(n, 0);
      std::vector<std::vector<double>> child_best(n, std::vector<double>(m, kInf));
      for (std::size_t q = n; q-- > 0;) {
        const std::size_t k = order[q];
        sub_miss[k] = kMiss;
        for (std::size_t c : children[k]) sub_miss[k] += kBoneMiss + free_best[c];
        free_best[k] = sub_miss[k];
        for (std::size_t j = 0; j < m; ++j) {
          if (!allowed[k][j]) continue;
          double v = node(k, j);
          for (std::size_t c : children[k]) v += child_best[c][j];
          sub[k][j] = v;
          free_best[k] = std::min(free_best[k], v);
        }
        // child_best[k][i]: the best of k's subtree with k's parent on track i (a root has none,
        // and its bone to the parent would index the rest directions with `none`).
        if (parent[k] == none) continue;
        for (std::size_t i = 0; i < m; ++i) {
          double v = kBoneMiss + sub_miss[k];
          for (std::size_t j = 0; j < m; ++j)
            if (j != i && std::isfinite(sub[k][j]))
              v = std::min(v, edge(parent[k], i, k, j) + sub[k][j]);
          child_best[k][i] = v;
        }
      }
      std::vector<int> cur(n, -1);
      std::vector<char> used(m, 0), done(n, 0);
      std::size_t visited = 0;
      // The bound of everything not yet placed: each unplaced marker whose parent is placed (or
      // that has none) stands for its whole subtree.
      auto bound = [&]() {
        double lb = 0;
        for (std::size_t k = 0; k < n; ++k) {
          if (done[k]) continue;
          const std::size_t p = parent[k];
          if (p == none)
            lb += free_best[k];
          else if (done[p] && cur[p] < 0)
            lb += kBoneMiss + free_best[k];
          else if (done[p])
            lb += child_best[k][std::size_t(cur[p])];
        }
        return lb;
      };
      auto rec = [&](auto&& self, std::size_t q, double acc) -> void {
        if (acc + bound() >= best_cost - 1e-12) return;
        if (++visited > o.max_search) {
          out.search_exhausted = true;
          return;
        }
        if (q == n) {
          best_cost = acc, best_assign = cur;
          return;
        }
        const std::size_t k = order[q];
        std::vector<std::pair<double, int>> cand;  // (what it adds, track; -1 = none)
        for (std::size_t j = 0; j < m; ++j) {
          if (used[j] || !allowed[k][j]) continue;
          double c = node(k, j);
          for (std::size_t nb : adj[k])
            if (done[nb]) c += cur[nb] >= 0 ? edge(nb, std::size_t(cur[nb]), k, j) : kBoneMiss;
          for (const auto& [l, r] : twins) {
            const std::size_t other = l == k ? r : r == k ? l : n;
            if (other == n || !done[other] || cur[other] < 0) continue;
            const auto jo = std::size_t(cur[other]);
            c += kTwin * twin_dy[j * m + jo];
            if (o.facing_camera && (l == k ? medx[j] < medx[jo] : medx[jo] < medx[j])) c += kSide;
          }
          for (std::size_t w = 0; w < n; ++w)
            if (done[w] && cur[w] >= 0 && !may_share[k * n + w] && shares(j, std::size_t(cur[w])))
              c += kShare;
          // Placing the last of a middle and its twins: the middle between them (facing the
          // camera, the right twin at smaller x).
          for (const Middle& md : middles) {
            if (k != md.c && k != md.l && k != md.r) continue;
            auto at = [&](std::size_t w) -> int {
              return w == k ? int(j) : done[w] && cur[w] >= 0 ? cur[w] : -1;
            };
            const int jc = at(md.c), jl = at(md.l), jr = at(md.r);
            if (jc < 0 || jl < 0 || jr < 0 || !o.facing_camera) continue;
            const double xc = medx[std::size_t(jc)];
            if (xc < medx[std::size_t(jr)] || xc > medx[std::size_t(jl)]) c += kSide;
          }
          // Placing the last of two twin bones: of about one length.
          for (const BonePair& bp : bone_pairs) {
            if (k != bp.a && k != bp.b && k != bp.c && k != bp.d) continue;
            auto at = [&](std::size_t w) -> int {
              return w == k ? int(j) : done[w] && cur[w] >= 0 ? cur[w] : -1;
            };
            const int ja = at(bp.a), jb = at(bp.b), jc = at(bp.c), jd = at(bp.d);
            if (ja < 0 || jb < 0 || jc < 0 || jd < 0) continue;
            const double l1 = std::max(1.0, dmean[std::size_t(ja) * m + std::size_t(jb)]);
            const double l2 = std::max(1.0, dmean[std::size_t(jc) * m + std::size_t(jd)]);
            c += kTwinBone * std::max(0.0, std::abs(std::log(l1 / l2)) - kTwinBoneTol);
          }
          cand.push_back({c, int(j)});
        }
        double miss_cost = kMiss;
        for (std::size_t nb : adj[k])
          if (done[nb]) miss_cost += kBoneMiss;
        cand.push_back({miss_cost, -1});
        // Best first by what the whole subtree would cost.
        std::sort(cand.begin(), cand.end(), [&](const auto& x, const auto& y) {
          const double ex =
              x.first +
              (x.second < 0 ? 0.0 : sub[k][std::size_t(x.second)] - node(k, std::size_t(x.second)));
          const double ey =
              y.first +
              (y.second < 0 ? 0.0 : sub[k][std::size_t(y.second)] - node(k, std::size_t(y.second)));
          return ex < ey;
        });
        // The few best tracks only (and none): a marker's own blob is among its best fits.
        if (cand.size() > kBranch + 1) {
          const bool miss_kept = std::any_of(cand.begin(), cand.begin() + kBranch,
                                             [](const auto& x) { return x.second < 0; });
          cand.resize(kBranch);
          if (!miss_kept) cand.push_back({miss_cost, -1});
        }
        done[k] = 1;
        for (const auto& [c, j] : cand) {
          cur[k] = j;
          if (j >= 0) used[std::size_t(j)] = 1;
          self(self, q + 1, acc + c);
          if (j >= 0) used[std::size_t(j)] = 0;
        }
        cur[k] = -1;
        done[k] = 0;
      };
      rec(rec, 0, 0.0);
    };
    // Every blob may be any marker; a pale blob costs more (skin is pale too).
    const std::vector<std::vector<char>> any(n, std::vector<char>(m, 1));
    search(any);
    if (with_rest) {
      // The naming by the bones is then held against the rest pose: the pose is fitted to it,
      // each marker's miss of that fit becomes a cost of where it is, and the naming is searched
      // again (kRefits times); the naming whose own fit misses least, with the bones' costs,
      // is kept.
      auto unary_of = [&](const std::vector<int>& as) {
        double u = 0;
        for (std::size_t k = 0; k < n; ++k)
          if (as[k] >= 0) u += unary[k * m + std::size_t(as[k])];
        return u;
      };
      std::vector<int> keep = best_assign;
      double keep_cost = best_cost + rest_fit(keep);
      for (int r = 0; r < kRefits; ++r) {
        const Similarity f = fit_rest(best_assign);
        for (std::size_t k = 0; k < n; ++k)
          for (std::size_t j = 0; j < m; ++j) unary[k * m + j] = kFit * miss_of(f, k, med_at[j]);
        best_cost = kInf;
        search(any);
        const double c = best_cost - unary_of(best_assign) + rest_fit(best_assign);
        if (c < keep_cost - 1e-9) keep = best_assign, keep_cost = c;
      }
      best_assign = keep, best_cost = keep_cost;
    }
    // Which end of a limb goes with which: the limb drawn between them. Each end of a chain (a
    // wrist, an ankle: a twin joined only to its parent, itself a twin) is checked against its
    // twin: on the figure, the line from the parent's marker to its own end marker runs along
    // the limb (a forearm, a shin), whose colour is that next to both markers all the way, while
    // the line to the other end crosses whatever lies between the limbs. So a figure standing
    // with its shins crossed (DEV s03: its left ankle beside the right knee through the whole
    // clip) is named by its shins, where the bones, the side and the rest pose all say the
    // crossed ends are the other way round. The upper limbs are not checked: an upper arm lies
    // along the torso, of the shirt's colour, so the line says nothing there.
    if (!twins.empty()) {
      std::vector<std::size_t> at;  // the frames looked at, up to about 12 spread over the clip
      for (std::size_t t = 0; t < T; t += std::max<std::size_t>(1, T / 12)) at.push_back(t);
      std::vector<cv::Mat> smooth(at.size());
      for (std::size_t f = 0; f < at.size(); ++f) cv::blur(frames[at[f]], smooth[f], {3, 3});
      // The fraction of the line from track i's blob to track j's (outside both discs) whose
      // colour is within kLimbColour of the colour next to one of the two blobs on the line,
      // in frame f; negative when the line is too short or leaves the image.
      constexpr int kLimbColour = 40;  // sum of the three 8-bit channels' differences
      auto along = [&](std::size_t f, std::size_t i, std::size_t j) -> double {
        const Obs &a = tracks[idx[i]].obs[at[f]], &b = tracks[idx[j]].obs[at[f]];
        if (!a.seen || !b.seen) return -1;
        const cv::Point2d p(a.b.x, a.b.y), q(b.b.x, b.b.y);
        const double len = std::hypot(q.x - p.x, q.y - p.y), ra = 1.6 * a.b.r, rb = 1.6 * b.b.r;
        if (len < ra + rb + 2) return -1;
        const cv::Point2d u = (q - p) / len;
        const cv::Mat& img = smooth[f];
        auto colour = [&](cv::Point2d s, cv::Vec3b& c) {
          const int x = int(std::floor(s.x)), y = int(std::floor(s.y));
          if (x < 0 || y < 0 || x >= img.cols || y >= img.rows) return false;
          c = img.at<cv::Vec3b>(y, x);
          return true;
        };
        auto near = [](const cv::Vec3b& c, const cv::Vec3b& e) {
          return std::abs(int(c[0]) - int(e[0])) + std::abs(int(c[1]) - int(e[1])) +
                     std::abs(int(c[2]) - int(e[2])) <
                 kLimbColour;
        };
        cv::Vec3b ca, cb, c;
        if (!colour(p + ra * u, ca) || !colour(q - rb * u, cb)) return -1;
        int k = 0, total = 0;
        for (double s = ra; s <= len - rb; s += 1) {
          if (!colour(p + s * u, c)) return -1;
          ++total, k += near(c, ca) || near(c, cb);
        }
        return double(k) / double(total);
      };
      // Over the frames where all four are seen: the mean of the two lines kept, and swapped.
      auto pairing = [&](std::size_t pl, std::size_t pr, std::size_t cl, std::size_t cr) {
        double kept = 0, swapped = 0;
        int k = 0;
        for (std::size_t f = 0; f < at.size(); ++f) {
          const double a = along(f, pl, cl), b = along(f, pr, cr), c = along(f, pl, cr),
                       d = along(f, pr, cl);
          if (a < 0 || b < 0 || c < 0 || d < 0) continue;
          kept += a + b, swapped += c + d, ++k;
        }
        return k < 3 ? 0.0 : (swapped - kept) / (2 * k);
      };
      // Swapped only when the limbs say so clearly, by kLimbSwap of the line (chosen on the
      // development takes: on the 30 of `bench_capture --split dev --per-subject 6`, without and
      // with every condition, the lines of the true naming were never beaten by the swapped
      // ones'; DEV s03's crossed shins beat the uncrossed naming by 0.76).
      constexpr double kLimbSwap = 0.3;
      auto twin_of = [&](std::size_t a) -> std::optional<std::pair<std::size_t, std::size_t>> {
        for (const auto& tw : twins)
          if (tw.first == a || tw.second == a) return tw;
        return std::nullopt;
      };
      for (const auto& [cl, cr] : twins) {
        if (adj[cl].size() != 1 || adj[cr].size() != 1) continue;
        const std::size_t pl = adj[cl][0], pr = adj[cr][0];
        const auto tw = twin_of(pl);
        if (!tw || tw->first != pl || tw->second != pr) continue;
        const int jl = best_assign[pl], jr = best_assign[pr], il = best_assign[cl],
                  ir = best_assign[cr];
        if (jl < 0 || jr < 0 || il < 0 || ir < 0) continue;
        if (pairing(std::size_t(jl), std::size_t(jr), std::size_t(il), std::size_t(ir)) > kLimbSwap)
          std::swap(best_assign[cl], best_assign[cr]);
      }
    }
    out.cost = best_cost;
    std::vector<int> new_index(n, -1);
    for (std::size_t k = 0; k < n; ++k) {
      if (best_assign[k] < 0) {
        out.missing.push_back(layout->names()[k]);
        continue;
      }
      new_index[k] = int(chosen.size());
      chosen.push_back(std::size_t(best_assign[k]));
      names.push_back(layout->names()[k]);
    }
    for (const Bone& b : layout->bones())
      if (new_index[b.a] >= 0 && new_index[b.b] >= 0)
        bones.push_back({std::size_t(new_index[b.a]), std::size_t(new_index[b.b])});
  } else {
    // The moving tracks, most present first; with a count, still ones nearest the figure fill up.
    std::vector<std::size_t> mv, still;
    for (std::size_t i = 0; i < m; ++i) (moving(i) ? mv : still).push_back(i);
    std::stable_sort(mv.begin(), mv.end(),
                     [&](std::size_t a, std::size_t b) { return node_cost(a) < node_cost(b); });
    if (count) {
      if (m < count)
        throw Error("registration: " + std::to_string(count) + " markers asked for, but only " +
                    std::to_string(m) + " colour blobs were followed through the clip");
      if (mv.size() > count) mv.resize(count);
      if (mv.size() < count) {
        double cx = 0, cy = 0;
        for (std::size_t i : mv) cx += out.tracks[i].x0, cy += out.tracks[i].y0;
        if (!mv.empty()) cx /= double(mv.size()), cy /= double(mv.size());
        std::stable_sort(still.begin(), still.end(), [&](std::size_t a, std::size_t b) {
          return std::hypot(out.tracks[a].x0 - cx, out.tracks[a].y0 - cy) <
                 std::hypot(out.tracks[b].x0 - cx, out.tracks[b].y0 - cy);
        });
        still.resize(count - mv.size());
        mv.insert(mv.end(), still.begin(), still.end());
      }
    }
    std::sort(mv.begin(), mv.end(), [&](std::size_t a, std::size_t b) {
      return out.tracks[a].y0 != out.tracks[b].y0 ? out.tracks[a].y0 < out.tracks[b].y0
                                                  : out.tracks[a].x0 < out.tracks[b].x0;
    });
    for (std::size_t k = 0; k < mv.size(); ++k) {
      chosen.push_back(mv[k]);
      names.push_back("marker" + std::to_string(k + 1));
    }
  }
  if (chosen.empty()) throw Error("registration: no marker was found in the clip");

  // Colour windows from the kept markers: one window for markers of (nearly) one colour.
  const std::size_t nk = chosen.size();
  std::vector<std::size_t> group(nk);
  std::iota(group.begin(), group.end(), 0);
  auto root = [&](std::size_t g) {
    while (group[g] != g) g = group[g];
    return g;
  };
  for (std::size_t a = 0; a < nk; ++a)
    for (std::size_t b = a + 1; b < nk; ++b) {
      const ClipTrack &ta = out.tracks[chosen[a]], &tb = out.tracks[chosen[b]];
      if (ta.pale != tb.pale) continue;
      if (std::abs(hue_diff(ta.hue, tb.hue)) <= (ta.pale ? 10 : 4)) group[root(b)] = root(a);
    }
  struct Group {
    double hue = 0, sat = 0, val = 0;
    bool pale = false;
    HsvRange r;
  };
  std::vector<Group> groups(nk);
  std::vector<int> gi(nk, -1);
  std::vector<std::size_t> roots;
  for (std::size_t a = 0; a < nk; ++a) {
    const std::size_t g = root(a);
    if (std::find(roots.begin(), roots.end(), g) == roots.end()) roots.push_back(g);
  }
  groups.resize(roots.size());
  for (std::size_t g = 0; g < roots.size(); ++g) {
    HueMean hue;
    std::vector<double> ss, vs;
    for (std::size_t a = 0; a < nk; ++a) {
      if (root(a) != roots[g]) continue;
      gi[a] = int(g);
      const ClipTrack& t = out.tracks[chosen[a]];
      hue.add(t.hue);
      ss.push_back(t.saturation), vs.push_back(t.value);
      groups[g].pale = t.pale;
    }
    groups[g].hue = wrap360(hue.degrees());
    groups[g].sat = median(ss), groups[g].val = median(vs);
  }
  auto r1 = [](double v) { return std::round(v * 10) / 10; };
  auto r2 = [](double v) { return std::round(v * 100) / 100; };
  double pale_s_hi = 0;
  for (Group& g : groups) {
    if (!g.pale) continue;
    g.r.s_lo = r2(std::max(0.06, g.sat - 0.14));
    g.r.s_hi = r2(std::min(o.min_saturation + 0.03, g.sat + 0.2));
    g.r.v_lo = r2(std::max(0.4, g.val - 0.35));
    pale_s_hi = std::max(pale_s_hi, g.r.s_hi);
  }
  for (std::size_t g = 0; g < groups.size(); ++g) {
    Group& gr = groups[g];
    // Half the gap to the nearest other colour of the same kind, at most 8 degrees (18 for a
    // pale marker, whose hue is noisy), less a degree.
    double gap = 360;
    for (std::size_t h = 0; h < groups.size(); ++h)
      if (h != g && groups[h].pale == gr.pale)
        gap = std::min(gap, std::abs(hue_diff(groups[h].hue, gr.hue)));
    const double hw = gr.pale ? std::min(18.0, gap / 2 - 1) : std::min(8.0, gap / 2 - 1);
    gr.r.h_lo = wrap360(r1(gr.hue - hw));
    gr.r.h_hi = wrap360(r1(gr.hue + hw));
    if (gr.r.h_hi == 0) gr.r.h_hi = 360;
    if (!gr.pale) {
      gr.r.s_lo = r2(std::clamp(gr.sat - 0.35, std::max(0.3, pale_s_hi), 0.9));
      gr.r.v_lo = r2(std::clamp(gr.val - 0.5, 0.15, 0.3));
    }
    gr.r.s_hi = gr.pale ? gr.r.s_hi : 1;
    gr.r.v_hi = 1;
  }
  out.colours = int(groups.size());
  MarkerProfile& p = out.profile;
  p.frame_height = size.height;
  for (std::size_t a = 0; a < nk; ++a) {
    ClipTrack& t = out.tracks[chosen[a]];
    t.name = names[a];
    MarkerSpec s;
    s.name = names[a];
    s.hsv = groups[std::size_t(gi[a])].r;
    s.size = std::max(1.0, r1(t.radius));
    s.position = std::array<double, 2>{std::round(t.x0 / size.width * 1000) / 1000,
                                       std::round(t.y0 / size.height * 1000) / 1000};
    p.markers.push_back(s);
    out.kept.push_back(chosen[a]);
  }
  p.bones = bones;
  return out;
}

}  // namespace mimic
