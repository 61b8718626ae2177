// The video the studio works on, through GStreamer: one decoding pass gives every frame's time
// (PTS, the clock of ranges files and of markertrack/seqbuffer/ipca), a JPEG of every frame (the
// page shows a paused frame exactly, whatever the browser's seeking does) and a copy that
// Chromium plays (H.264/MP4 or VP8/WebM). Exact decoded frames for analysis (`markers suggest`, the
// live preview) come from an accurate seek, checked against the frame's time.
#pragma once

#include <atomic>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <mutex>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

namespace mimic::studio {

struct VideoInfo {
  std::string path;                  // the video file
  int width = 0, height = 0;         // pixels
  double fps = 0;                    // from the caps (0 when unknown)
  std::vector<double> times;         // PTS of every frame, seconds, in decoding order
  std::vector<std::int64_t> pts_ns;  // the same in nanoseconds, exactly as decoded
  std::filesystem::path frames_dir;  // frames_dir / frame_name(n) is frame n as JPEG
  std::filesystem::path copy;        // the browser's copy
  std::string copy_type;             // its MIME type
  static std::string frame_name(std::size_t n);
};

// Progress in [0, 1]; return false to stop.
using ProgressFn = std::function<bool(double)>;

// Decodes `video` whole into `work_dir` (created). Throws mimic::Error with a readable reason: a
// missing or unreadable file, a format GStreamer cannot decode (the missing plugin named), a file
// without a video stream, a stop.
enum class PreviewCodec { h264, vp8 };
VideoInfo index_video(const std::string& video, const std::filesystem::path& work_dir,
                      PreviewCodec codec, const ProgressFn& progress);

// The frames of an indexed video one after the other from the first, 8-bit BGR (what markertrack
// sees, in its order): frame() of a tracker that must have seen every frame before.
class FrameScanner {
 public:
  explicit FrameScanner(const VideoInfo& info);
  ~FrameScanner();
  FrameScanner(const FrameScanner&) = delete;
  FrameScanner& operator=(const FrameScanner&) = delete;
  // The next frame; throws mimic::Error past the last one or when decoding fails.
  cv::Mat next();
  std::size_t position() const { return next_; }  // the index next() returns

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  std::size_t next_ = 0;
};

// Exact decoded frames of an indexed video, 8-bit BGR.
class FrameSource {
 public:
  explicit FrameSource(const VideoInfo& info);
  ~FrameSource();
  FrameSource(const FrameSource&) = delete;
  FrameSource& operator=(const FrameSource&) = delete;
  // Frame n (0-based); throws mimic::Error when n is out of range or the frame cannot be had
  // exactly.
  cv::Mat frame(std::size_t n);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace mimic::studio
