// ArapSolver's handle changes (update_handles(), and compute() on the same
// problem): CHOLMOD row deletions and additions instead of a new factor.
//
// Part of deform/arap.hpp, which includes it after declaring ArapSolver;
// not a standalone header.
#pragma once

#ifndef DEFORM_ARAP_HPP_DECLARED
#error "include <deform/arap.hpp>, not detail/arap/handles.hpp"
#endif

namespace deform {

template <class Scalar, int Dim>
Status ArapSolver<Scalar, Dim>::index_handles(const std::vector<int>& handles, int n, const std::vector<int>& roi,
                                              std::vector<int>& handle_of) {
  using std::to_string;
  handle_of.assign(static_cast<std::size_t>(n), -1);
  for (std::size_t h = 0; h < handles.size(); ++h) {
    const int v = handles[h];
    if (v < 0 || v >= n)
      return Status::invalid_input("ARAP: handle " + to_string(h) + " (vertex " + to_string(v) + ") is out of range [0, " + to_string(n) + ")");
    if (handle_of[v] >= 0)
      return Status::invalid_input("ARAP: vertex " + to_string(v) + " is repeated: handles " + to_string(handle_of[v]) + " and " + to_string(h));
    handle_of[v] = static_cast<int>(h);
  }
  if (roi.empty()) return Status::Ok();
  // A handle outside the ROI would be written to its target while its
  // neighbours outside stay where U has them: the mesh would tear there.
  std::vector<unsigned char> in_roi(static_cast<std::size_t>(n), 0);
  for (const int v : roi)
    if (v >= 0 && v < n) in_roi[v] = 1;
  for (std::size_t h = 0; h < handles.size(); ++h)
    if (!in_roi[handles[h]])
      return Status::invalid_input("ARAP: handle " + to_string(h) + " (vertex " + to_string(handles[h]) +
                                   ") is outside roi: a handle must be a vertex that may move");
  return Status::Ok();
}

template <class Scalar, int Dim>
bool ArapSolver<Scalar, Dim>::same_problem(const detail::DenseReader& V, const detail::DenseReader& F,
                                           const ArapOptions& o) const {
  const Model& m = *model_;
  if (static_cast<const ArapSetup&>(o) != static_cast<const ArapSetup&>(m.opts)) return false;
  if (V.rows() != m.n_input || V.cols() != Dim || F.cols() != m.nv ||
      static_cast<std::size_t>(F.rows()) * static_cast<std::size_t>(m.nv) != m.F_in.size())
    return false;
  for (Eigen::Index i = 0; i < V.rows(); ++i)
    for (int d = 0; d < Dim; ++d)
      if (V.at(i, d) != m.V_in[static_cast<std::size_t>(i) * Dim + d]) return false;
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    for (int c = 0; c < m.nv; ++c)
      if (F.at(f, c) != static_cast<double>(m.F_in[static_cast<std::size_t>(f) * m.nv + c])) return false;
  return true;
}

template <class Scalar, int Dim>
Status ArapSolver<Scalar, Dim>::change_handles(const std::vector<int>& handles, const ArapOptions* new_options) {
  Model& m = *model_;
  const ArapOptions& o = new_options ? *new_options : m.opts;
  std::vector<int> handle_of;
  const Status hs = index_handles(handles, m.n_input, o.roi, handle_of);
  if (!hs.ok()) return hs;
  std::vector<int> anchors = m.comp_anchors, deleted, added;
  bool rebuild = false;
  for (const int v : handles) {
    if (m.handle_of[v] >= 0) continue;
    ++anchors[m.comp[v]];
    if (m.comp_excluded[m.comp[v]]) rebuild = true;  // a kept-in-place component joins the problem
    const int a = m.glob2act[v];
    if (a >= 0 && m.free[a]) deleted.push_back(a);
  }
  for (const int v : m.handles) {
    if (handle_of[v] >= 0) continue;
    --anchors[m.comp[v]];
    if (m.in_problem[v]) added.push_back(m.glob2act[v]);
  }
  for (const int v : m.handles)
    if (handle_of[v] < 0 && anchors[m.comp[v]] == 0) rebuild = true;  // compute() reports or excludes it
  // Each row update costs about a sparse triangular solve; past this many a
  // factorization is cheaper.
  const std::size_t max_row_updates = 64 + static_cast<std::size_t>(m.op.n) / 256;
  if (deleted.size() + added.size() > max_row_updates) rebuild = true;
  if (rebuild) {
    using RowMatD = Eigen::Matrix<double, Eigen::Dynamic, Dim, Eigen::RowMajor>;
    using RowMatI = Eigen::Matrix<int, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
    const Eigen::Map<const RowMatD> V(m.V_in.data(), m.n_input, Dim);
    const Eigen::Map<const RowMatI> F(m.F_in.data(), static_cast<Eigen::Index>(m.F_in.size() / m.nv), m.nv);
    return replace_model(V, F.template cast<std::int64_t>(), handles, o);
  }
  // Everything that can throw happens before the factor changes.
  std::vector<unsigned char> free_now = m.free;
  for (const int a : deleted) free_now[a] = 0;
  std::vector<int> new_handles = handles, new_handle_act(handles.size());
  for (std::size_t h = 0; h < handles.size(); ++h) new_handle_act[h] = m.glob2act[handles[h]];
  ArapOptions new_opts = o;
  const bool reinit_aa = new_options && o.acceleration == ArapAcceleration::Anderson &&
                         (m.opts.acceleration != o.acceleration || m.opts.anderson_window != o.anderson_window);
  detail::ArapAnderson<Scalar> new_aa;
  if (reinit_aa) new_aa.init(static_cast<Eigen::Index>(m.x.size()), o.anderson_window);
  const int new_threads = detail::arap_thread_count(o);
  if (new_threads > 1 && m.op.n >= kThreadsFrom) detail::reserve_threads(new_threads);
  const bool reinit_lbfgs = new_options && o.acceleration == ArapAcceleration::Lbfgs &&
                            (m.opts.acceleration != o.acceleration || m.opts.lbfgs_memory != o.lbfgs_memory ||
                             new_threads != m.threads);
  detail::Lbfgs<Scalar> new_lbfgs;
  if (reinit_lbfgs) new_lbfgs.init(static_cast<Eigen::Index>(m.x.size()), o.lbfgs_memory, new_threads);
  const bool reinit_nesterov = new_options && o.acceleration == ArapAcceleration::Nesterov &&
                               (m.opts.acceleration != o.acceleration || new_threads != m.threads);
  detail::Nesterov<Scalar> new_nesterov;
  if (reinit_nesterov) new_nesterov.init(static_cast<Eigen::Index>(m.x.size()), new_threads);
  Workspace new_ws;
  if (new_threads != m.threads) new_ws.size_for(new_threads, m.op);
  std::vector<unsigned char> free_after = free_now;
  for (const int a : added) free_after[a] = 1;
  std::vector<int> new_bfix_rows;
  std::vector<double> new_bfix_vals;
  reserve_bfix(m.op, free_after, new_bfix_rows, new_bfix_vals);
  const auto& L = m.op.L;
  auto column = [&](int i, std::vector<int>& rows, std::vector<double>& values) {
    for (int t = L.ptr[i]; t < L.ptr[i + 1]; ++t) {
      const int j = L.idx[t];
      if (j == i || free_now[j]) rows.push_back(j), values.push_back(m.op.L_val[t]);
    }
    free_now[i] = 1;
  };
  if (!deleted.empty() || !added.empty()) {
    const Status s = m.llt.modify_rows(deleted, added, column);
    if (!s.ok()) return Status(s.code(), "ARAP: " + s.message());
    m.llt.prepare_solves(Dim);  // best effort: the factor is already committed, solves allocate if this failed
  }
  // Commit: swaps only.
  m.free.swap(free_now);
  m.bfix_rows.swap(new_bfix_rows);
  m.bfix_vals.swap(new_bfix_vals);
  m.n_free += static_cast<int>(added.size()) - static_cast<int>(deleted.size());
  m.handles.swap(new_handles);
  m.handle_of.swap(handle_of);
  m.handle_act.swap(new_handle_act);
  m.comp_anchors.swap(anchors);
  std::swap(m.opts, new_opts);
  if (new_threads != m.threads) std::swap(m.ws, new_ws);
  m.threads = new_threads;
  m.llt.set_threads(new_threads);  // a split factor stays valid; its solves follow the option
  if (reinit_aa) std::swap(m.aa, new_aa);
  if (reinit_lbfgs) std::swap(m.lbfgs, new_lbfgs);
  if (reinit_nesterov) std::swap(m.nesterov, new_nesterov);
  return Status(StatusCode::Ok, m.note);
}

}  // namespace deform
