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
#include <functional>
#include <limits>
#include <numeric>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "deform/cholmod_mode.hpp"
#include "deform/detail/arap_anderson.hpp"
#include "deform/detail/arap_followers.hpp"
#include "deform/detail/arap_lbfgs.hpp"
#include "deform/detail/arap_nesterov.hpp"
#include "deform/detail/arap_operator.hpp"
#include "deform/detail/cholmod.hpp"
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
enum class UnhandledComponents {
  Error,         ///< compute() fails and names the component
  KeepInPlace,   ///< the component is left out of the problem: its rows of U are not touched
  FollowNearest  ///< the component moves by the rigid motion that best fits the solved motion of
                 ///< the vertices nearest it at rest (rule: docs/arap.md#components-without-handles);
                 ///< kept in place when those vertices are collinear
};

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
struct ArapOptions {
  /// Energy; default SpokesAndRims (as libigl for triangle meshes in 3D).
  ArapEnergy energy = ArapEnergy::SpokesAndRims;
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
  /// CHOLMOD factorization; default Auto: with threads, the split factor
  /// (simplicial, supernodal from 50k vertices); else CHOLMOD's choice.
  CholmodMode cholmod_mode = CholmodMode::Auto;
  /// Fill-reducing ordering; default Auto. Metis: slower compute(), faster
  /// iterations (less fill), for many solves on one factor.
  CholmodOrdering ordering = CholmodOrdering::Auto;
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
  /// Clamp negative cotangent weights to 0 (obtuse meshes); default false (as libigl).
  bool clamp_negative_weights = false;
  /// A simplex is degenerate (skipped, counted) when 2 * area <= this * sum of
  /// squared edges (tets: |det| <= this * longest edge^3); default 1e-12.
  double degenerate_tolerance = 1e-12;
  /// Components without a handle; default FollowNearest (each follows the
  /// geometry nearest it rigidly; info() says how many). Error reports them.
  UnhandledComponents unhandled_components = UnhandledComponents::FollowNearest;
  /// Region of interest: vertex indices that may move; empty (default) = all.
  /// Vertices outside stay where solve()'s U has them (those next to the ROI
  /// are its fixed boundary), so that regions can be edited one after
  /// another; only simplices that affect the ROI are kept, so the factor is
  /// of the ROI's size.
  std::vector<int> roi;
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
  int rejected_accelerations = 0;     ///< Anderson steps undone by the energy safeguard; L-BFGS line
                                      ///< searches that ended on the plain step; Nesterov restarts
                                      ///< on a rise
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

  ArapSolver() = default;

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
      Model trial;
      Status s = build(V, F, handles, options, trial);
      if (s.ok()) {
        std::swap(model_, trial);
        ready_ = true;
      }
      return s;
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

  /// Per-thread right-hand-side buffers of evaluate(); zero between calls.
  struct Workspace {
    std::vector<double> scratch;           // (threads - 1) * n * Dim
    std::vector<detail::RowRange> rows;    // per thread: rows it wrote into its buffer
    std::vector<detail::RowRange> shared;  // per thread: rows its cells share with other threads'
    /// Thread t takes cells [op.cell_split(t, threads), op.cell_split(t + 1, threads));
    /// thread 0 adds straight into B, the others only their shared rows into
    /// their buffers (with a banded vertex order, a thin band) and the rest
    /// into B too.
    void size_for(int threads, const detail::ArapOperator<Scalar, Dim>& op) {
      const std::size_t T = static_cast<std::size_t>(std::max(threads, 1));
      scratch.assign((T - 1) * static_cast<std::size_t>(op.n) * Dim, 0.0);
      rows.assign(T, detail::RowRange{});
      std::vector<detail::RowRange> own(T);
      for (std::size_t t = 0; t < T; ++t)
        own[t] = detail::cell_rows(op, op.cell_split(static_cast<long>(t), static_cast<long>(T)),
                                   op.cell_split(static_cast<long>(t + 1), static_cast<long>(T)));
      shared.assign(T, detail::RowRange{});
      for (std::size_t t = 1; t < T; ++t) {
        detail::RowRange others;
        for (std::size_t u = 0; u < T; ++u)
          if (u != t && own[u].lo <= own[u].hi) others.add(own[u].lo), others.add(own[u].hi);
        shared[t] = {std::max(own[t].lo, others.lo), std::min(own[t].hi, others.hi)};
      }
    }
  };

  struct Model {
    int n_input = 0;  // #V
    int nv = 3;       // corners per simplex
    int n_free = 0;
    int threads = 1;
    int degenerate = 0;
    int unreferenced = 0;               // vertices in no row of F
    int kept_in_place = 0;              // components without handles left where U has them
    double diagonal = 0;                // bounding-box diagonal at rest (vertices in some row of F)
    detail::ArapFollowers<Dim> followers;
    ArapOptions opts;
    std::vector<int> handles;
    std::vector<int> handle_of;         // per input vertex: index in handles or -1
    std::vector<int> act2glob;          // active -> input vertex
    std::vector<int> glob2act;          // input vertex -> active index or -1
    std::vector<int> comp;              // per input vertex: component (good simplices; singletons for the rest)
    std::vector<int> comp_anchors;      // per component: handles + vertices outside the ROI
    std::vector<unsigned char> comp_excluded;  // per component: kept in place (no anchor)
    std::vector<unsigned char> in_problem;     // per input vertex: in the ROI, referenced, not excluded
    std::vector<double> V_in;           // #V by Dim row-major, as given (for handle changes)
    std::vector<int> F_in;              // #F by nv row-major
    std::string note;                   // what compute() skipped, repeated by handle changes
    std::vector<int> handle_act;        // per handle: active index or -1
    std::vector<unsigned char> free;    // per active vertex
    detail::ArapOperator<Scalar, Dim> op;
    detail::CholmodLLT llt;
    bool energy_from_solve = true;       // plain steps may take the energy's quadratic term from the solve
    // Per-solve buffers, allocated in compute().
    std::vector<Scalar> x, g, x0;        // n by Dim, row-major
    std::vector<double> B, X;            // n by Dim, row-major
    std::vector<int> bfix_rows;          // rows where bfix (fixed positions, -L_fixed x_fixed) is nonzero, ascending
    std::vector<double> bfix_vals;       // bfix_rows by Dim
    detail::WarmRotations<Scalar, Dim> warm;  // the last local step's rotations
    detail::Anderson<Scalar> aa;
    detail::Lbfgs<Scalar> lbfgs;
    detail::Nesterov<Scalar> nesterov;
    Workspace ws;
  };

  static constexpr int kReservedHistory = 1 << 20;  // iterations whose history solve() reserves
  static constexpr double kSolvedEnergySpread = 1e6;  // largest max/min of L's diagonal for energy_from_solve

  /// Fields of o outside their documented ranges, by name.
  static Status validate(const ArapOptions& o) {
    using std::to_string;
    if (o.max_iterations < 0) return Status::invalid_input("ARAP: max_iterations must be >= 0, got " + to_string(o.max_iterations));
    if (!(o.tolerance >= 0)) return Status::invalid_input("ARAP: tolerance must be >= 0 (0 disables it)");
    if (!(o.displacement_tolerance >= 0))
      return Status::invalid_input("ARAP: displacement_tolerance must be >= 0 (0 disables it)");
    if (!(o.max_seconds >= 0)) return Status::invalid_input("ARAP: max_seconds must be >= 0 (0: no budget)");
    if (o.anderson_window < 1 || o.anderson_window > detail::Anderson<Scalar>::kMaxWindow)
      return Status::invalid_input("ARAP: anderson_window must be in 1.." + to_string(detail::Anderson<Scalar>::kMaxWindow) + ", got " +
                                   to_string(o.anderson_window));
    if (o.lbfgs_memory < 1 || o.lbfgs_memory > detail::Lbfgs<Scalar>::kMaxMemory)
      return Status::invalid_input("ARAP: lbfgs_memory must be in 1.." + to_string(detail::Lbfgs<Scalar>::kMaxMemory) + ", got " +
                                   to_string(o.lbfgs_memory));
    if (o.threads < 0) return Status::invalid_input("ARAP: threads must be >= 0 (0: OpenMP's default), got " + to_string(o.threads));
    if (!(o.degenerate_tolerance >= 0) || !std::isfinite(o.degenerate_tolerance))
      return Status::invalid_input("ARAP: degenerate_tolerance must be finite and >= 0");
    // enumerators cast from outside their range (a file, a binding)
    const auto within = [](auto e, auto last) { return int(e) >= 0 && int(e) <= int(last); };
    const char* bad_enum = !within(o.energy, ArapEnergy::Elements)                        ? "energy"
                           : !within(o.acceleration, ArapAcceleration::Nesterov)          ? "acceleration"
                           : !within(o.cholmod_mode, CholmodMode::Supernodal)             ? "cholmod_mode"
                           : !within(o.ordering, CholmodOrdering::Metis)                  ? "ordering"
                           : !within(o.unhandled_components, UnhandledComponents::FollowNearest) ? "unhandled_components"
                           : !within(o.rotation_method, RotationMethod::Mueller)           ? "rotation_method"
                           : !within(o.initial_rotations, ArapInitialRotations::FromGuess) ? "initial_rotations"
                                                                                           : nullptr;
    if (bad_enum) return Status::invalid_input(std::string("ARAP: ") + bad_enum + " is not one of its enumerators");
    return Status::Ok();
  }

  /// Capacity for solve()'s bfix under the free mask: its fixed rows and the
  /// free rows next to a fixed one (solves then allocate nothing for it).
  static void reserve_bfix(const detail::ArapOperator<Scalar, Dim>& op, const std::vector<unsigned char>& free,
                           std::vector<int>& rows, std::vector<double>& vals) {
    std::size_t count = 0;
    for (int i = 0; i < op.n; ++i) {
      bool touched = !free[i];
      for (int s = op.L.ptr[i]; s < op.L.ptr[i + 1] && !touched; ++s) touched = !free[op.L.idx[s]];
      count += touched;
    }
    rows.reserve(count);
    vals.reserve(count * Dim);
  }

  /// handle_of: per vertex, its index in handles or -1.
  static Status index_handles(const std::vector<int>& handles, int n, std::vector<int>& handle_of) {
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
    return Status::Ok();
  }

  /// Same mesh and the same options that shape the factor as the model.
  template <class DerivedV, class DerivedF>
  bool same_problem(const Eigen::MatrixBase<DerivedV>& V, const Eigen::MatrixBase<DerivedF>& F, const ArapOptions& o) const {
    const Model& m = model_;
    const ArapOptions& p = m.opts;
    if (o.energy != p.energy || o.cholmod_mode != p.cholmod_mode || o.ordering != p.ordering || o.clamp_negative_weights != p.clamp_negative_weights ||
        o.degenerate_tolerance != p.degenerate_tolerance || o.unhandled_components != p.unhandled_components || o.roi != p.roi)
      return false;
    if (V.rows() != m.n_input || V.cols() != Dim || F.cols() != m.nv ||
        static_cast<std::size_t>(F.rows()) * static_cast<std::size_t>(m.nv) != m.F_in.size())
      return false;
    for (Eigen::Index i = 0; i < V.rows(); ++i)
      for (int d = 0; d < Dim; ++d)
        if (static_cast<double>(V(i, d)) != m.V_in[static_cast<std::size_t>(i) * Dim + d]) return false;
    for (Eigen::Index f = 0; f < F.rows(); ++f)
      for (int c = 0; c < m.nv; ++c)
        if (F(f, c) != m.F_in[static_cast<std::size_t>(f) * m.nv + c]) return false;
    return true;
  }

  /// New handles for the current mesh: row updates of the factor, or a full
  /// build from the stored mesh when they do not suffice. new_options, if
  /// given, differ from the model's only in solve-time fields.
  Status change_handles(const std::vector<int>& handles, const ArapOptions* new_options) {
    Model& m = model_;
    const ArapOptions& o = new_options ? *new_options : m.opts;
    std::vector<int> handle_of;
    const Status hs = index_handles(handles, m.n_input, handle_of);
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
      Model trial;
      const Status s = build(V, F, handles, o, trial);
      if (s.ok()) std::swap(model_, trial);
      return s;
    }
    // Everything that can throw happens before the factor changes.
    std::vector<unsigned char> free_now = m.free;
    for (const int a : deleted) free_now[a] = 0;
    std::vector<int> new_handles = handles, new_handle_act(handles.size());
    for (std::size_t h = 0; h < handles.size(); ++h) new_handle_act[h] = m.glob2act[handles[h]];
    ArapOptions new_opts = o;
    const bool reinit_aa = new_options && o.acceleration == ArapAcceleration::Anderson &&
                           (m.opts.acceleration != o.acceleration || m.opts.anderson_window != o.anderson_window);
    detail::Anderson<Scalar> new_aa;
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

  template <class DerivedV, class DerivedF>
  static Status build(const Eigen::MatrixBase<DerivedV>& V, const Eigen::MatrixBase<DerivedF>& F,
                      const std::vector<int>& handles, const ArapOptions& o, Model& m) {
    using std::to_string;
    using VecD = Eigen::Matrix<double, Dim, 1>;
    const Eigen::Index nV = V.rows(), nF = F.rows();
    if (nV == 0) return Status::invalid_input("ARAP: empty mesh (V has no rows)");
    if (nF == 0) return Status::invalid_input("ARAP: empty mesh (F has no rows)");
    if (V.cols() != Dim) return Status::invalid_input("ARAP: V must be #V by " + to_string(Dim) + ", got " + to_string(V.cols()) + " columns");
    if (F.cols() != 3 && !(F.cols() == 4 && Dim == 3))
      return Status::invalid_input("ARAP: F must be #F by 3 (triangles) or, in 3D, #F by 4 (tets); got " + to_string(F.cols()) + " columns");
    if (nV >= std::numeric_limits<int>::max() / 16) return Status::invalid_input("ARAP: too many vertices");
    if (const Status bad = validate(o); !bad.ok()) return bad;
    const int n = static_cast<int>(nV), nv = static_cast<int>(F.cols()), ne = detail::simplex_edge_count(nv);
    const std::size_t ns = static_cast<std::size_t>(nF);
    for (int i = 0; i < n; ++i)
      for (int d = 0; d < Dim; ++d)
        if (!std::isfinite(static_cast<double>(V(i, d))))
          return Status::invalid_input("ARAP: V(" + to_string(i) + ", " + to_string(d) + ") is not finite");
    if constexpr (!std::is_same_v<Scalar, double>) {
      // The local step forms products of two coordinates in Scalar.
      double extent = 0;
      for (int d = 0; d < Dim && n > 0; ++d)
        extent = std::max(extent, static_cast<double>(V.col(d).maxCoeff()) - static_cast<double>(V.col(d).minCoeff()));
      const double limit = std::sqrt(static_cast<double>(std::numeric_limits<Scalar>::max())) / 16;
      if (extent > limit)
        return Status::invalid_input("ARAP: the mesh spans " + to_string(extent) + ", beyond what a " +
                                     "single-precision solver can square (" + to_string(limit) + "); use double");
    }
    std::vector<int> S(ns * nv);
    for (std::size_t s = 0; s < ns; ++s)
      for (int c = 0; c < nv; ++c) {
        const auto idx = F(static_cast<Eigen::Index>(s), c);
        if (idx < 0 || idx >= nV)
          return Status::invalid_input("ARAP: F(" + to_string(s) + ", " + to_string(c) + ") = " + to_string(static_cast<long long>(idx)) +
                                       " is out of range [0, " + to_string(n) + ")");
        S[s * nv + c] = static_cast<int>(idx);
      }
    std::vector<int> handle_of;
    const Status hs = index_handles(handles, n, handle_of);
    if (!hs.ok()) return hs;
    std::vector<unsigned char> in_roi(static_cast<std::size_t>(n), o.roi.empty() ? 1 : 0);
    for (std::size_t r = 0; r < o.roi.size(); ++r) {
      const int v = o.roi[r];
      if (v < 0 || v >= n)
        return Status::invalid_input("ARAP: roi[" + to_string(r) + "] = " + to_string(v) + " is out of range [0, " + to_string(n) + ")");
      in_roi[v] = 1;
    }

    // Cotangent weights; degenerate simplices are skipped.
    std::vector<double> w(ns * ne);
    std::vector<unsigned char> good(ns);
    int degenerate = 0;
    long long first_degenerate = -1;
    for (std::size_t s = 0; s < ns; ++s) {
      VecD p[4];
      for (int c = 0; c < nv; ++c) p[c] = V.row(S[s * nv + c]).transpose().template cast<double>();
      good[s] = detail::simplex_cotangent_weights<Dim>(nv, p, o.degenerate_tolerance, &w[s * ne]);
      if (!good[s]) {
        if (first_degenerate < 0) first_degenerate = static_cast<long long>(s);
        ++degenerate;
      } else if (o.clamp_negative_weights) {
        for (int e = 0; e < ne; ++e) w[s * ne + e] = std::max(w[s * ne + e], 0.0);
      }
    }
    std::vector<int> Sg;  // good simplices
    std::vector<std::size_t> good_index;
    Sg.reserve(S.size());
    for (std::size_t s = 0; s < ns; ++s)
      if (good[s]) {
        Sg.insert(Sg.end(), S.begin() + s * nv, S.begin() + (s + 1) * nv);
        good_index.push_back(s);
      }
    const std::size_t nsg = good_index.size();

    // A component entirely inside the ROI without a handle is singular.
    // Vertices in no good simplex are singleton components.
    using RowMatI = Eigen::Matrix<int, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
    const Eigen::Map<const RowMatI> Fg(Sg.data(), static_cast<Eigen::Index>(nsg), nv);
    Eigen::VectorXi comp;
    int ncomp = mesh::connected_components(Fg, n, comp);
    std::vector<unsigned char> referenced(static_cast<std::size_t>(n), 0), in_some_row(static_cast<std::size_t>(n), 0);
    for (const int v : S) in_some_row[v] = 1;
    int unreferenced = 0;  // in no row of F: never an unknown, never an error
    for (int v = 0; v < n; ++v) {
      referenced[v] = comp[v] >= 0;
      if (comp[v] < 0) comp[v] = ncomp++;
      unreferenced += !in_some_row[v];
    }
    std::vector<int> comp_size(ncomp, 0), comp_first(ncomp, -1), comp_anchors(ncomp, 0);
    for (int v = 0; v < n; ++v) {
      const int c = comp[v];
      if (comp_first[c] < 0) comp_first[c] = v;
      ++comp_size[c];
      comp_anchors[c] += handle_of[v] >= 0 || !in_roi[v];
    }
    std::vector<unsigned char> excluded(ncomp, 0);
    int n_excluded = 0;
    std::vector<int> follower_components;
    // Followers need something solved to follow: with no anchored component
    // at all, FollowNearest reports the mesh as Error does.
    bool any_anchored = false;
    for (int v = 0; v < n && !any_anchored; ++v) any_anchored = referenced[v] && comp_anchors[comp[v]] > 0;
    for (int c = 0; c < ncomp; ++c) {
      if (comp_anchors[c]) continue;
      const int v = comp_first[c];
      excluded[c] = 1;
      if (!in_some_row[v]) continue;  // an unreferenced vertex
      if (o.unhandled_components == UnhandledComponents::KeepInPlace) {
        ++n_excluded;
        continue;
      }
      if (o.unhandled_components == UnhandledComponents::FollowNearest && any_anchored) {
        follower_components.push_back(c);
        continue;
      }
      if (!referenced[v])
        return Status::invalid_input("ARAP: vertex " + to_string(v) + " is referenced by no" +
                                     " non-degenerate simplex and is not a handle (the system is singular; "
                                     "UnhandledComponents::FollowNearest or KeepInPlace handle such vertices)");
      return Status::invalid_input("ARAP: connected component " + to_string(c) + " of " + to_string(ncomp) + " (" +
                                   to_string(comp_size[c]) + " vertices, including vertex " + to_string(v) +
                                   ") has no handle: the system is singular " +
                                   (o.unhandled_components == UnhandledComponents::FollowNearest
                                        ? "and no component has one to follow (add a handle)"
                                        : "(add a handle there, or set ArapOptions::unhandled_components to FollowNearest "
                                          "or KeepInPlace)"));
    }

    // Free vertices; simplices that affect them; the active vertex set.
    const detail::CellModel model = o.energy == ArapEnergy::Spokes          ? detail::CellModel::Spokes
                                    : o.energy == ArapEnergy::SpokesAndRims ? detail::CellModel::SpokesAndRims
                                                                             : detail::CellModel::Elements;
    // Cells are chosen from the problem's vertices, handles included, so that
    // they do not depend on the handle set (handle changes keep them).
    std::vector<unsigned char> in_problem(static_cast<std::size_t>(n), 0), near(static_cast<std::size_t>(n), 0);
    for (int v = 0; v < n; ++v) in_problem[v] = in_roi[v] && !excluded[comp[v]] && referenced[v];
    auto touches = [&](const std::vector<unsigned char>& flag, std::size_t s) {
      for (int c = 0; c < nv; ++c)
        if (flag[Sg[s * nv + c]]) return true;
      return false;
    };
    if (model == detail::CellModel::Elements) {
      near = in_problem;
    } else {  // a vertex cell matters if it touches a vertex of the problem
      for (std::size_t s = 0; s < nsg; ++s)
        if (touches(in_problem, s))
          for (int c = 0; c < nv; ++c) near[Sg[s * nv + c]] = 1;
    }
    std::vector<int> glob2act(static_cast<std::size_t>(n), -1);
    std::vector<int> Sa;
    std::vector<double> wa;
    Sa.reserve(nsg * nv);
    wa.reserve(nsg * ne);
    m.act2glob.clear();
    m.act2glob.reserve(static_cast<std::size_t>(n));
    for (std::size_t s = 0; s < nsg; ++s) {
      if (!touches(near, s)) continue;
      for (int c = 0; c < nv; ++c) {
        const int v = Sg[s * nv + c];
        if (glob2act[v] < 0) {
          glob2act[v] = static_cast<int>(m.act2glob.size());
          m.act2glob.push_back(v);
        }
        Sa.push_back(glob2act[v]);
      }
      wa.insert(wa.end(), w.begin() + good_index[s] * ne, w.begin() + (good_index[s] + 1) * ne);
    }
    const int na = static_cast<int>(m.act2glob.size());
    std::vector<double> rest(static_cast<std::size_t>(na) * Dim);  // active rest positions, row-major (cells only)
    m.free.assign(static_cast<std::size_t>(na), 0);
    m.n_free = 0;
    for (int i = 0; i < na; ++i) {
      const int v = m.act2glob[i];
      for (int d = 0; d < Dim; ++d) rest[i * Dim + d] = static_cast<double>(V(v, d));
      m.free[i] = in_problem[v] && handle_of[v] < 0;
      m.n_free += m.free[i];
    }
    m.handle_act.resize(handles.size());
    for (std::size_t h = 0; h < handles.size(); ++h) m.handle_act[h] = glob2act[handles[h]];

    const std::size_t n_active_simplices = Sa.size() / nv;
    detail::build_arap_laplacian<Scalar, Dim>(model, Sa.data(), n_active_simplices, nv, wa.data(), na, m.op);
    reserve_bfix(m.op, m.free, m.bfix_rows, m.bfix_vals);

    // The system: L on free rows and columns, identity on fixed ones (lower triangle, CSC).
    const auto& P = m.op.L;
    // A plain step's energy takes (L x)_i = B_i - bfix_i from the solve. The
    // solve's residual grows with the spread of L's diagonal, and needle
    // simplices carry cotangents of 1e8 and more, enough to make the energy
    // history rise (tests/arap/conditioning_test.cpp). Past
    // kSolvedEnergySpread the energy is taken with L x instead.
    double diag_lo = std::numeric_limits<double>::infinity(), diag_hi = 0;
    for (int j = 0; j < na; ++j)
      for (int s = P.ptr[j]; s < P.ptr[j + 1]; ++s)
        if (P.idx[s] == j) diag_lo = std::min(diag_lo, std::abs(m.op.L_val[s])), diag_hi = std::max(diag_hi, std::abs(m.op.L_val[s]));
    m.energy_from_solve = !(diag_hi > kSolvedEnergySpread * diag_lo);
    using SpMat = detail::CholmodLLT::SparseMatrix;
    SpMat A(na, na);
    std::size_t nnz = 0;
    for (int j = 0; j < na; ++j)
      for (int s = P.ptr[j]; s < P.ptr[j + 1]; ++s)
        nnz += P.idx[s] == j || (P.idx[s] > j && m.free[j] && m.free[P.idx[s]]);
    A.resizeNonZeros(static_cast<Eigen::Index>(nnz));
    int* outer = A.outerIndexPtr();
    int* inner = A.innerIndexPtr();
    double* val = A.valuePtr();
    int t = 0;
    for (int j = 0; j < na; ++j) {
      outer[j] = t;
      for (int s = P.ptr[j]; s < P.ptr[j + 1]; ++s) {
        const int i = P.idx[s];
        if (i == j) {
          inner[t] = i, val[t++] = m.free[j] ? m.op.L_val[s] : 1.0;
        } else if (i > j && m.free[j] && m.free[i]) {
          inner[t] = i, val[t++] = m.op.L_val[s];
        }
      }
    }
    outer[na] = t;
    m.llt.set_mode(o.cholmod_mode);
    m.llt.set_ordering(o.ordering);
    const int threads = detail::arap_thread_count(o);
    if (threads > 1 && na >= kThreadsFrom) detail::reserve_threads(threads);
    m.llt.set_threads(threads);
    // The analysis runs on one thread: the cells, the per-solve buffers and
    // the mesh notes are built beside it.
    Status fs = Status::Ok();
    std::size_t non_manifold = 0;
    std::pair<int, int> first_non_manifold{std::numeric_limits<int>::max(), 0};
    auto cells = [&] {
      detail::build_arap_cells<Scalar, Dim>(model, Sa.data(), n_active_simplices, nv, wa.data(), rest.data(), m.op);
      m.V_in.resize(static_cast<std::size_t>(n) * Dim);
      for (int i = 0; i < n; ++i)
        for (int d = 0; d < Dim; ++d) m.V_in[static_cast<std::size_t>(i) * Dim + d] = static_cast<double>(V(i, d));
      std::vector<unsigned char> followed(static_cast<std::size_t>(n));
      for (int v = 0; v < n; ++v) followed[v] = referenced[v] && !excluded[comp[v]];
      m.followers.build(m.V_in.data(), n, comp.data(), follower_components, followed,
                        [](const Eigen::Matrix<double, Dim, Dim>& C) { return detail::spans_too_little<Dim>(C); });
      m.diagonal = 0;
      {
        VecD lo = VecD::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
        for (int v = 0; v < n; ++v)
          if (in_some_row[v])
            for (int d = 0; d < Dim; ++d)
              lo[d] = std::min(lo[d], m.V_in[std::size_t(v) * Dim + d]), hi[d] = std::max(hi[d], m.V_in[std::size_t(v) * Dim + d]);
        if (lo[0] <= hi[0]) m.diagonal = (hi - lo).norm();
      }
      m.F_in = std::move(S);
      const std::size_t nd = static_cast<std::size_t>(na) * Dim;
      m.ws.size_for(threads, m.op);
      m.x.assign(nd, Scalar(0));
      m.x0.assign(nd, Scalar(0));
      m.g.assign(nd, Scalar(0));
      m.B.assign(nd, 0.0);
      m.X.assign(std::is_same_v<Scalar, double> ? 0 : nd, 0.0);  // float only: the double solution
      m.warm.reset(static_cast<std::size_t>(m.op.n_cells));
      if (o.acceleration == ArapAcceleration::Anderson) m.aa.init(static_cast<Eigen::Index>(nd), o.anderson_window);
      if (o.acceleration == ArapAcceleration::Lbfgs) m.lbfgs.init(static_cast<Eigen::Index>(nd), o.lbfgs_memory, threads);
      if (o.acceleration == ArapAcceleration::Nesterov) m.nesterov.init(static_cast<Eigen::Index>(nd), threads);
      if (nv != 3) return;
      // Triangles per edge of the problem, counted on L's slots (no sort).
      std::vector<unsigned char> uses(m.op.L.idx.size(), 0);
      for (std::size_t s = 0; s < Sa.size(); s += 3)
        for (int e = 0; e < 3; ++e) {
          const int a = Sa[s + e], b = Sa[s + (e + 1) % 3];
          unsigned char& u = uses[m.op.L.find(std::min(a, b), std::max(a, b))];
          if (u < 3 && ++u == 3) {
            ++non_manifold;
            const int ga = m.act2glob[a], gb = m.act2glob[b];
            first_non_manifold = std::min(first_non_manifold, std::make_pair(std::min(ga, gb), std::max(ga, gb)));
          }
        }
    };
    if (na > 0) {  // na == 0: every vertex is fixed, nothing to solve
      detail::run_both(threads > 1 && na >= detail::CholmodLLT::kMinSplitSize, [&] { fs = m.llt.analyze(A); }, cells);
      if (fs.ok()) fs = m.llt.factorize(A);
      if (fs.ok()) fs = m.llt.prepare_solves(Dim);  // the first iteration allocates nothing either
      if (!fs.ok() && fs.code() == StatusCode::NumericalIssue && !o.clamp_negative_weights)
        return Status(fs.code(), "ARAP: " + fs.message() + ": negative cotangent weights (obtuse simplices) make the "
                                 "Laplacian indefinite on the free vertices; set ArapOptions::clamp_negative_weights");
      if (!fs.ok()) return Status(fs.code(), "ARAP: " + fs.message());
    } else {
      cells();
    }

    m.n_input = n;
    m.nv = nv;
    m.opts = o;
    m.handles = handles;
    m.handle_of = std::move(handle_of);
    m.glob2act = std::move(glob2act);
    m.comp.assign(comp.data(), comp.data() + n);
    m.comp_anchors = std::move(comp_anchors);
    m.comp_excluded = std::move(excluded);
    m.in_problem = std::move(in_problem);
    m.degenerate = degenerate;
    m.unreferenced = unreferenced;
    m.kept_in_place = n_excluded + m.followers.kept();
    m.threads = threads;

    std::string note;
    if (non_manifold)
      note += to_string(non_manifold) + " non-manifold edges (first: " + to_string(first_non_manifold.first) + "-" +
              to_string(first_non_manifold.second) + ") handled as ordinary edges";
    if (!note.empty() && degenerate) note += "; ";
    if (degenerate)
      note += "skipped " + to_string(degenerate) + " degenerate simplices (first: F row " + to_string(first_degenerate) + ")";
    auto add = [&note](const std::string& part) { note += (note.empty() ? "" : "; ") + part; };
    if (n_excluded) add("kept " + to_string(n_excluded) + " components without handles in place");
    if (const int f = m.followers.count(); f > 0) {
      const int kept = m.followers.kept();
      if (f > kept) add(to_string(f - kept) + " components without handles follow the geometry nearest them");
      if (kept) add(to_string(kept) + " kept in place (the vertices nearest them are collinear)");
    }
    if (unreferenced) add(to_string(unreferenced) + " vertices referenced by no simplex left as they are");
    m.note = note;
    return Status(StatusCode::Ok, note);
  }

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
                  double* grad = nullptr, bool solved = false) const {
    const Model& m = model_;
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
      double partial[kMaxThreads] = {};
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

  /// The solve's local step at `at`: energy, rotations, right-hand side,
  /// and with L-BFGS the gradient (into `grad`, by default the current one).
  double local_step(const Scalar* at, double* grad = nullptr, bool solved = false) {
    Model& m = model_;
    if (!grad && m.opts.acceleration == ArapAcceleration::Lbfgs) grad = m.lbfgs.gradient();
    return evaluate(at, m.warm, m.B.data(), &m.ws, grad, solved);
  }

  /// One L-BFGS iteration after the global step from x (g = G(x); B and the
  /// gradient at x before that step): an Armijo backtracking line search on
  /// x + a d, a = 1, 1/2, 1/4, 1/8, else the plain step g, which never raises
  /// the energy (and the pairs are dropped). Leaves x, rotations, B and the
  /// gradient at the accepted point; returns its energy. E: the energy at x.
  double lbfgs_iteration(double E, ArapResult& res) {
    Model& m = model_;
    constexpr double c1 = 1e-4;    // sufficient decrease (Nocedal & Wright's usual value)
    constexpr int kHalvings = 3;   // large meshes need more than one halving: a search that ends
                                   // on the plain step loses the L-BFGS pairs
    double slope = m.lbfgs.direction(m.x.data(), m.g.data());
    if (slope < 0) {
      for (int halvings = 0;; ++halvings, slope *= 0.5) {
        const double En = local_step(m.lbfgs.trial(), m.lbfgs.trial_gradient());
        if (En <= E + c1 * slope) {
          m.lbfgs.accept(m.x);
          return En;
        }
        if (halvings == kHalvings) break;
        m.lbfgs.halve_step(m.x.data());
      }
    }
    ++res.rejected_accelerations;
    m.lbfgs.reset();
    std::copy(m.g.begin(), m.g.end(), m.x.begin());
    return local_step(m.x.data());
  }

  /// Global step: solves for g from B.
  Status global_step() {
    Model& m = model_;
    if constexpr (std::is_same_v<Scalar, double>) {
      return m.llt.solve_interleaved(m.B.data(), m.g.data(), Dim);
    } else {
      const Status s = m.llt.solve_interleaved(m.B.data(), m.X.data(), Dim);
      if (s.ok()) std::copy(m.X.begin(), m.X.end(), m.g.begin());
      return s;
    }
  }

  template <class DerivedP, class DerivedU>
  Status run(const Eigen::MatrixBase<DerivedP>& P, Eigen::MatrixBase<DerivedU>& U, ArapResult& res) {
    using std::to_string;
    if (!ready_) return Status::not_initialized("ARAP: solve() before a successful compute()");
    Model& m = model_;
    const Eigen::Index nh = static_cast<Eigen::Index>(m.handles.size());
    if (P.rows() != nh || P.cols() != Dim)
      return Status::invalid_input("ARAP: handle_positions must be " + to_string(nh) + " by " + to_string(Dim) + ", got " +
                                   to_string(P.rows()) + " by " + to_string(P.cols()));
    if (U.rows() != m.n_input || U.cols() != Dim)
      return Status::invalid_input("ARAP: U must be " + to_string(m.n_input) + " by " + to_string(Dim) + ", got " +
                                   to_string(U.rows()) + " by " + to_string(U.cols()));
    for (Eigen::Index h = 0; h < nh; ++h)
      for (int d = 0; d < Dim; ++d)
        if (!std::isfinite(static_cast<double>(P(h, d))))
          return Status::invalid_input("ARAP: handle_positions(" + to_string(h) + ", " + to_string(d) + ") is not finite");
    const auto& op = m.op;
    const int n = op.n;
    // The iteration runs on positions less `origin`, the centroid of the
    // fixed rows (handles at their targets, the ROI's boundary where U has
    // it), which the result is anchored to: every step is unchanged by a
    // translation, but the global step's residual and the energy's rounding
    // grow with |x|, and a float x would keep little of a mesh far from the
    // origin.
    double origin[Dim] = {};
    int n_fixed = 0;
    for (int i = 0; i < n; ++i)
      for (int d = 0; d < Dim; ++d)
        if (!std::isfinite(static_cast<double>(U(m.act2glob[i], d))))
          return Status::invalid_input("ARAP: initial guess U(" + to_string(m.act2glob[i]) + ", " + to_string(d) +
                                       ") is not finite");
    for (Eigen::Index h = 0; h < nh; ++h)
      if (m.handle_act[h] >= 0) {
        ++n_fixed;
        for (int d = 0; d < Dim; ++d) origin[d] += static_cast<double>(P(h, d));
      }
    for (int i = 0; i < n; ++i)
      if (!m.free[i] && m.handle_of[m.act2glob[i]] < 0) {
        ++n_fixed;
        for (int d = 0; d < Dim; ++d) origin[d] += static_cast<double>(U(m.act2glob[i], d));
      }
    for (int d = 0; d < Dim && n_fixed > 0; ++d) origin[d] /= n_fixed;
    // Initial guess from U; handles at their targets. The other fixed rows
    // (the ROI's boundary) stay where U has them.
    auto internal = [&](double u, int d) { return static_cast<Scalar>(u - origin[d]); };
    for (int i = 0; i < n; ++i)
      for (int d = 0; d < Dim; ++d) {
        m.x[i * Dim + d] = internal(static_cast<double>(U(m.act2glob[i], d)), d);
        if (!std::isfinite(static_cast<double>(m.x[i * Dim + d])))  // a float Scalar's range
          return Status::invalid_input("ARAP: initial guess U(" + to_string(m.act2glob[i]) + ", " + to_string(d) +
                                       ") is out of range");
      }
    for (Eigen::Index h = 0; h < nh; ++h)
      if (m.handle_act[h] >= 0)
        for (int d = 0; d < Dim; ++d) m.x[m.handle_act[h] * Dim + d] = internal(static_cast<double>(P(h, d)), d);
    // bfix, on the rows it touches: fixed rows' positions, and free rows
    // next to fixed ones -L_fixed x_fixed (capacity reserved by compute()).
    m.bfix_rows.clear();
    m.bfix_vals.clear();
    for (int i = 0; i < n; ++i) {
      double v[Dim];
      bool touched = !m.free[i];
      for (int d = 0; d < Dim; ++d) v[d] = touched ? static_cast<double>(m.x[i * Dim + d]) : 0.0;
      for (int s = op.L.ptr[i]; s < op.L.ptr[i + 1] && m.free[i]; ++s) {
        const int j = op.L.idx[s];
        if (m.free[j]) continue;
        touched = true;
        for (int d = 0; d < Dim; ++d) v[d] -= op.L_val[s] * static_cast<double>(m.x[j * Dim + d]);
      }
      if (!touched) continue;
      m.bfix_rows.push_back(i);
      m.bfix_vals.insert(m.bfix_vals.end(), v, v + Dim);
    }

    const bool aa = m.opts.acceleration == ArapAcceleration::Anderson;
    const bool lbfgs = m.opts.acceleration == ArapAcceleration::Lbfgs;
    const bool nesterov = m.opts.acceleration == ArapAcceleration::Nesterov;
    if (aa) m.aa.reset();
    if (lbfgs) m.lbfgs.reset();
    if (nesterov) m.nesterov.restart();
    // Warm starts begin from the identity so that a solve's result depends
    // on its inputs only, not on earlier solves.
    m.warm.reset(static_cast<std::size_t>(op.n_cells));
    res.energy_history.clear();
    // Reserved up front so that the loop allocates nothing, up to a cap: a
    // max_iterations of INT_MAX would otherwise ask for 16 GiB per history.
    const std::size_t history = static_cast<std::size_t>(std::min(m.opts.max_iterations, kReservedHistory));
    res.energy_history.reserve(history);
    res.time_history.clear();
    res.time_history.reserve(history);
    const auto t0 = std::chrono::steady_clock::now();
    double E = n == 0 ? 0.0 : local_step(m.x.data());
    res.initial_energy = E;
    // FromGuess: the first local step sees U as passed in, handle rows too
    // (g is scratch until the first global step).
    bool guess_start = false;
    if (n > 0 && m.opts.initial_rotations == ArapInitialRotations::FromGuess) {
      std::copy(m.x.begin(), m.x.end(), m.g.begin());
      bool finite = true;
      for (Eigen::Index h = 0; h < nh; ++h) {
        const int a = m.handle_act[h];
        if (a < 0) continue;
        for (int d = 0; d < Dim; ++d) {
          const Scalar u = internal(static_cast<double>(U(m.handles[h], d)), d);
          finite = finite && std::isfinite(static_cast<double>(u));
          guess_start = guess_start || u != m.x[a * Dim + d];
          m.g[a * Dim + d] = u;
        }
      }
      guess_start = guess_start && finite;
      if (guess_start) {
        std::copy(m.x.begin(), m.x.end(), m.x0.begin());
        local_step(m.g.data());
      }
    }
    bool rejected_last = false;
    const double floor = 1e-13 * std::abs(op.rest_energy) + std::numeric_limits<double>::min();
    const double max_move = m.opts.displacement_tolerance * m.diagonal;
    res.stop = n > 0 && m.opts.max_iterations > 0 ? ArapStop::IterationCap : ArapStop::NothingToSolve;
    for (int it = 0; it < m.opts.max_iterations && n > 0; ++it) {
      Status s = global_step();
      if (!s.ok()) return s;
      const bool first_from_guess = guess_start && it == 0;
      double En;
      bool momentum = false;  // a Nesterov step with beta > 0
      // The plain step G(x) = g moves the free vertices this far; when that is
      // small enough it is taken, whatever the acceleration, and ends the solve.
      const double moved = first_from_guess ? std::numeric_limits<double>::infinity() : plain_step_length();
      if (!first_from_guess) res.displacement = m.diagonal > 0 ? moved / m.diagonal : 0.0;
      const bool small_step = max_move > 0 && moved <= max_move;
      if (small_step) {
        m.x.swap(m.g);
        En = local_step(m.x.data(), nullptr, m.energy_from_solve);
      } else if (lbfgs && !first_from_guess) {
        En = lbfgs_iteration(E, res);
      } else {
        if (aa && !first_from_guess) {
          m.aa.step(m.g.data(), m.x.data());
        } else if (nesterov && !first_from_guess) {
          momentum = m.nesterov.extrapolate(m.g, m.x.data()) > 0;
        } else {
          m.x.swap(m.g);  // g is rewritten by the next global step
        }
        // x solves the system for B unless accelerated
        const bool accelerated = momentum || (aa && !first_from_guess);
        En = local_step(m.x.data(), nullptr, m.energy_from_solve && !accelerated);
        if (first_from_guess && !(En <= E)) {  // the guess's rotations did worse: redo from the targets'
          std::copy(m.x0.begin(), m.x0.end(), m.x.begin());
          local_step(m.x.data());
          s = global_step();
          if (!s.ok()) return s;
          std::copy(m.g.begin(), m.g.end(), m.x.begin());
          En = local_step(m.x.data());
        } else if (momentum && !(En <= E)) {  // restart: the plain step G(x) never raises E
          ++res.rejected_accelerations;
          momentum = false;
          m.nesterov.fall_back(m.x);
          En = local_step(m.x.data());
        } else if (aa && !first_from_guess && !(En <= E)) {  // safeguard: plain step G(x) never raises E
          ++res.rejected_accelerations;
          if (rejected_last) m.aa.reset();  // twice in a row: the window is stale, restart it
          rejected_last = true;
          std::copy(m.g.begin(), m.g.end(), m.x.begin());
          En = local_step(m.x.data());
        } else {
          rejected_last = false;
        }
      }
      res.iterations = it + 1;
      res.energy_history.push_back(En);
      res.time_history.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
      const double drop = E - En;
      E = En;
      if (m.opts.on_iteration && !m.opts.on_iteration(res.iterations, En, res.time_history.back())) {
        res.stop = ArapStop::Callback;
        break;
      }
      if (small_step) {
        res.converged = true;
        res.stop = ArapStop::DisplacementTolerance;
        break;
      }
      if (m.opts.tolerance > 0 && drop <= m.opts.tolerance * std::max(E + drop, floor)) {
        // A momentum step can stall where the energy turns; the next
        // (plain) step decides.
        if (momentum) {
          m.nesterov.restart();
          continue;
        }
        res.converged = true;
        res.stop = ArapStop::EnergyTolerance;
        break;
      }
      if (m.opts.max_seconds > 0 && res.time_history.back() >= m.opts.max_seconds) {
        res.stop = ArapStop::TimeBudget;
        break;
      }
    }
    if (!std::isfinite(E)) return Status::numerical_issue("ARAP: the energy became non-finite");
    res.energy = E;
    if (m.opts.max_iterations == 0) res.converged = m.opts.tolerance == 0;
    // Commit.
    for (int i = 0; i < n; ++i)
      if (m.free[i])
        for (int d = 0; d < Dim; ++d)
          U(m.act2glob[i], d) = static_cast<typename DerivedU::Scalar>(static_cast<double>(m.x[i * Dim + d]) + origin[d]);
    for (Eigen::Index h = 0; h < nh; ++h)
      for (int d = 0; d < Dim; ++d) U(m.handles[h], d) = static_cast<typename DerivedU::Scalar>(P(h, d));
    move_followers(U);
    return Status::Ok();
  }

  /// Largest |g_i - x_i| over the free vertices (g: the global step's solution from x).
  double plain_step_length() const {
    const Model& m = model_;
    double worst = 0;
    for (int i = 0; i < m.op.n; ++i) {
      double d2 = 0;
      for (int d = 0; d < Dim; ++d) {
        const double t = static_cast<double>(m.g[i * Dim + d]) - static_cast<double>(m.x[i * Dim + d]);
        d2 += t * t;
      }
      if (m.free[i] && !(d2 <= worst)) worst = d2;  // a NaN step is never small
    }
    return std::sqrt(worst);
  }

  /// Rigid motions of the follower components (detail/arap_followers.hpp),
  /// fitted to U's solved rows.
  template <class DerivedU>
  void move_followers(Eigen::MatrixBase<DerivedU>& U) const {
    const Model& m = model_;
    const auto& fl = m.followers;
    using MatD = Eigen::Matrix<double, Dim, Dim>;
    using VecD = Eigen::Matrix<double, Dim, 1>;
    const auto solved = [&U](int i, int d) { return static_cast<double>(U(i, d)); };
    for (int f = 0; f < fl.count(); ++f) {
      if (!fl.moves[f]) continue;
      MatD M;
      VecD b_cg;
      fl.cross_covariance(f, m.V_in.data(), solved, M, b_cg);
      const MatD R = detail::closest_rotation_double<Dim>(M, RotationMethod::Fast);  // Umeyama eq. (39), s = 1
      const VecD t = b_cg - R * fl.rest_centroid[f];                                // eq. (40)
      for (int k = fl.vertex_start[f]; k < fl.vertex_start[f + 1]; ++k) {
        const int v = fl.vertices[k];
        const VecD u = R * Eigen::Map<const VecD>(&m.V_in[std::size_t(v) * Dim]) + t;
        for (int d = 0; d < Dim; ++d) U(v, d) = static_cast<typename DerivedU::Scalar>(u[d]);
      }
    }
  }

  Model model_;
  Status info_ = Status::not_initialized("ARAP: compute() has not been called");
  bool ready_ = false;
};

}  // namespace deform
