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
#include <Eigen/SparseCore>
#include <Eigen/StdVector>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <functional>
#include <limits>
#include <numeric>
#include <string>
#include <tuple>
#include <type_traits>
#include <utility>
#include <vector>

#include "deform/cholmod_mode.hpp"
#include "deform/detail/arap_model.hpp"
#include "deform/detail/cotangent.hpp"
#include "deform/detail/guard.hpp"
#include "deform/detail/parallel.hpp"
#include "deform/mesh/checks.hpp"
#include "deform/procrustes.hpp"
#include "deform/status.hpp"

namespace deform {

/// Which rotation cells and edge sets make up the energy.
enum class ArapEnergy {
  Spokes,         ///< one rotation per vertex, its one-ring edges (Sorkine & Alexa 2007, eq. 3). With
                  ///< negative cotangent weights (obtuse or sliver simplices) a cell's energy can be
                  ///< negative and the rest pose need not be its minimum: set clamp_negative_weights,
                  ///< or use SpokesAndRims or Elements, whose terms are sums over whole simplices
  SpokesAndRims,  ///< per vertex, plus the rim edges of its one-ring simplices (Chao et al. 2010; libigl's default for surfaces)
  Elements        ///< one rotation per triangle (2D or 3D) or tetrahedron
};

/// What to do with a connected component that holds no handle (its system is
/// singular): eyes, teeth and buttons modelled as separate shells, a lid.
/// Vertices that no simplex references are never such a component: they are
/// not unknowns, and their rows of U are left as they are (docs/arap.md).
enum class ArapUnhandledComponents {
  Error,         ///< compute() fails and names the component
  KeepInPlace,   ///< the component is left out of the problem: its rows of U are not touched
  FollowNearest  ///< the component moves by the rigid motion that best fits the solved motion of
                 ///< the vertices nearest it at rest (rule: docs/arap.md#components-without-handles);
                 ///< kept in place when those vertices are collinear
};
/// Old name of ArapUnhandledComponents (docs/migration.md); kept for one release.
using UnhandledComponents [[deprecated("use ArapUnhandledComponents")]] = ArapUnhandledComponents;

/// Which rule ended a solve (ArapResult::stop). None of them is a failure.
enum class ArapStop {
  EnergyTolerance,        ///< the energy dropped by at most `tolerance` (relative) in an iteration
  DisplacementTolerance,  ///< a plain step moved no vertex more than `displacement_tolerance` of the diagonal
  IterationCap,           ///< max_iterations were done
  TimeBudget,             ///< max_seconds had passed
  Callback,               ///< on_iteration returned false
  NothingToSolve          ///< no free vertex (every vertex fixed, or max_iterations = 0)
};

/// Rotations of solve()'s first local step.
enum class ArapInitialRotations {
  FromTargets,  ///< fitted to U with the handles already moved to their targets (as libigl)
  FromGuess     ///< fitted to U as passed in, its handle rows included (rest pose: identity, i.e. a
                ///< Laplacian edit first; last frame: its rotations). Lower energy early on the bent
                ///< tube, but it can settle in a worse local minimum; see docs/arap.md.
};

/// Fixed-point acceleration of the local-global iteration.
enum class ArapAcceleration {
  None,     ///< plain local-global (monotone)
  Anderson,  ///< Anderson acceleration with an energy safeguard (Peng et al. 2018), still monotone
  Lbfgs,     ///< L-BFGS with the global step as the initial inverse Hessian (Liu et al. 2017) and an
             ///< Armijo backtracking line search that falls back to the plain step: monotone, no
             ///< extra solve
  Nesterov   ///< Nesterov momentum with function restart (O'Donoghue & Candes 2015): one pass over
             ///< three vectors an iteration, monotone (a step that raises E falls back to the plain
             ///< one); the tolerance is tested on a plain step
};

/// Settings of ArapSolver::compute (and of its solves); every field has its default.
/// The settings that shape the model and its factor. compute() on the mesh
/// of the last successful compute() with an equal ArapSetup only changes the
/// handles and the per-solve settings (no new factor); any difference here
/// builds and factors anew.
struct ArapSetup {
  /// Energy; default SpokesAndRims (as libigl for triangle meshes in 3D).
  ArapEnergy energy = ArapEnergy::SpokesAndRims;
  /// CHOLMOD factorization; default Auto: with threads, the split factor
  /// (simplicial, supernodal from 50k vertices); else CHOLMOD's choice.
  CholmodMode cholmod_mode = CholmodMode::Auto;
  /// Fill-reducing ordering; default Auto. Metis: slower compute(), faster
  /// iterations (less fill), for many solves on one factor.
  CholmodOrdering ordering = CholmodOrdering::Auto;
  /// Clamp negative cotangent weights to 0 (obtuse meshes); default false (as libigl).
  bool clamp_negative_weights = false;
  /// A simplex is degenerate (skipped, counted) when 2 * area <= this * sum of
  /// squared edges (tets: |det| <= this * longest edge^3); default 1e-12.
  double degenerate_tolerance = 1e-12;
  /// Components without a handle; default FollowNearest (each follows the
  /// geometry nearest it rigidly; info() says how many). Error reports them.
  ArapUnhandledComponents unhandled_components = ArapUnhandledComponents::FollowNearest;
  /// Region of interest: vertex indices that may move; empty (default) = all.
  /// Vertices outside stay where solve()'s U has them (those next to the ROI
  /// are its fixed boundary), so that regions can be edited one after
  /// another; only simplices that affect the ROI are kept, so the factor is
  /// of the ROI's size.
  std::vector<int> roi;

  /// Every field above, in order: operator== compares these, so a field
  /// missing here would let compute() reuse a stale factor (the tests count
  /// the fields and fail on a mismatch).
  auto fields() const noexcept { return std::tie(energy, cholmod_mode, ordering, clamp_negative_weights, degenerate_tolerance, unhandled_components, roi); }
};

/// Equal when every field of ArapSetup::fields() is equal.
inline bool operator==(const ArapSetup& a, const ArapSetup& b) { return a.fields() == b.fields(); }
/// Not operator==.
inline bool operator!=(const ArapSetup& a, const ArapSetup& b) { return !(a == b); }

/// Options of ArapSolver: the setup (ArapSetup, which shapes the factor) and
/// the per-solve settings below, which a compute() on the same problem
/// changes without a new factor.
struct ArapOptions : ArapSetup {
  /// Iteration cap of solve(); default 100.
  int max_iterations = 100;
  /// Stop when (E_prev - E) <= tolerance * E_prev; 0 disables this rule. Default 1e-6.
  double tolerance = 1e-6;
  /// Stop when a plain local-global step moves no free vertex by more than
  /// this times the bounding-box diagonal of the mesh at rest (referenced
  /// vertices); that step is taken and ends the solve. 0 disables this rule.
  /// Default 1e-4 (a tenth of a pixel on a view 1000 pixels across).
  double displacement_tolerance = 1e-4;
  /// Time budget of solve() in seconds: it stops after the first iteration
  /// that ends past it (status Ok, U the result so far). 0 (default): none.
  double max_seconds = 0;
  /// Acceleration of the local-global iteration; default Lbfgs, the least
  /// time to a tolerance and the lowest energy after a given number of
  /// iterations (it may settle in a different, lower minimum than plain).
  /// Nesterov: the cheapest accelerated iteration; None: plain local-global,
  /// the iteration libigl runs. Measurements: docs/results.md#arap.
  ArapAcceleration acceleration = ArapAcceleration::Lbfgs;
  /// Anderson window m (past iterates mixed), 1..16; default 5.
  int anderson_window = 5;
  /// L-BFGS pairs (s, y) kept, 1..16; default 4. Each costs two passes over
  /// 2 floats per unknown an iteration; past 4 the iterations barely drop.
  int lbfgs_memory = 4;
  /// Use threads; default true. The local step and right-hand side run on
  /// `threads` threads (from 512 cells); from 4096 vertices the factor is
  /// split in two halves that two threads factor and solve at once
  /// (CholmodLLT::analyze; Auto or Simplicial mode, AMD-type ordering).
  /// The threads are the library's worker pool, which a busy core delays
  /// by at most a part of a job (docs/performance.md). false: one thread.
  bool parallel = true;
  /// Threads when parallel; 0 (default): OpenMP's default (OMP_NUM_THREADS,
  /// else the cores), 1 without OpenMP; at most 64.
  int threads = 0;
  /// Closest-rotation method of the local step; default Fast.
  RotationMethod rotation_method = RotationMethod::Fast;
  /// With Fast, start each cell's rotation from the previous iteration's
  /// (closest_rotations_warm: certified per cell, redone cold when the check
  /// fails, so never less accurate); default true.
  bool warm_start_rotations = true;
  /// First local step; default FromTargets. A FromGuess step that would end
  /// above the initial energy (handles at targets) is redone FromTargets, so
  /// the energy never rises above it.
  ArapInitialRotations initial_rotations = ArapInitialRotations::FromTargets;
  /// Progress hook: called after each iteration with (iteration from 1,
  /// energy, seconds since solve() began); return false to stop early.
  /// Default empty (no call).
  std::function<bool(int, double, double)> on_iteration;
};

/// Result of ArapSolver::solve.
struct ArapResult {
  Status status;                      ///< Ok, or why not (U is untouched then)
  int iterations = 0;                 ///< local-global iterations done
  bool converged = false;             ///< the energy or the displacement tolerance was met
  ArapStop stop = ArapStop::NothingToSolve;  ///< the rule that ended the solve
  double displacement = 0;            ///< largest move of a free vertex in the last plain step, over the diagonal
  double energy = 0;                  ///< energy of the returned U (optimal rotations)
  double initial_energy = 0;          ///< energy of the initial guess (handles at targets)
  std::vector<double> energy_history; ///< energy after each iteration
  std::vector<double> time_history;   ///< seconds since solve() began, after each iteration
  int rejected_accelerations = 0;     ///< iterations whose accelerated step did not lower the energy
                                      ///< enough (after L-BFGS's line search) and were replaced by
                                      ///< the plain local-global step
};

namespace detail {

/// Threads of a solver: one thread-count rule for the library (resolve_threads),
/// at most kMaxThreads (the local step's parts).
constexpr int kArapMaxThreads = 64;
inline int arap_thread_count(const ArapOptions& o) {
  return std::min(resolve_threads(o.parallel, o.threads), kArapMaxThreads);
}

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
  ArapSolver(ArapSolver&&);
  /// Takes the whole solver state.
  ArapSolver& operator=(ArapSolver&&);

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
      if (ready_ && same_problem(V, F, options))  // only the handles or solve-time options differ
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
    result.status = detail::guarded([&] { return run(handle_positions, U, result); });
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
    double e = std::numeric_limits<double>::quiet_NaN();
    if (!ready_ || U.rows() != model_.n_input || U.cols() != Dim) return e;
    detail::guarded([&] {  // out of memory: NaN
      const auto& op = model_.op;
      std::vector<Scalar> x(static_cast<std::size_t>(op.n) * Dim);
      for (int i = 0; i < op.n; ++i)  // less the first row: the energy is the same, and a float x keeps its precision
        for (int d = 0; d < Dim; ++d)
          x[i * Dim + d] = static_cast<Scalar>(static_cast<double>(U(model_.act2glob[i], d)) -
                                               static_cast<double>(U(model_.act2glob[0], d)));
      detail::WarmRotations<Scalar, Dim> warm;
      warm.reset(static_cast<std::size_t>(op.n_cells));
      e = evaluate(x.data(), warm, nullptr, nullptr);
      return Status::Ok();
    });
    return e;
  }

  /// Numeric factorizations done by the current factor (a test hook).
  int factorizations() const noexcept { return model_.llt.factorizations(); }
  /// Factor rows added or deleted by handle changes since the last full
  /// factorization (a test and bench hook).
  int row_updates() const noexcept { return model_.llt.row_modifications(); }
  /// Unknowns of the global step (free vertices) and rotation cells.
  int free_vertices() const noexcept { return model_.n_free; }
  /// Rotation cells of the local step (one rotation each).
  int cells() const noexcept { return model_.op.n_cells; }
  /// Size of the factored system (free + fixed vertices of the problem).
  int system_size() const noexcept { return model_.op.n; }
  /// Degenerate simplices skipped by the last successful compute().
  int degenerate_simplices() const noexcept { return model_.degenerate; }
  /// Vertices in no row of F (not unknowns; solve() leaves their rows of U).
  int unreferenced_vertices() const noexcept { return model_.unreferenced; }
  /// Components without a handle that follow the solved geometry (FollowNearest).
  int following_components() const noexcept { return model_.followers.count() - model_.followers.kept(); }
  /// Components without a handle left where U has them (KeepInPlace, or
  /// FollowNearest with collinear nearest vertices).
  int kept_components() const noexcept { return model_.kept_in_place; }
  /// True when CHOLMOD chose (or was set to) a supernodal factor.
  bool is_supernodal() const noexcept { return model_.llt.is_supernodal(); }
  /// True when the factor was split in two halves that two threads factor
  /// and solve at once (ArapOptions::parallel; see CholmodLLT::analyze).
  /// A handle change that frees a vertex fixed at compute() can couple the
  /// halves; the factor then stays exact and solves on one thread.
  bool split_factor() const noexcept { return model_.llt.is_split(); }
  /// Nonzeros in the factor L (fill) of the last successful compute().
  double factor_nonzeros() const noexcept { return model_.llt.factor_nonzeros(); }
  /// Reciprocal condition estimate of the factored system (CHOLMOD's, from the diagonal).
  double rcond() noexcept { return model_.llt.rcond(); }
  /// Bench hook: one global step (a CHOLMOD solve with Dim right-hand sides)
  /// on the last right-hand side, the floor of an iteration's cost.
  Status repeat_global_step() noexcept {
    return detail::guarded([&] {
      if (!ready_ || model_.op.n == 0) return Status::not_initialized("ARAP: nothing to solve");
      return global_step();
    });
  }

 private:
  /// Cells from which the local step runs on the option's threads: below,
  /// handing out a job costs more than the second thread saves
  /// (docs/performance.md, bench_first_use).
  static constexpr int kParallelLocalStepFrom = 2048;
  /// Vertices from which compute() starts the worker threads (a vertex
  /// cell per vertex, two triangles per vertex with Elements).
  static constexpr int kThreadsFrom = kParallelLocalStepFrom / 2;
  static constexpr int kMaxThreads = detail::kArapMaxThreads;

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
  static Status index_handles(const std::vector<int>& handles, int n, std::vector<int>& handle_of);

  /// Same mesh and an equal ArapSetup as the model.
  template <class DerivedV, class DerivedF>
  bool same_problem(const Eigen::MatrixBase<DerivedV>& V, const Eigen::MatrixBase<DerivedF>& F, const ArapOptions& o) const;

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
  template <class DerivedP, class DerivedU>
  Status run(const Eigen::MatrixBase<DerivedP>& P, Eigen::MatrixBase<DerivedU>& U, ArapResult& res);

  /// The iteration of solve() on the model's x (the guess, handles at their
  /// targets; with guess_start, g holds the guess with U's handle rows), with
  /// the options' accelerator.
  Status iterate(bool guess_start, ArapResult& res);
  /// The loop: global step, the accelerator's step or the plain one, the
  /// history and the stop rules (detail/arap_accelerator.hpp).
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

  /// Rigid motions of the follower components (detail/arap_followers.hpp),
  /// fitted to U's solved rows.
  template <class DerivedU>
  void move_followers(Eigen::MatrixBase<DerivedU>& U);
  /// Their rotations and translations (into model_.followers), from the
  /// solved rows read(U, i, d) of the caller's matrix.
  void fit_followers(double (*read)(const void*, int, int), const void* U);

  Model model_;
  Status info_ = Status::not_initialized("ARAP: compute() has not been called");
  bool ready_ = false;
};

}  // namespace deform

#define DEFORM_ARAP_HPP_DECLARED
// The stages, in order of use (each defines ArapSolver members):
#include "deform/detail/arap_build.hpp"       // compute(): weights, components, ROI, assembly, factor
#include "deform/detail/arap_handles.hpp"     // update_handles(): factor row updates
#include "deform/detail/arap_local_step.hpp"  // rotations and right-hand side
#include "deform/detail/arap_solve.hpp"       // solve(): the iteration, acceleration, stop rules

#ifdef DEFORM_EXTERN_TEMPLATES
// deform::compiled holds these instantiations (src/arap_*.cpp): a translation
// unit built with it compiles none of ArapSolver's members.
namespace deform {
extern template class ArapSolver<float, 2>;
extern template class ArapSolver<float, 3>;
extern template class ArapSolver<double, 2>;
extern template class ArapSolver<double, 3>;
}  // namespace deform
#endif
