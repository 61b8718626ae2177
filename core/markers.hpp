// The marker data model: layouts, frames and behaviour sequences (paper section 4.1).
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstddef>
#include <limits>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace mimic {

inline constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// A bone joins two markers, by index into the layout.
struct Bone {
  std::size_t a = 0;
  std::size_t b = 0;
  bool operator==(const Bone&) const = default;
};

// The ordered list of markers with their dims (2 or 3) and bones. One name per idea: caps, files
// and models all carry a layout in the canonical text forms below.
class Layout {
 public:
  Layout() = default;
  // Throws mimic::Error on an empty or duplicate name, a name that is not [A-Za-z0-9_.]+, dims
  // other than 2 or 3, or a bone naming a marker out of range or joining a marker to itself.
  Layout(std::vector<std::string> names, int dims, std::vector<Bone> bones = {});

  const std::vector<std::string>& names() const { return names_; }
  int dims() const { return dims_; }
  const std::vector<Bone>& bones() const { return bones_; }
  std::size_t size() const { return names_.size(); }                       // l
  std::size_t rows() const { return names_.size() * std::size_t(dims_); }  // dims*l, rows of X_i
  bool empty() const { return names_.empty(); }
  std::optional<std::size_t> index_of(std::string_view name) const;

  // Canonical text: names "head,neck,rhand"; bones "head-neck,neck-rhand" (by name).
  std::string names_string() const;
  std::string bones_string() const;
  // Parses the canonical forms; throws mimic::Error naming the offending token.
  static Layout from_strings(std::string_view names, int dims, std::string_view bones);
  static bool valid_name(std::string_view name);

  bool operator==(const Layout&) const = default;

 private:
  std::vector<std::string> names_;
  int dims_ = 2;
  std::vector<Bone> bones_;
};

// One marker in one frame. A missing marker has visible = false and NaN coordinates.
struct Marker {
  std::array<double, 3> p{kNaN, kNaN, kNaN};  // only the first dims entries are meaningful
  double confidence = 0.0;                    // 0..1
  bool visible = false;

  static Marker at(double x, double y, double z = kNaN, double confidence = 1.0) {
    return Marker{{x, y, z}, confidence, true};
  }
};

// All markers of a layout at one instant.
struct Frame {
  double time = 0.0;            // seconds from the start of the stream
  std::vector<Marker> markers;  // one per layout marker, in layout order
  std::string label;            // behaviour label; empty when unknown

  Frame() = default;
  explicit Frame(std::size_t l) : markers(l) {}
  std::size_t missing() const;
};

// A behaviour sequence, the paper's X_i: a (dims*l) x q matrix whose column j is frame j,
// [u_1 v_1 u_2 v_2 ... u_l v_l]^T (with w_k after v_k in 3D).
struct Sequence {
  Eigen::MatrixXd X;
  std::string label;     // empty when unlabelled
  double t_begin = 0.0;  // time of the first frame, seconds
  double t_end = 0.0;    // time of the last frame, seconds

  std::size_t frames() const { return std::size_t(X.cols()); }  // q
  // vec(X): the dims*l*q values frame after frame (Eigen's column-major order), no copy.
  Eigen::Map<const Eigen::VectorXd> vectorised() const {
    return Eigen::Map<const Eigen::VectorXd>(X.data(), X.size());
  }
  // Builds X from frames whose markers are all visible; throws mimic::Error otherwise.
  static Sequence from_frames(const Layout& layout, std::span<const Frame> frames,
                              std::string label = {});
  // Frame j of X back as a Frame (all visible, confidence 1).
  Frame frame(const Layout& layout, std::size_t j, double time) const;
};

}  // namespace mimic
