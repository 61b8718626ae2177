// Drawing a marker figure as a stick figure — bones as lines, joints as discs, the head as a
// circle — in the style of the paper's Figure 6, so a tracked, replayed or synthesised behaviour
// looks like an articulated figure, not a cloud of dots. One drawing for every element that shows
// a figure (skeletonrender's virtual robot, behaviouroverlay on a video), sized from the picture
// so it stays legible from 160x120 up.
#pragma once

#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "core/markers.hpp"

namespace mimic {

struct FigureStyle {
  cv::Scalar bone{40, 40, 40};          // BGR
  cv::Scalar bone_outline{-1, -1, -1};  // drawn under the bones when set (>= 0): contrast on video
  cv::Scalar joint_outline{30, 30, 30};
  std::vector<cv::Scalar> joint;  // per marker; empty: every joint filled with `bone`
  // Sizes in pixels; 0: from the picture height (bones height/80, at least 2; joints height/55,
  // at least 3; the head's circle 2.2 joints).
  double bone_thickness = 0;
  double joint_radius = 0;
  bool head_circle = true;  // a marker named head (any case) is drawn as an open circle
  bool names = false;       // each marker's name beside it
};

// Sizes actually used for a picture `height` pixels high.
double figure_bone_thickness(const FigureStyle& s, int height);
double figure_joint_radius(const FigureStyle& s, int height);

// Draws `frame` (marker coordinates in pixels of `canvas`, continuous: pixel (i, j) covers
// [i, i+1) x [j, j+1)) into a BGR canvas: bones of the layout whose two ends are visible, then
// the joints. Missing markers are left out.
void draw_figure(cv::Mat& canvas, const Layout& layout, const Frame& frame,
                 const FigureStyle& style);

// Text in a filled box (legible on any background) with its top-left corner at `at`; the height
// of the text is about `height` pixels (0: from the picture, height/16, at least 10). Returns the
// box drawn.
cv::Rect draw_caption(cv::Mat& canvas, const std::string& text, cv::Point at, double height = 0,
                      cv::Scalar text_colour = {255, 255, 255},
                      cv::Scalar box_colour = {32, 32, 32});

// Colours for the joints of a layout: the humanoid's marker colours for its marker names
// (core/humanoid.hpp), else hues spread by the golden ratio.
std::vector<cv::Scalar> figure_joint_colours(const Layout& layout);

}  // namespace mimic
