// Meshless shape matching (Mueller et al. 2005, "Meshless deformations based
// on shape matching") with overlapping clusters, and its implicit variant:
// Projective Dynamics with shape-matching constraints (Bouaziz et al. 2014),
// optionally Chebyshev-accelerated (Wang 2015).
//
// The implicit integrator lives in deform/shape_matching_implicit.hpp
// (ShapeMatchingImplicit, link deform::cholmod); this header never sees
// CHOLMOD, so every translation unit sees one layout of ShapeMatching.
#pragma once

#include <Eigen/Core>
#include <Eigen/SparseCore>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "deform/clusters.hpp"
#include "deform/detail/guard.hpp"
#include "deform/detail/parallel.hpp"
#include "deform/detail/shape_matching_kernels.hpp"
#include "deform/detail/shape_matching_lattice.hpp"
#include "deform/detail/union_find.hpp"
#include "deform/procrustes.hpp"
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
enum class ExplicitGoals {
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
  None,      ///< plain local/global iterations
  Chebyshev  ///< Chebyshev semi-iterative acceleration (Wang 2015, Eq. 8-9)
};

/// Contact half-space n . x >= offset (n need not be unit; it is normalised).
struct ContactPlane {
  std::array<double, 3> normal{{0.0, 1.0, 0.0}};  ///< default: y up
  double offset = 0.0;                            ///< default: through the origin
};

/// Settings of ShapeMatching (compute, set_options); every field has its default.
struct ShapeMatchingOptions {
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
  ShapeMatchingMode mode = ShapeMatchingMode::Rigid;  ///< default Rigid
  double beta = 0.5;  ///< default 0.5: Linear/Quadratic blend, in [0, 1]
  ExplicitGoals explicit_goals = ExplicitGoals::Current;  ///< default Current
  std::array<double, 3> gravity{{0.0, -9.81, 0.0}};      ///< default -9.81 y (2D: first two)
  double damping = 0.0;  ///< default 0: velocity decay rate in 1/s, v *= max(0, 1 - damping dt)
  bool ground = false;         ///< default false: contact with the plane y >= ground_height
  double ground_height = 0.0;  ///< default 0
  std::vector<ContactPlane> planes;  ///< default none: further contact half-spaces
  double friction = 0.0;  ///< default 0: fraction of tangential motion removed in contact, [0, 1]
  int max_iterations = 20;  ///< default 20: Implicit iteration cap (>= 1)
  /// default 1e-6: Implicit stops when the largest position change of an
  /// iteration is below tolerance times the rest bounding-box diagonal.
  double tolerance = 1e-6;
  ShapeMatchingAcceleration acceleration = ShapeMatchingAcceleration::None;  ///< default None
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
  /// Threads when parallel; 0 (default): OpenMP's default (OMP_NUM_THREADS,
  /// else the cores), 1 without OpenMP.
  int threads = 0;
};

/// Outcome of one step. On a non-Ok status the state is unchanged.
struct StepResult {
  Status status;        ///< Ok, or what was wrong (state unchanged)
  int iterations = 0;   ///< 1 for Explicit; local/global iterations for Implicit
  bool converged = true;  ///< Implicit: tolerance met before the cap
  double residual = 0;  ///< Implicit: last position change / rest diagonal
  int awake_particles = 0;  ///< particles integrated this step (sleeping off: all)
};

/// Particles with overlapping shape-matching clusters, stepped explicitly
/// (Mueller et al. 2005) or implicitly (Bouaziz et al. 2014). Scalar: float or
/// double positions; Dim 2 or 3. compute() returns *this, info() its Status.
template <class Scalar, int Dim>
class ShapeMatching {
  /// @cond INTERNAL
  template <class, int>
  friend class ShapeMatchingImplicit;  // the implicit integrator works on this state
  /// @endcond
  static_assert(Dim == 2 || Dim == 3, "ShapeMatching: Dim must be 2 or 3");
  static constexpr int QD = detail::quadratic_terms<Dim>();

 public:
  using Vec = Eigen::Matrix<Scalar, Dim, 1>;    ///< a point or vector
  using Mat = Eigen::Matrix<Scalar, Dim, Dim>;  ///< a rotation or linear map
  using QVec = Eigen::Matrix<Scalar, QD, 1>;    ///< quadratic terms of a point (Mueller et al. 2005, Sec. 4.3)
  using QMat = Eigen::Matrix<Scalar, Dim, QD>;  ///< quadratic goal map [A Q M]
  using QQMat = Eigen::Matrix<Scalar, QD, QD>;  ///< quadratic moment matrix
  /// #P by Dim, row-major (each particle's coordinates are contiguous).
  using PointMatrix = Eigen::Matrix<Scalar, Eigen::Dynamic, Dim, Eigen::RowMajor>;

  /// Empty; info() is NotInitialized until compute() succeeds.
  ShapeMatching() = default;
  /// Virtual: ShapeMatchingImplicit derives from this class.
  virtual ~ShapeMatching() = default;
  /// Copies the whole simulation state.
  ShapeMatching(const ShapeMatching&) = default;
  /// Moves the whole simulation state.
  ShapeMatching(ShapeMatching&&) = default;
  /// Copies the whole simulation state.
  ShapeMatching& operator=(const ShapeMatching&) = default;
  /// Moves the whole simulation state.
  ShapeMatching& operator=(ShapeMatching&&) = default;

  /// rest_positions: #P by Dim; masses: #P (> 0, finite); clusters: particle
  /// indices, overlapping allowed. Each particle's mass is split equally among
  /// the clusters that hold it (so blending conserves momentum). Positions
  /// start at rest, velocities at zero. On failure the previous state stays.
  template <class DerivedX, class DerivedM>
  ShapeMatching& compute(const Eigen::MatrixBase<DerivedX>& rest_positions,
                         const Eigen::MatrixBase<DerivedM>& masses,
                         const std::vector<std::vector<int>>& clusters,
                         const ShapeMatchingOptions& options = {}) {
    info_ = detail::guarded([&] { return compute_impl(rest_positions, masses, clusters, options); });
    return *this;
  }

  /// Like compute(), with the clusters built by lattice_clusters(spacing,
  /// half_width). When each lattice cell holds one particle, cluster sums use
  /// FastLSM fast summation (Rivers & James 2007): cost per particle
  /// independent of half_width (Rigid and Linear modes, sleeping off).
  template <class DerivedX, class DerivedM>
  ShapeMatching& compute_lattice(const Eigen::MatrixBase<DerivedX>& rest_positions,
                                 const Eigen::MatrixBase<DerivedM>& masses, double spacing, int half_width,
                                 const ShapeMatchingOptions& options = {}) {
    std::vector<std::vector<int>> clusters;
    Status s = lattice_clusters(rest_positions, spacing, half_width, clusters);
    if (!s.ok()) {
      info_ = s;
      return *this;
    }
    compute(rest_positions, masses, clusters, options);
    if (!info_.ok()) return *this;
    info_ = detail::guarded([&] {
      // the cells lattice_clusters() used: from the caller's positions, not the Scalar copy
      std::vector<std::array<std::int64_t, 3>> cell;
      detail::lattice_cells(rest_positions, spacing, cell);
      std::vector<std::array<int, 3>> cells(cell.size());
      for (size_t i = 0; i < cell.size(); ++i)
        for (int d = 0; d < 3; ++d) cells[i][d] = static_cast<int>(cell[i][d]);
      if (num_clusters() == n_ && lattice_.build(cells, half_width)) {
        // centred rest data keep the global sums small (rounding)
        x0_mean_ = x0_.colwise().mean().transpose();
        x0c_ = x0_.rowwise() - x0_mean_.transpose();
        c0c_.resize(c0_.size());
        for (size_t c = 0; c < c0_.size(); ++c) c0c_[c] = c0_[c] - x0_mean_;
      }
      return Status::Ok();
    });
    return *this;
  }

  /// True when steps use the lattice fast summation.
  bool uses_fast_summation() const noexcept {
    return lattice_.enabled() && opt_.mode != ShapeMatchingMode::Quadratic;
  }

  /// Outcome of the last compute() or compute_lattice().
  const Status& info() const noexcept { return info_; }

  /// Advances by dt > 0 seconds.
  StepResult step(double dt) noexcept {
    StepResult r;
    // The fits update the rotations (rotation(), the warm starts) and the
    // plastic rest state before the step knows it succeeds: a failed step
    // puts them back, as it keeps the positions and velocities.
    const bool plastic = opt_.plasticity;
    std::copy(R_.begin(), R_.end(), R_saved_.begin());
    if (plastic) std::copy(Sp_.begin(), Sp_.end(), Sp_saved_.begin());
    r.status = detail::guarded([&] { return step_impl(dt, r); });
    if (!r.status.ok()) {
      R_.swap(R_saved_);
      if (plastic) Sp_.swap(Sp_saved_);
    }
    return r;
  }

  /// Changes the options (same checks as compute). The implicit factor is
  /// refactored lazily when stiffness changes.
  Status set_options(const ShapeMatchingOptions& options) noexcept {
    return detail::guarded([&] {
      if (!initialized_) return Status::not_initialized("ShapeMatching: set_options before compute");
      Status s = validate_options(options, num_clusters());
      if (!s.ok()) return s;
      const bool k_changed = options.stiffness != opt_.stiffness ||
                             options.cluster_stiffness != opt_.cluster_stiffness ||
                             options.integrator != opt_.integrator;
      opt_ = options;
      threads_ = detail::resolve_threads(opt_.parallel, opt_.threads);
      if (n_ >= 2 * detail::kCostlyItems) detail::reserve_threads(threads_);
      setup_planes();
      if (k_changed) factor_dirty_ = true, matrix_dirty_ = true;
      wake_all();
      return Status::Ok();
    });
  }
  /// The options in use.
  const ShapeMatchingOptions& options() const noexcept { return opt_; }

  /// #P (0 before compute).
  int num_particles() const noexcept { return n_; }
  /// Number of clusters (0 before compute).
  int num_clusters() const noexcept { return static_cast<int>(offset_.size()) - 1; }

  /// #P by Dim.
  const PointMatrix& positions() const noexcept { return x_; }
  /// #P by Dim, per second.
  const PointMatrix& velocities() const noexcept { return v_; }
  /// #P by Dim, as given to compute().
  const PointMatrix& rest_positions() const noexcept { return x0_; }

  /// P: #P by Dim, finite. Wakes every particle. Pinned particles keep their
  /// pin targets.
  template <class Derived>
  Status set_positions(const Eigen::MatrixBase<Derived>& P) noexcept {
    return set_state(P, x_, "positions");
  }
  /// V: #P by Dim, finite. Wakes every particle; pinned particles stay at rest.
  template <class Derived>
  Status set_velocities(const Eigen::MatrixBase<Derived>& V) noexcept {
    return set_state(V, v_, "velocities");
  }

  /// Holds particle i at its current position (or at `target`). Pinned
  /// particles are eliminated from the implicit system (numeric refactor on
  /// the next step; the sparsity pattern is kept).
  Status pin(int i) noexcept {
    if (!initialized_ || i < 0 || i >= n_) return bad_index(i);
    return pin(i, Vec(x_.row(i).transpose()));
  }
  /// Holds particle i at `target` (finite).
  Status pin(int i, const Vec& target) noexcept {
    if (!initialized_ || i < 0 || i >= n_) return bad_index(i);
    if (!target.allFinite()) return Status::invalid_input("pin: target of particle " + std::to_string(i) + " is not finite");
    if (!pinned_[i]) factor_dirty_ = true;
    pinned_[i] = 1;
    pin_target_[i] = target;
    x_.row(i) = target.transpose();
    v_.row(i).setZero();
    wake_all();
    return Status::Ok();
  }
  /// Lets particle i move again.
  Status unpin(int i) noexcept {
    if (!initialized_ || i < 0 || i >= n_) return bad_index(i);
    if (pinned_[i]) factor_dirty_ = true;
    pinned_[i] = 0;
    wake_all();
    return Status::Ok();
  }
  /// Lets every particle move.
  void unpin_all() noexcept {
    for (int i = 0; i < n_; ++i) factor_dirty_ |= pinned_[i] != 0, pinned_[i] = 0;
    wake_all();
  }
  /// False for an index out of range.
  bool is_pinned(int i) const noexcept { return i >= 0 && i < n_ && pinned_[i]; }
  /// True when sleeping skipped particle i (false out of range).
  bool is_asleep(int i) const noexcept { return i >= 0 && i < n_ && asleep_[i]; }


  /// Current rotation of cluster c (from the last fit).
  const Mat& rotation(int c) const { return R_[static_cast<size_t>(c)]; }

  /// Kinetic energy 1/2 sum m |v|^2.
  double kinetic_energy() const {
    double e = 0;
    for (int i = 0; i < n_; ++i) e += 0.5 * double(mass_[i]) * double(v_.row(i).squaredNorm());
    return e;
  }
  /// sum_c k_c/2 sum_i w_i |x_i - xcm_c - R_c q_i|^2 with each R_c fitted afresh
  /// (the implicit potential). k < 0: use the options' per-cluster stiffness.
  double elastic_energy(double k = -1) const {
    double e = 0;
    for (int c = 0; c < num_clusters(); ++c) {
      const Vec cm = cluster_centroid(x_, c);
      Mat A = Mat::Zero();
      for (int j = offset_[c]; j < offset_[c + 1]; ++j)
        A += w_[member_[j]] * (x_.row(member_[j]).transpose() - cm) * q_[j].transpose();
      const Mat R = closest_rotation<Scalar, Dim>(A, RotationMethod::JacobiSvd);
      double ec = 0;
      for (int j = offset_[c]; j < offset_[c + 1]; ++j)
        ec += double(w_[member_[j]]) * double((x_.row(member_[j]).transpose() - cm - R * q_[j]).squaredNorm());
      e += 0.5 * (k < 0 ? cluster_k(c) : k) * ec;
    }
    return e;
  }
  /// Kinetic + elastic (options' stiffness) - sum m g . x.
  double energy() const {
    double e = kinetic_energy() + elastic_energy();
    for (int i = 0; i < n_; ++i) e -= double(mass_[i]) * double(gravity_.dot(x_.row(i).transpose()));
    return e;
  }

 private:
  // ---------------------------------------------------------------- setup
  static Status bad_index(int i) {
    return Status::invalid_input("particle index " + std::to_string(i) + " is out of range (or not computed)");
  }

  Status validate_options(const ShapeMatchingOptions& o, int n_clusters) const {
    auto check_k = [&](double k, const std::string& what) -> Status {
      if (!std::isfinite(k) || k < 0) return Status::invalid_input(what + " must be finite and >= 0");
      if (o.integrator == ShapeMatchingIntegrator::Explicit && k > 1)
        return Status::invalid_input(what + " is alpha for the explicit scheme and must be in [0, 1]");
      return Status::Ok();
    };
    Status s = check_k(o.stiffness, "stiffness");
    if (!s.ok()) return s;
    if (!o.cluster_stiffness.empty()) {
      if (static_cast<int>(o.cluster_stiffness.size()) != n_clusters)
        return Status::invalid_input("cluster_stiffness has " + std::to_string(o.cluster_stiffness.size()) +
                                     " values for " + std::to_string(n_clusters) + " clusters");
      for (size_t c = 0; c < o.cluster_stiffness.size(); ++c) {
        s = check_k(o.cluster_stiffness[c], "cluster_stiffness of cluster " + std::to_string(c));
        if (!s.ok()) return s;
      }
    }
    if (!(o.beta >= 0 && o.beta <= 1)) return Status::invalid_input("beta must be in [0, 1]");
    for (double g : o.gravity)
      if (!std::isfinite(g)) return Status::invalid_input("gravity must be finite");
    if (!(o.damping >= 0) || !std::isfinite(o.damping)) return Status::invalid_input("damping must be finite and >= 0");
    if (!(o.friction >= 0 && o.friction <= 1)) return Status::invalid_input("friction must be in [0, 1]");
    if (!std::isfinite(o.ground_height)) return Status::invalid_input("ground_height must be finite");
    for (size_t p = 0; p < o.planes.size(); ++p) {
      const auto& n = o.planes[p].normal;
      const double len = std::sqrt(n[0] * n[0] + n[1] * n[1] + (Dim == 3 ? n[2] * n[2] : 0.0));
      if (!(len > 0) || !std::isfinite(len) || !std::isfinite(o.planes[p].offset))
        return Status::invalid_input("plane " + std::to_string(p) + " has a zero or non-finite normal/offset");
    }
    if (o.max_iterations < 1) return Status::invalid_input("max_iterations must be >= 1");
    if (!(o.tolerance >= 0)) return Status::invalid_input("tolerance must be >= 0");
    if (o.acceleration == ShapeMatchingAcceleration::Chebyshev && !(o.chebyshev_rho > 0 && o.chebyshev_rho < 1))
      return Status::invalid_input("chebyshev_rho must be in (0, 1)");
    if (o.chebyshev_delay < 1) return Status::invalid_input("chebyshev_delay must be >= 1");
    if (o.plasticity && o.mode == ShapeMatchingMode::Quadratic)
      return Status::invalid_input("plasticity is supported in the Rigid and Linear modes only");
    if (o.plasticity && !(o.plastic_yield >= 0 && o.plastic_creep >= 0 && o.plastic_max >= 0))
      return Status::invalid_input("plastic_yield, plastic_creep and plastic_max must be >= 0");
    if (o.sleep_steps < 1 || !(o.sleep_velocity >= 0)) return Status::invalid_input("sleep_steps must be >= 1, sleep_velocity >= 0");
    if (o.integrator == ShapeMatchingIntegrator::Implicit && !implicit_available()) return implicit_unavailable();
    return Status::Ok();
  }

  template <class DerivedX, class DerivedM>
  Status compute_impl(const Eigen::MatrixBase<DerivedX>& X0, const Eigen::MatrixBase<DerivedM>& masses,
                      const std::vector<std::vector<int>>& clusters, const ShapeMatchingOptions& options) {
    if (X0.cols() != Dim)
      return Status::invalid_input("rest_positions must have " + std::to_string(Dim) + " columns, has " +
                                   std::to_string(X0.cols()));
    const Eigen::Index np = X0.rows();
    if (np < 1) return Status::invalid_input("rest_positions is empty");
    if (np > std::numeric_limits<int>::max() / 2) return Status::invalid_input("too many particles");
    if (masses.size() != np)
      return Status::invalid_input("masses has " + std::to_string(masses.size()) + " entries for " +
                                   std::to_string(np) + " particles");
    const int n = static_cast<int>(np);
    for (int i = 0; i < n; ++i) {
      if (!X0.row(i).allFinite())
        return Status::invalid_input("rest position of particle " + std::to_string(i) + " is not finite");
      if (!X0.row(i).template cast<Scalar>().allFinite())
        return Status::invalid_input("rest position of particle " + std::to_string(i) + " is out of Scalar's range");
      const double m = static_cast<double>(masses(i));
      const Scalar ms = static_cast<Scalar>(m);
      if (!(m > 0) || !std::isfinite(m) || !(ms > 0) || !std::isfinite(ms))  // a float Scalar's range too
        return Status::invalid_input("mass of particle " + std::to_string(i) + " is " + std::to_string(m) +
                                     " (must be positive and finite in Scalar)");
    }
    if (clusters.empty()) return Status::invalid_input("no clusters");
    if (clusters.size() > static_cast<size_t>(std::numeric_limits<int>::max() / 2))
      return Status::invalid_input("too many clusters");
    size_t total = 0;
    for (size_t c = 0; c < clusters.size(); ++c) {
      if (clusters[c].empty()) return Status::invalid_input("cluster " + std::to_string(c) + " is empty");
      for (int i : clusters[c])
        if (i < 0 || i >= n)
          return Status::invalid_input("cluster " + std::to_string(c) + " holds particle index " + std::to_string(i) +
                                       ", out of range [0, " + std::to_string(n) + ")");
      total += clusters[c].size();
    }
    if (total > static_cast<size_t>(std::numeric_limits<int>::max() / 2)) return Status::invalid_input("clusters too large");
    Status s = validate_options(options, static_cast<int>(clusters.size()));
    if (!s.ok()) return s;

    ShapeMatching t;  // built aside, committed on success
    t.n_ = n;
    t.opt_ = options;
    t.threads_ = detail::resolve_threads(options.parallel, options.threads);
    if (n >= 2 * detail::kCostlyItems) detail::reserve_threads(t.threads_);
    t.x0_ = X0.template cast<Scalar>();
    t.x_ = t.x0_;
    t.v_ = PointMatrix::Zero(n, Dim);
    t.mass_.resize(n);
    for (int i = 0; i < n; ++i) t.mass_[i] = static_cast<Scalar>(masses(i));
    const int C = static_cast<int>(clusters.size());
    t.offset_.assign(static_cast<size_t>(C) + 1, 0);
    t.member_.clear();
    t.member_.reserve(total);
    std::vector<int> count(static_cast<size_t>(n), 0);
    for (int c = 0; c < C; ++c) {
      for (int i : clusters[c]) t.member_.push_back(i), ++count[i];
      t.offset_[c + 1] = static_cast<int>(t.member_.size());
    }
    // particle -> incidences (CSR), for the gather of blended goals
    t.pinc_offset_.assign(static_cast<size_t>(n) + 1, 0);
    for (int i = 0; i < n; ++i) t.pinc_offset_[i + 1] = t.pinc_offset_[i] + count[i];
    t.pinc_.resize(total);
    t.inc_cluster_.resize(total);
    {
      std::vector<int> fill(t.pinc_offset_.begin(), t.pinc_offset_.end() - 1);
      for (int c = 0; c < C; ++c)
        for (int j = t.offset_[c]; j < t.offset_[c + 1]; ++j) {
          t.pinc_[fill[t.member_[j]]++] = j;
          t.inc_cluster_[j] = c;
        }
    }
    t.w_.resize(n);
    t.inv_count_.resize(n);
    for (int i = 0; i < n; ++i) {
      t.w_[i] = count[i] ? t.mass_[i] / Scalar(count[i]) : t.mass_[i];
      t.inv_count_[i] = count[i] ? Scalar(1) / Scalar(count[i]) : Scalar(0);
    }
    // per-cluster rest data
    t.W_.resize(C);
    t.c0_.resize(C);
    t.q_.resize(total);
    t.Aqq_inv_.resize(C);
    t.Aqq_.resize(C);
    t.linear_ok_.assign(static_cast<size_t>(C), 0);
    const bool quad = options.mode == ShapeMatchingMode::Quadratic;
    if (quad) t.qq_.resize(total), t.Aqq_quad_inv_.resize(C), t.quad_ok_.assign(static_cast<size_t>(C), 0);
    for (int c = 0; c < C; ++c) {
      // The centroid as fit_clusters() takes it: at rest both give the same
      // bits, so the goals are the rest positions wherever the body sits (an
      // absolute sum differs by eps |x0|, and a body at rest 1e3 away drifted
      // in float).
      Scalar W = 0;
      for (int j = t.offset_[c]; j < t.offset_[c + 1]; ++j) W += t.w_[t.member_[j]];
      t.W_[c] = W;
      const Vec cm = t.cluster_centroid(t.x0_, c);
      t.c0_[c] = cm;
      Mat Aqq = Mat::Zero();
      QQMat Aqq2 = QQMat::Zero();
      QVec qmean = QVec::Zero();
      for (int j = t.offset_[c]; j < t.offset_[c + 1]; ++j) {
        const int i = t.member_[j];
        t.q_[j] = t.x0_.row(i).transpose() - cm;
        Aqq += t.w_[i] * t.q_[j] * t.q_[j].transpose();
        if (quad) qmean += t.w_[i] * (t.qq_[j] = detail::quadratic_lift<Scalar, Dim>(t.q_[j]));
      }
      // Centre the quadratic terms too, so that sum_i w_i q~_i = 0 and the
      // goals stay force-free (momentum conserving) with t_c = xcm_c.
      if (quad) {
        qmean /= W;
        for (int j = t.offset_[c]; j < t.offset_[c + 1]; ++j) {
          t.qq_[j] -= qmean;
          Aqq2 += t.w_[t.member_[j]] * t.qq_[j] * t.qq_[j].transpose();
        }
      }
      t.Aqq_[c] = Aqq;
      t.linear_ok_[c] = detail::invert_moment(Aqq, t.Aqq_inv_[c]);
      if (!t.linear_ok_[c]) t.Aqq_inv_[c].setZero();
      if (quad) {
        t.quad_ok_[c] = detail::invert_moment(Aqq2, t.Aqq_quad_inv_[c]);
        if (!t.quad_ok_[c]) t.Aqq_quad_inv_[c].setZero();
      }
    }
    t.R_.assign(static_cast<size_t>(C), Mat::Identity());
    t.Sp_.assign(static_cast<size_t>(C), Mat::Identity());
    t.R_saved_.resize(C);
    t.Sp_saved_.resize(C);
    t.Apq_.resize(C);
    t.G_.resize(C);
    if (quad) t.GQ_.resize(C);
    t.cm_.resize(C);
    t.active_.resize(C);
    // islands: particles connected through shared clusters sleep together
    {
      detail::UnionFind sets(static_cast<size_t>(n));
      for (int c = 0; c < C; ++c)
        for (int j = t.offset_[c] + 1; j < t.offset_[c + 1]; ++j) sets.unite(t.member_[t.offset_[c]], t.member_[j]);
      std::vector<int> id(static_cast<size_t>(n), -1);
      t.island_.resize(n);
      int islands = 0;
      for (int i = 0; i < n; ++i) {
        const int r = sets.find(i);
        if (id[r] < 0) id[r] = islands++;
        t.island_[i] = id[r];
      }
      t.cluster_island_.resize(C);
      for (int c = 0; c < C; ++c) t.cluster_island_[c] = t.island_[t.member_[t.offset_[c]]];
      t.island_asleep_.assign(static_cast<size_t>(islands), 0);
      t.island_still_.assign(static_cast<size_t>(islands), 0);
    }
    t.Rbuf_.resize(C);
    t.Abuf_.resize(C);
    t.xp_ = t.x_;
    t.xn_ = t.x_;
    t.pinned_.assign(static_cast<size_t>(n), 0);
    t.pin_target_.assign(static_cast<size_t>(n), Vec::Zero());
    t.asleep_.assign(static_cast<size_t>(n), 0);
    t.still_.assign(static_cast<size_t>(n), 0);
    const Vec lo = t.x0_.colwise().minCoeff().transpose(), hi = t.x0_.colwise().maxCoeff().transpose();
    t.scale_ = std::max(Scalar((hi - lo).norm()), Scalar(1e-12));
    t.setup_planes();
    t.initialized_ = true;
    t.matrix_dirty_ = true;
    t.factor_dirty_ = true;
    take_state(std::move(t));
    return Status::Ok();
  }

  /// Takes t's whole simulation state (t was built aside by compute_impl, so
  /// its lattice sums are empty and its dirty flags set: a derived implicit
  /// integrator re-assembles and re-factors before its next step). Assigning
  /// the whole object means a new member can never be left behind; only the
  /// status stays, compute() sets it.
  void take_state(ShapeMatching&& t) {
    const Status keep = info_;
    ShapeMatching::operator=(std::move(t));
    info_ = keep;
  }

  /// Weighted centroid of cluster c in y (W_ set), summed relative to its
  /// first member: small values, less rounding far from the origin.
  /// fit_clusters() sums the same terms in the same order (fused with its
  /// covariance pass), so both give the same bits.
  Vec cluster_centroid(const PointMatrix& y, int c) const {
    const Vec ref = y.row(member_[offset_[c]]).transpose();
    Vec cm = Vec::Zero();
    for (int j = offset_[c]; j < offset_[c + 1]; ++j) cm += w_[member_[j]] * (y.row(member_[j]).transpose() - ref);
    return ref + cm / W_[c];
  }

  void setup_planes() {
    plane_n_.clear();
    plane_d_.clear();
    auto add = [&](const std::array<double, 3>& n, double d) {
      Vec v;
      for (int k = 0; k < Dim; ++k) v(k) = static_cast<Scalar>(n[k]);
      const Scalar len = v.norm();
      plane_n_.push_back(v / len);
      plane_d_.push_back(static_cast<Scalar>(d) / len);
    };
    if (opt_.ground) add({{0.0, 1.0, 0.0}}, opt_.ground_height);
    for (const auto& p : opt_.planes) add(p.normal, p.offset);
    for (int k = 0; k < Dim; ++k) gravity_(k) = static_cast<Scalar>(opt_.gravity[k]);
  }

  double cluster_k(int c) const {
    return opt_.cluster_stiffness.empty() ? opt_.stiffness : opt_.cluster_stiffness[static_cast<size_t>(c)];
  }

  template <class Derived>
  Status set_state(const Eigen::MatrixBase<Derived>& P, PointMatrix& dst, const char* what) noexcept {
    return detail::guarded([&] {
      if (!initialized_) return Status::not_initialized(std::string("set_") + what + " before compute");
      if (P.rows() != n_ || P.cols() != Dim)
        return Status::invalid_input(std::string(what) + " must be " + std::to_string(n_) + " by " +
                                     std::to_string(Dim));
      for (int i = 0; i < n_; ++i)
        if (!P.row(i).allFinite() || !P.row(i).template cast<Scalar>().allFinite())
          return Status::invalid_input(std::string(what) + " of particle " + std::to_string(i) +
                                       " is not finite in Scalar");
      dst = P.template cast<Scalar>();
      for (int i = 0; i < n_; ++i)
        if (pinned_[i]) x_.row(i) = pin_target_[i].transpose(), v_.row(i).setZero();
      wake_all();
      return Status::Ok();
    });
  }

  void wake_all() noexcept {
    std::fill(asleep_.begin(), asleep_.end(), char(0));
    std::fill(still_.begin(), still_.end(), 0);
    std::fill(island_asleep_.begin(), island_asleep_.end(), char(0));
  }

  // ---------------------------------------------------------------- shared
  /// Fits every active cluster to positions y (#P by Dim): centroid, Apq,
  /// rotation (batch Procrustes, warm-started from the last step), then the
  /// goal matrix of the mode. Mueller et al. 2005, Eq. 7-9 (rigid), 12-14
  /// (linear), Sec. 4.3 (quadratic); plasticity after Sec. 4.4.
  void fit_clusters(const PointMatrix& y, int n_active, double dt) {
    const bool quad = opt_.mode == ShapeMatchingMode::Quadratic;
    const bool all = n_active == num_clusters();
    // sum_i w_i (y_i - cm) q_i^T = sum_i w_i y_i q_i^T since sum_i w_i q_i = 0:
    // one pass gives both the centroid and Apq.
    if (all && !quad && lattice_.enabled()) {
      // With u_i = y_i - x0_i - T (T: mean displacement) and centred rest
      // positions: Apq_c = sum w u x0c^T - (sum w u) c0c^T + Aqq_c.
      constexpr int ch = Dim + Dim * Dim;
      Scalar* in = lattice_.input(ch);
      const Vec T = (y.colwise().mean() - x0_.colwise().mean()).transpose();
      detail::parallel_for(n_, threads_, [&](int i) {
        Scalar* p = in + static_cast<std::ptrdiff_t>(lattice_.cell(i)) * ch;
        const Vec wu = w_[i] * (y.row(i) - x0_.row(i) - T.transpose()).transpose();
        for (int r = 0; r < Dim; ++r) {
          p[r] = wu(r);
          for (int k = 0; k < Dim; ++k) p[Dim + r * Dim + k] = wu(r) * x0c_(i, k);
        }
      });
      const Scalar* S = lattice_.sum(ch);
      detail::parallel_for(n_active, threads_, [&](int c) {
        const Scalar* p = S + static_cast<std::ptrdiff_t>(lattice_.cell(c)) * ch;
        const Vec s1 = Eigen::Map<const Vec>(p);
        const Mat s2 = Eigen::Map<const Eigen::Matrix<Scalar, Dim, Dim, Eigen::RowMajor>>(p + Dim);
        cm_[c] = s1 / W_[c] + c0_[c] + T;
        const Mat A = s2 - s1 * c0c_[c].transpose() + Aqq_[c];
        Apq_[c] = opt_.plasticity ? Mat(A * Sp_[c].transpose()) : A;
        Abuf_[c] = Apq_[c];
        Rbuf_[c] = R_[c];
      }, detail::kCostlyItems);
    } else {
      detail::parallel_for(n_active, threads_, [&](int a) {
        const int c = all ? a : active_[a];
        // relative to the first member: small values, less rounding
        const Vec ref = y.row(member_[offset_[c]]).transpose();
        Vec cm = Vec::Zero();
        if (quad) {
          QMat A2 = QMat::Zero();
          for (int j = offset_[c]; j < offset_[c + 1]; ++j) {
            const Vec wy = w_[member_[j]] * (y.row(member_[j]).transpose() - ref);
            cm += wy;
            A2.noalias() += wy * qq_[j].transpose();
          }
          GQ_[c] = A2;  // Apq~ for now, the goal matrix below
          Apq_[c] = A2.template leftCols<Dim>();
        } else {
          Mat A = Mat::Zero();
          for (int j = offset_[c]; j < offset_[c + 1]; ++j) {
            const Vec wy = w_[member_[j]] * (y.row(member_[j]).transpose() - ref);
            cm += wy;
            A.noalias() += wy * q_[j].transpose();
          }
          Apq_[c] = opt_.plasticity ? Mat(A * Sp_[c].transpose()) : A;
        }
        cm_[c] = ref + cm / W_[c];
        Abuf_[a] = Apq_[c];
        Rbuf_[a] = R_[c];
      }, detail::kCostlyItems);
    }
    // Explicit: the certified batch method, whose exact optimum (Apq R^T
    // symmetric) is what makes the goals torque-free (angular momentum to
    // rounding). Implicit: warm-started from the last iteration/step.
    const bool warm = opt_.integrator == ShapeMatchingIntegrator::Implicit;
    detail::parallel_chunks(n_active, threads_, [&](int b, int e) {
      if (warm) closest_rotations_warm<Scalar, Dim>(Abuf_.data() + b, Rbuf_.data() + b, static_cast<std::size_t>(e - b));
      else closest_rotations<Scalar, Dim>(Abuf_.data() + b, Rbuf_.data() + b, static_cast<std::size_t>(e - b));
    });
    const Scalar beta = static_cast<Scalar>(opt_.beta);
    detail::parallel_for(n_active, threads_, [&](int a) {
      const int c = all ? a : active_[a];
      Mat R = Rbuf_[a];
      if (!R.allFinite()) R = R_[c];  // keep the last good rotation
      R_[c] = R;
      if (quad) {
        QMat G = QMat::Zero();
        G.template leftCols<Dim>() = (Scalar(1) - beta) * R;
        if (quad_ok_[c]) G += beta * (GQ_[c] * Aqq_quad_inv_[c]);
        else if (linear_ok_[c]) G.template leftCols<Dim>() += beta * linear_goal(Apq_[c] * Aqq_inv_[c], R);
        else G.template leftCols<Dim>() += beta * R;
        GQ_[c] = G;
        return;
      }
      if (!opt_.plasticity) {
        G_[c] = (opt_.mode == ShapeMatchingMode::Linear && linear_ok_[c])
                    ? Mat((Scalar(1) - beta) * R + beta * linear_goal(Apq_[c] * Aqq_inv_[c], R))
                    : R;
        return;
      }
      // Plastic rest state S_p: q_eff = S_p q; Apq_ already holds Apq S_p^T.
      if (!linear_ok_[c]) {
        G_[c] = R * Sp_[c];
        return;
      }
      const Mat Spinv = Sp_[c].inverse();
      // A relative to the plastic rest shape: Apq_eff Aqq_eff^-1 = Apq Aqq^-1 Sp^-1
      Mat A = (Apq_[c] * Spinv.transpose()) * Aqq_inv_[c] * Spinv;
      const Mat Ab = linear_goal(A, R);
      const Mat Gm = opt_.mode == ShapeMatchingMode::Linear ? Mat((Scalar(1) - beta) * R + beta * Ab) : R;
      G_[c] = Gm * Sp_[c];
      const Mat S = R.transpose() * Ab - Mat::Identity();
      if (S.norm() > Scalar(opt_.plastic_yield)) {
        Mat Sp = (Mat::Identity() + Scalar(dt * opt_.plastic_creep) * S) * Sp_[c];
        const Scalar d = Sp.determinant();
        if (d > Scalar(0)) {
          Sp /= std::pow(d, Scalar(1) / Scalar(Dim));
          const Scalar dev = (Sp - Mat::Identity()).norm();
          if (dev > Scalar(opt_.plastic_max)) Sp = Mat::Identity() + (Sp - Mat::Identity()) * (Scalar(opt_.plastic_max) / dev);
          if (Sp.allFinite()) Sp_[c] = Sp;
        }
      }
    }, detail::kCostlyItems);
  }

  static Mat linear_goal(Mat A, const Mat& R) {
    if (!detail::normalize_volume(A)) return R;  // inverted or flat: rigid
    return A;
  }

  /// Which lattice sums a step needs. ExplicitGoals: the blended goal
  /// positions (Mueller et al. 2005, Eq. 3), coef_c = 1 (or k_c, with the
  /// sum of coef_c as an extra channel, when stiffness varies per cluster).
  /// ImplicitRhs: the global step's right-hand side sum_c k_c G_c q_i (no
  /// centroid: it is eliminated), coef_c = k_c.
  enum class LatticeGoalSums { ExplicitGoals, ImplicitRhs };

  /// Region sums over the lattice of coef_c G_c (Dim x Dim), coef_c (cm_c -
  /// z - G_c c0c_c) (ImplicitRhs: -coef_c G_c c0c_c) and, when stiffness
  /// varies, coef_c: sum_c coef_c (g_ic - z) = SG x0c_i + St for every
  /// particle at once. z is any point near the body, so that the sums stay of
  /// the body's size wherever it sits.
  const Scalar* lattice_goal_sums(LatticeGoalSums kind, const Vec& z = Vec::Zero()) {
    const bool uniform = opt_.cluster_stiffness.empty();
    const bool implicit = kind == LatticeGoalSums::ImplicitRhs;
    const bool with_cm = !implicit, with_coef = !implicit && !uniform;
    const int ch = Dim * Dim + Dim + (with_coef ? 1 : 0);
    Scalar* in = lattice_.input(ch);
    detail::parallel_for(num_clusters(), threads_, [&](int c) {
      Scalar* p = in + static_cast<std::ptrdiff_t>(lattice_.cell(c)) * ch;
      const Scalar a = implicit || !uniform ? Scalar(cluster_k(c)) : Scalar(1);
      const Mat G = a * G_[c];
      const Vec t = (with_cm ? Vec(a * (cm_[c] - z)) : Vec::Zero()) - G * c0c_[c];
      for (int r = 0; r < Dim; ++r) {
        for (int k = 0; k < Dim; ++k) p[r * Dim + k] = G(r, k);
        p[Dim * Dim + r] = t(r);
      }
      if (with_coef) p[Dim * Dim + Dim] = a;
    }, detail::kCostlyItems);
    return lattice_.sum(ch);
  }

  /// Goal of incidence j (particle member_[j] in cluster inc_cluster_[j]).
  Vec goal(int j, bool quad) const {
    const int c = inc_cluster_[j];
    return quad ? Vec(GQ_[c] * qq_[j] + cm_[c]) : Vec(G_[c] * q_[j] + cm_[c]);
  }

  void project_contacts(int i, const PointMatrix& x_old, PointMatrix& y) const {
    for (size_t p = 0; p < plane_n_.size(); ++p) {
      const Vec n = plane_n_[p];
      Vec xi = y.row(i).transpose();
      const Scalar depth = plane_d_[p] - n.dot(xi);
      if (depth > Scalar(0)) {
        xi += depth * n;
        if (opt_.friction > 0) {
          Vec d = xi - x_old.row(i).transpose();
          const Vec tang = d - n.dot(d) * n;
          xi -= Scalar(opt_.friction) * tang;
        }
        y.row(i) = xi.transpose();
      }
    }
  }

  // ---------------------------------------------------------------- step
  // First particle whose new position xn_ or velocity (xn_ - x_) / h is not
  // finite, or -1: checked before a step commits anything.
  int first_non_finite(Scalar inv_h) const {
    for (int i = 0; i < n_; ++i)
      if (!xn_.row(i).allFinite() || !((xn_.row(i) - x_.row(i)) * inv_h).allFinite()) return i;
    return -1;
  }

  Status step_impl(double dt, StepResult& r) {
    if (!initialized_) return Status::not_initialized("ShapeMatching: step before a successful compute");
    if (!(dt > 0) || !std::isfinite(dt)) return Status::invalid_input("dt must be positive and finite, got " + std::to_string(dt));
    // dt^2 and 1/dt^2 must stay finite and non-zero (velocities are dx/dt)
    if (!(dt * dt > 0) || !std::isfinite(1.0 / (dt * dt)))
      return Status::invalid_input("dt is too small (dt^2 underflows), got " + std::to_string(dt));
    if (!std::isfinite(dt * dt)) return Status::invalid_input("dt is too large (dt^2 overflows), got " + std::to_string(dt));
    const Scalar h = static_cast<Scalar>(dt);  // the same checks in a float Scalar
    if (!(h * h > Scalar(0)) || !std::isfinite(Scalar(1) / (h * h)) || !std::isfinite(h * h))
      return Status::invalid_input("dt is out of Scalar's range (dt^2 or 1/dt^2 is not finite), got " + std::to_string(dt));
    if (opt_.integrator == ShapeMatchingIntegrator::Implicit) return step_implicit(dt, r);
    return step_explicit(dt, r);
  }

  Status step_explicit(double dt, StepResult& r) {
    const Scalar h = static_cast<Scalar>(dt);
    const Scalar keep = static_cast<Scalar>(std::max(0.0, 1.0 - opt_.damping * dt));
    const bool sleeping = opt_.sleeping;
    const bool quad = opt_.mode == ShapeMatchingMode::Quadratic;
    // 1. predict x~ (sleeping particles stay put)
    detail::parallel_for(n_, threads_, [&](int i) {
      if (pinned_[i]) {
        xp_.row(i) = pin_target_[i].transpose();
      } else if (sleeping && asleep_[i]) {
        xp_.row(i) = x_.row(i);
      } else {
        xp_.row(i) = x_.row(i) + h * (keep * v_.row(i)) + (h * h) * gravity_.transpose();
      }
    });
    const PointMatrix& y = opt_.explicit_goals == ExplicitGoals::Current ? x_ : xp_;
    // 2. fit the active clusters
    int n_active = num_clusters();
    if (sleeping) {
      n_active = 0;
      for (int c = 0; c < num_clusters(); ++c)
        if (!island_asleep_[cluster_island_[c]]) active_[n_active++] = c;
    }
    fit_clusters(y, n_active, dt);
    // 3. blend the goals (mass split equally: each incidence carries m_i / n_i)
    const bool uniform = opt_.cluster_stiffness.empty();
    const Scalar alpha = static_cast<Scalar>(opt_.stiffness);
    if (lattice_.enabled() && !quad && !sleeping) {
      const int ch = Dim * Dim + Dim + (uniform ? 0 : 1);
      const Vec z = y.colwise().mean().transpose();
      const Scalar* S = lattice_goal_sums(LatticeGoalSums::ExplicitGoals, z);
      detail::parallel_for(n_, threads_, [&](int i) {
        xn_.row(i) = xp_.row(i);
        if (pinned_[i] || inv_count_[i] == Scalar(0)) return;
        const Scalar* p = S + static_cast<std::ptrdiff_t>(lattice_.cell(i)) * ch;
        const Mat SG = Eigen::Map<const Eigen::Matrix<Scalar, Dim, Dim, Eigen::RowMajor>>(p);
        const Vec St = Eigen::Map<const Vec>(p + Dim * Dim);
        const Scalar sa = uniform ? Scalar(1) / inv_count_[i] : p[Dim * Dim + Dim];
        const Vec acc = SG * x0c_.row(i).transpose() + St - sa * (y.row(i).transpose() - z);
        xn_.row(i) += ((uniform ? alpha : Scalar(1)) * inv_count_[i] * acc).transpose();
      });
    } else
    detail::parallel_for(n_, threads_, [&](int i) {
      xn_.row(i) = xp_.row(i);
      if (pinned_[i] || (sleeping && asleep_[i])) return;
      const Vec yi = y.row(i).transpose();
      Vec acc = Vec::Zero();
      for (int s = pinc_offset_[i]; s < pinc_offset_[i + 1]; ++s) {
        const int j = pinc_[s], c = inc_cluster_[j];
        const Vec d = goal(j, quad) - yi;
        acc += uniform ? d : Vec(Scalar(opt_.cluster_stiffness[static_cast<size_t>(c)]) * d);
      }
      xn_.row(i) += ((uniform ? alpha : Scalar(1)) * inv_count_[i] * acc).transpose();
    });
    // 4. contacts, velocities, sleep bookkeeping; commit only if finite
    detail::parallel_for(n_, threads_, [&](int i) {
      if (!pinned_[i]) project_contacts(i, x_, xn_);
    });
    const Scalar inv_h = Scalar(1) / h;
    const int bad = first_non_finite(inv_h);
    if (bad >= 0)
      return Status::numerical_issue("explicit step produced a non-finite position or velocity (particle " +
                                     std::to_string(bad) + "); state kept");
    const Scalar still2 = static_cast<Scalar>(opt_.sleep_velocity * opt_.sleep_velocity);
    int awake = 0;
    if (sleeping) std::fill(island_still_.begin(), island_still_.end(), std::numeric_limits<int>::max());
    for (int i = 0; i < n_; ++i) {
      if (sleeping && asleep_[i]) continue;
      ++awake;
      if (pinned_[i]) v_.row(i).setZero();
      else v_.row(i) = (xn_.row(i) - x_.row(i)) * inv_h;
      x_.row(i) = xn_.row(i);
      if (!sleeping) continue;
      const bool at_rest = v_.row(i).squaredNorm() <= still2;
      still_[i] = at_rest ? still_[i] + 1 : 0;
      island_still_[island_[i]] = std::min(island_still_[island_[i]], still_[i]);
    }
    // an island sleeps once every particle of it has rested sleep_steps steps
    if (sleeping) {
      bool any = false;
      for (size_t k = 0; k < island_still_.size(); ++k) {
        const bool s = !island_asleep_[k] && island_still_[k] != std::numeric_limits<int>::max() &&
                       island_still_[k] >= opt_.sleep_steps;
        if (s) island_asleep_[k] = 1;
        any |= s;
      }
      if (any)
        for (int i = 0; i < n_; ++i)
          if (!asleep_[i] && island_asleep_[island_[i]]) asleep_[i] = 1, v_.row(i).setZero();
    }
    r.iterations = 1;
    r.awake_particles = awake;
    return Status::Ok();
  }

  /// The implicit step; ShapeMatchingImplicit overrides it (compute() rejects
  /// the Implicit integrator on a class that does not).
  virtual Status step_implicit(double, StepResult&) { return implicit_unavailable(); }
  virtual bool implicit_available() const noexcept { return false; }
  static Status implicit_unavailable() {
    return Status::invalid_input(
        "the implicit integrator needs deform::ShapeMatchingImplicit (deform/shape_matching_implicit.hpp, "
        "link deform::cholmod)");
  }

  // ---------------------------------------------------------------- state
  Status info_ = Status::not_initialized("ShapeMatching: compute() not called");
  bool initialized_ = false;
  int n_ = 0;
  ShapeMatchingOptions opt_;
  int threads_ = 1;
  PointMatrix x0_, x_, v_, xp_, xn_, yprev_;
  std::vector<Scalar> mass_, w_, inv_count_;
  std::vector<int> offset_{0}, member_, pinc_offset_, pinc_, inc_cluster_;
  std::vector<Scalar> W_;
  std::vector<Vec> c0_, q_;
  std::vector<QVec> qq_;
  std::vector<Mat> Aqq_inv_, Aqq_;
  std::vector<QQMat> Aqq_quad_inv_;
  std::vector<char> linear_ok_, quad_ok_;
  std::vector<Mat> R_, Sp_, Apq_, G_, Rbuf_, Abuf_;
  std::vector<Mat> R_saved_, Sp_saved_;  // R_ and Sp_ before the step in progress
  std::vector<QMat> GQ_;
  std::vector<Vec> cm_;
  std::vector<int> active_;
  std::vector<int> island_, cluster_island_, island_still_;
  std::vector<char> island_asleep_;
  std::vector<char> pinned_;
  std::vector<Vec> pin_target_;
  std::vector<char> asleep_;
  std::vector<int> still_;
  std::vector<Vec> plane_n_;
  std::vector<Scalar> plane_d_;
  Vec gravity_ = Vec::Zero();
  Scalar scale_ = 1;
  detail::LatticeSums<Scalar, Dim> lattice_;
  PointMatrix x0c_;         // lattice path: x0 - mean(x0)
  std::vector<Vec> c0c_;    // lattice path: c0 - mean(x0)
  Vec x0_mean_ = Vec::Zero();
  // Set when k or the pins change: the implicit system is re-assembled /
  // re-factored before its next step.
  bool matrix_dirty_ = true, factor_dirty_ = true;
  double factor_dt_ = -1;
};

}  // namespace deform
