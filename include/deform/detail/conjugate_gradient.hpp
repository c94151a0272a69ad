// Jacobi-preconditioned conjugate gradients (Hestenes & Stiefel 1952; Saad,
// "Iterative Methods for Sparse Linear Systems", Alg. 9.1) for the Dim
// coordinates of a symmetric positive definite system at once: one CG per
// column (its own step lengths), the operator products fused. Rows marked
// fixed keep the right-hand side's value; the others solve against them.
#pragma once

#include <algorithm>
#include <cstddef>
#include <vector>

namespace deform::detail {

template <int Dim>
class ColumnwiseCG {
 public:
  /// Iterations of the last solve and whether every column met the tolerance.
  struct Outcome {
    int iterations = 0;
    bool converged = false;
  };

  /// Workspace for n rows (no allocation in solve() afterwards).
  void resize(int n) {
    n_ = n;
    const std::size_t m = static_cast<std::size_t>(n) * Dim;
    r_.assign(m, 0.0), z_.assign(m, 0.0), p_.assign(m, 0.0), q_.assign(m, 0.0);
  }
  std::size_t memory_bytes() const noexcept { return sizeof(double) * (r_.size() + z_.size() + p_.size() + q_.size()); }
  /// The residual b - A x of the last solve (n by Dim column-major, 0 on the
  /// fixed rows), as CG's recurrence carries it.
  const double* residual() const noexcept { return r_.data(); }

  /// op.apply(x, y): y = A x on the free rows, 0 on the fixed ones;
  /// op.diagonal(), op.fixed(): A's diagonal and the fixed rows. b, x: n by
  /// Dim column-major; x holds the starting guess on entry (the fixed rows
  /// are set to b's) and the solution on exit. A column stops once its
  /// preconditioned residual norm is at most rel_tol times its right-hand
  /// side's (fixed rows excluded), the solve after max_iterations.
  template <class Op>
  Outcome solve(Op& op, const double* b, double* x, int max_iterations, double rel_tol) {
    const int n = n_;
    const double* D = op.diagonal();
    const char* fixed = op.fixed();
    for (int d = 0; d < Dim; ++d)
      for (int i = 0; i < n; ++i)
        if (fixed[i]) x[std::size_t(d) * n + i] = b[std::size_t(d) * n + i];
    op.apply(x, q_.data());
    double rz[Dim], target[Dim];
    bool active[Dim];
    Outcome out;
    out.converged = true;
    for (int d = 0; d < Dim; ++d) {
      double bb = 0, s = 0;
      for (int i = 0; i < n; ++i) {
        const std::size_t k = std::size_t(d) * n + i;
        const double r = fixed[i] ? 0.0 : b[k] - q_[k];
        r_[k] = r;
        z_[k] = r / D[i];
        p_[k] = z_[k];
        s += r * z_[k];
        if (!fixed[i]) bb += b[k] * b[k] / D[i];
      }
      rz[d] = s;
      target[d] = rel_tol * rel_tol * bb;
      active[d] = s > target[d];
      out.converged = out.converged && !active[d];
    }
    while (!out.converged && out.iterations < max_iterations) {
      ++out.iterations;
      op.apply(p_.data(), q_.data());
      out.converged = true;
      for (int d = 0; d < Dim; ++d) {
        if (!active[d]) continue;
        const std::size_t o = std::size_t(d) * n;
        double pq = 0;
        for (int i = 0; i < n; ++i) pq += p_[o + i] * q_[o + i];
        if (!(pq > 0)) {  // p = 0 (exact) or A not positive on p: nothing left to gain
          active[d] = false;
          continue;
        }
        const double alpha = rz[d] / pq;
        double s = 0;
        for (int i = 0; i < n; ++i) {
          x[o + i] += alpha * p_[o + i];
          r_[o + i] -= alpha * q_[o + i];
          z_[o + i] = r_[o + i] / D[i];
          s += r_[o + i] * z_[o + i];
        }
        const double beta = s / rz[d];
        rz[d] = s;
        if (s <= target[d]) {
          active[d] = false;
          continue;
        }
        for (int i = 0; i < n; ++i) p_[o + i] = z_[o + i] + beta * p_[o + i];
        out.converged = false;
      }
    }
    return out;
  }

 private:
  int n_ = 0;
  std::vector<double> r_, z_, p_, q_;
};

}  // namespace deform::detail
