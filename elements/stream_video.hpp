// Video output for elements that draw with OpenCV (humanoidsrc, skeletonrender): draw into a BGR
// canvas, then write it into a buffer of any raw video format GStreamer can convert to.
#pragma once

#include <gst/video/video.h>

#include <opencv2/core.hpp>
#include <vector>

namespace mimic::gst {

// The raw formats it can write: MIMIC_DRAW_VIDEO_CAPS (elements/streams.hpp).
class BgrVideoWriter {
 public:
  BgrVideoWriter() = default;
  BgrVideoWriter(const BgrVideoWriter&) = delete;
  BgrVideoWriter& operator=(const BgrVideoWriter&) = delete;
  ~BgrVideoWriter();

  // Prepares for frames of `out`; false when no converter exists for its format.
  bool configure(const GstVideoInfo& out);
  bool configured() const { return configured_; }
  const GstVideoInfo& info() const { return out_; }
  // The BGR canvas (out's width x height) to draw into.
  cv::Mat& canvas() { return canvas_; }
  // Writes the canvas into `buf` (which must hold a frame of `out`); false when it cannot be
  // mapped.
  bool write(GstBuffer* buf);

 private:
  void reset();
  bool configured_ = false;
  GstVideoInfo out_{};
  GstVideoInfo bgr_{};
  std::vector<guint8> storage_;
  cv::Mat canvas_;
  GstBuffer* canvas_buf_ = nullptr;  // wraps storage_
  GstVideoConverter* converter_ = nullptr;
};

}  // namespace mimic::gst
