// What the element tests share: GStreamer set up with the built plugin, scratch files, the bus
// messages of an element, and gst-launch-1.0 run as a user would.
#pragma once

#include <gst/check/gstharness.h>
#include <gst/gst.h>
#include <gtest/gtest.h>
#include <unistd.h>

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

// A folder for `name` in this test process (under MIMIC_TEST_TMP, else the system's temporary
// folder), created when missing: tests running in parallel processes do not share it.
inline std::string temp_dir(const std::string& name) {
  const char* base = std::getenv("MIMIC_TEST_TMP");
  std::filesystem::path d = std::filesystem::path(base ? base : "/tmp") /
                            ("elements-" + name + "-" + std::to_string(::getpid()));
  std::filesystem::create_directories(d);
  return d.string();
}

inline std::string write_file(const std::string& path, const std::string& text) {
  std::ofstream(path, std::ios::binary) << text;
  return path;
}

// Pulls buffers until EOS (or `limit` buffers); each returned buffer is owned by the caller.
inline std::vector<GstBuffer*> pull_all(GstHarness* h, std::size_t limit = 100000) {
  std::vector<GstBuffer*> out;
  GstBuffer* buf = nullptr;
  while (out.size() < limit && gst_harness_pull_until_eos(h, &buf) && buf) {
    out.push_back(buf);
    buf = nullptr;
  }
  return out;
}

inline void unref_all(std::vector<GstBuffer*>& bufs) {
  for (GstBuffer* b : bufs) gst_buffer_unref(b);
  bufs.clear();
}

// A buffer's bytes as text.
inline std::string buffer_text(GstBuffer* b) {
  GstMapInfo m;
  if (!gst_buffer_map(b, &m, GST_MAP_READ)) return "";
  std::string s(reinterpret_cast<const char*>(m.data), m.size);
  gst_buffer_unmap(b, &m);
  return s;
}

// Runs a parsed pipeline to the end; returns the first error as "element: message | debug"
// (empty at EOS, "timeout" when neither came).
inline std::string run_until_error_or_eos(const std::string& description, int timeout_s = 20) {
  init_gst();
  GError* err = nullptr;
  GstElement* p =
      gst_parse_launch_full(description.c_str(), nullptr, GST_PARSE_FLAG_FATAL_ERRORS, &err);
  if (!p) {
    std::string m = err ? err->message : "parse failed";
    if (err) g_error_free(err);
    return "parse: " + m;
  }
  gst_element_set_state(p, GST_STATE_PLAYING);
  GstBus* bus = gst_element_get_bus(p);
  std::string result;
  GstMessage* msg = gst_bus_timed_pop_filtered(bus, GstClockTime(timeout_s) * GST_SECOND,
                                               GstMessageType(GST_MESSAGE_ERROR | GST_MESSAGE_EOS));
  if (!msg) {
    result = "timeout";
  } else if (GST_MESSAGE_TYPE(msg) == GST_MESSAGE_ERROR) {
    GError* e = nullptr;
    gchar* dbg = nullptr;
    gst_message_parse_error(msg, &e, &dbg);
    result = std::string(GST_OBJECT_NAME(GST_MESSAGE_SRC(msg))) + ": " + e->message;
    if (dbg) result += std::string(" | ") + dbg;
    g_error_free(e);
    g_free(dbg);
  }
  if (msg) gst_message_unref(msg);
  gst_object_unref(bus);
  gst_element_set_state(p, GST_STATE_NULL);
  gst_object_unref(p);
  return result;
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
// The text of the first error on `bus` (popped; empty when there is none).
inline std::string first_error(GstBus* bus) {
  GstMessage* m = gst_bus_pop_filtered(bus, GST_MESSAGE_ERROR);
  if (!m) return "";
  GError* e = nullptr;
  gst_message_parse_error(m, &e, nullptr);
  std::string s = e ? e->message : "";
  if (e) g_error_free(e);
  gst_message_unref(m);
  return s;
}

// A test of one element through GstHarness: the element (from `factory`, set by the fixture's
// constructor) with a bus of its own, so that its messages wait there for the test.
class ElementTest : public ::testing::Test {
 protected:
  explicit ElementTest(const char* factory) : factory_(factory) {}
  void SetUp() override {
    init_gst();
    element_ = gst_element_factory_make(factory_, nullptr);
    ASSERT_NE(element_, nullptr) << factory_ << " not found; GST_PLUGIN_PATH=" << MIMIC_PLUGIN_DIR;
    bus_ = gst_bus_new();
    gst_element_set_bus(element_, bus_);
  }
  void TearDown() override {
    if (h_) gst_harness_teardown(h_);
    if (!h_ && element_) {
      gst_element_set_state(element_, GST_STATE_NULL);
      gst_object_unref(element_);
    }
    if (bus_) gst_object_unref(bus_);
  }
  // The harness (which sets the element PLAYING), with `caps` on its source.
  void start(const std::string& caps) {
    h_ = gst_harness_new_with_element(element_, "sink", "src");
    gst_harness_set_src_caps_str(h_, caps.c_str());
  }
  std::vector<GstBuffer*> pull_all() {
    std::vector<GstBuffer*> out;
    while (GstBuffer* b = gst_harness_try_pull(h_)) out.push_back(b);
    return out;
  }
  static void unref(std::vector<GstBuffer*>& v) { unref_all(v); }
  std::vector<std::string> errors(bool with_debug = false) {
    return mimic_test::errors(bus_, with_debug);
  }
  std::vector<std::string> warnings(bool with_debug = false) {
    return mimic_test::warnings(bus_, with_debug);
  }
  // The structures of the element messages called `name` (copies: the caller frees them); the
  // other messages are dropped.
  std::vector<GstStructure*> element_messages(const char* name) {
    std::vector<GstStructure*> out;
    while (GstMessage* m = gst_bus_pop(bus_)) {
      if (GST_MESSAGE_TYPE(m) == GST_MESSAGE_ELEMENT &&
          gst_structure_has_name(gst_message_get_structure(m), name))
        out.push_back(gst_structure_copy(gst_message_get_structure(m)));
      gst_message_unref(m);
    }
    return out;
  }
  guint64 counter(const char* name) {
    guint64 v = 0;
    g_object_get(element_, name, &v, nullptr);
    return v;
  }

  const char* factory_;
  GstElement* element_ = nullptr;
  GstBus* bus_ = nullptr;
  GstHarness* h_ = nullptr;
};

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
