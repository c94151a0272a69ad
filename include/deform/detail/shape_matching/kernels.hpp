// Internals of deform::ShapeMatching: small fixed-size kernels. Not part of
// the public API.
#pragma once

#include <Eigen/Core>
#include <Eigen/LU>
#include <algorithm>
#include <cmath>

#include "deform/detail/numerics/symmetric_eigen.hpp"

namespace deform::detail {

/// Number of quadratic shape-matching terms (Mueller et al. 2005, Sec. 4.3):
/// Dim linear, Dim squares, Dim (Dim - 1) / 2 cross terms.
template <int Dim>
constexpr int quadratic_terms() {
  return Dim + Dim + Dim * (Dim - 1) / 2;
}

/// q~ = [q, q_k^2, q_k q_l (k < l)] (Mueller et al. 2005, Eq. 12).
template <class Scalar, int Dim>
Eigen::Matrix<Scalar, quadratic_terms<Dim>(), 1> quadratic_lift(const Eigen::Matrix<Scalar, Dim, 1>& q) {
  Eigen::Matrix<Scalar, quadratic_terms<Dim>(), 1> r;
  r.template head<Dim>() = q;
  for (int k = 0; k < Dim; ++k) r(Dim + k) = q(k) * q(k);
  int o = 2 * Dim;
  for (int k = 0; k < Dim; ++k)
    for (int l = k + 1; l < Dim; ++l) r(o++) = q(k) * q(l);
  return r;
}

/// Inverse of a symmetric positive semi-definite moment matrix, or false when
/// it is too ill-conditioned to invert (coplanar, collinear, coincident
/// clusters): those fall back to the rigid goal.
template <class Mat>
bool invert_moment(const Mat& A, Mat& inverse) {
  constexpr int N = Mat::RowsAtCompileTime;
  double d[N][N], v[N][N];  // in double for float bodies too: the test below is relative
  for (int i = 0; i < N; ++i)
    for (int j = 0; j < N; ++j) d[i][j] = static_cast<double>(A(i, j));
  if (!symmetric_eigen_jacobi(d, v)) return false;
  double lo = d[0][0], hi = d[0][0];
  for (int i = 1; i < N; ++i) lo = std::min(lo, d[i][i]), hi = std::max(hi, d[i][i]);
  if (!(hi > 0) || !(lo > 1e-8 * hi)) return false;
  for (int i = 0; i < N; ++i)  // V D^-1 V^T
    for (int j = i; j < N; ++j) {
      double sum = 0;
      for (int k = 0; k < N; ++k) sum += v[i][k] * v[j][k] / d[k][k];
      inverse(i, j) = inverse(j, i) = static_cast<typename Mat::Scalar>(sum);
    }
  return true;
}

/// A / det(A)^(1/Dim) (volume preservation, Mueller et al. 2005, Sec. 4.2),
/// or false when det A <= 0 (inverted: the caller uses the rotation).
template <class Mat>
bool normalize_volume(Mat& A) {
  using Scalar = typename Mat::Scalar;
  const Scalar d = A.determinant();
  if (!(d > Scalar(1e-12))) return false;
  A /= std::pow(d, Scalar(1) / Scalar(Mat::RowsAtCompileTime));
  return std::isfinite(static_cast<double>(A.sum()));
}

}  // namespace deform::detail
