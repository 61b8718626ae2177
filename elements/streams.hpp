// What flows between mimic's elements: caps, buffer payloads and metadata. One place, so every
// element agrees (see docs/formats.md, "Streams").
//
//   application/x-mimic-markers   one Frame per buffer; payload = per marker, dims coordinates then
//                                 confidence, float64 native-endian; a missing marker has NaN
//                                 coordinates and confidence 0. PTS = frame time.
//   application/x-mimic-sequence  one Sequence per buffer; payload = X_i column-major (frame after
//                                 frame), dims*l*q float64. PTS = first frame, duration = span.
//   caps fields: markers=(string)"a,b,..." bones=(string)"a-b,..." dims=(int)2|3
//                framerate=(fraction) (markers), frames=(int)q (sequence)
//
// Metadata (GstCustomMeta, survives videoconvert, videoscale, queue and tee):
//   MimicMarkersMeta  markers found by markertrack, in pixels of the buffer's video frame
//   MimicTruthMeta    ground truth from humanoidsrc, same form
//   MimicLabelMeta    the behaviour label of a buffer (any stream)
//   MimicClassificationMeta  what a classifier (ipca) decided about a sequence buffer: fields
//                     label (string, the nearest class), distance (double, to that class),
//                     margin (double, to the runner-up), unknown (boolean, rejected as no known
//                     class), learned (boolean, the classifier learned the sequence as that class:
//                     ipca's self-training gate passed). The label meta stays the ground truth;
//                     this is the decision (what lda-synth answers in imitate mode, and what it
//                     learns from with learn-from=classification|both).
//   MimicNormaliseMeta  how seqbuffer normalised a sequence buffer (core NormaliseTransform):
//                     fields scale (double) and origin (bytes: dims x q float64, column-major;
//                     absent: no translation). Frame j's coordinates were (x - origin_j) / scale;
//                     lda-synth undoes it to learn and play in the stream's coordinates.
#pragma once

#include <gst/gst.h>

#include <optional>
#include <string>
#include <string_view>

#include "core/markers.hpp"
#include "core/resample.hpp"

// Caps strings: every pad template and caps event of the elements uses these (one place).
#define MIMIC_MARKERS_CAPS "application/x-mimic-markers"
#define MIMIC_SEQUENCE_CAPS "application/x-mimic-sequence"
#define MIMIC_CSV_CAPS "text/x-csv"
// What markerparse reads: marker CSV text (typefinding may call it text/csv).
#define MIMIC_CSV_INPUT_CAPS MIMIC_CSV_CAPS "; text/csv"
// A marker stream, or video whose buffers carry marker metadata (seqbuffer, markerenc).
#define MIMIC_MARKERS_OR_VIDEO_CAPS MIMIC_MARKERS_CAPS "; video/x-raw(ANY)"
// What a robot can play (servosink): marker frames or sequences, in 2 or 3 dimensions.
#define MIMIC_ROBOT_CAPS                                       \
  MIMIC_MARKERS_CAPS ", dims=(int)[2,3]; " MIMIC_SEQUENCE_CAPS \
                     ", dims=(int)[2,3], "                     \
                     "frames=(int)[1,2147483647]"
// Raw formats markertrack reads in place (the RGB family and the 4:2:0 YUV layouts).
#define MIMIC_TRACK_VIDEO_CAPS                                                      \
  "video/x-raw, format = (string) { RGB, BGR, RGBx, BGRx, xRGB, xBGR, RGBA, BGRA, " \
  "ARGB, ABGR, I420, YV12, NV12, NV21 }, width = (int) [ 1, max ], "                \
  "height = (int) [ 1, max ], framerate = (fraction) [ 0/1, max ]"
// Video behaviouroverlay draws on in place (OpenCV BGR, with or without a fourth byte).
#define MIMIC_OVERLAY_VIDEO_CAPS "video/x-raw, format = (string) { BGR, BGRx, BGRA }"
// Raw video the drawing elements (humanoidsrc, skeletonrender; elements/stream_video.hpp) write,
// with framerates from FPS_MIN up to 1000/1.
#define MIMIC_DRAW_VIDEO_CAPS(FPS_MIN)                                                          \
  "video/x-raw, format = (string) { BGR, RGB, BGRx, RGBx, xRGB, xBGR, BGRA, RGBA, I420, YV12, " \
  "NV12, GRAY8 }, width = (int) [ 16, 8192 ], height = (int) [ 16, 8192 ], "                    \
  "framerate = (fraction) [ " FPS_MIN ", 1000/1 ], pixel-aspect-ratio = (fraction) 1/1"

namespace mimic::gst {

inline constexpr const char* kMarkersCapsName = MIMIC_MARKERS_CAPS;
inline constexpr const char* kSequenceCapsName = MIMIC_SEQUENCE_CAPS;
inline constexpr const char* kCsvCapsName = MIMIC_CSV_CAPS;
inline constexpr const char* kMarkersMeta = "MimicMarkersMeta";
inline constexpr const char* kTruthMeta = "MimicTruthMeta";
inline constexpr const char* kLabelMeta = "MimicLabelMeta";
inline constexpr const char* kClassificationMeta = "MimicClassificationMeta";
inline constexpr const char* kNormaliseMeta = "MimicNormaliseMeta";

// Registers the custom metas; idempotent and thread-safe. plugin_init calls it.
void register_metas();

// Caps. layout_from_caps returns nullopt when fields are absent or invalid (error says why).
GstCaps* markers_caps(const Layout& layout, int fps_n, int fps_d);
GstCaps* sequence_caps(const Layout& layout, int frames);
std::optional<Layout> layout_from_caps(const GstCaps* caps, std::string* error = nullptr);
// How the sequences were prepared (seqbuffer's): sequence caps with the fields normalise,
// root-marker, root-reference and scale-markers beside frames (core/preparation.hpp's
// seqbuffer_properties; marker fields only when the normalisation uses them), so that ipca
// records the stream's preparation in its model and refuses a stream prepared otherwise.
GstCaps* sequence_caps(const Layout& layout, const PrepareConfig& preparation);
// The preparation of sequence caps (the gap limits are the defaults': they do not change the
// sequences), nullopt when the caps do not say (no normalise field). Throws mimic::Error when
// the fields are invalid for the layout.
std::optional<PrepareConfig> preparation_from_caps(const GstCaps* caps, const Layout& layout);

// Payloads.
GstBuffer* frame_to_buffer(const Layout& layout, const Frame& frame);
// False when the buffer's size does not match the layout.
bool buffer_to_frame(GstBuffer* buf, const Layout& layout, Frame& frame);
GstBuffer* sequence_to_buffer(const Sequence& seq);
// A text/x-csv buffer of `text` (markerenc, decisionenc): PTS and duration as given, offsets in
// bytes from `offset` (advanced past it), flagged HEADER for a header.
GstBuffer* text_buffer(std::string_view text, GstClockTime pts, GstClockTime duration,
                       guint64& offset, bool header);
bool buffer_to_sequence(GstBuffer* buf, const Layout& layout, int frames, Sequence& seq);

// Marker metadata on video buffers. Coordinates are in pixels of a width x height frame; videoscale
// rescales them through the meta's transform function.
void add_markers_meta(GstBuffer* buf, const char* meta_name, const Layout& layout,
                      const Frame& frame, int width, int height);
bool get_markers_meta(GstBuffer* buf, const char* meta_name, Layout& layout, Frame& frame,
                      int* width = nullptr, int* height = nullptr);

void set_label_meta(GstBuffer* buf, std::string_view label);
std::optional<std::string> get_label_meta(GstBuffer* buf);

// MimicClassificationMeta (see above). set_ replaces an existing one; get_ returns nullopt when the
// buffer has none or its label field is missing.
struct Classification {
  std::string label;
  double distance = 0.0;
  double margin = 0.0;
  bool unknown = false;
  bool learned = false;  // absent in the meta: false
};
void set_classification_meta(GstBuffer* buf, const Classification& c);
std::optional<Classification> get_classification_meta(GstBuffer* buf);

// MimicNormaliseMeta (see above). set_ adds nothing for an identity transform; get_ returns nullopt
// when the buffer has none, and throws mimic::Error when its fields are malformed.
void set_normalise_meta(GstBuffer* buf, const NormaliseTransform& t);
std::optional<NormaliseTransform> get_normalise_meta(GstBuffer* buf);

}  // namespace mimic::gst
