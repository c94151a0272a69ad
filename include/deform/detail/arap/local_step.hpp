// ArapSolver's local step: per-cell closest rotations (Sorkine & Alexa 2007,
// Eq. (5)-(6)), the energy and the right-hand side b(R) of the global step (Eq. (9)).
//
// Part of deform/arap.hpp, which includes it after declaring ArapSolver;
// not a standalone header.
#pragma once

#ifndef DEFORM_ARAP_HPP_DECLARED
#error "include <deform/arap.hpp>, not detail/arap/local_step.hpp"
#endif

namespace deform {

template <class Scalar, int Dim>
double ArapSolver<Scalar, Dim>::evaluate(const Scalar* x, detail::WarmRotations<Scalar, Dim>& warm_state, double* B, Workspace* ws,
                                  double* grad, bool solved) const {
  const Model& m = *model_;
  const auto& op = m.op;
  const RotationMethod method = m.opts.rotation_method;
  const bool warm = m.opts.warm_start_rotations && method == RotationMethod::Fast;
  auto fit = [&](const Mat* Mk, Mat* Rk, std::size_t first, std::size_t count) {
    if (warm)
      warm_state.fit(Mk, Rk, first, count);
    else
      closest_rotations<Scalar, Dim>(Mk, Rk, count, method);
  };
  if (!B) grad = nullptr;
  solved = solved && B && !grad && std::is_same_v<Scalar, double>;
  const unsigned char* free = m.free.data();
  // The quadratic term is taken about a point of x (see
  // detail::laplacian_row_quadratic), so that a shape far from the origin
  // does not add rounding to the energy.
  double origin[Dim] = {};
  for (int d = 0; d < Dim && op.n > 0; ++d) origin[d] = static_cast<double>(x[d]);
  // Rows [i0, i1) before the local step: B = 0, and with `solved`, the
  // free rows' (x - o).(L x) + (x - o).bfix = (x - o).B.
  auto start_rows = [&](int i0, int i1) {
    double q = 0;
    if (!B) return q;
    if (solved)
      for (int i = i0; i < i1; ++i) {  // row by row, branch-free: it vectorizes
        double xb = 0;
        for (int d = 0; d < Dim; ++d) xb += (static_cast<double>(x[i * Dim + d]) - origin[d]) * B[std::size_t(i) * Dim + d];
        q += free[i] ? xb : 0.0;
      }
    std::fill(B + std::size_t(i0) * Dim, B + std::size_t(i1) * Dim, 0.0);
    return q;
  };
  // Rows [i0, i1) after it (B holds b(R) there): the gradient, then bfix
  // added (fixed rows: their positions), and the quadratic term's rest.
  auto finish_rows = [&](int i0, int i1) {
    double q = 0;
    if (!solved && !op.cells_are_rows)  // u.(L U) row by row: the local step adds it for vertex cells only
      for (int i = i0; i < i1; ++i) q += detail::laplacian_row_quadratic(op, x, i, origin, grad);
    if (!B) return q;
    if (grad)
      for (std::size_t id = std::size_t(i0) * Dim; id < std::size_t(i1) * Dim; ++id)
        grad[id] = free[id / Dim] ? 2.0 * (grad[id] - B[id]) : 0.0;
    const auto first = std::lower_bound(m.bfix_rows.begin(), m.bfix_rows.end(), i0);
    for (auto r = first; r != m.bfix_rows.end() && *r < i1; ++r) {
      const int i = *r;
      const double* v = &m.bfix_vals[static_cast<std::size_t>(r - m.bfix_rows.begin()) * Dim];
      for (int d = 0; d < Dim; ++d) B[std::size_t(i) * Dim + d] += v[d];
      if (!solved) continue;
      if (free[i]) {
        for (int d = 0; d < Dim; ++d) q -= (static_cast<double>(x[i * Dim + d]) - origin[d]) * v[d];
      } else {
        q += detail::laplacian_row_quadratic(op, x, i, origin);
      }
    }
    return q;
  };
  const bool rows = !solved;  // the local step adds u.(L U) (vertex cells)
  double e = 0;
  if (m.threads > 1 && op.n_cells >= kParallelLocalStepFrom) {
    const int T = m.threads;
    const std::size_t nd = static_cast<std::size_t>(op.n) * Dim;
    double partial[detail::kArapMaxThreads] = {};
    auto rows_of = [&](int t, int& i0, int& i1) {
      i0 = static_cast<int>(static_cast<long>(op.n) * t / T);
      i1 = static_cast<int>(static_cast<long>(op.n) * (t + 1) / T);
    };
    // Part t: rows [i0, i1) and the cells op.cell_split(t, T)..; with B, a
    // barrier (a new job) wherever one part's rows meet another's writes.
    auto local = [&](int t) {
      // See Workspace: rows shared with other parts go to t's zeroed buffer.
      detail::RhsTarget out;
      out.B = B;
      if (B && t > 0) {
        out.shared_B = ws->scratch.data() + (t - 1) * nd;
        out.shared = static_cast<std::size_t>(T) == ws->shared.size() ? ws->shared[t] : detail::RowRange{0, op.n - 1};
      }
      partial[t] += detail::arap_local_step<Scalar, Dim>(op, x, op.cell_split(t, T), op.cell_split(t + 1, T), fit,
                                                         free, out, rows, origin, grad);
      if (B) ws->rows[t] = out.written;
    };
    auto finish = [&](int t) {
      int i0, i1;
      rows_of(t, i0, i1);
      if (B)  // part t completes its slice of B's rows and re-zeroes the buffers there
        for (int u = 1; u < T; ++u) {
          double* Bu = ws->scratch.data() + (u - 1) * nd;
          const int lo = std::max(i0, ws->rows[u].lo), hi = std::min(i1 - 1, ws->rows[u].hi);
          for (std::size_t id = std::size_t(lo) * Dim; id < std::size_t(hi + 1) * Dim; ++id) {
            B[id] += Bu[id];
            Bu[id] = 0;
          }
        }
      partial[t] += finish_rows(i0, i1);
    };
    if (B) {
      detail::parallel_parts(T, T, [&](int t) {
        int i0, i1;
        rows_of(t, i0, i1);
        partial[t] += start_rows(i0, i1);
      });
      detail::parallel_parts(T, T, local);
      detail::parallel_parts(T, T, finish);
    } else {
      detail::parallel_parts(T, T, [&](int t) { local(t), finish(t); });
    }
    for (int t = 0; t < T; ++t) e += partial[t];  // in part order: the same sum whichever thread ran a part
    return e + op.rest_energy;
  }
  (void)ws;
  e = start_rows(0, op.n);
  detail::RhsTarget out;
  out.B = B;
  e += detail::arap_local_step<Scalar, Dim>(op, x, 0, op.n_cells, fit, free, out, rows, origin, grad);
  e += finish_rows(0, op.n);
  return e + op.rest_energy;
}

template <class Scalar, int Dim>
double ArapSolver<Scalar, Dim>::local_step(const Scalar* at, double* grad, bool solved) {
  Model& m = *model_;
  if (!grad && m.opts.acceleration == ArapAcceleration::Lbfgs) grad = m.lbfgs.gradient();
  return evaluate(at, m.warm, m.B.data(), &m.ws, grad, solved);
}

}  // namespace deform
