// Scalar closest-rotation kernels behind deform/procrustes.hpp: the SVD
// reference, the certified QCP fast path (3D), the 2D closed form, Horn's
// eigen-solver variant, Mueller et al. 2016's iteration and the warm-started
// Newton step on SO(3). All kernels work in double (float callers convert):
// the quaternion formulas then have ample headroom for the float bar.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>  // cross() of the Mueller iteration
#include <Eigen/LU>        // determinant() of the sign fix
#include <Eigen/SVD>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <type_traits>

#include "deform/detail/rotation/quaternion.hpp"
#include "deform/detail/numerics/symmetric_eigen.hpp"

namespace deform::detail {

using Mat3d = Eigen::Matrix3d;
using Mat2d = Eigen::Matrix2d;

/// What happened on one closest-rotation call (which path produced R).
enum class RotationPath : std::uint8_t {
  Fast,      ///< the fast path was accepted
  Fallback,  ///< the certificate failed; the SVD reference was used
  Zero,      ///< M = 0: identity returned (every rotation is optimal)
  NonFinite  ///< M has NaN/Inf: identity returned
};

/// True when every entry is finite (0 * x is 0 for finite x, NaN otherwise).
template <class Derived>
inline bool all_finite(const Eigen::MatrixBase<Derived>& M) {
  return (M.array() * typename Derived::Scalar(0)).sum() == typename Derived::Scalar(0);
}

/// 2^-k with x * 2^-k in [0.5, 1) for finite x > 0 (clamped to the normal
/// range): exact scaling that removes overflow/underflow of |M|^2, det M.
inline double pow2_inverse_scale(double x) {
  std::uint64_t bits;
  std::memcpy(&bits, &x, sizeof bits);
  std::int64_t e = static_cast<std::int64_t>((bits >> 52) & 0x7ff);
  std::int64_t f = 2045 - e;
  f = f < 1 ? 1 : (f > 2046 ? 2046 : f);
  const std::uint64_t out = static_cast<std::uint64_t>(f) << 52;
  double r;
  std::memcpy(&r, &out, sizeof r);
  return r;
}

/// Scales M by pow2_inverse_scale(max |M_ij|). Returns false for the zero matrix.
template <int Dim>
inline bool scale_pow2(Eigen::Matrix<double, Dim, Dim>& M) {
  const double mx = M.cwiseAbs().maxCoeff();
  if (!(mx > 0)) return false;
  M *= pow2_inverse_scale(mx);
  return true;
}

/// Reference: Eigen::JacobiSVD with the sign fix R = U diag(1, .., sign det(U V^T)) V^T.
template <class Scalar, int Dim>
inline Eigen::Matrix<Scalar, Dim, Dim> rotation_jacobi_svd(const Eigen::Matrix<Scalar, Dim, Dim>& M) {
  using Mat = Eigen::Matrix<Scalar, Dim, Dim>;
  Eigen::JacobiSVD<Mat> svd(M, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Mat U = svd.matrixU();
  const Mat V = svd.matrixV();
  if ((U * V.transpose()).determinant() < Scalar(0)) U.col(Dim - 1) *= Scalar(-1);
  return U * V.transpose();
}

/// Row-major copy into the lane array used by the quaternion kernels.
inline void to_row_major(const Mat3d& M, double (&m)[9]) {
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) m[3 * i + j] = M(i, j);
}
inline Mat3d from_row_major(const double (&r)[9]) {
  Mat3d R;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) R(i, j) = r[3 * i + j];
  return R;
}


/// Unchecked QCP on a scaled M (max |M_ij| ~ 1). Returns true when certified.
inline bool rotation_qcp_scaled(const Mat3d& Ms, Mat3d& R, int* iterations = nullptr) {
  double m[9];
  to_row_major(Ms, m);
  QcpLanes<double> out;
  const bool ok = qcp_kernel(m, kQcpMaxIter, kQcpStepTol2, kQcpCertTol, out);
  R = from_row_major(out.r);
  if (iterations) *iterations = out.iterations;
  return ok;
}

/// Special inputs shared by every 3D/2D method: NaN/Inf and zero give identity.
template <int Dim>
inline bool special_input(const Eigen::Matrix<double, Dim, Dim>& M, Eigen::Matrix<double, Dim, Dim>& R,
                          RotationPath& path) {
  if (!all_finite(M)) {
    R.setIdentity();
    path = RotationPath::NonFinite;
    return true;
  }
  if (!(M.cwiseAbs().maxCoeff() > 0)) {
    R.setIdentity();
    path = RotationPath::Zero;
    return true;
  }
  return false;
}

/// Shared prologue: true (R = identity) for NaN/Inf or zero M, else Ms = M
/// scaled by a power of two.
inline bool special_or_scaled(const Mat3d& M, Mat3d& R, Mat3d& Ms) {
  RotationPath path;
  if (special_input<3>(M, R, path)) return true;
  Ms = M;
  scale_pow2<3>(Ms);
  return false;
}

/// Fast 3D method: QCP (Theobald 2005) on M (power-of-two scaled outside
/// (1e-30, 1e30)), accepted
/// when its certificate holds, else the JacobiSVD reference. One pass over M
/// does the finiteness test (0 * x != 0 for NaN/Inf), the max and the copy.
inline Mat3d rotation_fast3(const Mat3d& M, RotationPath& path) {
  double m[9];
  double zero = 0, mx = 0;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) {
      const double v = M(i, j);
      m[3 * i + j] = v;
      zero += v * 0.0;
      mx = vmax(mx, vabs(v));
    }
  if (zero != 0 || !(mx > 0)) {
    path = zero != 0 ? RotationPath::NonFinite : RotationPath::Zero;
    return Mat3d::Identity();
  }
  // the kernel's products reach |M|^6: within (1e-30, 1e30) no scaling is
  // needed, which keeps the max/scale chain off the critical path
  double sc = 1;
  if (!(mx > 1e-30 && mx < 1e30)) {
    sc = pow2_inverse_scale(mx);
    for (double& v : m) v *= sc;
  }
  double r[9];
  if (qcp_fast_at(simd_level(), m, r)) {
    path = RotationPath::Fast;
    return from_row_major(r);
  }
  path = RotationPath::Fallback;
  return rotation_jacobi_svd<double, 3>(Mat3d(M * sc));
}

/// QCP without the certificate/fallback (documented approximate: fails on
/// clustered top eigenvalues of K). Kept as the accuracy baseline that Fast is
/// compared with.
inline Mat3d rotation_qcp_unchecked(const Mat3d& M) {
  Mat3d R, Ms;
  if (special_or_scaled(M, R, Ms)) return R;
  rotation_qcp_scaled(Ms, R);
  return R;
}

/// Horn 1987: dominant eigenvector of K by cyclic Jacobi on the 4x4
/// (symmetric_eigen_jacobi): robust for repeated eigenvalues, slower than QCP.
inline Mat3d rotation_horn_jacobi(const Mat3d& M) {
  Mat3d R, Ms;
  if (special_or_scaled(M, R, Ms)) return R;
  double m[9], k[10];
  to_row_major(Ms, m);
  horn_matrix<double>(m, k);
  double a[4][4] = {{k[0], k[1], k[2], k[3]}, {k[1], k[4], k[5], k[6]}, {k[2], k[5], k[7], k[8]},
                    {k[3], k[6], k[8], k[9]}};
  double v[4][4];
  symmetric_eigen_jacobi(a, v);  // finite input: at worst the last sweep's estimate
  int best = 0;
  for (int i = 1; i < 4; ++i)
    if (a[i][i] > a[best][best]) best = i;
  const double q[4] = {v[0][best], v[1][best], v[2][best], v[3][best]};
  double r[9];
  quaternion_to_matrix<double>(q, r);
  return from_row_major(r);
}

/// Quaternion (w, x, y, z) of a rotation matrix (Shepperd 1978: the largest of
/// the four squared components first, which keeps it accurate near pi).
inline Eigen::Vector4d matrix_to_quaternion(const Mat3d& R) {
  const double t = R.trace();
  Eigen::Vector4d q;
  if (t >= R(0, 0) && t >= R(1, 1) && t >= R(2, 2)) {
    q << 1 + t, R(2, 1) - R(1, 2), R(0, 2) - R(2, 0), R(1, 0) - R(0, 1);
  } else if (R(0, 0) >= R(1, 1) && R(0, 0) >= R(2, 2)) {
    q << R(2, 1) - R(1, 2), 1 + 2 * R(0, 0) - t, R(0, 1) + R(1, 0), R(0, 2) + R(2, 0);
  } else if (R(1, 1) >= R(2, 2)) {
    q << R(0, 2) - R(2, 0), R(0, 1) + R(1, 0), 1 + 2 * R(1, 1) - t, R(1, 2) + R(2, 1);
  } else {
    q << R(1, 0) - R(0, 1), R(0, 2) + R(2, 0), R(1, 2) + R(2, 1), 1 + 2 * R(2, 2) - t;
  }
  return q.normalized();
}

inline Mat3d quaternion_matrix(const Eigen::Vector4d& q) {
  const double qa[4] = {q(0), q(1), q(2), q(3)};
  double r[9];
  quaternion_to_matrix<double>(qa, r);
  return from_row_major(r);
}

/// Mueller, Chentanez, Kim, Macklin 2016, "A Robust Method to Extract the
/// Rotational Part of Deformations", eq. 7: w = sum_i r_i x m_i / (|sum_i r_i . m_i| + eps),
/// q <- exp(w) q. Approximate by design: `max_iter` steps or |w| < 1e-12.
/// Starts from q (identity for the cold use). Always a proper rotation.
inline Mat3d rotation_mueller(const Mat3d& M, Eigen::Vector4d q, int max_iter, int* iterations = nullptr) {
  Mat3d R, Ms;
  if (special_or_scaled(M, R, Ms)) return R;
  R = quaternion_matrix(q);
  int it = 0;
  for (; it < max_iter; ++it) {
    Eigen::Vector3d w = Eigen::Vector3d::Zero();
    double dot = 0;
    for (int i = 0; i < 3; ++i) {
      w += R.col(i).cross(Ms.col(i));
      dot += R.col(i).dot(Ms.col(i));
    }
    w /= std::fabs(dot) + 1e-9;
    const double angle = w.norm();
    if (!(angle >= 1e-12)) break;  // also stops on NaN
    // exact exp(w) as a left-multiplied quaternion
    const double h = 0.5 * angle, s = std::sin(h) / angle;
    const Eigen::Vector4d e(std::cos(h), s * w(0), s * w(1), s * w(2));
    q = Eigen::Vector4d(e(0) * q(0) - e(1) * q(1) - e(2) * q(2) - e(3) * q(3),
                        e(0) * q(1) + e(1) * q(0) + e(2) * q(3) - e(3) * q(2),
                        e(0) * q(2) - e(1) * q(3) + e(2) * q(0) + e(3) * q(1),
                        e(0) * q(3) + e(1) * q(2) - e(2) * q(1) + e(3) * q(0))
            .normalized();
    R = quaternion_matrix(q);
  }
  if (iterations) *iterations = it;
  return R;
}


/// Warm start from R_prev (warm_kernel: one solve, one Newton step, certified).
/// Returns false (the caller runs the cold method) when R_prev is not
/// orthonormal within `orth_tol`, M is zero or not finite, or the certificate
/// fails (R_prev too far from the optimum, clustered eigenvalues of K).
inline bool rotation_warm3(const Mat3d& M, const Mat3d& R_prev, Mat3d& R, double orth_tol) {
  const double *m = M.data(), *p = R_prev.data();
  double mx = 0;
  for (int k = 0; k < 9; ++k) mx = vmax(mx, vabs(m[k]));
  // warm_kernel's safe range for M, one branch (NaN fails it); a P far from
  // orthonormal fails the kernel's own test (|P| > 1e154 may flag overflow)
  if (!(mx > 1e-30 && mx < 1e30)) return false;
  double r[9];  // R may alias M or R_prev
  if (!qcp_warm_at(simd_level(), m, p, orth_tol, r)) return false;
  for (int k = 0; k < 9; ++k) R.data()[k] = r[k];
  return true;
}

/// Orthonormality R_prev must have for the warm start: the Scalar's rounding.
template <class Scalar>
constexpr double warm_orth_tol() {
  return std::is_same<Scalar, double>::value ? 1e-14 : 1e-6;
}

/// Warm start if certified, else the cold Fast method (Scalar in {float, double}).
template <class Scalar>
inline Eigen::Matrix<Scalar, 3, 3> rotation_warm_or_cold3(const Eigen::Matrix<Scalar, 3, 3>& M,
                                                         const Eigen::Matrix<Scalar, 3, 3>& R_prev) {
  Mat3d R;
  if constexpr (std::is_same<Scalar, double>::value) {
    if (!rotation_warm3(M, R_prev, R, warm_orth_tol<Scalar>())) {
      RotationPath path;
      R = rotation_fast3(M, path);
    }
  } else {
    const Mat3d Md = M.template cast<double>();
    if (!rotation_warm3(Md, R_prev.template cast<double>(), R, warm_orth_tol<Scalar>())) {
      RotationPath path;
      R = rotation_fast3(Md, path);
    }
  }
  return R.template cast<Scalar>();
}

/// 2D closed form: tr(R^T M) = c (m00 + m11) + s (m10 - m01) for R = [c -s; s c],
/// so (c, s) is the unit vector along (x, y) = (m00 + m11, m10 - m01), with M
/// scaled by a power of two first (the sums overflow near DBL_MAX). Identity
/// when (x, y) = 0 (every rotation optimal) or M is not finite.
inline Mat2d rotation_closed2(const Mat2d& M) {
  if (!M.allFinite()) return Mat2d::Identity();
  Mat2d Ms = M;
  if (!scale_pow2<2>(Ms)) return Mat2d::Identity();
  const double x = Ms(0, 0) + Ms(1, 1), y = Ms(1, 0) - Ms(0, 1);
  const double len2 = x * x + y * y;
  if (!(len2 > 0)) return Mat2d::Identity();  // every rotation is optimal
  const double inv = 1.0 / std::sqrt(len2);
  const double c = x * inv, s = y * inv;
  Mat2d R;
  R << c, -s, s, c;
  return R;
}

}  // namespace deform::detail
