// Jacobi-preconditioned conjugate gradients (Hestenes & Stiefel 1952; Saad,
// "Iterative Methods for Sparse Linear Systems", Alg. 9.1) for the Dim
// coordinates of a symmetric positive definite system at once: one CG per
// column (its own step lengths), the operator products fused. Rows marked
// fixed keep the right-hand side's value; the others solve against them.
#pragma once

#include <algorithm>
#include <cstddef>
#include <vector>

#include "deform/detail/common/parallel.hpp"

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
    partial_.assign(static_cast<std::size_t>(sum_chunks(n)), 0.0);
  }
  /// Rows of the workspace (0 before resize()).
  int rows() const noexcept { return n_; }
  std::size_t memory_bytes() const noexcept {
    return sizeof(double) * (r_.size() + z_.size() + p_.size() + q_.size() + partial_.size());
  }
  /// The residual b - A x of the last solve (n by Dim column-major, 0 on the
  /// fixed rows), as CG's recurrence carries it.
  const double* residual() const noexcept { return r_.data(); }

  /// op.apply(x, y): y = A x on the free rows, 0 on the fixed ones;
  /// op.diagonal(), op.fixed(), op.threads(): A's diagonal, the fixed rows,
  /// the threads to use. b, x: n by Dim column-major; x holds the starting
  /// guess on entry (the fixed rows are set to b's) and the solution on
  /// exit. A column stops once its preconditioned residual norm is at most
  /// rel_tol times its right-hand side's (fixed rows excluded), the solve
  /// after max_iterations. The result does not depend on the thread count.
  template <class Op>
  Outcome solve(Op& op, const double* b, double* x, int max_iterations, double rel_tol) {
    start(op, b, x, rel_tol);
    return iterate(op, x, max_iterations);
  }

  /// solve() in two parts: start() takes the guess (one product with A),
  /// iterate() runs the iterations on the same x. Between them
  /// start_product() is A x at the guess.
  template <class Op>
  void start(Op& op, const double* b, double* x, double rel_tol) {
    const int n = n_;
    const double* D = op.diagonal();
    const char* fixed = op.fixed();
    threads_ = op.threads();
    for (int d = 0; d < Dim; ++d)
      for (int i = 0; i < n; ++i)
        if (fixed[i]) x[std::size_t(d) * n + i] = b[std::size_t(d) * n + i];
    op.apply(x, q_.data());
    converged_ = true;
    for (int d = 0; d < Dim; ++d) {
      const std::size_t o = std::size_t(d) * n;
      rz_[d] = sum_rows([&](int i) {
        const double r = fixed[i] ? 0.0 : b[o + i] - q_[o + i];
        r_[o + i] = r;
        z_[o + i] = r / D[i];
        p_[o + i] = z_[o + i];
        return r * z_[o + i];
      });
      const double bb = sum_rows([&](int i) { return fixed[i] ? 0.0 : b[o + i] * b[o + i] / D[i]; });
      target_[d] = rel_tol * rel_tol * bb;
      active_[d] = rz_[d] > target_[d];
      converged_ = converged_ && !active_[d];
    }
  }
  /// A x at the guess of the last start() (0 on the fixed rows), n by Dim
  /// column-major; iterate() overwrites it.
  const double* start_product() const noexcept { return q_.data(); }

  template <class Op>
  Outcome iterate(Op& op, double* x, int max_iterations) {
    const int n = n_;
    const double* D = op.diagonal();
    Outcome out;
    out.converged = converged_;
    while (!out.converged && out.iterations < max_iterations) {
      ++out.iterations;
      op.apply(p_.data(), q_.data());
      out.converged = true;
      for (int d = 0; d < Dim; ++d) {
        if (!active_[d]) continue;
        const std::size_t o = std::size_t(d) * n;
        const double pq = sum_rows([&](int i) { return p_[o + i] * q_[o + i]; });
        if (!(pq > 0)) {  // p = 0 (exact) or A not positive on p: nothing left to gain
          active_[d] = false;
          continue;
        }
        const double alpha = rz_[d] / pq;
        const double s = sum_rows([&](int i) {
          x[o + i] += alpha * p_[o + i];
          r_[o + i] -= alpha * q_[o + i];
          z_[o + i] = r_[o + i] / D[i];
          return r_[o + i] * z_[o + i];
        });
        const double beta = s / rz_[d];
        rz_[d] = s;
        if (s <= target_[d]) {
          active_[d] = false;
          continue;
        }
        parallel_for(n, threads_, [&](int i) { p_[o + i] = z_[o + i] + beta * p_[o + i]; });
        out.converged = false;
      }
    }
    converged_ = out.converged;
    return out;
  }

 private:
  /// sum of row(i) over the rows in fixed chunks (the same bits, and so the
  /// same iterates, for every thread count); row(i) may also update row i.
  template <class Row>
  double sum_rows(Row&& row) {
    return ordered_sum(n_, threads_, partial_.data(), row);
  }

  int n_ = 0, threads_ = 1;
  std::vector<double> r_, z_, p_, q_, partial_;
  // per column between start() and iterate(): r^T z, the stop threshold,
  // still iterating
  double rz_[Dim] = {}, target_[Dim] = {};
  bool active_[Dim] = {};
  bool converged_ = true;
};

}  // namespace deform::detail
