// Closest rotation of a 3x3 matrix via Horn's quaternion matrix and a Newton
// iteration on its characteristic polynomial (QCP). Written once over a
// "lane" type V (detail/rotation/qcp_lanes.hpp): plain double here (the
// scalar path), and each SIMD level's lanes in detail/rotation/simd.hpp (the
// batch path), so all share every formula.
#pragma once

#include <cmath>
#include <limits>

#include "deform/detail/common/simd_level.hpp"

#if defined(__GNUC__) || defined(__clang__)
#define DEFORM_ROTATION_INLINE inline __attribute__((always_inline))
#define DEFORM_ROTATION_NOINLINE inline __attribute__((noinline))
#else
#define DEFORM_ROTATION_INLINE inline
#define DEFORM_ROTATION_NOINLINE inline
#endif

namespace deform::detail {

// Scalar lane operations; SIMD wrappers provide the same names.
inline double select(bool m, double a, double b) { return m ? a : b; }
inline bool any_of(bool m) { return m; }
inline double vmax(double a, double b) { return a > b ? a : b; }
inline double vabs(double a) { return std::fabs(a); }
inline double vsqrt(double a) { return std::sqrt(a); }
inline bool all_of(bool m) { return m; }
/// sqrt(a) for a >= 0, never below it by more than rounding (SIMD lanes may
/// return an approximation from above; callers only need an upper bound).
inline double vsqrt_up(double a) { return std::sqrt(a); }

/// Certificate tolerance of the QCP fast path, relative to |M|_F: accept when
/// |lambda_newton - tr(R^T M)| <= tol |M|_F. lambda_newton >= lambda_max up to
/// rounding (Newton from above), so this bounds the suboptimality.
constexpr double kQcpCertTol = 2e-14;
constexpr double kQcpStepTol = 1e-8;   ///< first try: stop after a step below this (relative);
                                       ///< quadratic convergence leaves ~1e-14
constexpr double kQcpStepTol2 = 1e-13; ///< second try (certificate failed): run to rounding
constexpr int kQcpMaxIter = 16;        ///< cap per try: clustered roots converge linearly
/// Float batches round the result to float (relative error ~6e-8), so their
/// double lanes stop Newton after a relative step below 1e-5 (quadratic
/// convergence leaves ~1e-10) and certify to 1e-8 |M|_F; failing lanes still
/// get the full double path.
constexpr double kQcpStepTolFloat = 1e-5;
constexpr double kQcpCertTolFloat = 1e-8;

/// Certificate tolerance of the warm start: relative suboptimality bound
/// (Kato-Temple, see warm_kernel) <= this times |M|_F.
constexpr double kWarmSubTol = 1e-15;

#define DEFORM_ROTATION_LANE_BODY
#include "deform/detail/rotation/qcp_lanes.hpp"  // the kernels over V, for V = double
#undef DEFORM_ROTATION_LANE_BODY

}  // namespace deform::detail

// The same kernels compiled for each SIMD level (detail/common/simd_level.hpp):
// the batch lanes of detail/rotation/simd.hpp instantiate them there, and
// the single-matrix kernels below run there too (FMA, wider encodings).
#ifdef DEFORM_SIMD_X86
#define DEFORM_ROTATION_LANE_BODY
DEFORM_SIMD_BEGIN_AVX2
namespace deform::detail::avx2 {
#include "deform/detail/rotation/qcp_lanes.hpp"
}  // namespace deform::detail::avx2
DEFORM_SIMD_END
DEFORM_SIMD_BEGIN_AVX512
namespace deform::detail::avx512 {
#include "deform/detail/rotation/qcp_lanes.hpp"
}  // namespace deform::detail::avx512
DEFORM_SIMD_END
#undef DEFORM_ROTATION_LANE_BODY
#endif

namespace deform::detail {

/// qcp_fast (qcp_lanes.hpp) compiled for `level`.
inline bool qcp_fast_at(SimdLevel level, const double (&m)[9], double (&r)[9]) {
#ifdef DEFORM_SIMD_X86
  if (level == SimdLevel::Avx512) return avx512::qcp_fast(m, r);
  if (level == SimdLevel::Avx2) return avx2::qcp_fast(m, r);
#endif
  (void)level;
  return qcp_fast(m, r);
}

/// qcp_warm (qcp_lanes.hpp) compiled for `level`.
inline bool qcp_warm_at(SimdLevel level, const double* m, const double* p, double orth_tol, double (&r)[9]) {
#ifdef DEFORM_SIMD_X86
  if (level == SimdLevel::Avx512) return avx512::qcp_warm(m, p, orth_tol, r);
  if (level == SimdLevel::Avx2) return avx2::qcp_warm(m, p, orth_tol, r);
#endif
  (void)level;
  return qcp_warm(m, p, orth_tol, r);
}

}  // namespace deform::detail
