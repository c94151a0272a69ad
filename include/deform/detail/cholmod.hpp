// A small RAII wrapper over CHOLMOD's sparse Cholesky, shared by ARAP and the
// implicit shape-matching integrator. Link deform::cholmod to use it.
//
// Design: the symbolic analysis and the numeric factor are separate steps
// (`analyze`, `factorize`), so callers that keep a sparsity pattern refactor
// without re-ordering; `solve` reuses CHOLMOD workspaces (cholmod_solve2), so
// repeated solves with the same number of right-hand sides allocate nothing.
#pragma once

#include <cholmod.h>

#include <Eigen/Core>
#include <Eigen/SparseCore>
#include <algorithm>
#include <cmath>
#include <cstring>
#include <string>
#include <utility>
#include <vector>

#include "deform/status.hpp"

namespace deform {

/// Which CHOLMOD factorization to use. Supernodal runs dense BLAS kernels on
/// supernodes and wins on large 3D-like patterns when BLAS is optimized
/// (OpenBLAS); simplicial has less overhead on small or 2D-like patterns.
enum class CholmodMode {
  Auto,        ///< CHOLMOD's own choice from the analysis (flop count per nonzero)
  Simplicial,  ///< up-looking LDL^T
  Supernodal   ///< supernodal LL^T (BLAS-3)
};

/// Fill-reducing ordering of the CHOLMOD analysis. Less fill means faster
/// factorizations and solves; nested dissection gives the least fill on
/// mesh Laplacians but its analysis costs several times AMD's.
enum class CholmodOrdering {
  Auto,  ///< CHOLMOD's default: AMD, and METIS as well when AMD's fill is poor
  Amd,   ///< approximate minimum degree: fastest analysis
  Metis  ///< METIS nested dissection: least fill on large mesh Laplacians; slower analysis
};

namespace detail {

class CholmodLLT {
 public:
  using SparseMatrix = Eigen::SparseMatrix<double, Eigen::ColMajor, int>;

  CholmodLLT() { start(); }
  ~CholmodLLT() { release(); }
  CholmodLLT(const CholmodLLT&) = delete;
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
    std::swap(factor_, other.factor_);
    std::swap(X_, other.X_);
    std::swap(Y_, other.Y_);
    std::swap(E_, other.E_);
    std::swap(n_, other.n_);
    std::swap(factorizations_, other.factorizations_);
    std::swap(analyses_, other.analyses_);
    std::swap(row_modifications_, other.row_modifications_);
    std::swap(mode_, other.mode_);
    std::swap(ordering_, other.ordering_);
    std::swap(numeric_ok_, other.numeric_ok_);
  }

  void set_mode(CholmodMode mode) noexcept { mode_ = mode; }
  void set_ordering(CholmodOrdering ordering) noexcept { ordering_ = ordering; }
  CholmodMode mode() const noexcept { return mode_; }

  /// Symbolic analysis (fill-reducing ordering) of the pattern of A.
  /// A: n by n, symmetric; only its lower triangle is read.
  Status analyze(const SparseMatrix& A) {
    if (A.rows() != A.cols()) return Status::invalid_input("CHOLMOD: matrix is not square");
    if (!A.isCompressed()) return Status::invalid_input("CHOLMOD: matrix is not compressed");
    free_factor();
    common_.supernodal = mode_ == CholmodMode::Simplicial    ? CHOLMOD_SIMPLICIAL
                         : mode_ == CholmodMode::Supernodal ? CHOLMOD_SUPERNODAL
                                                             : CHOLMOD_AUTO;
    common_.nmethods = ordering_ == CholmodOrdering::Auto ? 0 : 1;
    common_.method[0].ordering = ordering_ == CholmodOrdering::Metis ? CHOLMOD_METIS : CHOLMOD_AMD;
    cholmod_sparse a = view(A);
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
    if (!factor_) return Status::not_initialized("CHOLMOD: factorize before analyze");
    if (A.rows() != n_ || A.cols() != n_) return Status::invalid_input("CHOLMOD: size changed since analyze");
    numeric_ok_ = false;
    cholmod_sparse a = view(A);
    const int ok = cholmod_factorize(&a, factor_, &common_);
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
  /// Nonzeros in the factor L (fill), for reports.
  double factor_nonzeros() const noexcept { return common_.lnz; }

  /// Solves A X = B. B and X are n by k, column-major and contiguous. After
  /// the first call with a given k, no memory is allocated.
  Status solve(const double* B, double* X, Eigen::Index k) {
    if (!ready()) return Status::not_initialized("CHOLMOD: solve before a successful factorize");
    cholmod_dense b;
    b.nrow = static_cast<size_t>(n_);
    b.ncol = static_cast<size_t>(k);
    b.nzmax = b.nrow * b.ncol;
    b.d = b.nrow;
    b.x = const_cast<double*>(B);
    b.z = nullptr;
    b.xtype = CHOLMOD_REAL;
    b.dtype = CHOLMOD_DOUBLE;
    if (!cholmod_solve2(CHOLMOD_A, factor_, &b, nullptr, &X_, nullptr, &Y_, &E_, &common_) ||
        common_.status < CHOLMOD_OK) {
      return failure("CHOLMOD solve failed");
    }
    std::memcpy(X, X_->x, sizeof(double) * b.nzmax);
    return Status::Ok();
  }

  Status solve(const Eigen::MatrixXd& B, Eigen::MatrixXd& X) {
    if (!ready()) return Status::not_initialized("CHOLMOD: solve before a successful factorize");
    if (B.rows() != n_) return Status::invalid_input("CHOLMOD: right-hand side has the wrong size");
    if (X.rows() != B.rows() || X.cols() != B.cols()) X.resize(B.rows(), B.cols());
    return solve(B.data(), X.data(), B.cols());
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
  Status modify_rows(const std::vector<int>& deleted, const std::vector<int>& added, Column&& column) {
    if (!ready()) return Status::not_initialized("CHOLMOD: row update before a successful factorize");
    cholmod_factor* backup = cholmod_copy_factor(factor_, &common_);
    if (!backup) return failure("CHOLMOD: no memory to back up the factor");
    Status s;
    try {
      s = apply_row_modifications(deleted, added, column);
    } catch (...) {  // keep the backup's ownership here, whatever the callback throws
      s = Status(StatusCode::OutOfMemory, "CHOLMOD: row update failed (exception)");
    }
    if (!s.ok()) {
      cholmod_free_factor(&factor_, &common_);
      factor_ = backup;
      return s;
    }
    cholmod_free_factor(&backup, &common_);
    row_modifications_ += static_cast<int>(deleted.size() + added.size());
    return Status::Ok();
  }
  /// Rows added or deleted by modify_rows() so far (a test and bench hook).
  int row_modifications() const noexcept { return row_modifications_; }

  /// Advanced use (row updates): the raw factor and common.
  cholmod_factor* factor() noexcept { return factor_; }
  cholmod_common* common() noexcept { return &common_; }

 private:
  template <class Column>
  Status apply_row_modifications(const std::vector<int>& deleted, const std::vector<int>& added, Column& column) {
    if (factor_->is_super || factor_->is_ll) {
      // rowadd/rowdel work on a simplicial LDL^T; unpacked leaves room for fill.
      if (!cholmod_change_factor(CHOLMOD_REAL, 0, 0, 0, 0, factor_, &common_) || common_.status < CHOLMOD_OK)
        return failure("CHOLMOD: conversion to LDL^T for row updates failed");
    }
    const int* perm = static_cast<const int*>(factor_->Perm);
    std::vector<int> pinv(static_cast<std::size_t>(n_));
    for (Eigen::Index k = 0; k < n_; ++k) pinv[perm ? perm[k] : k] = static_cast<int>(k);
    for (const int i : deleted) {
      if (i < 0 || i >= n_) return Status::invalid_input("CHOLMOD: row " + std::to_string(i) + " out of range");
      if (!cholmod_rowdel(static_cast<size_t>(pinv[i]), nullptr, factor_, &common_) || common_.status < CHOLMOD_OK)
        return failure("CHOLMOD: row deletion failed");
    }
    std::vector<int> rows;
    std::vector<double> values;
    std::vector<std::pair<int, double>> entries;
    for (const int i : added) {
      if (i < 0 || i >= n_) return Status::invalid_input("CHOLMOD: row " + std::to_string(i) + " out of range");
      rows.clear();
      values.clear();
      column(i, rows, values);
      entries.clear();
      for (std::size_t t = 0; t < rows.size(); ++t) entries.emplace_back(pinv[rows[t]], values[t]);
      std::sort(entries.begin(), entries.end());
      for (std::size_t t = 0; t < entries.size(); ++t) rows[t] = entries[t].first, values[t] = entries[t].second;
      int colptr[2] = {0, static_cast<int>(rows.size())};
      cholmod_sparse r{};
      r.nrow = static_cast<size_t>(n_);
      r.ncol = 1;
      r.nzmax = rows.size();
      r.p = colptr;
      r.i = rows.data();
      r.x = values.data();
      r.stype = 0;
      r.itype = CHOLMOD_INT;
      r.xtype = CHOLMOD_REAL;
      r.dtype = CHOLMOD_DOUBLE;
      r.sorted = 1;
      r.packed = 1;
      const size_t k = static_cast<size_t>(pinv[i]);
      if (!cholmod_rowadd(k, &r, factor_, &common_) || common_.status < CHOLMOD_OK)
        return failure("CHOLMOD: row addition failed");
      // D(k) leads column k of a simplicial LDL^T.
      const double dk = static_cast<const double*>(factor_->x)[static_cast<const int*>(factor_->p)[k]];
      if (!(dk > 0) || !std::isfinite(dk))
        return Status::numerical_issue("CHOLMOD: matrix is not positive definite after adding row " + std::to_string(i));
    }
    return Status::Ok();
  }

  void start() {
    cholmod_start(&common_);
    common_.print = 0;  // the library never prints
    common_.error_handler = nullptr;
  }
  void free_factor() {
    if (factor_) cholmod_free_factor(&factor_, &common_);
    if (X_) cholmod_free_dense(&X_, &common_);
    if (Y_) cholmod_free_dense(&Y_, &common_);
    if (E_) cholmod_free_dense(&E_, &common_);
    factor_ = nullptr;
    numeric_ok_ = false;
    n_ = 0;
  }
  void release() {
    free_factor();
    cholmod_finish(&common_);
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
  cholmod_factor* factor_ = nullptr;
  cholmod_dense* X_ = nullptr;
  cholmod_dense* Y_ = nullptr;
  cholmod_dense* E_ = nullptr;
  Eigen::Index n_ = 0;
  int factorizations_ = 0;
  int analyses_ = 0;
  int row_modifications_ = 0;
  CholmodMode mode_ = CholmodMode::Auto;
  CholmodOrdering ordering_ = CholmodOrdering::Auto;
  bool numeric_ok_ = false;
};

}  // namespace detail
}  // namespace deform
