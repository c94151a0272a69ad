// The implicit shape-matching integrator: Projective Dynamics with
// shape-matching constraints (Bouaziz et al. 2014), optionally Chebyshev-
// (Wang 2015) or Anderson-accelerated (Peng et al. 2018). The stages live in
// detail/shape_matching_implicit/system.hpp (the system and its solver) and
// detail/shape_matching_implicit/step.hpp (the iteration). It factors with CHOLMOD, so
// a program that uses it links deform::cholmod; ShapeMatching itself (the
// explicit integrator, deform/shape_matching.hpp) never sees CHOLMOD.
#pragma once

#include <Eigen/Core>
#include <Eigen/SparseCore>
#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "deform/detail/numerics/anderson.hpp"
#include "deform/detail/sparse/cholmod.hpp"
#include "deform/detail/numerics/conjugate_gradient.hpp"
#include "deform/detail/common/guard.hpp"
#include "deform/detail/shape_matching_implicit/contact.hpp"
#include "deform/detail/shape_matching_implicit/matrix_free.hpp"
#include "deform/detail/common/parallel.hpp"
#include "deform/shape_matching.hpp"
#include "deform/status.hpp"

namespace deform {

/// What ShapeMatchingImplicit's global-step solver built and did
/// (ShapeMatchingImplicit::diagnostics()).
struct ShapeMatchingImplicitDiagnostics {
  int factorizations = 0;      ///< numeric factorizations so far (steps reuse the factor until k, the pins or dt change)
  double factor_nonzeros = 0;  ///< nonzeros of the implicit factor L (0 before the first factorization)
  double solver_bytes = 0;     ///< bytes held by the solver: the factor and the assembled matrices (12 bytes a
                               ///< nonzero), or the matrix-free system and the CG workspace; with the contacts'
                               ///< entries of A^-1 and column blocks once a particle has touched
};

/// ShapeMatching with both integrators: ShapeMatchingIntegrator::Implicit is
/// accepted by compute() and set_options(), and steps minimise the
/// incremental potential by local/global iterations over one prefactored
/// sparse system. Explicit steps behave exactly as in ShapeMatching.
template <class Scalar, int Dim>
class ShapeMatchingImplicit : public ShapeMatching<Scalar, Dim> {
  using Base = ShapeMatching<Scalar, Dim>;

 public:
  using typename Base::Mat;
  using typename Base::PointMatrix;
  using typename Base::Vec;
  using Base::num_clusters;

  /// Auto picks ConjugateGradient for lattice clusters from this many
  /// particles on. Below it the factor costs milliseconds a step, and its
  /// exact global steps need no CG iterations (docs/shape_matching.md#solvers).
  static constexpr int kConjugateGradientFrom = 4096;
  /// With contact planes (ground or planes), Auto keeps the direct factor
  /// up to this many particles: the columns of A^-1 that a touching layer
  /// needs cost one block solve with the factor and tens of CG iterations
  /// per Dim columns, while the factor's set-up and memory are still small
  /// at this size (docs/shape_matching.md#solvers).
  static constexpr int kDirectInContactUpTo = 8000;

  /// The solver implicit steps use with the current options: Direct or
  /// ConjugateGradient (what Auto resolves to).
  ShapeMatchingSolver solver_in_use() const noexcept {
    if (opt_.solver != ShapeMatchingSolver::Auto) return opt_.solver;
    const int from = this->plane_n_.empty() ? kConjugateGradientFrom : kDirectInContactUpTo + 1;
    return lattice_.enabled() && n_ >= from ? ShapeMatchingSolver::ConjugateGradient : ShapeMatchingSolver::Direct;
  }

  /// Factors (Direct) or builds (ConjugateGradient) the implicit system for
  /// dt now (otherwise the first step does).
  Status prefactor(double dt) noexcept {
    return detail::guarded([&] {
      if (!this->initialized_) return Status::not_initialized("ShapeMatching: prefactor before compute");
      if (!(dt > 0) || !std::isfinite(dt)) return Status::invalid_input("prefactor: dt must be positive and finite");
      return ensure_factor(dt);
    });
  }
  /// What the global step's solver built and did (factorizations, fill, memory).
  ShapeMatchingImplicitDiagnostics diagnostics() const noexcept {
    ShapeMatchingImplicitDiagnostics d;
    d.factorizations = llt_.factorizations();
    d.factor_nonzeros = llt_.factor_nonzeros();
    if (built_ == ShapeMatchingSolver::ConjugateGradient) {
      d.solver_bytes = double(system_.memory_bytes() + cg_.memory_bytes());
    } else {
      d.solver_bytes = d.factor_nonzeros * 12.0 + 12.0 * (double(K_.nonZeros()) + double(A_.nonZeros()));
    }
    d.solver_bytes += double(contacts_.memory_bytes());
    return d;
  }
  /// @cond DEPRECATED
  // The accessors before diagnostics(), kept for one release (docs/migration.md).
  [[deprecated("use diagnostics().factorizations")]] int factorizations() const noexcept { return diagnostics().factorizations; }
  [[deprecated("use diagnostics().factor_nonzeros")]] double factor_nonzeros() const noexcept { return diagnostics().factor_nonzeros; }
  [[deprecated("use diagnostics().solver_bytes")]] double solver_bytes() const noexcept { return diagnostics().solver_bytes; }
  /// @endcond

 private:
  using Base::cluster_k;
  using Base::factor_dirty_;
  using Base::factor_dt_;
  using Base::first_non_finite;
  using Base::fit_clusters;
  using Base::G_;
  using Base::GQ_;
  using Base::gravity_;
  using Base::inc_cluster_;
  using Base::lattice_;
  using Base::lattice_goal_sums;
  using Base::mass_;
  using Base::matrix_dirty_;
  using Base::member_;
  using Base::n_;
  using Base::offset_;
  using Base::opt_;
  using Base::pin_target_;
  using Base::pinc_;
  using Base::pinc_offset_;
  using Base::pinned_;
  using Base::plane_d_;
  using Base::plane_n_;
  using Base::planes_version_;
  using Base::project_contacts;
  using Base::q_;
  using Base::qq_;
  using Base::scale_;
  using Base::threads_;
  using Base::v_;
  using Base::w_;
  using Base::x0c_;
  using Base::x_;
  using Base::xn_;
  using Base::xp_;
  using Base::yprev_;

  using Shift = Eigen::Matrix<double, Dim, 1>;  // the point of the body the global step's coordinates are relative to

  bool implicit_available() const noexcept override { return true; }

  // the system (detail/shape_matching_implicit/system.hpp)
  void assemble_stiffness();
  Status ensure_factor(double dt);
  Status ensure_matrix_free(double dt);
  void system_changed(double dt);
  // the step (detail/shape_matching_implicit/step.hpp)
  Status step_implicit(double dt, ShapeMatchingStepResult& r) override;
  void local_step(double dt, const Shift& z);
  void translate_to_momentum();
  Status solve_exact(const double* b, double* x);
  void apply_system(const double* x, double* y);
  void prepare_anderson(const Shift& z);
  double iterate_energy(const Shift& z);
  void start_cg(const Shift& z);

  // Cluster part of the system (full, both triangles), its diagonal
  // positions, and the lower triangle CHOLMOD factors (values refreshed per dt).
  Eigen::SparseMatrix<double, Eigen::ColMajor, int> K_, A_;
  std::vector<int> diag_pos_;
  Eigen::MatrixXd B_, X_;  // right-hand sides and solutions, #P by Dim
  Eigen::MatrixXd anchor_;  // where each particle started the step, shifted (#P by Dim): the sticking positions
  detail::CholmodLLT llt_;
  /// A particle within this fraction of the rest diagonal below a plane
  /// joins the contact set of the global step.
  static constexpr double kContactGap = 1e-9;
  detail::ImplicitContacts<Dim> contacts_;    // contact forces of the global step, kept for the factor
  detail::ContactHalfSpaces<Dim> half_spaces_;  // the planes of the current step, shifted
  int contact_planes_version_ = 0;              // the base's planes_version_ that contacts_ refers to
  bool analyzed_ = false;  // A_'s pattern has been analysed by llt_
  int npinned_ = 0;
  double total_mass_ = 0;  // sum of the masses, for the momentum shift of partial CG solves
  /// The solver whose system is built (Auto: none yet).
  ShapeMatchingSolver built_ = ShapeMatchingSolver::Auto;
  detail::MatrixFreeSystem<Dim> system_;
  detail::ColumnwiseCG<Dim> cg_;
  std::vector<double> partial_;  // the step's sums and maxima over rows, per chunk (detail::ordered_sum)
  int cg_iterations_ = 0;        // CG iterations of the step in progress
  /// Columns of A^-1 a contact block solve takes with the factor: up to 64,
  /// fewer where n by that many would pass this many values (CHOLMOD's
  /// solve of 64 columns costs a few single ones). CG solves Dim at a time.
  static constexpr int kContactColumnsDirect = 64;
  static constexpr std::size_t kContactColumnValues = std::size_t(1) << 21;
  /// Contact solves with CG: relative residual and iteration cap (their
  /// columns enter the contact forces, so they are solved to rounding).
  static constexpr double kContactSolveTolerance = 1e-11;
  static constexpr int kContactSolveIterations = 5000;
  // Anderson acceleration: the history, the prediction x~ and A x~, the
  // iterate's offset d = x - x~ and A d, the iterate in double (#P by Dim,
  // shifted); sized on the first accelerated step.
  detail::Anderson<double> anderson_;
  Eigen::MatrixXd predicted_, predicted_product_, displacement_, displacement_product_, iterate_;
};

}  // namespace deform

#define DEFORM_SHAPE_MATCHING_IMPLICIT_HPP_DECLARED
#include "deform/detail/shape_matching_implicit/system.hpp"  // the matrix or operator, the factor, the CG workspace
#include "deform/detail/shape_matching_implicit/step.hpp"    // step_implicit(): local/global iterations, contact, acceleration

#ifdef DEFORM_EXTERN_TEMPLATES
// deform::compiled holds these instantiations (src/shape_matching_implicit_*.cpp).
namespace deform {
extern template class ShapeMatchingImplicit<float, 2>;
extern template class ShapeMatchingImplicit<float, 3>;
extern template class ShapeMatchingImplicit<double, 2>;
extern template class ShapeMatchingImplicit<double, 3>;
}  // namespace deform
#endif
