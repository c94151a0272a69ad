// ShapeMatchingImplicit's system for a time step dt: the assembled matrix
// and its CHOLMOD factor (Direct), or the matrix-free operator and the CG
// workspace (ConjugateGradient), and what every new system resets.
//
// Part of deform/shape_matching_implicit.hpp, which includes it after
// declaring the class; not a standalone header.
#pragma once

#ifndef DEFORM_SHAPE_MATCHING_IMPLICIT_HPP_DECLARED
#error "include <deform/shape_matching_implicit.hpp>, not detail/shape_matching_implicit/system.hpp"
#endif

namespace deform {

/// System matrix A = M / dt^2 + sum_c k_c (W_c - w_c w_c^T / W_c), the
/// Hessian of the incremental potential with each cluster's centroid
/// eliminated (Bouaziz et al. 2014, Eq. 10 with shape-matching
/// constraints). K_ (full, both triangles) holds the cluster part; the
/// pattern is built once, values are refreshed when k changes.
template <class Scalar, int Dim>
void ShapeMatchingImplicit<Scalar, Dim>::assemble_stiffness() {
  std::vector<std::vector<int>> cols(static_cast<size_t>(n_));
  // pattern: union of the clusters holding each particle
  std::vector<int> mark(static_cast<size_t>(n_), -1);
  std::vector<int> outer(static_cast<size_t>(n_) + 1, 0);
  std::vector<int> inner;
  for (int i = 0; i < n_; ++i) {
    std::vector<int>& rows = cols[i];
    rows.push_back(i);
    mark[i] = i;
    for (int s = pinc_offset_[i]; s < pinc_offset_[i + 1]; ++s) {
      const int c = inc_cluster_[pinc_[s]];
      for (int j = offset_[c]; j < offset_[c + 1]; ++j)
        if (mark[member_[j]] != i) mark[member_[j]] = i, rows.push_back(member_[j]);
    }
    std::sort(rows.begin(), rows.end());
  }
  for (int i = 0; i < n_; ++i) outer[i + 1] = outer[i] + static_cast<int>(cols[i].size());
  K_ = Eigen::SparseMatrix<double, Eigen::ColMajor, int>(n_, n_);
  K_.resizeNonZeros(outer[n_]);
  std::copy(outer.begin(), outer.end(), K_.outerIndexPtr());
  for (int i = 0; i < n_; ++i) {
    std::copy(cols[i].begin(), cols[i].end(), K_.innerIndexPtr() + outer[i]);
    std::vector<int>().swap(cols[i]);
  }
  std::fill(K_.valuePtr(), K_.valuePtr() + outer[n_], 0.0);
  // values: column i gets k_c (w_i delta_ij - w_i w_j / W_c) from its clusters
  std::vector<double> val(static_cast<size_t>(n_), 0.0);
  // W_c summed in double like the entries, so that each row sums to 0 (a
  // float W_c left rows that turned absolute positions into forces).
  std::vector<double> W(static_cast<size_t>(num_clusters()), 0.0);
  for (int c = 0; c < num_clusters(); ++c)
    for (int j = offset_[c]; j < offset_[c + 1]; ++j) W[c] += double(w_[member_[j]]);
  for (int i = 0; i < n_; ++i) {
    for (int s = pinc_offset_[i]; s < pinc_offset_[i + 1]; ++s) {
      const int c = inc_cluster_[pinc_[s]];
      const double k = cluster_k(c), wi = double(w_[i]), Wc = W[c];
      val[i] += k * wi;
      for (int j = offset_[c]; j < offset_[c + 1]; ++j) val[member_[j]] -= k * wi * double(w_[member_[j]]) / Wc;
    }
    for (int p = outer[i]; p < outer[i + 1]; ++p) {
      K_.valuePtr()[p] = val[K_.innerIndexPtr()[p]];
      val[K_.innerIndexPtr()[p]] = 0.0;
    }
  }
  diag_pos_.resize(n_);
  for (int i = 0; i < n_; ++i)
    diag_pos_[i] = static_cast<int>(std::lower_bound(K_.innerIndexPtr() + outer[i], K_.innerIndexPtr() + outer[i + 1], i) -
                                    K_.innerIndexPtr());
  // lower triangle pattern for CHOLMOD
  std::vector<int> lo_outer(static_cast<size_t>(n_) + 1, 0);
  for (int i = 0; i < n_; ++i) lo_outer[i + 1] = lo_outer[i] + (outer[i + 1] - diag_pos_[i]);
  A_ = Eigen::SparseMatrix<double, Eigen::ColMajor, int>(n_, n_);
  A_.resizeNonZeros(lo_outer[n_]);
  std::copy(lo_outer.begin(), lo_outer.end(), A_.outerIndexPtr());
  for (int i = 0; i < n_; ++i)
    std::copy(K_.innerIndexPtr() + diag_pos_[i], K_.innerIndexPtr() + outer[i + 1], A_.innerIndexPtr() + lo_outer[i]);
  matrix_dirty_ = false;
  analyzed_ = false;
}

template <class Scalar, int Dim>
Status ShapeMatchingImplicit<Scalar, Dim>::ensure_factor(double dt) {
  if (solver_in_use() == ShapeMatchingSolver::ConjugateGradient) return ensure_matrix_free(dt);
  if (built_ != ShapeMatchingSolver::Direct) factor_dirty_ = true;
  if (matrix_dirty_) assemble_stiffness(), factor_dirty_ = true;
  if (!factor_dirty_ && dt == factor_dt_ && llt_.ready()) return Status::Ok();
  const double inv_h2 = 1.0 / (dt * dt);
  for (int i = 0; i < n_; ++i) {
    const int* rows = K_.innerIndexPtr();
    const double* kv = K_.valuePtr();
    const int lo = A_.outerIndexPtr()[i];
    for (int p = diag_pos_[i], q = lo; p < K_.outerIndexPtr()[i + 1]; ++p, ++q) {
      const int r = rows[p];
      double a = kv[p] + (r == i ? inv_h2 * double(mass_[i]) : 0.0);
      if (pinned_[i] || pinned_[r]) a = r == i ? 1.0 : 0.0;  // eliminated
      A_.valuePtr()[q] = a;
    }
  }
  if (!analyzed_) {
    Status s = llt_.analyze(A_);
    if (!s.ok()) return s;
    analyzed_ = true;
  }
  Status s = llt_.factorize(A_);
  if (!s.ok()) {
    factor_dirty_ = true;
    return s;
  }
  built_ = ShapeMatchingSolver::Direct;
  system_changed(dt);
  return Status::Ok();
}

/// The matrix-free system for dt and the CG workspace: linear in #P, no
/// assembly, no factor.
template <class Scalar, int Dim>
Status ShapeMatchingImplicit<Scalar, Dim>::ensure_matrix_free(double dt) {
  if (!factor_dirty_ && dt == factor_dt_ && built_ == ShapeMatchingSolver::ConjugateGradient) return Status::Ok();
  detail::ClusterLists lists;
  lists.clusters = num_clusters();
  lists.offset = offset_.data();
  lists.member = member_.data();
  lists.pinc_offset = pinc_offset_.data();
  lists.pinc = pinc_.data();
  lists.inc_cluster = inc_cluster_.data();
  system_.build(n_, lists, w_.data(), mass_.data(), [&](int c) { return cluster_k(c); }, pinned_.data(), 1.0 / (dt * dt),
                &lattice_, threads_);
  cg_.resize(n_);
  built_ = ShapeMatchingSolver::ConjugateGradient;
  system_changed(dt);
  return Status::Ok();
}

// What every new system (factor or matrix-free) resets.
template <class Scalar, int Dim>
void ShapeMatchingImplicit<Scalar, Dim>::system_changed(double dt) {
  factor_dt_ = dt;
  factor_dirty_ = false;
  // its entries of A^-1 belong to the old system
  const int direct_batch = int(std::clamp<std::size_t>(kContactColumnValues / std::size_t(std::max(int(n_), 1)), 1, kContactColumnsDirect));
  contacts_.reset(n_, built_ == ShapeMatchingSolver::Direct ? direct_batch : Dim);
  B_.resize(n_, Dim);
  X_.resize(n_, Dim);
  partial_.assign(std::size_t(detail::sum_chunks(n_)), 0.0);
  anchor_.resize(n_, Dim);
  npinned_ = 0;
  total_mass_ = 0;
  for (int i = 0; i < n_; ++i) npinned_ += pinned_[i] != 0, total_mass_ += double(mass_[i]);
}

}  // namespace deform
