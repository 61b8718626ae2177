// Helpers shared by the stream element tests (test_stream_*.cpp).
#pragma once

#include <gst/check/gstharness.h>
#include <gst/gst.h>
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "elements/streams.hpp"

namespace mimic_stream_test {

inline void init_gst() {
  static bool done = [] {
    gst_init(nullptr, nullptr);
    mimic::gst::register_metas();
    return true;
  }();
  (void)done;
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

// Runs a parsed pipeline to the end; returns the first error message text (empty when none).
inline std::string run_until_error_or_eos(const std::string& description, int timeout_s = 20) {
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

}  // namespace mimic_stream_test
