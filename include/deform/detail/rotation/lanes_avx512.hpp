// AVX-512 lanes of the batch rotation kernels: SimdD (8 doubles), its masks,
// and the lane I/O (3x3 matrices and quaternions in and out of registers by
// row loads and in-register transposes).
//
// A body: detail/rotation/simd.hpp includes it inside namespace
// deform::detail::avx512 and an avx512f/dq/vl/bw target region, whatever the
// compiler's -march; the dispatch there runs it only on CPUs that have it.
#ifndef DEFORM_ROTATION_LANE_BODY
#error "detail/rotation/lanes_avx512.hpp is included by detail/rotation/simd.hpp only"
#endif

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

// Lane I/O: W consecutive 3x3 matrices (Eigen storage, 9 scalars each, no
// padding) <-> 9 lane registers, m[k] lane l = M[l].data()[k], in double. Each
// matrix's entries 0..7 are one row load/store, transposed in registers; entry
// 8 goes through a small stack array. No access outside the W matrices.

/// In-register transpose of 8 rows of 8 doubles (unpack, 2-source permute,
/// 128-bit shuffle; all-lanes mask forms as above).
inline void transpose8(__m512d (&r)[8]) {
  __m512d t[8], u[8];
  for (int i = 0; i < 4; ++i) {
    t[2 * i] = _mm512_mask_unpacklo_pd(r[2 * i], kAllLanes, r[2 * i], r[2 * i + 1]);      // even columns of rows 2i, 2i+1
    t[2 * i + 1] = _mm512_mask_unpackhi_pd(r[2 * i], kAllLanes, r[2 * i], r[2 * i + 1]);  // odd columns
  }
  const __m512i lo = _mm512_setr_epi64(0, 1, 8, 9, 4, 5, 12, 13), hi = _mm512_setr_epi64(2, 3, 10, 11, 6, 7, 14, 15);
  for (int h = 0; h < 2; ++h)      // rows 0-3, rows 4-7
    for (int o = 0; o < 2; ++o) {  // even / odd columns
      const __m512d a = t[4 * h + o], b = t[4 * h + 2 + o];
      u[4 * h + o] = _mm512_permutex2var_pd(a, lo, b);      // columns o, o + 4
      u[4 * h + 2 + o] = _mm512_permutex2var_pd(a, hi, b);  // columns o + 2, o + 6
    }
  for (int c = 0; c < 4; ++c) {
    r[c] = _mm512_mask_shuffle_f64x2(u[c], kAllLanes, u[c], u[4 + c], 0x44);
    r[c + 4] = _mm512_mask_shuffle_f64x2(u[c], kAllLanes, u[c], u[4 + c], 0xee);
  }
}
/// In-register transpose of 8 rows of 8 floats (AVX: unpack, shuffle, 128-bit permute).
inline void transpose8(__m256 (&r)[8]) {
  __m256 t[8], u[8];
  for (int i = 0; i < 4; ++i) {
    t[2 * i] = _mm256_unpacklo_ps(r[2 * i], r[2 * i + 1]);
    t[2 * i + 1] = _mm256_unpackhi_ps(r[2 * i], r[2 * i + 1]);
  }
  for (int h = 0; h < 2; ++h)
    for (int o = 0; o < 2; ++o) {
      const __m256 a = t[4 * h + o], b = t[4 * h + 2 + o];
      u[4 * h + 2 * o] = _mm256_shuffle_ps(a, b, _MM_SHUFFLE(1, 0, 1, 0));
      u[4 * h + 2 * o + 1] = _mm256_shuffle_ps(a, b, _MM_SHUFFLE(3, 2, 3, 2));
    }
  for (int c = 0; c < 4; ++c) {
    r[c] = _mm256_permute2f128_ps(u[c], u[4 + c], 0x20);
    r[c + 4] = _mm256_permute2f128_ps(u[c], u[4 + c], 0x31);
  }
}

/// Entry 8 of 8 matrices in (a strided gather is no faster here).
template <int W>
inline SimdD load_entry8(const double* b) {
  return SimdD(_mm512_set_pd(b[71], b[62], b[53], b[44], b[35], b[26], b[17], b[8]));
}
template <int W>
inline SimdD load_entry8(const float* b) {
  return SimdD(_mm512_maskz_cvtps_pd(kAllLanes, _mm256_set_ps(b[71], b[62], b[53], b[44], b[35], b[26], b[17], b[8])));
}
template <int W, class Scalar>
inline void store_entry8(SimdD v, Scalar* b) {
  alignas(64) double e[W];
  v.store(e);
  for (int l = 0; l < W; ++l) b[9 * l + 8] = Scalar(e[l]);
}

inline void load_lanes(const double* b, SimdD (&m)[9]) {
  __m512d r[8];
  for (int l = 0; l < 8; ++l) r[l] = _mm512_loadu_pd(b + 9 * l);
  transpose8(r);
  for (int k = 0; k < 8; ++k) m[k] = SimdD(r[k]);
  m[8] = load_entry8<8>(b);
}
inline void store_lanes(const SimdD (&m)[9], double* b) {
  __m512d r[8];
  for (int k = 0; k < 8; ++k) r[k] = m[k].v;
  transpose8(r);
  for (int l = 0; l < 8; ++l) _mm512_storeu_pd(b + 9 * l, r[l]);
  store_entry8<8>(m[8], b);
}
inline void load_lanes(const float* b, SimdD (&m)[9]) {
  __m256 r[8];
  for (int l = 0; l < 8; ++l) r[l] = _mm256_loadu_ps(b + 9 * l);
  transpose8(r);
  for (int k = 0; k < 8; ++k) m[k] = SimdD(_mm512_maskz_cvtps_pd(kAllLanes, r[k]));
  m[8] = load_entry8<8>(b);
}
inline void store_lanes(const SimdD (&m)[9], float* b) {
  __m256 r[8];
  for (int k = 0; k < 8; ++k) r[k] = _mm512_maskz_cvtpd_ps(kAllLanes, m[k].v);
  transpose8(r);
  for (int l = 0; l < 8; ++l) _mm256_storeu_ps(b + 9 * l, r[l]);
  store_entry8<8>(m[8], b);
}

// Quaternion I/O: W consecutive quaternions (4 floats each, w x y z) <->
// 4 lane registers in double, q[c] lane l = quaternion l's entry c; by
// in-register permutes (a scalar loop through the stack costs several times
// more: its stores cannot forward to the wide loads).
inline void load_quaternions(const float* q, SimdD (&out)[4]) {
  const __m512 a = _mm512_loadu_ps(q), b = _mm512_loadu_ps(q + 16);
  for (int c = 0; c < 4; ++c) {
    const __m512i from = _mm512_setr_epi32(c, c + 4, c + 8, c + 12, c + 16, c + 20, c + 24, c + 28, 0, 0, 0, 0, 0, 0, 0, 0);
    const __m512 g = _mm512_permutex2var_ps(a, from, b);
    const __m256 low = _mm256_castpd_ps(_mm512_maskz_extractf64x4_pd(kAllLanes, _mm512_castps_pd(g), 0));
    out[c] = SimdD(_mm512_maskz_cvtps_pd(kAllLanes, low));
  }
}
inline void store_quaternions(const SimdD (&in)[4], float* q) {
  __m512 pair[2];  // entries 0 and 1, entries 2 and 3: 8 floats each
  for (int h = 0; h < 2; ++h) {
    const __m256 lo = _mm512_maskz_cvtpd_ps(kAllLanes, in[2 * h].v), hi = _mm512_maskz_cvtpd_ps(kAllLanes, in[2 * h + 1].v);
    const __m512i halves = _mm512_setr_epi64(0, 1, 2, 3, 8, 9, 10, 11);
    pair[h] = _mm512_castpd_ps(_mm512_permutex2var_pd(_mm512_castpd256_pd512(_mm256_castps_pd(lo)), halves,
                                                      _mm512_castpd256_pd512(_mm256_castps_pd(hi))));
  }
  for (int h = 0; h < 2; ++h) {  // quaternions 0-3, 4-7
    alignas(64) int from[16];
    for (int j = 0; j < 16; ++j) {
      const int l = 4 * h + j / 4, c = j % 4;
      from[j] = (c / 2) * 16 + (c % 2) * 8 + l;
    }
    _mm512_storeu_ps(q + 16 * h, _mm512_permutex2var_ps(pair[0], _mm512_load_si512(from), pair[1]));
  }
}
