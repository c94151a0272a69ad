// Batch closest rotations (3D, Fast): the QCP kernel of rotation_quat.hpp run
// on SIMD lanes (AVX-512: 8 doubles, AVX2: 4 doubles; chosen at compile time),
// with the same per-lane certificate as the scalar path. Lanes that fail it,
// or hold NaN/Inf/zero input, are redone by the scalar path, so every element
// meets the scalar bar. Without AVX2 the portable scalar loop is used.
// Float input is widened to double lanes: the bar then has ample headroom.
#pragma once

#include <Eigen/Core>
#include <cstddef>

#if defined(__AVX512F__) || defined(__AVX2__)
#include <immintrin.h>
#endif

#include "deform/detail/rotation_kernels.hpp"

namespace deform::detail {

#if defined(__AVX512F__)
/// 8 double lanes. Masks are __mmask8.
struct SimdD {
  __m512d v;
  static constexpr int width = 8;
  SimdD() = default;
  SimdD(double x) : v(_mm512_set1_pd(x)) {}  // NOLINT: implicit broadcast keeps the kernel generic
  explicit SimdD(__m512d x) : v(x) {}
  static SimdD load(const double* p) { return SimdD(_mm512_loadu_pd(p)); }
  void store(double* p) const { _mm512_storeu_pd(p, v); }
};
struct SimdMask {
  __mmask8 m;
};
inline SimdMask operator&(SimdMask a, SimdMask b) { return {static_cast<__mmask8>(a.m & b.m)}; }
inline SimdMask operator<(SimdD a, SimdD b) { return {_mm512_cmp_pd_mask(a.v, b.v, _CMP_LT_OQ)}; }
inline SimdMask operator<=(SimdD a, SimdD b) { return {_mm512_cmp_pd_mask(a.v, b.v, _CMP_LE_OQ)}; }
inline SimdMask operator>(SimdD a, SimdD b) { return {_mm512_cmp_pd_mask(a.v, b.v, _CMP_GT_OQ)}; }
inline SimdMask operator==(SimdD a, SimdD b) { return {_mm512_cmp_pd_mask(a.v, b.v, _CMP_EQ_OQ)}; }
inline SimdD operator+(SimdD a, SimdD b) { return SimdD(_mm512_add_pd(a.v, b.v)); }
inline SimdD operator-(SimdD a, SimdD b) { return SimdD(_mm512_sub_pd(a.v, b.v)); }
inline SimdD operator*(SimdD a, SimdD b) { return SimdD(_mm512_mul_pd(a.v, b.v)); }
inline SimdD operator/(SimdD a, SimdD b) { return SimdD(_mm512_div_pd(a.v, b.v)); }
inline SimdD operator-(SimdD a) { return SimdD(_mm512_sub_pd(_mm512_setzero_pd(), a.v)); }
inline SimdD select(SimdMask m, SimdD a, SimdD b) { return SimdD(_mm512_mask_blend_pd(m.m, b.v, a.v)); }
inline bool any_of(SimdMask m) { return m.m != 0; }
inline unsigned lane_bits(SimdMask m) { return m.m; }
// The all-lanes mask forms below compile to the plain instructions; the
// unmasked intrinsics pass _mm512_undefined_pd(), which GCC 12 flags with
// -Wuninitialized.
constexpr __mmask8 kAllLanes = 0xff;
inline SimdD vmax(SimdD a, SimdD b) { return SimdD(_mm512_mask_max_pd(a.v, kAllLanes, a.v, b.v)); }
inline SimdD vabs(SimdD a) {
  return SimdD(_mm512_castsi512_pd(
      _mm512_and_epi64(_mm512_castpd_si512(a.v), _mm512_set1_epi64(0x7fffffffffffffffLL))));
}
inline SimdD vsqrt(SimdD a) { return SimdD(_mm512_mask_sqrt_pd(a.v, kAllLanes, a.v)); }
/// 2^-(floor(log2 x) + 1) per lane (x > 0 finite), exact power of two.
inline SimdD pow2_inverse_scale(SimdD x) {
  const __m512d e = _mm512_mask_getexp_pd(x.v, kAllLanes, x.v);
  const __m512d one = _mm512_set1_pd(1.0);
  return SimdD(_mm512_mask_scalef_pd(one, kAllLanes, one, _mm512_sub_pd(_mm512_set1_pd(-1.0), e)));
}
#define DEFORM_ROTATION_SIMD 1
#elif defined(__AVX2__)
/// 4 double lanes. Masks are all-ones/all-zeros __m256d.
struct SimdD {
  __m256d v;
  static constexpr int width = 4;
  SimdD() = default;
  SimdD(double x) : v(_mm256_set1_pd(x)) {}  // NOLINT: implicit broadcast keeps the kernel generic
  explicit SimdD(__m256d x) : v(x) {}
  static SimdD load(const double* p) { return SimdD(_mm256_loadu_pd(p)); }
  void store(double* p) const { _mm256_storeu_pd(p, v); }
};
struct SimdMask {
  __m256d m;
};
inline SimdMask operator&(SimdMask a, SimdMask b) { return {_mm256_and_pd(a.m, b.m)}; }
inline SimdMask operator<(SimdD a, SimdD b) { return {_mm256_cmp_pd(a.v, b.v, _CMP_LT_OQ)}; }
inline SimdMask operator<=(SimdD a, SimdD b) { return {_mm256_cmp_pd(a.v, b.v, _CMP_LE_OQ)}; }
inline SimdMask operator>(SimdD a, SimdD b) { return {_mm256_cmp_pd(a.v, b.v, _CMP_GT_OQ)}; }
inline SimdMask operator==(SimdD a, SimdD b) { return {_mm256_cmp_pd(a.v, b.v, _CMP_EQ_OQ)}; }
inline SimdD operator+(SimdD a, SimdD b) { return SimdD(_mm256_add_pd(a.v, b.v)); }
inline SimdD operator-(SimdD a, SimdD b) { return SimdD(_mm256_sub_pd(a.v, b.v)); }
inline SimdD operator*(SimdD a, SimdD b) { return SimdD(_mm256_mul_pd(a.v, b.v)); }
inline SimdD operator/(SimdD a, SimdD b) { return SimdD(_mm256_div_pd(a.v, b.v)); }
inline SimdD operator-(SimdD a) { return SimdD(_mm256_sub_pd(_mm256_setzero_pd(), a.v)); }
inline SimdD select(SimdMask m, SimdD a, SimdD b) { return SimdD(_mm256_blendv_pd(b.v, a.v, m.m)); }
inline bool any_of(SimdMask m) { return _mm256_movemask_pd(m.m) != 0; }
inline unsigned lane_bits(SimdMask m) { return static_cast<unsigned>(_mm256_movemask_pd(m.m)); }
inline SimdD vmax(SimdD a, SimdD b) { return SimdD(_mm256_max_pd(a.v, b.v)); }
inline SimdD vabs(SimdD a) { return SimdD(_mm256_andnot_pd(_mm256_set1_pd(-0.0), a.v)); }
inline SimdD vsqrt(SimdD a) { return SimdD(_mm256_sqrt_pd(a.v)); }
/// 2^-(floor(log2 x) + 1) per lane via the exponent bits (as the scalar version).
inline SimdD pow2_inverse_scale(SimdD x) {
  const __m256i e = _mm256_and_si256(_mm256_srli_epi64(_mm256_castpd_si256(x.v), 52), _mm256_set1_epi64x(0x7ff));
  __m256i f = _mm256_sub_epi64(_mm256_set1_epi64x(2045), e);
  const __m256i lo = _mm256_set1_epi64x(1), hi = _mm256_set1_epi64x(2046);
  f = _mm256_blendv_epi8(f, lo, _mm256_cmpgt_epi64(lo, f));
  f = _mm256_blendv_epi8(f, hi, _mm256_cmpgt_epi64(f, hi));
  return SimdD(_mm256_castsi256_pd(_mm256_slli_epi64(f, 52)));
}
#define DEFORM_ROTATION_SIMD 1
#endif

#ifdef DEFORM_ROTATION_SIMD
/// Two independent registers per value: the QCP kernel is a dependent chain of
/// sqrt/div, so running two lane groups side by side doubles the work in flight.
struct SimdD2 {
  SimdD a, b;
  static constexpr int width = 2 * SimdD::width;
  SimdD2() = default;
  SimdD2(double x) : a(x), b(x) {}  // NOLINT: implicit broadcast keeps the kernel generic
  SimdD2(SimdD x, SimdD y) : a(x), b(y) {}
  static SimdD2 load(const double* p) { return {SimdD::load(p), SimdD::load(p + SimdD::width)}; }
  void store(double* p) const {
    a.store(p);
    b.store(p + SimdD::width);
  }
};
struct SimdMask2 {
  SimdMask a, b;
};
inline SimdMask2 operator&(SimdMask2 x, SimdMask2 y) { return {x.a & y.a, x.b & y.b}; }
inline SimdMask2 operator<(SimdD2 x, SimdD2 y) { return {x.a < y.a, x.b < y.b}; }
inline SimdMask2 operator<=(SimdD2 x, SimdD2 y) { return {x.a <= y.a, x.b <= y.b}; }
inline SimdMask2 operator>(SimdD2 x, SimdD2 y) { return {x.a > y.a, x.b > y.b}; }
inline SimdMask2 operator==(SimdD2 x, SimdD2 y) { return {x.a == y.a, x.b == y.b}; }
inline SimdD2 operator+(SimdD2 x, SimdD2 y) { return {x.a + y.a, x.b + y.b}; }
inline SimdD2 operator-(SimdD2 x, SimdD2 y) { return {x.a - y.a, x.b - y.b}; }
inline SimdD2 operator*(SimdD2 x, SimdD2 y) { return {x.a * y.a, x.b * y.b}; }
inline SimdD2 operator/(SimdD2 x, SimdD2 y) { return {x.a / y.a, x.b / y.b}; }
inline SimdD2 operator-(SimdD2 x) { return {-x.a, -x.b}; }
inline SimdD2 select(SimdMask2 m, SimdD2 x, SimdD2 y) { return {select(m.a, x.a, y.a), select(m.b, x.b, y.b)}; }
inline bool any_of(SimdMask2 m) { return any_of(m.a) || any_of(m.b); }
inline unsigned lane_bits(SimdMask2 m) { return lane_bits(m.a) | (lane_bits(m.b) << SimdD::width); }
inline SimdD2 vmax(SimdD2 x, SimdD2 y) { return {vmax(x.a, y.a), vmax(x.b, y.b)}; }
inline SimdD2 vabs(SimdD2 x) { return {vabs(x.a), vabs(x.b)}; }
inline SimdD2 vsqrt(SimdD2 x) { return {vsqrt(x.a), vsqrt(x.b)}; }
inline SimdD2 pow2_inverse_scale(SimdD2 x) { return {pow2_inverse_scale(x.a), pow2_inverse_scale(x.b)}; }
#endif

/// Portable path: one matrix at a time.
template <class Scalar>
inline void closest_rotations_fast3_scalar(const Eigen::Matrix<Scalar, 3, 3>* M, Eigen::Matrix<Scalar, 3, 3>* R,
                                           std::size_t n) {
  RotationPath path;
  for (std::size_t i = 0; i < n; ++i) R[i] = rotation_fast3(M[i].template cast<double>(), path).template cast<Scalar>();
}

#ifdef DEFORM_ROTATION_SIMD
/// Lane staging: out[k][l] = M[l].data()[k] (column-major entries), widened to double.
template <int W, class Scalar>
inline void stage_lanes(const Eigen::Matrix<Scalar, 3, 3>* M, double (&out)[9][W]) {
  for (int l = 0; l < W; ++l)
    for (int k = 0; k < 9; ++k) out[k][l] = double(M[l].data()[k]);
}

/// Write-back of a lane group: certified lanes (bits of `ok`) from r, the
/// others by the scalar cold Fast path on their staged input.
template <int W, class Scalar>
inline void commit_lanes(unsigned ok, const double (&r)[9][W], const double (&in)[9][W],
                         Eigen::Matrix<Scalar, 3, 3>* R) {
  for (int l = 0; l < W; ++l) {
    if (ok & (1u << l)) {
      for (int k = 0; k < 9; ++k) R[l].data()[k] = Scalar(r[k][l]);
    } else {
      Mat3d Ml;
      for (int k = 0; k < 9; ++k) Ml.data()[k] = in[k][l];
      RotationPath path;
      R[l] = rotation_fast3(Ml, path).template cast<Scalar>();
    }
  }
}

/// One lane group: V::width matrices from M, results to R (may alias M).
template <class V, class Scalar>
inline void closest_rotations_fast3_group(const Eigen::Matrix<Scalar, 3, 3>* M, Eigen::Matrix<Scalar, 3, 3>* R) {
  constexpr int W = V::width;
  alignas(64) double in[9][W];
  stage_lanes<W>(M, in);
  V m[9];  // row-major for qcp_kernel: m[3 i + j] = M(i, j) = in[i + 3 j]
  V zero(0.0), mx(0.0);
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) {
      const int k = 3 * i + j;
      m[k] = V::load(in[i + 3 * j]);
      zero = zero + m[k] * V(0.0);
      mx = vmax(mx, vabs(m[k]));
    }
  // NaN/Inf or zero lanes: compute on the identity (harmless), redo in scalar
  const auto good = (zero == V(0.0)) & (V(0.0) < mx);
  // as rotation_fast3: no scaling while every lane has max |M| in (1e-30, 1e30)
  const auto in_range = (V(1e-30) < mx) & (mx < V(1e30));
  if (lane_bits(in_range) != (1u << W) - 1) {
    const V sc = pow2_inverse_scale(select(good, mx, V(1.0)));
    for (int k = 0; k < 9; ++k) m[k] = select(good, m[k] * sc, V(k % 4 == 0 ? 1.0 : 0.0));
  }
  QcpLanes<V> out;
  qcp_kernel<V>(m, kQcpMaxIter, V(kQcpStepTol), out);
  const unsigned ok = lane_bits(good & (vabs(out.subopt) <= V(kQcpCertTol) * out.fro));
  alignas(64) double r[9][W];
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) out.r[3 * i + j].store(r[i + 3 * j]);
  commit_lanes<W>(ok, r, in, R);
}
#endif

#ifdef DEFORM_ROTATION_SIMD
/// Runs group(V{}, i) over [0, n) in lane groups of SimdD2, then SimdD;
/// returns the first index left for the scalar tail.
template <class Group>
inline std::size_t for_lane_groups(std::size_t n, Group&& group) {
  std::size_t i = 0;
  constexpr std::size_t W2 = static_cast<std::size_t>(SimdD2::width), W = static_cast<std::size_t>(SimdD::width);
  for (; i + W2 <= n; i += W2) group(SimdD2{}, i);
  for (; i + W <= n; i += W) group(SimdD{}, i);
  return i;
}
#endif

/// Batch Fast 3D: SIMD groups where compiled for them, scalar tail.
template <class Scalar>
inline void closest_rotations_fast3(const Eigen::Matrix<Scalar, 3, 3>* M, Eigen::Matrix<Scalar, 3, 3>* R,
                                    std::size_t n) {
  std::size_t i = 0;
#ifdef DEFORM_ROTATION_SIMD
  i = for_lane_groups(n, [&](auto lanes, std::size_t b) {
    closest_rotations_fast3_group<decltype(lanes), Scalar>(M + b, R + b);
  });
#endif
  closest_rotations_fast3_scalar<Scalar>(M + i, R + i, n - i);
}

#ifdef DEFORM_ROTATION_SIMD
/// One warm-start lane group: V::width matrices; R holds R_prev on entry (R
/// may alias M: all is read first). Lanes failing warm_kernel's certificate run cold Fast.
template <class V, class Scalar>
inline void closest_rotations_warm3_group(const Eigen::Matrix<Scalar, 3, 3>* M, Eigen::Matrix<Scalar, 3, 3>* R) {
  constexpr int W = V::width;
  alignas(64) double in[9][W], prev[9][W];  // column-major, as warm_kernel reads
  stage_lanes<W>(M, in);
  stage_lanes<W>(R, prev);
  V m[9], p[9], r[9];
  for (int k = 0; k < 9; ++k) {
    m[k] = V::load(in[k]);
    p[k] = V::load(prev[k]);
  }
  const unsigned ok = lane_bits(warm_kernel<V>(m, p, V(warm_orth_tol<Scalar>()), V(kWarmSubTol), r));
  for (int k = 0; k < 9; ++k) r[k].store(prev[k]);
  commit_lanes<W>(ok, prev, in, R);
}
#endif

/// Batch warm start 3D: SIMD groups where compiled for them, scalar tail.
template <class Scalar>
inline void closest_rotations_warm3(const Eigen::Matrix<Scalar, 3, 3>* M, Eigen::Matrix<Scalar, 3, 3>* R,
                                    std::size_t n) {
  std::size_t i = 0;
#ifdef DEFORM_ROTATION_SIMD
  i = for_lane_groups(n, [&](auto lanes, std::size_t b) {
    closest_rotations_warm3_group<decltype(lanes), Scalar>(M + b, R + b);
  });
#endif
  for (; i < n; ++i) R[i] = rotation_warm_or_cold3<Scalar>(M[i], R[i]);
}

}  // namespace deform::detail
