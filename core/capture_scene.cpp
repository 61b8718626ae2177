#include "core/capture_scene.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <opencv2/imgproc.hpp>
#include <random>
#include <set>

#include "base/error.hpp"
#include "core/msr_action3d.hpp"

namespace mimic::capture {

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr int kMargin = 112;  // background beyond the frame on every side (camera moves)
constexpr double kMsrFps = 15.0;
constexpr double kMarkerRadius = 4.2;  // MSR pixels (320x240 image), at scale 1

// MSR joints, file order.
enum Joint : int {
  kLShoulder = 0,
  kRShoulder,
  kNeck,
  kSpine,
  kLHip,
  kRHip,
  kHipC,
  kLElbow,
  kRElbow,
  kLWrist,
  kRWrist,
  kLHand,
  kRHand,
  kLKnee,
  kRKnee,
  kLAnkle,
  kRAnkle,
  kLFoot,
  kRFoot,
  kHead,
  kJoints
};

const std::array<SuitMarker, kMarkerCount> kSuit = {{
    {"head", kHead, 354, 0.85, 0.88},
    {"neck", kNeck, 7, 0.85, 0.88},  // 13 degrees from head, joined to it by a bone
    {"l_shoulder", kLShoulder, 198, 0.80, 0.85},
    {"r_shoulder", kRShoulder, 213, 0.80, 0.85},  // 15 degrees
    {"l_elbow", kLElbow, 118, 0.80, 0.78},
    {"r_elbow", kRElbow, 128, 0.80, 0.78},  // 10 degrees
    {"l_wrist", kLWrist, 46, 0.90, 0.92},
    {"r_wrist", kRWrist, 58, 0.90, 0.92},  // 12 degrees
    {"hip", kHipC, 285, 0.70, 0.80},
    {"l_knee", kLKnee, 172, 0.85, 0.80},
    {"r_knee", kRKnee, 172, 0.85, 0.80},  // both knees in one colour
    {"l_ankle", kLAnkle, 28, 0.90, 0.95},
    {"r_ankle", kRAnkle, 250, 0.28, 0.95},  // pale, low saturation
}};

// Actions in which limbs cross the body or each other.
constexpr std::array<int, 7> kCrossing{10, 12, 17, 19, 7, 13, 20};

double wrap360(double h) {
  h = std::fmod(h, 360.0);
  return h < 0 ? h + 360 : h;
}

double hue_gap(double a, double b) {
  double d = std::fabs(wrap360(a) - wrap360(b));
  return d > 180 ? 360 - d : d;
}

cv::Vec3d rgb_of(double h, double s, double v) {
  double r, g, b;
  hsv_to_rgb(h, s, v, r, g, b);
  return {r / 255, g / 255, b / 255};
}

double smoothstep(double x) {
  x = std::clamp(x, 0.0, 1.0);
  return x * x * (3 - 2 * x);
}

// The grain's hash key of a pixel coordinate: int(v) * m in 32-bit two's complement (the product
// wraps; as a signed int it overflowed, which is undefined), sign-extended to 64 bits as before, so
// the scenes stay what they were.
inline std::uint64_t grain_key(double v, std::uint32_t m) {
  const std::uint32_t wrapped = static_cast<std::uint32_t>(static_cast<int>(v)) * m;
  return static_cast<std::uint64_t>(static_cast<std::int64_t>(static_cast<std::int32_t>(wrapped)));
}

// Integer hash -> [0, 1).
inline double hash01(std::uint64_t x) {
  x ^= x >> 33;
  x *= 0xff51afd7ed558ccdULL;
  x ^= x >> 33;
  x *= 0xc4ceb9fe1a85ec53ULL;
  x ^= x >> 33;
  return double(x >> 11) * (1.0 / 9007199254740992.0);
}

struct P2 {
  double x = 0, y = 0;
};
inline P2 operator+(P2 a, P2 b) { return {a.x + b.x, a.y + b.y}; }
inline P2 operator-(P2 a, P2 b) { return {a.x - b.x, a.y - b.y}; }
inline P2 operator*(P2 a, double k) { return {a.x * k, a.y * k}; }
inline double dot(P2 a, P2 b) { return a.x * b.x + a.y * b.y; }
inline double len(P2 a) { return std::hypot(a.x, a.y); }

// ---- the rasteriser: shapes as signed distances (px, negative inside), drawn anti-aliased by
// coverage = clamp(0.5 - d, 0, 1) into a premultiplied RGBA float layer ----

enum class Shade { Flat, Cylinder, Dome, Ball, Sticker };

struct Shape {
  enum Kind { Capsule, Ellipse, Hull, Disc } kind = Disc;
  double key = 0;         // depth: larger is farther (drawn first)
  P2 a, b;                // capsule axis; ellipse / disc centre in a
  double ra = 0, rb = 0;  // capsule radii at a and b; ellipse radii; disc radius in ra
  double ang = 0;         // ellipse angle
  std::vector<P2> hull;   // convex polygon (counter-clockwise in image coordinates)
  double round = 0;       // hull rounding
  cv::Vec3d rgb;          // base colour, 0..1
  Shade shade = Shade::Flat;
  int marker = -1;                       // suit marker index, -1 for anything else
  std::vector<int> joints;               // the MSR joints this body part touches
  double gloss = 0;                      // specular strength of a ball
  int x0 = 0, y0 = 0, x1 = -1, y1 = -1;  // pixel bounding box (inclusive)

  void bound(int W, int H) {
    double bx0, by0, bx1, by1;
    switch (kind) {
      case Capsule: {
        const double r = std::max(ra, rb);
        bx0 = std::min(a.x, b.x) - r, bx1 = std::max(a.x, b.x) + r;
        by0 = std::min(a.y, b.y) - r, by1 = std::max(a.y, b.y) + r;
        break;
      }
      case Ellipse: {
        const double r = std::max(ra, rb);
        bx0 = a.x - r, bx1 = a.x + r, by0 = a.y - r, by1 = a.y + r;
        break;
      }
      case Hull: {
        bx0 = by0 = 1e18, bx1 = by1 = -1e18;
        for (const P2& p : hull)
          bx0 = std::min(bx0, p.x), bx1 = std::max(bx1, p.x), by0 = std::min(by0, p.y),
          by1 = std::max(by1, p.y);
        bx0 -= round, by0 -= round, bx1 += round, by1 += round;
        break;
      }
      default:
        bx0 = a.x - ra, bx1 = a.x + ra, by0 = a.y - ra, by1 = a.y + ra;
        break;
    }
    x0 = std::max(0, int(std::floor(bx0 - 1.5)));
    y0 = std::max(0, int(std::floor(by0 - 1.5)));
    x1 = std::min(W - 1, int(std::ceil(bx1 + 1.5)));
    y1 = std::min(H - 1, int(std::ceil(by1 + 1.5)));
  }

  // Signed distance at a point; for a capsule also the relative distance from the axis.
  double sdf(double x, double y, double* rel = nullptr) const {
    switch (kind) {
      case Capsule: {
        const P2 p{x, y}, ab = b - a;
        const double l2 = std::max(1e-12, dot(ab, ab));
        const double t = std::clamp(dot(p - a, ab) / l2, 0.0, 1.0);
        const P2 q = a + ab * t;
        const double r = ra + (rb - ra) * t;
        const double d = len(p - q);
        if (rel) *rel = d / std::max(r, 1e-9);
        return d - r;
      }
      case Ellipse: {
        const double c = std::cos(ang), s = std::sin(ang);
        const double dx = x - a.x, dy = y - a.y;
        const double u = (c * dx + s * dy) / ra, v = (-s * dx + c * dy) / rb;
        const double q = std::sqrt(u * u + v * v);
        if (rel) *rel = q;
        return (q - 1) * std::min(ra, rb);
      }
      case Hull: {
        double m = -1e18;
        const std::size_t n = hull.size();
        for (std::size_t i = 0; i < n; ++i) {
          const P2 e = hull[(i + 1) % n] - hull[i];
          const double l = std::max(1e-12, len(e));
          // Outward normal of a polygon of positive signed area (clockwise on screen, y down):
          // (e.y, -e.x) / l.
          const double d = ((x - hull[i].x) * e.y - (y - hull[i].y) * e.x) / l;
          m = std::max(m, d);
        }
        if (rel) *rel = 0;
        return m - round;
      }
      default: {
        const double d = std::hypot(x - a.x, y - a.y);
        if (rel) *rel = d / ra;
        return d - ra;
      }
    }
  }

  cv::Vec3d colour(double x, double y, double sd, double rel, P2 light) const {
    switch (shade) {
      case Shade::Flat:
        return rgb;
      case Shade::Cylinder: {
        // Lit from the light's side across the limb: brighter on the axis, darker at the rims.
        double side = 0;
        if (kind == Capsule) {
          const P2 ab = b - a;
          const double l = std::max(1e-9, len(ab));
          const P2 nrm{-ab.y / l, ab.x / l};
          const double sgn = dot(P2{x, y} - a, nrm) >= 0 ? 1 : -1;
          side = sgn * dot(nrm, light) * std::min(1.0, rel);
        }
        const double u = std::min(1.0, rel);
        const double k = 0.72 + 0.22 * std::sqrt(std::max(0.0, 1 - u * u)) + 0.12 * side;
        const double grain =
            1 + 0.035 * (hash01(grain_key(x, 73856093u) ^ grain_key(y, 19349663u)) - 0.5);
        return rgb * (k * grain);
      }
      case Shade::Dome: {
        const double u = std::min(0.999, rel);
        const double c = std::cos(ang), s = std::sin(ang);
        const double dx = (x - a.x) / ra, dy = (y - a.y) / rb;
        (void)c, (void)s;
        const double nz = std::sqrt(1 - u * u);
        const double k =
            0.62 + 0.38 * std::max(0.0, (dx * light.x + dy * light.y) * 0.6 + nz * 0.8);
        return rgb * k;
      }
      case Shade::Ball: {
        // A matte ball with a small highlight: Lambert + Blinn-Phong, light from `light` (x, y)
        // and the camera side.
        const double ax = (x - a.x) / ra, ay = (y - a.y) / ra;
        const double q = std::min(0.998, ax * ax + ay * ay);
        const double nz = std::sqrt(1 - q);
        const double lx = light.x * 0.55, ly = light.y * 0.55, lz = 0.83;
        const double ndl = std::max(0.0, ax * lx + ay * ly + nz * lz);
        const double hx = lx, hy = ly, hz = lz + 1;
        const double hl = std::sqrt(hx * hx + hy * hy + hz * hz);
        const double ndh = std::max(0.0, (ax * hx + ay * hy + nz * hz) / hl);
        const double spec = gloss * std::pow(ndh, 40);
        const double k = 0.58 + 0.45 * ndl;
        return rgb * k + cv::Vec3d(spec, spec, spec);
      }
      case Shade::Sticker: {
        // A printed disc: even colour, slightly darker towards a thin rim.
        const double k = (sd > -0.8 ? 0.8 : 1.0) * (1 - 0.06 * rel * rel);
        return rgb * k;
      }
    }
    return rgb;
  }
};

// Draws shapes in order over a premultiplied RGBA layer (CV_32FC4), inside the shapes' boxes.
void draw(cv::Mat& layer, const std::vector<const Shape*>& shapes, P2 light) {
  for (const Shape* sh : shapes) {
    for (int y = sh->y0; y <= sh->y1; ++y) {
      cv::Vec4f* row = layer.ptr<cv::Vec4f>(y);
      const double py = y + 0.5;
      for (int x = sh->x0; x <= sh->x1; ++x) {
        const double px = x + 0.5;
        double rel = 0;
        const double d = sh->sdf(px, py, &rel);
        if (d >= 0.5) continue;
        const double a = std::min(1.0, 0.5 - d);
        const cv::Vec3d c = sh->colour(px, py, d, rel, light);
        cv::Vec4f& o = row[x];
        const float k = float(1 - a);
        o[0] = float(c[0] * a) + o[0] * k;
        o[1] = float(c[1] * a) + o[1] * k;
        o[2] = float(c[2] * a) + o[2] * k;
        o[3] = float(a) + o[3] * k;
      }
    }
  }
}

// Flattens an RGBA layer (premultiplied, 0..1) onto an 8-bit BGR image, inside a box.
void flatten(const cv::Mat& layer, cv::Mat& bgr, cv::Rect box) {
  box &= cv::Rect(0, 0, bgr.cols, bgr.rows);
  for (int y = box.y; y < box.y + box.height; ++y) {
    const cv::Vec4f* l = layer.ptr<cv::Vec4f>(y);
    cv::Vec3b* o = bgr.ptr<cv::Vec3b>(y);
    for (int x = box.x; x < box.x + box.width; ++x) {
      const cv::Vec4f& p = l[x];
      if (p[3] <= 0) continue;
      const float k = 1 - p[3];
      for (int c = 0; c < 3; ++c)
        o[x][2 - c] = cv::saturate_cast<uchar>((p[c] + o[x][2 - c] / 255.f * k) * 255.f);
    }
  }
}

// Smooth value noise in [-1, 1]: bicubic upsampling of a random grid, `octaves` summed.
cv::Mat value_noise(int w, int h, double cell, int octaves, std::mt19937_64& rng) {
  cv::Mat acc(h, w, CV_32F, cv::Scalar(0));
  double amp = 1, norm = 0;
  std::uniform_real_distribution<float> u(-1, 1);
  for (int o = 0; o < octaves; ++o) {
    const int gw = std::max(2, int(w / cell) + 3), gh = std::max(2, int(h / cell) + 3);
    cv::Mat g(gh, gw, CV_32F);
    for (int y = 0; y < gh; ++y)
      for (int x = 0; x < gw; ++x) g.at<float>(y, x) = u(rng);
    cv::Mat up;
    cv::resize(g, up, cv::Size(int(gw * cell), int(gh * cell)), 0, 0, cv::INTER_CUBIC);
    acc += up(cv::Rect(int(cell), int(cell), w, h)) * amp;
    norm += amp;
    amp *= 0.5;
    cell = std::max(2.0, cell / 2);
  }
  return acc / norm;
}

struct Distractor {
  double t0 = 0, t1 = 0;  // seconds
  P2 p0, v;               // world px, px per second
  double wob = 0, wob_f = 0, wob_ph = 0;
  double r = 5;
  std::size_t k = 0;  // colour of marker k
};

using Pose = std::array<std::array<double, 3>, kJoints>;  // x (unmirrored u), v, d

}  // namespace

const std::array<SuitMarker, kMarkerCount>& suit() { return kSuit; }

const Layout& layout() {
  static const Layout l = [] {
    std::vector<std::string> names;
    for (const auto& m : kSuit) names.emplace_back(m.name);
    return Layout::from_strings(
        Layout(names, 2).names_string(), 2,
        "head-neck,neck-l_shoulder,neck-r_shoulder,l_shoulder-l_elbow,l_elbow-l_wrist,"
        "r_shoulder-r_elbow,r_elbow-r_wrist,neck-hip,hip-l_knee,hip-r_knee,l_knee-l_ankle,"
        "r_knee-r_ankle");
  }();
  return l;
}

MarkerProfile suit_profile() {
  MarkerProfile p;
  p.frame_height = 480;
  for (std::size_t k = 0; k < kMarkerCount; ++k) {
    const SuitMarker& m = kSuit[k];
    // Half the gap to the nearest other colour, at most 8 degrees, less a degree of margin.
    double gap = 360;
    for (const auto& o : kSuit)
      if (o.hue != m.hue || o.sat != m.sat) {
        const bool pale_vs_sat = (o.sat < 0.5) != (m.sat < 0.5);
        if (!pale_vs_sat) gap = std::min(gap, hue_gap(o.hue, m.hue));
      }
    // The pale marker's hue is noisy (its chroma is low): a wider window, apart from the others
    // by saturation.
    const double hw = m.sat < 0.5 ? 18.0 : std::min(8.0, gap / 2 - 1);
    MarkerSpec s;
    s.name = std::string(m.name);
    s.hsv.h_lo = wrap360(std::round((m.hue - hw) * 10) / 10);
    s.hsv.h_hi = wrap360(std::round((m.hue + hw) * 10) / 10);
    if (s.hsv.h_hi == 0) s.hsv.h_hi = 360;
    if (m.sat < 0.5) {
      s.hsv.s_lo = 0.14, s.hsv.s_hi = 0.48, s.hsv.v_lo = 0.5, s.hsv.v_hi = 1;
    } else {
      s.hsv.s_lo = std::round((m.sat - 0.35) * 100) / 100, s.hsv.s_hi = 1;
      s.hsv.v_lo = 0.3, s.hsv.v_hi = 1;
    }
    s.size = 7;
    p.markers.push_back(s);
  }
  p.bones = layout().bones();
  return p;
}

std::string Conditions::name() const {
  const std::pair<bool, const char*> parts[] = {
      {clutter, "clutter"}, {distractors, "distractors"}, {lighting, "lighting"}, {noise, "noise"},
      {blur, "blur"},       {occlusion, "occlusion"},     {jumps, "jumps"},       {drops, "drops"},
      {shake, "shake"}};
  std::string s;
  bool every = true;
  for (const auto& [on, n] : parts) {
    if (on) s += (s.empty() ? "" : "+") + std::string(n);
    every = every && on;
  }
  if (every) return "all";
  return s.empty() ? "none" : s;
}

Conditions Conditions::parse(std::string_view name) {
  if (name == "all") return all();
  Conditions c;
  if (name == "none") return c;
  std::size_t i = 0;
  while (i <= name.size()) {
    std::size_t j = name.find('+', i);
    if (j == std::string_view::npos) j = name.size();
    const std::string_view part = name.substr(i, j - i);
    bool* slot = part == "clutter"       ? &c.clutter
                 : part == "distractors" ? &c.distractors
                 : part == "lighting"    ? &c.lighting
                 : part == "noise"       ? &c.noise
                 : part == "blur"        ? &c.blur
                 : part == "occlusion"   ? &c.occlusion
                 : part == "jumps"       ? &c.jumps
                 : part == "drops"       ? &c.drops
                 : part == "shake"       ? &c.shake
                                         : nullptr;
    if (!slot)
      throw Error("capture conditions: unknown condition '" + std::string(part) +
                  "' (expected all, none, or clutter, distractors, lighting, noise, blur, "
                  "occlusion, jumps, drops, shake joined by '+')");
    *slot = true;
    i = j + 1;
  }
  return c;
}

std::string TakeSpec::name() const {
  char b[32];
  std::snprintf(b, sizeof b, "s%02d", subject);
  std::string s = b;
  for (int a : actions) {
    std::snprintf(b, sizeof b, "-a%02d", a);
    s += b;
  }
  return s + "-seed" + std::to_string(seed);
}

Frame FrameTruth::frame() const {
  Frame f(markers.size());
  f.time = time;
  for (std::size_t k = 0; k < markers.size(); ++k)
    if (markers[k].visible) f.markers[k] = Marker::at(markers[k].x, markers[k].y);
  return f;
}

struct Take::Impl {
  TakeSpec spec;
  int W = 640, H = 480;
  std::vector<Pose> track;  // 15 fps
  // Per video frame.
  std::vector<double> t;     // seconds (real time, dropped frames included)
  std::vector<int> dropped;  // dropped just before
  std::vector<P2> cam;       // image = world + cam
  std::vector<char> bump;
  // The take's constants.
  double s0 = 2, zoom_amp = 0.12, zoom_period = 9, zoom_phase = 0;
  P2 centre_img, centre_msr;
  double d_ref = 650;
  bool ball = true;
  double gloss = 0.25;
  P2 light{-0.6, -0.8};
  cv::Vec3d shirt, trousers, skin, hair, shoes;
  std::array<cv::Vec3d, kMarkerCount> mrgb;
  cv::Mat background;  // (H + 2M) x (W + 2M), 8-bit BGR
  cv::Mat gradient;    // H x W float, the light's spatial gain (lighting)
  double gain_a1 = 0, gain_f1 = 0, gain_p1 = 0, gain_a2 = 0, gain_f2 = 0, gain_p2 = 0;
  double cast_r0 = 0, cast_b0 = 0, cast_amp = 0, cast_f = 0, cast_p = 0;
  std::vector<cv::Mat> noise_bank;  // CV_16SC3, (H + 64) x (W + 64)
  double shake_amp = 0;
  std::array<double, 4> shake_f{}, shake_p{};
  std::vector<Distractor> distractors;

  Impl(TakeSpec s, const std::string& dir) : spec(std::move(s)) {
    W = spec.width, H = spec.height;
    if (W < 64 || H < 64 || W > 4096 || H > 4096)
      throw Error("capture take: frame size " + std::to_string(W) + "x" + std::to_string(H) +
                  " outside 64..4096");
    if (spec.actions.empty()) throw Error("capture take: no actions");
    if (!(spec.fps >= 5 && spec.fps <= 240)) throw Error("capture take: fps outside 5..240");
    load(dir);
    looks();
    schedule();
    scene();
  }

  // ---- motion ----
  void load(const std::string& dir) {
    const auto entries = msr::list_dataset(dir);
    for (int a : spec.actions) {
      // The first repetition in the clean list (files_used_in_cvpr12_paper.txt), else the first.
      const msr::DatasetEntry* pick = nullptr;
      for (const auto& e : entries) {
        if (e.id.action != a || e.id.subject != spec.subject) continue;
        if (!pick || (e.in_cvpr12_list && !pick->in_cvpr12_list)) pick = &e;
      }
      if (!pick)
        throw Error(dir + ": no skeleton file for action " + std::to_string(a) + " of subject " +
                    std::to_string(spec.subject));
      const msr::SkeletonFile f = msr::read_skeleton_file(pick->path, 3);
      std::vector<Pose> seq;
      Pose last{};
      bool have = false;
      for (const Frame& fr : f.file.frames) {
        Pose p{};
        bool ok = true;
        for (int j = 0; j < kJoints; ++j) {
          const Marker& m = fr.markers[std::size_t(j)];
          if (!m.visible || !std::isfinite(m.p[0]) || !std::isfinite(m.p[1]) ||
              !std::isfinite(m.p[2]) || m.p[2] <= 0) {
            if (!have) {
              ok = false;
              break;
            }
            p[std::size_t(j)] = last[std::size_t(j)];
          } else {
            // Un-mirrored: the dataset's images are mirrored (the subject's right at larger u).
            p[std::size_t(j)] = {double(msr::kWidth) - m.p[0], m.p[1], m.p[2]};
          }
        }
        if (!ok) continue;
        last = p;
        have = true;
        seq.push_back(p);
      }
      if (seq.size() < 4)
        throw Error(pick->path + ": fewer than 4 usable frames for the capture benchmark");
      if (!track.empty()) {
        // Blend from the last pose to the next sequence's first over 6 source frames.
        const Pose a0 = track.back(), b0 = seq.front();
        for (int i = 1; i <= 6; ++i) {
          const double w = smoothstep(i / 7.0);
          Pose p{};
          for (int j = 0; j < kJoints; ++j)
            for (int c = 0; c < 3; ++c)
              p[std::size_t(j)][std::size_t(c)] = a0[std::size_t(j)][std::size_t(c)] * (1 - w) +
                                                  b0[std::size_t(j)][std::size_t(c)] * w;
          track.push_back(p);
        }
      }
      track.insert(track.end(), seq.begin(), seq.end());
    }
  }

  Pose pose_at(double tau) const {
    tau = std::clamp(tau, 0.0, double(track.size() - 1));
    const std::size_t i = std::min(track.size() - 2, std::size_t(std::floor(tau)));
    const double w = tau - double(i);
    Pose p{};
    for (int j = 0; j < kJoints; ++j)
      for (int c = 0; c < 3; ++c)
        p[std::size_t(j)][std::size_t(c)] = track[i][std::size_t(j)][std::size_t(c)] * (1 - w) +
                                            track[i + 1][std::size_t(j)][std::size_t(c)] * w;
    return p;
  }

  void looks() {
    std::mt19937_64 rng = stream(1);
    std::uniform_real_distribution<double> u(0, 1);
    auto U = [&](double a, double b) { return a + (b - a) * u(rng); };
    ball = u(rng) < 0.6;
    gloss = ball ? U(0.1, 0.4) : 0;
    const double la = U(-2.4, -0.7);  // light from above, left or right
    light = {std::cos(la), std::sin(la)};
    // Clothes: low saturation, kept away from the pale marker's hue.
    double sh = U(0, 360);
    if (hue_gap(sh, 250) < 35) sh = wrap360(sh + 70);
    shirt = rgb_of(sh, U(0.06, 0.22), U(0.32, 0.5));
    trousers = rgb_of(U(200, 235), U(0.1, 0.3), U(0.16, 0.3));
    skin = rgb_of(U(16, 30), U(0.28, 0.48), U(0.5, 0.82));
    hair = rgb_of(U(15, 40), U(0.2, 0.5), U(0.06, 0.22));
    shoes = rgb_of(U(0, 360), U(0, 0.15), U(0.06, 0.18));
    for (std::size_t k = 0; k < kMarkerCount; ++k)
      mrgb[k] = rgb_of(kSuit[k].hue, kSuit[k].sat, kSuit[k].val);
  }

  // Every part of a take draws from its own random stream, and draws the same numbers whether
  // its condition is on or not: a take differs between conditions only by the conditions.
  std::mt19937_64 stream(int part) const {
    return std::mt19937_64(spec.seed * 0x9E3779B97F4A7C15ULL + std::uint64_t(part) * 7919 + 17);
  }

  void schedule() {
    std::mt19937_64 rng = stream(2);
    std::uniform_real_distribution<double> u(0, 1);
    auto U = [&](double a, double b) { return a + (b - a) * u(rng); };
    const Conditions& c = spec.conditions;
    const double end = double(track.size() - 1);
    // Camera bumps: every 2-4 s; each moves the camera 60-90 px, kept within the margin.
    P2 jerk{0, 0};
    double next_bump = U(1.5, 3.0);
    long real = 0;
    for (std::size_t i = 0;; ++i) {
      const double ud = u(rng), uk = u(rng);
      const int drop = c.drops && i > 0 && ud < 0.025 ? 2 + int(uk * 3) : 0;
      real += (i > 0 ? 1 : 0) + drop;
      const double time = double(real) / spec.fps;
      if (time * kMsrFps > end) break;
      bool b = false;
      if (time >= next_bump) {
        for (int tries = 0; tries < 20; ++tries) {
          const double ang = U(0, 2 * kPi), mag = U(60, 90);
          const P2 nj = jerk + P2{std::cos(ang) * mag, std::sin(ang) * mag};
          if (std::fabs(nj.x) < kMargin - 14 && std::fabs(nj.y) < kMargin - 14) {
            if (c.jumps) jerk = nj, b = true;
            break;
          }
        }
        next_bump = time + U(2.0, 4.0);
      }
      t.push_back(time);
      dropped.push_back(drop);
      bump.push_back(b ? 1 : 0);
      cam.push_back(jerk);
    }
    // The take is the same whatever its length: the schedule is made whole, then cut.
    if (spec.max_frames && t.size() > spec.max_frames) {
      t.resize(spec.max_frames), dropped.resize(spec.max_frames), bump.resize(spec.max_frames);
      cam.resize(spec.max_frames);
    }
    if (t.size() < 2) throw Error("capture take: fewer than 2 frames");
    rng = stream(3);
    // Shake: a few sinusoids of 1.5-7 Hz, 1.2-3 px, plus the bumps above.
    shake_amp = U(1.2, 3.0);
    if (!c.shake) shake_amp = 0;
    for (int k = 0; k < 4; ++k)
      shake_f[std::size_t(k)] = U(1.5, 7), shake_p[std::size_t(k)] = U(0, 2 * kPi);
    for (std::size_t i = 0; i < t.size(); ++i) {
      if (!c.shake) continue;
      const double tt = t[i];
      cam[i].x += shake_amp * (0.7 * std::sin(2 * kPi * shake_f[0] * tt + shake_p[0]) +
                               0.3 * std::sin(2 * kPi * shake_f[1] * tt + shake_p[1]));
      cam[i].y += shake_amp * (0.7 * std::sin(2 * kPi * shake_f[2] * tt + shake_p[2]) +
                               0.3 * std::sin(2 * kPi * shake_f[3] * tt + shake_p[3]));
    }
    // Figure placement and zoom (marker radii 4-10 px).
    double umin = 1e9, umax = -1e9, vmin = 1e9, vmax = -1e9;
    std::vector<double> ds;
    for (const Pose& p : track)
      for (int j = 0; j < kJoints; ++j) {
        umin = std::min(umin, p[std::size_t(j)][0]), umax = std::max(umax, p[std::size_t(j)][0]);
        vmin = std::min(vmin, p[std::size_t(j)][1]), vmax = std::max(vmax, p[std::size_t(j)][1]);
        ds.push_back(p[std::size_t(j)][2]);
      }
    std::nth_element(ds.begin(), ds.begin() + long(ds.size() / 2), ds.end());
    d_ref = ds[ds.size() / 2];
    centre_msr = {(umin + umax) / 2, (vmin + vmax) / 2};
    const double fig_h = std::max(60.0, vmax - vmin + 26);  // + head and feet
    zoom_amp = U(0.08, 0.16);
    // Largest scale that keeps the figure in the frame (and the radius at most ~10 px).
    const double s_fit = 0.95 * H / (fig_h * (1 + zoom_amp));
    const double s_hi = std::min(s_fit, 2.25 * H / 480.0);
    const double s_lo = std::min(s_hi, 1.05 * H / 480.0);
    s0 = U(s_lo, s_hi);
    zoom_period = U(6, 12);
    zoom_phase = U(0, 2 * kPi);
    centre_img = {W / 2.0 + U(-0.12, 0.12) * W, H / 2.0 + U(-0.02, 0.02) * H};
  }

  double scale_at(double time) const {
    return s0 * (1 + zoom_amp * std::sin(2 * kPi * time / zoom_period + zoom_phase));
  }

  // ---- the room ----
  void scene() {
    std::mt19937_64 rng = stream(4);
    std::uniform_real_distribution<double> u(0, 1);
    auto U = [&](double a, double b) { return a + (b - a) * u(rng); };
    const Conditions& c = spec.conditions;
    const int BW = W + 2 * kMargin, BH = H + 2 * kMargin;
    // Wall and floor: low saturation, a soft gradient, a plaster texture.
    const cv::Vec3d wall = rgb_of(U(0, 360), U(0.03, 0.12), U(0.55, 0.78));
    const cv::Vec3d floor_c = rgb_of(U(20, 45), U(0.1, 0.3), U(0.3, 0.5));
    const int floor_y = int(kMargin + H * U(0.78, 0.9));
    cv::Mat n1 = value_noise(BW, BH, 48, 4, rng), n2 = value_noise(BW, BH, 6, 2, rng);
    cv::Mat layer(BH, BW, CV_32FC4, cv::Scalar(0, 0, 0, 0));
    background.create(BH, BW, CV_8UC3);
    for (int y = 0; y < BH; ++y) {
      cv::Vec3b* o = background.ptr<cv::Vec3b>(y);
      const float* a = n1.ptr<float>(y);
      const float* b = n2.ptr<float>(y);
      for (int x = 0; x < BW; ++x) {
        cv::Vec3d col;
        if (y < floor_y) {
          col = wall * (0.92 + 0.1 * double(y) / BH + 0.06 * a[x] + 0.025 * b[x]);
        } else {
          // Floor boards.
          const double board = std::fmod(x + 0.3 * (y - floor_y), 70.0) < 1.5 ? 0.8 : 1.0;
          col = floor_c * (board * (0.95 + 0.08 * a[x] + 0.05 * b[x]));
        }
        for (int ch = 0; ch < 3; ++ch) o[x][2 - ch] = cv::saturate_cast<uchar>(col[ch] * 255);
      }
    }
    std::vector<Shape> items;
    auto rect = [&](double x, double y, double w, double h, double rot, cv::Vec3d col,
                    Shade shade = Shade::Flat) {
      Shape s;
      s.kind = Shape::Hull;
      const double cx = x + w / 2, cy = y + h / 2, cr = std::cos(rot), sr = std::sin(rot);
      for (auto [dx, dy] : {std::pair{-1, -1}, {-1, 1}, {1, 1}, {1, -1}}) {
        const double px = dx * w / 2, py = dy * h / 2;
        s.hull.push_back({cx + cr * px - sr * py, cy + sr * px + cr * py});
      }
      s.rgb = col;
      s.shade = shade;
      s.round = 0.5;
      fix_orientation(s.hull);
      s.bound(BW, BH);
      items.push_back(s);
    };
    // Furniture: neutral boxes, a door, a shelf (always there).
    for (int i = 0; i < 5; ++i)
      rect(U(0, BW - 60), U(kMargin * 0.5, BH - 80), U(40, 180), U(30, 160), 0,
           rgb_of(U(0, 360), U(0, 0.15), U(0.2, 0.7)));
    rng = stream(5);
    if (c.clutter) {
      auto palette = [&](double dh, double ds) {
        const SuitMarker& m = kSuit[std::size_t(u(rng) * kMarkerCount) % kMarkerCount];
        return rgb_of(wrap360(m.hue + U(-dh, dh)), std::clamp(m.sat * U(1 - ds, 1 + ds), 0.0, 1.0),
                      std::clamp(m.val * U(0.75, 1.05), 0.0, 1.0));
      };
      // Posters and boxes in the markers' hues.
      for (int i = 0; i < 9; ++i)
        rect(U(0, BW - 40), U(0, BH - 40), U(18, 150), U(18, 130), U(-0.3, 0.3) * (u(rng) < 0.4),
             palette(4, 0.15));
      // Striped curtains / rugs.
      for (int i = 0; i < 3; ++i) {
        const double x0 = U(0, BW - 160), y0 = U(0, BH - 160), w = U(70, 200), h = U(60, 200);
        const double sw = U(3, 12), gap = U(3, 14), ang = U(-0.8, 0.8);
        const cv::Vec3d col = palette(3, 0.1);
        const double ca = std::cos(ang), sa = std::sin(ang);
        // Parallel stripes of length h across a width w, the whole pattern rotated.
        for (double off = -w / 2; off < w / 2; off += sw + gap) {
          Shape s;
          s.kind = Shape::Hull;
          const P2 cen{x0 + w / 2 + ca * off, y0 + h / 2 + sa * off};
          for (auto [dx, dy] : {std::pair{-1, -1}, {-1, 1}, {1, 1}, {1, -1}}) {
            const double px = dx * sw / 2, py = dy * h / 2;
            s.hull.push_back({cen.x + ca * px - sa * py, cen.y + sa * px + ca * py});
          }
          fix_orientation(s.hull);
          s.rgb = col;
          s.round = 0.3;
          s.bound(BW, BH);
          items.push_back(s);
        }
      }
      // Speckle texture (a patterned fabric): specks of 0.7-2.5 px in marker hues.
      for (int i = 0; i < 2; ++i) {
        const double x0 = U(0, BW - 140), y0 = U(0, BH - 120), w = U(90, 180), h = U(70, 150);
        const int n = int(w * h * 0.012);
        for (int k = 0; k < n; ++k) {
          Shape s;
          s.kind = Shape::Disc;
          s.a = {x0 + U(0, w), y0 + U(0, h)};
          s.ra = U(0.7, 2.5);
          s.rgb = palette(6, 0.25);
          s.bound(BW, BH);
          items.push_back(s);
        }
      }
      // Still discs (buttons, a clock, a sign) in exact marker colours and sizes.
      for (int i = 0; i < 3; ++i) {
        Shape s;
        s.kind = Shape::Disc;
        const std::size_t k = std::size_t(u(rng) * kMarkerCount) % kMarkerCount;
        s.a = {U(20, BW - 20), U(20, BH - 20)};
        s.ra = kMarkerRadius * s0 * U(0.85, 1.2);
        s.rgb = mrgb[k];
        s.shade = ball ? Shade::Ball : Shade::Sticker;
        s.gloss = gloss;
        s.bound(BW, BH);
        items.push_back(s);
      }
    }
    std::vector<const Shape*> ptrs;
    for (const Shape& s : items) ptrs.push_back(&s);
    draw(layer, ptrs, light);
    flatten(layer, background, cv::Rect(0, 0, BW, BH));

    // Lighting: a spatial gradient (light from one side), a gain drift within +-20 %, a cast.
    gradient = cv::Mat(H, W, CV_32F, cv::Scalar(1));
    rng = stream(6);
    if (c.lighting) {
      const double gx = U(-0.08, 0.08), gy = U(-0.05, 0.05);
      for (int y = 0; y < H; ++y) {
        float* g = gradient.ptr<float>(y);
        for (int x = 0; x < W; ++x)
          g[x] = float(1 + gx * (2.0 * x / W - 1) + gy * (2.0 * y / H - 1));
      }
      gain_a1 = U(0.08, 0.12), gain_f1 = U(0.05, 0.12), gain_p1 = U(0, 2 * kPi);
      gain_a2 = U(0.04, 0.07), gain_f2 = U(0.15, 0.35), gain_p2 = U(0, 2 * kPi);
      cast_r0 = U(-0.06, 0.06), cast_b0 = -cast_r0 * U(0.5, 1.2);
      cast_amp = U(0.02, 0.05), cast_f = U(0.03, 0.1), cast_p = U(0, 2 * kPi);
    }
    // Camera noise: a bank of Gaussian fields, sampled at random offsets per frame.
    if (c.noise) {
      const double sigma = U(3, 5);
      cv::RNG cvr(spec.seed * 7919 + 3);
      for (int b = 0; b < 3; ++b) {
        cv::Mat n(H + 64, W + 64, CV_16SC3);
        cvr.fill(n, cv::RNG::NORMAL, cv::Scalar::all(0), cv::Scalar::all(sigma));
        noise_bank.push_back(n);
      }
    }
    // Distractors: one appears every ~2.5 s, lives 1-4 s, wanders.
    rng = stream(7);
    if (c.distractors) {
      const double total = double(track.size() - 1) / kMsrFps;
      for (double t0 = U(0, 1.5); t0 < total; t0 += U(1.2, 3.5)) {
        Distractor d;
        d.t0 = t0;
        d.t1 = t0 + U(1, 4);
        d.p0 = {U(0.05, 0.95) * W, U(0.05, 0.95) * H};
        const double ang = U(0, 2 * kPi), sp = U(20, 110);
        d.v = {std::cos(ang) * sp, std::sin(ang) * sp};
        d.wob = U(5, 30), d.wob_f = U(0.2, 1.2), d.wob_ph = U(0, 2 * kPi);
        d.r = kMarkerRadius * s0 * U(0.8, 1.3);
        d.k = std::size_t(u(rng) * kMarkerCount) % kMarkerCount;
        distractors.push_back(d);
      }
    }
  }

  // Puts a convex polygon in the order the signed distance expects.
  static void fix_orientation(std::vector<P2>& h) {
    double a = 0;
    for (std::size_t i = 0; i < h.size(); ++i) {
      const P2& p = h[i];
      const P2& q = h[(i + 1) % h.size()];
      a += p.x * q.y - q.x * p.y;
    }
    if (a < 0) std::reverse(h.begin(), h.end());
  }

  P2 distractor_at(const Distractor& d, double time) const {
    const double dt = time - d.t0;
    P2 p = d.p0 + d.v * dt;
    p.x += d.wob * std::sin(2 * kPi * d.wob_f * dt + d.wob_ph);
    p.y += d.wob * std::cos(2 * kPi * d.wob_f * 1.3 * dt + d.wob_ph);
    // Bounce within the frame (world coordinates).
    auto fold = [](double v, double lo, double hi) {
      const double span = hi - lo;
      double q = std::fmod(v - lo, 2 * span);
      if (q < 0) q += 2 * span;
      return lo + (q > span ? 2 * span - q : q);
    };
    p.x = fold(p.x, 10, W - 10);
    p.y = fold(p.y, 10, H - 10);
    return p;
  }

  // ---- the figure at one instant ----
  struct Figure {
    std::vector<Shape> shapes;  // drawing order (far first)
    std::array<int, kMarkerCount> marker_shape{};
    std::array<P2, kMarkerCount> centre{};
    std::array<double, kMarkerCount> radius{};
  };

  Figure figure(double time, P2 camoff) const {
    const Pose p = pose_at(time * kMsrFps);
    const double s = scale_at(time);
    const bool occl = spec.conditions.occlusion;
    auto J = [&](int j) {
      const auto& q = p[std::size_t(j)];
      return P2{centre_img.x + s * (q[0] - centre_msr.x) + camoff.x,
                centre_img.y + s * (q[1] - centre_msr.y) + camoff.y};
    };
    auto D = [&](int j) { return p[std::size_t(j)][2]; };
    Figure f;
    std::vector<Shape> sh;
    auto capsule = [&](int a, int b, double ra, double rb, cv::Vec3d col, double key_off = 0,
                       std::vector<int> extra = {}) {
      Shape x;
      x.kind = Shape::Capsule;
      x.joints = {a, b};
      x.joints.insert(x.joints.end(), extra.begin(), extra.end());
      x.a = J(a), x.b = J(b);
      x.ra = ra * s, x.rb = rb * s;
      x.rgb = col;
      x.shade = Shade::Cylinder;
      x.key = (D(a) + D(b)) / 2 + key_off;
      sh.push_back(x);
    };
    // Torso: the hull of shoulders and hips, and a core from the neck to the hips.
    {
      Shape x;
      x.kind = Shape::Hull;
      std::vector<cv::Point2f> pts;
      for (int j : {kLShoulder, kRShoulder, kRHip, kLHip, kNeck, kSpine, kHipC})
        pts.emplace_back(float(J(j).x), float(J(j).y));
      std::vector<cv::Point2f> hull;
      cv::convexHull(pts, hull);
      for (const auto& q : hull) x.hull.push_back({q.x, q.y});
      x.joints = {kLShoulder, kRShoulder, kRHip, kLHip, kNeck, kSpine, kHipC};
      fix_orientation(x.hull);
      x.round = 5 * s;
      x.rgb = shirt;
      x.shade = Shade::Flat;
      x.key = D(kSpine) + 14;
      if (x.hull.size() >= 3) sh.push_back(x);
    }
    capsule(kNeck, kSpine, 12, 12, shirt, 14);
    capsule(kSpine, kHipC, 12, 11, shirt, 14);
    capsule(kLHip, kRHip, 8, 8, trousers, 12, {kHipC});
    // Neck and head with hair.
    capsule(kNeck, kHead, 4.5, 4.5, skin, 8);
    {
      Shape x;
      x.kind = Shape::Ellipse;
      x.a = J(kHead);
      const P2 up = J(kHead) - J(kNeck);
      x.ang = std::atan2(up.y, up.x) + kPi / 2;
      x.ra = 10.5 * s, x.rb = 12.5 * s;
      x.rgb = skin;
      x.shade = Shade::Dome;
      x.key = D(kHead) + 4;
      x.joints = {kHead};
      sh.push_back(x);
      // Hair: a larger ellipse behind the head, higher up.
      Shape h = x;
      const double l = std::max(1e-9, len(up));
      h.a = x.a + up * (2.5 * s / l);
      h.ra = 11.5 * s, h.rb = 12.2 * s;
      h.rgb = hair;
      h.key = D(kHead) + 4.1;
      sh.push_back(h);
    }
    // Arms (long sleeves), hands, legs, shoes.
    capsule(kLShoulder, kLElbow, 6.2, 5.6, shirt);
    capsule(kRShoulder, kRElbow, 6.2, 5.6, shirt);
    capsule(kLElbow, kLWrist, 5.6, 5.1, shirt);
    capsule(kRElbow, kRWrist, 5.6, 5.1, shirt);
    for (auto [w, h] : {std::pair{kLWrist, kLHand}, std::pair{kRWrist, kRHand}}) {
      Shape x;
      x.kind = Shape::Ellipse;
      const P2 a = J(w), b = J(h);
      const P2 d = b - a;
      const double l = len(d);
      x.a = a + d * 0.75;
      x.ang = std::atan2(d.y, d.x);
      x.ra = std::max(4.5 * s, l * 0.75 + 2.5 * s), x.rb = 4.0 * s;
      x.rgb = skin;
      x.shade = Shade::Dome;
      x.key = (D(w) + D(h)) / 2 + 1;
      x.joints = {w, h};
      sh.push_back(x);
    }
    capsule(kLHip, kLKnee, 8.2, 6.8, trousers);
    capsule(kRHip, kRKnee, 8.2, 6.8, trousers);
    capsule(kLKnee, kLAnkle, 6.8, 5.4, trousers);
    capsule(kRKnee, kRAnkle, 6.8, 5.4, trousers);
    capsule(kLAnkle, kLFoot, 4.2, 4.0, shoes, 1);
    capsule(kRAnkle, kRFoot, 4.2, 4.0, shoes, 1);
    // Markers on the front of their joints (12 cm in front of the joint, the depth given in units
    // of about 4 mm), drawn over the body parts they sit on: only other parts hide them.
    const std::size_t parts = sh.size();
    for (std::size_t k = 0; k < kMarkerCount; ++k) {
      const int j = kSuit[k].joint;
      double key = D(j) - 30;
      for (std::size_t q = 0; q < parts; ++q)
        if (std::find(sh[q].joints.begin(), sh[q].joints.end(), j) != sh[q].joints.end())
          key = std::min(key, sh[q].key - 0.01);
      Shape x;
      x.kind = Shape::Disc;
      x.a = J(j);
      const double depth = std::clamp(d_ref / D(j), 0.85, 1.2);
      x.ra = std::clamp(kMarkerRadius * s * depth, 4.0 * H / 480, 10.0 * H / 480);
      x.rgb = mrgb[k];
      x.shade = ball ? Shade::Ball : Shade::Sticker;
      x.gloss = gloss;
      x.marker = int(k);
      x.key = occl ? key : -1e6 + D(j);
      sh.push_back(x);
      f.centre[k] = x.a;
      f.radius[k] = x.ra;
    }
    for (Shape& x : sh) x.bound(W, H);
    std::vector<std::size_t> order(sh.size());
    for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
    std::stable_sort(order.begin(), order.end(),
                     [&](std::size_t a, std::size_t b) { return sh[a].key > sh[b].key; });
    for (std::size_t i = 0; i < order.size(); ++i) {
      f.shapes.push_back(sh[order[i]]);
      if (sh[order[i]].marker >= 0) f.marker_shape[std::size_t(sh[order[i]].marker)] = int(i);
    }
    return f;
  }

  // Fraction of marker k's disc not covered by anything drawn after it and inside the frame.
  double seen(const Figure& f, std::size_t k) const {
    const int mi = f.marker_shape[k];
    const Shape& m = f.shapes[std::size_t(mi)];
    std::vector<const Shape*> over;
    for (std::size_t i = std::size_t(mi) + 1; i < f.shapes.size(); ++i) {
      const Shape& o = f.shapes[i];
      if (o.x1 < m.x0 || o.x0 > m.x1 || o.y1 < m.y0 || o.y0 > m.y1) continue;
      over.push_back(&o);
    }
    const double r = m.ra;
    const double h = std::min(0.5, r / 10);
    long total = 0, vis = 0;
    for (double dy = -r + h / 2; dy < r; dy += h)
      for (double dx = -r + h / 2; dx < r; dx += h) {
        if (dx * dx + dy * dy > r * r) continue;
        ++total;
        const double x = m.a.x + dx, y = m.a.y + dy;
        if (x < 0 || y < 0 || x >= W || y >= H) continue;
        bool covered = false;
        for (const Shape* o : over)
          if (o->sdf(x, y) < 0) {
            covered = true;
            break;
          }
        if (!covered) ++vis;
      }
    return total ? double(vis) / double(total) : 0;
  }

  FrameTruth truth(std::size_t i) const {
    FrameTruth ft;
    ft.index = i;
    ft.time = t[i];
    ft.bump = bump[i] != 0;
    ft.dropped_before = dropped[i];
    ft.camera_x = cam[i].x, ft.camera_y = cam[i].y;
    const Figure f = figure(t[i], cam[i]);
    for (std::size_t k = 0; k < kMarkerCount; ++k) {
      MarkerTruth m;
      m.x = f.centre[k].x, m.y = f.centre[k].y, m.radius = f.radius[k];
      m.seen = seen(f, k);
      m.visible = m.seen > 0.5;
      ft.markers.push_back(m);
    }
    if (i > 0) {
      const Figure g = figure(t[i - 1], cam[i - 1]);
      for (std::size_t k = 0; k < kMarkerCount; ++k)
        ft.max_move = std::max(ft.max_move, len(f.centre[k] - g.centre[k]));
    }
    for (const Distractor& d : distractors)
      if (t[i] >= d.t0 && t[i] < d.t1) {
        const P2 p = distractor_at(d, t[i]) + cam[i];
        ft.distractors.push_back({p.x, p.y, d.r, d.k});
      }
    return ft;
  }

  void render(std::size_t i, cv::Mat& out) const {
    const Conditions& c = spec.conditions;
    // Background through the camera (sub-pixel shifts).
    const P2 co = cam[i];
    const cv::Matx23d m(1, 0, kMargin - co.x, 0, 1, kMargin - co.y);
    cv::warpAffine(background, out, m, cv::Size(W, H), cv::INTER_LINEAR | cv::WARP_INVERSE_MAP,
                   cv::BORDER_REFLECT);
    // The figure and the distractors, averaged over the exposure when blurred.
    const double exposure = 0.6 / spec.fps;
    int S = 1;
    if (c.blur) {
      const Figure a = figure(t[i] - exposure / 2, co), b = figure(t[i] + exposure / 2, co);
      double mv = 0;
      for (std::size_t k = 0; k < kMarkerCount; ++k)
        mv = std::max(mv, len(a.centre[k] - b.centre[k]));
      S = std::clamp(int(std::ceil(mv / 0.7)), 1, 12);
    }
    cv::Mat acc(H, W, CV_32FC4, cv::Scalar(0, 0, 0, 0));
    cv::Mat sub(H, W, CV_32FC4, cv::Scalar(0, 0, 0, 0));
    cv::Rect box;
    for (int sIdx = 0; sIdx < S; ++sIdx) {
      const double tt = S == 1 ? t[i] : t[i] + exposure * ((sIdx + 0.5) / S - 0.5);
      Figure f = figure(tt, co);
      std::vector<Shape> ds;
      for (const Distractor& d : distractors)
        if (t[i] >= d.t0 && t[i] < d.t1) {
          Shape x;
          x.kind = Shape::Disc;
          x.a = distractor_at(d, tt) + co;
          x.ra = d.r;
          x.rgb = mrgb[d.k];
          x.shade = ball ? Shade::Ball : Shade::Sticker;
          x.gloss = gloss;
          x.bound(W, H);
          ds.push_back(x);
        }
      std::vector<const Shape*> ptrs;
      for (const Shape& x : ds) ptrs.push_back(&x);
      for (const Shape& x : f.shapes) ptrs.push_back(&x);
      cv::Rect fb;
      for (const Shape* x : ptrs)
        if (x->x1 >= x->x0 && x->y1 >= x->y0)
          fb |= cv::Rect(x->x0, x->y0, x->x1 - x->x0 + 1, x->y1 - x->y0 + 1);
      if (S == 1) {
        draw(acc, ptrs, light);
        box = fb;
        break;
      }
      sub(fb).setTo(cv::Scalar(0, 0, 0, 0));
      draw(sub, ptrs, light);
      cv::Mat roi = acc(fb);
      cv::scaleAdd(sub(fb), 1.0 / S, roi, roi);
      box |= fb;
    }
    flatten(acc, out, box);
    // Lighting and noise on the whole frame.
    if (c.lighting || c.noise) {
      double g = 1, cr = 1, cb = 1;
      if (c.lighting) {
        const double tt = t[i];
        g = 1 + gain_a1 * std::sin(2 * kPi * gain_f1 * tt + gain_p1) +
            gain_a2 * std::sin(2 * kPi * gain_f2 * tt + gain_p2);
        g = std::clamp(g, 0.8, 1.2);
        const double cv_ = cast_amp * std::sin(2 * kPi * cast_f * tt + cast_p);
        cr = 1 + cast_r0 + cv_, cb = 1 + cast_b0 - cv_;
      }
      const cv::Mat* nb = nullptr;
      int ox = 0, oy = 0;
      if (c.noise) {
        const std::uint64_t h = spec.seed * 1000003ULL + i * 7919ULL;
        nb = &noise_bank[std::size_t(hash01(h) * double(noise_bank.size())) % noise_bank.size()];
        ox = int(hash01(h + 1) * 63), oy = int(hash01(h + 2) * 63);
      }
      const float kb = float(g * cb), kg = float(g), kr = float(g * cr);
      for (int y = 0; y < H; ++y) {
        cv::Vec3b* o = out.ptr<cv::Vec3b>(y);
        const float* gr = gradient.ptr<float>(y);
        const cv::Vec3s* n = nb ? nb->ptr<cv::Vec3s>(y + oy) + ox : nullptr;
        for (int x = 0; x < W; ++x) {
          const float l = gr[x];
          float b = o[x][0] * kb * l, gg = o[x][1] * kg * l, r = o[x][2] * kr * l;
          if (n) {
            // Brighter pixels are noisier (shot noise): 0.7x at black, 1.3x at white.
            const float lum = (b + gg + r) * (1.f / 765);
            const float k = 0.7f + 0.6f * lum;
            b += n[x][0] * k, gg += n[x][1] * k, r += n[x][2] * k;
          }
          o[x] = cv::Vec3b(cv::saturate_cast<uchar>(b), cv::saturate_cast<uchar>(gg),
                           cv::saturate_cast<uchar>(r));
        }
      }
    }
  }
};

Take::Take(TakeSpec spec, const std::string& msr_dir)
    : impl_(std::make_unique<Impl>(std::move(spec), msr_dir)) {}
Take::~Take() = default;
Take::Take(Take&&) noexcept = default;
Take& Take::operator=(Take&&) noexcept = default;

const TakeSpec& Take::spec() const { return impl_->spec; }
std::size_t Take::frames() const { return impl_->t.size(); }

FrameTruth Take::truth(std::size_t i) const {
  if (i >= frames())
    throw Error("capture take: frame " + std::to_string(i) + " of " + std::to_string(frames()));
  return impl_->truth(i);
}

FrameTruth Take::render(std::size_t i, cv::Mat& bgr) const {
  FrameTruth ft = truth(i);
  impl_->render(i, bgr);
  return ft;
}

MarkerProfile take_profile(const Take& take) {
  MarkerProfile p = suit_profile();
  cv::Mat bgr, f, hsv;
  const FrameTruth t = take.render(0, bgr);
  bgr.convertTo(f, CV_32FC3, 1.0 / 255);
  cv::cvtColor(f, hsv, cv::COLOR_BGR2HSV);
  const double W = take.spec().width, H = take.spec().height;
  for (std::size_t i = 0; i < p.markers.size(); ++i) {
    const MarkerTruth& m = t.markers[i];
    MarkerSpec& s = p.markers[i];
    s.size = std::round(m.radius * 480.0 / H * 10) / 10;
    s.position = std::array<double, 2>{std::clamp(std::round(m.x / W * 1000) / 1000, 0.0, 1.0),
                                       std::clamp(std::round(m.y / H * 1000) / 1000, 0.0, 1.0)};
    if (!m.visible || m.seen < 0.95) continue;
    // The colour as the camera shows it: the median of the pixels well inside the disc, the
    // window kept as wide as the suit's around it.
    std::vector<double> dh, ss, vv;
    const SuitMarker& sm = kSuit[i];
    for (int y = int(m.y - m.radius); y <= int(m.y + m.radius); ++y)
      for (int x = int(m.x - m.radius); x <= int(m.x + m.radius); ++x) {
        if (x < 0 || y < 0 || x >= bgr.cols || y >= bgr.rows) continue;
        if (std::hypot(x + 0.5 - m.x, y + 0.5 - m.y) > m.radius - 1.2) continue;
        const cv::Vec3f q = hsv.at<cv::Vec3f>(y, x);
        double d = q[0] - sm.hue;
        d -= 360 * std::round(d / 360);
        dh.push_back(d), ss.push_back(q[1]), vv.push_back(q[2]);
      }
    if (dh.size() < 5) continue;
    auto med = [](std::vector<double> v) {
      std::nth_element(v.begin(), v.begin() + long(v.size() / 2), v.end());
      return v[v.size() / 2];
    };
    const double shift = med(dh), sat = med(ss);
    const double hw = s.hsv.h_width();
    s.hsv.h_lo = wrap360(std::round((sm.hue + shift - hw) * 10) / 10);
    s.hsv.h_hi = wrap360(std::round((sm.hue + shift + hw) * 10) / 10);
    if (s.hsv.h_hi == 0) s.hsv.h_hi = 360;
    if (sm.sat < 0.5) {
      s.hsv.s_lo = std::max(0.05, std::round((sat - 0.14) * 100) / 100);
      s.hsv.s_hi = std::min(1.0, std::round((sat + 0.2) * 100) / 100);
    } else {
      s.hsv.s_lo = std::max(0.1, std::round((sat - 0.35) * 100) / 100);
    }
  }
  // Markers of one colour keep one window.
  for (std::size_t i = 0; i < p.markers.size(); ++i)
    for (std::size_t j = 0; j < i; ++j)
      if (kSuit[i].hue == kSuit[j].hue && kSuit[i].sat == kSuit[j].sat)
        p.markers[i].hsv = p.markers[j].hsv;
  return p;
}

std::vector<TakeSpec> benchmark_takes(const std::string& msr_dir, Split split, int per_subject,
                                      const Conditions& conditions) {
  const auto entries = msr::list_dataset(msr_dir);
  std::map<int, std::set<int>> actions;  // subject -> actions with a clean recording
  for (const auto& e : entries)
    if (e.in_cvpr12_list) actions[e.id.subject].insert(e.id.action);
  std::vector<TakeSpec> out;
  const bool held = split == Split::HeldOut;
  const auto& subjects = held ? msr::kTestSubjects : msr::kTrainSubjects;
  for (int subject : subjects) {
    const auto& have = actions[subject];
    if (have.empty()) continue;
    for (int n = 0; n < per_subject; ++n) {
      TakeSpec t;
      t.subject = subject;
      t.seed = std::uint64_t((held ? 2000 : 1000) + subject * 10 + n);
      t.conditions = conditions;
      std::mt19937_64 rng(t.seed);
      std::vector<int> cross, other;
      for (int a : have)
        (std::find(kCrossing.begin(), kCrossing.end(), a) != kCrossing.end() ? cross : other)
            .push_back(a);
      std::shuffle(cross.begin(), cross.end(), rng);
      std::shuffle(other.begin(), other.end(), rng);
      if (!cross.empty()) t.actions.push_back(cross[0]);
      for (std::size_t i = 0; t.actions.size() < 3 && i < other.size(); ++i)
        t.actions.push_back(other[i]);
      for (std::size_t i = 1; t.actions.size() < 3 && i < cross.size(); ++i)
        t.actions.push_back(cross[i]);
      std::shuffle(t.actions.begin(), t.actions.end(), rng);
      out.push_back(t);
    }
  }
  if (out.empty()) throw Error(msr_dir + ": no clean MSR Action3D recordings for the benchmark");
  return out;
}

}  // namespace mimic::capture
