// mimic markers suggest INPUT [-o profile.yaml] [--layout L | --markers N]: proposes a marker
// profile from a short clip of the figure moving (core/marker_register.hpp) or from one image of
// it at rest (core/marker_suggest.hpp); with a layout it names the markers and writes the bones.
#include <gst/app/gstappsink.h>
#include <gst/gst.h>
#include <gst/video/video.h>

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>

#include "base/atomic_file.hpp"
#include "base/error.hpp"
#include "base/read_file.hpp"
#include "core/humanoid.hpp"
#include "core/layout_file.hpp"
#include "core/marker_register.hpp"
#include "core/marker_suggest.hpp"
#include "pipelines/cli/command.hpp"
#include "pipelines/cli/image_codec.hpp"
#include "pipelines/spec/build.hpp"

namespace {

struct Args {
  std::string input, output, json, layout;
  std::size_t markers = 0, frames = 60;
  bool allow_missing = false, mirror = false;
  mimic::SuggestOptions opt;
  double pale_saturation = 0.14, pale_value = 0.7;
};

bool is_image(const std::string& path) {
  std::string ext = std::filesystem::path(path).extension().string();
  for (char& c : ext) c = char(std::tolower(static_cast<unsigned char>(c)));
  for (const char* e :
       {".png", ".jpg", ".jpeg", ".ppm", ".pgm", ".pnm", ".bmp", ".tif", ".tiff", ".webp"})
    if (ext == e) return true;
  return false;
}

cv::Mat read_image(const std::string& path) {
  // Through the bounded reader (a FIFO would block OpenCV's reader, a device be read without end).
  const std::string bytes = mimic::read_file(path, {"an image", 256u << 20});
  const cv::Mat img = mimic::cli::decode_image(bytes);
  if (img.empty())
    throw mimic::Error(path +
                       ": cannot read the image (missing, or not an image OpenCV can decode)");
  return img;
}

// The first `n` frames of a video, 8-bit BGR, through GStreamer's decodebin (any format it reads).
std::vector<cv::Mat> read_clip(const std::string& path, std::size_t n) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec))
    throw mimic::Error(path + ": is a directory, not an image or a video");
  if (!std::filesystem::is_regular_file(path, ec))
    throw mimic::Error(path + ": no such file (a video or an image of the figure)");
  mimic::pipelines::init_gstreamer();
  GError* err = nullptr;
  GstElement* pipe = gst_parse_launch(
      "filesrc name=src ! decodebin ! videoconvert ! video/x-raw,format=BGR ! appsink name=s "
      "sync=false max-buffers=4",
      &err);
  if (err) {
    const std::string why = err->message;
    g_error_free(err);
    if (pipe) gst_object_unref(pipe);
    throw mimic::Error("cannot build the decoding pipeline (" + why +
                       "); are GStreamer's base and good plugins installed (make deps)?");
  }
  std::unique_ptr<GstElement, void (*)(GstElement*)> guard(pipe, [](GstElement* p) {
    gst_element_set_state(p, GST_STATE_NULL);
    gst_object_unref(p);
  });
  GstElement* src = gst_bin_get_by_name(GST_BIN(pipe), "src");
  g_object_set(src, "location", path.c_str(), nullptr);
  gst_object_unref(src);
  GstElement* sinkel = gst_bin_get_by_name(GST_BIN(pipe), "s");
  std::unique_ptr<GstElement, void (*)(GstElement*)> sink_ref(
      sinkel, [](GstElement* e) { gst_object_unref(e); });
  GstAppSink* sink = GST_APP_SINK(sinkel);
  gst_element_set_state(pipe, GST_STATE_PLAYING);
  GstBus* bus = gst_element_get_bus(pipe);
  std::unique_ptr<GstBus, void (*)(GstBus*)> bus_ref(bus, [](GstBus* b) { gst_object_unref(b); });
  mimic::cli::Progress progress("reading " + path, double(n), "frames");
  std::vector<cv::Mat> out;
  while (out.size() < n) {
    GstSample* s = gst_app_sink_try_pull_sample(sink, 100 * GST_MSECOND);
    if (!s) {
      if (GstMessage* m = gst_bus_pop_filtered(bus, GST_MESSAGE_ERROR)) {
        GError* e = nullptr;
        gst_message_parse_error(m, &e, nullptr);
        const std::string why = e ? e->message : "unknown error";
        if (e) g_error_free(e);
        gst_message_unref(m);
        throw mimic::Error(path + ": cannot decode it as a video (" + why + ")");
      }
      if (gst_app_sink_is_eos(sink)) break;
      continue;
    }
    std::unique_ptr<GstSample, void (*)(GstSample*)> ref(s,
                                                         [](GstSample* x) { gst_sample_unref(x); });
    GstVideoInfo vi;
    if (!gst_video_info_from_caps(&vi, gst_sample_get_caps(s)))
      throw mimic::Error(path + ": a decoded frame without video caps");
    GstBuffer* buf = gst_sample_get_buffer(s);
    GstMapInfo map;
    if (!gst_buffer_map(buf, &map, GST_MAP_READ))
      throw mimic::Error(path + ": cannot map a decoded frame");
    const cv::Mat m(GST_VIDEO_INFO_HEIGHT(&vi), GST_VIDEO_INFO_WIDTH(&vi), CV_8UC3, map.data,
                    std::size_t(GST_VIDEO_INFO_PLANE_STRIDE(&vi, 0)));
    out.push_back(m.clone());
    gst_buffer_unmap(buf, &map);
    progress.update(double(out.size()));
  }
  progress.finish();
  if (out.empty()) throw mimic::Error(path + ": no video frame could be decoded");
  return out;
}

void run(const Args& a) {
  std::optional<mimic::Layout> layout;
  mimic::RestPose rest;
  if (a.layout == "humanoid") {
    // The built-in figure and its rest pose: standing, arms and legs hanging (core/humanoid.hpp).
    layout = mimic::humanoid::layout();
    const auto sk = mimic::humanoid::pose_skeleton(mimic::humanoid::Body::standard(640, 480), {});
    for (const cv::Point2d& p : sk.markers) rest.push_back({p.x, p.y});
  } else if (!a.layout.empty()) {
    mimic::LayoutFile lf = mimic::read_layout_with_rest(a.layout);
    layout = std::move(lf.layout);
    rest = std::move(lf.rest);
  }
  const bool image = is_image(a.input);
  std::vector<cv::Mat> clip;
  if (image)
    clip.push_back(read_image(a.input));
  else
    clip = read_clip(a.input, a.frames);
  const int w = clip.front().cols, h = clip.front().rows;

  nlohmann::json j;
  j["input"] = a.input;
  j["width"] = w;
  j["height"] = h;
  j["frames"] = clip.size();
  std::string yaml, summary;
  if (image && !layout && a.markers == 0) {
    // One image, nothing to name from: every round colour blob, as before.
    mimic::Suggestion s;
    try {
      s = mimic::suggest_profile(clip.front(), a.opt);
    } catch (const mimic::Error& e) {
      throw mimic::Error(a.input + ": " + e.what());
    }
    yaml = "# proposed by `mimic markers suggest " + a.input + "` (" + std::to_string(w) + "x" +
           std::to_string(h) + ", " + std::to_string(s.markers.size()) + " markers in " +
           std::to_string(s.hue_clusters) +
           " colours); rename the markers to match your layout, or give a clip and --layout\n" +
           s.profile.to_yaml();
    summary = std::to_string(s.markers.size()) + " markers in " + std::to_string(s.hue_clusters) +
              " colours";
    j["colours"] = s.hue_clusters;
    for (std::size_t i = 0; i < s.markers.size(); ++i) {
      const auto& m = s.markers[i];
      const auto& spec = s.profile.markers[i];
      j["markers"].push_back({{"name", spec.name},
                              {"x", m.x},
                              {"y", m.y},
                              {"radius", m.radius},
                              {"area", m.area},
                              {"hue", m.hue},
                              {"h", {spec.hsv.h_lo, spec.hsv.h_hi}},
                              {"s", {spec.hsv.s_lo, spec.hsv.s_hi}},
                              {"v", {spec.hsv.v_lo, spec.hsv.v_hi}}});
    }
  } else {
    mimic::RegisterOptions ro;
    ro.min_saturation = a.opt.min_saturation;
    ro.min_value = a.opt.min_value;
    ro.min_area = a.opt.min_area;
    ro.max_area = a.opt.max_area;
    ro.pale_saturation = a.pale_saturation;
    ro.pale_value = a.pale_value;
    ro.facing_camera = !a.mirror;
    mimic::Registration r;
    try {
      r = mimic::register_markers(clip, layout ? &*layout : nullptr, a.markers, ro, rest);
    } catch (const mimic::Error& e) {
      throw mimic::Error(a.input + ": " + e.what());
    }
    if (!r.missing.empty() && !a.allow_missing) {
      std::string list;
      for (const auto& n : r.missing) list += (list.empty() ? "" : ", ") + n;
      throw mimic::Error(a.input + ": no blob of the clip's first " + std::to_string(clip.size()) +
                         " frames fits the layout's marker(s) " + list +
                         " (hidden, too pale or too small?); try more frames (--frames), a clip "
                         "where every marker is seen, --min-saturation/--min-area, or "
                         "--allow-missing to write the profile without them");
    }
    const std::string how = layout ? "named from the layout " + a.layout + " by its bones" +
                                         (rest.empty() ? "" : " and rest pose")
                            : a.markers ? "the " + std::to_string(a.markers) +
                                              " likeliest, named marker1..N from top to bottom"
                                        : "the moving blobs, named marker1..N from top to bottom";
    yaml = "# proposed by `mimic markers suggest " + a.input + "` (" + std::to_string(w) + "x" +
           std::to_string(h) + ", " + std::to_string(clip.size()) + " frames, " +
           std::to_string(r.profile.markers.size()) + " markers in " + std::to_string(r.colours) +
           " colours, " + how + ")\n" + r.profile.to_yaml();
    summary = std::to_string(r.profile.markers.size()) + " markers in " +
              std::to_string(r.colours) + " colours from " + std::to_string(clip.size()) +
              " frames (" + std::to_string(r.tracks.size()) + " blobs followed)";
    if (layout)
      summary += ", named from the layout's " + std::to_string(layout->bones().size()) + " bones" +
                 (rest.empty() ? "" : " and rest pose");
    if (!r.missing.empty()) {
      summary += "; not found:";
      for (const auto& n : r.missing) summary += " " + n;
    }
    if (r.search_exhausted) summary += "; the naming search stopped early (best so far kept)";
    j["colours"] = r.colours;
    j["cost"] = r.cost;
    j["missing"] = r.missing;
    for (const auto& t : r.tracks)
      j["tracks"].push_back({{"name", t.name},
                             {"first_frame", t.first},
                             {"x", t.x0},
                             {"y", t.y0},
                             {"presence", t.presence},
                             {"motion", t.motion},
                             {"hue", t.hue},
                             {"saturation", t.saturation},
                             {"value", t.value},
                             {"radius", t.radius},
                             {"pale", t.pale}});
    for (const auto& spec : r.profile.markers)
      j["markers"].push_back({{"name", spec.name},
                              {"h", {spec.hsv.h_lo, spec.hsv.h_hi}},
                              {"s", {spec.hsv.s_lo, spec.hsv.s_hi}},
                              {"v", {spec.hsv.v_lo, spec.hsv.v_hi}},
                              {"size", spec.size}});
  }
  if (a.output.empty() || a.output == "-")
    std::cout << yaml;
  else
    mimic::write_file_atomically(a.output, yaml);
  std::fprintf(stderr, "mimic markers suggest: %s\n", summary.c_str());
  if (!a.json.empty()) mimic::write_file_atomically(a.json, j.dump(2) + "\n");
}

}  // namespace

MIMIC_COMMAND(20, [](CLI::App& root) {
  CLI::App& markers = mimic::cli::group(root, "markers", "Marker profiles and marker streams");
  auto args = std::make_shared<Args>();
  CLI::App* cmd = markers.add_subcommand(
      "suggest",
      "Propose a marker profile (docs/formats.md, \"Marker profiles\") markertrack uses as it is. "
      "From a short clip of the figure moving (the clutter does not): the colour blobs followed "
      "through its first frames, the moving ones kept; with --layout they are named by the "
      "layout's bones and the profile carries the bones. From one image at rest: every round "
      "colour blob, named marker1..N from top to bottom");
  cmd->add_option("INPUT", args->input,
                  "A video (any format GStreamer's decodebin reads) or an image (PNG, JPEG, PPM, "
                  "...)")
      ->required();
  cmd->add_option("-o,--output", args->output, "Write the profile here (default: stdout)");
  cmd->add_option("--json", args->json, "Also write the blobs found as JSON");
  auto* lay = cmd->add_option("--layout", args->layout,
                              "Name the markers from this layout file (docs/formats.md, \"Layout "
                              "files\"; its rest pose, when it has one, tells up from down and "
                              "left from right), or 'humanoid' for the built-in figure; the "
                              "profile carries its bones");
  cmd->add_option("--markers", args->markers,
                  "Without a layout: keep this many markers (the likeliest)")
      ->check(CLI::Range(1, 250))
      ->excludes(lay);
  cmd->add_option("--frames", args->frames, "Frames of the clip to use, from its start")
      ->check(CLI::Range(1, 3000))
      ->capture_default_str();
  cmd->add_flag("--allow-missing", args->allow_missing,
                "With --layout: write the profile even when a layout marker is not found (it is "
                "left out)");
  cmd->add_flag("--mirror", args->mirror,
                "The figure is seen from behind (or mirrored): its left side at smaller image x");
  cmd->add_option("--min-saturation", args->opt.min_saturation,
                  "Least saturation of a marker pixel, 0..1")
      ->check(CLI::Range(0.0, 1.0))
      ->capture_default_str();
  cmd->add_option("--min-value", args->opt.min_value, "Least value (brightness), 0..1")
      ->check(CLI::Range(0.0, 1.0))
      ->capture_default_str();
  cmd->add_option("--pale-saturation", args->pale_saturation,
                  "Clip: least saturation of a pale marker's pixel (brighter than --pale-value)")
      ->check(CLI::Range(0.0, 1.0))
      ->capture_default_str();
  cmd->add_option("--pale-value", args->pale_value,
                  "Clip: least value of a pale marker's pixel; 0 looks for no pale markers")
      ->check(CLI::Range(0.0, 1.0))
      ->capture_default_str();
  cmd->add_option("--min-area", args->opt.min_area, "Smallest blob, pixels")
      ->check(CLI::Range(1, 1000000))
      ->capture_default_str();
  cmd->add_option("--max-area", args->opt.max_area, "Largest blob, pixels")
      ->check(CLI::Range(1, 100000000))
      ->capture_default_str();
  mimic::cli::add_quiet_flag(cmd, "No progress display while the clip is read");
  cmd->callback([args]() { run(*args); });
});
