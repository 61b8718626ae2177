#include "elements/stream_video.hpp"

#include <cstring>

namespace mimic::gst {

BgrVideoWriter::~BgrVideoWriter() { reset(); }

void BgrVideoWriter::reset() {
  if (converter_) gst_video_converter_free(converter_);
  converter_ = nullptr;
  if (canvas_buf_) gst_buffer_unref(canvas_buf_);
  canvas_buf_ = nullptr;
  canvas_.release();
  storage_.clear();
  configured_ = false;
}

bool BgrVideoWriter::configure(const GstVideoInfo& out) {
  reset();
  out_ = out;
  const int w = GST_VIDEO_INFO_WIDTH(&out), h = GST_VIDEO_INFO_HEIGHT(&out);
  if (w <= 0 || h <= 0) return false;
  gst_video_info_set_format(&bgr_, GST_VIDEO_FORMAT_BGR, guint(w), guint(h));
  GST_VIDEO_INFO_FPS_N(&bgr_) = GST_VIDEO_INFO_FPS_N(&out);
  GST_VIDEO_INFO_FPS_D(&bgr_) = GST_VIDEO_INFO_FPS_D(&out);
  GST_VIDEO_INFO_PAR_N(&bgr_) = GST_VIDEO_INFO_PAR_N(&out);
  GST_VIDEO_INFO_PAR_D(&bgr_) = GST_VIDEO_INFO_PAR_D(&out);
  storage_.assign(GST_VIDEO_INFO_SIZE(&bgr_), 0);
  canvas_ =
      cv::Mat(h, w, CV_8UC3, storage_.data(), std::size_t(GST_VIDEO_INFO_PLANE_STRIDE(&bgr_, 0)));
  if (GST_VIDEO_INFO_FORMAT(&out) != GST_VIDEO_FORMAT_BGR) {
    canvas_buf_ = gst_buffer_new_wrapped_full(GstMemoryFlags(0), storage_.data(), storage_.size(),
                                              0, storage_.size(), nullptr, nullptr);
    // Same colorimetry as the output for the RGB family, so BGR -> RGB is a plain reorder.
    converter_ = gst_video_converter_new(&bgr_, const_cast<GstVideoInfo*>(&out_), nullptr);
    if (!converter_) {
      reset();
      return false;
    }
  }
  configured_ = true;
  return true;
}

bool BgrVideoWriter::write(GstBuffer* buf) {
  if (!configured_) return false;
  GstVideoFrame dst;
  if (!gst_video_frame_map(&dst, &out_, buf, GST_MAP_WRITE)) return false;
  bool ok = true;
  if (!converter_) {
    auto* d = static_cast<guint8*>(GST_VIDEO_FRAME_PLANE_DATA(&dst, 0));
    const int stride = GST_VIDEO_FRAME_PLANE_STRIDE(&dst, 0);
    const std::size_t row = std::size_t(canvas_.cols) * 3;
    for (int y = 0; y < canvas_.rows; ++y)
      std::memcpy(d + std::ptrdiff_t(y) * stride, canvas_.ptr(y), row);
  } else {
    GstVideoFrame src;
    if (gst_video_frame_map(&src, &bgr_, canvas_buf_, GST_MAP_READ)) {
      gst_video_converter_frame(converter_, &src, &dst);
      gst_video_frame_unmap(&src);
    } else {
      ok = false;
    }
  }
  gst_video_frame_unmap(&dst);
  return ok;
}

}  // namespace mimic::gst
