// Colour-marker detection and tracking on raw video planes (no conversion of the frame).
//
// How it works (docs/elements.md, "markertrack"):
//  - a colour lookup table maps a pixel (RGB for packed formats, Y'CbCr for planar ones, so I420
//    and NV12 are read on their Y and UV planes; a coarse 5-bit table for the probes, a 6-bit one
//    for the fills) to a colour class (markers of identical colour share a class) and a
//    membership weight;
//  - a marker found in the previous frame is looked for in a window around its constant-velocity
//    prediction (wider when it moves fast); markers still missing are looked for in the same
//    frame on a grid over the whole frame (step about the marker radius), or, when hidden for a
//    while, within the figure's reach of the markers found (and the whole frame every 8th frame);
//    every 16th frame the whole frame for all colours, so clutter is known before it is needed;
//  - every probe hit seeds a bounded scan-line flood fill at full resolution: the connected blob
//    gives a sub-pixel centroid weighted by colour membership, its area and second moments; a
//    partly covered blob's centre comes from a circle fitted to the part of its outline that is
//    the disc's own edge;
//  - confidence = size score (area against the marker's learned area) x shape score x colour
//    score; per colour class, blobs are assigned to markers at minimum cost (distance to the
//    prediction, confidence); a marker with no acceptable blob is reported missing, never
//    invented;
//  - the figure's geometry (the profile's bones): a blob may not be farther from a found bone
//    neighbour than that bone ever was, nor farther from any found marker than the figure's reach;
//    markers of a shared colour are told apart by where their found neighbours put them;
//  - blobs of a marker colour that no marker takes (clutter, distractors) are followed as
//    strays, so that a lost marker is not reacquired on one;
//  - lighting: per-channel gains (R, G, B) of the scene against the profile are followed slowly
//    (rate `adapt` of the profile) from the median ratio of the found markers' colours to their
//    references, bounded to [0.5, 2]; packed pixels are corrected channel by channel before the
//    table, the Y'CbCr table is rebuilt for the gains; the windows themselves never move towards
//    whatever colour they happen to take.
//
// Coordinates follow the continuous convention: pixel (i, j) covers [i, i+1) x [j, j+1), so the
// centre of the top-left pixel is (0.5, 0.5).
#pragma once

#include <array>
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
  // marker fully seen (partly hidden markers are still tracked, to keep their identity). A
  // marker more than half covered counts as hidden; the margin above 0.5 absorbs the error of
  // the seen fraction on blurred and compressed edges (chosen on the capture benchmark's
  // development takes: 0.55 reported 1 of 143 hidden markers, 0.6 none, at 0.1 point of found).
  double min_seen_fraction = 0.6;
  int max_markers_per_colour = 4;  // a profile with more markers of one colour is refused
  // Degrees by which every hue window is widened when pixels of planar Y'CbCr frames (I420,
  // YV12, NV12, NV21: 4:2:0 chroma) are classified (a pixel within two widened windows goes to
  // the nearer one, in units of each window's half-width); packed RGB keeps the windows. Through
  // 4:2:0 chroma and MJPG the hue of a small disc spreads by +-10 degrees (chosen on the capture
  // benchmark's development takes: 4 found 99.37 % of the markers through MJPG; 0 lost the
  // elbows, hues 10 degrees apart in windows of +-4).
  double hue_margin = 4;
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
  // `frames`: frame intervals since the previous frame given (1 = the next frame; n + 1 after
  // n dropped frames, as the timestamps say), so that the markers are expected that far along
  // their motion. Throws mimic::Error when it is below 1 or not finite.
  const std::vector<MarkerResult>& detect(const ImageView& image, double frames = 1);

  // Marker k's window as it applies to the camera's pixels now (value scaled by the lighting).
  HsvRange current_range(std::size_t k) const;
  // The lighting against the profile's: gains of R, G and B (1 = as when the profile was made).
  std::array<double, 3> lighting() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Frame intervals between two frames from their timestamps (nanoseconds) and the frame duration:
// 1 for consecutive frames, n + 1 after n dropped ones (rounded: timestamps jitter), at most 30.
// 1 when a timestamp or the duration is unknown (negative) or time did not move forward.
double frames_between(std::int64_t previous_ns, std::int64_t now_ns, std::int64_t frame_ns);

// Draws a cross and a circle at every visible marker, in place, in the frame's own format.
void draw_markers(const ImageView& image, const std::vector<MarkerResult>& results);

}  // namespace mimic
