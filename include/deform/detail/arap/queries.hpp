// What an ArapSolver reports about its model: the energy of a deformation,
// the diagnostics, the factor's condition, and the bench's global step.
//
// Part of deform/arap.hpp, which includes it after declaring ArapSolver;
// not a standalone header.
#pragma once

#ifndef DEFORM_ARAP_HPP_DECLARED
#error "include <deform/arap.hpp>, not detail/arap/queries.hpp"
#endif

namespace deform {

template <class Scalar, int Dim>
double ArapSolver<Scalar, Dim>::energy_of(const detail::DenseReader& U) const noexcept {
  double e = std::numeric_limits<double>::quiet_NaN();
  if (!ready_ || U.rows() != model_->n_input || U.cols() != Dim) return e;
  detail::guarded([&] {  // out of memory: NaN
    const Model& m = *model_;
    const auto& op = m.op;
    std::vector<Scalar> x(static_cast<std::size_t>(op.n) * Dim);
    for (int i = 0; i < op.n; ++i)  // less the first row: the energy is the same, and a float x keeps its precision
      for (int d = 0; d < Dim; ++d)
        x[i * Dim + d] = static_cast<Scalar>(U.at(m.act2glob[i], d) - U.at(m.act2glob[0], d));
    detail::WarmRotations<Scalar, Dim> warm;
    warm.reset(static_cast<std::size_t>(op.n_cells));
    e = evaluate(x.data(), warm, nullptr, nullptr);
    return Status::Ok();
  });
  return e;
}

template <class Scalar, int Dim>
ArapDiagnostics ArapSolver<Scalar, Dim>::diagnostics() const noexcept {
  ArapDiagnostics d;
  if (!model_) return d;
  const Model& m = *model_;
  d.factorizations = m.llt.factorizations();
  d.row_updates = m.llt.row_modifications();
  d.free_vertices = m.n_free;
  d.cells = m.op.n_cells;
  d.system_size = m.op.n;
  d.degenerate_simplices = m.degenerate;
  d.unreferenced_vertices = m.unreferenced;
  d.following_components = m.followers.count() - m.followers.kept();
  d.kept_components = m.kept_in_place;
  d.supernodal = m.llt.is_supernodal();
  d.split_factor = m.llt.is_split();
  d.factor_nonzeros = m.llt.factor_nonzeros();
  return d;
}

template <class Scalar, int Dim>
double ArapSolver<Scalar, Dim>::rcond() noexcept {
  return model_ ? model_->llt.rcond() : 0.0;
}

template <class Scalar, int Dim>
Status ArapSolver<Scalar, Dim>::repeat_global_step() noexcept {
  return detail::guarded([&] {
    if (!ready_ || model_->op.n == 0) return Status::not_initialized("ARAP: nothing to solve");
    return global_step();
  });
}

}  // namespace deform
