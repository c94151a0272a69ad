// Settings and per-step results of shape matching (deform/shape_matching.hpp,
// deform/shape_matching_implicit.hpp): the enums that pick a scheme, the
// system part that shapes the implicit integrator's matrix, the per-step
// options and what a step reports. Every field has its default.
#pragma once

#include <array>
#include <tuple>
#include <vector>

#include "deform/status.hpp"

namespace deform {

/// How ShapeMatching::step advances the particles.
enum class ShapeMatchingIntegrator {
  Explicit,  ///< Mueller et al. 2005, Eq. 3-4: one goal projection per step
  Implicit   ///< local/global minimisation of the incremental potential (PD)
};

/// Which deformations the cluster goals allow.
enum class ShapeMatchingMode {
  Rigid,     ///< goals from the rotation only (Mueller et al. 2005, Sec. 3)
  Linear,    ///< beta A + (1 - beta) R, A volume-normalised (Sec. 4.2)
  Quadratic  ///< beta A~ + (1 - beta) [R 0 0] on quadratic terms (Sec. 4.3)
};

/// Which positions the explicit scheme fits its clusters to.
enum class ShapeMatchingExplicitGoals {
  /// Current positions x (Mueller et al. 2005, Eq. 3-4). Corrections are
  /// force- and torque-free about x, so linear and angular momentum are
  /// conserved exactly (to rounding) in free flight.
  Current,
  /// Predicted positions x~ = x + dt v + dt^2 g (position-based form).
  /// Loses angular momentum of order (omega dt)^2 per step when spinning.
  Predicted
};

/// Acceleration of the implicit local/global iterations.
enum class ShapeMatchingAcceleration {
  None,       ///< plain local/global iterations
  Chebyshev,  ///< Chebyshev semi-iterative acceleration (Wang 2015, Eq. 8-9)
  /// Anderson acceleration with the energy safeguard (Peng et al. 2018,
  /// Alg. 2): an extrapolated iterate whose incremental potential rose is
  /// replaced by the plain one, so the potential still never rises. Rigid
  /// mode without plasticity, while no contact pushes; otherwise (the
  /// other modes have no potential to guard) the iterations are plain.
  Anderson
};

/// How the implicit integrator solves its global step, the system
/// A x = b with A = M / dt^2 + sum_c k_c (W_c - w_c w_c^T / W_c).
enum class ShapeMatchingSolver {
  /// ConjugateGradient for lattice clusters (compute_lattice with one
  /// particle per cell) from ShapeMatchingImplicit::kConjugateGradientFrom
  /// particles on (with contact planes, above kDirectInContactUpTo), else
  /// Direct.
  Auto,
  /// CHOLMOD's sparse Cholesky factor of A, reused until k, the pins or dt
  /// change: exact global steps; fill grows like #P^(4/3) for 3D lattices.
  Direct,
  /// Matrix-free A (region sums on lattices), Jacobi-preconditioned CG
  /// warm-started from the current iterate, cg_iterations per global step:
  /// set-up and memory linear in #P (docs/shape_matching.md#solvers).
  ConjugateGradient
};

/// Contact half-space n . x >= offset (n need not be unit; it is normalised).
struct ShapeMatchingContactPlane {
  std::array<double, 3> normal{{0.0, 1.0, 0.0}};  ///< default: y up
  double offset = 0.0;                            ///< default: through the origin
};

/// The settings that shape the implicit integrator's system matrix: when
/// set_options() changes any of them, the next implicit step assembles and
/// factors anew; the rest of ShapeMatchingOptions takes effect as it is.
struct ShapeMatchingSystem {
  /// default Explicit
  ShapeMatchingIntegrator integrator = ShapeMatchingIntegrator::Explicit;
  /// default 1. Explicit: alpha in [0, 1], the fraction of the goal offset
  /// applied per step. Implicit: k in 1/s^2 (energy k/2 sum m |x - g|^2);
  /// the implicit step with k matches the explicit one with
  /// alpha = k dt^2 / (1 + k dt^2) for a single cluster.
  double stiffness = 1.0;
  /// default empty: every cluster uses `stiffness`. Else #clusters values,
  /// each read like `stiffness`.
  std::vector<double> cluster_stiffness;
  /// default Auto: how implicit steps solve their global step (what they
  /// factor or build).
  ShapeMatchingSolver solver = ShapeMatchingSolver::Auto;

  /// Every field above, in order: operator== compares these (the tests count
  /// the fields and fail on a mismatch).
  auto fields() const noexcept { return std::tie(integrator, stiffness, cluster_stiffness, solver); }
};

/// Equal when every field of ShapeMatchingSystem::fields() is equal.
inline bool operator==(const ShapeMatchingSystem& a, const ShapeMatchingSystem& b) { return a.fields() == b.fields(); }
/// Not operator==.
inline bool operator!=(const ShapeMatchingSystem& a, const ShapeMatchingSystem& b) { return !(a == b); }

/// Settings of ShapeMatching (compute, set_options); every field has its
/// default. The system part (ShapeMatchingSystem) comes first.
struct ShapeMatchingOptions : ShapeMatchingSystem {
  ShapeMatchingMode mode = ShapeMatchingMode::Rigid;  ///< default Rigid
  double beta = 0.5;  ///< default 0.5: Linear/Quadratic blend, in [0, 1]
  ShapeMatchingExplicitGoals explicit_goals = ShapeMatchingExplicitGoals::Current;  ///< default Current
  std::array<double, 3> gravity{{0.0, -9.81, 0.0}};      ///< default -9.81 y (2D: first two)
  double damping = 0.0;  ///< default 0: velocity decay rate in 1/s, v *= max(0, 1 - damping dt)
  bool ground = false;         ///< default false: contact with the plane y >= ground_height
  double ground_height = 0.0;  ///< default 0
  std::vector<ShapeMatchingContactPlane> planes;  ///< default none: further contact half-spaces
  /// default 0 (frictionless): Coulomb's coefficient mu >= 0. A particle in
  /// contact sticks while its tangential force is at most mu times its
  /// normal force and slides against its slip otherwise. Implicit: inside
  /// the solve (docs/shape_matching.md#contact); Explicit: at the position
  /// level, the tangential correction bounded by mu times the normal one.
  double friction = 0.0;
  int max_iterations = 20;  ///< default 20: Implicit iteration cap (>= 1)
  /// default 1e-6: Implicit stops when the largest position change of an
  /// iteration is below tolerance times the rest bounding-box diagonal.
  double tolerance = 1e-6;
  /// default 4: ConjugateGradient iterations per global step; a partial
  /// solve, warm-started from the iterate, lowers the step's energy and
  /// leaves the converged step where it is.
  int cg_iterations = 4;
  /// default Anderson (where it applies; plain iterations elsewhere)
  ShapeMatchingAcceleration acceleration = ShapeMatchingAcceleration::Anderson;
  int anderson_window = 5;      ///< default 5: Anderson's history, in [1, 16] iterates
  double chebyshev_rho = 0.95;  ///< default 0.95: spectral radius estimate, in (0, 1)
  int chebyshev_delay = 5;      ///< default 5: plain iterations before Chebyshev starts
  bool plasticity = false;      ///< default false (Rigid and Linear modes)
  double plastic_yield = 0.1;   ///< default 0.1: |R^T A - I|_F that starts plastic flow
  double plastic_creep = 5.0;   ///< default 5: plastic flow rate in 1/s
  double plastic_max = 0.5;     ///< default 0.5: cap on |S_p - I|_F
  bool sleeping = false;        ///< default false (Explicit only)
  double sleep_velocity = 1e-3;  ///< default 1e-3: speed and goal-offset/dt threshold for rest
  int sleep_steps = 30;          ///< default 30: steps at rest before a particle sleeps
  /// Use threads; default true (as ArapOptions::parallel). Loops split only
  /// where each part gets enough work to pay for the hand-out. false: one thread.
  bool parallel = true;
  /// Threads when parallel; 0 (default): DEFORM_NUM_THREADS, else
  /// OMP_NUM_THREADS, else the CPUs this process may run on (affinity mask
  /// and cgroup quota), with or without OpenMP.
  int threads = 0;
};

/// Outcome of one step. On a non-Ok status the state is unchanged.
struct ShapeMatchingStepResult {
  Status status;        ///< Ok, or what was wrong (state unchanged)
  int iterations = 0;   ///< 1 for Explicit; local/global iterations for Implicit
  bool converged = true;  ///< Implicit: tolerance met before the cap
  double residual = 0;  ///< Implicit: last position change / rest diagonal
  int awake_particles = 0;  ///< particles integrated this step (sleeping off: all)
  int contacts = 0;  ///< Implicit: particle-plane contacts pushing at the end of the step
  /// Implicit: the solver of the global steps (Direct or ConjugateGradient);
  /// Explicit: Auto.
  ShapeMatchingSolver solver = ShapeMatchingSolver::Auto;
  int cg_iterations = 0;  ///< Implicit with ConjugateGradient: CG iterations of the step, all global steps
  /// Implicit with Anderson: extrapolated iterates the energy safeguard
  /// turned down (each cost one more local step; the plain iterate took
  /// its place).
  int rejected_accelerations = 0;
};

/// Names before the module prefix (docs/migration.md); kept for one release.
using StepResult [[deprecated("use ShapeMatchingStepResult")]] = ShapeMatchingStepResult;
/// Old name of ShapeMatchingContactPlane.
using ContactPlane [[deprecated("use ShapeMatchingContactPlane")]] = ShapeMatchingContactPlane;
/// Old name of ShapeMatchingExplicitGoals.
using ExplicitGoals [[deprecated("use ShapeMatchingExplicitGoals")]] = ShapeMatchingExplicitGoals;

}  // namespace deform
