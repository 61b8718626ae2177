// Behaviour synthesis, part 2: blends of several synthesised behaviours ("M2+M5", "M1:0.5+M4") and
// the accuracy of §6. See docs/synthesis.md for the semantics and why they are what they are.
//
// A behaviour is a motion away from a common rest pose r (every behaviour of the paper starts from
// a flat standing pose). Adding two absolute pose sequences would count r twice, so a blend adds
// displacements from r:
//     X_blend = R + sum_k w_k (X'_syn(i_k) - R),   R = r 1_q^T (r repeated in every frame).
// For weights summing to 1 this is exactly the convex combination sum_k w_k X'_syn(i_k) (the rest
// is counted once either way); for "M2+M5" (sum 2) it is r plus both displacements, which is what a
// performer doing both at once produces when the two behaviours move different markers.
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/lda.hpp"
#include "core/markers.hpp"

namespace mimic {

// One term of a blend: a behaviour label with its weight, and where it was written (1-based column
// of the label in the spec, for error messages).
struct BlendTerm {
  std::string label;
  double weight = 1.0;
  std::size_t column = 1;
  bool operator==(const BlendTerm&) const = default;
};

struct BlendSpec {
  std::vector<BlendTerm> terms;
  std::string text;  // the spec as written

  // Grammar (spaces allowed around tokens):  spec := term ('+' term)*
  //   term := label (':' weight)?   label := [A-Za-z0-9_.-]+   weight := a finite decimal number
  // Throws mimic::ParseError("blend", 1, column, ...) naming the column of the first problem: an
  // empty term, a bad character, a missing or malformed weight, or a label given twice.
  static BlendSpec parse(std::string_view text);
  // Canonical text: "M2+M5", weights other than 1 as "M1:0.5".
  std::string canonical() const;
};

struct BlendOptions {
  SynthesisAnchor anchor = SynthesisAnchor::kGrandMean;
  std::optional<std::size_t> k;  // eigen behaviours of S_B to use (default c-1)
  // Rest pose (rows values). Empty: estimated from the model, LdaModel::rest_pose(rest_frames).
  Eigen::VectorXd rest;
  std::size_t rest_frames = 1;
};

struct BlendResult {
  Sequence sequence;     // rows x frames, label = the canonical spec
  Eigen::VectorXd rest;  // the rest pose used
};

// The documented blend: rest + sum w_k (X'_syn(i_k) - rest). Throws mimic::Error naming the spec's
// column for an unknown label (and listing the known ones), or a rest pose of the wrong size.
BlendResult blend(const LdaModel& model, const BlendSpec& spec, const BlendOptions& options = {});
BlendResult blend(const LdaModel& model, std::string_view spec, const BlendOptions& options = {});

// The naive alternative, for comparison only: sum w_k X'_syn(i_k) of absolute poses.
Sequence literal_sum(const LdaModel& model, const BlendSpec& spec,
                     const BlendOptions& options = {});

// Accuracy of §6: 1 - ||X_actual - X_syn||_F / ||X_actual||_F (1 is perfect, can be negative).
// Throws mimic::Error if the shapes differ, a value is not finite or X_actual is all zero.
double accuracy(const Eigen::MatrixXd& actual, const Eigen::MatrixXd& synthesised);

// The same measure on displacements from the rest pose: 1 - ||(A - R) - (S - R)|| / ||A - R||. It
// does not depend on where the coordinate origin is (§6's measure does: far from the origin every
// synthesis looks accurate), so it is the sharper of the two.
double displacement_accuracy(const Eigen::MatrixXd& actual, const Eigen::MatrixXd& synthesised,
                             const Eigen::VectorXd& rest);

}  // namespace mimic
