#include "core/figure_draw.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <opencv2/imgproc.hpp>

#include "core/humanoid.hpp"

namespace mimic {

namespace {

constexpr int kShift = 4;  // sub-pixel bits of the OpenCV drawing calls
constexpr double kOne = 1 << kShift;

// Continuous pixel coordinates -> OpenCV's fixed point (pixel centres at integers).
cv::Point fixed(double x, double y) {
  return {int(std::lround((x - 0.5) * kOne)), int(std::lround((y - 0.5) * kOne))};
}

bool is_head(const std::string& name) {
  std::string l = name;
  for (char& c : l) c = char(std::tolower(static_cast<unsigned char>(c)));
  return l == "head";
}

}  // namespace

double figure_bone_thickness(const FigureStyle& s, int height) {
  return s.bone_thickness > 0 ? s.bone_thickness : std::max(2.0, std::round(height / 80.0));
}

double figure_joint_radius(const FigureStyle& s, int height) {
  return s.joint_radius > 0 ? s.joint_radius : std::max(3.0, height / 55.0);
}

std::vector<cv::Scalar> figure_joint_colours(const Layout& layout) {
  std::vector<cv::Scalar> out;
  for (std::size_t k = 0; k < layout.size(); ++k) {
    bool found = false;
    for (const auto& m : humanoid::kMarkers)
      if (m.name == layout.names()[k]) {
        out.emplace_back(m.bgr[0], m.bgr[1], m.bgr[2]);
        found = true;
      }
    if (found) continue;
    cv::Mat px(1, 1, CV_8UC3,
               cv::Scalar(int(std::fmod(double(k) * 0.618034, 1.0) * 180), 230, 230));
    cv::cvtColor(px, px, cv::COLOR_HSV2BGR);
    const cv::Vec3b v = px.at<cv::Vec3b>(0, 0);
    out.emplace_back(v[0], v[1], v[2]);
  }
  return out;
}

void draw_figure(cv::Mat& canvas, const Layout& layout, const Frame& frame,
                 const FigureStyle& style) {
  const int H = canvas.rows;
  const double bt = figure_bone_thickness(style, H);
  const double jr = figure_joint_radius(style, H);
  const std::size_t n = std::min(layout.size(), frame.markers.size());
  const auto visible = [&](std::size_t k) {
    return k < n && frame.markers[k].visible && std::isfinite(frame.markers[k].p[0]) &&
           std::isfinite(frame.markers[k].p[1]);
  };
  const auto at = [&](std::size_t k) {
    return fixed(frame.markers[k].p[0], frame.markers[k].p[1]);
  };
  std::vector<bool> head(n, false);
  for (std::size_t k = 0; k < n; ++k) head[k] = style.head_circle && is_head(layout.names()[k]);
  const double head_r = 2.2 * jr;

  // A bone ends at the head circle's rim rather than at its centre.
  const auto bone_end = [&](std::size_t from, std::size_t to) {
    if (!head[to]) return at(to);
    const double dx = frame.markers[to].p[0] - frame.markers[from].p[0];
    const double dy = frame.markers[to].p[1] - frame.markers[from].p[1];
    const double len = std::hypot(dx, dy);
    if (len <= head_r) return at(to);
    return fixed(frame.markers[to].p[0] - dx * head_r / len,
                 frame.markers[to].p[1] - dy * head_r / len);
  };
  const bool outline = style.bone_outline[0] >= 0;
  for (int pass = outline ? 0 : 1; pass < 2; ++pass) {
    const cv::Scalar colour = pass == 0 ? style.bone_outline : style.bone;
    const int thick = int(std::lround(pass == 0 ? bt + 2 : bt));
    for (const Bone& b : layout.bones()) {
      if (!visible(b.a) || !visible(b.b)) continue;
      cv::line(canvas, bone_end(b.b, b.a), bone_end(b.a, b.b), colour, thick, cv::LINE_AA, kShift);
    }
  }
  const int r = int(std::lround(jr * kOne));
  const int ring = std::max(1, int(std::lround(bt / 2)));
  for (std::size_t k = 0; k < n; ++k) {
    if (!visible(k)) continue;
    const cv::Scalar fill = k < style.joint.size() ? style.joint[k] : style.bone;
    if (head[k]) {
      const int hr = int(std::lround(head_r * kOne));
      if (outline)
        cv::circle(canvas, at(k), hr, style.bone_outline, int(std::lround(bt + 2)), cv::LINE_AA,
                   kShift);
      cv::circle(canvas, at(k), hr, style.bone, int(std::lround(bt)), cv::LINE_AA, kShift);
      cv::circle(canvas, at(k), r, fill, cv::FILLED, cv::LINE_AA, kShift);
      cv::circle(canvas, at(k), r, style.joint_outline, ring, cv::LINE_AA, kShift);
      continue;
    }
    cv::circle(canvas, at(k), r, fill, cv::FILLED, cv::LINE_AA, kShift);
    cv::circle(canvas, at(k), r, style.joint_outline, ring, cv::LINE_AA, kShift);
  }
  if (style.names) {
    const double scale = std::max(0.3, H / 700.0);
    for (std::size_t k = 0; k < n; ++k) {
      if (!visible(k)) continue;
      const cv::Point p(int(frame.markers[k].p[0] + jr + 2), int(frame.markers[k].p[1] + 3));
      cv::putText(canvas, layout.names()[k], p, cv::FONT_HERSHEY_SIMPLEX, scale,
                  style.joint_outline, 1, cv::LINE_AA);
    }
  }
}

cv::Rect draw_caption(cv::Mat& canvas, const std::string& text, cv::Point at, double height,
                      cv::Scalar text_colour, cv::Scalar box_colour) {
  if (text.empty()) return {};
  const double h = height > 0 ? height : std::max(10.0, canvas.rows / 16.0);
  const int font = cv::FONT_HERSHEY_SIMPLEX;
  // getTextSize's height for scale 1 is about 22 px for capitals.
  const double scale = h / 22.0;
  const int thick = std::max(1, int(std::lround(h / 12.0)));
  int base = 0;
  const cv::Size size = cv::getTextSize(text, font, scale, thick, &base);
  const int pad = std::max(2, int(std::lround(h / 4.0)));
  cv::Rect box(at.x, at.y, size.width + 2 * pad, size.height + base + 2 * pad);
  box &= cv::Rect(0, 0, canvas.cols, canvas.rows);
  cv::rectangle(canvas, box, box_colour, cv::FILLED);
  cv::putText(canvas, text, cv::Point(at.x + pad, at.y + pad + size.height), font, scale,
              text_colour, thick, cv::LINE_AA);
  return box;
}

}  // namespace mimic
