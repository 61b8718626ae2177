// The capture benchmark (docs/benchmarks.md, "Capture benchmark"): markertrack on MSR Action3D
// motion drawn as marker videos unlike humanoidsrc (core/capture_scene.hpp), per condition and
// with every condition at once, raw and through MJPG and H.264 (GStreamer), with the profile a
// careful user writes from the suit's true colours and the take's first frame
// (capture::take_profile), and the plain OpenCV approach for comparison. Scored by
// core/capture_score.hpp. Rows "CONDITION,suggest" register the markers first as `mimic markers
// suggest CLIP --layout` does (core/marker_register.hpp, the take's first --clip frames, the suit's
// layout file pipelines/profiles/body13.layout.yaml with its rest pose, or --layout FILE) and
// track with that profile unedited.
//
//   bench_capture [--split dev|held-out] [--per-subject N] [--frames N] [--rows a,b,...]
//                 [--msr DIR] [--json FILE] [--write DIR] [--layout FILE] [--pixels N]
//                 [--hue-margin DEG]
//
// Parameters are chosen on the development takes (MSR training subjects 1, 3, 5, 7, 9); the
// figures reported in docs/ come from the held-out takes (test subjects 2, 4, 6, 8, 10), the
// default here.
#include <gst/gst.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <optional>
#include <string>
#include <vector>

#include "base/error.hpp"
#include "capture_codec.hpp"
#include "core/capture_scene.hpp"
#include "core/capture_score.hpp"
#include "core/layout_file.hpp"
#include "core/marker_detect.hpp"
#include "core/marker_register.hpp"

using namespace mimic;
using capture::Conditions;

namespace {

struct Row {
  std::string name;
  Conditions cond;
  std::string codec;                    // "", "mjpg", "h264"
  std::string profile = "suit";         // the profile: "suit" (capture::take_profile)
  std::string tracker = "markertrack";  // or "opencv"
};

std::vector<Row> all_rows() {
  std::vector<Row> r;
  const Conditions none = Conditions::none(), all = Conditions::all();
  r.push_back({"none", none, ""});
  for (const char* c : {"clutter", "distractors", "lighting", "noise", "blur", "occlusion", "jumps",
                        "drops", "shake"})
    r.push_back({c, Conditions::parse(c), ""});
  r.push_back({"mjpg", none, "mjpg"});
  r.push_back({"h264", none, "h264"});
  r.push_back({"all", all, ""});
  r.push_back({"all+mjpg", all, "mjpg"});
  r.push_back({"all+h264", all, "h264"});
  r.push_back({"all,opencv", all, "", "suit", "opencv"});
  // Registration by `markers suggest` from the take's first frames with the suit's layout
  // (capture::layout(): names and bones only), then markertrack with that profile unedited.
  for (const char* c : {"none", "clutter", "distractors", "lighting", "noise", "blur", "occlusion",
                        "jumps", "drops", "shake", "all"})
    r.push_back({std::string(c) + ",suggest", Conditions::parse(c), "", "suggest"});
  return r;
}

// OpenCV's H is 0..179, S and V 0..255; a wrapping hue window needs two ranges.
struct CvWindow {
  cv::Scalar lo1, hi1, lo2, hi2;
  bool wraps;
};

std::vector<CvWindow> cv_windows(const MarkerProfile& p) {
  std::vector<CvWindow> out;
  for (const auto& m : p.markers) {
    const HsvRange& r = m.hsv;
    CvWindow c{};
    const double s0 = r.s_lo * 255, s1 = r.s_hi * 255, v0 = r.v_lo * 255, v1 = r.v_hi * 255;
    c.wraps = r.h_lo > r.h_hi;
    c.lo1 = {r.h_lo / 2, s0, v0};
    c.hi1 = {c.wraps ? 180 : r.h_hi / 2, s1, v1};
    c.lo2 = {0, s0, v0};
    c.hi2 = {r.h_hi / 2, s1, v1};
    out.push_back(c);
  }
  return out;
}

// The plain approach: per marker, HSV conversion, inRange and the moments of the whole mask.
Frame opencv_track(const cv::Mat& bgr, const std::vector<CvWindow>& ws) {
  cv::Mat hsv, mask, mask2;
  cv::cvtColor(bgr, hsv, cv::COLOR_BGR2HSV);
  Frame f(ws.size());
  for (std::size_t k = 0; k < ws.size(); ++k) {
    cv::inRange(hsv, ws[k].lo1, ws[k].hi1, mask);
    if (ws[k].wraps) {
      cv::inRange(hsv, ws[k].lo2, ws[k].hi2, mask2);
      mask |= mask2;
    }
    const cv::Moments mo = cv::moments(mask, true);
    if (mo.m00 > 0) f.markers[k] = Marker::at(mo.m10 / mo.m00 + 0.5, mo.m01 / mo.m00 + 0.5);
  }
  return f;
}

Frame to_frame(const std::vector<MarkerResult>& res) {
  Frame f(res.size());
  for (std::size_t k = 0; k < res.size(); ++k)
    if (res[k].visible) f.markers[k] = Marker::at(res[k].x, res[k].y, kNaN, res[k].confidence);
  return f;
}

struct TakeResult {
  std::string take;
  capture::Score score;
  double kbit_s = 0;  // encoded bitrate, when a codec was used
  std::string note;
};

// Frame intervals since the previous frame, as a camera's timestamps say (1, or n + 1 after n
// dropped frames); 1 always with --no-timestamps (a stream whose timestamps hide the drops).
bool g_timestamps = true;
double elapsed(const capture::FrameTruth& t) {
  return g_timestamps ? 1.0 + double(t.dropped_before) : 1.0;
}
int g_diag = 0;           // --diag N: print up to N failures per take
std::size_t g_clip = 60;  // --clip N: frames `markers suggest` registers from
RestPose g_rest;          // the --layout file's rest pose (the suit's markers and bones)
// --min-seen F: the detector's min_seen_fraction (chosen on the development takes).
DetectorOptions g_options;
// --mix FIELDS (diagnosis of the suggest rows): the registered profile with these fields of each
// named marker taken from the truth profile (capture::take_profile) instead: any of hsv (or hue,
// sat, val), size, position, bones (comma separated). What remains registered is what a row's loss
// comes from.
std::string g_mix;
// --tracks (with --diag, register12): print every track registration considered.
bool g_tracks = false;

// Detector frames per CPU second on the takes' frames held in memory (all conditions, raw BGR).
double cpu_now() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return double(t.tv_sec) + 1e-9 * double(t.tv_nsec);
}

void speed(const std::vector<capture::TakeSpec>& specs, const std::string& msr,
           std::size_t frames) {
  double total_cpu = 0;
  long total_n = 0;
  for (capture::TakeSpec s : specs) {
    s.conditions = Conditions::all();
    s.max_frames = frames;
    const capture::Take take(s, msr);
    std::vector<cv::Mat> f(take.frames());
    for (std::size_t i = 0; i < f.size(); ++i) take.render(i, f[i]);
    MarkerDetector det(capture::take_profile(take), g_options);
    volatile double sink = 0;
    const int reps = std::getenv("SPEED_REPS") ? std::atoi(std::getenv("SPEED_REPS")) : 3;
    for (int rep = 0; rep < reps; ++rep) {
      det.reset();
      const double c0 = cpu_now();
      for (const cv::Mat& m : f)
        sink = sink +
               det.detect(packed_view(PixelFormat::BGR, m.data, m.cols, m.rows, int(m.step)))[0].x;
      const double c = cpu_now() - c0;
      if (rep > 0) total_cpu += c, total_n += long(f.size());
    }
    // Warm: each frame right after it was made (in the cache, as in a pipeline).
    {
      det.reset();
      double warm = 0;
      cv::Mat w;
      for (std::size_t i = 0; i < f.size(); ++i) {
        f[i].copyTo(w);
        const double c0 = cpu_now();
        sink = sink +
               det.detect(packed_view(PixelFormat::BGR, w.data, w.cols, w.rows, int(w.step)))[0].x;
        warm += cpu_now() - c0;
      }
      std::printf("speed %s: %zu frames, warm %.1f us/frame\n", s.name().c_str(), f.size(),
                  1e6 * warm / double(f.size()));
    }
  }
  std::printf(
      "markertrack on the capture frames (all conditions, 640x480 BGR): %.0f fps (%.1f us/frame)\n",
      double(total_n) / total_cpu, 1e6 * total_cpu / double(total_n));
}

// One line per failure of a frame (what the truth says, what was reported).
void diagnose(const capture::FrameTruth& t, const std::vector<MarkerResult>& res,
              const std::vector<int>& to_layout, int& budget) {
  const Layout& l = capture::layout();
  for (std::size_t k = 0; k < res.size() && budget > 0; ++k) {
    if (to_layout[k] < 0) continue;
    const capture::MarkerTruth& m = t.markers[std::size_t(to_layout[k])];
    const MarkerResult& r = res[k];
    const double e = std::hypot(r.x - m.x, r.y - m.y);
    const double gate = std::max(2.5, 0.75 * m.radius);
    const char* what = nullptr;
    if (!m.visible && r.visible)
      what = "HIDDEN-REPORTED";
    else if (m.visible && !r.visible)
      what = "MISS";
    else if (m.visible && r.visible && e > gate)
      what = "WRONG";
    else if (m.visible && r.visible && e > 1.5)
      what = "BIG-ERROR";
    if (!what) continue;
    --budget;
    std::fprintf(stderr,
                 "    frame %zu %s %s: truth (%.1f, %.1f) r %.1f seen %.2f%s; result (%.1f, %.1f) "
                 "seen %.2f conf %.2f r %.1f, %.1f px off\n",
                 t.index, l.names()[std::size_t(to_layout[k])].c_str(), what, m.x, m.y, m.radius,
                 m.seen, t.bump ? " BUMP" : (t.dropped_before ? " DROP" : ""), r.x, r.y, r.seen,
                 r.confidence, r.radius, e);
  }
}

TakeResult run_take(const capture::Take& take, const Row& row) {
  TakeResult r;
  r.take = take.spec().name();
  capture::Scorer scorer;
  MarkerProfile profile;
  if (row.profile == "suggest") {
    // What `mimic markers suggest CLIP --layout L` does: the clip's first frames, the layout.
    std::vector<cv::Mat> clip(std::min(g_clip, take.frames()));
    std::vector<capture::FrameTruth> truth;
    for (std::size_t i = 0; i < clip.size(); ++i) truth.push_back(take.render(i, clip[i]));
    Registration reg;
    try {
      reg = register_markers(clip, &capture::layout(), 0, {}, g_rest);
    } catch (const Error& e) {
      r.note = std::string("registration failed: ") + e.what();
      return r;
    }
    profile = reg.profile;
    // Named right: the marker's blob lies on the marker of that name where it was first seen.
    int right = 0;
    std::string wrong;
    for (std::size_t k = 0; k < reg.kept.size(); ++k) {
      const ClipTrack& t = reg.tracks[reg.kept[k]];
      const auto li = capture::layout().index_of(t.name);
      const capture::MarkerTruth& m = truth[t.first].markers[*li];
      if (std::hypot(t.x0 - m.x, t.y0 - m.y) <= std::max(3.0, m.radius)) {
        ++right;
      } else {
        // Which marker it is instead, if any.
        std::string is = "clutter";
        for (std::size_t j = 0; j < truth[t.first].markers.size(); ++j) {
          const capture::MarkerTruth& o = truth[t.first].markers[j];
          if (std::hypot(t.x0 - o.x, t.y0 - o.y) <= std::max(3.0, o.radius))
            is = capture::layout().names()[j];
        }
        wrong += " " + t.name + "=" + is;
      }
    }
    r.note = "suggest: " + std::to_string(right) + "/" + std::to_string(capture::kMarkerCount) +
             " named right, " + std::to_string(reg.tracks.size()) + " tracks, " +
             std::to_string(reg.colours) + " colours";
    if (!wrong.empty()) r.note += ", wrong:" + wrong;
    for (const auto& miss : reg.missing) r.note += ", missing " + miss;
    // --diag: the camera's estimated shift against the truth, and the tracks that lie on each
    // marker where they were first seen (presence, motion).
    if (g_diag > 0) {
      double worst = 0, sum = 0;
      std::size_t at = 0;
      for (std::size_t i = 0; i < clip.size(); ++i) {
        const double e = std::hypot(reg.camera[i].x - (truth[i].camera_x - truth[0].camera_x),
                                    reg.camera[i].y - (truth[i].camera_y - truth[0].camera_y));
        sum += e;
        if (e > worst) worst = e, at = i;
      }
      std::fprintf(stderr, "    camera shift error: mean %.2f px, worst %.2f px (frame %zu)\n",
                   sum / double(clip.size()), worst, at);
      const Layout& l = capture::layout();
      // --diag with --tracks: every track registration considered (register12).
      if (g_tracks)
        for (const ClipTrack& t : reg.tracks)
          std::fprintf(
              stderr,
              "    track from %zu at (%.1f, %.1f) present %.2f motion %.1f hue %.0f s %.2f "
              "v %.2f r %.1f%s%s\n",
              t.first, t.x0, t.y0, t.presence, t.motion, t.hue, t.saturation, t.value, t.radius,
              t.pale ? " pale" : "", t.name.empty() ? "" : (" = " + t.name).c_str());
      for (std::size_t j = 0; j < l.size(); ++j) {
        std::string on;
        for (const ClipTrack& t : reg.tracks) {
          const capture::MarkerTruth& m = truth[t.first].markers[j];
          if (std::hypot(t.x0 - m.x, t.y0 - m.y) > std::max(3.0, m.radius)) continue;
          char buf[160];
          std::snprintf(buf, sizeof buf, " [from %zu present %.2f motion %.1f hue %.0f r %.1f%s%s]",
                        t.first, t.presence, t.motion, t.hue, t.radius, t.pale ? " pale" : "",
                        t.name.empty() ? "" : (" = " + t.name).c_str());
          on += buf;
        }
        const capture::MarkerTruth& m0 = truth[0].markers[j];
        std::fprintf(stderr, "    %s (frame 0: %.1f, %.1f r %.1f seen %.2f):%s\n",
                     l.names()[j].c_str(), m0.x, m0.y, m0.radius, m0.seen,
                     on.empty() ? " no track" : on.c_str());
      }
    }
    if (reg.search_exhausted) r.note += ", search exhausted";
    if (!g_mix.empty() || g_diag > 0) {
      const MarkerProfile truth_profile = capture::take_profile(take);
      const Layout& l = capture::layout();
      auto has = [&](const char* f) {
        return ("," + g_mix + ",").find(std::string(",") + f + ",") != std::string::npos;
      };
      for (MarkerSpec& s : profile.markers) {
        const auto li = l.index_of(s.name);
        if (!li) continue;
        const MarkerSpec& t = truth_profile.markers[*li];
        if (g_diag > 0) {
          // The sizes are both at the profile's frame height.
          std::fprintf(stderr,
                       "    profile %s: suggest h %.1f..%.1f s %.2f..%.2f v %.2f..%.2f size %.1f; "
                       "truth h %.1f..%.1f s %.2f..%.2f v %.2f..%.2f size %.1f\n",
                       s.name.c_str(), s.hsv.h_lo, s.hsv.h_hi, s.hsv.s_lo, s.hsv.s_hi, s.hsv.v_lo,
                       s.hsv.v_hi, s.size * truth_profile.frame_height / profile.frame_height,
                       t.hsv.h_lo, t.hsv.h_hi, t.hsv.s_lo, t.hsv.s_hi, t.hsv.v_lo, t.hsv.v_hi,
                       t.size);
        }
        if (has("hsv") || has("hue")) s.hsv.h_lo = t.hsv.h_lo, s.hsv.h_hi = t.hsv.h_hi;
        if (has("hsv") || has("sat")) s.hsv.s_lo = t.hsv.s_lo, s.hsv.s_hi = t.hsv.s_hi;
        if (has("hsv") || has("val")) s.hsv.v_lo = t.hsv.v_lo, s.hsv.v_hi = t.hsv.v_hi;
        if (has("size")) s.size = t.size * profile.frame_height / truth_profile.frame_height;
        if (has("position")) s.position = t.position;
      }
      if (has("bones")) {
        profile.bones.clear();
        for (const Bone& b : truth_profile.bones) {
          std::optional<std::size_t> a, c;
          for (std::size_t k = 0; k < profile.markers.size(); ++k) {
            if (profile.markers[k].name == l.names()[b.a]) a = k;
            if (profile.markers[k].name == l.names()[b.b]) c = k;
          }
          if (a && c) profile.bones.push_back({*a, *c});
        }
      }
    }
  } else {
    profile = capture::take_profile(take);
  }
  // The profile's names in the layout's order.
  const Layout& layout = capture::layout();
  std::vector<int> to_layout(profile.markers.size(), -1);
  for (std::size_t k = 0; k < profile.markers.size(); ++k)
    if (auto i = layout.index_of(profile.markers[k].name)) to_layout[k] = int(*i);
  auto in_layout = [&](const Frame& f) {
    Frame out(layout.size());
    for (std::size_t k = 0; k < f.markers.size(); ++k)
      if (to_layout[k] >= 0) out.markers[std::size_t(to_layout[k])] = f.markers[k];
    return out;
  };
  cv::Mat bgr;
  int budget = g_diag;
  if (row.tracker == "opencv") {
    const auto ws = cv_windows(profile);
    for (std::size_t i = 0; i < take.frames(); ++i) {
      const capture::FrameTruth t = take.render(i, bgr);
      scorer.frame(t, in_layout(opencv_track(bgr, ws)));
    }
  } else if (row.codec.empty()) {
    MarkerDetector det(profile, g_options);
    for (std::size_t i = 0; i < take.frames(); ++i) {
      const capture::FrameTruth t = take.render(i, bgr);
      const auto& res = det.detect(
          packed_view(PixelFormat::BGR, bgr.data, bgr.cols, bgr.rows, int(bgr.step)), elapsed(t));
      scorer.frame(t, in_layout(to_frame(res)));
      if (budget > 0) diagnose(t, res, to_layout, budget);
    }
  } else {
    MarkerDetector det(profile, g_options);
    std::vector<capture::FrameTruth> truths;
    capture_test::CodecRoundTrip rt(row.codec, take.spec().width, take.spec().height,
                                    take.spec().fps, [&](std::size_t i, const ImageView& v) {
                                      const auto& res = det.detect(v, elapsed(truths.at(i)));
                                      scorer.frame(truths.at(i), in_layout(to_frame(res)));
                                      if (budget > 0)
                                        diagnose(truths.at(i), res, to_layout, budget);
                                    });
    for (std::size_t i = 0; i < take.frames(); ++i) {
      truths.push_back(take.render(i, bgr));
      rt.push(bgr);
    }
    rt.finish();
    r.kbit_s = double(rt.encoded_bytes()) * 8 / 1000 / (double(take.frames()) / take.spec().fps);
  }
  r.score = scorer.score();
  return r;
}

// --pixels N: what a codec does to the markers' pixels. For the first N frames of a take, every
// pixel of every fully seen marker's disc (centre within the truth's radius), raw (BGR) and
// decoded (I420 read with bilinear chroma, as the detector reads it): in the profile's window or
// not and why, the hue's offset from the window's centre, the saturation and the chroma against
// the raw ones, per ring of the disc.
void pixels(const capture::Take& take, const Row& row, std::size_t nframes) {
  const MarkerProfile profile = capture::take_profile(take);
  const Layout& layout = capture::layout();
  const std::size_t nm = profile.markers.size();
  struct Acc {
    long n = 0, raw_in = 0, dec_in = 0, hue_out = 0, sat_out = 0, val_out = 0;
    long ring_n[3] = {0, 0, 0}, ring_raw[3] = {0, 0, 0}, ring_dec[3] = {0, 0, 0};
    double raw_chroma = 0, dec_chroma = 0, dhue = 0, dhue_abs = 0;
    long hist[41] = {};  // decoded hue minus the window's centre, -20..20 degrees
    double r = 0;
    long discs = 0;
  };
  std::vector<Acc> acc(nm);
  std::vector<cv::Mat> raw;
  std::vector<capture::FrameTruth> truths;
  auto hsv_of = [](double r, double g, double b, double& h, double& s, double& v) {
    rgb_to_hsv(r, g, b, h, s, v);
  };
  auto yuv_rgb = [](const ImageView& im, int x, int y, double& r, double& g, double& b) {
    auto chroma = [&](int plane, int px, int py) {
      const int cw = (im.width + 1) / 2, ch = (im.height + 1) / 2;
      auto tap = [](int q, bool cos, int n, int& i, int& i2, double& wa) {
        i = q >> 1;
        if (cos) {
          i2 = std::min(i + 1, n - 1);
          wa = (q & 1) ? 0.5 : 1.0;
        } else {
          i2 = (q & 1) ? std::min(i + 1, n - 1) : std::max(i - 1, 0);
          wa = 0.75;
        }
      };
      int i, i2, j, j2;
      double wa, va;
      tap(px, im.chroma_h_cosited, cw, i, i2, wa);
      tap(py, im.chroma_v_cosited, ch, j, j2, va);
      const std::uint8_t* p = im.data[plane];
      const int st = im.stride[plane];
      const double top = wa * p[j * st + i] + (1 - wa) * p[j * st + i2];
      const double bot = wa * p[j2 * st + i] + (1 - wa) * p[j2 * st + i2];
      return va * top + (1 - va) * bot;
    };
    const double Y = im.data[0][y * im.stride[0] + x];
    const double U = chroma(1, x, y), V = chroma(2, x, y);
    double yy, cb, cr;
    if (im.full_range)
      yy = Y / 255, cb = (U - 128) / 255, cr = (V - 128) / 255;
    else
      yy = (Y - 16) / 219, cb = (U - 128) / 224, cr = (V - 128) / 224;
    const double kr = im.matrix == YuvMatrix::BT709 ? 0.2126 : 0.299,
                 kb = im.matrix == YuvMatrix::BT709 ? 0.0722 : 0.114;
    const double rr = yy + 2 * (1 - kr) * cr, bb = yy + 2 * (1 - kb) * cb;
    const double gg = (yy - kr * rr - kb * bb) / (1 - kr - kb);
    r = std::clamp(rr, 0.0, 1.0) * 255, g = std::clamp(gg, 0.0, 1.0) * 255,
    b = std::clamp(bb, 0.0, 1.0) * 255;
  };
  auto visit = [&](std::size_t fi, const ImageView* dec) {
    const capture::FrameTruth& t = truths[fi];
    const cv::Mat& bgr = raw[fi];
    for (std::size_t k = 0; k < nm; ++k) {
      const auto li = layout.index_of(profile.markers[k].name);
      const capture::MarkerTruth& m = t.markers[*li];
      if (!m.visible || m.seen < 0.99) continue;
      Acc& a = acc[k];
      const HsvRange& w = profile.markers[k].hsv;
      ++a.discs;
      a.r += m.radius;
      for (int y = int(m.y - m.radius) - 1; y <= int(m.y + m.radius) + 1; ++y)
        for (int x = int(m.x - m.radius) - 1; x <= int(m.x + m.radius) + 1; ++x) {
          if (x < 0 || y < 0 || x >= bgr.cols || y >= bgr.rows) continue;
          const double d = std::hypot(x + 0.5 - m.x, y + 0.5 - m.y) / m.radius;
          if (d > 1) continue;
          const int ring = d < 0.5 ? 0 : d < 0.8 ? 1 : 2;
          const cv::Vec3b q = bgr.at<cv::Vec3b>(y, x);
          double h, s, v, r, g, b;
          hsv_of(q[2], q[1], q[0], h, s, v);
          const bool rin = w.contains(h, s, v);
          const double rc = s * v * 255;
          double h2 = h, s2 = s, v2 = v;
          if (dec) {
            yuv_rgb(*dec, x, y, r, g, b);
            hsv_of(r, g, b, h2, s2, v2);
          }
          const bool din = w.contains(h2, s2, v2);
          ++a.n, a.raw_in += rin, a.dec_in += din;
          ++a.ring_n[ring], a.ring_raw[ring] += rin, a.ring_dec[ring] += din;
          a.raw_chroma += rc, a.dec_chroma += s2 * v2 * 255;
          double dh = h2 - w.h_centre();
          dh -= 360 * std::round(dh / 360);
          a.dhue += dh, a.dhue_abs += std::fabs(dh);
          ++a.hist[std::clamp(int(std::lround(dh)), -20, 20) + 20];
          if (!din) {
            double hh = h2 - w.h_centre();
            hh -= 360 * std::round(hh / 360);
            if (std::fabs(hh) > w.h_width())
              ++a.hue_out;
            else if (s2 < w.s_lo || s2 > w.s_hi)
              ++a.sat_out;
            else
              ++a.val_out;
          }
        }
    }
  };
  cv::Mat bgr;
  const std::size_t n = std::min(nframes, take.frames());
  if (row.codec.empty()) {
    for (std::size_t i = 0; i < n; ++i) {
      truths.push_back(take.render(i, bgr));
      raw.push_back(bgr.clone());
      visit(i, nullptr);
    }
  } else {
    capture_test::CodecRoundTrip rt(row.codec, take.spec().width, take.spec().height,
                                    take.spec().fps,
                                    [&](std::size_t i, const ImageView& v) { visit(i, &v); });
    for (std::size_t i = 0; i < n; ++i) {
      truths.push_back(take.render(i, bgr));
      raw.push_back(bgr.clone());
      rt.push(bgr);
    }
    rt.finish();
  }
  std::printf(
      "pixels of fully seen markers, %s, %s, first %zu frames (window: hue centre +- "
      "half-width, s_lo):\n",
      take.spec().name().c_str(), row.name.c_str(), n);
  for (std::size_t k = 0; k < nm; ++k) {
    const Acc& a = acc[k];
    if (a.n == 0) continue;
    const HsvRange& w = profile.markers[k].hsv;
    const double N = double(a.n);
    std::printf(
        "  %-10s r %.1f (%ld discs) window %.1f+-%.1f s>=%.2f: in raw %.3f decoded %.3f "
        "[rings <0.5 %.2f/%.2f, 0.5-0.8 %.2f/%.2f, 0.8-1 %.2f/%.2f]; out by hue %.3f sat %.3f "
        "val %.3f; hue off %.1f (|%.1f|); chroma %.0f -> %.0f\n",
        profile.markers[k].name.c_str(), a.r / double(a.discs), a.discs, w.h_centre(), w.h_width(),
        w.s_lo, a.raw_in / N, a.dec_in / N, a.ring_raw[0] / std::max(1.0, double(a.ring_n[0])),
        a.ring_dec[0] / std::max(1.0, double(a.ring_n[0])),
        a.ring_raw[1] / std::max(1.0, double(a.ring_n[1])),
        a.ring_dec[1] / std::max(1.0, double(a.ring_n[1])),
        a.ring_raw[2] / std::max(1.0, double(a.ring_n[2])),
        a.ring_dec[2] / std::max(1.0, double(a.ring_n[2])), a.hue_out / N, a.sat_out / N,
        a.val_out / N, a.dhue / N, a.dhue_abs / N, a.raw_chroma / N, a.dec_chroma / N);
    std::printf("             hue off histogram (-20..20):");
    for (int i = 0; i < 41; ++i) std::printf(" %ld", a.hist[i]);
    std::printf("\n");
  }
}

void write_take(const capture::Take& take, const std::string& dir) {
  std::filesystem::create_directories(dir);
  cv::Mat bgr;
  std::ofstream truth(dir + "/truth.csv");
  truth << "frame,time,bump,dropped";
  for (const auto& m : capture::suit())
    truth << "," << m.name << ".x," << m.name << ".y," << m.name << ".r," << m.name << ".seen";
  truth << "\n";
  for (std::size_t i = 0; i < take.frames(); ++i) {
    const capture::FrameTruth t = take.render(i, bgr);
    char name[64];
    std::snprintf(name, sizeof name, "/frame%04zu.png", i);
    cv::imwrite(dir + name, bgr);
    truth << i << "," << t.time << "," << t.bump << "," << t.dropped_before;
    for (const auto& m : t.markers)
      truth << "," << m.x << "," << m.y << "," << m.radius << "," << m.seen;
    truth << "\n";
  }
  std::ofstream(dir + "/profile.yaml") << capture::take_profile(take).to_yaml();
}

}  // namespace

int main(int argc, char** argv) {
  gst_init(&argc, &argv);
  cv::setNumThreads(1);
  std::string split = "held-out", json, write_dir, rows_arg, only_take;
  std::string layout_file =
      std::string(MIMIC_BENCH_SOURCE_DIR) + "/pipelines/profiles/body13.layout.yaml";
  std::string msr = std::string(MIMIC_SHARED_DIR) + "/data/msr-action3d-2d";
  int per_subject = 2;
  std::size_t frames = 0;
  bool speed_only = false;
  std::size_t pixel_frames = 0;
  for (int i = 1; i < argc; ++i) {
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "bench_capture: %s needs a value\n", argv[i]);
        std::exit(2);
      }
      return argv[++i];
    };
    if (!std::strcmp(argv[i], "--split"))
      split = next();
    else if (!std::strcmp(argv[i], "--per-subject"))
      per_subject = std::atoi(next().c_str());
    else if (!std::strcmp(argv[i], "--frames"))
      frames = std::size_t(std::atol(next().c_str()));
    else if (!std::strcmp(argv[i], "--rows"))
      rows_arg = next();
    else if (!std::strcmp(argv[i], "--msr"))
      msr = next();
    else if (!std::strcmp(argv[i], "--json"))
      json = next();
    else if (!std::strcmp(argv[i], "--write"))
      write_dir = next();
    else if (!std::strcmp(argv[i], "--diag"))
      g_diag = std::atoi(next().c_str());
    else if (!std::strcmp(argv[i], "--clip"))
      g_clip = std::size_t(std::atol(next().c_str()));
    else if (!std::strcmp(argv[i], "--min-seen"))
      g_options.min_seen_fraction = std::atof(next().c_str());
    else if (!std::strcmp(argv[i], "--hue-margin"))
      g_options.hue_margin = std::atof(next().c_str());
    else if (!std::strcmp(argv[i], "--no-timestamps"))
      g_timestamps = false;
    else if (!std::strcmp(argv[i], "--take"))
      only_take = next();
    else if (!std::strcmp(argv[i], "--pixels"))
      pixel_frames = std::size_t(std::atol(next().c_str()));
    else if (!std::strcmp(argv[i], "--speed"))
      speed_only = true;
    else if (!std::strcmp(argv[i], "--layout"))
      layout_file = next();
    else if (!std::strcmp(argv[i], "--mix"))
      g_mix = next();
    else if (!std::strcmp(argv[i], "--tracks"))
      g_tracks = true;
    else {
      std::fprintf(
          stderr,
          "usage: bench_capture [--split dev|held-out] [--per-subject N] [--frames N] "
          "[--rows a,b,...] [--msr DIR] [--json FILE] [--write DIR] [--min-seen F] "
          "[--clip N] [--take NAME] [--layout FILE] [--mix FIELDS] [--diag N] [--tracks] [--speed] "
          "[--no-timestamps] [--pixels N] [--hue-margin DEG]\n");
      return 2;
    }
  }
  try {
    LayoutFile lf = read_layout_with_rest(layout_file);
    if (!(lf.layout.names() == capture::layout().names()) ||
        !(lf.layout.bones() == capture::layout().bones()))
      throw Error(layout_file + ": not the suit's 13 markers and 12 bones in the suit's order");
    g_rest = lf.rest;
  } catch (const Error& e) {
    std::fprintf(stderr, "bench_capture: %s\n", e.what());
    return 1;
  }
  if (split != "dev" && split != "held-out") {
    std::fprintf(stderr, "bench_capture: --split is dev or held-out\n");
    return 2;
  }
  std::vector<Row> rows = all_rows();
  if (!rows_arg.empty()) {
    std::vector<Row> pick;
    std::size_t a = 0;
    while (a <= rows_arg.size()) {
      std::size_t b = rows_arg.find(';', a);
      if (b == std::string::npos) b = rows_arg.size();
      const std::string want = rows_arg.substr(a, b - a);
      bool ok = false;
      for (const Row& r : rows)
        if (r.name == want) pick.push_back(r), ok = true;
      if (!ok) {
        std::fprintf(stderr, "bench_capture: unknown row '%s'; rows:", want.c_str());
        for (const Row& r : rows) std::fprintf(stderr, " %s", r.name.c_str());
        std::fprintf(stderr, " (separate with ';')\n");
        return 2;
      }
      a = b + 1;
    }
    rows = pick;
  }
  std::vector<capture::TakeSpec> specs;
  try {
    specs = capture::benchmark_takes(
        msr, split == "dev" ? capture::Split::Development : capture::Split::HeldOut, per_subject,
        Conditions::none());
  } catch (const Error& e) {
    std::fprintf(stderr, "bench_capture: %s\n", e.what());
    return 1;
  }
  if (!only_take.empty()) {
    // --take NAME: only that take of the split (its name as printed, e.g.
    // s05-a01-a18-a13-seed1055).
    std::vector<capture::TakeSpec> one;
    for (const auto& s : specs)
      if (s.name() == only_take) one.push_back(s);
    if (one.empty()) {
      std::fprintf(stderr, "bench_capture: no take %s in the %s split with --per-subject %d\n",
                   only_take.c_str(), split.c_str(), per_subject);
      return 2;
    }
    specs = one;
  }
  for (auto& s : specs) s.max_frames = frames;
  if (speed_only) {
    speed(specs, msr, frames ? frames : 240);
    return 0;
  }
  if (pixel_frames > 0) {
    for (const Row& row : rows)
      for (capture::TakeSpec s : specs) {
        s.conditions = row.cond;
        pixels(capture::Take(s, msr), row, pixel_frames);
      }
    return 0;
  }
  if (!write_dir.empty()) {
    capture::TakeSpec s = specs.front();
    s.conditions = rows.front().cond;
    write_take(capture::Take(s, msr), write_dir);
    std::printf("bench_capture: wrote %s (%s, %s)\n", write_dir.c_str(), s.name().c_str(),
                s.conditions.name().c_str());
    return 0;
  }
  const capture::Targets targets;
  nlohmann::json out;
  out["split"] = split;
  out["takes"] = nlohmann::json::array();
  for (const auto& s : specs) out["takes"].push_back(s.name());
  std::printf("capture benchmark, %s takes (%zu): ", split.c_str(), specs.size());
  for (const auto& s : specs) std::printf("%s ", s.name().c_str());
  std::printf(
      "\n\n| condition | frames | found | mean error | p99 error | swaps | invented | "
      "hidden reported | reappearances met | kbit/s | targets |\n"
      "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |\n");
  std::fflush(stdout);
  for (const Row& row : rows) {
    const auto t0 = std::chrono::steady_clock::now();
    capture::Score total;
    double kbit = 0;
    nlohmann::json jt = nlohmann::json::array();
    for (capture::TakeSpec s : specs) {
      s.conditions = row.cond;
      const capture::Take take(s, msr);
      const TakeResult r = run_take(take, row);
      total.add(r.score);
      kbit += r.kbit_s / double(specs.size());
      jt.push_back({{"take", r.take},
                    {"summary", r.score.summary()},
                    {"found", r.score.found_rate()},
                    {"mean_error", r.score.mean_error()},
                    {"p99_error", r.score.percentile(0.99)},
                    {"swaps", r.score.swaps},
                    {"invented", r.score.invented()},
                    {"hidden_reported", r.score.hidden_reported},
                    {"hidden", r.score.hidden},
                    {"reappear", r.score.reappear},
                    {"reappear_found", r.score.reappear_found},
                    {"kbit_s", r.kbit_s},
                    {"note", r.note}});
      std::fprintf(stderr, "  %s %s: %s%s%s\n", row.name.c_str(), r.take.c_str(),
                   r.score.summary().c_str(), r.note.empty() ? "" : "; ", r.note.c_str());
    }
    const std::string missed = targets.missed(total);
    const double secs =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    char kb[32] = "";
    if (!row.codec.empty()) std::snprintf(kb, sizeof kb, "%.0f", kbit);
    std::printf(
        "| %s | %ld | %.2f %% | %.3f px | %.3f px | %ld | %ld | %ld of %ld (%.3f %%) | %ld "
        "of %ld | %s | %s |\n",
        row.name.c_str(), total.frames, 100 * total.found_rate(), total.mean_error(),
        total.percentile(0.99), total.swaps, total.invented(), total.hidden_reported, total.hidden,
        100 * total.hidden_rate(), total.reappear_found, total.reappear, kb,
        missed.empty() ? "met" : missed.c_str());
    std::fflush(stdout);
    out["rows"].push_back({{"condition", row.name},
                           {"conditions", row.cond.name()},
                           {"codec", row.codec},
                           {"profile", row.profile},
                           {"tracker", row.tracker},
                           {"frames", total.frames},
                           {"visible", total.visible},
                           {"found", total.found_rate()},
                           {"mean_error", total.mean_error()},
                           {"p99_error", total.percentile(0.99)},
                           {"swaps", total.swaps},
                           {"wrong", total.wrong},
                           {"invented", total.invented()},
                           {"hidden", total.hidden},
                           {"hidden_reported", total.hidden_reported},
                           {"reappear", total.reappear},
                           {"reappear_found", total.reappear_found},
                           {"kbit_s", kbit},
                           {"targets_missed", missed},
                           {"seconds", secs},
                           {"takes", jt}});
  }
  if (!json.empty()) {
    std::ofstream f(json);
    f << out.dump(2) << "\n";
    if (!f) {
      std::fprintf(stderr, "bench_capture: cannot write %s\n", json.c_str());
      return 1;
    }
  }
  return 0;
}
