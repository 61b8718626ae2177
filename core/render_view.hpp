// How marker coordinates become picture pixels for the virtual robot (skeletonrender), without
// OpenCV's drawing or GStreamer: as they are (Fit::none), or fitted (Fit::automatic): the first
// frame's figure, padded by `margin` of its size on every side, at the picture's aspect and
// centred on it; after that the view only grows (by 5% of the figure's size past a marker that
// would leave it), so the scale stays put while the figure moves inside it.
#pragma once

#include <optional>

#include "core/markers.hpp"

namespace mimic {

// A rectangle in marker coordinates.
struct ViewBox {
  double x = 0, y = 0, width = 0, height = 0;
  bool operator==(const ViewBox&) const = default;
};

// The box of aspect `aspect` (width / height) that contains `box` and is centred on it.
ViewBox with_aspect(const ViewBox& box, double aspect);

// The smallest box holding the visible markers of `frame` (nullopt: none visible).
std::optional<ViewBox> bounding_box(const Frame& frame);

class RenderView {
 public:
  enum class Fit { automatic, none };
  explicit RenderView(Fit fit = Fit::automatic, double margin = 0.3) : fit_(fit), margin_(margin) {}

  // A new picture (size): the next frame fits the view again.
  void reset() { view_.reset(); }

  // Takes `frame` into the view of a picture `width` x `height` pixels (Fit::automatic): the
  // first frame with a visible marker sets it, a later one that leaves it grows it. True when
  // the view changed.
  bool update(const Frame& frame, double width, double height);
  const std::optional<ViewBox>& view() const { return view_; }

  // Pixels per marker unit, and where marker (0, 0) lands: p_pixel = p * scale + offset. Without
  // a view (Fit::none, or nothing seen yet) the identity.
  double scale(double width) const { return view_ ? width / view_->width : 1.0; }
  double offset_x(double width) const { return view_ ? -view_->x * scale(width) : 0.0; }
  double offset_y(double width) const { return view_ ? -view_->y * scale(width) : 0.0; }

  // `frame` in picture pixels (continuous: pixel (i, j) covers [i, i+1) x [j, j+1)), rounded to
  // the 1/16 pixel that draw_figure's anti-aliased drawing resolves: what is drawn. Missing
  // markers stay missing; z is dropped; time and label are kept.
  Frame project(const Frame& frame, double width) const;

 private:
  Fit fit_;
  double margin_;
  std::optional<ViewBox> view_;
};

}  // namespace mimic
