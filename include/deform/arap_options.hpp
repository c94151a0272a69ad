// ARAP's option and result types: the settings that shape the factor
// (ArapSetup), the per-solve settings (ArapOptions), what a solve returns
// (ArapResult) and what a solver reports about itself (ArapDiagnostics).
// deform/arap.hpp includes it; it needs no CHOLMOD.
#pragma once

#include <functional>
#include <tuple>
#include <vector>

#include "deform/cholmod_mode.hpp"
#include "deform/procrustes_options.hpp"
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
                 ///< kept in place when those vertices are collinear (2D: coincide)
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
  /// of the ROI's size. Every handle must lie in the ROI (InvalidInput
  /// names the first that does not).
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
  /// Threads when parallel; 0 (default): DEFORM_NUM_THREADS, else
  /// OMP_NUM_THREADS, else the CPUs this process may run on (affinity mask
  /// and cgroup quota), with or without OpenMP; at most 64.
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

/// What a solver built and did, for monitoring, tests and benchmarks
/// (ArapSolver::diagnostics()). Zero before the first successful compute().
struct ArapDiagnostics {
  int factorizations = 0;         ///< numeric factorizations done by the current factor
  int row_updates = 0;            ///< factor rows added or deleted by handle changes since the last full factorization
  int free_vertices = 0;          ///< unknowns of the global step (free vertices)
  int cells = 0;                  ///< rotation cells of the local step (one rotation each)
  int system_size = 0;            ///< size of the factored system (free + fixed vertices of the problem)
  int degenerate_simplices = 0;   ///< degenerate simplices skipped by the last successful compute()
  int unreferenced_vertices = 0;  ///< vertices in no row of F (not unknowns; solve() leaves their rows of U)
  int following_components = 0;   ///< components without a handle that follow the solved geometry (FollowNearest)
  int kept_components = 0;        ///< components without a handle left where U has them
  bool supernodal = false;        ///< CHOLMOD chose (or was set to) a supernodal factor
  bool split_factor = false;      ///< the factor is split in two halves that two threads factor and solve at once
  double factor_nonzeros = 0;     ///< nonzeros in the factor L (fill) of the last successful compute()
};

}  // namespace deform
