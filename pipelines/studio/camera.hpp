// `mimic studio --camera DEVICE`: the camera's picture live on the page, and takes recorded to a
// file (H.264 in MP4, what x264 makes quickly), which the studio then opens like any video.
#pragma once

#include <filesystem>
#include <memory>
#include <string>

namespace mimic::studio {

class Camera {
 public:
  // `device` is a V4L2 device (/dev/video0). MIMIC_STUDIO_CAMERA_SOURCE, when set, is a
  // gst-launch description used instead of `v4l2src device=DEVICE` (tests use humanoidsrc).
  explicit Camera(std::string device);
  ~Camera();
  Camera(const Camera&) = delete;
  Camera& operator=(const Camera&) = delete;

  // Shows the camera (no file). Throws mimic::Error naming the device when it cannot start.
  void start_live();
  // Records to `file` (and keeps showing). Throws mimic::Error.
  void start_recording(const std::filesystem::path& file);
  // Ends the recording cleanly (EOS, the file finished); returns its path. Throws when not
  // recording or when the file could not be finished.
  std::filesystem::path stop_recording();
  bool recording() const;
  double recorded_seconds() const;
  // The latest picture as JPEG (empty before the first); and an error the pipeline reported.
  std::string latest_jpeg() const;
  std::string error() const;
  const std::string& device() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace mimic::studio
