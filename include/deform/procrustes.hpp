// Procrustes: the closest rotation to a matrix and the weighted rigid fit.
// (Initial version: the JacobiSvd reference only; faster methods follow.)
#pragma once

#include <Eigen/Core>
#include <Eigen/SVD>
#include <cstddef>

#include "deform/status.hpp"

namespace deform {

/// How the closest rotation is computed.
enum class RotationMethod {
  JacobiSvd,  ///< Eigen::JacobiSVD with the sign fix: the reference
  Fast        ///< the library's fastest method that meets the accuracy bar
};

/// R = argmax tr(R^T M) over rotations (det R = +1), i.e. argmin |R A - B|_F
/// for M = B A^T. R = U diag(1, .., 1, sign det(U V^T)) V^T with M = U S V^T.
template <class Scalar, int Dim>
Eigen::Matrix<Scalar, Dim, Dim> closest_rotation(const Eigen::Matrix<Scalar, Dim, Dim>& M,
                                                 RotationMethod method = RotationMethod::Fast) {
  (void)method;
  using Mat = Eigen::Matrix<Scalar, Dim, Dim>;
  Eigen::JacobiSVD<Mat> svd(M, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Mat U = svd.matrixU();
  const Mat V = svd.matrixV();
  if ((U * V.transpose()).determinant() < Scalar(0)) U.col(Dim - 1) *= Scalar(-1);
  return U * V.transpose();
}

/// Batch form: R[i] = closest_rotation(M[i]) for i < n.
template <class Scalar, int Dim>
void closest_rotations(const Eigen::Matrix<Scalar, Dim, Dim>* M, Eigen::Matrix<Scalar, Dim, Dim>* R,
                       std::size_t n, RotationMethod method = RotationMethod::Fast) {
  for (std::size_t i = 0; i < n; ++i) R[i] = closest_rotation<Scalar, Dim>(M[i], method);
}

/// Warm-started form (stub: cold for now).
template <class Scalar, int Dim>
Eigen::Matrix<Scalar, Dim, Dim> closest_rotation_warm(const Eigen::Matrix<Scalar, Dim, Dim>& M,
                                                      const Eigen::Matrix<Scalar, Dim, Dim>& R_prev) {
  (void)R_prev;
  return closest_rotation<Scalar, Dim>(M);
}

/// Batch warm start: R_inout holds last step's rotations on entry.
template <class Scalar, int Dim>
void closest_rotations_warm(const Eigen::Matrix<Scalar, Dim, Dim>* M,
                            Eigen::Matrix<Scalar, Dim, Dim>* R_inout, std::size_t n) {
  for (std::size_t i = 0; i < n; ++i) R_inout[i] = closest_rotation_warm<Scalar, Dim>(M[i], R_inout[i]);
}

}  // namespace deform
