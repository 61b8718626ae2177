// The built-in performer: a humanoid figure with KHR-1-like proportions wearing the paper's 11
// coloured markers, performing the behaviours M1..M6 and their combinations, rendered with OpenCV
// (imgproc only) to a BGR cv::Mat together with the ground truth of every marker.
//
// Conventions (also in docs/formats.md, "Streams"):
// - The figure FACES THE CAMERA: the performer's right side is at SMALLER image x.
// - Marker coordinates are continuous pixel coordinates: pixel (i, j) covers [i, i+1) x [j, j+1),
//   so the centre of the top-left pixel is (0.5, 0.5). A tracker computing the centroid over pixel
//   indices must add 0.5 to compare with the truth. A disc is drawn anti-aliased with 4 fractional
//   bits (cv::circle shift = 4), so the truth is the drawn centre, a multiple of 1/16 pixel.
// - A marker is visible when at least half of its disc is seen (not covered by a body part drawn in
//   front of it or by the occluder, and inside the image); its confidence is the seen fraction of
//   the disc (1 when fully seen). A marker not visible has NaN coordinates, like any missing
//   marker.
// - Behaviours: M1 raise right hand, M2 left hand, M3 both hands, M4 raise right leg, M5 left leg,
//   M6 both legs, each from the flat standing pose; combinations are written "M2+M5". One
//   performance = rest -> raise -> hold -> lower -> rest (4 s at speed 1). Frames between
//   performances are labelled "rest".
// - Everything is deterministic for a seed.
#pragma once

#include <array>
#include <cstdint>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/markers.hpp"

namespace mimic::humanoid {

// One marker of the layout and its colour. The hues are 11 steps of 360/11 degrees apart at full
// saturation and value, assigned with a stride of 4 so markers joined by a bone differ by ~130
// degrees. `hue` is OpenCV's 8-bit hue (0..179) of `bgr`.
struct MarkerSpec {
  std::string_view name;
  std::array<std::uint8_t, 3> bgr;
  int hue;
};

inline constexpr std::size_t kMarkerCount = 11;

// The single source of the default marker colours (markertrack's default profile uses it too).
inline constexpr std::array<MarkerSpec, kMarkerCount> kMarkers = {{
    {"head", {0, 0, 255}, 0},        // red
    {"neck", {46, 255, 0}, 65},      // green
    {"r_elbow", {255, 0, 93}, 131},  // violet-blue
    {"r_hand", {0, 139, 255}, 16},   // orange
    {"l_elbow", {185, 255, 0}, 82},  // spring green
    {"l_hand", {255, 0, 232}, 147},  // purple
    {"waist", {0, 255, 232}, 33},    // yellow
    {"r_knee", {255, 185, 0}, 98},   // sky blue
    {"r_foot", {139, 0, 255}, 164},  // rose
    {"l_knee", {0, 255, 93}, 49},    // chartreuse
    {"l_foot", {255, 46, 0}, 115},   // blue
}};

enum MarkerId : std::size_t {
  kHead = 0,
  kNeck,
  kRElbow,
  kRHand,
  kLElbow,
  kLHand,
  kWaist,
  kRKnee,
  kRFoot,
  kLKnee,
  kLFoot
};

// The 11 markers in the order above, dims 2, bones head-neck, neck-r_elbow, r_elbow-r_hand,
// neck-l_elbow, l_elbow-l_hand, neck-waist, waist-r_knee, r_knee-r_foot, waist-l_knee,
// l_knee-l_foot.
const Layout& layout();

// Limbs a behaviour moves (bit mask).
enum Limb : unsigned { kRightArm = 1, kLeftArm = 2, kRightLeg = 4, kLeftLeg = 8 };

inline constexpr std::array<std::string_view, 6> kBehaviours = {"M1", "M2", "M3", "M4", "M5", "M6"};

// "M1".."M6" or a combination "M2+M5": the limbs moved. Throws mimic::Error naming the bad part.
unsigned parse_behaviour(std::string_view label);
// "M1,M2+M5,M6": the labels in order (spaces around items ignored). Throws mimic::Error naming
// the bad item (1-based) on an empty list or an invalid label.
std::vector<std::string> parse_behaviour_list(std::string_view list);
// The nine arm-and-leg combinations M1+M4, M1+M5, M1+M6, M2+M4, ..., M3+M6.
std::vector<std::string> arm_leg_combinations();

// Body geometry in pixels (image coordinates, y down). `standard` gives KHR-1-like proportions
// (big head, short limbs, wide shoulders): figure height 0.8 * min(height, 0.75 * width),
// standing centred with the feet at 93% of the image height.
struct Body {
  double cx = 0, ground_y = 0;  // centre line x, sole y
  double height = 0;            // standing height (sole to top of head)
  double head_radius = 0;
  double neck_y = 0;  // shoulder line height above the ground (fraction of height)
  double waist_y = 0;
  double hip_y = 0;
  double shoulder_half = 0, hip_half = 0;                  // half widths (fraction of height)
  double upper_arm = 0, forearm = 0, thigh = 0, shin = 0;  // fractions of height
  double marker_radius = 0;                                // pixels

  static Body standard(int width, int height);
  // A copy whose proportions, scale and position vary by up to +-variation (relative) each; the
  // marker radius is kept.
  Body varied(double variation, cv::RNG& rng) const;
};

// Raise of each limb: 0 = flat standing, 1 = full raise at amplitude 1 (arm lifted sideways to
// 150 degrees from hanging, elbow bent 20 degrees; leg lifted forwards 80 degrees at the hip, shin
// kept vertical, seen foreshortened). Values up to 1.2 are accepted.
struct Pose {
  std::array<double, 4> raise{};  // right arm, left arm, right leg, left leg
};

// Joint positions in continuous pixel coordinates.
struct Skeleton {
  std::array<cv::Point2d, kMarkerCount> markers;
  cv::Point2d r_shoulder, l_shoulder, r_hip, l_hip, head_centre;
};
Skeleton pose_skeleton(const Body& body, const Pose& pose);

// How the scene is rendered.
struct SceneOptions {
  int width = 640;
  int height = 480;
  double noise = 0.0;  // sigma of additive Gaussian camera noise, 8-bit levels
  double blur = 0.0;   // sigma of a Gaussian blur in pixels (0 = none), applied before the noise
  int clutter = 0;     // number of stray blobs in marker colours in the background
  std::uint64_t seed = 0;
};

// An occluder: a neutral dark-grey rectangle in front of the figure.
using Occluder = std::optional<cv::Rect2d>;

class Renderer {
 public:
  explicit Renderer(SceneOptions options);
  const SceneOptions& options() const { return opt_; }
  // Changes the camera (noise and blur) between frames; the scene stays as it is.
  void set_camera(double noise, double blur);
  // Draws the scene into `out` (reallocated to height x width CV_8UC3, BGR) and returns the truth
  // (layout order; visibility as described at the top). `frame_index` seeds the camera noise, so
  // a frame is reproducible on its own.
  Frame render(const Body& body, const Pose& pose, const Occluder& occluder,
               std::uint64_t frame_index, cv::Mat& out);

 private:
  SceneOptions opt_;
  cv::Mat background_;
  cv::Mat noise_bank_;  // see render()
  double noise_bank_sigma_ = 0.0;
};

// Where the performer's variation goes between performances of a behaviour.
enum class VariationModel {
  // Amplitude, speed and the body (proportions, size, position in the image): every behaviour
  // varies by about the same amount in pixels, whatever it moves (the default).
  body,
  // Amplitude and speed only, on the fixed base body: a behaviour varies in proportion to its own
  // motion (a small leg raise varies little, a large arm raise a lot).
  motion,
};
std::string_view to_string(VariationModel);
// "body" or "motion"; throws mimic::Error naming the accepted values.
VariationModel parse_variation_model(std::string_view s);

// The schedule of performances.
struct PerformerOptions {
  std::vector<std::string> behaviours{"M1", "M2", "M3", "M4", "M5", "M6"};
  bool random_order = false;  // shuffle the list anew for every repetition
  bool combinations = false;  // append arm_leg_combinations() to the list
  int repetitions = 1;        // rounds through the list; 0 = forever
  double variation = 0.1;     // relative spread of amplitude, speed and body per performance
  VariationModel variation_model = VariationModel::body;  // what the spread applies to
  int rest_frames = 15;                                   // "rest" frames before every performance
  double fps = 30.0;
  double duration = 4.0;   // seconds of one performance at speed 1
  double occlusion = 0.0;  // probability that an occluder crosses the figure in a performance
  std::uint64_t seed = 0;
};

// What the performer does at one frame.
struct PerformerState {
  std::string label;  // the behaviour being performed, or "rest"
  Body body;
  Pose pose;
  Occluder occluder;
  std::uint64_t frame = 0;        // index from the start
  std::uint64_t performance = 0;  // index of the performance (the coming one during rest)
  double amplitude = 1.0, speed = 1.0;
};

// Generates the frames one after another. Throws mimic::Error on invalid options.
class Performer {
 public:
  Performer(PerformerOptions options, const Body& base);
  // The next frame's state; nullopt once every repetition is done.
  std::optional<PerformerState> next();
  // Frames of one performance at the given speed.
  int performance_frames(double speed) const;

 private:
  void plan_next_performance();

  PerformerOptions opt_;
  Body base_;
  cv::RNG rng_;
  std::vector<std::string> round_;
  std::size_t in_round_ = 0;
  int round_no_ = 0;
  std::uint64_t frame_ = 0, performance_ = 0;
  bool have_plan_ = false, done_ = false;
  // Current plan.
  std::string label_;
  unsigned limbs_ = 0;
  double amplitude_ = 1, speed_ = 1;
  Body body_;
  int rest_left_ = 0, perf_frames_ = 0, perf_pos_ = 0;
  bool occluded_ = false;
  double occ_x0_ = 0, occ_x1_ = 0, occ_w_ = 0;
};

// Raise profile of a performance at phase u in [0, 1]: rest 10%, raise 30%, hold 20%, lower 30%,
// rest 10%, smooth (cosine) ramps.
double raise_profile(double u);

}  // namespace mimic::humanoid
