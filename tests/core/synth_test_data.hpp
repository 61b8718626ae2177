// Test data for the synthesis tests: random labelled sequences, and a tiny articulated 2D figure
// whose behaviours (and their combinations) are known exactly.
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include "core/markers.hpp"

namespace mimic::synth_test {

// Random sequences of `classes` classes with n_i = 2 + i % 4 samples, realistic offsets (pixels
// in the hundreds) and class-dependent means.
inline std::vector<Sequence> random_sequences(int classes, Eigen::Index rows, Eigen::Index frames,
                                              unsigned seed, double offset = 300.0) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> g(0.0, 1.0);
  std::vector<Sequence> out;
  for (int c = 0; c < classes; ++c) {
    Eigen::MatrixXd centre(rows, frames);
    for (Eigen::Index i = 0; i < centre.size(); ++i) centre(i) = offset + 20.0 * g(rng);
    const int n = 2 + c % 4;
    for (int k = 0; k < n; ++k) {
      Sequence s;
      s.X.resize(rows, frames);
      for (Eigen::Index i = 0; i < s.X.size(); ++i) s.X(i) = centre(i) + (1.0 + 0.3 * c) * g(rng);
      s.label = "C" + std::to_string(c);
      out.push_back(std::move(s));
    }
  }
  return out;
}

// An 11-marker 2D stick figure standing at (320, 240) in image coordinates (y grows upwards here).
// Arms rotate about the shoulders, legs about the hips; markers: head, chest, rhand, relbow,
// lelbow, lhand, waist, rknee, rfoot, lknee, lfoot.
struct Figure {
  static constexpr int kMarkers = 11;
  enum Limb { kRightArm, kLeftArm, kRightLeg, kLeftLeg };

  Eigen::VectorXd rest;  // 22 values

  Figure() : rest(2 * kMarkers) {
    const double pts[kMarkers][2] = {{0, 170},  {0, 145}, {-28, 95}, {-25, 120},
                                     {25, 120}, {28, 95}, {0, 90},   {-12, 50},
                                     {-12, 10}, {12, 50}, {12, 10}};
    for (int k = 0; k < kMarkers; ++k) {
      rest(2 * k) = 320 + pts[k][0];
      rest(2 * k + 1) = 240 + pts[k][1];
    }
  }

  // Pose with the given limb angles (radians; positive raises the limb outwards/upwards).
  Eigen::VectorXd pose(const double angles[4]) const {
    Eigen::VectorXd p = rest;
    struct Rig {
      double px, py;  // pivot, relative to (320, 240)
      int m1, m2;     // markers moved
      double sign;    // rotation direction that raises the limb
    };
    const Rig rigs[4] = {
        {-20, 145, 2, 3, -1.0}, {20, 145, 4, 5, 1.0}, {-10, 90, 7, 8, -1.0}, {10, 90, 9, 10, 1.0}};
    for (int l = 0; l < 4; ++l) {
      const double a = rigs[l].sign * angles[l];
      const double c = std::cos(a), s = std::sin(a);
      for (int m : {rigs[l].m1, rigs[l].m2}) {
        const double x = rest(2 * m) - 320 - rigs[l].px, y = rest(2 * m + 1) - 240 - rigs[l].py;
        p(2 * m) = 320 + rigs[l].px + c * x - s * y;
        p(2 * m + 1) = 240 + rigs[l].py + s * x + c * y;
      }
    }
    return p;
  }

  // One performance of q frames raising the limbs whose amplitudes are non-zero: each angle follows
  // A sin(pi t), t in [0, 1], so the performance starts and ends at rest. Amplitude jitter, a small
  // translation of the whole body and per-coordinate noise make repetitions differ.
  Sequence perform(const double amplitudes[4], int q, std::mt19937& rng, double noise = 1.0,
                   double jitter = 0.08, double shift = 1.5) const {
    std::normal_distribution<double> g(0.0, 1.0);
    double amp[4];
    for (int l = 0; l < 4; ++l) amp[l] = amplitudes[l] * (1.0 + jitter * g(rng));
    const double dx = shift * g(rng), dy = shift * g(rng);
    Sequence s;
    s.X.resize(2 * kMarkers, q);
    for (int j = 0; j < q; ++j) {
      const double t = double(j) / double(q - 1);
      double ang[4];
      for (int l = 0; l < 4; ++l) ang[l] = amp[l] * std::sin(std::numbers::pi * t);
      Eigen::VectorXd p = pose(ang);
      for (Eigen::Index i = 0; i < p.size(); ++i) p(i) += (i % 2 ? dy : dx) + noise * g(rng);
      s.X.col(j) = p;
    }
    s.t_begin = 0.0;
    s.t_end = 4.0;
    return s;
  }

  // The paper's six behaviours: M1 raise right hand, M2 left hand, M3 both hands, M4 right leg,
  // M5 left leg, M6 both legs.
  static void amplitudes_of(int behaviour, double out[4]) {
    const double arm = 150.0 * std::numbers::pi / 180.0, leg = 60.0 * std::numbers::pi / 180.0;
    for (int l = 0; l < 4; ++l) out[l] = 0.0;
    switch (behaviour) {
      case 1:
        out[kRightArm] = arm;
        break;
      case 2:
        out[kLeftArm] = arm;
        break;
      case 3:
        out[kRightArm] = out[kLeftArm] = arm;
        break;
      case 4:
        out[kRightLeg] = leg;
        break;
      case 5:
        out[kLeftLeg] = leg;
        break;
      case 6:
        out[kRightLeg] = out[kLeftLeg] = leg;
        break;
      default:
        break;
    }
  }

  // reps performances of each of M1..M6, labelled.
  std::vector<Sequence> training(int reps, int q, std::mt19937& rng) const {
    std::vector<Sequence> out;
    for (int b = 1; b <= 6; ++b)
      for (int r = 0; r < reps; ++r) {
        double a[4];
        amplitudes_of(b, a);
        Sequence s = perform(a, q, rng);
        s.label = "M" + std::to_string(b);
        out.push_back(std::move(s));
      }
    return out;
  }
};

}  // namespace mimic::synth_test
