// bench_servo: servosink throughput (commands per second, sync=false) and latency from a
// buffer's time to the end of its USB transfer (sync=true, buffers paced by the clock), into the
// log backend or an emulated Mini Maestro 18 (umockdev; run with libumockdev-preload.so.0
// preloaded, as bench_servo.sh does).
//   bench_servo --device log|maestro [--frames N] [--rate HZ] [--seconds S] [--json FILE]
#include <gst/gst.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <memory>
#include <string>

#include "core/markers.hpp"
#include "core/retarget.hpp"
#include "elements/elements.hpp"
#include "elements/streams.hpp"
#ifdef MIMIC_HAVE_USB_EMULATOR
#include "emulated_boards.hpp"
#endif

namespace {

struct Options {
  std::string device = "log";
  int frames = 20000;
  double rate = 200;
  double seconds = 3;
  std::string json;
  std::string profile =
      std::string(MIMIC_BENCH_SOURCE_DIR) + "/pipelines/profiles/maestro18-humanoid.yaml";
};

mimic::Frame walking(double t) {
  mimic::Frame f(11);
  const double s = std::sin(2 * M_PI * 0.5 * t);
  const double pose[11][2] = {{50, 10},          {50, 20},         {40 - 8 * s, 35},
                              {40 - 14 * s, 50}, {60 + 8 * s, 35}, {60 + 14 * s, 50},
                              {50, 50},          {45 + 5 * s, 70}, {45 + 8 * s, 90},
                              {55 - 5 * s, 70},  {55 - 8 * s, 90}};
  for (int k = 0; k < 11; ++k)
    f.markers[std::size_t(k)] = mimic::Marker::at(pose[k][0], pose[k][1]);
  f.time = t;
  return f;
}

struct Result {
  double seconds = 0;
  guint64 commands = 0, targets = 0, latency_n = 0;
  double latency_mean = 0, latency_max = 0;
};

// Pushes `frames` frames spaced 1/rate apart through servosink; returns its statistics.
Result run(const Options& o, bool sync, int frames, double rate) {
  const mimic::Layout layout(mimic::humanoid_marker_names(), 2);
  GstElement* pipe = gst_pipeline_new("bench");
  GstElement* sink = gst_element_factory_make("servosink", "servo");
  gst_util_set_object_arg(G_OBJECT(sink), "device", o.device.c_str());
  const std::string log = "out/bench/servo-" + o.device + ".csv";
  g_object_set(sink, "profile", o.profile.c_str(), "log-location", log.c_str(), "sync", sync,
               "gap-timeout", 0u, "watchdog", 0u, "timeout", 200u, nullptr);
  gst_util_set_object_arg(G_OBJECT(sink), "on-eos", "hold");
  gst_bin_add(GST_BIN(pipe), sink);
  GstPad* src = gst_pad_new("src", GST_PAD_SRC);
  GstPad* sinkpad = gst_element_get_static_pad(sink, "sink");
  gst_pad_set_active(src, TRUE);
  gst_pad_link(src, sinkpad);
  gst_element_set_state(pipe, GST_STATE_PLAYING);
  gst_pad_push_event(src, gst_event_new_stream_start("bench"));
  GstCaps* caps = mimic::gst::markers_caps(layout, int(rate), 1);
  gst_pad_push_event(src, gst_event_new_caps(caps));
  gst_caps_unref(caps);
  GstSegment seg;
  gst_segment_init(&seg, GST_FORMAT_TIME);
  gst_pad_push_event(src, gst_event_new_segment(&seg));
  const auto t0 = std::chrono::steady_clock::now();
  for (int k = 0; k < frames; ++k) {
    const double t = k / rate;
    GstBuffer* b = mimic::gst::frame_to_buffer(layout, walking(t));
    GST_BUFFER_PTS(b) = GstClockTime(t * GST_SECOND);
    GST_BUFFER_DURATION(b) = GstClockTime(GST_SECOND / rate);
    if (gst_pad_push(src, b) != GST_FLOW_OK) {
      std::fprintf(stderr, "bench_servo: push failed at frame %d\n", k);
      break;
    }
  }
  Result r;
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  GstStructure* st = nullptr;
  g_object_get(sink, "stats", &st, nullptr);
  gst_structure_get_uint64(st, "commands", &r.commands);
  gst_structure_get_uint64(st, "targets", &r.targets);
  gst_structure_get_uint64(st, "latency-samples", &r.latency_n);
  gst_structure_get_double(st, "latency-mean", &r.latency_mean);
  gst_structure_get_double(st, "latency-max", &r.latency_max);
  gst_structure_free(st);
  gst_element_set_state(pipe, GST_STATE_NULL);
  gst_object_unref(sinkpad);
  gst_object_unref(src);
  gst_object_unref(pipe);
  return r;
}

}  // namespace

int main(int argc, char** argv) {
  Options o;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "bench_servo: %s needs a value\n", a.c_str());
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "--device")
      o.device = next();
    else if (a == "--frames")
      o.frames = std::stoi(next());
    else if (a == "--rate")
      o.rate = std::stod(next());
    else if (a == "--seconds")
      o.seconds = std::stod(next());
    else if (a == "--json")
      o.json = next();
    else if (a == "--profile")
      o.profile = next();
    else {
      std::fprintf(stderr,
                   "usage: bench_servo --device log|maestro [--frames N] [--rate HZ] "
                   "[--seconds S] [--json FILE]\n");
      return 2;
    }
  }
  gst_init(&argc, &argv);
  GST_ELEMENT_REGISTER(servosink, nullptr);
#ifdef MIMIC_HAVE_USB_EMULATOR
  std::unique_ptr<mimic::test::UsbEmulator> emu;
  std::shared_ptr<mimic::test::MaestroModel> model;
  if (o.device == "maestro") {
    emu = std::make_unique<mimic::test::UsbEmulator>();
    model = std::make_shared<mimic::test::MaestroModel>(0x008B, 18, "00BENCH1");
    emu->add(model, 2);
  }
  auto transfers = [&]() -> std::size_t {
    if (!model) return 0;
    std::lock_guard<std::mutex> l(emu->mutex());
    return model->history.size();
  };
#else
  if (o.device != "log") {
    std::fprintf(stderr, "bench_servo: built without the USB emulator: only --device log\n");
    return 2;
  }
  auto transfers = []() -> std::size_t { return 0; };
#endif
  const std::size_t x0 = transfers();
  const Result thr = run(o, false, o.frames, o.rate);
  const std::size_t usb = transfers() - x0;
  const int paced = int(o.rate * o.seconds);
  const Result lat = run(o, true, paced, o.rate);
  const double cps = thr.commands / thr.seconds;
  std::printf(
      "servosink device=%s: %llu commands (%llu servo targets) in %.3f s: %.0f commands/s, "
      "%.0f targets/s\n",
      o.device.c_str(), (unsigned long long)thr.commands, (unsigned long long)thr.targets,
      thr.seconds, cps, thr.targets / thr.seconds);
  if (usb)
    std::printf(
        "servosink device=%s: %zu SET_TARGET control transfers reached the device "
        "(%.0f/s; unchanged targets are not resent)\n",
        o.device.c_str(), usb, double(usb) / thr.seconds);
  std::printf(
      "servosink device=%s sync=true at %.0f Hz: latency buffer time -> transfer done: "
      "mean %.3f ms, max %.3f ms over %llu commands\n",
      o.device.c_str(), o.rate, lat.latency_mean * 1e3, lat.latency_max * 1e3,
      (unsigned long long)lat.latency_n);
  if (!o.json.empty()) {
    FILE* f = std::fopen(o.json.c_str(), "w");
    if (f) {
      std::fprintf(
          f,
          "{\"device\": \"%s\", \"commands\": %llu, \"targets\": %llu, \"seconds\": %.6f, "
          "\"commands_per_s\": %.1f, \"targets_per_s\": %.1f, \"rate_hz\": %.1f, "
          "\"latency_mean_ms\": %.4f, \"latency_max_ms\": %.4f, \"latency_samples\": %llu, "
          "\"usb_transfers\": %zu}\n",
          o.device.c_str(), (unsigned long long)thr.commands, (unsigned long long)thr.targets,
          thr.seconds, cps, thr.targets / thr.seconds, o.rate, lat.latency_mean * 1e3,
          lat.latency_max * 1e3, (unsigned long long)lat.latency_n, usb);
      std::fclose(f);
    }
  }
  return thr.commands == 0 ? 1 : 0;
}
