// Lossy codecs for the capture benchmark, through GStreamer: BGR frames in, decoded I420 frames
// out, in order (appsrc ! videoconvert ! ENCODER ! DECODER ! appsink). Used by the benchmark tool
// (tests/bench/bench_capture.cpp) and the element tests; core stays GStreamer-free.
//   mjpg: jpegenc quality=75 ! jpegdec (a webcam's MJPG)
//   h264: x264enc threads=1 bitrate=1200 (kbit/s) speed-preset=veryfast tune=zerolatency
//         key-int-max=60 ! avdec_h264 (a video call's stream). One thread: tune=zerolatency turns
//         on sliced threads, and with more than one the encoded stream differed between runs of
//         the same take (docs/benchmarks.md, "Session 12"); one thread makes it the same bits
//         every run, so that a benchmark row or a test through it is reproducible.
#pragma once

#include <gst/gst.h>
#include <gst/video/video.h>

#include <atomic>
#include <cmath>
#include <cstdint>
#include <functional>
#include <opencv2/core.hpp>
#include <stdexcept>
#include <string>

#include "core/marker_detect.hpp"

namespace capture_test {

inline std::string codec_encoder(const std::string& codec) {
  if (codec == "mjpg") return "jpegenc name=enc quality=75 ! jpegdec";
  if (codec == "h264")
    return "x264enc name=enc threads=1 bitrate=1200 speed-preset=veryfast tune=zerolatency "
           "key-int-max=60 "
           "! avdec_h264";
  throw std::runtime_error("unknown codec '" + codec + "' (mjpg or h264)");
}

class CodecRoundTrip {
 public:
  // `sink` gets every decoded frame: its index (in push order) and a view of its I420 planes
  // (valid during the call).
  using Sink = std::function<void(std::size_t, const mimic::ImageView&)>;

  CodecRoundTrip(const std::string& codec, int w, int h, double fps, Sink sink)
      : sink_(std::move(sink)), fps_(fps) {
    const std::string desc =
        "appsrc name=src format=time is-live=false ! videoconvert ! "
        "video/x-raw,format=I420 ! " +
        codec_encoder(codec) +
        " ! videoconvert ! video/x-raw,format=I420 ! appsink name=sink "
        "sync=false";
    GError* err = nullptr;
    pipe_ = gst_parse_launch(desc.c_str(), &err);
    if (!pipe_ || err) {
      const std::string m = err ? err->message : "cannot build the codec pipeline";
      if (err) g_error_free(err);
      throw std::runtime_error("codec " + codec + ": " + m);
    }
    src_ = gst_bin_get_by_name(GST_BIN(pipe_), "src");
    appsink_ = gst_bin_get_by_name(GST_BIN(pipe_), "sink");
    GstCaps* caps = gst_caps_new_simple("video/x-raw", "format", G_TYPE_STRING, "BGR", "width",
                                        G_TYPE_INT, w, "height", G_TYPE_INT, h, "framerate",
                                        GST_TYPE_FRACTION, int(std::lround(fps)), 1, nullptr);
    g_object_set(src_, "caps", caps, nullptr);
    gst_caps_unref(caps);
    GstElement* enc = gst_bin_get_by_name(GST_BIN(pipe_), "enc");
    GstPad* pad = gst_element_get_static_pad(enc, "src");
    gst_pad_add_probe(pad, GST_PAD_PROBE_TYPE_BUFFER, &CodecRoundTrip::count, this, nullptr);
    gst_object_unref(pad);
    gst_object_unref(enc);
    if (gst_element_set_state(pipe_, GST_STATE_PLAYING) == GST_STATE_CHANGE_FAILURE)
      throw std::runtime_error("codec " + codec + ": the pipeline does not start");
  }
  ~CodecRoundTrip() {
    gst_element_set_state(pipe_, GST_STATE_NULL);
    gst_object_unref(src_);
    gst_object_unref(appsink_);
    gst_object_unref(pipe_);
  }
  CodecRoundTrip(const CodecRoundTrip&) = delete;
  CodecRoundTrip& operator=(const CodecRoundTrip&) = delete;

  void push(const cv::Mat& bgr) {
    const std::size_t n = bgr.total() * bgr.elemSize();
    GstBuffer* b = gst_buffer_new_allocate(nullptr, n, nullptr);
    gst_buffer_fill(b, 0, bgr.data, n);
    GST_BUFFER_PTS(b) = GstClockTime(double(pushed_) * GST_SECOND / fps_);
    GST_BUFFER_DURATION(b) = GstClockTime(GST_SECOND / fps_);
    ++pushed_;
    GstFlowReturn fr = GST_FLOW_OK;
    g_signal_emit_by_name(src_, "push-buffer", b, &fr);  // the signal does not take `b`
    gst_buffer_unref(b);
    if (fr != GST_FLOW_OK) throw std::runtime_error("codec: push refused");
    drain(0);
  }
  // End of stream: waits for every frame to come out.
  void finish() {
    GstFlowReturn fr = GST_FLOW_OK;
    g_signal_emit_by_name(src_, "end-of-stream", &fr);
    while (pulled_ < pushed_)
      if (!drain(10 * GST_SECOND)) break;
    if (pulled_ < pushed_)
      throw std::runtime_error("codec: " + std::to_string(pushed_ - pulled_) +
                               " frames did not come out of the decoder");
  }
  std::uint64_t encoded_bytes() const { return bytes_; }
  std::size_t frames() const { return pulled_; }

 private:
  static GstPadProbeReturn count(GstPad*, GstPadProbeInfo* info, gpointer user) {
    auto* self = static_cast<CodecRoundTrip*>(user);
    if (GstBuffer* b = GST_PAD_PROBE_INFO_BUFFER(info)) self->bytes_ += gst_buffer_get_size(b);
    return GST_PAD_PROBE_OK;
  }
  // Takes every decoded frame available (waiting up to `timeout` for the first); false when none.
  bool drain(GstClockTime timeout) {
    bool any = false;
    for (;;) {
      GstSample* s = nullptr;
      g_signal_emit_by_name(appsink_, "try-pull-sample", GstClockTime(any ? 0 : timeout), &s);
      if (!s) return any;
      any = true;
      GstVideoInfo info;
      gst_video_info_from_caps(&info, gst_sample_get_caps(s));
      GstVideoFrame f;
      if (gst_video_frame_map(&f, &info, gst_sample_get_buffer(s), GST_MAP_READ)) {
        mimic::ImageView v;
        v.format = mimic::PixelFormat::I420;
        v.width = GST_VIDEO_FRAME_WIDTH(&f);
        v.height = GST_VIDEO_FRAME_HEIGHT(&f);
        for (int i = 0; i < 3; ++i) {
          v.data[i] = static_cast<std::uint8_t*>(GST_VIDEO_FRAME_PLANE_DATA(&f, i));
          v.stride[i] = GST_VIDEO_FRAME_PLANE_STRIDE(&f, i);
        }
        v.matrix = info.colorimetry.matrix == GST_VIDEO_COLOR_MATRIX_BT709
                       ? mimic::YuvMatrix::BT709
                       : mimic::YuvMatrix::BT601;
        v.full_range = info.colorimetry.range == GST_VIDEO_COLOR_RANGE_0_255;
        if (info.chroma_site != GST_VIDEO_CHROMA_SITE_UNKNOWN) {
          v.chroma_h_cosited = (info.chroma_site & GST_VIDEO_CHROMA_SITE_H_COSITED) != 0;
          v.chroma_v_cosited = (info.chroma_site & GST_VIDEO_CHROMA_SITE_V_COSITED) != 0;
        }
        sink_(pulled_, v);
        gst_video_frame_unmap(&f);
      }
      ++pulled_;
      gst_sample_unref(s);
    }
  }

  Sink sink_;
  double fps_;
  GstElement* pipe_ = nullptr;
  GstElement* src_ = nullptr;
  GstElement* appsink_ = nullptr;
  std::size_t pushed_ = 0, pulled_ = 0;
  std::atomic<std::uint64_t> bytes_{0};
};

}  // namespace capture_test
