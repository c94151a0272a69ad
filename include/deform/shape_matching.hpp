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
#include <tuple>
#include <utility>
#include <vector>

#include "deform/clusters.hpp"
#include "deform/detail/common/compiler.hpp"
#include "deform/detail/common/format.hpp"
#include "deform/detail/common/guard.hpp"
#include "deform/detail/common/parallel.hpp"
#include "deform/detail/common/reset_on_move.hpp"
#include "deform/detail/shape_matching/kernels.hpp"
#include "deform/detail/shape_matching/lattice.hpp"
#include "deform/detail/numerics/union_find.hpp"
#ifndef DEFORM_EXTERN_TEMPLATES
#include "deform/procrustes.hpp"  // the stages' cluster fits
#endif
#include "deform/shape_matching_options.hpp"
#include "deform/status.hpp"

namespace deform {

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
  /// Moves the whole simulation state; the source is left empty
  /// (NotInitialized).
  ShapeMatching(ShapeMatching&&) = default;
  /// Copies the whole simulation state.
  ShapeMatching& operator=(const ShapeMatching&) = default;
  /// Moves the whole simulation state; the source is left empty
  /// (NotInitialized).
  ShapeMatching& operator=(ShapeMatching&&) = default;

  /// rest_positions: #P by Dim; masses: #P (> 0, finite); clusters: particle
  /// indices, overlapping allowed. Each particle's mass is split equally among
  /// the clusters that hold it (so blending conserves momentum). Positions
  /// start at rest, velocities at zero. On failure the previous state stays.
  template <class DerivedX, class DerivedM>
  ShapeMatching& compute(const Eigen::MatrixBase<DerivedX>& rest_positions,
                         const Eigen::MatrixBase<DerivedM>& masses,
                         const std::vector<std::vector<int>>& clusters,
                         const ShapeMatchingOptions& options = {}) noexcept {
    info_ = detail::guarded([&] { return compute_impl(as_double(rest_positions), as_double_vector(masses), clusters, options); });
    return *this;
  }

  /// Like compute(), with the clusters built by lattice_clusters(spacing,
  /// half_width). When each lattice cell holds one particle, cluster sums use
  /// FastLSM fast summation (Rivers & James 2007): cost per particle
  /// independent of half_width (Rigid and Linear modes, sleeping off).
  template <class DerivedX, class DerivedM>
  ShapeMatching& compute_lattice(const Eigen::MatrixBase<DerivedX>& rest_positions,
                                 const Eigen::MatrixBase<DerivedM>& masses, double spacing, int half_width,
                                 const ShapeMatchingOptions& options = {}) noexcept {
    info_ = detail::guarded([&] {
      return compute_lattice_impl(as_double(rest_positions), as_double_vector(masses), spacing, half_width, options);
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
  ShapeMatchingStepResult step(double dt) noexcept {
    ShapeMatchingStepResult r;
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
  Status set_options(const ShapeMatchingOptions& options) noexcept;
  /// The options in use.
  const ShapeMatchingOptions& options() const noexcept { return opt_; }

  /// #P (0 before compute).
  int num_particles() const noexcept { return n_; }
  /// Number of clusters (0 before compute).
  int num_clusters() const noexcept { return offset_.empty() ? 0 : static_cast<int>(offset_.size()) - 1; }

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
  Status pin(int i, const Vec& target) noexcept;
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


  /// Current rotation of cluster c (from the last fit); the identity for an
  /// index out of range.
  const Mat& rotation(int c) const noexcept {
    static const Mat identity = Mat::Identity();
    return c >= 0 && static_cast<size_t>(c) < R_.size() ? R_[static_cast<size_t>(c)] : identity;
  }

  /// Kinetic energy 1/2 sum m |v|^2.
  double kinetic_energy() const noexcept {
    double e = 0;
    for (int i = 0; i < n_; ++i) e += 0.5 * double(mass_[i]) * double(v_.row(i).squaredNorm());
    return e;
  }
  /// sum_c k_c/2 sum_i w_i |x_i - xcm_c - R_c q_i|^2 with each R_c fitted afresh
  /// (the implicit potential). k < 0: use the options' per-cluster stiffness.
  double elastic_energy(double k = -1) const noexcept;
  /// Kinetic + elastic (options' stiffness) - sum m g . x.
  double energy() const noexcept {
    double e = kinetic_energy() + elastic_energy();
    for (int i = 0; i < n_; ++i) e -= double(mass_[i]) * double(gravity_.dot(x_.row(i).transpose()));
    return e;
  }

 private:
  // ---------------------------------------------------------------- setup
  static Status bad_index(int i) {
    return Status::invalid_input("particle index " + std::to_string(i) + " is out of range (or not computed)");
  }

  Status validate_options(const ShapeMatchingOptions& o, int n_clusters) const;

  // compute() reads its inputs as double (exact for float, double and int
  // inputs): the build below is then one function per ShapeMatching type,
  // which deform::compiled instantiates once.
  template <class Derived>
  static Eigen::MatrixXd as_double(const Eigen::MatrixBase<Derived>& X) {
    return X.template cast<double>();
  }
  template <class Derived>
  static Eigen::VectorXd as_double_vector(const Eigen::MatrixBase<Derived>& v) {
    Eigen::VectorXd out(v.size());
    for (Eigen::Index i = 0; i < v.size(); ++i) out(i) = static_cast<double>(v(i));
    return out;
  }

  Status compute_impl(const Eigen::MatrixXd& X0, const Eigen::VectorXd& masses,
                      const std::vector<std::vector<int>>& clusters, const ShapeMatchingOptions& options);
  /// The Quadratic mode's rest data (Mueller et al. 2005, Sec. 4.3): each
  /// incidence's centred quadratic terms q~ and each cluster's Aqq~^-1, from
  /// the linear rest data q_. compute() builds them for a Quadratic mode,
  /// set_options() when the mode becomes Quadratic later.
  void build_quadratic_rest();
  Status compute_lattice_impl(const Eigen::MatrixXd& X0, const Eigen::VectorXd& masses, double spacing,
                              int half_width, const ShapeMatchingOptions& options);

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
  Vec cluster_centroid(const PointMatrix& y, int c) const;

  void setup_planes();
  /// A plane n . x >= d as a unit normal and its offset in Scalar, scaled in
  /// double first (a normal of 1e30 or 1e-30 is valid, whose length float
  /// cannot hold); false when the normal is zero or either is not finite.
  static bool unit_plane(const std::array<double, 3>& n, double d, Vec& unit_n, Scalar& unit_d);

  double cluster_k(int c) const {
    return opt_.cluster_stiffness.empty() ? opt_.stiffness : opt_.cluster_stiffness[static_cast<size_t>(c)];
  }

  template <class Derived>
  Status set_state(const Eigen::MatrixBase<Derived>& P, PointMatrix& dst, const char* what) noexcept;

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
  void fit_clusters(const PointMatrix& y, int n_active, double dt);
  /// fit_clusters()' goal of cluster c in Quadratic mode (Sec. 4.3) and with
  /// a plastic rest state (Sec. 4.4): not inlined, so that the flattened loop
  /// over the clusters holds only the common path.
  DEFORM_NOINLINE void quadratic_goal(int c, const Mat& R, Scalar beta);
  DEFORM_NOINLINE void plastic_goal(int c, const Mat& R, Scalar beta, double dt);

  static Mat linear_goal(Mat A, const Mat& R);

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
  const Scalar* lattice_goal_sums(LatticeGoalSums kind, const Vec& z = Vec::Zero());

  /// Goal of incidence j (particle member_[j] in cluster inc_cluster_[j]).
  Vec goal(int j, bool quad) const;

  void project_contacts(int i, const PointMatrix& x_old, PointMatrix& y) const;

  // ---------------------------------------------------------------- step
  // First particle whose new position xn_ or velocity (xn_ - x_) / h is not
  // finite, or -1: checked before a step commits anything.
  int first_non_finite(Scalar inv_h) const;

  Status step_impl(double dt, ShapeMatchingStepResult& r);

  Status step_explicit(double dt, ShapeMatchingStepResult& r);

  /// The implicit step; ShapeMatchingImplicit overrides it (compute() rejects
  /// the Implicit integrator on a class that does not).
  virtual Status step_implicit(double, ShapeMatchingStepResult&) { return implicit_unavailable(); }
  virtual bool implicit_available() const noexcept { return false; }
  static Status implicit_unavailable() {
    return Status::invalid_input(
        "the implicit integrator needs deform::ShapeMatchingImplicit (deform/shape_matching_implicit.hpp, "
        "link deform::cholmod)");
  }

  // ---------------------------------------------------------------- state
  // A move leaves the source as never computed (an empty object that says so).
  detail::ResetOnMove<Status> info_{Status::not_initialized("ShapeMatching: compute() not called"),
                                    Status::not_initialized("moved from")};
  detail::ResetOnMove<bool> initialized_{false, false};
  detail::ResetOnMove<int> n_{0, 0};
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
  int planes_version_ = 0;  // counts the changes of plane_n_, plane_d_ (kept contacts name planes by index)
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

#define DEFORM_SHAPE_MATCHING_HPP_DECLARED
// The stages (each defines ShapeMatching members). A translation unit that
// links deform::compiled (DEFORM_EXTERN_TEMPLATES) instantiates none of them
// and parses only the member template's file.
#ifndef DEFORM_EXTERN_TEMPLATES
#include "deform/detail/shape_matching/build.hpp"  // compute(): options, particles, clusters, rest shapes
#include "deform/detail/shape_matching/fit.hpp"    // per-cluster fits and goals
#include "deform/detail/shape_matching/step.hpp"   // step(): the explicit integrator
#include "deform/detail/shape_matching/state.hpp"  // set_options(), pin(), elastic_energy()
#endif
#include "deform/detail/shape_matching/set_state.hpp"  // set_positions(), set_velocities()

#ifdef DEFORM_EXTERN_TEMPLATES
// deform::compiled holds these instantiations (src/shape_matching_*.cpp): a
// translation unit built with it compiles none of ShapeMatching's members.
namespace deform {
extern template class ShapeMatching<float, 2>;
extern template class ShapeMatching<float, 3>;
extern template class ShapeMatching<double, 2>;
extern template class ShapeMatching<double, 3>;
}  // namespace deform
#endif
