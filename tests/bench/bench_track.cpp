// markertrack benchmark: frames per second of the detector on frames held in memory (humanoid
// figure, noise, stray blobs, occluder), side by side with the straightforward OpenCV approach
// (per marker: convert the frame to HSV, inRange, moments), and the cost of markertrack in a
// pipeline (appsrc ! markertrack ! fakesink against appsrc ! fakesink, same frames).
// Run on one core: taskset -c 0 build/bin/bench_track [--json out.json]
// (tests/bench/bench_track.sh)
#include <gst/gst.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <opencv2/core/utility.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

#include "core/humanoid.hpp"
#include "core/marker_detect.hpp"
#include "core/marker_profile.hpp"

using namespace mimic;
using Clock = std::chrono::steady_clock;

namespace {

struct Frames {
  int w = 0, h = 0;
  std::vector<cv::Mat> bgr;
  std::vector<cv::Mat> i420;  // (h*3/2) x w
  std::vector<Frame> truth;
};

Frames render(int w, int h, int n) {
  Frames f;
  f.w = w;
  f.h = h;
  humanoid::SceneOptions scene;
  scene.width = w;
  scene.height = h;
  scene.noise = 4;
  scene.clutter = 8;
  scene.seed = 1;
  humanoid::PerformerOptions perf;
  perf.behaviours = {"M3", "M1+M6", "M2+M5"};
  perf.occlusion = 0.7;
  perf.repetitions = 0;
  humanoid::Renderer r(scene);
  humanoid::Performer p(perf, humanoid::Body::standard(w, h));
  for (int i = 0; i < n; ++i) {
    auto st = p.next();
    cv::Mat img, yuv;
    f.truth.push_back(r.render(st->body, st->pose, st->occluder, st->frame, img));
    cv::cvtColor(img, yuv, cv::COLOR_BGR2YUV_I420);
    f.bgr.push_back(img);
    f.i420.push_back(yuv);
  }
  return f;
}

double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

// CPU time of this thread / of the whole process: the machine may be shared, and CPU time
// counts only the work done, not the time spent waiting for the core.
double cpu_seconds(clockid_t which) {
  timespec t{};
  clock_gettime(which, &t);
  return double(t.tv_sec) + 1e-9 * double(t.tv_nsec);
}

struct Rate {
  double cpu_fps = 0;   // frames per CPU second of the measuring thread
  double wall_fps = 0;  // frames per wall-clock second
};

// Runs `body(frame index)` over the frames until at least `min_s` seconds have passed.
template <class F>
Rate fps(int n, double min_s, F&& body) {
  // Warm up.
  for (int i = 0; i < std::min(n, 10); ++i) body(i);
  long count = 0;
  const auto t0 = Clock::now();
  const double c0 = cpu_seconds(CLOCK_THREAD_CPUTIME_ID);
  double cpu = 0;
  do {
    for (int i = 0; i < n; ++i) body(i);
    count += n;
    cpu = cpu_seconds(CLOCK_THREAD_CPUTIME_ID) - c0;
  } while (cpu < min_s);
  return {double(count) / cpu, double(count) / seconds_since(t0)};
}

ImageView i420_view(cv::Mat& yuv, int w, int h) {
  ImageView v;
  v.format = PixelFormat::I420;
  v.width = w;
  v.height = h;
  v.data[0] = yuv.data;
  v.stride[0] = w;
  v.data[1] = yuv.data + w * h;
  v.stride[1] = w / 2;
  v.data[2] = yuv.data + w * h + (w / 2) * (h / 2);
  v.stride[2] = w / 2;
  v.chroma_h_cosited = v.chroma_v_cosited = true;
  return v;
}

// OpenCV's H is 0..179, S and V 0..255: the profile's windows in those units; a wrapping hue
// window needs two inRange calls.
struct CvMarker {
  cv::Scalar lo1, hi1, lo2, hi2;
  bool wraps;
};

std::vector<CvMarker> cv_markers(const MarkerProfile& p) {
  std::vector<CvMarker> out;
  for (const auto& m : p.markers) {
    const auto& r = m.hsv;
    CvMarker c{};
    const double s0 = r.s_lo * 255, s1 = r.s_hi * 255, v0 = r.v_lo * 255, v1 = r.v_hi * 255;
    c.wraps = r.h_lo > r.h_hi;
    if (!c.wraps) {
      c.lo1 = {r.h_lo / 2, s0, v0};
      c.hi1 = {r.h_hi / 2, s1, v1};
    } else {
      c.lo1 = {r.h_lo / 2, s0, v0};
      c.hi1 = {180, s1, v1};
      c.lo2 = {0, s0, v0};
      c.hi2 = {r.h_hi / 2, s1, v1};
    }
    out.push_back(c);
  }
  return out;
}

// The straightforward approach: every marker on its own converts the frame, thresholds it and
// takes the moments of the mask.
int opencv_naive(const cv::Mat& bgr, const std::vector<CvMarker>& ms, cv::Mat& hsv, cv::Mat& mask,
                 cv::Mat& mask2, bool convert_once) {
  int found = 0;
  if (convert_once) cv::cvtColor(bgr, hsv, cv::COLOR_BGR2HSV);
  for (const auto& m : ms) {
    if (!convert_once) cv::cvtColor(bgr, hsv, cv::COLOR_BGR2HSV);
    cv::inRange(hsv, m.lo1, m.hi1, mask);
    if (m.wraps) {
      cv::inRange(hsv, m.lo2, m.hi2, mask2);
      mask |= mask2;
    }
    const cv::Moments mo = cv::moments(mask, true);
    if (mo.m00 > 0) ++found;
  }
  return found;
}

// Pipeline cost: pushes the frames through appsrc ! [markertrack !] fakesink as fast as they go.
Rate pipeline_fps(const Frames& f, bool with_track, int repeats) {
  const std::string desc = std::string("appsrc name=src is-live=false format=time ! ") +
                           (with_track ? "markertrack ! " : "") + "fakesink sync=false";
  GError* err = nullptr;
  GstElement* pipe = gst_parse_launch(desc.c_str(), &err);
  if (!pipe || err) {
    std::fprintf(stderr, "bench_track: %s\n", err ? err->message : "cannot build pipeline");
    if (err) g_error_free(err);
    return {};
  }
  GstElement* src = gst_bin_get_by_name(GST_BIN(pipe), "src");
  GstCaps* caps = gst_caps_new_simple("video/x-raw", "format", G_TYPE_STRING, "BGR", "width",
                                      G_TYPE_INT, f.w, "height", G_TYPE_INT, f.h, "framerate",
                                      GST_TYPE_FRACTION, 30, 1, nullptr);
  g_object_set(src, "caps", caps, "max-bytes", guint64(64) << 20, "block", TRUE, nullptr);
  gst_caps_unref(caps);
  // Wrap the frames once; each push shares the memory (no copy in the timing).
  std::vector<GstBuffer*> bufs;
  for (const auto& m : f.bgr) {
    GstBuffer* b =
        gst_buffer_new_wrapped_full(GST_MEMORY_FLAG_READONLY, m.data, m.total() * m.elemSize(), 0,
                                    m.total() * m.elemSize(), nullptr, nullptr);
    bufs.push_back(b);
  }
  gst_element_set_state(pipe, GST_STATE_PLAYING);
  const auto t0 = Clock::now();
  const double c0 = cpu_seconds(CLOCK_PROCESS_CPUTIME_ID);
  long n = 0;
  for (int r = 0; r < repeats; ++r)
    for (GstBuffer* b : bufs) {
      GstBuffer* out = gst_buffer_copy(b);  // a new buffer struct, the same memory
      GST_BUFFER_PTS(out) = GstClockTime(n) * GST_SECOND / 30;
      GST_BUFFER_DURATION(out) = GST_SECOND / 30;
      GstFlowReturn fr = GST_FLOW_OK;
      g_signal_emit_by_name(src, "push-buffer", out, &fr);  // the signal does not take `out`
      gst_buffer_unref(out);
      ++n;
    }
  GstFlowReturn fr = GST_FLOW_OK;
  g_signal_emit_by_name(src, "end-of-stream", &fr);
  GstBus* bus = gst_element_get_bus(pipe);
  GstMessage* msg = gst_bus_timed_pop_filtered(bus, GST_CLOCK_TIME_NONE,
                                               GstMessageType(GST_MESSAGE_EOS | GST_MESSAGE_ERROR));
  const double el = seconds_since(t0);
  const double cpu = cpu_seconds(CLOCK_PROCESS_CPUTIME_ID) - c0;
  if (msg && GST_MESSAGE_TYPE(msg) == GST_MESSAGE_ERROR) {
    GError* e = nullptr;
    gst_message_parse_error(msg, &e, nullptr);
    std::fprintf(stderr, "bench_track: pipeline error: %s\n", e->message);
    g_error_free(e);
  }
  if (msg) gst_message_unref(msg);
  gst_object_unref(bus);
  gst_element_set_state(pipe, GST_STATE_NULL);
  gst_object_unref(src);
  gst_object_unref(pipe);
  for (GstBuffer* b : bufs) gst_buffer_unref(b);
  return {double(n) / cpu, double(n) / el};
}

}  // namespace

int main(int argc, char** argv) {
  gst_init(&argc, &argv);
  cv::setNumThreads(1);  // one core: OpenCV's own thread pool would only contend
  std::string json;
  double min_s = 2.0;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--json") && i + 1 < argc)
      json = argv[++i];
    else if (!std::strcmp(argv[i], "--seconds") && i + 1 < argc)
      min_s = std::atof(argv[++i]);
    else {
      std::fprintf(stderr, "usage: bench_track [--json FILE] [--seconds S]\n");
      return 2;
    }
  }
  const MarkerProfile profile = default_marker_profile();
  const auto cvm = cv_markers(profile);
  std::string out =
      "{\n  \"clock\": \"CPU time of one thread (pipelines: of the process)\",\n  \"markers\": " +
      std::to_string(profile.markers.size()) + ",\n  \"results\": [\n";
  bool first = true;
  for (auto [w, h] : {std::pair{640, 480}, std::pair{1920, 1080}}) {
    const int n = w == 640 ? 240 : 60;
    Frames f = render(w, h, n);
    MarkerDetector det_bgr(profile), det_yuv(profile);
    volatile double sink = 0;
    const Rate bgr = fps(n, min_s, [&](int i) {
      const cv::Mat& m = f.bgr[std::size_t(i)];
      sink = sink + det_bgr.detect(packed_view(PixelFormat::BGR, m.data, w, h, int(m.step)))[0].x;
    });
    const Rate i420 = fps(n, min_s, [&](int i) {
      sink = sink + det_yuv.detect(i420_view(f.i420[std::size_t(i)], w, h))[0].x;
    });
    cv::Mat hsv, mask, mask2;
    const double cv_s = std::min(min_s, 1.0);
    const Rate cvn = fps(n, cv_s, [&](int i) {
      sink = sink + opencv_naive(f.bgr[std::size_t(i)], cvm, hsv, mask, mask2, false);
    });
    const Rate cv1 = fps(n, cv_s, [&](int i) {
      sink = sink + opencv_naive(f.bgr[std::size_t(i)], cvm, hsv, mask, mask2, true);
    });
    const int reps = w == 640 ? 20 : 10;
    const Rate p_track = pipeline_fps(f, true, reps);
    const Rate p_plain = pipeline_fps(f, false, reps);
    const double cost_us = p_track.cpu_fps > 0 && p_plain.cpu_fps > 0
                               ? 1e6 / p_track.cpu_fps - 1e6 / p_plain.cpu_fps
                               : 0;
    std::printf(
        "markertrack %dx%d (%d frames in memory, CPU time of one thread; wall-clock in brackets):\n"
        "  markertrack BGR   %8.0f fps  %7.1f us/frame   [wall %.0f fps]\n"
        "  markertrack I420  %8.0f fps  %7.1f us/frame   [wall %.0f fps]\n"
        "  OpenCV per marker (cvtColor+inRange+moments) %6.1f fps  -> markertrack %.0fx  [wall "
        "%.1f]\n"
        "  OpenCV, HSV converted once per frame         %6.1f fps  -> markertrack %.0fx  [wall "
        "%.1f]\n"
        "  pipeline appsrc ! markertrack ! fakesink %.0f fps, appsrc ! fakesink %.0f fps (process "
        "CPU):"
        " markertrack costs %.1f us/frame  [wall %.0f vs %.0f fps]\n",
        w, h, n, bgr.cpu_fps, 1e6 / bgr.cpu_fps, bgr.wall_fps, i420.cpu_fps, 1e6 / i420.cpu_fps,
        i420.wall_fps, cvn.cpu_fps, bgr.cpu_fps / cvn.cpu_fps, cvn.wall_fps, cv1.cpu_fps,
        bgr.cpu_fps / cv1.cpu_fps, cv1.wall_fps, p_track.cpu_fps, p_plain.cpu_fps, cost_us,
        p_track.wall_fps, p_plain.wall_fps);
    char buf[2048];
    std::snprintf(buf, sizeof buf,
                  "%s    {\"width\": %d, \"height\": %d, \"frames\": %d,\n"
                  "     \"markertrack_bgr_fps\": %.1f, \"markertrack_bgr_wall_fps\": %.1f,\n"
                  "     \"markertrack_i420_fps\": %.1f, \"markertrack_i420_wall_fps\": %.1f,\n"
                  "     \"opencv_per_marker_fps\": %.2f, \"opencv_convert_once_fps\": %.2f,\n"
                  "     \"speedup_vs_per_marker\": %.1f, \"speedup_vs_convert_once\": %.1f,\n"
                  "     \"pipeline_markertrack_fps\": %.1f, \"pipeline_plain_fps\": %.1f,\n"
                  "     \"pipeline_cost_us_per_frame\": %.1f}",
                  first ? "" : ",\n", w, h, n, bgr.cpu_fps, bgr.wall_fps, i420.cpu_fps,
                  i420.wall_fps, cvn.cpu_fps, cv1.cpu_fps, bgr.cpu_fps / cvn.cpu_fps,
                  bgr.cpu_fps / cv1.cpu_fps, p_track.cpu_fps, p_plain.cpu_fps, cost_us);
    out += buf;
    first = false;
  }
  out += "\n  ]\n}\n";
  if (!json.empty()) {
    FILE* fp = std::fopen(json.c_str(), "w");
    if (!fp) {
      std::fprintf(stderr, "bench_track: cannot write %s\n", json.c_str());
      return 1;
    }
    std::fputs(out.c_str(), fp);
    std::fclose(fp);
  }
  return 0;
}
