// A small RAII wrapper over CHOLMOD's sparse Cholesky, shared by ARAP and the
// implicit shape-matching integrator. Link deform::cholmod to use it.
//
// Design: the symbolic analysis and the numeric factor are separate steps
// (`analyze`, `factorize`), so callers that keep a sparsity pattern refactor
// without re-ordering; `solve` reuses CHOLMOD workspaces (cholmod_solve2), so
// repeated solves with the same number of right-hand sides allocate nothing.
// With set_threads(2 or more), large systems are split in two independent
// halves plus a separator (see analyze()), factored and solved on two threads.
#pragma once

#include <cholmod.h>

#include <Eigen/Core>
#include <Eigen/SparseCore>
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "deform/detail/common/blas_threads.hpp"
#include "deform/detail/common/parallel.hpp"
#include "deform/status.hpp"

namespace deform {
namespace detail {

/// Factor layout. Auto: with threads, the split factor (simplicial, or
/// supernodal from kSupernodalSplitSize rows), else CHOLMOD's choice.
/// deform::CholmodMode is the public name of the same choice.
enum class FactorLayout { Auto, Simplicial, Supernodal };
/// Fill-reducing ordering. Auto: CHOLMOD's default (AMD, and METIS as well
/// when AMD's fill is poor). deform::CholmodOrdering is its public name.
enum class FillOrdering { Auto, Amd, Metis };

class CholmodLLT {
 public:
  using SparseMatrix = Eigen::SparseMatrix<double, Eigen::ColMajor, int>;

  CholmodLLT() { start(); }
  ~CholmodLLT() { release(); }
  CholmodLLT(const CholmodLLT&) = delete;
  /// Below this size one thread factors as fast as two (the split costs a pass).
  static constexpr Eigen::Index kMinSplitSize = 4096;
  /// From this size a split factor is computed supernodal (BLAS-3 on the
  /// calling thread, see BlasThreads) and then converted to the simplicial
  /// form that the two-thread solve runs on: up-looking rows cost more than
  /// that there (docs/performance.md).
  static constexpr Eigen::Index kSupernodalSplitSize = 50000;
  CholmodLLT& operator=(const CholmodLLT&) = delete;
  CholmodLLT(CholmodLLT&& other) noexcept { start(); swap(other); }
  CholmodLLT& operator=(CholmodLLT&& other) noexcept {
    swap(other);
    return *this;
  }

  /// Swaps everything, including the CHOLMOD common. Used to build a new
  /// factor aside and commit it only on success (the old one stays usable).
  void swap(CholmodLLT& other) noexcept {
    std::swap(common_, other.common_);
    std::swap(helper_common_, other.helper_common_);
    std::swap(split_, other.split_);
    split_work_.swap(other.split_work_);
    transposed_.swap(other.transposed_);
    std::swap(threads_, other.threads_);
    std::swap(supernodal_split_size_, other.supernodal_split_size_);
    std::swap(factor_, other.factor_);
    std::swap(X_, other.X_);
    std::swap(Y_, other.Y_);
    std::swap(E_, other.E_);
    std::swap(block_X_, other.block_X_);
    std::swap(block_Y_, other.block_Y_);
    std::swap(block_E_, other.block_E_);
    std::swap(n_, other.n_);
    std::swap(factorizations_, other.factorizations_);
    std::swap(analyses_, other.analyses_);
    std::swap(row_modifications_, other.row_modifications_);
    std::swap(mode_, other.mode_);
    std::swap(ordering_, other.ordering_);
    std::swap(numeric_ok_, other.numeric_ok_);
    std::swap(unsplit_, other.unsplit_);
  }

  void set_layout(FactorLayout layout) noexcept { mode_ = layout; }
  void set_ordering(FillOrdering ordering) noexcept { ordering_ = ordering; }
  /// Threads of the numeric factorization; default 1. With 2 or more, a
  /// simplicial factor of at least kMinSplitSize rows with an AMD-type
  /// ordering is split into two independent halves (see analyze()).
  void set_threads(int threads) noexcept { threads_ = threads; }
  /// Size from which Auto mode computes a split factor supernodal; default
  /// kSupernodalSplitSize (tests lower it).
  void set_supernodal_split_size(Eigen::Index n) noexcept { supernodal_split_size_ = n; }
  /// True when the last analysis split the matrix for a two-thread factorization.
  bool is_split() const noexcept { return split_[1] > 0; }
  FactorLayout layout() const noexcept { return mode_; }

  /// Symbolic analysis (fill-reducing ordering) of the pattern of A.
  /// A: n by n, symmetric; only its lower triangle is read.
  ///
  /// With threads > 1 (set_threads), a mode other than Supernodal, an
  /// ordering other than Metis and n >= kMinSplitSize, the graph of A is
  /// first cut by a breadth-first level set into two halves that share no
  /// edge plus the separating level (one step of nested dissection, George
  /// 1973), and CAMD orders the halves first and the separator last. The two
  /// halves' rows of the simplicial factor then depend on nothing outside
  /// their half, so factorize() computes them in parallel (from
  /// kSupernodalSplitSize rows in Auto mode: one supernodal factorization
  /// instead) and solve() runs the two halves at once. When no balanced cut
  /// exists the usual analysis runs.
  Status analyze(const SparseMatrix& A) {
    if (A.rows() != A.cols()) return Status::invalid_input("CHOLMOD: matrix is not square");
    if (!A.isCompressed()) return Status::invalid_input("CHOLMOD: matrix is not compressed");
    free_factor();
    cholmod_sparse a = view(A);
    if (threads_ > 1 && mode_ != FactorLayout::Supernodal && ordering_ != FillOrdering::Metis &&
        A.rows() >= kMinSplitSize) {
      std::vector<int> perm;
      int k1 = 0, k2 = 0;
      if (split_ordering(A, perm, k1, k2)) {
        const bool super = mode_ == FactorLayout::Auto && A.rows() >= supernodal_split_size_;
        common_.supernodal = super ? CHOLMOD_SUPERNODAL : CHOLMOD_SIMPLICIAL;
        common_.nmethods = 1;
        common_.method[0].ordering = CHOLMOD_GIVEN;
        common_.postorder = 0;  // a postorder could interleave the halves
        factor_ = cholmod_analyze_p(&a, perm.data(), nullptr, 0, &common_);
        common_.postorder = 1;
        if (factor_ && common_.status >= CHOLMOD_OK) {
          split_[0] = k1;
          split_[1] = k2;
          n_ = A.rows();
          ++analyses_;
          return Status::Ok();
        }
        free_factor();
      }
    }
    common_.supernodal = mode_ == FactorLayout::Simplicial    ? CHOLMOD_SIMPLICIAL
                         : mode_ == FactorLayout::Supernodal ? CHOLMOD_SUPERNODAL
                                                             : CHOLMOD_AUTO;
    common_.nmethods = ordering_ == FillOrdering::Auto ? 0 : 1;
    common_.method[0].ordering = ordering_ == FillOrdering::Metis ? CHOLMOD_METIS : CHOLMOD_AMD;
    factor_ = cholmod_analyze(&a, &common_);
    if (!factor_ || common_.status < CHOLMOD_OK) {
      free_factor();
      return failure("CHOLMOD analysis failed");
    }
    n_ = A.rows();
    ++analyses_;
    return Status::Ok();
  }

  /// Numeric factorization of A, whose pattern must match the analyzed one.
  Status factorize(const SparseMatrix& A) {
    const BlasThreads blas;
    if (!factor_) return Status::not_initialized("CHOLMOD: factorize before analyze");
    if (A.rows() != n_ || A.cols() != n_) return Status::invalid_input("CHOLMOD: size changed since analyze");
    numeric_ok_ = false;
    cholmod_sparse a = view(A);
    int ok;
    if (!is_split()) {
      ok = cholmod_factorize(&a, factor_, &common_);
    } else if (factor_->is_super) {  // large: supernodal, then the split solve's simplicial LDL^T
      ok = cholmod_factorize(&a, factor_, &common_);
      if (ok && common_.status == CHOLMOD_OK) ok = cholmod_change_factor(CHOLMOD_REAL, 0, 0, 1, 1, factor_, &common_);
    } else {
      ok = split_factorize(a);
    }
    ++factorizations_;
    if (!ok || common_.status == CHOLMOD_NOT_POSDEF ||
        static_cast<Eigen::Index>(factor_->minor) < n_) {
      return Status::numerical_issue("CHOLMOD: matrix is not positive definite (pivot " +
                                     std::to_string(factor_->minor) + " of " + std::to_string(n_) +
                                     ")");
    }
    if (common_.status < CHOLMOD_OK) return failure("CHOLMOD factorization failed");
    if (!factor_->is_super && !factor_->is_ll) {
      // LDL^T goes through indefinite matrices; a solver that relies on a
      // minimum (not a saddle) needs every pivot D(k) > 0.
      const int* p = static_cast<const int*>(factor_->p);
      const double* x = static_cast<const double*>(factor_->x);
      for (Eigen::Index k = 0; k < n_; ++k)
        if (!(x[p[k]] > 0) || !std::isfinite(x[p[k]]))
          return Status::numerical_issue("CHOLMOD: matrix is not positive definite (pivot " + std::to_string(k) +
                                         " of " + std::to_string(n_) + ")");
    }
    numeric_ok_ = true;
    return Status::Ok();
  }

  Status compute(const SparseMatrix& A) {
    Status s = analyze(A);
    if (!s.ok()) return s;
    return factorize(A);
  }

  bool ready() const noexcept { return factor_ && numeric_ok_; }
  Eigen::Index size() const noexcept { return n_; }
  /// Numeric factorizations done so far (a test hook: solves must not add any).
  int factorizations() const noexcept { return factorizations_; }
  int analyses() const noexcept { return analyses_; }
  bool is_supernodal() const noexcept { return factor_ && factor_->is_super; }
  /// CHOLMOD's cheap reciprocal condition estimate from the factor's
  /// diagonal ((min/max of diag L)^2, or min/max of |D|); 0 if not ready.
  double rcond() noexcept { return ready() ? cholmod_rcond(factor_, &common_) : 0.0; }
  /// Nonzeros in the factor L (fill), for reports; 0 until a factorization
  /// (CHOLMOD's count is -1 then).
  double factor_nonzeros() const noexcept { return factorizations() > 0 && common_.lnz > 0 ? common_.lnz : 0.0; }

  /// Solves A X = B. B and X are n by k, column-major and contiguous. After
  /// the first call with a given k, no memory is allocated.
  Status solve(const double* B, double* X, Eigen::Index k) { return solve_layout<false>(B, X, k); }

  /// As solve() (column-major), through a second set of CHOLMOD workspaces,
  /// for blocks of another column count than the regular solves (the contact
  /// columns of A^-1): CHOLMOD reallocates a workspace whenever the column
  /// count changes, so alternating between the two would allocate on every
  /// call. After the first call with a given k, no memory is allocated.
  Status solve_block(const double* B, double* X, Eigen::Index k) {
    std::optional<BlasThreads> blas;
    if (factor_ && factor_->is_super) blas.emplace();
    if (!ready()) return Status::not_initialized("CHOLMOD: solve before a successful factorize");
    const Status s = cholmod_solve_columns(B, k, block_X_, block_Y_, block_E_);
    if (s.ok()) std::memcpy(X, block_X_->x, sizeof(double) * static_cast<std::size_t>(n_ * k));
    return s;
  }

  /// As solve(), with B and X n by k row-major (k values per row, as the
  /// positions of a mesh): the split solve reads and writes them in place;
  /// CHOLMOD's own path transposes through a buffer kept between calls.
  Status solve_interleaved(const double* B, double* X, Eigen::Index k) { return solve_layout<true>(B, X, k); }

 private:
  template <bool Interleaved>
  Status solve_layout(const double* B, double* X, Eigen::Index k) {
    std::optional<BlasThreads> blas;  // only a supernodal factor's solve calls BLAS
    if (factor_ && factor_->is_super) blas.emplace();
    if (!ready()) return Status::not_initialized("CHOLMOD: solve before a successful factorize");
    if (takes_split_solve(k)) {
      const std::size_t size = split_work_size(k);
      if (split_work_.size() != size) split_work_.assign(size, 0.0);
      if (k == 1) split_solve<1, Interleaved>(B, X);
      if (k == 2) split_solve<2, Interleaved>(B, X);
      if (k == 3) split_solve<3, Interleaved>(B, X);
      return Status::Ok();
    }
    if constexpr (Interleaved) {
      const std::size_t N = static_cast<std::size_t>(n_), K = static_cast<std::size_t>(k);
      if (transposed_.size() != N * K) transposed_.assign(N * K, 0.0);
      for (std::size_t i = 0; i < N; ++i)
        for (std::size_t c = 0; c < K; ++c) transposed_[i + c * N] = B[i * K + c];
      const Status s = cholmod_solve_columns(transposed_.data(), k, X_, Y_, E_);
      if (!s.ok()) return s;
      const double* x = static_cast<const double*>(X_->x);
      for (std::size_t i = 0; i < N; ++i)
        for (std::size_t c = 0; c < K; ++c) X[i * K + c] = x[i + c * N];
      return Status::Ok();
    } else {
      const Status s = cholmod_solve_columns(B, k, X_, Y_, E_);
      if (s.ok()) std::memcpy(X, X_->x, sizeof(double) * static_cast<std::size_t>(n_ * k));
      return s;
    }
  }

  bool takes_split_solve(Eigen::Index k) const noexcept {
    return is_split() && !factor_->is_super && !factor_->is_ll && k >= 1 && k <= 3;
  }
  /// Rows of the Y workspace (rows by n) of cholmod_solve2 on a simplicial
  /// factor: it solves up to 4 columns at a time.
  static std::size_t simplicial_workspace_rows(Eigen::Index k) noexcept {
    return std::max<std::size_t>(4, static_cast<std::size_t>(k));
  }
  std::size_t split_work_size(Eigen::Index k) const noexcept {
    return static_cast<std::size_t>(n_ + 2 * (n_ - split_[1])) * static_cast<std::size_t>(k);
  }

  /// CHOLMOD's solve of A X = B (n by k, column-major) into the workspace X
  /// (with Y and E, CHOLMOD's other two workspaces).
  Status cholmod_solve_columns(const double* B, Eigen::Index k, cholmod_dense*& X, cholmod_dense*& Y, cholmod_dense*& E) {
    cholmod_dense b;
    b.nrow = static_cast<size_t>(n_);
    b.ncol = static_cast<size_t>(k);
    b.nzmax = b.nrow * b.ncol;
    b.d = b.nrow;
    b.x = const_cast<double*>(B);
    b.z = nullptr;
    b.xtype = CHOLMOD_REAL;
    b.dtype = CHOLMOD_DOUBLE;
    if (!cholmod_solve2(CHOLMOD_A, factor_, &b, nullptr, &X, nullptr, &Y, &E, &common_) ||
        common_.status < CHOLMOD_OK) {
      return failure("CHOLMOD solve failed");
    }
    // A simplicial solve allocates Y as max(4, k) by n but leaves it shaped
    // for its last block of columns (3 of 4 here), so the next call's
    // cholmod_ensure_dense would free and reallocate it: restore the shape
    // (the allocation-counting test catches a CHOLMOD that differs).
    const std::size_t rows = simplicial_workspace_rows(k);
    if (!factor_->is_super && Y && Y->nzmax >= rows * static_cast<std::size_t>(n_)) {
      Y->nrow = rows;
      Y->ncol = static_cast<std::size_t>(n_);
      Y->d = rows;
    }
    return Status::Ok();
  }

 public:

  Status solve(const Eigen::MatrixXd& B, Eigen::MatrixXd& X) {
    if (!ready()) return Status::not_initialized("CHOLMOD: solve before a successful factorize");
    if (B.rows() != n_) return Status::invalid_input("CHOLMOD: right-hand side has the wrong size");
    if (X.rows() != B.rows() || X.cols() != B.cols()) X.resize(B.rows(), B.cols());
    return solve(B.data(), X.data(), B.cols());
  }

  /// Allocates what solves with k right-hand sides need, so that they
  /// allocate nothing: the split solve's buffer, or else CHOLMOD's
  /// workspaces. Call after factorize() and modify_rows(). Throws nothing;
  /// on failure solves allocate when needed.
  Status prepare_solves(Eigen::Index k) noexcept {
    try {
      if (!ready()) return Status::not_initialized("CHOLMOD: prepare_solves before a successful factorize");
      if (takes_split_solve(k)) {
        if (split_work_.size() != split_work_size(k)) split_work_.assign(split_work_size(k), 0.0);
        return Status::Ok();
      }
      // The shapes cholmod_solve2 asks for (the allocation test checks them).
      const std::size_t N = static_cast<std::size_t>(n_), K = static_cast<std::size_t>(k);
      if (transposed_.size() != N * K) transposed_.assign(N * K, 0.0);
      cholmod_ensure_dense(&X_, N, K, N, CHOLMOD_REAL, &common_);
      if (factor_->is_super) {
        cholmod_ensure_dense(&Y_, N, K, N, CHOLMOD_REAL, &common_);
        cholmod_ensure_dense(&E_, K, factor_->maxesize, K, CHOLMOD_REAL, &common_);
      } else {
        const std::size_t rows = simplicial_workspace_rows(k);
        cholmod_ensure_dense(&Y_, rows, N, rows, CHOLMOD_REAL, &common_);
      }
      if (common_.status < CHOLMOD_OK) return failure("CHOLMOD: no memory for the solve workspaces");
      return Status::Ok();
    } catch (...) {
      return Status::out_of_memory("no memory");  // short: fits the string's own buffer, allocates nothing
    }
  }

  /// Low-rank row modifications of the factor (CHOLMOD Modify; Davis & Hager,
  /// "Row modifications of a sparse Cholesky factorization", SIMAX 2005).
  /// First each row/column in `deleted` becomes that of the identity; then,
  /// in order, each row/column i in `added` (currently an identity one) takes
  /// the values `column(i, rows, values)` writes: all nonzeros of column i of
  /// the new matrix, both triangles, unpermuted row indices. Indices are rows
  /// of A, not of the permuted factor. Converts the factor to a simplicial
  /// LDL^T the first time. All or nothing: on failure the factor is as before.
  template <class Column>
  Status modify_rows(const std::vector<int>& deleted, const std::vector<int>& added, Column&& column);
  /// Rows added or deleted by modify_rows() so far (a test and bench hook).
  int row_modifications() const noexcept { return row_modifications_; }

  /// Advanced use (row updates): the raw factor and common.
  cholmod_factor* factor() noexcept { return factor_; }
  cholmod_common* common() noexcept { return &common_; }

 private:
  /// Solve with a split LDL^T factor (CHOLMOD's simplicial layout: column j
  /// holds D(j) first, then L(i, j) for i > j) and K right-hand sides, on two
  /// threads: forward substitution on the two halves at once (their updates
  /// of the separator's rows go to one buffer per half), the separator on
  /// one thread, then back substitution on the halves at once. B, X: n by K,
  /// row-major if Interleaved, else column-major.
  template <int K, bool Interleaved>
  void split_solve(const double* B, double* X);

  /// The cut of analyze(): perm orders half 1 (perm[0, k1)), half 2
  /// (perm[k1, k2)) and the separator (perm[k2, n)). False when the graph
  /// has no balanced breadth-first cut (then the caller orders as usual).
  bool split_ordering(const SparseMatrix& A, std::vector<int>& perm, int& k1, int& k2);

  /// Numeric LDL^T of a split analysis: rows of the two halves on two
  /// threads (cholmod_rowfac on disjoint row ranges: each row reads and
  /// writes only columns of its own half), then the separator's rows.
  int split_factorize(cholmod_sparse& a);

  template <class Column>
  Status apply_row_modifications(const std::vector<int>& deleted, const std::vector<int>& added, Column& column);

  void start() {
    for (cholmod_common* c : {&common_, &helper_common_}) {
      cholmod_start(c);
      c->print = 0;  // the library never prints
      c->error_handler = nullptr;
    }
  }
  void free_factor() {
    if (factor_) cholmod_free_factor(&factor_, &common_);
    if (X_) cholmod_free_dense(&X_, &common_);
    if (Y_) cholmod_free_dense(&Y_, &common_);
    if (E_) cholmod_free_dense(&E_, &common_);
    for (cholmod_dense** w : {&block_X_, &block_Y_, &block_E_})
      if (*w) cholmod_free_dense(w, &common_);
    factor_ = nullptr;
    numeric_ok_ = false;
    n_ = 0;
    split_[0] = split_[1] = 0;
  }
  void release() {
    free_factor();
    cholmod_finish(&common_);
    cholmod_finish(&helper_common_);
  }
  Status failure(const char* what) const {
    const bool oom = common_.status == CHOLMOD_OUT_OF_MEMORY || common_.status == CHOLMOD_TOO_LARGE;
    return Status(oom ? StatusCode::OutOfMemory : StatusCode::NumericalIssue,
                  std::string(what) + " (CHOLMOD status " + std::to_string(common_.status) + ")");
  }
  static cholmod_sparse view(const SparseMatrix& A) {
    cholmod_sparse a;
    a.nrow = static_cast<size_t>(A.rows());
    a.ncol = static_cast<size_t>(A.cols());
    a.nzmax = static_cast<size_t>(A.nonZeros());
    a.p = const_cast<int*>(A.outerIndexPtr());
    a.i = const_cast<int*>(A.innerIndexPtr());
    a.nz = nullptr;
    a.x = const_cast<double*>(A.valuePtr());
    a.z = nullptr;
    a.stype = -1;  // symmetric, lower triangle used
    a.itype = CHOLMOD_INT;
    a.xtype = CHOLMOD_REAL;
    a.dtype = CHOLMOD_DOUBLE;
    a.sorted = 1;
    a.packed = 1;
    return a;
  }

  cholmod_common common_{};
  cholmod_common helper_common_{};  // the second thread's workspace in split_factorize()
  int split_[2] = {0, 0};           // rows [0, split_[0]), [split_[0], split_[1]): the two halves
  std::vector<double> transposed_;  // solve_interleaved() on CHOLMOD's path: B column-major
  std::vector<double> split_work_;  // split_solve(): right-hand sides in factor order, separator updates
  int threads_ = 1;
  bool unsplit_ = false;  // modify_rows(): an added row couples the halves
  Eigen::Index supernodal_split_size_ = kSupernodalSplitSize;
  cholmod_factor* factor_ = nullptr;
  cholmod_dense* X_ = nullptr;
  cholmod_dense* Y_ = nullptr;
  cholmod_dense* E_ = nullptr;
  cholmod_dense* block_X_ = nullptr;  // solve_block()'s workspaces
  cholmod_dense* block_Y_ = nullptr;
  cholmod_dense* block_E_ = nullptr;
  Eigen::Index n_ = 0;
  int factorizations_ = 0;
  int analyses_ = 0;
  int row_modifications_ = 0;
  FactorLayout mode_ = FactorLayout::Auto;
  FillOrdering ordering_ = FillOrdering::Auto;
  bool numeric_ok_ = false;
};

}  // namespace detail
}  // namespace deform

#define DEFORM_DETAIL_CHOLMOD_HPP_DECLARED
// Members defined by concern:
#include "deform/detail/sparse/cholmod_split.hpp"   // two halves factored and solved on two threads
#include "deform/detail/sparse/cholmod_modify.hpp"  // modify_rows(): row deletions and additions
