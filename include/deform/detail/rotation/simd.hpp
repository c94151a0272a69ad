// Batch closest rotations (3D, Fast and warm start): the QCP kernel of
// detail/rotation/qcp_lanes.hpp run on SIMD lanes, with the same per-lane
// certificate as the scalar path; lanes that fail it, or hold NaN/Inf/zero
// input, are redone by the scalar path, so every element meets the scalar
// bar. Float input is widened to double lanes: the bar then has ample
// headroom, so float groups use looser Newton/certificate tolerances and
// adjugate column 0 (see qcp_kernel).
//
// Every SIMD level's kernels are compiled into every translation unit, each
// inside its own namespace and target region (GCC's `#pragma GCC target`,
// Clang's `#pragma clang attribute`), and the entry points below pick one at
// run time (detail/common/simd_level.hpp). So a build without -march runs
// AVX2 or AVX-512 lanes where the CPU has them, and no function's meaning
// depends on the flags of the translation unit that compiled it. Only
// pointers to 3x3 matrices cross into a level: a fixed 3x3 Eigen matrix is
// 9 unpadded scalars with no alignment that depends on the flags.
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <type_traits>

#include "deform/detail/common/simd_level.hpp"
#include "deform/detail/rotation/kernels.hpp"

#ifdef DEFORM_SIMD_X86
#include <immintrin.h>
#endif

namespace deform::detail {

/// Portable path: one matrix at a time.
template <class Scalar>
inline void closest_rotations_fast3_scalar(const Eigen::Matrix<Scalar, 3, 3>* M, Eigen::Matrix<Scalar, 3, 3>* R,
                                           std::size_t n) {
  RotationPath path;
  for (std::size_t i = 0; i < n; ++i) R[i] = rotation_fast3(M[i].template cast<double>(), path).template cast<Scalar>();
}

/// Warm start, one matrix at a time: R holds R_prev on entry.
template <class Scalar>
inline void closest_rotations_warm3_scalar(const Eigen::Matrix<Scalar, 3, 3>* M, Eigen::Matrix<Scalar, 3, 3>* R,
                                           std::size_t n) {
  for (std::size_t i = 0; i < n; ++i) R[i] = rotation_warm_or_cold3<Scalar>(M[i], R[i]);
}

/// A quaternion (w, x, y, z) stored in single precision.
inline void store_quaternion(const Eigen::Vector4d& q, float* out) {
  for (int c = 0; c < 4; ++c) out[c] = static_cast<float>(q(c));
}

/// Warm start from quaternions (4 floats per matrix, overwritten with the
/// results'), one matrix at a time.
template <class Scalar>
inline void closest_rotations_warm3_quat_scalar(const Eigen::Matrix<Scalar, 3, 3>* M, float* q,
                                                Eigen::Matrix<Scalar, 3, 3>* R, std::size_t n) {
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector4d qi(q[4 * i], q[4 * i + 1], q[4 * i + 2], q[4 * i + 3]);
    R[i] = rotation_warm_or_cold3<Scalar>(M[i], quaternion_matrix(qi).template cast<Scalar>());
    store_quaternion(matrix_to_quaternion(R[i].template cast<double>()), q + 4 * i);
  }
}

}  // namespace deform::detail

#ifdef DEFORM_SIMD_X86
#define DEFORM_ROTATION_LANE_BODY
DEFORM_SIMD_BEGIN_AVX2
namespace deform::detail::avx2 {  // qcp_lanes.hpp's kernels are there already (quaternion.hpp)
#include "deform/detail/rotation/lanes_avx2.hpp"
#include "deform/detail/rotation/lane_groups.hpp"
}  // namespace deform::detail::avx2
DEFORM_SIMD_END
DEFORM_SIMD_BEGIN_AVX512
namespace deform::detail::avx512 {
#include "deform/detail/rotation/lanes_avx512.hpp"
#include "deform/detail/rotation/lane_groups.hpp"
}  // namespace deform::detail::avx512
DEFORM_SIMD_END
#undef DEFORM_ROTATION_LANE_BODY
#endif  // DEFORM_SIMD_X86

namespace deform::detail {

/// Batch Fast 3D on `level`'s lanes (the scalar path where it has none);
/// `level` must not exceed detect_simd_level().
template <class Scalar>
inline void closest_rotations_fast3_at(SimdLevel level, const Eigen::Matrix<Scalar, 3, 3>* M,
                                       Eigen::Matrix<Scalar, 3, 3>* R, std::size_t n) {
#ifdef DEFORM_SIMD_X86
  if (level == SimdLevel::Avx512) return avx512::closest_rotations_fast3<Scalar>(M, R, n);
  if (level == SimdLevel::Avx2) return avx2::closest_rotations_fast3<Scalar>(M, R, n);
#endif
  (void)level;
  closest_rotations_fast3_scalar<Scalar>(M, R, n);
}

/// Batch warm start 3D on `level`'s lanes: R holds R_prev on entry (the
/// failed lanes are redone cold, in groups too).
template <class Scalar>
inline void closest_rotations_warm3_at(SimdLevel level, const Eigen::Matrix<Scalar, 3, 3>* M,
                                       Eigen::Matrix<Scalar, 3, 3>* R, std::size_t n) {
#ifdef DEFORM_SIMD_X86
  if (level == SimdLevel::Avx512) return avx512::closest_rotations_warm3<Scalar>(M, R, n);
  if (level == SimdLevel::Avx2) return avx2::closest_rotations_warm3<Scalar>(M, R, n);
#endif
  (void)level;
  closest_rotations_warm3_scalar<Scalar>(M, R, n);
}

/// Batch warm start 3D with the previous rotations kept as unit quaternions
/// in single precision (q: 4 floats per matrix, w x y z), overwritten with
/// the results': a fifth of the bytes of a Scalar matrix per state. The
/// start P = R(q) is orthonormal to double rounding whatever q's own
/// rounding, so the certificate (which needs P orthonormal) and thus the
/// results' accuracy are as with closest_rotations_warm3.
template <class Scalar>
inline void closest_rotations_warm3_quat_at(SimdLevel level, const Eigen::Matrix<Scalar, 3, 3>* M, float* q,
                                            Eigen::Matrix<Scalar, 3, 3>* R, std::size_t n) {
#ifdef DEFORM_SIMD_X86
  if (level == SimdLevel::Avx512) return avx512::closest_rotations_warm3_quat<Scalar>(M, q, R, n);
  if (level == SimdLevel::Avx2) return avx2::closest_rotations_warm3_quat<Scalar>(M, q, R, n);
#endif
  (void)level;
  closest_rotations_warm3_quat_scalar<Scalar>(M, q, R, n);
}

/// The batches on the process's SIMD level.
template <class Scalar>
inline void closest_rotations_fast3(const Eigen::Matrix<Scalar, 3, 3>* M, Eigen::Matrix<Scalar, 3, 3>* R,
                                    std::size_t n) {
  closest_rotations_fast3_at<Scalar>(simd_level(), M, R, n);
}
template <class Scalar>
inline void closest_rotations_warm3(const Eigen::Matrix<Scalar, 3, 3>* M, Eigen::Matrix<Scalar, 3, 3>* R,
                                    std::size_t n) {
  closest_rotations_warm3_at<Scalar>(simd_level(), M, R, n);
}
template <class Scalar>
inline void closest_rotations_warm3_quat(const Eigen::Matrix<Scalar, 3, 3>* M, float* q,
                                         Eigen::Matrix<Scalar, 3, 3>* R, std::size_t n) {
  closest_rotations_warm3_quat_at<Scalar>(simd_level(), M, q, R, n);
}

}  // namespace deform::detail
