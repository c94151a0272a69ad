// Anderson acceleration of a fixed-point map x <- G(x) (Walker & Ni 2011;
// for local-global solvers: Peng et al. 2018, "Anderson Acceleration for
// Geometry Optimization and Physics Simulation", Algorithm 1). The caller
// adds the energy safeguard (Algorithm 2): reject an accelerated iterate
// whose energy rose and fall back to G(x), which last_image() keeps. Used by
// ArapSolver and by the implicit shape-matching step.
//
// Storage is allocated once in init(); step() allocates nothing. The m by m
// normal equations of the least-squares problem are updated one column per
// step (Gram matrix); with the history stored row-major a step is two passes
// over the data (differences + Gram row + right-hand side, then the mix).
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <vector>

#include "deform/detail/common/parallel.hpp"

namespace deform::detail {

/// Solves A x = b in place (b becomes x) for the leading k x k block of a
/// symmetric positive definite A by Cholesky, A = L L^T (Golub & Van Loan,
/// Alg. 4.2.1); false when a pivot is not positive or not finite. Plain
/// loops: k <= 16, and Eigen's LDLT would be most of this file's compile time.
template <int N>
bool cholesky_solve(double (&A)[N][N], int k, double* b) {
  for (int j = 0; j < k; ++j) {
    double d = A[j][j];
    for (int p = 0; p < j; ++p) d -= A[j][p] * A[j][p];
    if (!(d > 0) || !std::isfinite(d)) return false;
    const double ljj = std::sqrt(d);
    A[j][j] = ljj;
    for (int i = j + 1; i < k; ++i) {
      double s = A[i][j];
      for (int p = 0; p < j; ++p) s -= A[i][p] * A[j][p];
      A[i][j] = s / ljj;
    }
  }
  for (int i = 0; i < k; ++i) {  // L y = b
    double s = b[i];
    for (int p = 0; p < i; ++p) s -= A[i][p] * b[p];
    b[i] = s / A[i][i];
  }
  for (int i = k - 1; i >= 0; --i) {  // L^T x = y
    double s = b[i];
    for (int p = i + 1; p < k; ++p) s -= A[p][i] * b[p];
    b[i] = s / A[i][i];
  }
  for (int i = 0; i < k; ++i)
    if (!std::isfinite(b[i])) return false;
  return true;
}

template <class Scalar>
class Anderson {
 public:
  static constexpr int kMaxWindow = 16;

  void init(Eigen::Index N, int window) {
    m_ = std::clamp(window, 1, kMaxWindow);
    N_ = N;
    dF_.resize(N, m_);
    dG_.resize(N, m_);
    f_prev_.resize(N);
    g_prev_.resize(N);
    partial_.assign(static_cast<std::size_t>(sum_chunks(static_cast<int>(N))) * 2 * kMaxWindow, 0.0);
    reset();
  }
  /// Threads of step()'s passes (1 until set).
  void set_threads(int threads) noexcept { threads_ = std::max(1, threads); }
  void reset() {
    count_ = 0;
    have_prev_ = false;
  }
  /// Length of the iterates and the history window init() set.
  Eigen::Index size() const noexcept { return N_; }
  int window() const noexcept { return m_; }
  /// G(x) of the last step(): the plain iterate a rejected extrapolation
  /// falls back to.
  const Scalar* last_image() const noexcept { return g_prev_.data(); }

  /// x: current iterate, g = G(x). On return x holds the next iterate.
  /// Returns whether it is an extrapolation (false: x = g, as on the first
  /// step after reset() or when the least-squares problem failed).
  bool step(const Scalar* g, Scalar* x) {
    const int N = static_cast<int>(N_);
    if (!have_prev_) {
      parallel_for(N, threads_, [&](int i) {
        f_prev_[i] = g[i] - x[i];
        g_prev_[i] = g[i];
        x[i] = g[i];
      });
      have_prev_ = true;
      return false;
    }
    const int slot = count_ % m_;
    ++count_;
    const int k = std::min(count_, m_);
    // One pass: the new differences dF = f - f_prev (f = g - x) and
    // dG = g - g_prev into row i's slot, and the Gram row and right-hand side
    // dF_j . dF_slot, dF_j . f for every stored j (rows are contiguous), per
    // chunk of kSumChunk rows; then the chunks in order.
    Scalar* dF = dF_.data();
    Scalar* dG = dG_.data();
    const int chunks = sum_chunks(N);
    parallel_for(chunks, threads_, [&](int c) {
      double gram_row[kMaxWindow] = {}, rhs[kMaxWindow] = {};
      const int end = std::min(N, (c + 1) * kSumChunk);
      for (int i = c * kSumChunk; i < end; ++i) {
        const Scalar f = g[i] - x[i];
        const Scalar df = f - f_prev_[i];
        Scalar* row = dF + static_cast<std::ptrdiff_t>(i) * m_;
        row[slot] = df;
        dG[static_cast<std::ptrdiff_t>(i) * m_ + slot] = g[i] - g_prev_[i];
        f_prev_[i] = f;
        g_prev_[i] = g[i];
        for (int j = 0; j < k; ++j) {
          gram_row[j] += static_cast<double>(row[j]) * static_cast<double>(df);
          rhs[j] += static_cast<double>(row[j]) * static_cast<double>(f);
        }
      }
      double* out = &partial_[static_cast<std::size_t>(c) * 2 * kMaxWindow];
      std::copy(gram_row, gram_row + k, out);
      std::copy(rhs, rhs + k, out + kMaxWindow);
    }, std::max(1, kCheapItems / kSumChunk));
    for (int j = 0; j < k; ++j) {
      double gj = 0, rj = 0;
      for (int c = 0; c < chunks; ++c) {
        gj += partial_[static_cast<std::size_t>(c) * 2 * kMaxWindow + j];
        rj += partial_[static_cast<std::size_t>(c) * 2 * kMaxWindow + kMaxWindow + j];
      }
      gram_(slot, j) = gram_(j, slot) = gj;
      rhs_(j) = rj;
    }
    // theta = argmin |f - dF theta|; a relative Tikhonov term keeps it stable.
    double A[kMaxWindow][kMaxWindow], theta[kMaxWindow];
    double tr = 0;
    for (int j = 0; j < k; ++j) tr += gram_(j, j);
    for (int i = 0; i < k; ++i) {
      for (int j = 0; j < k; ++j) A[i][j] = gram_(i, j);
      A[i][i] += 1e-10 * (tr > 0 ? tr : 1.0);
      theta[i] = rhs_(i);
    }
    if (!cholesky_solve(A, k, theta)) {
      parallel_for(N, threads_, [&](int i) { x[i] = g[i]; });
      reset();
      return false;
    }
    Scalar th[kMaxWindow];
    for (int j = 0; j < k; ++j) th[j] = static_cast<Scalar>(theta[j]);
    parallel_for(N, threads_, [&](int i) {
      const Scalar* row = dG + static_cast<std::ptrdiff_t>(i) * m_;
      Scalar xi = g[i];
      for (int j = 0; j < k; ++j) xi -= th[j] * row[j];
      x[i] = xi;
    });
    return true;
  }

 private:
  int m_ = 5, threads_ = 1;
  Eigen::Index N_ = 0;
  int count_ = 0;
  bool have_prev_ = false;
  // N by m, row-major: the m history entries of one coordinate are adjacent.
  Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> dF_, dG_;
  Eigen::Matrix<Scalar, Eigen::Dynamic, 1> f_prev_, g_prev_;
  std::vector<double> partial_;  // per chunk: the Gram row's and the right-hand side's partial sums
  Eigen::Matrix<double, kMaxWindow, kMaxWindow> gram_ = Eigen::Matrix<double, kMaxWindow, kMaxWindow>::Zero();
  Eigen::Matrix<double, kMaxWindow, 1> rhs_ = Eigen::Matrix<double, kMaxWindow, 1>::Zero();
};

}  // namespace deform::detail
