// The QCP kernels written once over a lane type V (double, or a SIMD level's
// lanes): Horn's matrix, the Newton iteration on its characteristic
// polynomial, the eigenvector by adjugate columns, the certificate, and the
// warm-start kernel.
//
// A body, not a header: detail/rotation/quaternion.hpp includes it inside
// namespace deform::detail (V = double), and detail/rotation/simd.hpp once
// more inside each SIMD level's namespace and target region, so that every
// kernel is compiled for the instruction set of the lanes it runs on.
#ifndef DEFORM_ROTATION_LANE_BODY
#error "detail/rotation/qcp_lanes.hpp is included by quaternion.hpp and simd.hpp only"
#endif

/// Horn's 4x4 matrix K(M) with tr(R(q)^T M) = q^T K q for unit q = (w, x, y, z)
/// (Horn 1987, eq. 43 with S = M^T). k = {K00, K01, K02, K03, K11, K12, K13, K22, K23, K33};
/// m is row-major, m[3 * i + j] = M(i, j).
template <class V>
DEFORM_ROTATION_INLINE void horn_matrix(const V (&m)[9], V (&k)[10]) {
  const V tr = m[0] + m[4] + m[8];
  k[0] = tr;
  k[1] = m[7] - m[5];
  k[2] = m[2] - m[6];
  k[3] = m[3] - m[1];
  k[4] = m[0] - m[4] - m[8];
  k[5] = m[1] + m[3];
  k[6] = m[2] + m[6];
  k[7] = m[4] - m[0] - m[8];
  k[8] = m[5] + m[7];
  k[9] = m[8] - m[0] - m[4];
}

/// Column 0 of adj(A) for the symmetric 4x4 A = K - lambda I: c q0 q when
/// lambda is a simple eigenvalue with eigenvector q (QCP's choice, Theobald
/// 2005; Liu et al. 2010). A third of the work of all four columns; poor only
/// when q0 ~ 0 (rotations by ~pi), which the certificate detects.
template <class V>
DEFORM_ROTATION_INLINE void adjugate_column0(const V (&k)[10], V lambda, V (&q)[4]) {
  const V a01 = k[1], a02 = k[2], a03 = k[3];
  const V a11 = k[4] - lambda, a12 = k[5], a13 = k[6];
  const V a22 = k[7] - lambda, a23 = k[8], a33 = k[9] - lambda;
  const V c5 = a22 * a33 - a23 * a23, c4 = a12 * a33 - a13 * a23, c3 = a12 * a23 - a13 * a22;
  const V c2 = a02 * a33 - a03 * a23, c1 = a02 * a23 - a03 * a22, c0 = a02 * a13 - a03 * a12;
  q[0] = a11 * c5 - a12 * c4 + a13 * c3;
  q[1] = -a01 * c5 + a12 * c2 - a13 * c1;
  q[2] = a01 * c4 - a11 * c2 + a13 * c0;
  q[3] = -a01 * c3 + a11 * c1 - a12 * c0;
}

/// Column of adj(A) for the symmetric 4x4 A = K - lambda I (2x2-minor Laplace
/// expansion). When lambda is a simple eigenvalue, adj(A) = c q q^T with q its
/// eigenvector; the column with the largest diagonal entry has norm >= |c| / 2,
/// so it is the best-conditioned choice. Branch-free (selects), so SIMD lanes
/// may pick different columns.
template <class V>
DEFORM_ROTATION_INLINE void adjugate_best_column(const V (&k)[10], V lambda, V (&q)[4]) {
  const V a00 = k[0] - lambda, a01 = k[1], a02 = k[2], a03 = k[3];
  const V a11 = k[4] - lambda, a12 = k[5], a13 = k[6];
  const V a22 = k[7] - lambda, a23 = k[8], a33 = k[9] - lambda;
  const V s0 = a00 * a11 - a01 * a01, s1 = a00 * a12 - a01 * a02, s2 = a00 * a13 - a01 * a03;
  const V s3 = a01 * a12 - a11 * a02, s4 = a01 * a13 - a11 * a03, s5 = a02 * a13 - a12 * a03;
  const V c5 = a22 * a33 - a23 * a23, c4 = a12 * a33 - a13 * a23, c3 = a12 * a23 - a13 * a22;
  const V c2 = a02 * a33 - a03 * a23, c1 = a02 * a23 - a03 * a22, c0 = a02 * a13 - a03 * a12;
  const V col[4][4] = {
      {a11 * c5 - a12 * c4 + a13 * c3, -a01 * c5 + a12 * c2 - a13 * c1, a01 * c4 - a11 * c2 + a13 * c0,
       -a01 * c3 + a11 * c1 - a12 * c0},
      {-a01 * c5 + a02 * c4 - a03 * c3, a00 * c5 - a02 * c2 + a03 * c1, -a00 * c4 + a01 * c2 - a03 * c0,
       a00 * c3 - a01 * c1 + a02 * c0},
      {a13 * s5 - a23 * s4 + a33 * s3, -a03 * s5 + a23 * s2 - a33 * s1, a03 * s4 - a13 * s2 + a33 * s0,
       -a03 * s3 + a13 * s1 - a23 * s0},
      {-a12 * s5 + a22 * s4 - a23 * s3, a02 * s5 - a22 * s2 + a23 * s1, -a02 * s4 + a12 * s2 - a23 * s0,
       a02 * s3 - a12 * s1 + a22 * s0}};
  V best = vabs(col[0][0]);
  for (int i = 0; i < 4; ++i) q[i] = col[0][i];
  for (int j = 1; j < 4; ++j) {
    const V d = vabs(col[j][j]);
    const auto take = d > best;
    best = select(take, d, best);
    for (int i = 0; i < 4; ++i) q[i] = select(take, col[j][i], q[i]);
  }
}

/// Largest root of Horn's characteristic polynomial
/// p(l) = l^4 + c2 l^2 + c1 l + c0, c2 = -2 |M|_F^2, c1 = -8 det M, c0 = det K
/// (Theobald 2005, eqs. 9-12), by Newton from an upper bound. From above the
/// largest real root Newton decreases monotonically with shrinking steps, so a
/// step that grows or changes sign is rounding noise (clustered roots): stop
/// there. `iterations` counts steps taken (per lane for SIMD: the max).
template <class V>
DEFORM_ROTATION_INLINE V newton_lambda_max(V c2, V c1, V c0, V lambda0, V step_tol, int max_iter, int& iterations) {
  V lam = lambda0;
  V prev = V(std::numeric_limits<double>::infinity());
  auto active = lam == lam;
  iterations = 0;
  for (int it = 0; it < max_iter; ++it) {
    const V l2 = lam * lam;
    const V p = (l2 + c2) * l2 + c1 * lam + c0;
    const V dp = (V(4) * l2 + V(2) * c2) * lam + c1;
    const V step = p / dp;
    const auto ok = active & (dp > V(0)) & (step > V(0)) & (step <= prev);
    lam = select(ok, lam - step, lam);
    prev = step;
    active = ok & (step > step_tol);
    ++iterations;
    if (!any_of(active)) break;
  }
  return lam;
}

/// Rotation matrix of the (unnormalized) quaternion q = (w, x, y, z), row-major.
/// |q|^2 <= 1e-300 (an adjugate column that vanished) gives ~the identity
/// without a division by zero or overflow; the certificate then judges it.
/// Returns |q|^2.
template <class V>
DEFORM_ROTATION_INLINE V quaternion_to_matrix(const V (&q)[4], V (&r)[9]) {
  const V w = q[0], x = q[1], y = q[2], z = q[3];
  const V n2 = w * w + x * x + y * y + z * z;
  const V s = V(2) / select(n2 > V(1e-300), n2, V(1));
  const V xs = x * s, ys = y * s, zs = z * s;
  const V wx = w * xs, wy = w * ys, wz = w * zs;
  const V xx = x * xs, xy = x * ys, xz = x * zs;
  const V yy = y * ys, yz = y * zs, zz = z * zs;
  r[0] = V(1) - (yy + zz);
  r[1] = xy - wz;
  r[2] = xz + wy;
  r[3] = xy + wz;
  r[4] = V(1) - (xx + zz);
  r[5] = yz - wx;
  r[6] = xz - wy;
  r[7] = yz + wx;
  r[8] = V(1) - (xx + yy);
  return n2;
}

/// Outcome of the quaternion kernel on one lane set.
template <class V>
struct QcpLanes {
  V r[9];       ///< rotation, row-major
  V subopt;     ///< lambda_newton - tr(R^T M): the certificate (<= tol |M|_F: accept)
  V lambda;     ///< Newton's estimate of lambda_max (an upper bound up to rounding)
  int iterations;
};

/// |M|_F^2 of a 9-entry matrix (any layout).
template <class V>
DEFORM_ROTATION_INLINE V f2_of(const V* m) {
  return ((m[0] * m[0] + m[1] * m[1]) + (m[2] * m[2] + m[3] * m[3])) +
         ((m[4] * m[4] + m[5] * m[5]) + (m[6] * m[6] + m[7] * m[7])) + m[8] * m[8];
}

/// tr(R^T M) for row-major (or both column-major) r, m; tree sums (latency).
template <class V>
DEFORM_ROTATION_INLINE V trace_rtm(const V (&r)[9], const V (&m)[9]) {
  return ((r[0] * m[0] + r[1] * m[1]) + (r[2] * m[2] + r[3] * m[3])) +
         ((r[4] * m[4] + r[5] * m[5]) + (r[6] * m[6] + r[7] * m[7])) + r[8] * m[8];
}

/// |q0| / |q| below which the Column0 kernel retries with the best column.
constexpr double kColumn0MinQ0 = 1e-3;

/// Rotation and certificate from the best-conditioned adjugate column: the
/// kernel's cold retry for lanes whose column 0 failed (kept out of line).
template <class V>
struct QcpColumnRetry {
  V r[9];
  V subopt;
};
template <class V>
DEFORM_ROTATION_NOINLINE QcpColumnRetry<V> qcp_best_column(const V (&k)[10], V lambda, const V (&m)[9]) {
  QcpColumnRetry<V> b;
  V q[4];
  adjugate_best_column(k, lambda, q);
  quaternion_to_matrix(q, b.r);
  b.subopt = lambda - trace_rtm(b.r, m);
  return b;
}

/// QCP kernel on a 3x3 M (row-major, entries of order 1: callers scale by a
/// power of two first). Characteristic polynomial of K from M's invariants:
/// c2 = -2 |M|^2, c1 = -8 det M, c0 = |M|^4 - 4 |adj M|^2 (expand det K in the
/// singular values). Certified upper start for lambda_max = s1 + s2 + sign(det) s3:
/// N0 = sqrt(|M|^2 + 2 sqrt(3) |adj M|) >= nuclear norm (Cauchy-Schwarz on
/// e2 = s1 s2 + s1 s3 + s2 s3), one fixed-point step N1 = sqrt(|M|^2 + 2 sqrt(|adj|^2 +
/// 2 |det| N0)) (uses e2^2 = |adj|^2 + 2 |det| nuc; contracts >= 9x since
/// nuc e2 >= 9 s1 s2 s3), and for det < 0, lambda_max = nuc - 2 s3 <= N1 - 2 |det| / x1
/// (s3 = |det| / (s1 s2), x1 >= s1 s2 from the 4th powers of adj M's singular
/// values, below); every sqrt is taken from above (vsqrt_up), so the
/// start stays an upper bound. Then Newton, the eigenvector from the
/// best-conditioned column of adj(K - lambda I), R(q). Column0 (float
/// batches): column 0 first, a third of the work; its error grows like
/// 1 / |q0|, invisible after rounding to float while |q0| >= kColumn0MinQ0,
/// so lanes below that or failing the certificate retry with the best column.
/// Returns the lanes with |subopt| <= cert_tol |M|_F; the others (clusters of
/// K's top eigenvalues: det M < 0 with s2 ~ s3, rank 1, -I) need a fallback.
template <bool Column0 = false, class V>
DEFORM_ROTATION_INLINE auto qcp_kernel(const V (&m)[9], int max_iter, V step_tol, V cert_tol, QcpLanes<V>& out,
                                       const V* restart = nullptr) {
  const V a0 = m[4] * m[8] - m[5] * m[7], a1 = m[5] * m[6] - m[3] * m[8], a2 = m[3] * m[7] - m[4] * m[6];
  const V a3 = m[2] * m[7] - m[1] * m[8], a4 = m[0] * m[8] - m[2] * m[6], a5 = m[1] * m[6] - m[0] * m[7];
  const V a6 = m[1] * m[5] - m[2] * m[4], a7 = m[2] * m[3] - m[0] * m[5], a8 = m[0] * m[4] - m[1] * m[3];
  const V det = m[0] * a0 + m[1] * a1 + m[2] * a2;
  const V f2 = f2_of(m);  // tree sums: short dependency chains
  const V adj2 = ((a0 * a0 + a1 * a1) + (a2 * a2 + a3 * a3)) + ((a4 * a4 + a5 * a5) + (a6 * a6 + a7 * a7)) + a8 * a8;
  const V adjn = vsqrt_up(adj2);
  const V adet = vabs(det);
  const V n0 = vsqrt_up(f2 + V(2 * 1.7320508075688772) * adjn);
  const V n1 = vsqrt_up(f2 + V(2) * vsqrt_up(adj2 + V(2) * adet * n0));
  // det < 0: s3 = |det| / (s1 s2) and s1 s2 = max singular value of adj M <=
  // (sum of its 4th powers)^(1/4) = (|adj|^4 - 2 |M|^2 det^2)^(1/4) (>= |adj|^4 / 3).
  // Rounding margins keep the start an upper bound when det and adj M are
  // noise (rank <= 1): 1e-13 |M|^8 on the 4th powers, 1e-14 |M|^3 (f2 n0 >= |M|^3) on |det|.
  const V s4 = vmax(adj2 * adj2 - V(2) * f2 * det * det, adj2 * adj2 * V(1.0 / 3)) + V(1e-13) * (f2 * f2) * (f2 * f2);
  const V x1 = vmax(vsqrt_up(vsqrt_up(s4)), V(1e-300));
  const V adet_low = vmax(adet - V(1e-14) * f2 * n0, V(0.0));
  const V lam0 = restart ? *restart : select(det < V(0), n1 - V(2) * adet_low / x1, n1) * V(1 + 1e-15);
  const V c0 = f2 * f2 - V(4) * adj2;
  const V lam = newton_lambda_max(V(-2) * f2, V(-8) * det, c0, lam0, step_tol * lam0, max_iter, out.iterations);
  V k[10];
  horn_matrix(m, k);
  V q[4];
  out.lambda = lam;
  const V bound2 = cert_tol * cert_tol * f2;  // |subopt| <= tol |M|_F without a sqrt
  if constexpr (!Column0) {
    adjugate_best_column(k, lam, q);
    quaternion_to_matrix(q, out.r);
    out.subopt = lam - trace_rtm(out.r, m);
    return out.subopt * out.subopt <= bound2;
  } else {
    adjugate_column0(k, lam, q);
    const V n2 = quaternion_to_matrix(q, out.r);
    out.subopt = lam - trace_rtm(out.r, m);
    auto ok = (out.subopt * out.subopt <= bound2) & (V(kColumn0MinQ0 * kColumn0MinQ0) * n2 <= q[0] * q[0]);
    if (!all_of(ok)) {
      // copies: the cold call takes addresses, which must not pin the hot
      // path's arrays to memory (GCC then stops keeping them in registers)
      V kc[10], mc[9];
      for (int i = 0; i < 10; ++i) kc[i] = k[i];
      for (int i = 0; i < 9; ++i) mc[i] = m[i];
      const QcpColumnRetry<V> b = qcp_best_column(kc, lam, mc);
      for (int i = 0; i < 9; ++i) out.r[i] = select(ok, out.r[i], b.r[i]);
      out.subopt = select(ok, out.subopt, b.subopt);
    }
    return out.subopt * out.subopt <= bound2;
  }
}

/// Warm-start kernel: closest rotation R = P R(q) for R_prev = P and M, all
/// three COLUMN-major (m[i + 3 j] = M(i, j), Eigen's layout, so the scalar
/// path reads Eigen storage directly). P must be orthonormal within
/// `orth_tol` per entry of P^T P - I, else the lane fails. With S = P^T M and
/// Horn's K = K(S), write q = (1, v): K q = mu q splits into B(mu) v = k0 and
/// mu = t + k0 . v, B(mu) = (mu + t) I - 2 sym(S), k0 = axial(S - S^T),
/// t = tr S. Near the optimum v is small: at mu0 = t one solve (adjugate, one
/// division) gives v0 = B0^-1 k0; one Newton step on f(mu) = mu - t -
/// k0 . B(mu)^-1 k0 (f' = 1 + |v|^2, f'' = -2 v . B^-1 v; 1/f' by its series)
/// and the second-order Taylor update of v(mu) follow without another solve.
/// Certificate (Kato-Temple bound, Parlett 1998, Thm 10.6.1): B0 positive
/// definite (Sylvester) puts lambda_2(K) <= lambda_max(K_vv) = t - lambda_min(B0)
/// <= t - det B0 / tr adj B0 (Cauchy interlacing); then lambda_max - rho(q) <=
/// |K q - sigma q|^2 / (|q|^2 (rho - lambda_2)) for any sigma. A lane passes
/// when that bound is <= `sub_tol` |M|_F with a positive gap, i.e. R is optimal
/// to that relative suboptimality. Sylvester's minors must exceed 1e-4 |M|_F
/// (per power of |M|) so that rounding cannot fake definiteness. No scaling:
/// lanes with max |M_ij| outside (1e-30, 1e30) or max |P_ij| >= 2 fail and run
/// on the identity (valid input raises no FP exception). NaN/Inf/zero lanes
/// fail too (comparisons with NaN are false; t > 0 is required).
/// Returns the lane mask of certified results (other lanes: r is garbage).
/// Prechecked: the caller has tested the safe range (warm_range_ok), so the
/// kernel reads m_in, p_in directly (the scalar single call). q_local, if
/// given, receives q (unnormalized, w = 1): R = P R(q_local).
template <bool Prechecked = false, class V>
DEFORM_ROTATION_INLINE auto warm_kernel(const V* m_in, const V* p_in, V orth_tol, V sub_tol, V (&r)[9],
                                        V* q_local = nullptr) {
  V m[9], p[9];
  auto safe = V(0.0) == V(0.0);
  if constexpr (Prechecked) {
    for (int k = 0; k < 9; ++k) {
      m[k] = m_in[k];
      p[k] = p_in[k];
    }
  } else {
    // lanes outside the safe range run on the identity (no FP exception on
    // valid input: overflow, division by zero) and fail
    V mx(0.0), pmx(0.0);
    for (int k = 0; k < 9; ++k) {
      mx = vmax(mx, vabs(m_in[k]));
      pmx = vmax(pmx, vabs(p_in[k]));
    }
    safe = (V(1e-30) < mx) & (mx < V(1e30)) & (pmx < V(2));
    for (int k = 0; k < 9; ++k) {
      m[k] = select(safe, m_in[k], V(k % 4 == 0 ? 1.0 : 0.0));
      p[k] = select(safe, p_in[k], V(k % 4 == 0 ? 1.0 : 0.0));
    }
  }
  // P^T P - I, upper triangle: column i of P is p[3 i .. 3 i + 2]
  const V g00 = p[0] * p[0] + p[1] * p[1] + p[2] * p[2] - V(1);
  const V g11 = p[3] * p[3] + p[4] * p[4] + p[5] * p[5] - V(1);
  const V g22 = p[6] * p[6] + p[7] * p[7] + p[8] * p[8] - V(1);
  const V g01 = p[0] * p[3] + p[1] * p[4] + p[2] * p[5];
  const V g02 = p[0] * p[6] + p[1] * p[7] + p[2] * p[8];
  const V g12 = p[3] * p[6] + p[4] * p[7] + p[5] * p[8];
  const V gmax = vmax(vmax(vmax(vabs(g00), vabs(g11)), vmax(vabs(g22), vabs(g01))), vmax(vabs(g02), vabs(g12)));
  V s[9];  // S = P^T M, row-major: S(i, j) = column i of P . column j of M
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      s[3 * i + j] = p[3 * i] * m[3 * j] + p[3 * i + 1] * m[3 * j + 1] + p[3 * i + 2] * m[3 * j + 2];
  const V t = s[0] + s[4] + s[8];
  const V k1 = s[7] - s[5], k2 = s[2] - s[6], k3 = s[3] - s[1];
  const V o01 = -(s[1] + s[3]), o02 = -(s[2] + s[6]), o12 = -(s[5] + s[7]);
  // B0 = B(t): diagonal 2 (t - S_ii)
  const V b00 = V(2) * (s[4] + s[8]), b11 = V(2) * (s[0] + s[8]), b22 = V(2) * (s[0] + s[4]);
  const V A00 = b11 * b22 - o12 * o12, A01 = o02 * o12 - o01 * b22, A02 = o01 * o12 - o02 * b11;
  const V A11 = b00 * b22 - o02 * o02, A12 = o01 * o02 - b00 * o12, A22 = b00 * b11 - o01 * o01;
  const V det = b00 * A00 + o01 * A01 + o02 * A02;
  // det B0 below the Sylvester margin fails anyway: divide by 1 there
  // margins squared: no sqrt of |M|_F^2 on the way to the division
  const V f2 = f2_of(m);
  const auto det_ok = (det > V(0)) & (V(1e-24) * (f2 * f2 * f2) < det * det);  // det > (1e-4 |M|_F)^3
  const V inv = V(1) / select(det_ok, det, V(1));
  // products with adj B0 first, scaled by powers of 1/det after: the
  // division overlaps them instead of delaying each (latency of the single call)
  const V v1u = A00 * k1 + A01 * k2 + A02 * k3, v2u = A01 * k1 + A11 * k2 + A12 * k3,
          v3u = A02 * k1 + A12 * k2 + A22 * k3;
  const V w1u = A00 * v1u + A01 * v2u + A02 * v3u, w2u = A01 * v1u + A11 * v2u + A12 * v3u,
          w3u = A02 * v1u + A12 * v2u + A22 * v3u;
  const V z1u = A00 * w1u + A01 * w2u + A02 * w3u, z2u = A01 * w1u + A11 * w2u + A12 * w3u,
          z3u = A02 * w1u + A12 * w2u + A22 * w3u;
  const V inv2 = inv * inv, inv3 = inv2 * inv;
  const V v1 = v1u * inv, v2 = v2u * inv, v3 = v3u * inv;        // v0 = B0^-1 k0
  const V w1 = w1u * inv2, w2 = w2u * inv2, w3 = w3u * inv2;     // w = B0^-1 v0 = -dv/dmu
  const V z1 = z1u * inv3, z2 = z2u * inv3, z3 = z3u * inv3;     // z = B0^-1 w = d2v/dmu2 / 2
  const V vv = v1 * v1 + v2 * v2 + v3 * v3;
  const V vw = v1 * w1 + v2 * w2 + v3 * w3;
  const V mf0 = k1 * v1 + k2 * v2 + k3 * v3;    // -f(mu0), mu0 = t
  const V dn = mf0 * (V(1) - vv + vv * vv);     // Newton: -f0 / (1 + vv) to O(vv^3)
  const V d = dn * (V(1) + vw * dn);            // with the f'' term (Halley to first order)
  const V x1 = v1 - d * w1 + d * d * z1, x2 = v2 - d * w2 + d * d * z2, x3 = v3 - d * w3 + d * d * z3;
  // residual at sigma = t + k0 . x: e = k0 - B(sigma) x = k0 - B0 x - (sigma - t) x
  const V ds = k1 * x1 + k2 * x2 + k3 * x3;
  const V e1 = k1 - (b00 * x1 + o01 * x2 + o02 * x3) - ds * x1;
  const V e2 = k2 - (o01 * x1 + b11 * x2 + o12 * x3) - ds * x2;
  const V e3 = k3 - (o02 * x1 + o12 * x2 + b22 * x3) - ds * x3;
  const V rr = e1 * e1 + e2 * e2 + e3 * e3;
  const V xx = x1 * x1 + x2 * x2 + x3 * x3;
  // rho >= sigma - |x . e| / |q|^2; (rho - lambda_2) trA >= (rho - t) trA + det B0
  const V trA = A00 + A11 + A22;
  const V gapA = (ds - vabs(x1 * e1 + x2 * e2 + x3 * e3)) * trA + det;
  // Sylvester margins (1e-4 |M|_F per power, squared) far above the rounding of B0's minors
  // (~1e-16 |M|^k): a det B0 at noise level can have either sign (tr adj B0 < 0 was seen)
  // (the certificate keeps sqrt |M|_F^2: off the critical path, and garbage
  // lanes' residuals must not be squared again into an overflow)
  const auto ok = safe & (gmax <= orth_tol) & (t > V(0)) & (b00 > V(0)) & (V(1e-8) * f2 < b00 * b00) &
                  (V(1e-8) * f2 < A22) & det_ok & (trA > V(0)) & (gapA > V(0)) &
                  (rr * trA <= sub_tol * vsqrt(f2) * gapA * (V(1) + xx));
  const V q[4] = {V(1), x1, x2, x3};
  if (q_local)
    for (int k = 0; k < 4; ++k) q_local[k] = q[k];
  V rq[9];
  quaternion_to_matrix(q, rq);
  for (int i = 0; i < 3; ++i)  // R = P R(q), column-major out
    for (int j = 0; j < 3; ++j) r[i + 3 * j] = p[i] * rq[j] + p[i + 3] * rq[3 + j] + p[i + 6] * rq[6 + j];
  return ok;
}

/// The single-matrix Fast kernel on scaled, finite, nonzero m (row-major):
/// QCP, and a second try from where Newton stopped when the certificate
/// fails. r: the rotation, row-major. Returns whether it is certified.
inline bool qcp_fast(const double (&m)[9], double (&r)[9]) {
  QcpLanes<double> out;
  bool ok = qcp_kernel(m, kQcpMaxIter, kQcpStepTol, kQcpCertTol, out);
  if (!ok) {
    const double restart = out.lambda;
    ok = qcp_kernel(m, kQcpMaxIter, kQcpStepTol2, kQcpCertTol, out, &restart);
  }
  for (int k = 0; k < 9; ++k) r[k] = out.r[k];
  return ok;
}

/// The single-matrix warm start (m, p column-major, m within the safe
/// range): warm_kernel's one solve and Newton step. r: column-major.
inline bool qcp_warm(const double* m, const double* p, double orth_tol, double (&r)[9]) {
  return static_cast<bool>(warm_kernel<true>(m, p, orth_tol, kWarmSubTol, r));
}
