// Internals: eigen-decomposition of a small symmetric matrix by cyclic Jacobi
// rotations. Not part of the public API.
//
// It replaces Eigen's SelfAdjointEigenSolver for the fixed sizes the library
// needs (2 to 9): plain loops over a double array instantiate in a fraction of
// the time the Householder tridiagonalisation does, and its eigenvalues are
// as accurate (to about eps |A|), which is what its callers' tests need.
#pragma once

#include <algorithm>
#include <cmath>

namespace deform::detail {

/// Diagonalises the symmetric N x N matrix a in place: on return a holds D on
/// its diagonal and, when v is not null, v holds V with A = V D V^T (columns
/// are eigenvectors). Cyclic-by-row Jacobi (Golub & Van Loan, Matrix
/// Computations, 4th ed., Alg. 8.5.3, with the symmetric Schur step of
/// Alg. 8.5.1), swept until the off-diagonal part is below 1e-18 |A|_F.
/// Returns false for non-finite input or when 40 sweeps do not get there
/// (a and v then hold the last sweep's, still an orthogonal similarity).
template <int N>
bool symmetric_eigen_jacobi(double (&a)[N][N], double (*v)[N]) {
  if (v)
    for (int i = 0; i < N; ++i)
      for (int j = 0; j < N; ++j) v[i][j] = i == j ? 1.0 : 0.0;
  constexpr int kMaxSweeps = 40;  // convergence is quadratic: under 10 sweeps for N <= 9
  for (int sweep = 0; sweep < kMaxSweeps; ++sweep) {
    double top = 0;  // the sums below are of (a / top)^2: no overflow or underflow
    for (int p = 0; p < N; ++p)
      for (int q = p; q < N; ++q) top = std::max(top, std::abs(a[p][q]));
    if (!std::isfinite(top)) return false;
    if (top == 0) return true;
    double off = 0, diag = 0;
    for (int p = 0; p < N; ++p) {
      diag += (a[p][p] / top) * (a[p][p] / top);
      for (int q = p + 1; q < N; ++q) off += (a[p][q] / top) * (a[p][q] / top);
    }
    if (!std::isfinite(off + diag)) return false;      // a NaN entry that max() passed over
    if (off <= 1e-36 * (diag + 2 * off)) return true;  // sums of squares: 1e-18 relative
    for (int p = 0; p < N - 1; ++p)
      for (int q = p + 1; q < N; ++q) {
        const double apq = a[p][q];
        if (apq == 0) continue;
        // Alg. 8.5.1: (c, s) zeroes the (p, q) entry of J^T A J
        const double tau = (a[q][q] - a[p][p]) / (2 * apq);
        const double t = std::abs(tau) > 1e150 ? 0.5 / tau
                                               : (tau >= 0 ? 1 : -1) / (std::abs(tau) + std::sqrt(1 + tau * tau));
        const double c = 1 / std::sqrt(1 + t * t), s = t * c;
        for (int k = 0; k < N; ++k) {  // A J
          const double akp = a[k][p], akq = a[k][q];
          a[k][p] = c * akp - s * akq;
          a[k][q] = s * akp + c * akq;
        }
        for (int k = 0; k < N; ++k) {  // J^T (A J)
          const double apk = a[p][k], aqk = a[q][k];
          a[p][k] = c * apk - s * aqk;
          a[q][k] = s * apk + c * aqk;
        }
        a[p][q] = a[q][p] = 0;  // zero by construction; rounding left ~eps |A|
        if (v)
          for (int k = 0; k < N; ++k) {
            const double vkp = v[k][p], vkq = v[k][q];
            v[k][p] = c * vkp - s * vkq;
            v[k][q] = s * vkp + c * vkq;
          }
      }
  }
  return false;
}

/// Rank-deficiency test of a weighted point set from its centred Dim x Dim
/// scatter C = sum w (a - a_c)(a - a_c)^T and the uncentred second moment
/// moment = sum w |a|^2: the set spans fewer than Dim - 1 dimensions (3D:
/// collinear, 2D: coincident). Points that coincide leave in C only the
/// rounding of their centroid (about eps^2 moment), not an exact zero, so the
/// spread is judged against the moment; a line against its own length.
/// Non-finite C counts as degenerate.
template <int Dim, class Mat>
bool spans_too_little(const Mat& C, double moment) {
  double a[Dim][Dim];
  for (int i = 0; i < Dim; ++i)
    for (int j = 0; j < Dim; ++j) a[i][j] = static_cast<double>(C(i, j));
  if (!symmetric_eigen_jacobi<Dim>(a, nullptr)) return true;
  double ev[Dim];
  for (int i = 0; i < Dim; ++i) ev[i] = a[i][i];
  std::sort(ev, ev + Dim);
  const double top = ev[Dim - 1];
  if (!(top > 1e-24 * moment)) return true;  // a spread of at most 1e-12 of the points' size: one point
  // rank < Dim - 1: the (Dim - 1)-th largest eigenvalue (ascending index 1)
  // is zero to the rounding of the scatter (~1e-16 top)
  return ev[1] <= 1e-12 * top;
}

}  // namespace deform::detail
