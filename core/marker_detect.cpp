#include "core/marker_detect.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <map>

#include "base/error.hpp"

namespace mimic {

namespace {

constexpr int kBits = 6;  // bits per channel of the colour table
constexpr int kShift = 8 - kBits;
constexpr int kLutSize = 1 << (3 * kBits);
constexpr int kMask = (1 << kBits) - 1;
inline int lut_key(int a, int b, int c) {
  return ((a >> kShift) << (2 * kBits)) | ((b >> kShift) << kBits) | (c >> kShift);
}
// The grid probes use a coarser table (5 bits per channel, 32 KB: it stays in the cache while the
// frame streams through); the fills the fine one.
constexpr int kCoarseSize = 1 << 15;
inline int coarse_key(int a, int b, int c) { return ((a >> 3) << 10) | ((b >> 3) << 5) | (c >> 3); }
constexpr std::uint8_t kNone = 0xFF;
constexpr double kPi = 3.14159265358979323846;

// Euclidean length; std::hypot is exact but slow, and this is called for every blob pair.
inline double dist(double x, double y) { return std::sqrt(x * x + y * y); }

// Hue distance, degrees, in [0, 180].
double hue_dist(double a, double b) {
  double d = std::fabs(a - b);
  d = std::fmod(d, 360.0);
  return d > 180 ? 360 - d : d;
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

// Packed RGB family: bytes per pixel and offsets of R, G, B.
template <int BPP, int RO, int GO, int BO>
// `map` corrects the lighting channel by channel (R, G, B, 256 entries each) before the table.
struct PackedReader {
  const std::uint8_t* base;
  int stride;
  const std::uint8_t* map;
  static constexpr bool kYuv = false;
  PackedReader(const ImageView& im, const std::uint8_t* m)
      : base(im.data[0]), stride(im.stride[0]), map(m) {}
  const std::uint8_t* row(int y) const { return base + std::ptrdiff_t(y) * stride; }
  int key(int x, int y) const {
    const std::uint8_t* p = row(y) + x * BPP;
    return coarse_key(map[p[RO]], map[256 + p[GO]], map[512 + p[BO]]);
  }
  int fine_key(int x, int y) const {
    const std::uint8_t* p = row(y) + x * BPP;
    return lut_key(map[p[RO]], map[256 + p[GO]], map[512 + p[BO]]);
  }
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
  PlanarReader(const ImageView& im, const std::uint8_t*)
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
    return lut_key(Y, U, V);
  }
  int key(int x, int y) const {
    const int Y = y_[std::ptrdiff_t(y) * sy + x];
    const int U = u_[std::ptrdiff_t(y >> 1) * su + (x >> 1)];
    const int V = v_[std::ptrdiff_t(y >> 1) * sv + (x >> 1)];
    return coarse_key(Y, U, V);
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
  SemiPlanarReader(const ImageView& im, const std::uint8_t*)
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
    return lut_key(Y, U, V);
  }
  int key(int x, int y) const {
    const int Y = y_[std::ptrdiff_t(y) * sy + x];
    const std::uint8_t* c = uv_ + std::ptrdiff_t(y >> 1) * suv + (x & ~1);
    return coarse_key(Y, c[UO], c[VO]);
  }
  void channels(int x, int y, int& a, int& b, int& c) const {
    a = y_[std::ptrdiff_t(y) * sy + x];
    const std::uint8_t* p = uv_ + std::ptrdiff_t(y >> 1) * suv + (x & ~1);
    b = p[UO], c = p[VO];
  }
};

// A connected blob of one colour class, from a bounded scan-line flood fill.
struct Blob {
  double sw = 0, sx = 0, sy = 0, sxx = 0, syy = 0, sxy = 0;  // weighted moments (weights 0..255)
  int n = 0;                                                 // pixels of the class (holes too)
  int x0 = 0, y0 = 0, x1 = 0, y1 = 0;
  long long c0 = 0, c1 = 0, c2 = 0;  // channel sums of the core (full-weight) pixels
  int ncore = 0;
  long long csum = 0;  // chroma sum of the core pixels
  bool oversize = false;
  int cls = 0;
  // Derived.
  double cx = 0, cy = 0, area = 0, radius = 0, elong = 0, fill = 0, colour = 0;
  double conf = 0;                   // > 0 when the blob is usable (not oversize, not a speck)
  std::size_t span0 = 0, span1 = 0;  // its row spans in the frame's span buffer
  bool taken = false;
  int stray = -1;  // index of the stray blob it continues, or -1
};

struct Span {
  int y, xl, xr;
};

struct Track {
  bool ever = false;
  int lost = 1 << 20;  // frames since last found (0 = found in the previous frame)
  double x = 0, y = 0, vx = 0, vy = 0;
  double area_ref = 0;  // weighted area of the marker fully seen, px (learned)
  int area_n = 0;
  // Fraction of that area in pixels of at least half the colour's chroma (the blob's core),
  // learned with it: a blurred or compressed edge (chroma bleeding into whatever covers the
  // marker) adds weight outside the core, the core stays where the edge is.
  double core_ref = 0;
  // The weighted area of the marker fully seen against the disc its outline fits (learned from
  // blobs whose outline goes all round): 0.9-1 on clean frames, less where a codec's chroma
  // leaves the disc's pixels paler or out of the window (MJPG on a small disc: ~0.6). A partly
  // covered marker's fitted seen fraction is measured against it.
  double dens_ref = 0;
  int dens_n = 0;
  int streak = 0;  // frames found in a row
  // Confidence of its last report while found without a break (held frames keep it; 0 once
  // lost): only a marker seen well before it was covered holds on to its shrinking disc.
  double last_conf = 0;
  std::uint64_t seen_frame = 0;  // frame number it was last found in
  bool ref_set = false;
  std::array<double, 3> ref{};  // its colour (RGB) under the lighting of the profile
};

// A bone's length and direction as last seen.
struct BoneStat {
  double len = 0, len_max = 0;
  double ox = 0, oy = 0;  // b - a
  int n = 0;
  std::uint64_t when = 0;  // frame number of the last observation
};

// A blob of a marker colour that no marker takes (clutter, a distractor), followed so that a
// lost marker is not reacquired on it.
struct Stray {
  double x = 0, y = 0, vx = 0, vy = 0;
  int hits = 0;
  std::uint64_t last = 0;
  std::uint64_t first = 0;  // frame number it was first seen in
};

struct ColourClass {
  HsvRange range;
  std::vector<std::size_t> members;
  double base_radius = 6;  // mean profile size of its members (at the profile's frame height)
  double cref = 0;         // typical chroma (0..255) of its markers' pixels, learned
  float knee = 1;          // weight = min(255, chroma * knee)
  std::vector<Stray> strays;
};

// A fitted outline whose largest angular gap is below this goes all round the disc: nothing
// covers the marker, and its density (Track::dens_ref) is learned from it.
constexpr double kDensityGap = 0.35 * 3.14159265358979323846;

// A partly seen blob of packed RGB whose weighted area is at least this share of the marker's full
// area holds the whole disc's colour (a covered marker loses part of it): motion blur, not a
// cover, made its outline look partial (step 4 of Impl::run(); chosen on the capture benchmark's
// development takes, docs/benchmarks.md "Session 14: the all row's failures").
constexpr double kWholeDisc = 0.85;

// The least confidence of a blob a tracked marker being covered holds on to (Want::hold_r).
constexpr double kHoldConfidence = 0.05;

// One wanted marker in an assignment.
struct Want {
  std::size_t marker;
  double px = 0, py = 0;  // prediction
  double gate = 0;        // max distance; infinity = anywhere
  double dist_w = 1;      // weight of the distance term
  double stray_cost = 0;  // added for a blob that continues a stray
  // A tracked marker of a colour of its own being covered: a blob this close to its prediction
  // and of fewer pixels than hold_n (a part of the disc: a blurred disc has its pixels, only
  // paler) is its own shrinking disc even when too small to be reported (confidence from
  // kHoldConfidence on); taking it keeps the marker from jumping onto a blob of its colour beside
  // it. 0 = none.
  double hold_r = 0, hold_n = 0;
  bool holds(const Blob& b, double cf, double d) const {
    return cf >= kHoldConfidence && d <= hold_r && b.n <= hold_n;
  }
  // A lost marker the figure's geometry does not place may not take a blob that continues a
  // stray followed for a while (clutter, a distractor): nothing tells the two apart.
  bool avoid_strays = false;
  // A marker seen a moment ago and lost now (being covered) may not take a blob that continues a
  // stray already there when the marker was last found: that blob is something else (a
  // distractor, clutter), not the marker coming out again. (A stray that first appeared after the
  // marker was lost may be the marker itself, unclaimed for a frame or two.)
  bool refuse_old_strays = false;
  // Where the figure's geometry puts it (markers of a shared colour: identity by geometry).
  bool geo = false;
  double gx = 0, gy = 0, ggate = 1;
  // A marker of a shared colour being reacquired: a blob costs by how far it lies from where the
  // nearest of its found bone neighbours puts it (each alone: one neighbour on a wrong blob does
  // not move the others' places), bounded below a miss, so that of two markers of one colour the
  // one whose bones put it there takes the blob, and the other does not.
  bool geo_each = false;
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
  std::vector<std::uint8_t> class_of;
  std::vector<Track> tracks;
  std::vector<MarkerResult> results;
  std::vector<BoneStat> bones;
  // Per marker: (neighbour, bone index, +1 when the marker is the bone's end a).
  std::vector<std::vector<std::array<int, 3>>> nbrs;

  // Lookup tables: entry = class << 8 | chroma (0..255 of the corrected colour); class kNone =
  // no marker colour.
  std::vector<std::uint16_t> lut_rgb, lut_yuv;
  std::vector<std::uint8_t> coarse_rgb, coarse_yuv;  // class per 5-bit cell (any of its cells')
  bool rgb_valid = false, yuv_valid = false;
  YuvMatrix yuv_matrix = YuvMatrix::BT601;
  bool yuv_full = false;
  // Lighting: per-channel gains (R, G, B) of the scene against the profile's lighting.
  std::array<double, 3> gain{1, 1, 1}, lut_gain{1, 1, 1}, map_gain{0, 0, 0};
  // Packed RGB: the lighting is undone by per-channel maps in front of the table (built once);
  // planar Y'CbCr: the table itself is rebuilt for the lighting.
  std::array<std::uint8_t, 768> remap{};
  std::vector<std::vector<std::uint8_t>> hue_classes;  // 360 bins -> classes whose window covers

  // Per-frame scratch.
  int vw = 0, vh = 0;
  double scale = 1;  // frame height / profile frame height
  std::vector<std::array<int, 2>> stack;
  std::vector<Span> spans;  // row spans of every blob filled this frame
  std::vector<std::array<double, 2>> pts;
  std::vector<int> colmin, colmax;
  std::vector<double> angles;
  std::vector<std::uint16_t> local;                  // fill's cache of table entries
  std::vector<std::vector<std::array<int, 4>>> big;  // per class: boxes of oversize regions
  // Probes that found only a speck: an open-addressing set of y * width + x + 1 (0 = empty);
  // clutter texture leaves thousands of them in a frame, looked up at every probe.
  std::vector<std::uint32_t> specks;
  std::size_t nspecks = 0;
  static std::size_t speck_slot(std::uint32_t key, std::size_t mask) {
    return std::size_t((key * 2654435761u) >> 7) & mask;
  }
  bool is_speck(int x, int y) const {
    const std::uint32_t key = std::uint32_t(y) * std::uint32_t(vw) + std::uint32_t(x) + 1;
    const std::size_t mask = specks.size() - 1;
    for (std::size_t i = speck_slot(key, mask);; i = (i + 1) & mask) {
      if (specks[i] == key) return true;
      if (specks[i] == 0) return false;
    }
  }
  void add_speck(int x, int y) {
    if (2 * (nspecks + 1) > specks.size()) {
      std::vector<std::uint32_t> old(specks.size() * 2, 0);
      old.swap(specks);
      nspecks = 0;
      for (std::uint32_t k : old)
        if (k) insert_speck(k);
    }
    insert_speck(std::uint32_t(y) * std::uint32_t(vw) + std::uint32_t(x) + 1);
  }
  void insert_speck(std::uint32_t key) {
    const std::size_t mask = specks.size() - 1;
    std::size_t i = speck_slot(key, mask);
    while (specks[i] != 0 && specks[i] != key) i = (i + 1) & mask;
    if (specks[i] == 0) specks[i] = key, ++nspecks;
  }
  std::vector<std::uint8_t> col_class;
  std::vector<int> col_run;
  std::vector<std::vector<Blob>> cands;
  std::vector<int> assigned;  // per marker: index into cands[class], or -1
  // Per marker: its blob is only held (a marker being covered, too little of it to report), so
  // it tells nothing of where the others are.
  std::vector<char> held;
  std::vector<char> scanned_full;
  // Per marker: not taken near its prediction (step 2) but found again in the search of step 3.
  std::vector<char> reacquired;
  std::uint64_t frame_no = 0;
  double jump_x = 0, jump_y = 0;  // the camera's jump found this frame (0 when none)
  // Frame intervals since the previous frame (1, or n + 1 after n dropped frames): the markers
  // moved that many frames' worth since they were last seen.
  double elapsed = 1;
  double ahead_x(const Track& t) const { return t.x + t.vx * elapsed; }
  double ahead_y(const Track& t) const { return t.y + t.vy * elapsed; }
  // Where a marker is expected this frame: a probe near one that runs into a region of the
  // colour (oversize) has the marker's disc cut out of it (carve()) before the region is given up.
  struct Aim {
    int cls;
    double x, y, reach, r;
    int tries;
  };
  std::vector<Aim> aims;

  Impl(MarkerProfile p, DetectorOptions o) : profile(std::move(p)), opt(o) { build(); }

  void reset_tracks() {
    for (auto& t : tracks) t = Track{};
    for (auto& r : results) r = MarkerResult{};
    for (auto& b : bones) b = BoneStat{};
    for (auto& c : classes) c.strays.clear();
    crossed.clear();
  }

  void build() {
    classes.clear();
    class_of.assign(profile.markers.size(), 0);
    for (std::size_t k = 0; k < profile.markers.size(); ++k) {
      const MarkerSpec& m = profile.markers[k];
      std::size_t c = 0;
      while (c < classes.size() && !(classes[c].range == m.hsv)) ++c;
      if (c == classes.size()) {
        if (classes.size() >= kNone)
          throw Error("marker profile: more than " + std::to_string(int(kNone)) + " colours");
        ColourClass cc;
        cc.range = m.hsv;
        classes.push_back(cc);
      }
      classes[c].members.push_back(k);
      class_of[k] = std::uint8_t(c);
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
      c.base_radius = r / double(c.members.size());
      // Until markers are seen: the chroma of the window's middle.
      const double s = 0.5 * (c.range.s_lo + c.range.s_hi), v = 0.5 * (c.range.v_lo + c.range.v_hi);
      c.cref = std::max(20.0, s * v * 255);
      c.knee = float(255.0 / (0.5 * c.cref));
    }
    build_hue_classes();
    bones.assign(profile.bones.size(), BoneStat{});
    nbrs.assign(profile.markers.size(), {});
    for (std::size_t b = 0; b < profile.bones.size(); ++b) {
      const Bone& bn = profile.bones[b];
      nbrs[bn.a].push_back({int(bn.b), int(b), 1});
      nbrs[bn.b].push_back({int(bn.a), int(b), -1});
    }
    vw = vh = 0;
    tracks.assign(profile.markers.size(), Track{});
    results.assign(profile.markers.size(), MarkerResult{});
    cands.assign(classes.size(), {});
    rgb_valid = yuv_valid = false;
  }

  // The hue bins each class's window covers, widened by the options' hue margin (a bin is
  // covered when any hue in [h, h+1) is inside).
  void build_hue_classes() {
    hue_classes.assign(360, {});
    for (std::size_t c = 0; c < classes.size(); ++c)
      for (int h = 0; h < 360; ++h) {
        const HsvRange& r = classes[c].range;
        const double lim = r.h_width() + opt.hue_margin + 0.5;
        if (hue_dist(h + 0.5, r.h_centre()) <= lim)
          hue_classes[std::size_t(h)].push_back(std::uint8_t(c));
      }
  }

  // Whether (h, s, v) belongs to window w with its hue widened by `margin` degrees.
  static bool in_window(const HsvRange& w, double h, double s, double v, double margin) {
    if (s < w.s_lo || s > w.s_hi || v < w.v_lo || v > w.v_hi) return false;
    if (margin <= 0) return w.contains(h, s, v);
    return hue_dist(h, w.h_centre()) <= w.h_width() + margin;
  }

  void build_remap() {
    for (int c = 0; c < 3; ++c)
      for (int v = 0; v < 256; ++v)
        remap[std::size_t(256 * c + v)] =
            std::uint8_t(std::clamp(int(std::lround(v / gain[std::size_t(c)])), 0, 255));
    map_gain = gain;
  }

  void build_lut(bool yuv) {
    std::vector<std::uint16_t>& lut = yuv ? lut_yuv : lut_rgb;
    lut.assign(kLutSize, std::uint16_t(kNone << 8));
    const std::array<double, 3> lg = yuv ? gain : std::array<double, 3>{1, 1, 1};
    const double gr = 1 / lg[0], gg = 1 / lg[1], gb = 1 / lg[2];
    double smin = 1;
    for (const auto& c : classes) smin = std::min(smin, c.range.s_lo);
    // The hue margin applies to planar Y'CbCr, whose chroma is subsampled (4:2:0) and usually
    // decoded from a lossy codec; packed RGB keeps the profile's windows (widened, they took
    // more clutter on the development takes: hidden markers reported 15 -> 24 of 1176).
    const double margin = yuv ? opt.hue_margin : 0.0;
    for (int i = 0; i < kLutSize; ++i) {
      const double q = 1 << kShift;
      const double a = ((i >> (2 * kBits)) & kMask) * q + q / 2,
                   b = ((i >> kBits) & kMask) * q + q / 2, c = (i & kMask) * q + q / 2;
      double r = a, g = b, bl = c;
      if (yuv) yuv_to_rgb(a, b, c, yuv_matrix, yuv_full, r, g, bl);
      r = std::min(255.0, r * gr), g = std::min(255.0, g * gg), bl = std::min(255.0, bl * gb);
      const double mx = std::max({r, g, bl}), mn = std::min({r, g, bl});
      if (mx <= 0 || (mx - mn) / mx < smin) continue;
      double h, s, v;
      rgb_to_hsv(r, g, bl, h, s, v);
      int best_c = kNone;
      double best = 1e9;
      for (std::uint8_t k : hue_classes[std::size_t(std::min(359, int(h)))]) {
        const HsvRange& w = classes[k].range;
        if (!in_window(w, h, s, v, margin)) continue;
        const double d = hue_dist(h, w.h_centre()) / std::max(0.5, w.h_width());
        if (d < best) best = d, best_c = k;
      }
      if (best_c != kNone)
        lut[std::size_t(i)] =
            std::uint16_t((best_c << 8) | std::clamp(int(std::lround(mx - mn)), 1, 255));
    }
    // The coarse table: a cell takes the class most of its fine cells have (any class at all
    // beats none: the fill decides on the fine table).
    std::vector<std::uint8_t>& co = yuv ? coarse_yuv : coarse_rgb;
    co.assign(kCoarseSize, kNone);
    constexpr int d = kBits - 5;
    for (int i = 0; i < kCoarseSize; ++i) {
      const int a = (i >> 10) & 31, b = (i >> 5) & 31, c = i & 31;
      int best = kNone, best_n = 0;
      std::uint8_t seen_c[8];
      int seen_n[8], ns = 0;
      for (int q = 0; q < (1 << (3 * d)); ++q) {
        const int fa = (a << d) | (q >> (2 * d)), fb = (b << d) | ((q >> d) & ((1 << d) - 1)),
                  fc = (c << d) | (q & ((1 << d) - 1));
        const int cls = lut[std::size_t((fa << (2 * kBits)) | (fb << kBits) | fc)] >> 8;
        if (cls == kNone) continue;
        int k = 0;
        while (k < ns && seen_c[k] != cls) ++k;
        if (k == ns) seen_c[ns] = std::uint8_t(cls), seen_n[ns++] = 0;
        if (++seen_n[k] > best_n) best_n = seen_n[k], best = cls;
      }
      co[std::size_t(i)] = std::uint8_t(best);
    }
    (yuv ? yuv_valid : rgb_valid) = true;
    if (yuv) lut_gain = gain;
  }

  double radius_of(std::size_t k) const {
    const Track& t = tracks[k];
    if (t.area_n > 0) return std::sqrt(t.area_ref / kPi);
    return std::max(1.0, profile.markers[k].size * scale);
  }
  double area_of(std::size_t k) const {
    const Track& t = tracks[k];
    if (t.area_n > 0) return t.area_ref;
    const double r = radius_of(k);
    return kPi * r * r;
  }

  void begin_frame(const ImageView& im) {
    ++frame_no;
    if (im.width != vw || im.height != vh) {
      const bool had = vh > 0;
      vw = im.width, vh = im.height;
      // Sizes follow the frame height when the profile says at which height they were measured.
      scale = profile.frame_height > 0 ? vh / profile.frame_height : 1.0;
      if (had) reset_tracks();
    }
    if (im.planar_yuv()) {
      if (!yuv_valid || im.matrix != yuv_matrix || im.full_range != yuv_full) {
        yuv_matrix = im.matrix;
        yuv_full = im.full_range;
        build_lut(true);
      }
    } else {
      if (!rgb_valid) build_lut(false);
      if (map_gain != gain) build_remap();
    }
    for (auto& c : cands) c.clear();
    big.assign(classes.size(), {});
    if (nspecks > 0 || specks.empty()) specks.assign(std::max<std::size_t>(specks.size(), 1024), 0);
    nspecks = 0;
    spans.clear();
    assigned.assign(profile.markers.size(), -1);
    held.assign(profile.markers.size(), 0);
    scanned_full.assign(classes.size(), 0);
    jump_x = jump_y = 0;
    aims.clear();
  }

  // Flood fill of class `cls` from (sx, sy) within +-half pixels of it, bounded to max_n pixels;
  // a blob reaching the edge of that window (not the frame's) or more than max_n pixels is
  // oversize. The table is looked up once per pixel (a local cache): the fill is bound by
  // memory latency. Holes inside a row (a highlight, noise) up to `max_gap` pixels are counted as
  // the marker's. With crad > 0 only pixels whose centres lie within crad of (ccx, ccy) count (a
  // marker's disc cut out of a region of its colour, see carve()).
  template <class R>
  void fill(const R& rd, const std::uint16_t* lut, int sx, int sy, int cls, int max_n, int max_gap,
            int half, Blob& b, double ccx = 0, double ccy = 0, double crad = 0) {
    const double crad2 = crad * crad;
    const float knee = classes[std::size_t(cls)].knee;
    const int ox = std::max(0, sx - half), oy = std::max(0, sy - half);
    const int ex = std::min(vw - 1, sx + half), ey = std::min(vh - 1, sy + half);
    const int lw = ex - ox + 1, lh = ey - oy + 1;
    local.assign(std::size_t(lw) * std::size_t(lh), 0xFFFF);  // unknown
    constexpr std::uint16_t kSeen = 0x4000;
    stack.clear();
    b.span0 = spans.size();
    stack.push_back({sx, sy});
    b.x0 = b.x1 = sx;
    b.y0 = b.y1 = sy;
    b.cls = cls;
    auto cell = [&](int x, int y) -> std::uint16_t& {
      return local[std::size_t(y - oy) * std::size_t(lw) + std::size_t(x - ox)];
    };
    // The pixel's chroma when it is of the class, else 0.
    auto entry = [&](int x, int y) -> int {
      std::uint16_t& v = cell(x, y);
      if (v == 0xFFFF) {
        const std::uint16_t e = lut[rd.fine_key(x, y)];
        v = (e >> 8) == cls ? std::uint16_t(e & 0xFF) : 0;
        if (crad2 > 0) {
          const double dx = x + 0.5 - ccx, dy = y + 0.5 - ccy;
          if (dx * dx + dy * dy > crad2) v = 0;
        }
      }
      return v & 0xFF;
    };
    auto seen = [&](int x, int y) { return (cell(x, y) & kSeen) != 0 && cell(x, y) != 0xFFFF; };
    bool edge = false;
    while (!stack.empty()) {
      const auto [x, y] = stack.back();
      stack.pop_back();
      if (seen(x, y) || !entry(x, y)) continue;
      int xl = x, xr = x;
      while (xl > ox && !seen(xl - 1, y) && entry(xl - 1, y)) --xl;
      while (xr < ex && !seen(xr + 1, y) && entry(xr + 1, y)) ++xr;
      if ((xl == ox && ox > 0) || (xr == ex && ex < vw - 1) || (y == oy && oy > 0) ||
          (y == ey && ey < vh - 1))
        edge = true;
      const double fy = y;
      for (int i = xl; i <= xr; ++i) {
        const int c = entry(i, y);
        cell(i, y) |= kSeen;
        const double w = std::min(255.0f, float(c) * knee);
        const double fx = i;
        b.sw += w;
        b.sx += w * fx;
        b.sy += w * fy;
        b.sxx += w * fx * fx;
        b.syy += w * fy * fy;
        b.sxy += w * fx * fy;
        if (w >= 255) {
          int c0, c1, c2;
          rd.channels(i, y, c0, c1, c2);
          b.c0 += c0, b.c1 += c1, b.c2 += c2;
          b.csum += c;
          ++b.ncore;
        }
      }
      spans.push_back({y, xl, xr});
      b.n += xr - xl + 1;
      b.x0 = std::min(b.x0, xl), b.x1 = std::max(b.x1, xr);
      b.y0 = std::min(b.y0, y), b.y1 = std::max(b.y1, y);
      if (b.n > max_n || edge) {
        b.oversize = true;
        b.span1 = spans.size();
        return;
      }
      for (int ny : {y - 1, y + 1}) {
        if (ny < oy || ny > ey) continue;
        // 8-connected: the rows above and below are looked at one pixel beyond the span.
        bool prev = false;
        for (int i = std::max(ox, xl - 1); i <= std::min(ex, xr + 1); ++i) {
          const bool m = !seen(i, ny) && entry(i, ny);
          if (m && !prev) stack.push_back({i, ny});
          prev = m;
        }
      }
    }
    b.span1 = spans.size();
    std::sort(spans.begin() + long(b.span0), spans.end(),
              [](const Span& a, const Span& c) { return a.y != c.y ? a.y < c.y : a.xl < c.xl; });
    // Holes: gaps between two spans of one row.
    if (b.span1 - b.span0 > 1 && max_gap > 0) {
      for (std::size_t i = b.span0 + 1; i < b.span1; ++i) {
        const Span& p = spans[i - 1];
        const Span& q = spans[i];
        if (p.y != q.y) continue;
        const int a = p.xr + 1, z = q.xl - 1, g = z - a + 1;
        if (g <= 0 || g > max_gap) continue;
        const double sum = 0.5 * g * (a + z);
        const double sum2 =
            (double(z) * (z + 1) * (2 * z + 1) - double(a - 1) * a * (2 * a - 1)) / 6;
        b.sw += 255.0 * g;
        b.sx += 255.0 * sum;
        b.sy += 255.0 * g * q.y;
        b.sxx += 255.0 * sum2;
        b.syy += 255.0 * g * double(q.y) * q.y;
        b.sxy += 255.0 * sum * q.y;
        b.n += g;
      }
    }
  }

  // The centre and radius of the disc a partly covered blob is part of: a circle fitted to the
  // blob's outline where it is the disc's own edge (points on or outside the circle count, points
  // well inside it are the edge of whatever covers the marker). False when the outline is not a
  // circle's (a streak, a merger) or too little of it is left.
  template <class R>
  bool fit_disc(const R& rd, const std::uint16_t* lut, const Blob& b, double r_prior, double& cx,
                double& cy, double& rad, double* gap_out = nullptr) {
    const int cls = b.cls;
    const float knee = classes[std::size_t(cls)].knee;
    auto cover = [&](int x, int y) -> double {
      const std::uint16_t e = lut[rd.fine_key(x, y)];
      if ((e >> 8) != cls) return 0;
      return std::min(1.0f, float(e & 0xFF) * knee / 255.0f);
    };
    pts.clear();
    const int bw = b.x1 - b.x0 + 1;
    colmin.assign(std::size_t(bw), 1 << 30);
    colmax.assign(std::size_t(bw), -1);
    for (std::size_t i = b.span0; i < b.span1; ++i) {
      const Span& sp = spans[i];
      const bool inner_l = i > b.span0 && spans[i - 1].y == sp.y;
      const bool inner_r = i + 1 < b.span1 && spans[i + 1].y == sp.y;
      if (!inner_l) pts.push_back({sp.xl + 1 - cover(sp.xl, sp.y), sp.y + 0.5});
      if (!inner_r) pts.push_back({sp.xr + cover(sp.xr, sp.y), sp.y + 0.5});
      for (int x = sp.xl; x <= sp.xr; ++x) {
        int& lo = colmin[std::size_t(x - b.x0)];
        int& hi = colmax[std::size_t(x - b.x0)];
        lo = std::min(lo, sp.y), hi = std::max(hi, sp.y);
      }
    }
    for (int i = 0; i < bw; ++i) {
      if (colmax[std::size_t(i)] < 0) continue;
      const int x = b.x0 + i;
      pts.push_back({x + 0.5, colmin[std::size_t(i)] + 1 - cover(x, colmin[std::size_t(i)])});
      pts.push_back({x + 0.5, colmax[std::size_t(i)] + cover(x, colmax[std::size_t(i)])});
    }
    if (pts.size() < 10) return false;
    double x = b.cx, y = b.cy, r = r_prior;
    const double tau = std::max(0.8, 0.12 * r_prior);
    const double lam = 0.05 * double(pts.size());
    std::size_t narc = 0;
    double rms = 0;
    for (int it = 0; it < 10; ++it) {
      double a11 = 0, a12 = 0, a13 = 0, a22 = 0, a23 = 0, a33 = lam, g1 = 0, g2 = 0,
             g3 = lam * (r - r_prior);
      narc = 0;
      rms = 0;
      for (const auto& p : pts) {
        const double dx = p[0] - x, dy = p[1] - y, d = std::max(1e-6, dist(dx, dy));
        const double e = d - r;
        if (e < -tau) continue;
        const double jx = -dx / d, jy = -dy / d, jr = -1;
        a11 += jx * jx, a12 += jx * jy, a13 += jx * jr, a22 += jy * jy, a23 += jy * jr;
        a33 += jr * jr;
        g1 += jx * e, g2 += jy * e, g3 += jr * e;
        rms += e * e;
        ++narc;
      }
      if (narc < 8) return false;
      // Solve the 3x3 system A d = -g (Cramer's rule).
      const double det = a11 * (a22 * a33 - a23 * a23) - a12 * (a12 * a33 - a23 * a13) +
                         a13 * (a12 * a23 - a22 * a13);
      if (std::fabs(det) < 1e-9) return false;
      const double d1 = (-g1 * (a22 * a33 - a23 * a23) - a12 * (-g2 * a33 + a23 * g3) +
                         a13 * (-g2 * a23 + a22 * g3)) /
                        det;
      const double d2 = (a11 * (-g2 * a33 + a23 * g3) + g1 * (a12 * a33 - a23 * a13) +
                         a13 * (-a12 * g3 + g2 * a13)) /
                        det;
      const double d3 = (a11 * (-a22 * g3 + g2 * a23) - a12 * (-a12 * g3 + g2 * a13) -
                         g1 * (a12 * a23 - a22 * a13)) /
                        det;
      x += d1, y += d2, r += d3;
      if (std::fabs(d1) + std::fabs(d2) + std::fabs(d3) < 1e-3) break;
    }
    rms = std::sqrt(rms / double(narc));
    if (rms > 0.45 + 0.05 * r_prior || r < 0.7 * r_prior || r > 1.4 * r_prior) return false;
    // The edge left must go round more than half the circle.
    std::vector<double>& ang = angles;
    ang.clear();
    for (const auto& p : pts) {
      const double dx = p[0] - x, dy = p[1] - y;
      if (dist(dx, dy) - r >= -tau) ang.push_back(std::atan2(dy, dx));
    }
    std::sort(ang.begin(), ang.end());
    double gap = ang.front() + 2 * kPi - ang.back();
    for (std::size_t i = 1; i < ang.size(); ++i) gap = std::max(gap, ang[i] - ang[i - 1]);
    if (gap > 0.9 * kPi) return false;
    if (gap_out) *gap_out = gap;
    cx = x, cy = y, rad = r;
    return true;
  }

  void derive(Blob& b) const {
    if (b.oversize || b.n < 3 || b.sw <= 0) {
      b.conf = 0;
      return;
    }
    const double mx = b.sx / b.sw, my = b.sy / b.sw;
    b.cx = mx + 0.5;
    b.cy = my + 0.5;
    const double vxx = b.sxx / b.sw - mx * mx + 1.0 / 12, vyy = b.syy / b.sw - my * my + 1.0 / 12;
    const double vxy = b.sxy / b.sw - mx * my;
    const double tr = vxx + vyy, det = std::max(1e-9, vxx * vyy - vxy * vxy);
    const double disc = std::sqrt(std::max(0.0, tr * tr / 4 - det));
    const double l1 = tr / 2 + disc, l2 = std::max(1e-9, tr / 2 - disc);
    b.elong = std::sqrt(l2 / l1);
    b.area = b.sw / 255.0;
    b.fill = b.area / (4 * kPi * std::sqrt(det));
    b.colour = b.sw / (255.0 * b.n);
    b.radius = std::sqrt(b.area / kPi);
    b.conf = 1;
  }

  // A marker in front of something of its own colour (a striped curtain, a poster's edge): the
  // fill runs into it and the blob is oversize. Its disc is cut out instead: from a pixel of the
  // colour, the fill is kept within 1.3 radii of the blob's centre, which moves to the centroid of
  // what is inside, a few times; then within the radius. It is a marker's disc when that disc is
  // full of the colour and at most a third of the ring just outside it is (a stripe narrower than
  // the marker never fills the disc; a wider one, or a poster's edge, fills the ring along it).
  // False otherwise.
  template <class R>
  bool carve(const R& rd, const std::uint16_t* lut, int sx, int sy, int cls, double r, Blob& out) {
    double cx = sx + 0.5, cy = sy + 0.5;
    const int half = int(std::ceil(1.6 * r)) + 3;
    const int max_n = int(4 * kPi * r * r) + 16;
    int seed_x = sx, seed_y = sy;
    for (int it = 0; it < 5; ++it) {
      Blob b;
      fill(rd, lut, seed_x, seed_y, cls, max_n, std::max(2, int(0.6 * r)), half, b, cx, cy,
           1.3 * r);
      derive(b);
      if (b.conf <= 0 || b.area < 0.5 * kPi * r * r) return false;
      const double move = dist(b.cx - cx, b.cy - cy);
      cx = b.cx, cy = b.cy;
      // The next fill starts from the pixel at the centre when it is of the colour.
      const int qx = int(std::floor(cx)), qy = int(std::floor(cy));
      if (qx >= 0 && qy >= 0 && qx < vw && qy < vh && (lut[rd.fine_key(qx, qy)] >> 8) == cls)
        seed_x = qx, seed_y = qy;
      if (move < 0.1) break;
    }
    // The disc full, the ring outside mostly free.
    const double ri = 0.85 * r, ro0 = 1.15 * r, ro1 = 1.45 * r + 0.5;
    int in = 0, in_n = 0, ring = 0, ring_n = 0;
    const int x0 = std::max(0, int(cx - ro1) - 1), x1 = std::min(vw - 1, int(cx + ro1) + 1);
    const int y0 = std::max(0, int(cy - ro1) - 1), y1 = std::min(vh - 1, int(cy + ro1) + 1);
    for (int y = y0; y <= y1; ++y)
      for (int x = x0; x <= x1; ++x) {
        const double d = dist(x + 0.5 - cx, y + 0.5 - cy);
        if (d > ro1 || (d > ri && d < ro0)) continue;
        const bool of = (lut[rd.fine_key(x, y)] >> 8) == cls;
        if (d <= ri)
          ++in_n, in += of;
        else
          ++ring_n, ring += of;
      }
    if (in_n == 0 || ring_n == 0 || in < 0.9 * in_n || ring > 0.35 * ring_n) return false;
    Blob b;
    const int qx = std::clamp(int(std::floor(cx)), 0, vw - 1),
              qy = std::clamp(int(std::floor(cy)), 0, vh - 1);
    fill(rd, lut, qx, qy, cls, max_n, std::max(2, int(0.6 * r)), half, b, cx, cy, 1.05 * r + 0.5);
    derive(b);
    if (b.conf <= 0) return false;
    out = b;
    return true;
  }

  // How well blob b fits marker k: size (against its learned area) x shape x colour.
  double conf(const Blob& b, std::size_t k) const {
    if (b.conf <= 0) return 0;
    const double q = std::log(b.area / area_of(k));
    const double size_s = std::exp(-q * q / (2 * 0.5 * 0.5));
    const double shape_s = std::pow(b.elong, 0.7) * std::min(b.fill, 1.0 / b.fill);
    return std::clamp(size_s * shape_s * std::sqrt(b.colour), 0.0, 1.0);
  }

  // Grid scan of a rectangle; seeds fills for classes whose bit is set in `want`.
  template <class R>
  void scan(const R& rd, const std::uint16_t* lut, const std::uint8_t* co, int x0, int y0, int x1,
            int y1, int step, const std::vector<char>& want) {
    x0 = std::max(0, x0), y0 = std::max(0, y0);
    x1 = std::min(vw - 1, x1), y1 = std::min(vh - 1, y1);
    if (x0 > x1 || y0 > y1) return;
    const int off = step / 2;
    // Align the grid to the frame so overlapping windows probe the same pixels.
    const int gx0 = x0 + ((off - x0) % step + step) % step;
    const int gy0 = y0 + ((off - y0) % step + step) % step;
    // Runs of probes of one colour, along the row and down the column: longer than a marker is
    // wide means a big region of that colour (a poster, a curtain), where no marker is.
    const int ncol = (x1 - gx0) / step + 1;
    col_class.assign(std::size_t(ncol), kNone);
    col_run.assign(std::size_t(ncol), 0);
    for (int y = gy0; y <= y1; y += step) {
      // Ask for the next probed row while this one is read: the probes are memory bound.
      const int yn = y + step;
      if (yn <= y1)
        for (int x = gx0; x <= x1; x += 16) rd.prefetch(x, yn);
      int run_c = kNone, run = 0;
      for (int x = gx0, col = 0; x <= x1; x += step, ++col) {
        const int c = co[rd.key(x, y)];
        run = c == run_c ? run + 1 : 1;
        run_c = c;
        int& vr = col_run[std::size_t(col)];
        std::uint8_t& vc = col_class[std::size_t(col)];
        vr = c == vc ? vr + 1 : 1;
        vc = std::uint8_t(c);
        if (c == kNone || !want[std::size_t(c)] || filled(std::size_t(c), x, y)) continue;
        const ColourClass& cc = classes[std::size_t(c)];
        const double r = cc.base_radius * scale;
        const int lim = int(std::ceil(2.4 * r / step)) + 1;
        // ... except near where a marker of the colour is expected: a marker beside clutter of
        // its colour (a stripe, the coarse table's neighbours) continues the run, and skipped
        // here it would be missed although fully seen; the fill tells (oversize: carve()).
        // (Only the blob the fill finds: a probe in a run is not carved from a region.)
        const bool in_run = run > lim || vr > lim;
        if (in_run && !aimed(c, x, y)) continue;
        // The blob's rows, asked for at once (the fill reads them one after another).
        const int pr = int(1.4 * r) + 2;
        for (int py = std::max(0, y - pr); py <= std::min(vh - 1, y + pr); ++py) {
          rd.prefetch(std::max(0, x - pr), py);
          rd.prefetch(std::min(vw - 1, x + pr), py);
        }
        Blob b;
        const int max_n = int(8 * kPi * r * r) + 64;
        fill(rd, lut, x, y, c, max_n, std::max(2, int(0.6 * r)), int(3 * class_radius(c)) + 4, b);
        derive(b);
        if (b.oversize && in_run) {
          big[std::size_t(c)].push_back({b.x0, b.y0, b.x1, b.y1});
        } else if (b.oversize) {
          Aim* aim = nullptr;
          for (Aim& a : aims)
            if (a.cls == c && a.tries > 0 && dist(x + 0.5 - a.x, y + 0.5 - a.y) <= a.reach) {
              aim = &a;
              break;
            }
          if (!aim) {
            big[std::size_t(c)].push_back({b.x0, b.y0, b.x1, b.y1});
            continue;
          }
          // Near where a marker is expected: the region is not given up; its probes each try
          // to cut the marker's disc out of it (a few per marker and frame).
          --aim->tries;
          add_speck(x, y);
          Blob d;
          if (carve(rd, lut, x, y, c, aim->r, d)) cands[std::size_t(c)].push_back(d);
        } else if (b.n >= 3)
          cands[std::size_t(c)].push_back(b);
        else
          add_speck(x, y);
      }
    }
  }

  // Whether probe (x, y) lies on the disc where a marker of class c is expected (within its
  // radius and a bit of the aim's centre; not the aim's whole reach: on stripes of its colour
  // that would fill stripes beside it).
  bool aimed(int c, int x, int y) const {
    for (const Aim& a : aims)
      if (a.cls == c && dist(x + 0.5 - a.x, y + 0.5 - a.y) <= std::min(a.reach, 1.5 * a.r + 2))
        return true;
    return false;
  }

  // Whether (x, y) was part of a blob of class c filled this frame (or of a big region of it).
  bool filled(std::size_t c, int x, int y) const {
    for (const auto& r : big[c])
      if (x >= r[0] && x <= r[2] && y >= r[1] && y <= r[3]) return true;
    for (const Blob& b : cands[c]) {
      if (x < b.x0 || x > b.x1 || y < b.y0 || y > b.y1) continue;
      for (std::size_t i = b.span0; i < b.span1; ++i)
        if (spans[i].y == y && x >= spans[i].xl && x <= spans[i].xr) return true;
    }
    return is_speck(x, y);
  }

  // The largest expected radius of the class's markers.
  double class_radius(std::size_t c) const {
    double r = 1;
    for (std::size_t k : classes[c].members) r = std::max(r, radius_of(k));
    return r;
  }

  // How far from its prediction a marker found in the previous frame is looked for: more when it
  // moves fast; beyond that it counts as lost and is looked for everywhere.
  double track_gate(std::size_t k) const {
    const Track& t = tracks[k];
    return std::clamp(8 + 1.5 * dist(t.vx, t.vy) * elapsed + radius_of(k), 10.0, opt.search_radius);
  }

  // Frames a stray is followed before it is avoided (Want::avoid_strays).
  static constexpr int kStrayHits = 3;
  // A marker lost fewer frames ago than this refuses blobs that continue a stray older than its
  // loss (Want::refuse_old_strays).
  static constexpr int kJustLost = 8;
  // Frames between whole-frame stray scans.
  static constexpr std::uint64_t kStrayScan = 16;
  static int step_for(double r) { return std::clamp(int(std::floor(0.85 * r)), 2, 16); }

  // Exhaustive minimum-cost assignment of candidates to wanted markers (a class has at most
  // max-markers-per-colour members; at most 8 candidates are kept).
  void assign(const std::vector<Want>& wants, const std::vector<int>& cs, double miss,
              std::vector<int>& best, std::size_t cls) {
    const std::size_t n = wants.size(), m = cs.size();
    const auto& all = cands[cls];
    std::vector<double> cost(n * m, std::numeric_limits<double>::infinity());
    for (std::size_t i = 0; i < n; ++i)
      for (std::size_t j = 0; j < m; ++j) {
        const Blob& b = all[std::size_t(cs[j])];
        const double cf = conf(b, wants[i].marker);
        const double d = dist(b.cx - wants[i].px, b.cy - wants[i].py);
        if (cf < opt.min_confidence && !wants[i].holds(b, cf, d)) continue;
        if (d > wants[i].gate) continue;
        if (!geometry_ok(wants[i].marker, b)) continue;
        if (wants[i].avoid_strays && b.stray >= 0 &&
            classes[cls].strays[std::size_t(b.stray)].hits >= kStrayHits)
          continue;
        if (wants[i].refuse_old_strays && b.stray >= 0 &&
            old_stray(b, classes[cls].strays[std::size_t(b.stray)], wants[i].marker))
          continue;
        const double dn = std::isfinite(wants[i].gate) ? d / wants[i].gate : 0.0;
        double geo = 0;
        if (wants[i].geo) {
          const double dg = dist(b.cx - wants[i].gx, b.cy - wants[i].gy) / wants[i].ggate;
          geo = 0.5 * std::min(4.0, dg * dg);
        }
        if (wants[i].geo_each) {
          const double dg = geometric_distance(wants[i].marker, b.cx, b.cy);
          if (std::isfinite(dg)) geo = 0.5 * std::min(1.2, dg * dg);
        }
        cost[i * m + j] = wants[i].dist_w * dn * dn + geo + (1 - cf) +
                          (b.stray >= 0 && classes[cls].strays[std::size_t(b.stray)].hits >= 2
                               ? wants[i].stray_cost
                               : 0.0);
      }
    best.assign(n, -1);
    std::vector<int> cur(n, -1);
    std::vector<char> used(m, 0);
    double best_cost = std::numeric_limits<double>::infinity();
    // Markers of one colour keep their arrangement: the offset between two of them should stay
    // what it was when both were last seen together (recently).
    std::vector<double> pair_dx(n * n, 0), pair_dy(n * n, 0), pair_s(n * n, 0);
    for (std::size_t i = 0; i < n; ++i)
      for (std::size_t q = 0; q < i; ++q) {
        const Track& a = tracks[wants[i].marker];
        const Track& b = tracks[wants[q].marker];
        if (!a.ever || !b.ever || a.seen_frame != b.seen_frame || frame_no - a.seen_frame > 30)
          continue;
        pair_dx[i * n + q] = a.x - b.x, pair_dy[i * n + q] = a.y - b.y;
        pair_s[i * n + q] = std::max(dist(a.x - b.x, a.y - b.y), 4 * radius_of(wants[i].marker));
      }
    auto pair_cost = [&](std::size_t i, std::size_t j) {
      double c = 0;
      const Blob& bi = all[std::size_t(cs[j])];
      for (std::size_t q = 0; q < i; ++q) {
        if (cur[q] < 0 || pair_s[i * n + q] <= 0) continue;
        const Blob& bq = all[std::size_t(cs[std::size_t(cur[q])])];
        const double ex = (bi.cx - bq.cx) - pair_dx[i * n + q];
        const double ey = (bi.cy - bq.cy) - pair_dy[i * n + q];
        c += std::min(2.0, (ex * ex + ey * ey) / (pair_s[i * n + q] * pair_s[i * n + q]));
      }
      return c;
    };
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
        self(self, i + 1, acc + cost[i * m + j] + (n > 1 ? pair_cost(i, j) : 0.0));
        used[j] = 0;
      }
      cur[i] = -1;
      self(self, i + 1, acc + miss);
    };
    rec(rec, 0, 0.0);
    for (std::size_t i = 0; i < n; ++i)
      if (best[i] >= 0) best[i] = cs[std::size_t(best[i])];
  }

  // Each place marker k's found bone neighbours put it, one per neighbour: the neighbour's blob
  // plus the bone as last seen, and that neighbour's gate (wider the longer ago the bone was
  // seen); f(x, y, gate) for each.
  template <typename F>
  void for_each_bone_place(std::size_t k, F&& f) const {
    for (const auto& [j, bi, sign] : nbrs[k]) {
      const int ai = assigned[std::size_t(j)];
      const BoneStat& bs = bones[std::size_t(bi)];
      if (ai < 0 || held[std::size_t(j)] || bs.n < 3) continue;
      const Blob& nb = cands[class_of[std::size_t(j)]][std::size_t(ai)];
      // Offset from j to k: the bone runs a -> b; sign +1 means k is a.
      const double ox = sign > 0 ? -bs.ox : bs.ox, oy = sign > 0 ? -bs.oy : bs.oy;
      const double age = double(frame_no - bs.when);
      f(nb.cx + ox, nb.cy + oy,
        std::max(3 * radius_of(k), 0.35 * bs.len) + 0.15 * bs.len * std::min(age, 10.0));
    }
  }

  // Where a marker is now, by the figure's geometry: the mean of the places its found bone
  // neighbours put it, within the widest of their gates. False when no neighbour tells.
  bool geometric_prediction(std::size_t k, double& px, double& py, double& gate) const {
    double sx = 0, sy = 0, g = 0;
    int n = 0;
    for_each_bone_place(k, [&](double x, double y, double gk) {
      sx += x, sy += y, g = std::max(g, gk);
      ++n;
    });
    if (!n) return false;
    px = sx / n, py = sy / n, gate = g;
    return true;
  }

  // How far (x, y) lies from where marker k's found bone neighbours put it, each alone, in units
  // of that neighbour's gate; the nearest. Infinity when no neighbour tells.
  double geometric_distance(std::size_t k, double x, double y) const {
    double best = std::numeric_limits<double>::infinity();
    for_each_bone_place(k, [&](double px, double py, double g) {
      best = std::min(best, dist(x - px, y - py) / g);
    });
    return best;
  }

  // One blob, one marker: two markers of different colours found on one blob (a codec shifts the
  // hue of one marker's pixels into the window of another of a near colour, so the blob is a
  // candidate of both classes; their centroids within 0.8 of the smaller radius) are not both
  // there. One gives it up and is missing this frame: the one found again this frame (step 3)
  // against one tracked near its prediction; else the one its own bones put farther from it (in
  // units of their gates); else the one of the lower confidence.
  void one_blob_one_marker() {
    const std::size_t nm = profile.markers.size();
    for (std::size_t k = 0; k < nm; ++k)
      for (std::size_t j = k + 1; j < nm; ++j) {
        if (assigned[k] < 0 || assigned[j] < 0 || held[k] || held[j]) continue;
        if (class_of[k] == class_of[j]) continue;
        const Blob& bk = cands[class_of[k]][std::size_t(assigned[k])];
        const Blob& bj = cands[class_of[j]][std::size_t(assigned[j])];
        if (dist(bk.cx - bj.cx, bk.cy - bj.cy) > 0.8 * std::min(radius_of(k), radius_of(j)))
          continue;
        const bool tk = !reacquired[k], tj = !reacquired[j];
        const double gk = geometric_distance(k, bk.cx, bk.cy);
        const double gj = geometric_distance(j, bj.cx, bj.cy);
        bool drop_k;
        if (tk != tj)
          drop_k = tj;
        else if (std::isfinite(gk) && std::isfinite(gj) && gk != gj)
          drop_k = gk > gj;
        else
          drop_k = conf(bk, k) < conf(bj, j);
        assigned[drop_k ? k : j] = -1;
      }
  }

  // Markers whose colours a codec can confuse: one colour, or hue windows within 4 degrees of each
  // other.
  bool confusable(std::size_t k, std::size_t j) const {
    if (class_of[k] == class_of[j]) return true;
    const HsvRange& a = profile.markers[k].hsv;
    const HsvRange& b = profile.markers[j].hsv;
    return hue_dist(a.h_centre(), b.h_centre()) <= a.h_width() + b.h_width() + 4;
  }

  // A marker found again this frame or a moment ago (fewer than 3 frames in a row) on a blob where
  // the bones of a missing marker of a colour it can be confused with put that one clearly better
  // than its own bones put it: of one colour, the blob is the other's (relabelled); of two colours,
  // it is not this marker's (dropped; the other one's colour did not find it).
  void fresh_identity() {
    const std::size_t nm = profile.markers.size();
    for (std::size_t k = 0; k < nm; ++k) {
      if (assigned[k] < 0 || held[k] || (!reacquired[k] && tracks[k].streak >= 3)) continue;
      const Blob& b = cands[class_of[k]][std::size_t(assigned[k])];
      const double gk = geometric_distance(k, b.cx, b.cy);
      if (!std::isfinite(gk)) continue;
      // Only a blob away from where its own bones put it (farther than its size): two markers on
      // one place (one covering the other) are not told apart this way.
      double away = std::numeric_limits<double>::infinity();
      for_each_bone_place(k, [&](double px, double py, double) {
        away = std::min(away, dist(b.cx - px, b.cy - py));
      });
      if (away <= 3 * radius_of(k)) continue;
      for (std::size_t j = 0; j < nm; ++j) {
        if (j == k || assigned[j] >= 0 || !confusable(k, j)) continue;
        const double gj = geometric_distance(j, b.cx, b.cy);
        if (!std::isfinite(gj)) continue;
        const bool same = class_of[k] == class_of[j];
        if (same ? gj + 0.15 < gk : gj < 0.25 * gk) {
          if (same) {
            assigned[j] = assigned[k];
            held[j] = conf(b, j) < opt.min_confidence;
          }
          assigned[k] = -1;
          break;
        }
      }
    }
  }

  // Frames in a row that two reported markers of one colour looked exchanged (tracked_identity()),
  // per pair k * markers + j, k < j.
  std::vector<int> crossed;
  static constexpr int kCrossFrames = 3;

  // How far the bones of marker k, put on blob x, turn from the profile's rest pose: the angle
  // between each bone to a found neighbour (not `other`) and the same bone in the profile's
  // positions, degrees, each at most 90, summed; n counts the bones. A neighbour farther from both
  // blobs x and y than the bone ever reached (itself on a wrong blob) does not count.
  double rest_turn(std::size_t k, std::size_t other, const Blob& x, const Blob& y, int& n) const {
    double sum = 0;
    n = 0;
    const auto& pk = profile.markers[k].position;
    if (!pk) return 0;
    for (const auto& [q, bi, sign] : nbrs[k]) {
      const std::size_t qq = std::size_t(q);
      const auto& pq = profile.markers[qq].position;
      if (qq == other || !pq || assigned[qq] < 0 || held[qq]) continue;
      const BoneStat& bs = bones[std::size_t(bi)];
      const Blob& nb = cands[class_of[qq]][std::size_t(assigned[qq])];
      const double reach = 1.35 * bs.len_max + 2 * radius_of(qq) + 2;
      if (bs.n < 5 ||
          std::min(dist(x.cx - nb.cx, x.cy - nb.cy), dist(y.cx - nb.cx, y.cy - nb.cy)) > reach)
        continue;
      const double rx = ((*pk)[0] - (*pq)[0]) * vw, ry = ((*pk)[1] - (*pq)[1]) * vh;
      const double a = std::atan2(x.cy - nb.cy, x.cx - nb.cx) - std::atan2(ry, rx);
      sum += std::min(90.0, hue_dist(a * 180 / kPi, 0));  // an angle's size, degrees, [0, 180]
      ++n;
    }
    return sum;
  }

  // Identity of markers tracked for a while (two of one colour, both reported): their bones to
  // their found neighbours against the profile's rest pose (the positions), as they are and with
  // the two blobs exchanged. When the exchange turns the bones clearly less from the rest pose (to
  // less than a third, by 20 degrees) in kCrossFrames frames in a row, the two are on each other's
  // blobs (put there by a glitch of the figure, a codec, both found again at once: the bones as
  // last seen, learned from such frames, keep them so) and are exchanged, with their tracks.
  void tracked_identity() {
    const std::size_t nm = profile.markers.size();
    crossed.resize(nm * nm, 0);
    for (std::size_t k = 0; k < nm; ++k)
      for (std::size_t j = k + 1; j < nm; ++j) {
        int& n = crossed[k * nm + j];
        if (class_of[k] != class_of[j] || assigned[k] < 0 || assigned[j] < 0 || held[k] ||
            held[j]) {
          n = 0;
          continue;
        }
        const Blob& bk = cands[class_of[k]][std::size_t(assigned[k])];
        const Blob& bj = cands[class_of[j]][std::size_t(assigned[j])];
        int nk = 0, nj = 0, unused = 0;
        const double cur = rest_turn(k, j, bk, bj, nk) + rest_turn(j, k, bj, bk, nj);
        const double exch = rest_turn(k, j, bj, bk, unused) + rest_turn(j, k, bk, bj, unused);
        n = nk > 0 && nj > 0 && exch < cur / 3 - 20 ? n + 1 : 0;
        if (n < kCrossFrames) continue;
        n = 0;
        std::swap(assigned[k], assigned[j]);
        std::swap(tracks[k], tracks[j]);
        held[k] = conf(bj, k) < opt.min_confidence;
        held[j] = conf(bk, j) < opt.min_confidence;
      }
  }

  // Bones with a found neighbour: the blob may not be farther from it than the bone ever was.
  // The figure's reach: a blob may not be farther from a found marker than the bones between
  // them ever reached (their longest lengths along the shortest chain of bones, with a margin).
  bool geometry_ok(std::size_t k, const Blob& b) const {
    const std::size_t nm = profile.markers.size();
    if (bones.empty()) return true;
    const double rk = radius_of(k);
    for (std::size_t j = 0; j < nm; ++j) {
      const int ai = assigned[j];
      const double reach = reach_[k * nm + j];
      if (ai < 0 || held[j] || j == k || !std::isfinite(reach)) continue;
      const Blob& nb = cands[class_of[j]][std::size_t(ai)];
      const double d = dist(b.cx - nb.cx, b.cy - nb.cy);
      if (d > reach + 2 * rk + 2) return false;
    }
    return true;
  }

  // Reach between every two markers: 1.35 x the sum of the bones' longest lengths along the
  // chain joining them (only bones seen at least 5 times); infinity when not known.
  std::vector<double> reach_;
  void update_reach() {
    const std::size_t nm = profile.markers.size();
    const double inf = std::numeric_limits<double>::infinity();
    reach_.assign(nm * nm, inf);
    if (bones.empty()) return;
    for (std::size_t i = 0; i < nm; ++i) reach_[i * nm + i] = 0;
    for (std::size_t b = 0; b < bones.size(); ++b) {
      if (bones[b].n < 5) continue;
      const Bone& bn = profile.bones[b];
      const double l = 1.35 * bones[b].len_max;
      reach_[bn.a * nm + bn.b] = std::min(reach_[bn.a * nm + bn.b], l);
      reach_[bn.b * nm + bn.a] = std::min(reach_[bn.b * nm + bn.a], l);
    }
    for (std::size_t m = 0; m < nm; ++m)
      for (std::size_t i = 0; i < nm; ++i) {
        const double im = reach_[i * nm + m];
        if (!std::isfinite(im)) continue;
        for (std::size_t j = 0; j < nm; ++j) {
          const double v = im + reach_[m * nm + j];
          if (v < reach_[i * nm + j]) reach_[i * nm + j] = v;
        }
      }
  }

  // Whether blob b is the stray st, there already when marker k was last found (Want::
  // refuse_old_strays): seen in the last frames, or where it was expected to within its radius
  // (the loose match of mark_strays() would take a marker passing a stray seen long ago).
  bool old_stray(const Blob& b, const Stray& st, std::size_t k) const {
    if (st.first > tracks[k].seen_frame) return false;
    const double dt = double(frame_no - st.last);
    if (dt <= 2) return true;
    return dist(b.cx - (st.x + st.vx * dt), b.cy - (st.y + st.vy * dt)) <= 2 + b.radius;
  }

  // Marks candidates that continue a stray blob of their colour.
  void mark_strays(std::size_t c) {
    ColourClass& cc = classes[c];
    for (Blob& b : cands[c]) {
      b.stray = -1;
      double best = 1e18;
      for (std::size_t s = 0; s < cc.strays.size(); ++s) {
        const Stray& st = cc.strays[s];
        const double dt = double(frame_no - st.last);
        const double px = st.x + st.vx * dt, py = st.y + st.vy * dt;
        const double d = dist(b.cx - px, b.cy - py);
        const double gate = 2.0 + 2 * b.radius + 2 * std::min(dt, 10.0);
        if (d < gate && d < best) best = d, b.stray = int(s);
      }
    }
  }

  template <class R>
  void run(const ImageView& im) {
    const R rd(im, remap.data());
    const bool yuv = R::kYuv;
    const std::uint16_t* lut = yuv ? lut_yuv.data() : lut_rgb.data();
    const std::uint8_t* co = yuv ? coarse_yuv.data() : coarse_rgb.data();
    const std::size_t nc = classes.size(), nm = profile.markers.size();
    const double diag = dist(double(vw), double(vh));
    std::vector<char> want(nc, 0);

    // 1. Markers found in the previous frame: a window around their prediction.
    for (std::size_t k = 0; k < nm; ++k) {
      const Track& t = tracks[k];
      if (t.lost != 0) continue;
      aims.push_back({int(class_of[k]), ahead_x(t), ahead_y(t), track_gate(k), radius_of(k), 8});
    }
    for (std::size_t k = 0; k < nm; ++k) {
      const Track& t = tracks[k];
      if (t.lost != 0) continue;
      const std::size_t c = class_of[k];
      std::fill(want.begin(), want.end(), 0);
      want[c] = 1;
      const double r = radius_of(k);
      const double half = track_gate(k) + 2 * r;
      const double px = ahead_x(t), py = ahead_y(t);
      scan(rd, lut, co, int(px - half), int(py - half), int(px + half), int(py + half), step_for(r),
           want);
    }
    // Every 16th frame the whole frame, all colours: the blobs no marker takes are followed as
    // strays before a lost marker could take one of them for itself.
    if (frame_no % kStrayScan == 1) {
      std::fill(want.begin(), want.end(), 1);
      int step = 1 << 20;
      for (std::size_t k = 0; k < nm; ++k) step = std::min(step, step_for(radius_of(k)));
      scan(rd, lut, co, 0, 0, vw - 1, vh - 1, step, want);
    }
    for (std::size_t c = 0; c < nc; ++c) mark_strays(c);

    // 2. Per colour: the tracked markers take the best blobs near their predictions.
    std::vector<Want> wants;
    std::vector<int> cs, best;
    // The (at most 8) blobs of colour c that fit the wanted markers best.
    std::vector<std::pair<double, int>> ranked;
    auto candidates = [&](std::size_t c) {
      cs.clear();
      ranked.clear();
      auto& all = cands[c];
      for (std::size_t i = 0; i < all.size(); ++i) {
        const Blob& b = all[i];
        if (b.taken || b.conf <= 0) continue;
        double best_s = -1e18;
        for (const Want& w : wants) {
          const double cf = conf(b, w.marker);
          const double d = dist(b.cx - w.px, b.cy - w.py);
          if (cf < opt.min_confidence && !w.holds(b, cf, d)) continue;
          if (d > w.gate) continue;
          const double dn = std::isfinite(w.gate) ? d / w.gate : 0.0;
          best_s = std::max(best_s, cf - w.dist_w * dn * dn);
        }
        if (best_s > -1e17) ranked.push_back({-best_s, int(i)});
      }
      std::sort(ranked.begin(), ranked.end());
      for (std::size_t i = 0; i < ranked.size() && i < 8; ++i) cs.push_back(ranked[i].second);
    };
    auto take = [&](std::size_t c) {
      for (std::size_t i = 0; i < wants.size(); ++i)
        if (best[i] >= 0) {
          const std::size_t k = wants[i].marker;
          assigned[k] = best[i];
          Blob& b = cands[c][std::size_t(best[i])];
          b.taken = true;
          held[k] = conf(b, k) < opt.min_confidence;
        }
    };
    // Colours of one marker first: markers sharing a colour are then told apart by where the
    // figure's geometry puts them, from the markers already found.
    update_reach();
    std::vector<std::size_t> order(nc);
    for (std::size_t c = 0; c < nc; ++c) order[c] = c;
    std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
      return classes[a].members.size() < classes[b].members.size();
    });
    for (std::size_t c : order) {
      wants.clear();
      const bool shared = classes[c].members.size() > 1;
      for (std::size_t k : classes[c].members) {
        const Track& t = tracks[k];
        if (t.lost != 0) continue;
        Want w{k};
        w.px = ahead_x(t), w.py = ahead_y(t);
        w.gate = track_gate(k);
        w.stray_cost = 0.6;
        // Only a slow marker: a fast one's blob is smeared by motion blur, paler and smaller,
        // and a better blob of it may lie farther along.
        if (!shared && t.streak >= 3 && t.last_conf >= 0.5 &&
            dist(t.vx, t.vy) * elapsed <= radius_of(k))
          w.hold_r = 1.2 * radius_of(k) + 2, w.hold_n = 0.75 * area_of(k);
        if (shared) w.geo = geometric_prediction(k, w.gx, w.gy, w.ggate);
        wants.push_back(w);
      }
      if (wants.empty()) continue;
      candidates(c);
      assign(wants, cs, 1.5, best, c);
      take(c);
    }

    // 3. The markers still missing: the whole frame is searched for their colours, now.
    std::vector<std::size_t> missing;
    for (std::size_t k = 0; k < nm; ++k)
      if (assigned[k] < 0) missing.push_back(k);
    if (!missing.empty()) {
      // Where the missing markers are expected: where their bone neighbours put them, or where
      // they were heading (see Aim).
      for (std::size_t k : missing) {
        const Track& t = tracks[k];
        double gx, gy, gg;
        if (geometric_prediction(k, gx, gy, gg))
          aims.push_back({int(class_of[k]), gx, gy, gg, radius_of(k), 8});
        else if (t.ever && t.lost < 8)
          aims.push_back({int(class_of[k]), ahead_x(t), ahead_y(t),
                          std::min(opt.search_radius + 2 * radius_of(k) * t.lost, 0.3 * diag),
                          radius_of(k), 8});
      }
      // A marker just lost, never seen, or hidden with no known reach: the whole frame. One
      // hidden for a while: within the figure's reach of the nearest marker found (where it can
      // reappear), and the whole frame every 8th frame.
      std::fill(want.begin(), want.end(), 0);
      int step = 1 << 20;
      std::vector<std::array<int, 5>> windows;  // x0, y0, x1, y1, class
      for (std::size_t k : missing) {
        const Track& t = tracks[k];
        double best_reach = std::numeric_limits<double>::infinity();
        std::size_t near = nm;
        if (!reach_.empty())
          for (std::size_t j = 0; j < nm; ++j)
            if (assigned[j] >= 0 && j != k && reach_[k * nm + j] < best_reach)
              best_reach = reach_[k * nm + j], near = j;
        if (t.ever && t.lost > 0 && t.lost % 8 != 0 && near < nm) {
          const Blob& nb = cands[class_of[near]][std::size_t(assigned[near])];
          const double half = best_reach + 3 * radius_of(k) + 4;
          windows.push_back({int(nb.cx - half), int(nb.cy - half), int(nb.cx + half),
                             int(nb.cy + half), int(class_of[k])});
          continue;
        }
        want[class_of[k]] = 1;
        step = std::min(step, step_for(radius_of(k)));
      }
      if (step < (1 << 20)) scan(rd, lut, co, 0, 0, vw - 1, vh - 1, step, want);
      for (std::size_t c = 0; c < nc; ++c)
        if (want[c]) scanned_full[c] = 1;
      std::vector<char> one(nc, 0);
      for (const auto& w : windows) {
        const std::size_t c = std::size_t(w[4]);
        if (want[c]) continue;  // the whole frame was searched for it anyway
        std::fill(one.begin(), one.end(), 0);
        one[c] = 1;
        int st = 1 << 20;
        for (std::size_t k : classes[c].members) st = std::min(st, step_for(radius_of(k)));
        scan(rd, lut, co, w[0], w[1], w[2], w[3], st, one);
      }
      for (std::size_t c = 0; c < nc; ++c) mark_strays(c);

      // A jump (camera bump, dropped frames): markers tracked until the previous frame all
      // missing at once, their blobs displaced by one offset.
      std::vector<std::size_t> jumped;
      int tracked_before = 0;
      for (std::size_t k = 0; k < nm; ++k) tracked_before += tracks[k].lost == 0;
      for (std::size_t k : missing)
        if (tracks[k].lost == 0) jumped.push_back(k);
      double sx = 0, sy = 0;
      bool shift = false;
      if (jumped.size() >= 2 && double(jumped.size()) >= 0.3 * tracked_before) {
        std::vector<std::array<double, 3>> offs;  // dx, dy, marker
        for (std::size_t k : jumped) {
          const Track& t = tracks[k];
          for (const Blob& b : cands[class_of[k]]) {
            if (b.taken || conf(b, k) < opt.min_confidence) continue;
            offs.push_back({b.cx - ahead_x(t), b.cy - ahead_y(t), double(k)});
          }
        }
        std::size_t best_n = 0;
        for (const auto& o : offs) {
          std::vector<char> by(nm, 0);
          double ax = 0, ay = 0;
          std::size_t n = 0;
          for (const auto& p : offs)
            if (!by[std::size_t(p[2])] && dist(p[0] - o[0], p[1] - o[1]) < 6) {
              by[std::size_t(p[2])] = 1;
              ax += p[0], ay += p[1], ++n;
            }
          if (n > best_n) best_n = n, sx = ax / double(n), sy = ay / double(n);
        }
        shift = best_n >= 2 && dist(sx, sy) > 0.5 * opt.search_radius;
      }
      if (shift) {
        jump_x = sx, jump_y = sy;
        for (std::size_t c = 0; c < nc; ++c) {
          wants.clear();
          for (std::size_t k : classes[c].members) {
            const Track& t = tracks[k];
            if (assigned[k] >= 0 || t.lost != 0) continue;
            Want w{k};
            w.px = ahead_x(t) + sx, w.py = ahead_y(t) + sy;
            w.gate = opt.search_radius;
            w.stray_cost = 0.6;
            wants.push_back(w);
          }
          if (wants.empty()) continue;
          candidates(c);
          assign(wants, cs, 1.5, best, c);
          take(c);
        }
      }
      // Reacquire the rest, in rounds: first the markers whose found bone neighbours say where
      // they are (tight, near that); when that places none, the markers of a colour of their own
      // (near where they were, their rest position, or anywhere within the figure's reach);
      // only then markers sharing a colour, so that geometry can tell them apart.
      enum Mode { kGeometry, kSolo, kShared };
      auto round = [&](Mode mode) {
        bool any = false;
        for (std::size_t c = 0; c < nc; ++c) {
          const bool shared = classes[c].members.size() > 1;
          if ((mode == kSolo && shared) || (mode == kShared && !shared)) continue;
          // Markers of a shared colour missing together are placed together (their arrangement
          // tells them apart), not one by one.
          int missing_here = 0;
          for (std::size_t k : classes[c].members) missing_here += assigned[k] < 0;
          if (mode == kGeometry && missing_here > 1) continue;
          wants.clear();
          for (std::size_t k : classes[c].members) {
            if (assigned[k] >= 0) continue;
            const Track& t = tracks[k];
            const MarkerSpec& spec = profile.markers[k];
            Want w{k};
            w.stray_cost = 0.8;
            w.refuse_old_strays = t.ever && t.lost < kJustLost;
            double gx, gy, gg;
            const bool geo = geometric_prediction(k, gx, gy, gg);
            if (mode == kGeometry) {
              if (!geo) continue;
              w.px = gx, w.py = gy, w.gate = gg;
            } else if (geo) {
              w.px = gx, w.py = gy;
              w.gate = 0.5 * diag;  // geometry_ok() keeps it within reach of the figure
              w.dist_w = 0.3;
              // Markers of a shared colour: where the bones put each is what tells them apart
              // (the distance term above is too weak at this gate to keep a knee off the other
              // knee's blob 30 px away).
              w.geo_each = classes[c].members.size() > 1;
            } else if (t.ever && t.lost < 8) {
              w.avoid_strays = true;
              // Coast on the last velocity; the gate grows with the time missing.
              const double coast = std::min(t.lost, 4) + elapsed;
              w.px = t.x + t.vx * coast, w.py = t.y + t.vy * coast;
              w.gate =
                  std::min(2 * opt.search_radius + 3 * dist(t.vx, t.vy) + 2 * radius_of(k) * t.lost,
                           0.3 * diag);
            } else if (spec.position) {
              w.px = (*spec.position)[0] * vw, w.py = (*spec.position)[1] * vh;
              // The profile's positions are where the markers are when tracking starts (a
              // suggested profile's) or a rest pose: near them first, wider later.
              const double wide = (t.ever ? 0.5 : 0.25) * diag;
              w.gate = wide;
              if (!t.ever && frame_no <= 15) {
                // Near them first; a rest position is only approximate, so farther when no
                // blob of the colour is near.
                w.gate = std::max(8 * radius_of(k), 0.06 * diag);
                bool near = false;
                for (const Blob& b : cands[c])
                  near = near || (!b.taken && conf(b, k) >= opt.min_confidence &&
                                  dist(b.cx - w.px, b.cy - w.py) <= w.gate);
                if (!near) w.gate = wide;
              }
              w.avoid_strays = !geo;
              w.dist_w = 0.5;
            } else {
              w.px = w.py = 0;
              w.gate = std::numeric_limits<double>::infinity();
              w.dist_w = 0;
              w.avoid_strays = true;
            }
            wants.push_back(w);
          }
          if (wants.empty()) continue;
          candidates(c);
          assign(wants, cs, 1.0, best, c);
          // Markers acquired with no position to go by: keep profile order left to right.
          {
            std::vector<std::size_t> free_i;
            for (std::size_t i = 0; i < wants.size(); ++i)
              if (wants[i].dist_w == 0 && best[i] >= 0) free_i.push_back(i);
            std::vector<int> js;
            for (auto i : free_i) js.push_back(best[i]);
            std::sort(js.begin(), js.end(), [&](int a, int b) {
              return cands[c][std::size_t(a)].cx < cands[c][std::size_t(b)].cx;
            });
            for (std::size_t q = 0; q < free_i.size(); ++q) best[free_i[q]] = js[q];
          }
          for (std::size_t i = 0; i < wants.size(); ++i) any = any || best[i] >= 0;
          take(c);
          // One marker of a shared colour at a time: the next is then placed by geometry.
          if (mode == kShared && any) return true;
        }
        return any;
      };
      for (std::size_t guard = 0; guard < 2 * nm + 2; ++guard) {
        if (round(kGeometry)) continue;
        if (round(kSolo)) continue;
        if (round(kShared)) continue;
        break;
      }
    }

    // 3b. Identity by the figure's geometry: one blob is one marker's, and a marker just found
    // again where a missing one of its colour belongs gives it up.
    reacquired.assign(nm, 0);
    for (std::size_t k : missing) reacquired[k] = assigned[k] >= 0;
    one_blob_one_marker();
    fresh_identity();
    tracked_identity();

    // 4. Tracks, results, what was learned.
    std::array<std::vector<double>, 3> ratios;
    for (std::size_t k = 0; k < nm; ++k) {
      Track& t = tracks[k];
      MarkerResult& res = results[k];
      const int ai = assigned[k];
      if (ai < 0) {
        res = MarkerResult{};
        if (t.lost < (1 << 20)) ++t.lost;
        t.streak = 0;
        t.last_conf = 0;
        continue;
      }
      const std::size_t c = class_of[k];
      ColourClass& cc = classes[c];
      Blob& b = cands[c][std::size_t(ai)];
      // A partly covered marker: its centre and the fraction seen from the disc its outline is
      // part of, not from the centroid of what is left.
      double cx = b.cx, cy = b.cy, seen = b.area / area_of(k), rad = b.radius;
      const bool round = b.elong > 0.85 && b.fill > 0.85 && b.fill < 1.2;
      const bool partial = seen < 0.9 || b.elong < 0.9 || b.fill < 0.9 || b.fill > 1.12;
      // The density is learned from round blobs (fitted now and then), and used for the others.
      const bool learn = round && !partial && (t.dens_n < 8 || (frame_no + k) % 4 == 0);
      if (partial || learn) {
        double fx, fy, fr, gap = 2 * kPi;
        if (fit_disc(rd, lut, b, radius_of(k), fx, fy, fr, &gap)) {
          const double dens = b.area / (kPi * fr * fr);
          if (gap < kDensityGap && dens > 0.3 && dens < 1.3) {
            t.dens_ref = t.dens_n == 0 ? dens : t.dens_ref + 0.1 * (dens - t.dens_ref);
            ++t.dens_n;
          }
          if (partial) {
            cx = fx, cy = fy, rad = fr;
            seen = dens / (t.dens_n >= 3 ? std::clamp(t.dens_ref, 0.5, 1.0) : 1.0);
          }
        }
      }
      // The camera's jump this frame (a bump, dropped frames) moved every marker at once: it is
      // not the marker's own motion, so it stays out of the velocity.
      if (t.lost == 0) {
        t.vx = 0.5 * t.vx + 0.5 * (cx - jump_x - t.x) / elapsed;
        t.vy = 0.5 * t.vy + 0.5 * (cy - jump_y - t.y) / elapsed;
      } else if (t.ever && t.lost < 4) {
        t.vx = (cx - jump_x - t.x) / (t.lost + elapsed);
        t.vy = (cy - jump_y - t.y) / (t.lost + elapsed);
      } else {
        t.vx = t.vy = 0;
      }
      // A jump is not a velocity.
      if (dist(t.vx, t.vy) > opt.search_radius) t.vx = t.vy = 0;
      t.x = cx, t.y = cy, t.lost = 0, t.ever = true;
      t.seen_frame = frame_no;
      ++t.streak;
      const double cf = conf(b, k);
      // The edge of a partly covered marker is blurred (motion, a codec's chroma): the weight
      // spilling over the cover makes it look more seen than it is. The core's share of the
      // blob against the share a fully seen one has corrects for that.
      if (t.core_ref > 0 && b.area > 0 && seen < 0.9)
        seen *= std::clamp(double(b.ncore) / b.area / t.core_ref, 0.6, 1.15);
      // A blob holding the weight of the whole disc is not covered, whatever its outline: motion
      // blur smears a fast marker into a streak whose fitted circle and paler core make it look
      // partly seen. It is reported seen at least by its share of the full area when its found
      // bone neighbours place it there (within one of their gates: not a blob of clutter the
      // marker followed), on packed RGB only (through a codec's 4:2:0 chroma the colour of a
      // covered marker bleeds over the cover and adds weight).
      const double whole = b.area / area_of(k);
      const bool smeared =
          !yuv && partial && whole >= kWholeDisc && geometric_distance(k, b.cx, b.cy) <= 1;
      const double shown = smeared ? std::max(seen, std::min(1.0, whole)) : seen;
      res.x = cx, res.y = cy, res.radius = rad, res.seen = shown;
      res.confidence = cf;
      res.visible = shown >= opt.min_seen_fraction && cf >= opt.min_confidence;
      if (!res.visible) res.confidence = 0;
      if (res.visible)
        t.last_conf = cf;
      else if (!held[k])
        t.last_conf = 0;
      // Learn the marker's area from round, plausible blobs.
      if (round && (t.area_n == 0 || (seen > 0.75 && seen < 1.33))) {
        const double a = t.area_n < 5 ? 0.5 : 0.25;
        t.area_ref = t.area_n == 0 ? b.area : t.area_ref + a * (b.area - t.area_ref);
        const double core = double(b.ncore) / std::max(1.0, b.area);
        t.core_ref = t.area_n == 0 ? core : t.core_ref + a * (core - t.core_ref);
        ++t.area_n;
      }
      // Colour: chroma of the class, the marker's colour for the lighting.
      if (round && res.visible && b.ncore > 4) {
        const double mc = double(b.csum) / b.ncore;
        cc.cref += 0.1 * (mc - cc.cref);
        double rgb[3] = {double(b.c0) / b.ncore, double(b.c1) / b.ncore, double(b.c2) / b.ncore};
        if (yuv) yuv_to_rgb(rgb[0], rgb[1], rgb[2], yuv_matrix, yuv_full, rgb[0], rgb[1], rgb[2]);
        if (!t.ref_set && t.streak >= 3) {
          for (int i = 0; i < 3; ++i) t.ref[std::size_t(i)] = rgb[i] / gain[std::size_t(i)];
          t.ref_set = true;
        } else if (t.ref_set && t.streak >= 3) {
          for (int i = 0; i < 3; ++i)
            if (t.ref[std::size_t(i)] > 8 && rgb[i] < 250)
              ratios[std::size_t(i)].push_back(rgb[i] / t.ref[std::size_t(i)]);
        }
      }
    }
    for (auto& c : classes) c.knee = float(255.0 / (0.5 * std::max(20.0, c.cref)));
    // Bones as seen now.
    for (std::size_t bi = 0; bi < bones.size(); ++bi) {
      const Bone& bn = profile.bones[bi];
      const MarkerResult& a = results[bn.a];
      const MarkerResult& b = results[bn.b];
      if (!a.visible || !b.visible) continue;
      BoneStat& s = bones[bi];
      const double ox = b.x - a.x, oy = b.y - a.y, l = dist(ox, oy);
      s.len = s.n == 0 ? l : s.len + 0.2 * (l - s.len);
      s.len_max = std::max(s.len_max * 0.998, l);
      s.ox = ox, s.oy = oy;
      s.when = frame_no;
      ++s.n;
    }
    // Strays: blobs of a marker colour that no marker took.
    for (std::size_t c = 0; c < nc; ++c) {
      ColourClass& cc = classes[c];
      std::vector<char> updated(cc.strays.size(), 0);
      for (Blob& b : cands[c]) {
        if (b.taken || b.conf <= 0) continue;
        // Only blobs that could be taken for one of the colour's markers are worth following.
        double cf = 0;
        for (std::size_t k : cc.members) cf = std::max(cf, conf(b, k));
        if (cf < opt.min_confidence) continue;
        if (b.stray >= 0 && !updated[std::size_t(b.stray)]) {
          Stray& s = cc.strays[std::size_t(b.stray)];
          const double dt = std::max(1.0, double(frame_no - s.last));
          s.vx = 0.5 * s.vx + 0.5 * (b.cx - s.x) / dt;
          s.vy = 0.5 * s.vy + 0.5 * (b.cy - s.y) / dt;
          s.x = b.cx, s.y = b.cy;
          s.hits = std::min(s.hits + 1, 1000);
          s.last = frame_no;
          updated[std::size_t(b.stray)] = 1;
        } else if (cc.strays.size() < 16) {
          cc.strays.push_back({b.cx, b.cy, 0, 0, 1, frame_no, frame_no});
          updated.push_back(1);
        }
      }
      // Forget strays not seen for a while where the class was looked for.
      std::erase_if(cc.strays, [&](const Stray& s) {
        return frame_no - s.last > (scanned_full[c] ? 30u : 300u);
      });
    }
    // Lighting: the median ratio of the markers' colours to their references, per channel.
    if (profile.adapt > 0 && ratios[0].size() >= 3) {
      bool changed = false;
      for (int i = 0; i < 3; ++i) {
        auto& v = ratios[std::size_t(i)];
        std::nth_element(v.begin(), v.begin() + long(v.size() / 2), v.end());
        const double m = std::clamp(v[v.size() / 2], 0.5, 2.0);
        gain[std::size_t(i)] += profile.adapt * (m - gain[std::size_t(i)]);
        if (std::fabs(gain[std::size_t(i)] / lut_gain[std::size_t(i)] - 1) > 0.03) changed = true;
      }
      // The Y'CbCr table is rebuilt when the light moved by more than 3 %; the RGB maps follow
      // every change (cheap).
      if (changed) yuv_valid = false;
    }
  }

  void detect(const ImageView& im, double frames) {
    if (!std::isfinite(frames) || frames < 1)
      throw Error("marker detection: frames since the previous one must be at least 1");
    elapsed = std::min(frames, 30.0);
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
  const double old_margin = impl_->opt.hue_margin;
  impl_->opt = options;
  if (options.hue_margin != old_margin) {
    impl_->build_hue_classes();
    impl_->rgb_valid = impl_->yuv_valid = false;
  }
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

const std::vector<MarkerResult>& MarkerDetector::detect(const ImageView& image, double frames) {
  impl_->detect(image, frames);
  return impl_->results;
}

HsvRange MarkerDetector::current_range(std::size_t k) const {
  // The profile's window as it applies to the camera's pixels: value scaled by the lighting.
  HsvRange r = impl_->classes.at(impl_->class_of.at(k)).range;
  const auto& g = impl_->gain;
  const double lum = 0.299 * g[0] + 0.587 * g[1] + 0.114 * g[2];
  if (r.v_lo > 0.0005) r.v_lo = std::clamp(r.v_lo * lum, 0.0, 1.0);
  if (r.v_hi < 0.9995) r.v_hi = std::clamp(r.v_hi * lum, 0.0, 1.0);
  return r;
}

std::array<double, 3> MarkerDetector::lighting() const { return impl_->gain; }

double frames_between(std::int64_t previous_ns, std::int64_t now_ns, std::int64_t frame_ns) {
  if (previous_ns < 0 || now_ns < 0 || frame_ns <= 0 || now_ns <= previous_ns) return 1;
  const double n = std::round(double(now_ns - previous_ns) / double(frame_ns));
  return std::clamp(n, 1.0, 30.0);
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
