// Batch closest rotations (3D, Fast): SIMD lanes over the shared QCP kernel
// of rotation_quat.hpp, with a portable scalar fallback.
#pragma once

#include <Eigen/Core>
#include <cstddef>

#include "deform/detail/rotation_kernels.hpp"

namespace deform::detail {

/// Portable path: one matrix at a time.
template <class Scalar>
inline void closest_rotations_fast3_scalar(const Eigen::Matrix<Scalar, 3, 3>* M, Eigen::Matrix<Scalar, 3, 3>* R,
                                           std::size_t n) {
  RotationPath path;
  for (std::size_t i = 0; i < n; ++i)
    R[i] = rotation_fast3(M[i].template cast<double>(), path).template cast<Scalar>();
}

template <class Scalar>
inline void closest_rotations_fast3(const Eigen::Matrix<Scalar, 3, 3>* M, Eigen::Matrix<Scalar, 3, 3>* R,
                                    std::size_t n) {
  closest_rotations_fast3_scalar<Scalar>(M, R, n);
}

}  // namespace deform::detail
