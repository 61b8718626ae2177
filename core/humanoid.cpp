#include "core/humanoid.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <opencv2/imgproc.hpp>

#include "base/error.hpp"

namespace mimic::humanoid {

namespace {

constexpr double kDeg = std::numbers::pi / 180.0;
constexpr int kShift = 4;  // fractional bits of every drawn coordinate
constexpr double kOne = 1 << kShift;

// Id map values.
constexpr std::uint8_t kIdBackground = 0;
constexpr std::uint8_t kIdBody = 20;
constexpr std::uint8_t kIdOccluder = 255;
std::uint8_t marker_id(std::size_t k) { return std::uint8_t(1 + k); }

// Continuous coordinates -> OpenCV fixed point (pixel centres at integers).
cv::Point fixed(cv::Point2d p) {
  return {int(std::lround((p.x - 0.5) * kOne)), int(std::lround((p.y - 0.5) * kOne))};
}
// The continuous coordinates a fixed-point position stands for.
cv::Point2d unfixed(cv::Point p) { return {p.x / kOne + 0.5, p.y / kOne + 0.5}; }

std::string trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t')) s.remove_suffix(1);
  return std::string(s);
}

const cv::Scalar kSilver(185, 183, 180);
const cv::Scalar kDarkGrey(80, 80, 84);
const cv::Scalar kTorsoGrey(150, 150, 156);
const cv::Scalar kOccluderGrey(60, 62, 64);

}  // namespace

const Layout& layout() {
  static const Layout l = [] {
    std::vector<std::string> names;
    for (const auto& m : kMarkers) names.emplace_back(m.name);
    return Layout(names, 2,
                  {{kHead, kNeck},
                   {kNeck, kRElbow},
                   {kRElbow, kRHand},
                   {kNeck, kLElbow},
                   {kLElbow, kLHand},
                   {kNeck, kWaist},
                   {kWaist, kRKnee},
                   {kRKnee, kRFoot},
                   {kWaist, kLKnee},
                   {kLKnee, kLFoot}});
  }();
  return l;
}

unsigned parse_behaviour(std::string_view label) {
  static constexpr unsigned kLimbs[6] = {kRightArm, kLeftArm, kRightArm | kLeftArm,
                                         kRightLeg, kLeftLeg, kRightLeg | kLeftLeg};
  if (label.empty()) throw Error("empty behaviour label (expected M1..M6 or a combination M2+M5)");
  unsigned mask = 0;
  std::size_t pos = 0;
  while (true) {
    const std::size_t plus = label.find('+', pos);
    const std::string_view part =
        label.substr(pos, plus == std::string_view::npos ? std::string_view::npos : plus - pos);
    if (part.size() != 2 || part[0] != 'M' || part[1] < '1' || part[1] > '6')
      throw Error("invalid behaviour '" + std::string(part) + "' in '" + std::string(label) +
                  "' (expected M1..M6, combined with '+')");
    mask |= kLimbs[part[1] - '1'];
    if (plus == std::string_view::npos) break;
    pos = plus + 1;
  }
  return mask;
}

std::vector<std::string> parse_behaviour_list(std::string_view list) {
  std::vector<std::string> out;
  std::size_t pos = 0, item = 1;
  if (trim(list).empty()) throw Error("empty behaviour list (expected e.g. M1,M2,M2+M5)");
  while (true) {
    const std::size_t comma = list.find(',', pos);
    std::string part = trim(
        list.substr(pos, comma == std::string_view::npos ? std::string_view::npos : comma - pos));
    try {
      parse_behaviour(part);
    } catch (const Error& e) {
      throw Error("behaviour list item " + std::to_string(item) + ": " + e.what());
    }
    out.push_back(std::move(part));
    if (comma == std::string_view::npos) break;
    pos = comma + 1;
    ++item;
  }
  return out;
}

std::vector<std::string> arm_leg_combinations() {
  std::vector<std::string> out;
  for (const char* arm : {"M1", "M2", "M3"})
    for (const char* leg : {"M4", "M5", "M6"}) out.push_back(std::string(arm) + "+" + leg);
  return out;
}

Body Body::standard(int width, int height) {
  Body b;
  b.height = 0.8 * std::min(double(height), 0.75 * width);
  b.cx = 0.5 * width;
  b.ground_y = 0.5 * height + 0.5 * b.height + 0.03 * height;
  b.head_radius = 0.1;
  b.neck_y = 0.78;
  b.waist_y = 0.52;
  b.hip_y = 0.44;
  b.shoulder_half = 0.15;
  b.hip_half = 0.065;
  b.upper_arm = 0.16;
  b.forearm = 0.16;
  b.thigh = 0.2;
  b.shin = 0.2;
  b.marker_radius = std::max(2.0, b.height / 64.0);
  return b;
}

Body Body::varied(double v, cv::RNG& rng) const {
  Body b = *this;
  auto f = [&](double spread) { return 1.0 + spread * rng.uniform(-1.0, 1.0); };
  b.height *= f(0.25 * v);
  b.cx += 0.1 * height * v * rng.uniform(-1.0, 1.0);
  b.head_radius *= f(0.5 * v);
  b.shoulder_half *= f(0.5 * v);
  b.hip_half *= f(0.5 * v);
  b.upper_arm *= f(0.5 * v);
  b.forearm *= f(0.5 * v);
  const double leg = f(0.3 * v);  // keep the legs matched so the hips stay level
  b.thigh *= leg;
  b.shin *= leg;
  b.hip_y = b.thigh + b.shin + 0.04;
  b.waist_y = b.hip_y + 0.08;
  b.neck_y = std::max(b.waist_y + 0.15, 1.0 - 2.0 * b.head_radius - 0.02);
  return b;
}

Skeleton pose_skeleton(const Body& b, const Pose& pose) {
  Skeleton s;
  const double H = b.height, G = b.ground_y;
  auto raise = [&](int i) { return std::clamp(pose.raise[std::size_t(i)], 0.0, 1.2); };
  s.r_shoulder = {b.cx - b.shoulder_half * H, G - b.neck_y * H};
  s.l_shoulder = {b.cx + b.shoulder_half * H, G - b.neck_y * H};
  s.r_hip = {b.cx - b.hip_half * H, G - b.hip_y * H};
  s.l_hip = {b.cx + b.hip_half * H, G - b.hip_y * H};
  s.head_centre = {b.cx, G - (1.0 - b.head_radius) * H};
  s.markers[kHead] = s.head_centre;
  s.markers[kNeck] = {b.cx, G - b.neck_y * H};
  s.markers[kWaist] = {b.cx, G - b.waist_y * H};
  // Arms: lifted sideways in the image plane. side = -1 for the right arm (smaller x).
  auto arm = [&](cv::Point2d shoulder, double r, double side, std::size_t elbow, std::size_t hand) {
    const double theta = (6.0 + r * (150.0 - 6.0)) * kDeg;
    const double phi = theta + 20.0 * r * kDeg;
    s.markers[elbow] =
        shoulder + b.upper_arm * H * cv::Point2d(side * std::sin(theta), std::cos(theta));
    s.markers[hand] =
        s.markers[elbow] + b.forearm * H * cv::Point2d(side * std::sin(phi), std::cos(phi));
  };
  arm(s.r_shoulder, raise(0), -1.0, kRElbow, kRHand);
  arm(s.l_shoulder, raise(1), +1.0, kLElbow, kLHand);
  // Legs: lifted forwards (towards the camera), seen foreshortened, shin kept vertical, a little
  // outwards.
  auto leg = [&](cv::Point2d hip, double r, double side, std::size_t knee, std::size_t foot) {
    const double alpha = 80.0 * r * kDeg, beta = 8.0 * r * kDeg;
    s.markers[knee] =
        hip + b.thigh * H * cv::Point2d(side * std::sin(beta), std::cos(alpha) * std::cos(beta));
    s.markers[foot] = s.markers[knee] + b.shin * H * cv::Point2d(side * 0.5 * std::sin(beta), 1.0);
  };
  leg(s.r_hip, raise(2), -1.0, kRKnee, kRFoot);
  leg(s.l_hip, raise(3), +1.0, kLKnee, kLFoot);
  return s;
}

double raise_profile(double u) {
  u = std::clamp(u, 0.0, 1.0);
  auto ease = [](double t) { return 0.5 - 0.5 * std::cos(std::numbers::pi * t); };
  if (u < 0.1) return 0.0;
  if (u < 0.4) return ease((u - 0.1) / 0.3);
  if (u < 0.6) return 1.0;
  if (u < 0.9) return ease((0.9 - u) / 0.3);
  return 0.0;
}

// ---------------------------------------------------------------------------------------------
// Rendering

Renderer::Renderer(SceneOptions options) : opt_(options) {
  if (opt_.width < 16 || opt_.height < 16)
    throw Error("humanoid scene must be at least 16x16 pixels, got " + std::to_string(opt_.width) +
                "x" + std::to_string(opt_.height));
  if (!(opt_.noise >= 0) || !(opt_.blur >= 0) || opt_.clutter < 0)
    throw Error("humanoid scene: noise, blur and clutter must be >= 0");
  const int W = opt_.width, H = opt_.height;
  background_.create(H, W, CV_8UC3);
  const Body std_body = Body::standard(W, H);
  const int floor_y = std::clamp(int(std_body.ground_y), 0, H);
  // Wall: a vertical gradient of warm grey; floor: darker.
  for (int y = 0; y < H; ++y) {
    const double t = double(y) / H;
    const cv::Vec3b wall(cv::saturate_cast<uchar>(196 - 40 * t),
                         cv::saturate_cast<uchar>(194 - 40 * t),
                         cv::saturate_cast<uchar>(190 - 40 * t));
    const cv::Vec3b floor(cv::saturate_cast<uchar>(112 - 20 * t),
                          cv::saturate_cast<uchar>(110 - 20 * t),
                          cv::saturate_cast<uchar>(104 - 20 * t));
    background_.row(y).setTo(y < floor_y ? wall : floor);
  }
  cv::RNG rng(opt_.seed * 0x9E3779B97F4A7C15ull + 0x5bd1e995ull);
  // A little unsaturated furniture, always there.
  for (int i = 0; i < 3; ++i) {
    const int w = rng.uniform(W / 12, W / 5), h = rng.uniform(H / 10, H / 3);
    const int x = rng.uniform(0, std::max(1, W - w)), y = std::max(0, floor_y - h);
    const int g = rng.uniform(120, 175);
    cv::rectangle(background_, cv::Rect(x, y, w, h), cv::Scalar(g, g, g + 4), cv::FILLED);
  }
  // Clutter: stray blobs in marker colours, behind the figure.
  for (int i = 0; i < opt_.clutter; ++i) {
    const auto& c = kMarkers[std::size_t(rng.uniform(0, int(kMarkerCount)))];
    const cv::Point centre(rng.uniform(0, W), rng.uniform(0, H));
    const double r = std_body.marker_radius;
    const cv::Size axes(int(rng.uniform(0.6, 2.5) * r), int(rng.uniform(0.6, 2.5) * r));
    cv::ellipse(background_, centre, axes, rng.uniform(0.0, 180.0), 0, 360,
                cv::Scalar(c.bgr[0], c.bgr[1], c.bgr[2]), cv::FILLED, cv::LINE_AA);
  }
}

void Renderer::set_camera(double noise, double blur) {
  if (!(noise >= 0) || !(blur >= 0)) throw Error("humanoid scene: noise and blur must be >= 0");
  opt_.noise = noise;
  opt_.blur = blur;
}

Frame Renderer::render(const Body& b, const Pose& pose, const Occluder& occluder,
                       std::uint64_t frame_index, cv::Mat& out) {
  const int W = opt_.width, H = opt_.height;
  background_.copyTo(out);
  cv::Mat ids(H, W, CV_8U, cv::Scalar(kIdBackground));
  const Skeleton s = pose_skeleton(b, pose);
  const double bh = b.height;

  auto line = [&](cv::Point2d a, cv::Point2d c, double thickness, const cv::Scalar& colour) {
    const int t = std::max(1, int(std::lround(thickness)));
    cv::line(out, fixed(a), fixed(c), colour, t, cv::LINE_AA, kShift);
    cv::line(ids, fixed(a), fixed(c), cv::Scalar(kIdBody), t, cv::LINE_8, kShift);
  };
  auto disc = [&](cv::Point2d c, double r, const cv::Scalar& colour, std::uint8_t id) {
    const int rr = std::max(1, int(std::lround(r * kOne)));
    cv::circle(out, fixed(c), rr, colour, cv::FILLED, cv::LINE_AA, kShift);
    cv::circle(ids, fixed(c), rr, cv::Scalar(id), cv::FILLED, cv::LINE_8, kShift);
  };
  auto poly = [&](std::vector<cv::Point2d> pts, const cv::Scalar& colour,
                  std::uint8_t id = kIdBody) {
    std::vector<cv::Point> p;
    for (auto& q : pts) p.push_back(fixed(q));
    cv::fillConvexPoly(out, p, colour, cv::LINE_AA, kShift);
    cv::fillConvexPoly(ids, p, cv::Scalar(id), cv::LINE_8, kShift);
  };
  auto marker = [&](std::size_t k) {
    const auto& c = kMarkers[k].bgr;
    disc(s.markers[k], b.marker_radius, cv::Scalar(c[0], c[1], c[2]), marker_id(k));
  };

  // Back to front: torso, head, legs, arms; each part's markers right after it.
  const double neck_h = b.neck_y * bh, hip_h = b.hip_y * bh;
  const cv::Point2d top_l(b.cx - 0.12 * bh, b.ground_y - neck_h - 0.01 * bh);
  const cv::Point2d top_r(b.cx + 0.12 * bh, b.ground_y - neck_h - 0.01 * bh);
  const cv::Point2d bot_l(b.cx - 0.1 * bh, b.ground_y - hip_h + 0.02 * bh);
  const cv::Point2d bot_r(b.cx + 0.1 * bh, b.ground_y - hip_h + 0.02 * bh);
  poly({top_l, top_r, bot_r, bot_l}, kTorsoGrey);
  line(s.r_shoulder, s.l_shoulder, 0.07 * bh, kSilver);
  marker(kNeck);
  marker(kWaist);
  // Head: a silver disc with a dark visor.
  disc(s.head_centre, b.head_radius * bh, kSilver, kIdBody);
  const double hr = b.head_radius * bh;
  poly({s.head_centre + cv::Point2d(-0.75 * hr, -0.55 * hr),
        s.head_centre + cv::Point2d(0.75 * hr, -0.55 * hr),
        s.head_centre + cv::Point2d(0.75 * hr, -0.05 * hr),
        s.head_centre + cv::Point2d(-0.75 * hr, -0.05 * hr)},
       kDarkGrey);
  marker(kHead);
  auto draw_leg = [&](cv::Point2d hip, std::size_t knee, std::size_t foot) {
    line(hip, s.markers[knee], 0.075 * bh, kSilver);
    line(s.markers[knee], s.markers[foot], 0.07 * bh, kSilver);
    const cv::Point2d a = s.markers[foot];
    poly({a + cv::Point2d(-0.05 * bh, 0.0), a + cv::Point2d(0.05 * bh, 0.0),
          a + cv::Point2d(0.055 * bh, 0.04 * bh), a + cv::Point2d(-0.055 * bh, 0.04 * bh)},
         kDarkGrey);
    disc(hip, 0.045 * bh, kDarkGrey, kIdBody);
    marker(knee);
    marker(foot);
  };
  draw_leg(s.r_hip, kRKnee, kRFoot);
  draw_leg(s.l_hip, kLKnee, kLFoot);
  auto draw_arm = [&](cv::Point2d shoulder, std::size_t elbow, std::size_t hand) {
    line(shoulder, s.markers[elbow], 0.055 * bh, kSilver);
    disc(shoulder, 0.04 * bh, kDarkGrey, kIdBody);
    line(s.markers[elbow], s.markers[hand], 0.05 * bh, kSilver);
    marker(elbow);
    marker(hand);
  };
  draw_arm(s.r_shoulder, kRElbow, kRHand);
  draw_arm(s.l_shoulder, kLElbow, kLHand);

  if (occluder) {
    const cv::Rect2d& r = *occluder;
    poly({{r.x, r.y}, {r.x + r.width, r.y}, {r.x + r.width, r.y + r.height}, {r.x, r.y + r.height}},
         kOccluderGrey, kIdOccluder);
  }

  // Truth: the drawn centres and the seen fraction of every disc.
  Frame truth(kMarkerCount);
  const int rr = std::max(1, int(std::lround(b.marker_radius * kOne)));
  for (std::size_t k = 0; k < kMarkerCount; ++k) {
    const cv::Point p = fixed(s.markers[k]);
    const int x0 = (p.x >> kShift) - int(b.marker_radius) - 3;
    const int y0 = (p.y >> kShift) - int(b.marker_radius) - 3;
    const int n = 2 * int(b.marker_radius) + 7;
    cv::Mat scratch(n, n, CV_8U, cv::Scalar(0));
    const cv::Point local(p.x - x0 * int(kOne), p.y - y0 * int(kOne));
    cv::circle(scratch, local, rr, cv::Scalar(1), cv::FILLED, cv::LINE_8, kShift);
    const int expected = cv::countNonZero(scratch);
    const cv::Rect box = cv::Rect(x0, y0, n, n) & cv::Rect(0, 0, W, H);
    int seen = 0;
    if (box.area() > 0) {
      cv::Mat eq;
      cv::compare(ids(box), cv::Scalar(marker_id(k)), eq, cv::CMP_EQ);
      seen = cv::countNonZero(eq);
    }
    const double fraction = expected > 0 ? std::min(1.0, double(seen) / expected) : 0.0;
    if (fraction >= 0.5) {
      const cv::Point2d c = unfixed(p);
      truth.markers[k] = Marker::at(c.x, c.y, kNaN, fraction);
    }
  }

  // Camera: blur, then noise (seeded by the frame index so every frame is reproducible alone).
  if (opt_.blur > 0) cv::GaussianBlur(out, out, cv::Size(0, 0), opt_.blur);
  if (opt_.noise > 0) {
    // A bank of i.i.d. N(0, noise) values, 1.5 frames long, made once per sigma; each frame adds
    // the frame-long slice starting at an offset drawn from (seed, frame index). Every frame's
    // noise is i.i.d. Gaussian over its pixels at a fraction of the cost of drawing it afresh.
    const int frame_px = W * H;
    if (noise_bank_.empty() || noise_bank_sigma_ != opt_.noise) {
      noise_bank_.create(1, frame_px + frame_px / 2, CV_16SC3);
      cv::RNG bank_rng((opt_.seed + 1) * 0x2545F4914F6CDD1Dull);
      bank_rng.fill(noise_bank_, cv::RNG::NORMAL, cv::Scalar::all(0), cv::Scalar::all(opt_.noise));
      noise_bank_sigma_ = opt_.noise;
    }
    cv::RNG rng((opt_.seed + 1) * 0x9E3779B97F4A7C15ull ^ (frame_index * 0xD1B54A32D192ED03ull));
    const int offset = rng.uniform(0, frame_px / 2 + 1);
    const cv::Mat slice = noise_bank_.colRange(offset, offset + frame_px).reshape(3, H);
    cv::add(out, slice, out, cv::noArray(), CV_8UC3);
  }
  return truth;
}

// ---------------------------------------------------------------------------------------------
// Performer

std::string_view to_string(VariationModel m) {
  return m == VariationModel::motion ? "motion" : "body";
}

VariationModel parse_variation_model(std::string_view s) {
  if (s == "body") return VariationModel::body;
  if (s == "motion") return VariationModel::motion;
  throw Error("humanoid performer: variation model '" + std::string(s) +
              "' is not one of body, motion");
}

Performer::Performer(PerformerOptions options, const Body& base)
    : opt_(std::move(options)), base_(base), rng_(opt_.seed * 0xD1B54A32D192ED03ull + 1) {
  if (opt_.behaviours.empty() && !opt_.combinations)
    throw Error("humanoid performer: no behaviours to perform");
  for (const auto& b : opt_.behaviours) parse_behaviour(b);
  if (opt_.repetitions < 0) throw Error("humanoid performer: repetitions must be >= 0");
  if (!(opt_.variation >= 0 && opt_.variation <= 0.5))
    throw Error("humanoid performer: variation must be in [0, 0.5]");
  if (opt_.rest_frames < 0) throw Error("humanoid performer: rest-frames must be >= 0");
  if (!(opt_.fps > 0) || !(opt_.duration > 0))
    throw Error("humanoid performer: fps and duration must be > 0");
  if (!(opt_.occlusion >= 0 && opt_.occlusion <= 1))
    throw Error("humanoid performer: occlusion must be in [0, 1]");
}

int Performer::performance_frames(double speed) const {
  return std::max(8, int(std::lround(opt_.duration * opt_.fps / speed)));
}

void Performer::plan_next_performance() {
  if (in_round_ >= round_.size()) {
    if (!round_.empty()) ++round_no_;
    if (opt_.repetitions > 0 && round_no_ >= opt_.repetitions) {
      done_ = true;
      return;
    }
    round_ = opt_.behaviours;
    if (opt_.combinations)
      for (auto& c : arm_leg_combinations()) round_.push_back(c);
    if (opt_.random_order)
      for (std::size_t i = round_.size(); i > 1; --i)
        std::swap(round_[i - 1], round_[std::size_t(rng_.uniform(0, int(i)))]);
    in_round_ = 0;
  }
  label_ = round_[in_round_++];
  limbs_ = parse_behaviour(label_);
  const double v = opt_.variation;
  // Always draw the same random values per performance, so changing one option (say occlusion)
  // leaves the rest of the stream as it was.
  amplitude_ = std::clamp(1.0 + v * rng_.uniform(-1.0, 1.0), 0.3, 1.2);
  speed_ = std::clamp(1.0 + v * rng_.uniform(-1.0, 1.0), 0.25, 4.0);
  body_ = base_.varied(v, rng_);  // drawn in both models so that the streams stay aligned
  if (opt_.variation_model == VariationModel::motion) body_ = base_;
  const double occ_draw = rng_.uniform(0.0, 1.0);
  const double occ_dir = rng_.uniform(0.0, 1.0) < 0.5 ? -1.0 : 1.0;
  occluded_ = occ_draw < opt_.occlusion;
  occ_w_ = 0.14 * body_.height;
  occ_x0_ = body_.cx - occ_dir * 0.6 * body_.height;
  occ_x1_ = body_.cx + occ_dir * 0.6 * body_.height;
  perf_frames_ = performance_frames(speed_);
  perf_pos_ = 0;
  rest_left_ = opt_.rest_frames;
  have_plan_ = true;
}

std::optional<PerformerState> Performer::next() {
  if (done_) return std::nullopt;
  if (!have_plan_) {
    plan_next_performance();
    if (done_) return std::nullopt;
  }
  PerformerState st;
  st.frame = frame_++;
  st.performance = performance_;
  st.body = body_;
  st.amplitude = amplitude_;
  st.speed = speed_;
  if (rest_left_ > 0) {
    --rest_left_;
    st.label = "rest";
    return st;
  }
  st.label = label_;
  const double u = perf_frames_ > 1 ? double(perf_pos_) / (perf_frames_ - 1) : 0.0;
  const double r = amplitude_ * raise_profile(u);
  const unsigned bits[4] = {kRightArm, kLeftArm, kRightLeg, kLeftLeg};
  for (std::size_t i = 0; i < 4; ++i) st.pose.raise[i] = (limbs_ & bits[i]) ? r : 0.0;
  if (occluded_) {
    const double x = occ_x0_ + (occ_x1_ - occ_x0_) * u - 0.5 * occ_w_;
    const double top = body_.ground_y - 0.95 * body_.height;
    st.occluder = cv::Rect2d(x, top, occ_w_, 0.65 * body_.height);
  }
  if (++perf_pos_ >= perf_frames_) {
    have_plan_ = false;
    ++performance_;
  }
  return st;
}

}  // namespace mimic::humanoid
