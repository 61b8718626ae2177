// mimic studio: the paper's behaviour editor (section 3.1, Figure 1) as a local web page. One
// process serves the page and its API on 127.0.0.1 (cpp-httplib, docs/studio.md says why) behind
// a random token, prepares the video through GStreamer (media.hpp), proposes markers with the
// core's suggest_profile, previews markertrack's detector on any frame, and runs the shipped
// pipelines (track, train-video, classify) through `mimic run` (child.hpp).
#pragma once

#include <filesystem>
#include <string>

namespace mimic::studio {

struct Options {
  std::string video;    // the video to open (may be empty or missing: the page says so)
  std::string camera;   // or a camera (V4L2 device) to record takes from
  std::string profile;  // a marker profile to start from and save to
  std::string ranges;   // a ranges file to start from and save to
  std::string layout;   // a layout file (default: the built-in humanoid)
  std::string model;    // the ipca model the train button writes (default: beside the video)
  std::string root;     // the folder the page may read and write (default: the current one)
  std::string host = "127.0.0.1";
  int port = 8765;            // 0: any free port
  std::string pipelines_dir;  // where train-video.yaml etc. are (default: the build's or installed)
  std::string mimic;          // the mimic executable for pipeline runs (default: this one)
  std::string plugin_dir;     // the build's GStreamer plugin folder
  std::string codec = "h264";  // the browser's copy of the video: h264 (MP4) or vp8 (WebM)
};

// Serves until SIGINT or SIGTERM; returns the exit status. Throws mimic::Error when the server
// cannot start (port in use, bad root).
int run_studio(const Options& options);

}  // namespace mimic::studio
