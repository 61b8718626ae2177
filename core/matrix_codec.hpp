// Eigen matrices in the fields of a state-file record (base/container.hpp): u64 rows, u64
// cols, then rows*cols f64 in column-major order. Shared by the model file and the LDA state.
#pragma once

#include <Eigen/Core>
#include <string>

#include "base/container.hpp"
#include "base/numbers.hpp"

namespace mimic {

// Largest side of a stored matrix.
inline constexpr std::uint64_t kMaxMatrixSide = 1u << 24;

inline void write_matrix(FieldWriter& w, const Eigen::MatrixXd& m) {
  w.u64(std::uint64_t(m.rows()));
  w.u64(std::uint64_t(m.cols()));
  w.doubles(m.data(), std::size_t(m.size()));
}

// Reads a matrix: both sides at most kMaxMatrixSide, rows*cols checked against the bytes left
// before anything is allocated, every value finite (NaN and infinities are refused).
inline Eigen::MatrixXd read_matrix(FieldReader& r, const std::string& what) {
  const auto rows = r.count<std::uint64_t>(kMaxMatrixSide, (what + " rows").c_str());
  const auto cols = r.count<std::uint64_t>(kMaxMatrixSide, (what + " columns").c_str());
  const std::uint64_t n = rows * cols;  // < 2^48: no overflow
  if (n > r.remaining() / sizeof(double))
    r.fail(what + " (" + std::to_string(rows) + " x " + std::to_string(cols) +
           ") runs past the end of the data");
  const std::size_t at = r.position();
  Eigen::MatrixXd m(static_cast<Eigen::Index>(rows), static_cast<Eigen::Index>(cols));
  r.doubles(m.data(), n);
  // (Not for an empty one: Eigen's check would step through its up to 2^24 empty columns.)
  if (n != 0 && !m.allFinite()) {
    Eigen::Index i = 0;
    while (std::isfinite(m.data()[i])) ++i;
    r.fail(what + " holds a value that is not finite (" + general_text(m.data()[i]) + " at byte " +
           std::to_string(at + std::size_t(i) * sizeof(double)) + ")");
  }
  return m;
}

inline Eigen::VectorXd read_vector(FieldReader& r, const std::string& what) {
  Eigen::MatrixXd m = read_matrix(r, what);
  if (m.cols() != 1 && m.size() != 0)
    r.fail(what + " is stored with " + std::to_string(m.cols()) + " columns, not as a vector");
  return m.size() == 0 ? Eigen::VectorXd() : Eigen::VectorXd(m.col(0));
}

}  // namespace mimic
