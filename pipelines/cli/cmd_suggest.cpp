// mimic markers suggest IMAGE [-o profile.yaml]: proposes a marker profile from a frame of the
// figure at rest (core/marker_suggest.hpp).
#include <cstdio>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "core/atomic_file.hpp"
#include "core/error.hpp"
#include "core/marker_suggest.hpp"
#include "pipelines/cli/command.hpp"

namespace {

struct Args {
  std::string image, output, json;
  mimic::SuggestOptions opt;
};

void run(const Args& a) {
  // Through the bounded reader (a FIFO would block OpenCV's reader, a device be read without end).
  const std::string bytes = mimic::read_file(a.image, {"an image", 256u << 20});
  const cv::Mat img = cv::imdecode(
      cv::Mat(1, int(bytes.size()), CV_8UC1, const_cast<char*>(bytes.data())), cv::IMREAD_COLOR);
  if (img.empty())
    throw mimic::Error(a.image +
                       ": cannot read the image (missing, or not an image OpenCV can decode)");
  mimic::Suggestion s;
  try {
    s = mimic::suggest_profile(img, a.opt);
  } catch (const mimic::Error& e) {
    throw mimic::Error(a.image + ": " + e.what());
  }
  std::string yaml = "# proposed by `mimic markers suggest " + a.image + "` (" +
                     std::to_string(img.cols) + "x" + std::to_string(img.rows) + ", " +
                     std::to_string(s.markers.size()) + " markers in " +
                     std::to_string(s.hue_clusters) +
                     " colours); rename the markers to match your layout\n" + s.profile.to_yaml();
  if (a.output.empty() || a.output == "-")
    std::cout << yaml;
  else
    mimic::write_file_atomically(a.output, yaml);
  std::fprintf(stderr, "mimic markers suggest: %zu markers in %d colours\n", s.markers.size(),
               s.hue_clusters);
  if (!a.json.empty()) {
    nlohmann::json j;
    j["image"] = a.image;
    j["width"] = img.cols;
    j["height"] = img.rows;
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
    mimic::write_file_atomically(a.json, j.dump(2) + "\n");
  }
}

}  // namespace

MIMIC_COMMAND(20, [](CLI::App& root) {
  CLI::App& markers = mimic::cli::group(root, "markers", "Marker profiles and marker streams");
  auto args = std::make_shared<Args>();
  CLI::App* cmd = markers.add_subcommand(
      "suggest",
      "Propose a marker profile (docs/formats.md, \"Marker profiles\") from one image of the "
      "figure at rest: saturated colour blobs, grouped by hue, named marker1..N from top to "
      "bottom, with HSV windows, sizes and rest positions");
  cmd->add_option("IMAGE", args->image, "Image of the figure at rest (PNG, JPEG, PPM, ...)")
      ->required();
  cmd->add_option("-o,--output", args->output, "Write the profile here (default: stdout)");
  cmd->add_option("--json", args->json, "Also write the blobs found as JSON");
  cmd->add_option("--min-saturation", args->opt.min_saturation,
                  "Least saturation of a marker pixel, 0..1")
      ->check(CLI::Range(0.0, 1.0))
      ->capture_default_str();
  cmd->add_option("--min-value", args->opt.min_value, "Least value (brightness), 0..1")
      ->check(CLI::Range(0.0, 1.0))
      ->capture_default_str();
  cmd->add_option("--min-area", args->opt.min_area, "Smallest blob, pixels")
      ->check(CLI::Range(1, 1000000))
      ->capture_default_str();
  cmd->add_option("--max-area", args->opt.max_area, "Largest blob, pixels")
      ->check(CLI::Range(1, 100000000))
      ->capture_default_str();
  cmd->callback([args]() { run(*args); });
});
