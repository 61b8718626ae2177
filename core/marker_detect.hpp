// Colour-marker detection and tracking on raw video planes (no conversion of the frame).
//
// How it works (docs/elements.md, "markertrack"):
//  - a colour lookup table maps a pixel, quantised to 5 bits per channel (RGB for packed formats,
//    Y'CbCr for planar ones, so I420 and NV12 are read on their Y and UV planes), to a colour class
//    (markers of identical colour share a class) and a membership weight 1..255;
//  - a tracked marker is searched for in a window of +-(search radius + size) around its
//    constant-velocity prediction; markers not found in the previous frame are searched for on a
//    grid over the whole frame (grid step about the marker radius, so every marker is hit);
//  - every grid hit seeds a bounded scan-line flood fill at full resolution: the connected blob
//    gives a sub-pixel centroid weighted by colour membership, its area and second moments;
//  - confidence = size score (area against the expected pi r^2) x shape score (elongation and
//    fill of the second-moment ellipse) x sqrt(colour score) (mean membership weight);
//  - per colour class, tracked markers get blobs by a minimum-cost assignment on distance to the
//    prediction (gated by the search radius) and confidence; a marker with no acceptable blob is
//    reported missing, never invented; markers that were lost are reacquired within a gate that
//    grows with the time they have been missing;
//  - lighting drift: the mean colour of accepted blobs is followed slowly (rate `adapt` of the
//    profile) and the class's HSV window is shifted by the drift from the first observation,
//    bounded (hue +-10 degrees, saturation +-0.2, value +-0.3), the table rebuilt when it moved.
//
// Coordinates follow the continuous convention: pixel (i, j) covers [i, i+1) x [j, j+1), so the
// centre of the top-left pixel is (0.5, 0.5).
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "core/marker_profile.hpp"

namespace mimic {

enum class PixelFormat {
  RGB,
  BGR,
  RGBx,
  BGRx,
  xRGB,
  xBGR,
  RGBA,
  BGRA,
  ARGB,
  ABGR,
  I420,
  YV12,
  NV12,
  NV21,
};

// Y'CbCr matrix and range of planar formats.
enum class YuvMatrix { BT601, BT709 };

struct ImageView {
  PixelFormat format = PixelFormat::RGB;
  int width = 0;
  int height = 0;
  // Packed formats use plane 0; I420/YV12 Y, U, V (YV12: Y, V, U as in memory, i.e. the
  // caller passes the planes as laid out and the format says which is which); NV12/NV21 Y, UV.
  std::uint8_t* data[3] = {nullptr, nullptr, nullptr};
  int stride[3] = {0, 0, 0};
  YuvMatrix matrix = YuvMatrix::BT601;
  bool full_range = false;  // Y'CbCr full (JPEG) range instead of limited 16..235
  // Chroma siting of 4:2:0 formats: a chroma sample is co-sited with the even luma sample, or
  // centred between two (GStreamer's chroma-site "mpeg2" = h co-sited, v centred; "jpeg" =
  // both centred; "dv" / "cosited" = both co-sited).
  bool chroma_h_cosited = true;
  bool chroma_v_cosited = false;

  bool planar_yuv() const;
};

// Wraps a packed cv::Mat-like buffer.
ImageView packed_view(PixelFormat format, std::uint8_t* data, int width, int height, int stride);
const char* to_string(PixelFormat f);

struct MarkerResult {
  double x = 0, y = 0;  // pixels, continuous convention; meaningless when !visible
  double confidence = 0;
  bool visible = false;
  double radius = 0;  // measured, pixels (from the blob's area)
  double seen = 0;    // estimated fraction of the marker seen (blob against a fully seen one)
};

struct DetectorOptions {
  double search_radius = 32;     // px around the prediction
  double min_confidence = 0.25;  // blobs below are not markers
  // A marker is reported only when its blob has at least this fraction of the area of the
  // marker fully seen (partly hidden markers are still tracked, to keep their identity).
  double min_seen_fraction = 0.55;
  int max_markers_per_colour = 4;  // a profile with more markers of one colour is refused
};

class MarkerDetector {
 public:
  // Throws mimic::Error when more than options.max_markers_per_colour markers share a colour.
  explicit MarkerDetector(MarkerProfile profile, DetectorOptions options = {});
  ~MarkerDetector();
  MarkerDetector(MarkerDetector&&) noexcept;
  MarkerDetector& operator=(MarkerDetector&&) noexcept;

  const MarkerProfile& profile() const;
  const DetectorOptions& options() const;
  // Changes thresholds; keeps the tracks.
  void set_options(const DetectorOptions& options);
  // Forgets every track (after a seek or flush).
  void reset();

  // Finds every marker of the profile in the frame; one result per profile marker, in order.
  const std::vector<MarkerResult>& detect(const ImageView& image);

  // The current (possibly drift-adapted) HSV window of marker k.
  HsvRange current_range(std::size_t k) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Draws a cross and a circle at every visible marker, in place, in the frame's own format.
void draw_markers(const ImageView& image, const std::vector<MarkerResult>& results);

}  // namespace mimic
