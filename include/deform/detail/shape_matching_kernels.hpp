// Internals of deform::ShapeMatching: small fixed-size kernels. Not part of
// the public API.
#pragma once

#include <Eigen/Core>
#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <cmath>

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
  // in double: also sidesteps a GCC 12 -Warray-bounds false positive on
  // float 2x2 eigen-solvers with AVX-512
  using MatD = Eigen::Matrix<double, Mat::RowsAtCompileTime, Mat::ColsAtCompileTime>;
  Eigen::SelfAdjointEigenSolver<MatD> es(A.template cast<double>());
  if (es.info() != Eigen::Success) return false;
  const auto ev = es.eigenvalues();
  const double lo = ev.minCoeff(), hi = ev.maxCoeff();
  if (!(hi > 0) || !(lo > 1e-8 * hi)) return false;
  inverse = (es.eigenvectors() * ev.cwiseInverse().asDiagonal() * es.eigenvectors().transpose())
                .template cast<typename Mat::Scalar>();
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
