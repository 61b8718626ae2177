#include "core/marker_detect.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <limits>
#include <map>

#include "core/error.hpp"

namespace mimic {

namespace {

constexpr int kLutSize = 1 << 15;  // 5 bits per channel
constexpr std::uint8_t kNone = 0xFF;
constexpr double kPi = 3.14159265358979323846;

// Hue distance, degrees, in [0, 180].
double hue_dist(double a, double b) {
  double d = std::fabs(a - b);
  d = std::fmod(d, 360.0);
  return d > 180 ? 360 - d : d;
}

double wrap_hue(double h) {
  h = std::fmod(h, 360.0);
  return h < 0 ? h + 360 : h;
}

void yuv_to_rgb(double y, double u, double v, YuvMatrix m, bool full, double& r, double& g,
                double& b) {
  double yy, cb, cr;
  if (full) {
    yy = y / 255.0;
    cb = (u - 128) / 255.0;
    cr = (v - 128) / 255.0;
  } else {
    yy = (y - 16) / 219.0;
    cb = (u - 128) / 224.0;
    cr = (v - 128) / 224.0;
  }
  double kr, kb;
  if (m == YuvMatrix::BT709)
    kr = 0.2126, kb = 0.0722;
  else
    kr = 0.299, kb = 0.114;
  const double kg = 1 - kr - kb;
  const double rr = yy + 2 * (1 - kr) * cr;
  const double bb = yy + 2 * (1 - kb) * cb;
  const double gg = (yy - kr * rr - kb * bb) / kg;
  r = std::clamp(rr, 0.0, 1.0) * 255;
  g = std::clamp(gg, 0.0, 1.0) * 255;
  b = std::clamp(bb, 0.0, 1.0) * 255;
}

void rgb_to_yuv(double r, double g, double b, YuvMatrix m, bool full, double& y, double& u,
                double& v) {
  double kr, kb;
  if (m == YuvMatrix::BT709)
    kr = 0.2126, kb = 0.0722;
  else
    kr = 0.299, kb = 0.114;
  r /= 255, g /= 255, b /= 255;
  const double yy = kr * r + (1 - kr - kb) * g + kb * b;
  const double cb = (b - yy) / (2 * (1 - kb)), cr = (r - yy) / (2 * (1 - kr));
  if (full) {
    y = yy * 255, u = 128 + cb * 255, v = 128 + cr * 255;
  } else {
    y = 16 + yy * 219, u = 128 + cb * 224, v = 128 + cr * 224;
  }
  y = std::clamp(y, 0.0, 255.0), u = std::clamp(u, 0.0, 255.0), v = std::clamp(v, 0.0, 255.0);
}

// Membership weight of (h, s, v) in a range: 0 outside, rising to 1 within a margin inside it.
double membership(const HsvRange& r, double h, double s, double v) {
  if (!r.contains(h, s, v)) return 0;
  const double hw = r.h_width();
  double w = 1;
  if (hw < 179.5) {
    const double mh = std::max(0.5, std::min(6.0, hw / 2));
    w = std::min(w, (hw - hue_dist(h, r.h_centre())) / mh);
  }
  auto side = [&](double x, double lo, double hi) {
    const double m = std::max(0.01, std::min(0.08, (hi - lo) / 4));
    if (lo > 0.0005) w = std::min(w, (x - lo) / m);
    if (hi < 0.9995) w = std::min(w, (hi - x) / m);
  };
  side(s, r.s_lo, r.s_hi);
  side(v, r.v_lo, r.v_hi);
  return std::clamp(w, 1.0 / 255, 1.0);
}

// Packed RGB family: bytes per pixel and offsets of R, G, B.
template <int BPP, int RO, int GO, int BO>
struct PackedReader {
  const std::uint8_t* base;
  int stride;
  static constexpr bool kYuv = false;
  explicit PackedReader(const ImageView& im) : base(im.data[0]), stride(im.stride[0]) {}
  const std::uint8_t* row(int y) const { return base + std::ptrdiff_t(y) * stride; }
  int key(int x, int y) const {
    const std::uint8_t* p = row(y) + x * BPP;
    return ((p[RO] >> 3) << 10) | ((p[GO] >> 3) << 5) | (p[BO] >> 3);
  }
  int fine_key(int x, int y) const { return key(x, y); }
  void prefetch(int x, int y) const { __builtin_prefetch(row(y) + x * BPP); }
  void channels(int x, int y, int& a, int& b, int& c) const {
    const std::uint8_t* p = row(y) + x * BPP;
    a = p[RO], b = p[GO], c = p[BO];
  }
};

// Chroma at a luma pixel by bilinear interpolation of the 2x2-subsampled plane. A chroma sample
// is either centred between two luma samples (taps 3/4, 1/4) or co-sited with the even one (taps
// 1 on even pixels, 1/2, 1/2 on odd ones), per direction. `step` is 1 for planar, 2 for
// interleaved planes.
struct ChromaSampler {
  int cw, ch;
  bool hcos, vcos;
  static void taps(int x, bool cosited, int n, int& i, int& i2, int& wa, int& wb) {
    i = x >> 1;
    if (cosited) {
      i2 = std::min(i + 1, n - 1);
      wa = (x & 1) ? 2 : 4;
    } else {
      i2 = (x & 1) ? std::min(i + 1, n - 1) : std::max(i - 1, 0);
      wa = 3;
    }
    wb = 4 - wa;
  }
  int at(const std::uint8_t* p, int stride, int step, int x, int y) const {
    int i, i2, wa, wb, j, j2, va, vb;
    taps(x, hcos, cw, i, i2, wa, wb);
    taps(y, vcos, ch, j, j2, va, vb);
    const std::uint8_t* r1 = p + std::ptrdiff_t(j) * stride;
    const std::uint8_t* r2 = p + std::ptrdiff_t(j2) * stride;
    const int top = wa * r1[i * step] + wb * r1[i2 * step];
    const int bot = wa * r2[i * step] + wb * r2[i2 * step];
    return (va * top + vb * bot + 8) >> 4;
  }
};

// I420 (planes Y, U, V) and YV12 (planes Y, V, U): UPLANE/VPLANE say which plane holds which.
template <int UPLANE, int VPLANE>
struct PlanarReader {
  const std::uint8_t* y_;
  const std::uint8_t* u_;
  const std::uint8_t* v_;
  int sy, su, sv;
  ChromaSampler cs;
  static constexpr bool kYuv = true;
  explicit PlanarReader(const ImageView& im)
      : y_(im.data[0]),
        u_(im.data[UPLANE]),
        v_(im.data[VPLANE]),
        sy(im.stride[0]),
        su(im.stride[UPLANE]),
        sv(im.stride[VPLANE]),
        cs{(im.width + 1) / 2, (im.height + 1) / 2, im.chroma_h_cosited, im.chroma_v_cosited} {}
  void prefetch(int x, int y) const {
    __builtin_prefetch(y_ + std::ptrdiff_t(y) * sy + x);
    __builtin_prefetch(u_ + std::ptrdiff_t(y >> 1) * su + (x >> 1));
    __builtin_prefetch(v_ + std::ptrdiff_t(y >> 1) * sv + (x >> 1));
  }
  int fine_key(int x, int y) const {
    const int Y = y_[std::ptrdiff_t(y) * sy + x];
    const int U = cs.at(u_, su, 1, x, y), V = cs.at(v_, sv, 1, x, y);
    return ((Y >> 3) << 10) | ((U >> 3) << 5) | (V >> 3);
  }
  int key(int x, int y) const {
    const int Y = y_[std::ptrdiff_t(y) * sy + x];
    const int U = u_[std::ptrdiff_t(y >> 1) * su + (x >> 1)];
    const int V = v_[std::ptrdiff_t(y >> 1) * sv + (x >> 1)];
    return ((Y >> 3) << 10) | ((U >> 3) << 5) | (V >> 3);
  }
  void channels(int x, int y, int& a, int& b, int& c) const {
    a = y_[std::ptrdiff_t(y) * sy + x];
    b = u_[std::ptrdiff_t(y >> 1) * su + (x >> 1)];
    c = v_[std::ptrdiff_t(y >> 1) * sv + (x >> 1)];
  }
};

// NV12 (UV interleaved) and NV21 (VU).
template <int UO, int VO>
struct SemiPlanarReader {
  const std::uint8_t* y_;
  const std::uint8_t* uv_;
  int sy, suv;
  ChromaSampler cs;
  static constexpr bool kYuv = true;
  explicit SemiPlanarReader(const ImageView& im)
      : y_(im.data[0]),
        uv_(im.data[1]),
        sy(im.stride[0]),
        suv(im.stride[1]),
        cs{(im.width + 1) / 2, (im.height + 1) / 2, im.chroma_h_cosited, im.chroma_v_cosited} {}
  void prefetch(int x, int y) const {
    __builtin_prefetch(y_ + std::ptrdiff_t(y) * sy + x);
    __builtin_prefetch(uv_ + std::ptrdiff_t(y >> 1) * suv + (x & ~1));
  }
  int fine_key(int x, int y) const {
    const int Y = y_[std::ptrdiff_t(y) * sy + x];
    const int U = cs.at(uv_ + UO, suv, 2, x, y), V = cs.at(uv_ + VO, suv, 2, x, y);
    return ((Y >> 3) << 10) | ((U >> 3) << 5) | (V >> 3);
  }
  int key(int x, int y) const {
    const int Y = y_[std::ptrdiff_t(y) * sy + x];
    const std::uint8_t* c = uv_ + std::ptrdiff_t(y >> 1) * suv + (x & ~1);
    return ((Y >> 3) << 10) | ((c[UO] >> 3) << 5) | (c[VO] >> 3);
  }
  void channels(int x, int y, int& a, int& b, int& c) const {
    a = y_[std::ptrdiff_t(y) * sy + x];
    const std::uint8_t* p = uv_ + std::ptrdiff_t(y >> 1) * suv + (x & ~1);
    b = p[UO], c = p[VO];
  }
};

struct Blob {
  double sw = 0, sx = 0, sy = 0, sxx = 0, syy = 0, sxy = 0;
  int n = 0;
  int x0 = 0, y0 = 0, x1 = 0, y1 = 0;
  long long c0 = 0, c1 = 0, c2 = 0;
  bool oversize = false;
  // Derived.
  double cx = 0, cy = 0, conf = 0, radius = 0, elong = 0, fill = 0;
  bool taken = false;
};

struct Track {
  bool ever = false;
  int lost = 1 << 20;  // frames since last seen (0 = seen in the previous frame)
  double x = 0, y = 0, vx = 0, vy = 0;
};

// A place where a blob of a class's colour was seen and not taken by any marker.
struct Spot {
  double x = 0, y = 0;
  int hits = 0;
  std::uint64_t last = 0;
};

struct ColourClass {
  HsvRange base;           // from the profile
  HsvRange current;        // after drift adaptation
  double base_radius = 6;  // profile size (at the profile's frame height)
  double radius = 6;       // expected radius in this frame
  double area_ref = 0;     // expected blob area (pixels) of a fully seen marker, learned
  int area_samples = 0;
  double warea_ref = 0;     // the same as a sum of membership weights (/255): the seen fraction
                            // is measured with it, as weights fall on the blurred edges
  std::vector<Spot> spots;  // stray blobs of this colour (clutter)
  std::vector<std::size_t> members;
  // Drift adaptation state.
  bool ref_set = false;
  double ref_h = 0, ref_s = 0, ref_v = 0;
  double ema_h = 0, ema_s = 0, ema_v = 0;
  double applied_dh = 0, applied_ds = 0, applied_dv = 0;
  int since_rebuild = 0;
};

}  // namespace

bool ImageView::planar_yuv() const {
  return format == PixelFormat::I420 || format == PixelFormat::YV12 ||
         format == PixelFormat::NV12 || format == PixelFormat::NV21;
}

ImageView packed_view(PixelFormat format, std::uint8_t* data, int width, int height, int stride) {
  ImageView v;
  v.format = format;
  v.width = width;
  v.height = height;
  v.data[0] = data;
  v.stride[0] = stride;
  return v;
}

const char* to_string(PixelFormat f) {
  switch (f) {
    case PixelFormat::RGB:
      return "RGB";
    case PixelFormat::BGR:
      return "BGR";
    case PixelFormat::RGBx:
      return "RGBx";
    case PixelFormat::BGRx:
      return "BGRx";
    case PixelFormat::xRGB:
      return "xRGB";
    case PixelFormat::xBGR:
      return "xBGR";
    case PixelFormat::RGBA:
      return "RGBA";
    case PixelFormat::BGRA:
      return "BGRA";
    case PixelFormat::ARGB:
      return "ARGB";
    case PixelFormat::ABGR:
      return "ABGR";
    case PixelFormat::I420:
      return "I420";
    case PixelFormat::YV12:
      return "YV12";
    case PixelFormat::NV12:
      return "NV12";
    case PixelFormat::NV21:
      return "NV21";
  }
  return "?";
}

struct MarkerDetector::Impl {
  MarkerProfile profile;
  DetectorOptions opt;
  std::vector<ColourClass> classes;
  std::vector<std::uint8_t> class_of_marker;
  std::vector<Track> tracks;
  std::vector<MarkerResult> results;

  // Lookup tables: entry = class << 8 | weight; class kNone = no marker colour.
  std::vector<std::uint16_t> lut_rgb, lut_yuv;
  bool rgb_valid = false, yuv_valid = false;
  YuvMatrix yuv_matrix = YuvMatrix::BT601;
  bool yuv_full = false;

  // Per-frame scratch.
  std::vector<std::uint8_t> visited;
  std::uint8_t stamp = 0;
  int vw = 0, vh = 0;
  std::vector<std::array<int, 2>> stack;
  std::vector<std::vector<Blob>> cands;
  std::uint64_t frame_no = 0;

  std::uint64_t reset_frame = 0;

  void reset_tracks() {
    reset_frame = frame_no;
    for (auto& t : tracks) t = Track{};
    for (auto& r : results) r = MarkerResult{};
  }

  Impl(MarkerProfile p, DetectorOptions o) : profile(std::move(p)), opt(o) { build_classes(); }

  void build_classes() {
    classes.clear();
    class_of_marker.assign(profile.markers.size(), 0);
    for (std::size_t k = 0; k < profile.markers.size(); ++k) {
      const MarkerSpec& m = profile.markers[k];
      std::size_t c = 0;
      while (c < classes.size() && !(classes[c].base == m.hsv)) ++c;
      if (c == classes.size()) {
        ColourClass cc;
        cc.base = cc.current = m.hsv;
        classes.push_back(cc);
      }
      classes[c].members.push_back(k);
      class_of_marker[k] = std::uint8_t(c);
    }
    for (auto& c : classes) {
      if (int(c.members.size()) > opt.max_markers_per_colour) {
        std::string names;
        for (auto k : c.members) names += (names.empty() ? "" : ", ") + profile.markers[k].name;
        throw Error("marker profile: " + std::to_string(c.members.size()) +
                    " markers share one colour (" + names + "), more than max-markers-per-colour=" +
                    std::to_string(opt.max_markers_per_colour));
      }
      double r = 0;
      for (auto k : c.members) r += profile.markers[k].size;
      c.base_radius = c.radius = r / double(c.members.size());
      c.area_ref = kPi * c.radius * c.radius;
    }
    vw = vh = 0;
    tracks.assign(profile.markers.size(), Track{});
    results.assign(profile.markers.size(), MarkerResult{});
    cands.assign(classes.size(), {});
    rgb_valid = yuv_valid = false;
  }

  void build_lut(bool yuv) {
    std::vector<std::uint16_t>& lut = yuv ? lut_yuv : lut_rgb;
    lut.assign(kLutSize, std::uint16_t(kNone << 8));
    for (int i = 0; i < kLutSize; ++i) {
      const double a = ((i >> 10) & 31) * 8 + 4, b = ((i >> 5) & 31) * 8 + 4, c = (i & 31) * 8 + 4;
      double r = a, g = b, bl = c;
      if (yuv) yuv_to_rgb(a, b, c, yuv_matrix, yuv_full, r, g, bl);
      double h, s, v;
      rgb_to_hsv(r, g, bl, h, s, v);
      double best = 0;
      int best_c = kNone;
      for (std::size_t k = 0; k < classes.size(); ++k) {
        const double w = membership(classes[k].current, h, s, v);
        if (w > best) best = w, best_c = int(k);
      }
      if (best_c != kNone) {
        // Weight ~ chroma (s * v): an anti-aliased edge pixel mixing the marker with an
        // unsaturated surround weighs by how much of it the marker covers.
        const int w8 = std::clamp(int(std::lround(best * s * v * 255)), 1, 255);
        lut[std::size_t(i)] = std::uint16_t((best_c << 8) | w8);
      }
    }
    (yuv ? yuv_valid : rgb_valid) = true;
  }

  void begin_frame(const ImageView& im) {
    ++frame_no;
    if (im.width != vw || im.height != vh) {
      const double old_h = vh;
      vw = im.width, vh = im.height;
      // Sizes follow the frame height when the profile says at which height they were measured.
      const double scale = profile.frame_height > 0 ? vh / profile.frame_height : 1.0;
      for (auto& c : classes) {
        c.radius = std::max(1.0, c.base_radius * scale);
        if (old_h <= 0 || c.area_samples == 0)
          c.area_ref = kPi * c.radius * c.radius;
        else
          c.area_ref *= (vh / old_h) * (vh / old_h);
        c.spots.clear();
      }
      if (old_h > 0) reset_tracks();
      visited.assign(std::size_t(vw) * std::size_t(vh), 0);
      stamp = 0;
    }
    if (++stamp == 0) {
      std::fill(visited.begin(), visited.end(), 0);
      stamp = 1;
    }
    if (im.planar_yuv()) {
      if (!yuv_valid || im.matrix != yuv_matrix || im.full_range != yuv_full) {
        yuv_matrix = im.matrix;
        yuv_full = im.full_range;
        build_lut(true);
      }
    } else if (!rgb_valid) {
      build_lut(false);
    }
    for (auto& c : cands) c.clear();
  }

  // Flood fill of class `cls` from (sx, sy), bounded to max_n pixels.
  template <class R>
  void fill(const R& rd, const std::uint16_t* lut, int sx, int sy, int cls, int max_n, Blob& b) {
    const int W = vw, H = vh;
    stack.clear();
    stack.push_back({sx, sy});
    b.x0 = b.x1 = sx;
    b.y0 = b.y1 = sy;
    auto member = [&](int x, int y) -> int {
      const std::uint16_t e = lut[rd.fine_key(x, y)];
      return (e >> 8) == cls ? (e & 0xFF) : 0;
    };
    while (!stack.empty()) {
      const auto [x, y] = stack.back();
      stack.pop_back();
      std::uint8_t* vrow = visited.data() + std::size_t(y) * std::size_t(W);
      if (vrow[x] == stamp || !member(x, y)) continue;
      int xl = x, xr = x;
      while (xl > 0 && vrow[xl - 1] != stamp && member(xl - 1, y)) --xl;
      while (xr < W - 1 && vrow[xr + 1] != stamp && member(xr + 1, y)) ++xr;
      const double fy = y;
      for (int i = xl; i <= xr; ++i) {
        vrow[i] = stamp;
        const double w = member(i, y);
        const double fx = i;
        b.sw += w;
        b.sx += w * fx;
        b.sy += w * fy;
        b.sxx += w * fx * fx;
        b.syy += w * fy * fy;
        b.sxy += w * fx * fy;
        int c0, c1, c2;
        rd.channels(i, y, c0, c1, c2);
        b.c0 += c0, b.c1 += c1, b.c2 += c2;
      }
      b.n += xr - xl + 1;
      b.x0 = std::min(b.x0, xl), b.x1 = std::max(b.x1, xr);
      b.y0 = std::min(b.y0, y), b.y1 = std::max(b.y1, y);
      if (b.n > max_n) {
        b.oversize = true;
        return;
      }
      for (int ny : {y - 1, y + 1}) {
        if (ny < 0 || ny >= H) continue;
        const std::uint8_t* nrow = visited.data() + std::size_t(ny) * std::size_t(W);
        bool prev = false;
        for (int i = xl; i <= xr; ++i) {
          const bool m = nrow[i] != stamp && member(i, ny);
          if (m && !prev) stack.push_back({i, ny});
          prev = m;
        }
      }
    }
  }

  void score(Blob& b, double area_ref) const {
    b.conf = 0;
    if (b.oversize || b.n < 3 || b.sw <= 0) return;
    const double mx = b.sx / b.sw, my = b.sy / b.sw;
    b.cx = mx + 0.5;
    b.cy = my + 0.5;
    const double vxx = b.sxx / b.sw - mx * mx + 1.0 / 12, vyy = b.syy / b.sw - my * my + 1.0 / 12;
    const double vxy = b.sxy / b.sw - mx * my;
    const double tr = vxx + vyy, det = std::max(1e-9, vxx * vyy - vxy * vxy);
    const double disc = std::sqrt(std::max(0.0, tr * tr / 4 - det));
    const double l1 = tr / 2 + disc, l2 = std::max(1e-9, tr / 2 - disc);
    const double elong = std::sqrt(l2 / l1);
    const double fill = double(b.n) / (4 * kPi * std::sqrt(det));
    const double q = std::log(double(b.n) / area_ref);
    const double size_s = std::exp(-q * q / (2 * 0.55 * 0.55));
    const double shape_s = std::pow(elong, 0.7) * std::min(fill, 1.0 / fill);
    b.elong = elong;
    b.fill = fill;
    const double colour_s = b.sw / (255.0 * b.n);
    b.conf = std::clamp(size_s * shape_s * std::sqrt(colour_s), 0.0, 1.0);
    b.radius = std::sqrt(double(b.n) / kPi);
  }

  // Grid scan of a rectangle; seeds fills for classes whose bit is set in `want`.
  template <class R>
  void scan(const R& rd, const std::uint16_t* lut, int x0, int y0, int x1, int y1, int step,
            const std::vector<char>& want) {
    x0 = std::max(0, x0), y0 = std::max(0, y0);
    x1 = std::min(vw - 1, x1), y1 = std::min(vh - 1, y1);
    const int off = step / 2;
    // Align the grid to the frame so overlapping windows probe the same pixels.
    const int gx0 = x0 + ((off - x0) % step + step) % step;
    const int gy0 = y0 + ((off - y0) % step + step) % step;
    for (int y = gy0; y <= y1; y += step) {
      const std::uint8_t* vrow = visited.data() + std::size_t(y) * std::size_t(vw);
      // Ask for the next probed row while this one is read: the probes are memory bound.
      const int yn = y + step;
      if (yn <= y1)
        for (int x = gx0; x <= x1; x += 16) rd.prefetch(x, yn);
      for (int x = gx0; x <= x1; x += step) {
        const std::uint16_t e = lut[rd.key(x, y)];
        const int c = e >> 8;
        if (c == kNone || !want[std::size_t(c)] || vrow[x] == stamp) continue;
        const ColourClass& cc = classes[std::size_t(c)];
        Blob b;
        const int max_n = int(30 * kPi * cc.radius * cc.radius) + 64;
        fill(rd, lut, x, y, c, max_n, b);
        score(b, cc.area_ref);
        if (b.n >= 3) cands[std::size_t(c)].push_back(b);
      }
    }
  }

  static constexpr int kLostLong = 90;  // frames: after that a marker is searched for afresh

  // How far from its coasted prediction a lost marker may be taken again.
  double lost_gate(const ColourClass& cc, const Track& t, double diag) const {
    return std::min(opt.search_radius + 1.0 * cc.radius * t.lost, 0.35 * diag);
  }

  static int step_for(double r) { return std::clamp(int(std::floor(r)), 1, 16); }

  // Assignment of candidates to the members of one class (minimum total cost, exhaustive: a
  // class has at most max-markers-per-colour members and we keep at most 8 candidates).
  struct Want {
    std::size_t marker;
    double px, py;       // prediction
    double gate;         // max distance; infinity = anywhere
    double dist_w;       // weight of the distance term
    bool avoid_clutter;  // may not take a blob at a known stray-blob spot
  };

  void assign(const std::vector<Want>& wants, const std::vector<Blob*>& cs,
              const std::vector<char>& clutter, std::vector<int>& best) {
    const std::size_t n = wants.size(), m = cs.size();
    std::vector<double> cost(n * m, std::numeric_limits<double>::infinity());
    for (std::size_t i = 0; i < n; ++i)
      for (std::size_t j = 0; j < m; ++j) {
        const double d = std::hypot(cs[j]->cx - wants[i].px, cs[j]->cy - wants[i].py);
        if (d > wants[i].gate || (wants[i].avoid_clutter && clutter[j])) continue;
        const double dn = std::isfinite(wants[i].gate) ? d / wants[i].gate : 0.0;
        cost[i * m + j] = wants[i].dist_w * dn * dn + (1 - cs[j]->conf);
      }
    const double miss = 1.5;
    best.assign(n, -1);
    std::vector<int> cur(n, -1);
    std::vector<char> used(m, 0);
    double best_cost = std::numeric_limits<double>::infinity();
    auto rec = [&](auto&& self, std::size_t i, double acc) -> void {
      if (acc >= best_cost) return;
      if (i == n) {
        best_cost = acc;
        best = cur;
        return;
      }
      for (std::size_t j = 0; j < m; ++j) {
        if (used[j] || !std::isfinite(cost[i * m + j])) continue;
        used[j] = 1;
        cur[i] = int(j);
        self(self, i + 1, acc + cost[i * m + j]);
        used[j] = 0;
      }
      cur[i] = -1;
      self(self, i + 1, acc + miss);
    };
    rec(rec, 0, 0.0);
  }

  void adapt(ColourClass& cc, const Blob& b, bool yuv) {
    if (profile.adapt <= 0 || b.n <= 0) return;
    double r = double(b.c0) / b.n, g = double(b.c1) / b.n, bl = double(b.c2) / b.n;
    if (yuv) yuv_to_rgb(r, g, bl, yuv_matrix, yuv_full, r, g, bl);
    double h, s, v;
    rgb_to_hsv(r, g, bl, h, s, v);
    if (!cc.ref_set) {
      cc.ref_set = true;
      cc.ref_h = cc.ema_h = h, cc.ref_s = cc.ema_s = s, cc.ref_v = cc.ema_v = v;
      return;
    }
    const double a = profile.adapt;
    double dh = h - cc.ema_h;
    if (dh > 180) dh -= 360;
    if (dh < -180) dh += 360;
    cc.ema_h = wrap_hue(cc.ema_h + a * dh);
    cc.ema_s += a * (s - cc.ema_s);
    cc.ema_v += a * (v - cc.ema_v);
  }

  // Applies the accumulated drift to the class windows; true when a table must be rebuilt.
  bool apply_drift(ColourClass& cc) {
    if (!cc.ref_set || profile.adapt <= 0) return false;
    if (++cc.since_rebuild < 10) return false;
    double dh = cc.ema_h - cc.ref_h;
    if (dh > 180) dh -= 360;
    if (dh < -180) dh += 360;
    dh = std::clamp(dh, -10.0, 10.0);
    const double ds = std::clamp(cc.ema_s - cc.ref_s, -0.2, 0.2);
    const double dv = std::clamp(cc.ema_v - cc.ref_v, -0.3, 0.3);
    if (std::fabs(dh - cc.applied_dh) < 2 && std::fabs(ds - cc.applied_ds) < 0.03 &&
        std::fabs(dv - cc.applied_dv) < 0.03)
      return false;
    cc.applied_dh = dh, cc.applied_ds = ds, cc.applied_dv = dv;
    cc.since_rebuild = 0;
    HsvRange r = cc.base;
    if (r.h_width() < 179.5) {
      r.h_lo = wrap_hue(r.h_lo + dh);
      r.h_hi = wrap_hue(r.h_hi + dh);
      if (r.h_hi == 0) r.h_hi = 360;
    }
    auto shift = [](double& lo, double& hi, double d) {
      if (lo > 0.0005) lo = std::clamp(lo + d, 0.0, 1.0);
      if (hi < 0.9995) hi = std::clamp(hi + d, 0.0, 1.0);
    };
    shift(r.s_lo, r.s_hi, ds);
    shift(r.v_lo, r.v_hi, dv);
    cc.current = r;
    return true;
  }

  template <class R>
  void run(const ImageView& im) {
    const R rd(im);
    const bool yuv = R::kYuv;
    const std::uint16_t* lut = yuv ? lut_yuv.data() : lut_rgb.data();
    const std::size_t nc = classes.size();
    std::vector<char> want(nc, 0);
    // 1. Windows: around the prediction of a marker seen in the previous frame; around the
    //    coasted prediction of one lost not long ago (as wide as its gate); around the rest
    //    position of one never seen. Wide windows are searched every 4th frame only.
    const double diag = std::hypot(double(vw), double(vh));
    const bool sparse_frame = (frame_no - reset_frame) % 4 == 1;
    // All colours every 16th frame, to keep the map of stray blobs current.
    bool full = (frame_no - reset_frame) % 16 == 1;
    std::vector<char> full_want(nc, full ? 1 : 0);
    for (std::size_t c = 0; c < nc; ++c) {
      const ColourClass& cc = classes[c];
      std::fill(want.begin(), want.end(), 0);
      want[c] = 1;
      const int step = step_for(cc.radius);
      for (std::size_t k : cc.members) {
        const Track& t = tracks[k];
        const MarkerSpec& spec = profile.markers[k];
        double px, py, half;
        if (t.lost == 0) {
          px = t.x + t.vx, py = t.y + t.vy;
          half = opt.search_radius + 2 * cc.radius;
        } else if (t.ever && t.lost < kLostLong) {
          const double coast = std::min(t.lost, 8);
          px = t.x + t.vx * (coast + 1), py = t.y + t.vy * (coast + 1);
          half = lost_gate(cc, t, diag) + 2 * cc.radius;
          if (half > 0.25 * diag && !sparse_frame) continue;
        } else if (spec.position) {
          if (!sparse_frame) continue;
          px = (*spec.position)[0] * vw, py = (*spec.position)[1] * vh;
          half = 0.25 * diag + 2 * cc.radius;
        } else {
          if (sparse_frame) full_want[c] = 1, full = true;
          continue;
        }
        if (full_want[c]) continue;  // the whole frame is searched anyway
        scan(rd, lut, int(px - half), int(py - half), int(px + half), int(py + half), step, want);
      }
    }
    // 2. The whole frame, when needed.
    if (full) {
      int full_step = 1 << 20;
      for (std::size_t c = 0; c < nc; ++c)
        if (full_want[c]) full_step = std::min(full_step, step_for(classes[c].radius));
      scan(rd, lut, 0, 0, vw - 1, vh - 1, full_step, full_want);
    }

    // 3. Assignment per class.
    std::vector<Want> wants;
    std::vector<Blob*> cs;
    std::vector<int> best;
    bool rebuild = false;
    for (std::size_t c = 0; c < nc; ++c) {
      ColourClass& cc = classes[c];
      auto& all = cands[c];
      cs.clear();
      for (Blob& b : all)
        if (b.conf >= opt.min_confidence) cs.push_back(&b);
      std::sort(cs.begin(), cs.end(),
                [](const Blob* a, const Blob* b) { return a->conf > b->conf; });
      if (cs.size() > 8) cs.resize(8);
      std::vector<char> clutter(cs.size(), 0);
      for (std::size_t j = 0; j < cs.size(); ++j)
        for (const Spot& sp : cc.spots)
          if (sp.hits >= 3 && std::hypot(sp.x - cs[j]->cx, sp.y - cs[j]->cy) < 2.0) clutter[j] = 1;
      wants.clear();
      for (std::size_t k : cc.members) {
        const Track& t = tracks[k];
        const MarkerSpec& spec = profile.markers[k];
        Want w{k, 0, 0, std::numeric_limits<double>::infinity(), 1.0, true};
        if (t.lost == 0) {
          // Tracked: around the constant-velocity prediction.
          w.px = t.x + t.vx, w.py = t.y + t.vy;
          w.gate = opt.search_radius;
          w.avoid_clutter = false;
        } else if (t.ever && t.lost < kLostLong) {
          // Lost: coast on the last velocity for a few frames; the gate grows with the time
          // missing, so a blob far away (a stray of the same colour) is not taken.
          const double coast = std::min(t.lost, 8);
          w.px = t.x + t.vx * (coast + 1), w.py = t.y + t.vy * (coast + 1);
          w.gate = lost_gate(cc, t, diag);
        } else if (spec.position) {
          // Never seen (or lost long ago): near the profile's rest position.
          w.px = (*spec.position)[0] * vw, w.py = (*spec.position)[1] * vh;
          w.gate = 0.25 * diag;
          w.dist_w = 0.5;
        } else {
          w.px = w.py = 0;
          w.dist_w = 0;
        }
        wants.push_back(w);
      }
      assign(wants, cs, clutter, best);
      // Markers acquired with no position to go by: keep profile order left to right.
      {
        std::vector<std::size_t> free_i;
        for (std::size_t i = 0; i < wants.size(); ++i)
          if (wants[i].dist_w == 0 && best[i] >= 0) free_i.push_back(i);
        std::vector<int> js;
        for (auto i : free_i) js.push_back(best[i]);
        std::sort(js.begin(), js.end(),
                  [&](int a, int b) { return cs[std::size_t(a)]->cx < cs[std::size_t(b)]->cx; });
        for (std::size_t q = 0; q < free_i.size(); ++q) best[free_i[q]] = js[q];
      }
      for (std::size_t i = 0; i < wants.size(); ++i) {
        const std::size_t k = wants[i].marker;
        Track& t = tracks[k];
        MarkerResult& res = results[k];
        if (best[i] < 0) {
          res = MarkerResult{};
          if (t.lost < (1 << 20)) ++t.lost;
          continue;
        }
        Blob& b = *cs[std::size_t(best[i])];
        b.taken = true;
        if (t.lost == 0) {
          t.vx = 0.5 * t.vx + 0.5 * (b.cx - t.x);
          t.vy = 0.5 * t.vy + 0.5 * (b.cy - t.y);
        } else if (t.ever && t.lost < 8) {
          t.vx = (b.cx - t.x) / (t.lost + 1);
          t.vy = (b.cy - t.y) / (t.lost + 1);
        } else {
          t.vx = t.vy = 0;
        }
        t.x = b.cx, t.y = b.cy, t.lost = 0, t.ever = true;
        // Tracked either way; reported only when enough of the disc is seen.
        const double seen_n = double(b.n) / cc.area_ref;
        const double seen = cc.area_samples >= 3 ? b.sw / 255.0 / cc.warea_ref : seen_n;
        res.x = b.cx, res.y = b.cy, res.confidence = b.conf, res.radius = b.radius;
        res.seen = seen;
        res.visible = seen >= opt.min_seen_fraction;
        if (!res.visible) res.confidence = 0;
        // Learn the area of a fully seen marker from round, plausible blobs.
        if (b.elong > 0.85 && b.fill > 0.85 && b.fill < 1.2 && seen_n > 0.7 && seen_n < 1.4) {
          const double a = cc.area_samples < 10 ? 0.3 : 0.05;
          cc.area_ref += a * (double(b.n) - cc.area_ref);
          if (cc.area_samples == 0)
            cc.warea_ref = b.sw / 255.0;
          else
            cc.warea_ref += a * (b.sw / 255.0 - cc.warea_ref);
          ++cc.area_samples;
        }
        adapt(cc, b, yuv);
      }
      // Remember stray blobs that no marker took.
      for (Blob& b : all) {
        if (b.taken || b.conf < opt.min_confidence) continue;
        bool matched = false;
        for (Spot& sp : cc.spots)
          if (std::hypot(sp.x - b.cx, sp.y - b.cy) < 2.0) {
            sp.hits = std::min(sp.hits + 1, 1000);
            sp.last = frame_no;
            matched = true;
            break;
          }
        if (!matched && cc.spots.size() < 64) cc.spots.push_back({b.cx, b.cy, 1, frame_no});
      }
      std::erase_if(cc.spots, [&](const Spot& sp) { return frame_no - sp.last > 600; });
      if (apply_drift(cc)) rebuild = true;
    }
    if (rebuild) rgb_valid = yuv_valid = false;
  }

  void detect(const ImageView& im) {
    if (im.width <= 0 || im.height <= 0 || !im.data[0])
      throw Error("marker detection: empty image");
    if (im.planar_yuv() && (!im.data[1] || (!im.data[2] && (im.format == PixelFormat::I420 ||
                                                            im.format == PixelFormat::YV12))))
      throw Error(std::string("marker detection: missing planes for ") + to_string(im.format));
    begin_frame(im);
    switch (im.format) {
      case PixelFormat::RGB:
        run<PackedReader<3, 0, 1, 2>>(im);
        break;
      case PixelFormat::BGR:
        run<PackedReader<3, 2, 1, 0>>(im);
        break;
      case PixelFormat::RGBx:
      case PixelFormat::RGBA:
        run<PackedReader<4, 0, 1, 2>>(im);
        break;
      case PixelFormat::BGRx:
      case PixelFormat::BGRA:
        run<PackedReader<4, 2, 1, 0>>(im);
        break;
      case PixelFormat::xRGB:
      case PixelFormat::ARGB:
        run<PackedReader<4, 1, 2, 3>>(im);
        break;
      case PixelFormat::xBGR:
      case PixelFormat::ABGR:
        run<PackedReader<4, 3, 2, 1>>(im);
        break;
      case PixelFormat::I420:
        run<PlanarReader<1, 2>>(im);
        break;
      case PixelFormat::YV12:
        run<PlanarReader<2, 1>>(im);
        break;
      case PixelFormat::NV12:
        run<SemiPlanarReader<0, 1>>(im);
        break;
      case PixelFormat::NV21:
        run<SemiPlanarReader<1, 0>>(im);
        break;
    }
  }
};

MarkerDetector::MarkerDetector(MarkerProfile profile, DetectorOptions options)
    : impl_(std::make_unique<Impl>(std::move(profile), options)) {}
MarkerDetector::~MarkerDetector() = default;
MarkerDetector::MarkerDetector(MarkerDetector&&) noexcept = default;
MarkerDetector& MarkerDetector::operator=(MarkerDetector&&) noexcept = default;

const MarkerProfile& MarkerDetector::profile() const { return impl_->profile; }
const DetectorOptions& MarkerDetector::options() const { return impl_->opt; }

void MarkerDetector::set_options(const DetectorOptions& options) {
  const int old_max = impl_->opt.max_markers_per_colour;
  impl_->opt = options;
  if (options.max_markers_per_colour != old_max) {
    for (const auto& c : impl_->classes)
      if (int(c.members.size()) > options.max_markers_per_colour) {
        impl_->opt.max_markers_per_colour = old_max;
        throw Error("marker profile: " + std::to_string(c.members.size()) +
                    " markers share one colour, more than max-markers-per-colour=" +
                    std::to_string(options.max_markers_per_colour));
      }
  }
}

void MarkerDetector::reset() { impl_->reset_tracks(); }

const std::vector<MarkerResult>& MarkerDetector::detect(const ImageView& image) {
  impl_->detect(image);
  return impl_->results;
}

HsvRange MarkerDetector::current_range(std::size_t k) const {
  return impl_->classes.at(impl_->class_of_marker.at(k)).current;
}

// ---- drawing ----

namespace {

struct Painter {
  const ImageView& im;
  void put(int x, int y, int r, int g, int b) const {
    if (x < 0 || y < 0 || x >= im.width || y >= im.height) return;
    auto set4 = [&](int bpp, int ro, int go, int bo) {
      std::uint8_t* p = im.data[0] + std::ptrdiff_t(y) * im.stride[0] + x * bpp;
      p[ro] = std::uint8_t(r), p[go] = std::uint8_t(g), p[bo] = std::uint8_t(b);
    };
    double Y, U, V;
    switch (im.format) {
      case PixelFormat::RGB:
        set4(3, 0, 1, 2);
        return;
      case PixelFormat::BGR:
        set4(3, 2, 1, 0);
        return;
      case PixelFormat::RGBx:
      case PixelFormat::RGBA:
        set4(4, 0, 1, 2);
        return;
      case PixelFormat::BGRx:
      case PixelFormat::BGRA:
        set4(4, 2, 1, 0);
        return;
      case PixelFormat::xRGB:
      case PixelFormat::ARGB:
        set4(4, 1, 2, 3);
        return;
      case PixelFormat::xBGR:
      case PixelFormat::ABGR:
        set4(4, 3, 2, 1);
        return;
      default:
        break;
    }
    rgb_to_yuv(r, g, b, im.matrix, im.full_range, Y, U, V);
    im.data[0][std::ptrdiff_t(y) * im.stride[0] + x] = std::uint8_t(Y);
    const int cx = x >> 1, cy = y >> 1;
    switch (im.format) {
      case PixelFormat::I420:
        im.data[1][std::ptrdiff_t(cy) * im.stride[1] + cx] = std::uint8_t(U);
        im.data[2][std::ptrdiff_t(cy) * im.stride[2] + cx] = std::uint8_t(V);
        break;
      case PixelFormat::YV12:
        im.data[2][std::ptrdiff_t(cy) * im.stride[2] + cx] = std::uint8_t(U);
        im.data[1][std::ptrdiff_t(cy) * im.stride[1] + cx] = std::uint8_t(V);
        break;
      case PixelFormat::NV12:
      case PixelFormat::NV21: {
        std::uint8_t* p = im.data[1] + std::ptrdiff_t(cy) * im.stride[1] + 2 * cx;
        const bool nv12 = im.format == PixelFormat::NV12;
        p[nv12 ? 0 : 1] = std::uint8_t(U);
        p[nv12 ? 1 : 0] = std::uint8_t(V);
        break;
      }
      default:
        break;
    }
  }
};

}  // namespace

void draw_markers(const ImageView& image, const std::vector<MarkerResult>& results) {
  const Painter p{image};
  for (const MarkerResult& m : results) {
    if (!m.visible || !std::isfinite(m.x) || !std::isfinite(m.y)) continue;
    const int cx = int(std::floor(m.x)), cy = int(std::floor(m.y));
    const int arm = int(std::lround(std::max(3.0, m.radius + 3)));
    for (int d = -arm; d <= arm; ++d) {
      p.put(cx + d, cy, 255, 255, 255);
      p.put(cx, cy + d, 255, 255, 255);
    }
    const double rr = std::max(2.0, m.radius + 1.5);
    const int steps = std::max(16, int(rr * 8));
    for (int i = 0; i < steps; ++i) {
      const double a = 2 * kPi * i / steps;
      // Green ring for a confident marker, red for a doubtful one.
      const bool good = m.confidence >= 0.5;
      p.put(int(std::floor(m.x + rr * std::cos(a))), int(std::floor(m.y + rr * std::sin(a))),
            good ? 0 : 255, good ? 255 : 0, 0);
    }
  }
}

}  // namespace mimic
