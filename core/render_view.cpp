#include "core/render_view.hpp"

#include <algorithm>
#include <cmath>

namespace mimic {

ViewBox with_aspect(const ViewBox& r, double aspect) {
  double w = r.width, h = r.height;
  if (w < h * aspect)
    w = h * aspect;
  else
    h = w / aspect;
  const double cx = r.x + 0.5 * r.width, cy = r.y + 0.5 * r.height;
  return {cx - 0.5 * w, cy - 0.5 * h, w, h};
}

std::optional<ViewBox> bounding_box(const Frame& frame) {
  double x0 = 1e300, y0 = 1e300, x1 = -1e300, y1 = -1e300;
  bool any = false;
  for (const Marker& m : frame.markers) {
    if (!m.visible) continue;
    x0 = std::min(x0, m.p[0]);
    y0 = std::min(y0, m.p[1]);
    x1 = std::max(x1, m.p[0]);
    y1 = std::max(y1, m.p[1]);
    any = true;
  }
  if (!any) return std::nullopt;
  return ViewBox{x0, y0, x1 - x0, y1 - y0};
}

bool RenderView::update(const Frame& frame, double width, double height) {
  if (fit_ != Fit::automatic) return false;
  const std::optional<ViewBox> box = bounding_box(frame);
  if (!box) return false;
  const double extent = std::max({box->width, box->height, 1e-6});
  const double aspect = width / height;
  if (!view_) {
    // The first frame's figure, padded by `margin` of its size on every side (room for the limbs
    // to move), at the picture's aspect.
    const double pad = margin_ * extent;
    view_ = with_aspect({box->x - pad, box->y - pad, box->width + 2 * pad, box->height + 2 * pad},
                        aspect);
    return true;
  }
  const ViewBox& v = *view_;
  if (box->x >= v.x && box->y >= v.y && box->x + box->width <= v.x + v.width &&
      box->y + box->height <= v.y + v.height)
    return false;
  const double pad = 0.05 * extent;
  const double x0 = std::min(v.x, box->x - pad), y0 = std::min(v.y, box->y - pad);
  const double x1 = std::max(v.x + v.width, box->x + box->width + pad);
  const double y1 = std::max(v.y + v.height, box->y + box->height + pad);
  view_ = with_aspect({x0, y0, x1 - x0, y1 - y0}, aspect);
  return true;
}

Frame RenderView::project(const Frame& frame, double width) const {
  const double s = scale(width), ox = offset_x(width), oy = offset_y(width);
  // To 1/16 pixel as draw_figure draws (OpenCV's shift of 4 bits, from the pixel's centre).
  auto snap = [](double p) { return double(std::lround((p - 0.5) * 16)) / 16.0 + 0.5; };
  Frame out(frame.markers.size());
  out.time = frame.time;
  out.label = frame.label;
  for (std::size_t k = 0; k < frame.markers.size(); ++k) {
    const Marker& m = frame.markers[k];
    if (m.visible)
      out.markers[k] = Marker::at(snap(m.p[0] * s + ox), snap(m.p[1] * s + oy), kNaN, m.confidence);
  }
  return out;
}

}  // namespace mimic
