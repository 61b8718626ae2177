// What the element tests share: GStreamer set up with the built plugin, scratch files, the bus
// messages of an element, and gst-launch-1.0 run as a user would.
#pragma once

#include <gst/gst.h>
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "elements/streams.hpp"

namespace mimic_test {

// gst_init with the plugin of this build (CTest sets GST_PLUGIN_PATH and GST_REGISTRY; a test run
// by hand gets them here) and the metas registered.
inline void init_gst() {
  static const bool done = [] {
    g_setenv("GST_PLUGIN_PATH", MIMIC_PLUGIN_DIR, FALSE);
    g_setenv("GST_REGISTRY", MIMIC_BINARY_DIR "/test-registry.bin", FALSE);
    gst_init(nullptr, nullptr);
    mimic::gst::register_metas();
    return true;
  }();
  (void)done;
}

// A fresh folder for this test (under MIMIC_TEST_TMP, else the system's temporary folder).
inline std::string temp_dir(const std::string& name) {
  const char* base = std::getenv("MIMIC_TEST_TMP");
  std::filesystem::path d = std::filesystem::path(base ? base : "/tmp") / ("elements-" + name);
  std::filesystem::remove_all(d);
  std::filesystem::create_directories(d);
  return d.string();
}

inline std::string write_file(const std::string& path, const std::string& text) {
  std::ofstream(path, std::ios::binary) << text;
  return path;
}

// The texts of the messages of `type` (GST_MESSAGE_ERROR or GST_MESSAGE_WARNING) on `bus`,
// popped in order; with the debug part after " | " when `with_debug`.
inline std::vector<std::string> message_texts(GstBus* bus, GstMessageType type,
                                              bool with_debug = false) {
  std::vector<std::string> out;
  while (GstMessage* m = gst_bus_pop_filtered(bus, type)) {
    GError* err = nullptr;
    gchar* dbg = nullptr;
    if (type == GST_MESSAGE_ERROR)
      gst_message_parse_error(m, &err, &dbg);
    else
      gst_message_parse_warning(m, &err, &dbg);
    std::string t = err ? err->message : "";
    if (with_debug && dbg) t += std::string(" | ") + dbg;
    out.push_back(t);
    if (err) g_error_free(err);
    g_free(dbg);
    gst_message_unref(m);
  }
  return out;
}
inline std::vector<std::string> errors(GstBus* bus, bool with_debug = false) {
  return message_texts(bus, GST_MESSAGE_ERROR, with_debug);
}
inline std::vector<std::string> warnings(GstBus* bus, bool with_debug = false) {
  return message_texts(bus, GST_MESSAGE_WARNING, with_debug);
}

// gst-launch-1.0 with `pipeline` (split on blanks by the shell), under `timeout` (a hang is
// status 124, an abort 134). The output is stdout and stderr together; -q (`quiet`) leaves out
// the progress and the warnings, not the errors.
struct Launch {
  int status = -1;
  std::string output;
};
inline Launch gst_launch(const std::string& pipeline, int timeout_s = 20, bool quiet = true) {
  init_gst();  // the environment: the plugin of this build
  const std::string cmd = "timeout --kill-after=5 " + std::to_string(timeout_s) +
                          " gst-launch-1.0 " + (quiet ? "-q " : "") + pipeline + " 2>&1";
  Launch r;
  FILE* p = popen(cmd.c_str(), "r");
  if (!p) return r;
  char buf[4096];
  std::size_t n;
  while ((n = fread(buf, 1, sizeof buf, p)) > 0) r.output.append(buf, n);
  const int st = pclose(p);
  r.status = WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
  return r;
}

}  // namespace mimic_test
