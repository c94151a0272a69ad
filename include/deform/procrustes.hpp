// Procrustes: the closest rotation to a matrix and the weighted rigid fit.
//
// closest rotation: R = argmax tr(R^T M) over rotations (det R = +1), i.e.
// argmin |R A - B|_F for M = B A^T; R = U diag(1, .., 1, sign det(U V^T)) V^T
// for M = U S V^T.
//
// Methods (accuracy: |R^T R - I|_F, |det R - 1| and the suboptimality
// (tr_opt - tr(R^T M)) / |M|_F are <= 1e-13 in double, 1e-5 in float, on every
// input class of tests/procrustes_test.cpp, unless marked approximate):
//  - JacobiSvd: Eigen::JacobiSVD + sign fix. The reference.
//  - Fast: 3D: QCP (Theobald 2005) on Horn's quaternion matrix with a
//    certificate |lambda_newton - tr(R^T M)| <= 2e-14 |M|_F, else JacobiSvd;
//    2D: closed form. Float input is computed in double.
//  - HornJacobi: Horn's quaternion by cyclic Jacobi on the 4x4 (robust, slower).
//  - QcpUnchecked: QCP without the certificate. APPROXIMATE (wrong on -I,
//    rank 1, det < 0 with s2 = s3, ...). For comparison.
//  - Mueller: Mueller et al. 2016 from identity, 20 iterations. APPROXIMATE
//    (stalls at saddles such as pi rotations); always a proper rotation.
// 2D: every method except JacobiSvd uses the closed form.
//
// Non-finite input (NaN/Inf anywhere in M): every method returns the identity
// in finite time; the Status form reports InvalidInput. M = 0: identity (every
// rotation is optimal).
#pragma once

#include <Eigen/Core>
#include <Eigen/LU>  // determinant() of the fit's sign fix
#include <algorithm>
#include <cmath>
#include <limits>
#include <cstddef>
#include <string>
#include <type_traits>

#include "deform/detail/common/guard.hpp"
#include "deform/detail/common/parallel.hpp"
#include "deform/detail/rotation/kernels.hpp"
#include "deform/detail/rotation/simd.hpp"
#include "deform/detail/numerics/symmetric_eigen.hpp"
#include "deform/procrustes_options.hpp"
#include "deform/status.hpp"

namespace deform {

namespace detail {

template <int Dim>
inline Eigen::Matrix<double, Dim, Dim> closest_rotation_double(const Eigen::Matrix<double, Dim, Dim>& M,
                                                               RotationMethod method) {
  static_assert(Dim == 2 || Dim == 3, "closest_rotation: Dim must be 2 or 3");
  using Mat = Eigen::Matrix<double, Dim, Dim>;
  if constexpr (Dim == 3) {
    RotationPath path;
    if (method == RotationMethod::Fast) return rotation_fast3(M, path);  // checks M itself
  } else {
    if (method != RotationMethod::JacobiSvd) return rotation_closed2(M);  // checks M itself
  }
  if (!all_finite(M)) return Mat::Identity();
  if constexpr (Dim == 2) {
    return rotation_jacobi_svd<double, 2>(M);
  } else {
    switch (method) {
      case RotationMethod::JacobiSvd: return rotation_jacobi_svd<double, 3>(M);
      case RotationMethod::HornJacobi: return rotation_horn_jacobi(M);
      case RotationMethod::QcpUnchecked: return rotation_qcp_unchecked(M);
      case RotationMethod::Mueller: return rotation_mueller(M, Eigen::Vector4d(1, 0, 0, 0), 20);
      case RotationMethod::Fast: break;
    }
    return Mat::Identity();  // unreachable: Fast returned above
  }
}

}  // namespace detail

/// R = argmax tr(R^T M) over rotations. M, R: Dim by Dim, Dim in {2, 3},
/// Scalar in {float, double}. Never throws; NaN/Inf input gives the identity.
template <class Scalar, int Dim>
Eigen::Matrix<Scalar, Dim, Dim> closest_rotation(const Eigen::Matrix<Scalar, Dim, Dim>& M,
                                                 RotationMethod method = RotationMethod::Fast) {
  static_assert(std::is_floating_point<Scalar>::value, "closest_rotation: Scalar must be float or double");
  if constexpr (std::is_same<Scalar, double>::value) {
    return detail::closest_rotation_double<Dim>(M, method);
  } else {
    return detail::closest_rotation_double<Dim>(M.template cast<double>(), method).template cast<Scalar>();
  }
}

/// Status form: R_out = closest_rotation(M, method). Returns InvalidInput
/// (naming the first non-finite entry) and leaves R_out unchanged for NaN/Inf.
template <class Scalar, int Dim>
Status closest_rotation(const Eigen::Matrix<Scalar, Dim, Dim>& M, Eigen::Matrix<Scalar, Dim, Dim>& R_out,
                        RotationMethod method = RotationMethod::Fast) {
  return detail::guarded([&]() -> Status {
    for (int j = 0; j < Dim; ++j)
      for (int i = 0; i < Dim; ++i)
        if (!std::isfinite(M(i, j)))
          return Status::invalid_input("closest_rotation: M(" + std::to_string(i) + ", " + std::to_string(j) +
                                       ") is not finite");
    R_out = closest_rotation<Scalar, Dim>(M, method);
    return Status::Ok();
  });
}

/// Batch form: R[i] = closest_rotation(M[i], method) for i < n (M and R are
/// arrays of n matrices; they may alias). With method Fast, 3D, on a CPU with
/// AVX2 or AVX-512 (chosen at run time, whatever -march built the caller:
/// deform::simd_isa(), deform/simd.hpp), 4 or 8 matrices are processed per
/// SIMD group, two groups side by side where there are enough (QCP in
/// double lanes, the certificate per lane, failing lanes redone by the
/// scalar path), so every element meets the same bar as the scalar call. Float batches certify each lane to 1e-8 |M|_F before rounding to
/// float (kQcpCertTolFloat), which needs fewer Newton steps. `threads` > 1
/// splits the range over the library's worker threads (from 512 matrices a
/// thread); the first such call starts the workers.
template <class Scalar, int Dim>
void closest_rotations(const Eigen::Matrix<Scalar, Dim, Dim>* M, Eigen::Matrix<Scalar, Dim, Dim>* R,
                       std::size_t n, RotationMethod method = RotationMethod::Fast, int threads = 1) {
  auto range = [&](std::size_t b, std::size_t e) {
    if constexpr (Dim == 3) {
      if (method == RotationMethod::Fast) {
        detail::closest_rotations_fast3<Scalar>(M + b, R + b, e - b);
        return;
      }
    }
    for (std::size_t i = b; i < e; ++i) R[i] = closest_rotation<Scalar, Dim>(M[i], method);
  };
  // Parts are int-indexed: a batch beyond 2^30 matrices runs its tail on the caller.
  const std::size_t split = std::min<std::size_t>(n, std::size_t(1) << 30);
  if (threads > 1) detail::reserve_threads(threads);
  detail::parallel_chunks(static_cast<int>(split), threads,
                          [&](int b, int e) { range(static_cast<std::size_t>(b), static_cast<std::size_t>(e)); });
  if (split < n) range(split, n);
}

/// Warm-started form for callers holding last step's rotation R_prev (ARAP
/// local steps, shape matching): with S = R_prev^T M, one 3x3 solve and one
/// Newton step on Horn's eigen-equation in the coordinates q = (1, v)
/// (detail::warm_kernel; 2D is the closed form anyway). Safeguard: R_prev
/// orthonormal (1e-14 double, 1e-6 float) and a Kato-Temple certificate that
/// bounds the suboptimality by 1e-15 |M|_F; else the cold Fast method runs,
/// so the result is never worse than cold. Same bar as Fast.
template <class Scalar, int Dim>
Eigen::Matrix<Scalar, Dim, Dim> closest_rotation_warm(const Eigen::Matrix<Scalar, Dim, Dim>& M,
                                                      const Eigen::Matrix<Scalar, Dim, Dim>& R_prev) {
  static_assert(std::is_floating_point<Scalar>::value, "closest_rotation_warm: Scalar must be float or double");
  if constexpr (Dim == 3) {
    return detail::rotation_warm_or_cold3<Scalar>(M, R_prev);
  } else {
    (void)R_prev;
    return closest_rotation<Scalar, Dim>(M, RotationMethod::Fast);
  }
}

/// Batch warm start: R_inout holds last step's rotations on entry (n of them;
/// M and R_inout may be the same array). 3D on AVX2/AVX-512 CPUs: the warm kernel on
/// SIMD lanes (as closest_rotations), each element certified or redone cold.
template <class Scalar, int Dim>
void closest_rotations_warm(const Eigen::Matrix<Scalar, Dim, Dim>* M, Eigen::Matrix<Scalar, Dim, Dim>* R_inout,
                            std::size_t n) {
  if constexpr (Dim == 3) {
    detail::closest_rotations_warm3<Scalar>(M, R_inout, n);
  } else {
    for (std::size_t i = 0; i < n; ++i) R_inout[i] = closest_rotation_warm<Scalar, Dim>(M[i], R_inout[i]);
  }
}

/// Mueller et al. 2016's iteration warm-started from R_prev, `max_iter` steps
/// (APPROXIMATE; a proper rotation always, finite time always). 3D only.
template <class Scalar>
Eigen::Matrix<Scalar, 3, 3> closest_rotation_mueller(const Eigen::Matrix<Scalar, 3, 3>& M,
                                                     const Eigen::Matrix<Scalar, 3, 3>& R_prev, int max_iter = 20) {
  const detail::Mat3d Rp = R_prev.template cast<double>();
  if (!detail::all_finite(Rp)) return Eigen::Matrix<Scalar, 3, 3>::Identity();
  return detail::rotation_mueller(M.template cast<double>(), detail::matrix_to_quaternion(Rp), max_iter)
      .template cast<Scalar>();
}

/// Options of fit_rigid.
struct RigidFitOptions {
  RotationMethod method = RotationMethod::Fast;  ///< closest-rotation method; default Fast
  bool with_scale = false;                       ///< also fit a uniform scale s > 0; default false (s = 1)
};

/// Result of fit_rigid: b_i ~ scale * R a_i + t.
template <class Scalar, int Dim>
struct RigidFit {
  Eigen::Matrix<Scalar, Dim, Dim> R = Eigen::Matrix<Scalar, Dim, Dim>::Identity();  ///< rotation, det +1
  Eigen::Matrix<Scalar, Dim, 1> t = Eigen::Matrix<Scalar, Dim, 1>::Zero();         ///< translation
  Scalar scale = Scalar(1);   ///< uniform scale (1 unless with_scale)
  Scalar residual = Scalar(0);  ///< sum_i w_i |scale R a_i + t - b_i|^2
  bool degenerate = false;    ///< rotation not unique: fewer than Dim non-collinear points
                              ///< (3D: all collinear; 2D: all coincident) in A or B, or
                              ///< a flat optimum (M = 0, or a rank-deficient M); R is
                              ///< still a valid rotation (a minimizer)
  int iterations = 1;         ///< closed-form solve: always 1
  Status status;              ///< InvalidInput for bad shapes/weights/non-finite data
};

/// Weighted rigid (optionally similarity) fit: R, t (, s) = argmin
/// sum_i w_i |s R a_i + t - b_i|^2 (Umeyama 1991, eqs. 34-42: t = b_cg - s R a_cg,
/// M = sum_i w_i (b_i - b_cg)(a_i - a_cg)^T, s = tr(R^T M) / sum_i w_i |a_i - a_cg|^2).
/// A, B: #points by Dim (rows are points); w: #points, nonnegative, not all
/// zero (empty: all ones). On InvalidInput the result holds identity/zero.
template <class DerivedA, class DerivedB, class DerivedW>
RigidFit<typename DerivedA::Scalar, DerivedA::ColsAtCompileTime> fit_rigid(
    const Eigen::MatrixBase<DerivedA>& A, const Eigen::MatrixBase<DerivedB>& B, const Eigen::MatrixBase<DerivedW>& w,
    const RigidFitOptions& options = {}) {
  using Scalar = typename DerivedA::Scalar;
  constexpr int Dim = DerivedA::ColsAtCompileTime;
  static_assert(Dim == 2 || Dim == 3, "fit_rigid: A must have 2 or 3 columns at compile time");
  static_assert(int(DerivedB::ColsAtCompileTime) == Dim, "fit_rigid: A and B must have the same columns");
  using MatD = Eigen::Matrix<double, Dim, Dim>;
  using VecD = Eigen::Matrix<double, Dim, 1>;
  RigidFit<Scalar, Dim> fit;
  fit.status = detail::guarded([&]() -> Status {
    const Eigen::Index n = A.rows();
    if (B.rows() != n)
      return Status::invalid_input("fit_rigid: A has " + std::to_string(n) + " rows, B has " +
                                   std::to_string(B.rows()));
    if (w.size() != 0 && w.size() != n)
      return Status::invalid_input("fit_rigid: w has " + std::to_string(w.size()) + " entries, expected " +
                                   std::to_string(n));
    if (n == 0) return Status::invalid_input("fit_rigid: no points");
    auto weight = [&](Eigen::Index i) { return w.size() == 0 ? 1.0 : double(w(i)); };
    // The sums run on w / max w and on points scaled by powers of two to at
    // most about 1, so that no finite input overflows or underflows them
    // (exact scalings: the fit of the scaled data maps back exactly).
    double wmax = 0, amax = 0, bmax = 0;
    for (Eigen::Index i = 0; i < n; ++i) {
      const double wi = weight(i);
      if (!(wi >= 0) || !std::isfinite(wi))
        return Status::invalid_input("fit_rigid: weight " + std::to_string(i) + " is negative or not finite");
      const VecD a = A.row(i).transpose().template cast<double>(), b = B.row(i).transpose().template cast<double>();
      if (!a.allFinite() || !b.allFinite())
        return Status::invalid_input("fit_rigid: point " + std::to_string(i) + " is not finite");
      wmax = std::max(wmax, wi);
      amax = std::max(amax, a.cwiseAbs().maxCoeff());
      bmax = std::max(bmax, b.cwiseAbs().maxCoeff());
    }
    if (!(wmax > 0)) return Status::invalid_input("fit_rigid: all weights are zero");
    const double inv_w = 1.0 / wmax;
    const double ka = amax > 0 ? detail::pow2_inverse_scale(amax) : 1.0, kb = bmax > 0 ? detail::pow2_inverse_scale(bmax) : 1.0;
    auto wt = [&](Eigen::Index i) { return weight(i) * inv_w; };
    auto pa = [&](Eigen::Index i) { return VecD(ka * A.row(i).transpose().template cast<double>()); };
    auto pb = [&](Eigen::Index i) { return VecD(kb * B.row(i).transpose().template cast<double>()); };
    double wsum = 0;
    VecD ac = VecD::Zero(), bc = VecD::Zero();
    double moment_a = 0, moment_b = 0;  // sum w |a|^2, uncentred: the scale of "coincident"
    for (Eigen::Index i = 0; i < n; ++i) {
      const double wi = wt(i);
      const VecD a = pa(i), b = pb(i);
      wsum += wi;
      ac += wi * a;
      bc += wi * b;
      moment_a += wi * a.squaredNorm();
      moment_b += wi * b.squaredNorm();
    }
    ac /= wsum;
    bc /= wsum;
    MatD M = MatD::Zero(), CA = MatD::Zero(), CB = MatD::Zero();
    for (Eigen::Index i = 0; i < n; ++i) {
      const double wi = wt(i);
      const VecD a = pa(i) - ac, b = pb(i) - bc;
      M.noalias() += wi * b * a.transpose();
      CA.noalias() += wi * a * a.transpose();
      CB.noalias() += wi * b * b.transpose();
    }
    const MatD R = detail::closest_rotation_double<Dim>(M, options.method);
    // Umeyama's scale (in the scaled units b' ~ s' R a', s = s' ka / kb) and
    // translation, back in the caller's units
    const double ta = CA.trace(), tr_RM = (R.transpose() * M).trace();
    double s_fit = 1;
    if (options.with_scale && ta > 0) s_fit = std::fmax(tr_RM / ta, 0.0) * ka / kb;
    const VecD t = bc / kb - s_fit * R * (ac / ka);
    // residual = sum w |s R a + t - b|^2, each term scaled by kb before squaring
    double res = 0;
    for (Eigen::Index i = 0; i < n; ++i) {
      const VecD a = A.row(i).transpose().template cast<double>(), b = B.row(i).transpose().template cast<double>();
      res += wt(i) * (kb * (s_fit * R * a + t - b)).squaredNorm();
    }
    fit.R = R.template cast<Scalar>();
    fit.t = t.template cast<Scalar>();
    fit.scale = Scalar(s_fit);
    fit.residual = Scalar(res * wmax / kb / kb);
    // The rotation is unique where the maximum of tr(R^T M) is strict: its
    // second derivative about R, sigma_2 + sigma_3 (3D; with det M's sign) or
    // sigma_1 + sigma_2 (2D), is positive. Both are read off S = R^T M, which
    // is symmetric at the optimum, against Cauchy-Schwarz's bound on tr(R^T M).
    const double bound = std::sqrt(std::fmax(ta, 0.0) * std::fmax(CB.trace(), 0.0));
    const double tol = 64 * std::numeric_limits<double>::epsilon() * double(std::max<Eigen::Index>(n, 16)) * bound;
    double curvature = tr_RM;  // 2D: sigma_1 + d sigma_2
    if constexpr (Dim == 3) {
      double sym[3][3];
      const MatD S = R.transpose() * M;
      for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) sym[i][j] = 0.5 * (S(i, j) + S(j, i));
      detail::symmetric_eigen_jacobi<3>(sym, nullptr);
      curvature = tr_RM - std::max({sym[0][0], sym[1][1], sym[2][2]});  // sigma_2 + d sigma_3
    }
    fit.degenerate = detail::spans_too_little<Dim>(CA, moment_a) || detail::spans_too_little<Dim>(CB, moment_b) ||
                     !(curvature > tol);
    return Status::Ok();
  });
  return fit;
}

/// Unweighted / method-only overloads.
template <class DerivedA, class DerivedB>
RigidFit<typename DerivedA::Scalar, DerivedA::ColsAtCompileTime> fit_rigid(const Eigen::MatrixBase<DerivedA>& A,
                                                                          const Eigen::MatrixBase<DerivedB>& B,
                                                                          RotationMethod method = RotationMethod::Fast) {
  RigidFitOptions opt;
  opt.method = method;
  return fit_rigid(A, B, Eigen::Matrix<typename DerivedA::Scalar, Eigen::Dynamic, 1>(), opt);
}

/// Weighted fit with only the rotation method chosen (w: #points weights).
template <class DerivedA, class DerivedB, class DerivedW>
RigidFit<typename DerivedA::Scalar, DerivedA::ColsAtCompileTime> fit_rigid(const Eigen::MatrixBase<DerivedA>& A,
                                                                          const Eigen::MatrixBase<DerivedB>& B,
                                                                          const Eigen::MatrixBase<DerivedW>& w,
                                                                          RotationMethod method) {
  RigidFitOptions opt;
  opt.method = method;
  return fit_rigid(A, B, w, opt);
}

}  // namespace deform
