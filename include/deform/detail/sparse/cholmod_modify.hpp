// CholmodLLT's row modifications (CHOLMOD Modify: rowdel / rowadd; Davis &
// Hager, SIMAX 2005), all or nothing.
//
// Part of detail/sparse/cholmod.hpp, which includes it after declaring CholmodLLT;
// not a standalone header.
#pragma once

#ifndef DEFORM_DETAIL_CHOLMOD_HPP_DECLARED
#error "include \"deform/detail/sparse/cholmod.hpp\", not detail/sparse/cholmod_modify.hpp"
#endif

namespace deform {
namespace detail {

template <class Column>
Status CholmodLLT::modify_rows(const std::vector<int>& deleted, const std::vector<int>& added, Column&& column) {
  if (!ready()) return Status::not_initialized("CHOLMOD: row update before a successful factorize");
  cholmod_factor* backup = cholmod_copy_factor(factor_, &common_);
  if (!backup) return failure("CHOLMOD: no memory to back up the factor");
  Status s;
  try {
    unsplit_ = false;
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
  // The factor is still exact, but its halves now share columns: solves
  // and refactorizations take CHOLMOD's own one-thread path from here on.
  if (unsplit_) split_[0] = split_[1] = 0;
  return Status::Ok();
}

template <class Column>
Status CholmodLLT::apply_row_modifications(const std::vector<int>& deleted, const std::vector<int>& added, Column& column) {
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
    if (is_split()) {  // a row added back may couple the halves (it was an empty identity row at the cut)
      const int side = pinv[i] < split_[0] ? 0 : pinv[i] < split_[1] ? 1 : 2;
      for (const int r : rows) {
        const int other = r < split_[0] ? 0 : r < split_[1] ? 1 : 2;
        if (side != 2 && other != 2 && other != side) unsplit_ = true;
      }
    }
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

}  // namespace detail
}  // namespace deform
