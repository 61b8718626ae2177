// Synthetic frames for the markertrack tests: anti-aliased discs at known sub-pixel centres on a
// textured background, with noise, stray blobs and occlusion.
#pragma once

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <random>
#include <vector>

#include "core/marker_detect.hpp"

namespace track_test {

struct Disc {
  double x, y;  // continuous convention (pixel centre at +0.5)
  double r;
  cv::Scalar rgb;
};

// Draws discs on an RGB image. cv::circle puts pixel centres at integers, so shift by -0.5.
inline void draw_disc(cv::Mat& rgb, const Disc& d) {
  constexpr int kShift = 8;
  const double s = 1 << kShift;
  cv::circle(rgb, cv::Point(int(std::lround((d.x - 0.5) * s)), int(std::lround((d.y - 0.5) * s))),
             int(std::lround(d.r * s)), d.rgb, cv::FILLED, cv::LINE_AA, kShift);
}

// A mid-grey background with a soft gradient and low-saturation texture (like a room).
inline cv::Mat background(int w, int h, unsigned seed = 1) {
  cv::Mat m(h, w, CV_8UC3);
  std::mt19937 rng(seed);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const int base = 70 + (x * 60) / w + (y * 30) / h;
      m.at<cv::Vec3b>(y, x) =
          cv::Vec3b(cv::saturate_cast<uchar>(base + 8), cv::saturate_cast<uchar>(base),
                    cv::saturate_cast<uchar>(base - 6));
    }
  // A few dull shapes.
  for (int i = 0; i < 12; ++i) {
    std::uniform_int_distribution<int> px(0, w - 1), py(0, h - 1), pr(10, 60), pc(40, 160);
    const int g = pc(rng);
    cv::rectangle(m, cv::Rect(px(rng), py(rng), pr(rng), pr(rng)), cv::Scalar(g + 10, g, g - 5),
                  cv::FILLED);
  }
  return m;
}

inline void add_noise(cv::Mat& rgb, double sigma, unsigned seed) {
  cv::Mat n(rgb.size(), CV_16SC3);
  cv::theRNG().state = seed;
  cv::randn(n, cv::Scalar::all(0), cv::Scalar::all(sigma));
  cv::Mat f;
  rgb.convertTo(f, CV_16SC3);
  f += n;
  f.convertTo(rgb, CV_8UC3);
}

// Holds a frame converted to a pixel format, with a view onto it.
struct Converted {
  cv::Mat a, b, c;  // planes
  mimic::ImageView view;
};

inline Converted convert(const cv::Mat& rgb, mimic::PixelFormat f) {
  using mimic::PixelFormat;
  Converted out;
  const int w = rgb.cols, h = rgb.rows;
  switch (f) {
    case PixelFormat::RGB:
      out.a = rgb.clone();
      out.view = mimic::packed_view(f, out.a.data, w, h, int(out.a.step));
      return out;
    case PixelFormat::BGR:
      cv::cvtColor(rgb, out.a, cv::COLOR_RGB2BGR);
      out.view = mimic::packed_view(f, out.a.data, w, h, int(out.a.step));
      return out;
    case PixelFormat::BGRx:
      cv::cvtColor(rgb, out.a, cv::COLOR_RGB2BGRA);
      out.view = mimic::packed_view(f, out.a.data, w, h, int(out.a.step));
      return out;
    case PixelFormat::RGBx:
      cv::cvtColor(rgb, out.a, cv::COLOR_RGB2RGBA);
      out.view = mimic::packed_view(f, out.a.data, w, h, int(out.a.step));
      return out;
    case PixelFormat::I420:
    case PixelFormat::NV12: {
      cv::Mat yuv;
      cv::cvtColor(rgb, yuv, cv::COLOR_RGB2YUV_I420);  // BT.601 limited range
      out.a = yuv.rowRange(0, h).clone();
      cv::Mat u = yuv.rowRange(h, h + h / 4).clone().reshape(1, h / 2);
      cv::Mat v = yuv.rowRange(h + h / 4, h + h / 2).clone().reshape(1, h / 2);
      out.view.format = f;
      out.view.chroma_h_cosited = true;  // OpenCV takes the top-left sample of each 2x2 block
      out.view.chroma_v_cosited = true;
      out.view.width = w;
      out.view.height = h;
      out.view.data[0] = out.a.data;
      out.view.stride[0] = int(out.a.step);
      if (f == PixelFormat::I420) {
        out.b = u;
        out.c = v;
        out.view.data[1] = out.b.data;
        out.view.stride[1] = int(out.b.step);
        out.view.data[2] = out.c.data;
        out.view.stride[2] = int(out.c.step);
      } else {
        std::vector<cv::Mat> ch{u, v};
        cv::Mat uv;
        cv::merge(ch, uv);
        out.b = uv;
        out.view.data[1] = out.b.data;
        out.view.stride[1] = int(out.b.step);
      }
      return out;
    }
    default:
      break;
  }
  return out;
}

}  // namespace track_test
