// mimic markers suggest IMAGE|VIDEO [--layout FILE | --markers N] [-o profile.yaml] [--json FILE]:
// registers the markers of a figure (core/marker_suggest.hpp) from a picture or, better, the first
// seconds of a video in which the figure moves, and writes a marker profile that markertrack uses
// as it is.
#include <gst/gst.h>
#include <gst/video/video.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "core/atomic_file.hpp"
#include "core/error.hpp"
#include "core/layout_file.hpp"
#include "core/marker_suggest.hpp"
#include "pipelines/cli/command.hpp"
#include "pipelines/spec/build.hpp"

namespace {

struct Args {
  std::string input, output, json, layout, facing = "camera";
  double start = 0, seconds = 2;
  std::size_t markers = 0;
  mimic::SuggestOptions opt;
};

std::string gst_error(GstElement* pipe) {
  GstBus* bus = gst_element_get_bus(pipe);
  std::string msg;
  while (GstMessage* m = gst_bus_pop_filtered(bus, GST_MESSAGE_ERROR)) {
    GError* e = nullptr;
    gst_message_parse_error(m, &e, nullptr);
    if (msg.empty() && e) msg = e->message;
    if (e) g_error_free(e);
    gst_message_unref(m);
  }
  gst_object_unref(bus);
  return msg;
}

// The frames of a video from `start` for `seconds` (at most 300), decoded by GStreamer.
std::vector<cv::Mat> read_clip(const std::string& path, double start, double seconds) {
  mimic::pipelines::init_gstreamer();
  GError* err = nullptr;
  GstElement* pipe = gst_parse_launch(
      "filesrc name=src ! decodebin ! videoconvert ! video/x-raw,format=BGR ! appsink name=sink "
      "sync=false max-buffers=8",
      &err);
  if (!pipe || err) {
    const std::string m = err ? err->message : "cannot build a decoding pipeline";
    if (err) g_error_free(err);
    if (pipe) gst_object_unref(pipe);
    throw mimic::Error(path + ": " + m);
  }
  GstElement* src = gst_bin_get_by_name(GST_BIN(pipe), "src");
  GstElement* sink = gst_bin_get_by_name(GST_BIN(pipe), "sink");
  g_object_set(src, "location", path.c_str(), nullptr);
  std::vector<cv::Mat> frames;
  std::string error;
  if (gst_element_set_state(pipe, GST_STATE_PLAYING) == GST_STATE_CHANGE_FAILURE) {
    error = gst_error(pipe);
  } else {
    const GstClockTime t0 = GstClockTime(start * GST_SECOND);
    const GstClockTime t1 = GstClockTime((start + seconds) * GST_SECOND);
    for (;;) {
      GstSample* s = nullptr;
      g_signal_emit_by_name(sink, "pull-sample", &s);
      if (!s) break;
      GstBuffer* buf = gst_sample_get_buffer(s);
      const GstClockTime pts = GST_BUFFER_PTS(buf);
      GstVideoInfo info;
      const bool ok = gst_video_info_from_caps(&info, gst_sample_get_caps(s));
      if (ok && (!GST_CLOCK_TIME_IS_VALID(pts) || pts >= t0)) {
        GstMapInfo map;
        if (gst_buffer_map(buf, &map, GST_MAP_READ)) {
          const int w = GST_VIDEO_INFO_WIDTH(&info), h = GST_VIDEO_INFO_HEIGHT(&info);
          const int stride = GST_VIDEO_INFO_PLANE_STRIDE(&info, 0);
          cv::Mat m(h, w, CV_8UC3, map.data + GST_VIDEO_INFO_PLANE_OFFSET(&info, 0),
                    std::size_t(stride));
          frames.push_back(m.clone());
          gst_buffer_unmap(buf, &map);
        }
      }
      gst_sample_unref(s);
      if ((GST_CLOCK_TIME_IS_VALID(pts) && pts >= t1) || frames.size() >= 300) break;
    }
    if (frames.empty()) error = gst_error(pipe);
  }
  gst_element_set_state(pipe, GST_STATE_NULL);
  gst_object_unref(src);
  gst_object_unref(sink);
  gst_object_unref(pipe);
  if (frames.empty())
    throw mimic::Error(path + ": cannot read it as an image or a video" +
                       (error.empty() ? std::string(" (no frames)") : ": " + error));
  return frames;
}

void run(const Args& a) {
  std::vector<cv::Mat> clip;
  const cv::Mat img = cv::imread(a.input, cv::IMREAD_COLOR);
  if (!img.empty())
    clip.push_back(img);
  else
    clip = read_clip(a.input, a.start, a.seconds);
  mimic::SuggestOptions opt = a.opt;
  if (!a.layout.empty()) opt.layout = mimic::read_layout_file(a.layout);
  opt.markers = a.markers;
  opt.facing_camera = a.facing == "camera";
  mimic::Suggestion s;
  try {
    s = mimic::suggest_profile(clip, opt);
  } catch (const mimic::Error& e) {
    throw mimic::Error(a.input + ": " + e.what());
  }
  std::string what = clip.size() == 1 ? "1 image" : std::to_string(clip.size()) + " frames";
  std::string yaml = "# proposed by `mimic markers suggest " + a.input + "` (" + what + ", " +
                     std::to_string(clip[0].cols) + "x" + std::to_string(clip[0].rows) + ", " +
                     std::to_string(s.markers.size()) + " markers in " +
                     std::to_string(s.hue_clusters) + " colours" +
                     (a.layout.empty() ? "" : ", named after " + a.layout) + ")\n" +
                     s.profile.to_yaml();
  if (a.output.empty() || a.output == "-")
    std::cout << yaml;
  else
    mimic::write_file_atomically(a.output, yaml);
  std::size_t clutter = 0, coming = 0, other = 0;
  for (const auto& r : s.rejected)
    (r.why.rfind("still", 0) == 0 ? clutter : r.why.rfind("comes", 0) == 0 ? coming : other)++;
  std::fprintf(stderr,
               "mimic markers suggest: %zu markers in %d colours from %s; left out: %zu still "
               "(clutter), %zu coming and going, %zu other\n",
               s.markers.size(), s.hue_clusters, what.c_str(), clutter, coming, other);
  if (!a.json.empty()) {
    nlohmann::json j;
    j["input"] = a.input;
    j["frames"] = clip.size();
    j["width"] = clip[0].cols;
    j["height"] = clip[0].rows;
    j["colours"] = s.hue_clusters;
    j["notes"] = s.notes;
    j["markers"] = nlohmann::json::array();
    for (std::size_t i = 0; i < s.markers.size(); ++i) {
      const auto& m = s.markers[i];
      const auto& spec = s.profile.markers[i];
      j["markers"].push_back({{"name", spec.name},
                              {"x", m.x},
                              {"y", m.y},
                              {"radius", m.radius},
                              {"hue", m.hue},
                              {"saturation", m.sat},
                              {"value", m.val},
                              {"presence", m.presence},
                              {"motion", m.motion},
                              {"h", {spec.hsv.h_lo, spec.hsv.h_hi}},
                              {"s", {spec.hsv.s_lo, spec.hsv.s_hi}},
                              {"v", {spec.hsv.v_lo, spec.hsv.v_hi}}});
    }
    j["rejected"] = nlohmann::json::array();
    for (const auto& r : s.rejected)
      j["rejected"].push_back({{"x", r.x},
                               {"y", r.y},
                               {"radius", r.radius},
                               {"hue", r.hue},
                               {"saturation", r.sat},
                               {"why", r.why}});
    mimic::write_file_atomically(a.json, j.dump(2) + "\n");
  }
}

}  // namespace

MIMIC_COMMAND(20, [](CLI::App& root) {
  CLI::App& markers = mimic::cli::group(root, "markers", "Marker profiles and marker streams");
  auto args = std::make_shared<Args>();
  CLI::App* cmd = markers.add_subcommand(
      "suggest",
      "Register a figure's markers: find them in a video in which the figure moves (or one "
      "picture) and write a marker profile (docs/formats.md, \"Marker profiles\") that "
      "markertrack uses as it is");
  cmd->footer(
      "From a video, the first --seconds (from --start) are used: what stays still is clutter, "
      "what comes and goes is a distractor, what moves with the figure is a marker. With "
      "--layout the markers get the layout's names (matched by the figure's geometry; left and "
      "right from the side they are on, the figure facing the camera) and the profile carries "
      "its bones; with --markers N the N best are kept, named marker1..N top to bottom. Each "
      "marker gets an HSV window from its own pixels, kept apart from the others'.");
  cmd->add_option("INPUT", args->input, "A video (any format GStreamer decodes) or an image")
      ->required();
  cmd->add_option("-o,--output", args->output, "Write the profile here (default: stdout)");
  cmd->add_option("--json", args->json, "Also write the markers found and what was left out");
  cmd->add_option("--layout", args->layout,
                  "Layout file (docs/formats.md, \"Layout files\"): name the markers after it "
                  "and keep its bones");
  cmd->add_option("--markers", args->markers, "Keep this many markers (without --layout)")
      ->check(CLI::Range(1, 250));
  cmd->add_option("--facing", args->facing,
                  "The figure faces the camera (its right side on the image's left) or away")
      ->check(CLI::IsMember({"camera", "away"}))
      ->capture_default_str();
  cmd->add_option("--start", args->start, "Video: where the clip starts, seconds")
      ->check(CLI::Range(0.0, 1e6))
      ->capture_default_str();
  cmd->add_option("--seconds", args->seconds, "Video: how long the clip is, seconds")
      ->check(CLI::Range(0.1, 20.0))
      ->capture_default_str();
  cmd->add_option("--min-saturation", args->opt.min_saturation,
                  "Least saturation of a marker pixel, 0..1")
      ->check(CLI::Range(0.0, 1.0))
      ->capture_default_str();
  cmd->add_option("--min-value", args->opt.min_value, "Least value (brightness), 0..1")
      ->check(CLI::Range(0.0, 1.0))
      ->capture_default_str();
  cmd->add_option("--min-radius", args->opt.min_radius, "Smallest marker radius, pixels")
      ->check(CLI::Range(1.0, 200.0))
      ->capture_default_str();
  cmd->add_option("--max-radius", args->opt.max_radius, "Largest marker radius, pixels")
      ->check(CLI::Range(1.0, 200.0))
      ->capture_default_str();
  cmd->callback([args]() {
    if (!args->layout.empty() && args->markers)
      throw CLI::ValidationError("--layout and --markers: give one of them");
    run(*args);
  });
});
