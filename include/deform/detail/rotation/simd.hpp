// Batch closest rotations (3D, Fast): the QCP kernel of detail/rotation/quaternion.hpp run
// on SIMD lanes (AVX-512: 8 doubles, AVX2: 4 doubles; chosen at compile time),
// with the same per-lane certificate as the scalar path. Lanes that fail it,
// or hold NaN/Inf/zero input, are redone by the scalar path, so every element
// meets the scalar bar. Without AVX2 the portable scalar loop is used.
// Float input is widened to double lanes: the bar then has ample headroom,
// so float groups use looser Newton/certificate tolerances and adjugate
// column 0 (see qcp_kernel). Matrices move in and out of lanes by row loads
// and in-register transposes.
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <type_traits>

#if defined(__AVX512F__) || defined(__AVX2__)
#include <immintrin.h>
#endif

#include "deform/detail/rotation/kernels.hpp"
#include "deform/detail/rotation/lanes.hpp"

namespace deform::detail {

/// Portable path: one matrix at a time.
template <class Scalar>
inline void closest_rotations_fast3_scalar(const Eigen::Matrix<Scalar, 3, 3>* M, Eigen::Matrix<Scalar, 3, 3>* R,
                                           std::size_t n) {
  RotationPath path;
  for (std::size_t i = 0; i < n; ++i) R[i] = rotation_fast3(M[i].template cast<double>(), path).template cast<Scalar>();
}

#ifdef DEFORM_ROTATION_SIMD
// Lane I/O: W consecutive 3x3 matrices (Eigen storage, 9 scalars each, no
// padding) <-> 9 lane registers, m[k] lane l = M[l].data()[k], in double. Each
// matrix's entries 0..7 are one row load/store, transposed in registers; entry
// 8 goes through a small stack array. No access outside the W matrices.
#if defined(__AVX512F__)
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
#endif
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
/// In-register transpose of 4 rows of 4 doubles.
inline void transpose4(__m256d (&r)[4]) {
  const __m256d t0 = _mm256_unpacklo_pd(r[0], r[1]), t1 = _mm256_unpackhi_pd(r[0], r[1]);
  const __m256d t2 = _mm256_unpacklo_pd(r[2], r[3]), t3 = _mm256_unpackhi_pd(r[2], r[3]);
  r[0] = _mm256_permute2f128_pd(t0, t2, 0x20);
  r[1] = _mm256_permute2f128_pd(t1, t3, 0x20);
  r[2] = _mm256_permute2f128_pd(t0, t2, 0x31);
  r[3] = _mm256_permute2f128_pd(t1, t3, 0x31);
}

/// Entry 8 of W matrices in and out (a strided gather is no faster here).
#if defined(__AVX512F__)
template <int W>
inline SimdD load_entry8(const double* b) {
  return SimdD(_mm512_set_pd(b[71], b[62], b[53], b[44], b[35], b[26], b[17], b[8]));
}
template <int W>
inline SimdD load_entry8(const float* b) {
  return SimdD(_mm512_maskz_cvtps_pd(kAllLanes, _mm256_set_ps(b[71], b[62], b[53], b[44], b[35], b[26], b[17], b[8])));
}
#else
template <int W>
inline SimdD load_entry8(const double* b) {
  return SimdD(_mm256_set_pd(b[35], b[26], b[17], b[8]));
}
template <int W>
inline SimdD load_entry8(const float* b) {
  return SimdD(_mm256_cvtps_pd(_mm_set_ps(b[35], b[26], b[17], b[8])));
}
#endif
template <int W, class Scalar>
inline void store_entry8(SimdD v, Scalar* b) {
  alignas(64) double e[W];
  v.store(e);
  for (int l = 0; l < W; ++l) b[9 * l + 8] = Scalar(e[l]);
}

#if defined(__AVX512F__)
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
#else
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
#endif
template <class Scalar>
inline void load_lanes(const Scalar* b, SimdD2 (&m)[9]) {
  SimdD lo[9], hi[9];
  load_lanes(b, lo);
  load_lanes(b + 9 * SimdD::width, hi);
  for (int k = 0; k < 9; ++k) m[k] = SimdD2(lo[k], hi[k]);
}
template <class Scalar>
inline void store_lanes(const SimdD2 (&m)[9], Scalar* b) {
  SimdD lo[9], hi[9];
  for (int k = 0; k < 9; ++k) {
    lo[k] = m[k].a;
    hi[k] = m[k].b;
  }
  store_lanes(lo, b);
  store_lanes(hi, b + 9 * SimdD::width);
}

/// Calls failed(l, M_l) for each lane l not in `ok`, M_l its input matrix
/// from `in` (column-major entries, held in registers: R may alias M).
template <class V, class Failed>
inline void for_failed_lanes(unsigned ok, const V (&in)[9], Failed&& failed) {
  constexpr int W = V::width;
  if (ok == (1u << W) - 1) return;
  alignas(64) double saved[9][W];
  for (int k = 0; k < 9; ++k) in[k].store(saved[k]);
  for (int l = 0; l < W; ++l) {
    if (ok & (1u << l)) continue;
    Mat3d Ml;
    for (int k = 0; k < 9; ++k) Ml.data()[k] = saved[k][l];
    failed(l, Ml);
  }
}

/// Write-back of a lane group: all lanes from r (column-major entries), then
/// the lanes not in `ok` again by the scalar cold Fast path on their input `in`.
template <class V, class Scalar>
inline void commit_lanes(unsigned ok, const V (&r)[9], const V (&in)[9], Eigen::Matrix<Scalar, 3, 3>* R) {
  static_assert(sizeof(Eigen::Matrix<Scalar, 3, 3>) == 9 * sizeof(Scalar), "3x3 matrices must be unpadded");
  store_lanes(r, R->data());
  for_failed_lanes(ok, in, [&](int l, const Mat3d& Ml) {
    RotationPath path;
    R[l] = rotation_fast3(Ml, path).template cast<Scalar>();
  });
}

/// One lane group: V::width matrices from M, results to R (may alias M).
/// Float input uses the float tolerances (kQcpStepTolFloat): the result is
/// rounded to float anyway.
template <class V, class Scalar>
inline void closest_rotations_fast3_group(const Eigen::Matrix<Scalar, 3, 3>* M, Eigen::Matrix<Scalar, 3, 3>* R) {
  constexpr bool is_float = std::is_same<Scalar, float>::value;
  V in[9];  // column-major: in[i + 3 j] = M(i, j)
  load_lanes(M->data(), in);
  V m[9];  // row-major for qcp_kernel
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) m[3 * i + j] = in[i + 3 * j];
  // |M|_F^2 in (1e-60, 1e58): finite entries with max |M| in (3e-31, 1e29),
  // where the kernel needs no scaling (as rotation_fast3)
  auto good = (V(1e-60) < f2_of(m)) & (f2_of(m) < V(1e58));
  if (!all_of(good)) {
    V zero(0.0), mx(0.0);
    for (int k = 0; k < 9; ++k) {
      zero = zero + m[k] * V(0.0);
      mx = vmax(mx, vabs(m[k]));
    }
    // NaN/Inf or zero lanes: compute on the identity (harmless), redo in scalar
    good = (zero == V(0.0)) & (V(0.0) < mx);
    const V sc = pow2_inverse_scale(select(good, mx, V(1.0)));
    for (int k = 0; k < 9; ++k) m[k] = select(good, m[k] * sc, V(k % 4 == 0 ? 1.0 : 0.0));
  }
  QcpLanes<V> out;
  const auto cert = qcp_kernel<is_float>(m, kQcpMaxIter, V(is_float ? kQcpStepTolFloat : kQcpStepTol),
                                  V(is_float ? kQcpCertTolFloat : kQcpCertTol), out);
  const unsigned ok = lane_bits(good & cert);
  V r[9];
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) r[i + 3 * j] = out.r[3 * i + j];
  commit_lanes(ok, r, in, R);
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

/// A quaternion (w, x, y, z) stored in single precision.
inline void store_quaternion(const Eigen::Vector4d& q, float* out) {
  for (int c = 0; c < 4; ++c) out[c] = static_cast<float>(q(c));
}

#ifdef DEFORM_ROTATION_SIMD
/// Inputs whose warm start failed, redone cold in SIMD groups of SimdD::width
/// (one scalar cold call costs about as much as a whole group).
template <class Scalar>
struct ColdQueue {
  static constexpr int kCapacity = SimdD2::width + SimdD::width;
  Eigen::Matrix<Scalar, 3, 3> M[kCapacity];
  std::size_t where[kCapacity];
  int count = 0;
  /// Fits the first SimdD::width queued inputs (padded with identities) and
  /// writes them to R at their indices, and their quaternions to q (4 per
  /// index) if given.
  void flush_group(Eigen::Matrix<Scalar, 3, 3>* R, float* q = nullptr) {
    const int k = count < SimdD::width ? count : SimdD::width;
    for (int l = k; l < SimdD::width; ++l) M[l].setIdentity();
    closest_rotations_fast3_group<SimdD, Scalar>(M, M);
    for (int l = 0; l < k; ++l) R[where[l]] = M[l];
    if (q)
      for (int l = 0; l < k; ++l) store_quaternion(matrix_to_quaternion(M[l].template cast<double>()), q + 4 * where[l]);
    for (int l = k; l < count; ++l) M[l - k] = M[l], where[l - k] = where[l];
    count -= k;
  }
  /// Queues the lanes of a group at index b that are not in `ok` (their
  /// inputs `in`, column-major lanes).
  template <class V>
  void push_failed(unsigned ok, const V (&in)[9], std::size_t b) {
    for_failed_lanes(ok, in, [&](int l, const Mat3d& Ml) {
      M[count] = Ml.template cast<Scalar>();
      where[count++] = b + static_cast<std::size_t>(l);
    });
  }
};

/// One warm-start lane group at M + b, R + b: R holds R_prev on entry (R
/// may alias M: all is read first). Lanes failing warm_kernel's certificate
/// join `cold`.
template <class V, class Scalar>
inline void closest_rotations_warm3_group(const Eigen::Matrix<Scalar, 3, 3>* M, Eigen::Matrix<Scalar, 3, 3>* R,
                                          std::size_t b, ColdQueue<Scalar>& cold) {
  V m[9], p[9], r[9];  // column-major, as warm_kernel reads
  load_lanes(M[b].data(), m);
  load_lanes(R[b].data(), p);
  const unsigned ok = lane_bits(warm_kernel<false, V>(m, p, V(warm_orth_tol<Scalar>()), V(kWarmSubTol), r));
  cold.push_failed(ok, m, b);
  store_lanes(r, R[b].data());
}
#endif

#ifdef DEFORM_ROTATION_SIMD
// Quaternion I/O: W consecutive quaternions (4 floats each, w x y z) <->
// 4 lane registers in double, q[c] lane l = quaternion l's entry c; by
// in-register permutes (a scalar loop through the stack costs several times
// more: its stores cannot forward to the wide loads).
#if defined(__AVX512F__)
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
#else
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
#endif
inline void load_quaternions(const float* q, SimdD2 (&out)[4]) {
  SimdD lo[4], hi[4];
  load_quaternions(q, lo);
  load_quaternions(q + 4 * SimdD::width, hi);
  for (int c = 0; c < 4; ++c) out[c] = SimdD2(lo[c], hi[c]);
}
inline void store_quaternions(const SimdD2 (&in)[4], float* q) {
  SimdD lo[4], hi[4];
  for (int c = 0; c < 4; ++c) lo[c] = in[c].a, hi[c] = in[c].b;
  store_quaternions(lo, q);
  store_quaternions(hi, q + 4 * SimdD::width);
}

/// As closest_rotations_warm3_group, with R_prev given by quaternions q
/// (4 floats per matrix at q + 4 b), overwritten with those of the results;
/// the results go to R.
template <class V, class Scalar>
inline void closest_rotations_warm3_quat_group(const Eigen::Matrix<Scalar, 3, 3>* M, float* q,
                                               Eigen::Matrix<Scalar, 3, 3>* R, std::size_t b, ColdQueue<Scalar>& cold) {
  V m[9], p[9], r[9], qp[4], ql[4], rm[9];
  load_lanes(M[b].data(), m);
  load_quaternions(q + 4 * b, qp);
  quaternion_to_matrix(qp, rm);  // row-major; exactly orthonormal to rounding, whatever |qp|
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) p[i + 3 * j] = rm[3 * i + j];
  const unsigned ok = lane_bits(warm_kernel<false, V>(m, p, V(warm_orth_tol<Scalar>()), V(kWarmSubTol), r, ql));
  // R = R(qp) R(ql): the Hamilton product qp ql, normalized
  V qn[4];
  qn[0] = qp[0] * ql[0] - qp[1] * ql[1] - qp[2] * ql[2] - qp[3] * ql[3];
  qn[1] = qp[0] * ql[1] + qp[1] * ql[0] + qp[2] * ql[3] - qp[3] * ql[2];
  qn[2] = qp[0] * ql[2] - qp[1] * ql[3] + qp[2] * ql[0] + qp[3] * ql[1];
  qn[3] = qp[0] * ql[3] + qp[1] * ql[2] - qp[2] * ql[1] + qp[3] * ql[0];
  const V n2 = qn[0] * qn[0] + qn[1] * qn[1] + qn[2] * qn[2] + qn[3] * qn[3];
  const V inv = V(1) / vsqrt(select(n2 > V(1e-300), n2, V(1)));  // failed lanes: any finite value
  for (int c = 0; c < 4; ++c) qn[c] = qn[c] * inv;
  store_quaternions(qn, q + 4 * b);
  cold.push_failed(ok, m, b);
  store_lanes(r, R[b].data());
}
#endif

/// Batch warm start 3D with the previous rotations kept as unit quaternions
/// in single precision (q: 4 floats per matrix, w x y z), overwritten with
/// the results': a fifth of the bytes of a Scalar matrix per state. The
/// start P = R(q) is orthonormal to double rounding whatever q's own
/// rounding, so the certificate (which needs P orthonormal) and thus the
/// results' accuracy are as with closest_rotations_warm3.
template <class Scalar>
inline void closest_rotations_warm3_quat(const Eigen::Matrix<Scalar, 3, 3>* M, float* q,
                                         Eigen::Matrix<Scalar, 3, 3>* R, std::size_t n) {
  std::size_t i = 0;
#ifdef DEFORM_ROTATION_SIMD
  ColdQueue<Scalar> cold;
  i = for_lane_groups(n, [&](auto lanes, std::size_t b) {
    closest_rotations_warm3_quat_group<decltype(lanes), Scalar>(M, q, R, b, cold);
    while (cold.count >= SimdD::width) cold.flush_group(R, q);
  });
  while (cold.count > 0) cold.flush_group(R, q);
#endif
  for (; i < n; ++i) {
    const Eigen::Vector4d qi(q[4 * i], q[4 * i + 1], q[4 * i + 2], q[4 * i + 3]);
    R[i] = rotation_warm_or_cold3<Scalar>(M[i], quaternion_matrix(qi).template cast<Scalar>());
    store_quaternion(matrix_to_quaternion(R[i].template cast<double>()), q + 4 * i);
  }
}

/// Batch warm start 3D: SIMD groups where compiled for them (the failed
/// lanes cold, in groups too), scalar tail.
template <class Scalar>
inline void closest_rotations_warm3(const Eigen::Matrix<Scalar, 3, 3>* M, Eigen::Matrix<Scalar, 3, 3>* R,
                                    std::size_t n) {
  std::size_t i = 0;
#ifdef DEFORM_ROTATION_SIMD
  ColdQueue<Scalar> cold;
  i = for_lane_groups(n, [&](auto lanes, std::size_t b) {
    closest_rotations_warm3_group<decltype(lanes), Scalar>(M, R, b, cold);
    while (cold.count >= SimdD::width) cold.flush_group(R);
  });
  while (cold.count > 0) cold.flush_group(R);
#endif
  for (; i < n; ++i) R[i] = rotation_warm_or_cold3<Scalar>(M[i], R[i]);
}

}  // namespace deform::detail
