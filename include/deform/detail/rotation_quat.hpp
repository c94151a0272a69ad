// Closest rotation of a 3x3 matrix via Horn's quaternion matrix and a Newton
// iteration on its characteristic polynomial (QCP). Written once over a
// "lane" type V: plain double (scalar path) or a SIMD wrapper from
// rotation_simd.hpp (batch path), so both share every formula.
#pragma once

#include <cmath>
#include <limits>

#if defined(__GNUC__) || defined(__clang__)
#define DEFORM_ROTATION_INLINE inline __attribute__((always_inline))
#else
#define DEFORM_ROTATION_INLINE inline
#endif

namespace deform::detail {

// Scalar lane operations; SIMD wrappers provide the same names.
inline double select(bool m, double a, double b) { return m ? a : b; }
inline bool any_of(bool m) { return m; }
inline double vmax(double a, double b) { return a > b ? a : b; }
inline double vabs(double a) { return std::fabs(a); }
inline double vsqrt(double a) { return std::sqrt(a); }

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
template <class V>
DEFORM_ROTATION_INLINE void quaternion_to_matrix(const V (&q)[4], V (&r)[9]) {
  const V w = q[0], x = q[1], y = q[2], z = q[3];
  const V s = V(2) / (w * w + x * x + y * y + z * z);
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
}

/// Outcome of the quaternion kernel on one lane set.
template <class V>
struct QcpLanes {
  V r[9];       ///< rotation, row-major
  V subopt;     ///< lambda_newton - tr(R^T M): the certificate (<= tol: accept)
  V fro;        ///< |M|_F of the (scaled) input
  V lambda;     ///< Newton's estimate of lambda_max (an upper bound up to rounding)
  int iterations;
};

/// QCP kernel on a 3x3 M (row-major, entries of order 1: callers scale by a
/// power of two first). Characteristic polynomial of K from M's invariants:
/// c2 = -2 |M|^2, c1 = -8 det M, c0 = |M|^4 - 4 |adj M|^2 (expand det K in the
/// singular values). Certified upper start for lambda_max = s1 + s2 + sign(det) s3:
/// N0 = sqrt(|M|^2 + 2 sqrt(3) |adj M|) >= nuclear norm (Cauchy-Schwarz on
/// e2 = s1 s2 + s1 s3 + s2 s3), one fixed-point step N1 = sqrt(|M|^2 + 2 sqrt(|adj|^2 +
/// 2 |det| N0)) (uses e2^2 = |adj|^2 + 2 |det| nuc; contracts >= 9x since
/// nuc e2 >= 9 s1 s2 s3), and for det < 0, lambda_max = nuc - 2 s3 <= N1 - 2 |det| / |adj|
/// (s3 >= |det| / |adj|_F). Then Newton, the eigenvector from adj(K - lambda I),
/// R(q). The caller accepts a lane when |subopt| <= tol * fro; otherwise it
/// falls back (clusters of K's top eigenvalues: det M < 0 with s2 ~ s3, rank 1, -I).
template <class V>
DEFORM_ROTATION_INLINE void qcp_kernel(const V (&m)[9], int max_iter, V step_tol, QcpLanes<V>& out, const V* restart = nullptr) {
  const V a0 = m[4] * m[8] - m[5] * m[7], a1 = m[5] * m[6] - m[3] * m[8], a2 = m[3] * m[7] - m[4] * m[6];
  const V a3 = m[2] * m[7] - m[1] * m[8], a4 = m[0] * m[8] - m[2] * m[6], a5 = m[1] * m[6] - m[0] * m[7];
  const V a6 = m[1] * m[5] - m[2] * m[4], a7 = m[2] * m[3] - m[0] * m[5], a8 = m[0] * m[4] - m[1] * m[3];
  const V det = m[0] * a0 + m[1] * a1 + m[2] * a2;
  // tree sums: this kernel is latency-bound
  const V f2 = ((m[0] * m[0] + m[1] * m[1]) + (m[2] * m[2] + m[3] * m[3])) +
               ((m[4] * m[4] + m[5] * m[5]) + (m[6] * m[6] + m[7] * m[7])) + m[8] * m[8];
  const V adj2 = ((a0 * a0 + a1 * a1) + (a2 * a2 + a3 * a3)) + ((a4 * a4 + a5 * a5) + (a6 * a6 + a7 * a7)) + a8 * a8;
  const V adjn = vsqrt(adj2);
  const V adet = vabs(det);
  const V n0 = vsqrt(f2 + V(2 * 1.7320508075688772) * adjn);
  const V n1 = vsqrt(f2 + V(2) * vsqrt(adj2 + V(2) * adet * n0));
  const V lam0 = restart ? *restart : select(det < V(0), n1 - V(2) * adet / adjn, n1) * V(1 + 1e-15);
  const V c0 = f2 * f2 - V(4) * adj2;
  const V lam = newton_lambda_max(V(-2) * f2, V(-8) * det, c0, lam0, step_tol * lam0, max_iter, out.iterations);
  V k[10];
  horn_matrix(m, k);
  V q[4];
  adjugate_best_column(k, lam, q);
  quaternion_to_matrix(q, out.r);
  const V tr = ((out.r[0] * m[0] + out.r[1] * m[1]) + (out.r[2] * m[2] + out.r[3] * m[3])) +
               ((out.r[4] * m[4] + out.r[5] * m[5]) + (out.r[6] * m[6] + out.r[7] * m[7])) + out.r[8] * m[8];
  out.subopt = lam - tr;
  out.lambda = lam;
  out.fro = vsqrt(f2);
}

}  // namespace deform::detail
