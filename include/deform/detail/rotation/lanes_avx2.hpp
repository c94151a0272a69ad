// AVX2 lanes of the batch rotation kernels: SimdD (4 doubles), its masks,
// and the lane I/O (3x3 matrices and quaternions in and out of registers by
// row loads and in-register transposes).
//
// A body: detail/rotation/simd.hpp includes it inside namespace
// deform::detail::avx2 and an avx2/fma target region, whatever the compiler's
// -march; the dispatch there runs it only on CPUs that have it.
#ifndef DEFORM_ROTATION_LANE_BODY
#error "detail/rotation/lanes_avx2.hpp is included by detail/rotation/simd.hpp only"
#endif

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

// Lane I/O as in lanes_avx512.hpp, four matrices at a time.

/// In-register transpose of 4 rows of 4 doubles.
inline void transpose4(__m256d (&r)[4]) {
  const __m256d t0 = _mm256_unpacklo_pd(r[0], r[1]), t1 = _mm256_unpackhi_pd(r[0], r[1]);
  const __m256d t2 = _mm256_unpacklo_pd(r[2], r[3]), t3 = _mm256_unpackhi_pd(r[2], r[3]);
  r[0] = _mm256_permute2f128_pd(t0, t2, 0x20);
  r[1] = _mm256_permute2f128_pd(t1, t3, 0x20);
  r[2] = _mm256_permute2f128_pd(t0, t2, 0x31);
  r[3] = _mm256_permute2f128_pd(t1, t3, 0x31);
}

/// Entry 8 of 4 matrices in (a strided gather is no faster here).
template <int W>
inline SimdD load_entry8(const double* b) {
  return SimdD(_mm256_set_pd(b[35], b[26], b[17], b[8]));
}
template <int W>
inline SimdD load_entry8(const float* b) {
  return SimdD(_mm256_cvtps_pd(_mm_set_ps(b[35], b[26], b[17], b[8])));
}
template <int W, class Scalar>
inline void store_entry8(SimdD v, Scalar* b) {
  alignas(64) double e[W];
  v.store(e);
  for (int l = 0; l < W; ++l) b[9 * l + 8] = Scalar(e[l]);
}

inline void load_lanes(const double* b, SimdD (&m)[9]) {
  for (int h = 0; h < 2; ++h) {  // entries 0-3, 4-7
    __m256d r[4];
    for (int l = 0; l < 4; ++l) r[l] = _mm256_loadu_pd(b + 9 * l + 4 * h);
    transpose4(r);
    for (int k = 0; k < 4; ++k) m[4 * h + k] = SimdD(r[k]);
  }
  m[8] = load_entry8<4>(b);
}
inline void store_lanes(const SimdD (&m)[9], double* b) {
  for (int h = 0; h < 2; ++h) {
    __m256d r[4];
    for (int k = 0; k < 4; ++k) r[k] = m[4 * h + k].v;
    transpose4(r);
    for (int l = 0; l < 4; ++l) _mm256_storeu_pd(b + 9 * l + 4 * h, r[l]);
  }
  store_entry8<4>(m[8], b);
}
inline void load_lanes(const float* b, SimdD (&m)[9]) {
  for (int h = 0; h < 2; ++h) {
    __m128 r0 = _mm_loadu_ps(b + 4 * h), r1 = _mm_loadu_ps(b + 9 + 4 * h);
    __m128 r2 = _mm_loadu_ps(b + 18 + 4 * h), r3 = _mm_loadu_ps(b + 27 + 4 * h);
    _MM_TRANSPOSE4_PS(r0, r1, r2, r3);
    m[4 * h] = SimdD(_mm256_cvtps_pd(r0));
    m[4 * h + 1] = SimdD(_mm256_cvtps_pd(r1));
    m[4 * h + 2] = SimdD(_mm256_cvtps_pd(r2));
    m[4 * h + 3] = SimdD(_mm256_cvtps_pd(r3));
  }
  m[8] = load_entry8<4>(b);
}
inline void store_lanes(const SimdD (&m)[9], float* b) {
  for (int h = 0; h < 2; ++h) {
    __m128 r0 = _mm256_cvtpd_ps(m[4 * h].v), r1 = _mm256_cvtpd_ps(m[4 * h + 1].v);
    __m128 r2 = _mm256_cvtpd_ps(m[4 * h + 2].v), r3 = _mm256_cvtpd_ps(m[4 * h + 3].v);
    _MM_TRANSPOSE4_PS(r0, r1, r2, r3);
    _mm_storeu_ps(b + 4 * h, r0);
    _mm_storeu_ps(b + 9 + 4 * h, r1);
    _mm_storeu_ps(b + 18 + 4 * h, r2);
    _mm_storeu_ps(b + 27 + 4 * h, r3);
  }
  store_entry8<4>(m[8], b);
}

// Quaternion I/O: W consecutive quaternions (4 floats each, w x y z) <->
// 4 lane registers in double, q[c] lane l = quaternion l's entry c; by
// in-register permutes (a scalar loop through the stack costs several times
// more: its stores cannot forward to the wide loads).
inline void load_quaternions(const float* q, SimdD (&out)[4]) {
  __m128 r0 = _mm_loadu_ps(q), r1 = _mm_loadu_ps(q + 4), r2 = _mm_loadu_ps(q + 8), r3 = _mm_loadu_ps(q + 12);
  _MM_TRANSPOSE4_PS(r0, r1, r2, r3);
  out[0] = SimdD(_mm256_cvtps_pd(r0)), out[1] = SimdD(_mm256_cvtps_pd(r1));
  out[2] = SimdD(_mm256_cvtps_pd(r2)), out[3] = SimdD(_mm256_cvtps_pd(r3));
}
inline void store_quaternions(const SimdD (&in)[4], float* q) {
  __m128 r0 = _mm256_cvtpd_ps(in[0].v), r1 = _mm256_cvtpd_ps(in[1].v), r2 = _mm256_cvtpd_ps(in[2].v),
         r3 = _mm256_cvtpd_ps(in[3].v);
  _MM_TRANSPOSE4_PS(r0, r1, r2, r3);
  _mm_storeu_ps(q, r0), _mm_storeu_ps(q + 4, r1), _mm_storeu_ps(q + 8, r2), _mm_storeu_ps(q + 12, r3);
}
