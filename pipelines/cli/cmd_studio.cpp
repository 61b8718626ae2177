// mimic studio [VIDEO] [--profile P] [--ranges R] [--port N]: the paper's behaviour editor as a
// local web page (pipelines/studio/, docs/studio.md).
#include <filesystem>
#include <memory>

#include "base/error.hpp"
#include "pipelines/cli/command.hpp"
#include "pipelines/studio/studio.hpp"

namespace {

namespace fs = std::filesystem;

std::string default_pipelines_dir() {
  if (fs::exists(fs::path(MIMIC_SOURCE_PIPELINES_DIR) / "train-video.yaml"))
    return MIMIC_SOURCE_PIPELINES_DIR;
  return MIMIC_INSTALL_PIPELINES_DIR;
}

}  // namespace

MIMIC_COMMAND(15, [](CLI::App& root) {
  auto o = std::make_shared<mimic::studio::Options>();
  CLI::App* cmd = root.add_subcommand(
      "studio",
      "The behaviour editor in a browser (docs/studio.md): register the markers on a frame of the "
      "video (markers suggest's blobs, named from a layout), label behaviours on a timeline, "
      "train, classify and correct. Serves a page on 127.0.0.1 and prints its URL, which carries "
      "a random token");
  CLI::Option* video =
      cmd->add_option("VIDEO", o->video, "The video to work on (any format GStreamer decodes)");
  cmd->add_option("--camera", o->camera,
                  "Or a camera (V4L2 device, e.g. /dev/video0): the page shows it live and records "
                  "takes (H.264 MP4 in the studio's folder), then works on the take")
      ->excludes(video);
  cmd->add_option("--profile", o->profile,
                  "Marker profile to start from and save to (docs/formats.md)");
  cmd->add_option("--ranges", o->ranges, "Ranges file to start from and save to");
  cmd->add_option("--layout", o->layout,
                  "Layout file the markers are named from (default: the built-in humanoid)");
  cmd->add_option("--model", o->model,
                  "The ipca model the train button writes (default: VIDEO's name with .mimic)");
  cmd->add_option("--root", o->root,
                  "The folder the page may read and write files in (default: the current one)");
  cmd->add_option("--port", o->port, "TCP port; 0 picks a free one")
      ->check(CLI::Range(0, 65535))
      ->capture_default_str();
  cmd->add_option("--host", o->host,
                  "Address to listen on; anything but 127.0.0.1 lets other machines reach the "
                  "page (with the token)")
      ->capture_default_str();
  cmd->add_option("--codec", o->codec,
                  "The browser's copy of the video: h264 (MP4, quick to make) or vp8 (WebM, for a "
                  "Chromium without H.264)")
      ->check(CLI::IsMember({"h264", "vp8"}))
      ->capture_default_str();
  cmd->add_option("--pipelines", o->pipelines_dir,
                  "Folder of the shipped pipelines (train-video.yaml, studio/*.yaml)");
  cmd->callback([o]() {
    mimic::studio::Options opt = *o;
    if (opt.pipelines_dir.empty()) opt.pipelines_dir = default_pipelines_dir();
    if (!fs::exists(fs::path(opt.pipelines_dir) / "train-video.yaml"))
      throw mimic::Error(opt.pipelines_dir +
                         ": no train-video.yaml here; give the shipped pipelines with --pipelines");
    opt.mimic = fs::read_symlink("/proc/self/exe").string();
    opt.plugin_dir = MIMIC_BUILD_PLUGIN_DIR;
    if (!opt.root.empty() && !fs::is_directory(opt.root))
      throw mimic::Error("--root " + opt.root + ": not a folder");
    if (!opt.layout.empty() && !fs::exists(opt.layout))
      throw mimic::Error("--layout " + opt.layout + ": no such file");
    if (opt.model.empty() && !opt.video.empty())
      opt.model = fs::path(opt.video).replace_extension(".mimic").string();
    mimic::cli::set_exit(mimic::studio::run_studio(opt));
  });
});
