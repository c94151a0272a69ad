// The batch rotation kernels over one SIMD level's lanes (SimdD from
// lanes_avx512.hpp or lanes_avx2.hpp): pairs of registers for two dependency
// chains, the lane groups of the Fast and warm-start batches with their
// certificates, and the level's entry points, which detail/rotation/simd.hpp
// dispatches to. Lanes that fail the certificate, or hold NaN/Inf/zero
// input, are redone by the scalar path, so every element meets its bar.
//
// A body: simd.hpp includes it after the level's lanes, inside the level's
// namespace and target region.
#ifndef DEFORM_ROTATION_LANE_BODY
#error "detail/rotation/lane_groups.hpp is included by detail/rotation/simd.hpp only"
#endif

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

/// Batch Fast 3D on this level's lanes, the scalar path for the tail.
template <class Scalar>
void closest_rotations_fast3(const Eigen::Matrix<Scalar, 3, 3>* M, Eigen::Matrix<Scalar, 3, 3>* R, std::size_t n) {
  const std::size_t i = for_lane_groups(n, [&](auto lanes, std::size_t b) {
    closest_rotations_fast3_group<decltype(lanes), Scalar>(M + b, R + b);
  });
  closest_rotations_fast3_scalar<Scalar>(M + i, R + i, n - i);
}

/// Batch warm start 3D on this level's lanes (the failed lanes cold, in
/// groups too), the scalar path for the tail.
template <class Scalar>
void closest_rotations_warm3(const Eigen::Matrix<Scalar, 3, 3>* M, Eigen::Matrix<Scalar, 3, 3>* R, std::size_t n) {
  ColdQueue<Scalar> cold;
  const std::size_t i = for_lane_groups(n, [&](auto lanes, std::size_t b) {
    closest_rotations_warm3_group<decltype(lanes), Scalar>(M, R, b, cold);
    while (cold.count >= SimdD::width) cold.flush_group(R);
  });
  while (cold.count > 0) cold.flush_group(R);
  closest_rotations_warm3_scalar<Scalar>(M + i, R + i, n - i);
}

/// Batch warm start 3D from quaternions on this level's lanes, the scalar
/// path for the tail.
template <class Scalar>
void closest_rotations_warm3_quat(const Eigen::Matrix<Scalar, 3, 3>* M, float* q, Eigen::Matrix<Scalar, 3, 3>* R,
                                  std::size_t n) {
  ColdQueue<Scalar> cold;
  const std::size_t i = for_lane_groups(n, [&](auto lanes, std::size_t b) {
    closest_rotations_warm3_quat_group<decltype(lanes), Scalar>(M, q, R, b, cold);
    while (cold.count >= SimdD::width) cold.flush_group(R, q);
  });
  while (cold.count > 0) cold.flush_group(R, q);
  closest_rotations_warm3_quat_scalar<Scalar>(M + i, q + 4 * i, R + i, n - i);
}
