// As-rigid-as-possible deformation (Sorkine & Alexa 2007), local-global.
//
//   E(U, R) = sum_k sum_{(i,j) in cell k} w_ij |(u_i - u_j) - R_k (v_i - v_j)|^2
//
// over vertex positions U and per-cell rotations R, with handle vertices fixed
// to targets. Local step: R_k = closest rotation to the cell's covariance
// (deform::closest_rotations, batch). Global step: L U = b(R), L the cotangent
// Laplacian with the fixed vertices' rows replaced by identity rows; L depends
// on neither U nor R, so it is factored once (CHOLMOD, in double) and each
// iteration is one solve with Dim right-hand sides. Link deform::cholmod.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <limits>
#include <memory>
#include <vector>

#include "deform/arap_options.hpp"
#include "deform/detail/arap/dense_view.hpp"
#include "deform/detail/common/guard.hpp"
#include "deform/status.hpp"

namespace deform {

namespace detail {
// Defined by the stages (deform::compiled holds them instantiated).
template <class Scalar, int Dim, class Options>
struct ArapModel;
template <class Scalar, int Dim>
struct ArapWorkspace;
template <class Scalar, int Dim>
struct ArapOperator;
template <class Scalar, int Dim>
struct WarmRotations;
}  // namespace detail

/// ARAP deformation of a triangle mesh (Dim 2 or 3) or tet mesh (Dim 3).
/// Scalar (float or double) is used for positions and rotations; the
/// Laplacian is factored in double.
template <class Scalar, int Dim>
class ArapSolver {
  static_assert(Dim == 2 || Dim == 3, "ArapSolver: Dim is 2 or 3");

 public:
  using Mat = Eigen::Matrix<Scalar, Dim, Dim>;  ///< a rotation
  using MatrixX = Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>;  ///< positions, #V by Dim

  /// Empty; info() is NotInitialized until compute() succeeds.
  ArapSolver();
  /// Frees the factor.
  ~ArapSolver();
  /// Takes the whole solver state (move only: the factor is not copied).
  ArapSolver(ArapSolver&&) noexcept;
  /// Takes the whole solver state.
  ArapSolver& operator=(ArapSolver&&) noexcept;

  /// V: #V by Dim rest positions. F: #F by 3 (triangles) or #F by 4 (tets,
  /// Dim 3), indices into V. handles: vertex indices fixed to targets in
  /// solve(). Builds weights and the Laplacian and factors it. On failure
  /// info() says why and the previous good state (if any) stays usable.
  /// On success info() is Ok; its message lists what was skipped, if anything.
  template <class DerivedV, class DerivedF>
  ArapSolver& compute(const Eigen::MatrixBase<DerivedV>& V, const Eigen::MatrixBase<DerivedF>& F,
                      const std::vector<int>& handles, const ArapOptions& options = {}) noexcept {
    info_ = detail::guarded([&] {
      if (Status bad = validate(options); !bad.ok()) return bad;
      if (ready_ && same_problem(detail::DenseReader(V), detail::DenseReader(F), options))  // only the handles or solve-time options differ
        return change_handles(handles, &options);
      return replace_model(V.template cast<double>(), F.template cast<std::int64_t>(), handles, options);
    });
    return *this;
  }

  /// Changes the handles of the last successful compute() (same mesh and
  /// options) without refactoring where it can: a vertex that becomes a
  /// handle deletes its row of the LDL^T factor, one that stops being a
  /// handle adds its row back (CHOLMOD rowdel / rowadd, Davis & Hager 2005),
  /// each costing about a triangular solve rather than a factorization.
  /// Falls back to a full compute() from the stored mesh when the change
  /// reaches outside the current problem (a component gains its first or
  /// loses its last anchor) or touches many rows at once. compute() with
  /// the same V, F and options takes this path by itself. On failure nothing
  /// changes and info() says why.
  ArapSolver& update_handles(const std::vector<int>& handles) noexcept {
    info_ = detail::guarded([&] {
      if (!ready_) return Status::not_initialized("ARAP: update_handles() before a successful compute()");
      return change_handles(handles, nullptr);
    });
    return *this;
  }

  /// Status of the last compute() or update_handles().
  const Status& info() const noexcept { return info_; }

  /// handle_positions: #handles by Dim targets (in the order of `handles`).
  /// U: #V by Dim; the initial guess on entry (rows of free vertices), the
  /// result on exit. Only the rows of free vertices and handles are
  /// written: rows outside the ROI (its boundary is read from U), of
  /// unreferenced vertices or of a component kept in place are not touched.
  /// On failure U is untouched. Reuses the factorization.
  template <class DerivedP, class DerivedU>
  ArapResult solve(const Eigen::MatrixBase<DerivedP>& handle_positions, Eigen::MatrixBase<DerivedU>& U) noexcept {
    ArapResult result;
    result.status = detail::guarded([&] { return run(detail::DenseReader(handle_positions), detail::DenseWriter(U), result); });
    return result;
  }
  /// Overload for temporaries such as Eigen::Map or a block.
  template <class DerivedP, class DerivedU>
  ArapResult solve(const Eigen::MatrixBase<DerivedP>& handle_positions, Eigen::MatrixBase<DerivedU>&& U) noexcept {
    return solve(handle_positions, U);
  }

  /// Energy of U (#V by Dim) with optimal rotations, over the cells of the
  /// problem. NaN if the solver is not ready or U has the wrong shape.
  template <class DerivedU>
  double energy(const Eigen::MatrixBase<DerivedU>& U) const noexcept {
    return energy_of(detail::DenseReader(U));
  }

  /// Counts and flags of the current model and factor (what compute() built,
  /// what handle changes did).
  ArapDiagnostics diagnostics() const noexcept;
  /// @cond DEPRECATED
  // The accessors before diagnostics(), kept for one release (docs/migration.md).
  [[deprecated("use diagnostics().factorizations")]] int factorizations() const noexcept { return diagnostics().factorizations; }
  [[deprecated("use diagnostics().row_updates")]] int row_updates() const noexcept { return diagnostics().row_updates; }
  [[deprecated("use diagnostics().free_vertices")]] int free_vertices() const noexcept { return diagnostics().free_vertices; }
  [[deprecated("use diagnostics().cells")]] int cells() const noexcept { return diagnostics().cells; }
  [[deprecated("use diagnostics().system_size")]] int system_size() const noexcept { return diagnostics().system_size; }
  [[deprecated("use diagnostics().degenerate_simplices")]] int degenerate_simplices() const noexcept { return diagnostics().degenerate_simplices; }
  [[deprecated("use diagnostics().unreferenced_vertices")]] int unreferenced_vertices() const noexcept { return diagnostics().unreferenced_vertices; }
  [[deprecated("use diagnostics().following_components")]] int following_components() const noexcept { return diagnostics().following_components; }
  [[deprecated("use diagnostics().kept_components")]] int kept_components() const noexcept { return diagnostics().kept_components; }
  [[deprecated("use diagnostics().supernodal")]] bool is_supernodal() const noexcept { return diagnostics().supernodal; }
  [[deprecated("use diagnostics().split_factor")]] bool split_factor() const noexcept { return diagnostics().split_factor; }
  [[deprecated("use diagnostics().factor_nonzeros")]] double factor_nonzeros() const noexcept { return diagnostics().factor_nonzeros; }
  /// @endcond
  /// Reciprocal condition estimate of the factored system (CHOLMOD's, from the diagonal).
  double rcond() noexcept;
  /// Bench hook: one global step (a CHOLMOD solve with Dim right-hand sides)
  /// on the last right-hand side, the floor of an iteration's cost.
  Status repeat_global_step() noexcept;

 private:
  /// Cells from which the local step runs on the option's threads: below,
  /// handing out a job costs more than the second thread saves
  /// (docs/performance.md, bench_first_use).
  static constexpr int kParallelLocalStepFrom = 2048;
  /// Vertices from which compute() starts the worker threads (a vertex
  /// cell per vertex, two triangles per vertex with Elements).
  static constexpr int kThreadsFrom = kParallelLocalStepFrom / 2;

  using Workspace = detail::ArapWorkspace<Scalar, Dim>;
  using Model = detail::ArapModel<Scalar, Dim, ArapOptions>;

  static constexpr int kReservedHistory = 1 << 20;  // iterations whose history solve() reserves
  static constexpr double kSolvedEnergySpread = 1e6;  // largest max/min of L's diagonal for energy_from_solve

  /// Fields of o outside their documented ranges, by name.
  static Status validate(const ArapOptions& o);

  /// Capacity for solve()'s bfix under the free mask: its fixed rows and the
  /// free rows next to a fixed one (solves then allocate nothing for it).
  static void reserve_bfix(const detail::ArapOperator<Scalar, Dim>& op, const std::vector<unsigned char>& free,
                           std::vector<int>& rows, std::vector<double>& vals);

  /// handle_of: per vertex, its index in handles or -1.
  static Status index_handles(const std::vector<int>& handles, int n, const std::vector<int>& roi,
                              std::vector<int>& handle_of);

  /// Same mesh and an equal ArapSetup as the model.
  bool same_problem(const detail::DenseReader& V, const detail::DenseReader& F, const ArapOptions& o) const;

  /// New handles for the current mesh: row updates of the factor, or a full
  /// build from the stored mesh when they do not suffice. new_options, if
  /// given, differ from the model's only in solve-time fields.
  Status change_handles(const std::vector<int>& handles, const ArapOptions* new_options);

  /// The mesh as compute() reads it (exact for float, double and integer
  /// inputs), so that the build is one function per ArapSolver type, which
  /// deform::compiled instantiates once.
  using IndexMatrix = Eigen::Matrix<std::int64_t, Eigen::Dynamic, Eigen::Dynamic>;
  static Status build(const Eigen::MatrixXd& V, const IndexMatrix& F, const std::vector<int>& handles,
                      const ArapOptions& o, Model& m);
  /// build() into a new model, which replaces the current one on success.
  Status replace_model(const Eigen::MatrixXd& V, const IndexMatrix& F, const std::vector<int>& handles,
                       const ArapOptions& o);

  /// Local step at x (rotations warm-started from warm_state where enabled,
  /// which then moves on to them); with B, also the right-hand side
  /// b(R) + bfix into B (n by Dim, row-major), using
  /// ws's per-thread buffers, and with grad too, the energy's gradient
  /// 2 (L x - b(R)) on the free rows, 0 on the fixed ones (n by Dim,
  /// row-major). solved: x is the global step's solution for the B passed in
  /// (double only), so that (L x)_i = B_i - bfix_i on the free rows and the
  /// quadratic term needs L only on the fixed rows. Returns the energy at x
  /// with rotations R.
  double evaluate(const Scalar* x, detail::WarmRotations<Scalar, Dim>& warm_state, double* B, Workspace* ws,
                  double* grad = nullptr, bool solved = false) const;

  /// The solve's local step at `at`: energy, rotations, right-hand side,
  /// and with L-BFGS the gradient (into `grad`, by default the current one).
  double local_step(const Scalar* at, double* grad = nullptr, bool solved = false);


  /// Global step: solves for g from B.
  Status global_step();

  /// solve(): reads the targets P and the guess U into the model, iterates,
  /// writes U.
  Status run(const detail::DenseReader& P, const detail::DenseWriter& U, ArapResult& res);

  /// The iteration of solve() on the model's x (the guess, handles at their
  /// targets; with guess_start, g holds the guess with U's handle rows), with
  /// the options' accelerator.
  Status iterate(bool guess_start, ArapResult& res);
  /// The loop: global step, the accelerator's step or the plain one, the
  /// history and the stop rules (detail/arap/accelerator.hpp).
  template <class Accelerator>
  Status iterate_with(Accelerator& acc, bool guess_start, ArapResult& res);
  /// One accelerated iteration after the global step from x (energy E): the
  /// accelerator's trials until one meets its bound, else the plain step G(x).
  /// Leaves x, rotations, B (and L-BFGS's gradient) at the accepted point;
  /// returns its energy.
  template <class Accelerator>
  double accelerated_step(Accelerator& acc, double E, ArapResult& res);

  /// Largest |g_i - x_i| over the free vertices (g: the global step's solution from x).
  double plain_step_length() const;

  /// Rigid motions of the follower components (detail/arap/followers.hpp),
  /// fitted to U's solved rows.
  void move_followers(const detail::DenseWriter& U);
  /// energy(): U (#V by Dim) less its first active row, with fresh rotations.
  double energy_of(const detail::DenseReader& U) const noexcept;

  std::unique_ptr<Model> model_;  // set by the first successful compute()
  Status info_ = Status::not_initialized("ARAP: compute() has not been called");
  bool ready_ = false;
};

}  // namespace deform

#ifndef DEFORM_EXTERN_TEMPLATES
// The members, defined by the stages in order of use. deform::compiled holds
// them instantiated (src/arap_*.cpp), so that a translation unit built with
// it parses none of them.
#include "deform/procrustes.hpp"
#include "deform/mesh/checks.hpp"
#include "deform/detail/arap/model.hpp"
#include "deform/detail/sparse/cotangent.hpp"
#include "deform/detail/common/parallel.hpp"
#define DEFORM_ARAP_HPP_DECLARED
#include "deform/detail/arap/build.hpp"       // compute(): weights, components, ROI, assembly, factor
#include "deform/detail/arap/handles.hpp"     // update_handles(): factor row updates
#include "deform/detail/arap/local_step.hpp"  // rotations and right-hand side
#include "deform/detail/arap/solve.hpp"       // solve(): the iteration, acceleration, stop rules
#include "deform/detail/arap/queries.hpp"     // energy(), diagnostics(), rcond()
#else
namespace deform {
extern template class ArapSolver<float, 2>;
extern template class ArapSolver<float, 3>;
extern template class ArapSolver<double, 2>;
extern template class ArapSolver<double, 3>;
}  // namespace deform
#endif
