// Double-precision SIMD lanes for the batch rotation kernels: SimdD (AVX-512:
// 8 lanes, AVX2: 4; chosen at compile time), its masks, and SimdD2 (two
// registers per value, for two independent dependency chains). Defines
// DEFORM_ROTATION_SIMD when either ISA is available; without it the batch
// kernels use their portable scalar loop.
#pragma once

#if defined(__AVX512F__) || defined(__AVX2__)
#include <immintrin.h>
#endif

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
inline bool all_of(SimdMask m) { return m.m == kAllLanes; }
/// Upper bound of sqrt(a), a >= 0: c * rsqrt14(c) * (1 + 2^-13) with
/// c = max(a, 1e-300) (rsqrt14's relative error is below 2^-14; no division
/// or sqrt unit, no 0 * inf).
inline SimdD vsqrt_up(SimdD a) {
  const __m512d c = _mm512_mask_max_pd(a.v, kAllLanes, a.v, _mm512_set1_pd(1e-300));
  const __m512d r = _mm512_mask_rsqrt14_pd(c, kAllLanes, c);
  return SimdD(_mm512_mul_pd(_mm512_mul_pd(c, r), _mm512_set1_pd(1 + 1.0 / 8192)));
}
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
inline bool all_of(SimdMask m) { return _mm256_movemask_pd(m.m) == 0xf; }
inline SimdD vsqrt_up(SimdD a) { return vsqrt(a); }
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
inline bool all_of(SimdMask2 m) { return all_of(m.a) && all_of(m.b); }
inline SimdD2 vsqrt_up(SimdD2 x) { return {vsqrt_up(x.a), vsqrt_up(x.b)}; }
inline SimdD2 pow2_inverse_scale(SimdD2 x) { return {pow2_inverse_scale(x.a), pow2_inverse_scale(x.b)}; }
#endif

}  // namespace deform::detail
