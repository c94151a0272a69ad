// The implicit shape-matching integrator: Projective Dynamics with
// shape-matching constraints (Bouaziz et al. 2014), optionally
// Chebyshev-accelerated (Wang 2015). It factors its system with CHOLMOD, so
// a program that uses it links deform::cholmod; ShapeMatching itself (the
// explicit integrator, deform/shape_matching.hpp) never sees CHOLMOD.
#pragma once

#include <Eigen/Core>
#include <Eigen/SparseCore>
#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "deform/detail/cholmod.hpp"
#include "deform/detail/conjugate_gradient.hpp"
#include "deform/detail/guard.hpp"
#include "deform/detail/implicit_contact.hpp"
#include "deform/detail/implicit_matrix_free.hpp"
#include "deform/detail/parallel.hpp"
#include "deform/shape_matching.hpp"
#include "deform/status.hpp"

namespace deform {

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
  /// particles on. Below it the factor's set-up is small, and contact, which
  /// costs one CG solve per touching particle under CG, stays cheap; the
  /// crossover in step cost alone is below 8,000 particles, where the bench
  /// starts (docs/shape_matching.md#solvers).
  static constexpr int kConjugateGradientFrom = 4096;

  /// The solver implicit steps use with the current options: Direct or
  /// ConjugateGradient (what Auto resolves to).
  ShapeMatchingSolver solver_in_use() const noexcept {
    if (opt_.solver != ShapeMatchingSolver::Auto) return opt_.solver;
    return lattice_.enabled() && n_ >= kConjugateGradientFrom ? ShapeMatchingSolver::ConjugateGradient
                                                              : ShapeMatchingSolver::Direct;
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
  /// Numeric factorizations done so far (steps reuse the factor until k, the
  /// pins or dt change).
  int factorizations() const noexcept { return llt_.factorizations(); }
  /// Nonzeros of the implicit factor L (0 before the first factorization).
  double factor_nonzeros() const noexcept { return llt_.factorizations() > 0 ? llt_.factor_nonzeros() : 0.0; }
  /// Bytes held by the global step's solver: the factor and the assembled
  /// matrices (12 bytes a nonzero: value and row index), or the matrix-free
  /// system and the CG workspace.
  double solver_bytes() const noexcept {
    if (built_ == ShapeMatchingSolver::ConjugateGradient) return double(system_.memory_bytes() + cg_.memory_bytes());
    const double sparse = 12.0 * (double(K_.nonZeros()) + double(A_.nonZeros()));
    return factor_nonzeros() * 12.0 + sparse;
  }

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

  bool implicit_available() const noexcept override { return true; }

  /// System matrix A = M / dt^2 + sum_c k_c (W_c - w_c w_c^T / W_c), the
  /// Hessian of the incremental potential with each cluster's centroid
  /// eliminated (Bouaziz et al. 2014, Eq. 10 with shape-matching
  /// constraints). K_ (full, both triangles) holds the cluster part; the
  /// pattern is built once, values are refreshed when k changes.
  void assemble_stiffness() {
    std::vector<std::vector<int>> cols(static_cast<size_t>(n_));
    // pattern: union of the clusters holding each particle
    std::vector<int> mark(static_cast<size_t>(n_), -1);
    std::vector<int> outer(static_cast<size_t>(n_) + 1, 0);
    std::vector<int> inner;
    for (int i = 0; i < n_; ++i) {
      std::vector<int>& rows = cols[i];
      rows.push_back(i);
      mark[i] = i;
      for (int s = pinc_offset_[i]; s < pinc_offset_[i + 1]; ++s) {
        const int c = inc_cluster_[pinc_[s]];
        for (int j = offset_[c]; j < offset_[c + 1]; ++j)
          if (mark[member_[j]] != i) mark[member_[j]] = i, rows.push_back(member_[j]);
      }
      std::sort(rows.begin(), rows.end());
    }
    for (int i = 0; i < n_; ++i) outer[i + 1] = outer[i] + static_cast<int>(cols[i].size());
    K_ = Eigen::SparseMatrix<double, Eigen::ColMajor, int>(n_, n_);
    K_.resizeNonZeros(outer[n_]);
    std::copy(outer.begin(), outer.end(), K_.outerIndexPtr());
    for (int i = 0; i < n_; ++i) {
      std::copy(cols[i].begin(), cols[i].end(), K_.innerIndexPtr() + outer[i]);
      std::vector<int>().swap(cols[i]);
    }
    std::fill(K_.valuePtr(), K_.valuePtr() + outer[n_], 0.0);
    // values: column i gets k_c (w_i delta_ij - w_i w_j / W_c) from its clusters
    std::vector<double> val(static_cast<size_t>(n_), 0.0);
    // W_c summed in double like the entries, so that each row sums to 0 (a
    // float W_c left rows that turned absolute positions into forces).
    std::vector<double> W(static_cast<size_t>(num_clusters()), 0.0);
    for (int c = 0; c < num_clusters(); ++c)
      for (int j = offset_[c]; j < offset_[c + 1]; ++j) W[c] += double(w_[member_[j]]);
    for (int i = 0; i < n_; ++i) {
      for (int s = pinc_offset_[i]; s < pinc_offset_[i + 1]; ++s) {
        const int c = inc_cluster_[pinc_[s]];
        const double k = cluster_k(c), wi = double(w_[i]), Wc = W[c];
        val[i] += k * wi;
        for (int j = offset_[c]; j < offset_[c + 1]; ++j) val[member_[j]] -= k * wi * double(w_[member_[j]]) / Wc;
      }
      for (int p = outer[i]; p < outer[i + 1]; ++p) {
        K_.valuePtr()[p] = val[K_.innerIndexPtr()[p]];
        val[K_.innerIndexPtr()[p]] = 0.0;
      }
    }
    diag_pos_.resize(n_);
    for (int i = 0; i < n_; ++i)
      diag_pos_[i] = static_cast<int>(std::lower_bound(K_.innerIndexPtr() + outer[i], K_.innerIndexPtr() + outer[i + 1], i) -
                                      K_.innerIndexPtr());
    // lower triangle pattern for CHOLMOD
    std::vector<int> lo_outer(static_cast<size_t>(n_) + 1, 0);
    for (int i = 0; i < n_; ++i) lo_outer[i + 1] = lo_outer[i] + (outer[i + 1] - diag_pos_[i]);
    A_ = Eigen::SparseMatrix<double, Eigen::ColMajor, int>(n_, n_);
    A_.resizeNonZeros(lo_outer[n_]);
    std::copy(lo_outer.begin(), lo_outer.end(), A_.outerIndexPtr());
    for (int i = 0; i < n_; ++i)
      std::copy(K_.innerIndexPtr() + diag_pos_[i], K_.innerIndexPtr() + outer[i + 1], A_.innerIndexPtr() + lo_outer[i]);
    matrix_dirty_ = false;
    analyzed_ = false;
  }

  Status ensure_factor(double dt) {
    if (solver_in_use() == ShapeMatchingSolver::ConjugateGradient) return ensure_matrix_free(dt);
    if (built_ != ShapeMatchingSolver::Direct) factor_dirty_ = true;
    if (matrix_dirty_) assemble_stiffness(), factor_dirty_ = true;
    if (!factor_dirty_ && dt == factor_dt_ && llt_.ready()) return Status::Ok();
    const double inv_h2 = 1.0 / (dt * dt);
    for (int i = 0; i < n_; ++i) {
      const int* rows = K_.innerIndexPtr();
      const double* kv = K_.valuePtr();
      const int lo = A_.outerIndexPtr()[i];
      for (int p = diag_pos_[i], q = lo; p < K_.outerIndexPtr()[i + 1]; ++p, ++q) {
        const int r = rows[p];
        double a = kv[p] + (r == i ? inv_h2 * double(mass_[i]) : 0.0);
        if (pinned_[i] || pinned_[r]) a = r == i ? 1.0 : 0.0;  // eliminated
        A_.valuePtr()[q] = a;
      }
    }
    if (!analyzed_) {
      Status s = llt_.analyze(A_);
      if (!s.ok()) return s;
      analyzed_ = true;
    }
    Status s = llt_.factorize(A_);
    if (!s.ok()) {
      factor_dirty_ = true;
      return s;
    }
    built_ = ShapeMatchingSolver::Direct;
    system_changed(dt);
    return Status::Ok();
  }

  /// The matrix-free system for dt and the CG workspace: linear in #P, no
  /// assembly, no factor.
  Status ensure_matrix_free(double dt) {
    if (!factor_dirty_ && dt == factor_dt_ && built_ == ShapeMatchingSolver::ConjugateGradient) return Status::Ok();
    detail::ClusterLists lists;
    lists.clusters = num_clusters();
    lists.offset = offset_.data();
    lists.member = member_.data();
    lists.pinc_offset = pinc_offset_.data();
    lists.pinc = pinc_.data();
    lists.inc_cluster = inc_cluster_.data();
    system_.build(n_, lists, w_.data(), mass_.data(), [&](int c) { return cluster_k(c); }, pinned_.data(), 1.0 / (dt * dt),
                  &lattice_, threads_);
    cg_.resize(n_);
    built_ = ShapeMatchingSolver::ConjugateGradient;
    system_changed(dt);
    return Status::Ok();
  }

  // What every new system (factor or matrix-free) resets.
  void system_changed(double dt) {
    factor_dt_ = dt;
    factor_dirty_ = false;
    contacts_.reset(n_);  // its entries of A^-1 belong to the old system
    B_.resize(n_, Dim);
    X_.resize(n_, Dim);
    anchor_.resize(n_, Dim);
    npinned_ = 0;
    total_mass_ = 0;
    for (int i = 0; i < n_; ++i) npinned_ += pinned_[i] != 0, total_mass_ += double(mass_[i]);
  }

  /// Moves X_ by the translation that minimises the step's quadratic along
  /// it: t = sum_i r_i / sum_i (m_i / dt^2), r the CG residual. A translation
  /// leaves the cluster terms alone (K 1 = 0), so this is exact line search
  /// along the rigid shift, and after it sum_i m_i x_i = dt^2 sum_i b_i: the
  /// partial solve conserves momentum like the exact one (no pins).
  void translate_to_momentum() {
    const double* r = cg_.residual();
    const double inv_h2 = 1.0 / (factor_dt_ * factor_dt_);
    for (int d = 0; d < Dim; ++d) {
      double sum = 0;
      for (int i = 0; i < n_; ++i) sum += r[std::size_t(d) * n_ + i];
      const double t = sum / (inv_h2 * total_mass_);
      for (int i = 0; i < n_; ++i) X_(i, d) += t;
    }
  }

  /// X = A^-1 B to the precision of the contact solves: exact (Direct) or CG
  /// from X's values to kContactSolveTolerance (or its cap: a CG iterate
  /// short of it is still the better point).
  Status solve_exact(const double* b, double* x) {
    if (built_ == ShapeMatchingSolver::Direct) return llt_.solve(b, x, Dim);
    cg_iterations_ += cg_.solve(system_, b, x, kContactSolveIterations, kContactSolveTolerance).iterations;
    return Status::Ok();
  }

  /// Minimises 1/(2 dt^2) |x - x~|_M^2 + sum_c k_c/2 sum_i w_i |(x_i - xcm_c) -
  /// R_c q_i|^2 by local (rotations) / global (one prefactored solve) steps
  /// (Bouaziz et al. 2014, Sec. 4). Each global step is the exact minimiser
  /// over the contact half-spaces (detail/implicit_contact.hpp), so the
  /// iteration converges to the constrained minimiser of the step.
  Status step_implicit(double dt, ShapeMatchingStepResult& r) override {
    Status s = ensure_factor(dt);
    if (!s.ok()) return s;
    const Scalar h = static_cast<Scalar>(dt);
    const Scalar keep = static_cast<Scalar>(std::max(0.0, 1.0 - opt_.damping * dt));
    const double inv_h2 = 1.0 / (dt * dt);
    const bool quad = opt_.mode == ShapeMatchingMode::Quadratic;
    detail::parallel_for(n_, threads_, [&](int i) {
      xp_.row(i) = pinned_[i] ? pin_target_[i].transpose()
                              : Vec((x_.row(i) + h * (keep * v_.row(i))).transpose() + (h * h) * gravity_).transpose();
    });
    xn_ = xp_;  // the iterate starts at the prediction (no allocation: same size)
    // The global step solves for positions less a point of the body: its
    // residual grows with |x|, and the rows of K sum to 0, so only the mass
    // and pin terms see the shift (a body at rest 1e7 away drifted 1e-6).
    Eigen::Matrix<double, Dim, 1> z = Eigen::Matrix<double, Dim, 1>::Zero();
    if (n_ > 0) z = x_.row(0).transpose().template cast<double>();
    const bool cheb = opt_.acceleration == ShapeMatchingAcceleration::Chebyshev;
    if (cheb) {
      if (yprev_.rows() != n_) yprev_.resize(n_, Dim);
      yprev_ = xn_;
    }
    const double rho2 = opt_.chebyshev_rho * opt_.chebyshev_rho;
    double omega = 1.0;
    const double tol = opt_.tolerance * double(scale_);
    // the planes in the shifted coordinates of the solve: n . (X + z) >= d
    half_spaces_.clear();
    for (size_t p = 0; p < plane_n_.size(); ++p) {
      Eigen::Matrix<double, Dim, 1> nd = plane_n_[p].template cast<double>();
      nd.normalize();  // in double: a float normal is unit only to its rounding
      half_spaces_.add(nd.data(), double(plane_d_[p]) - nd.dot(z));
    }
    const double touch = kContactGap * double(scale_);
    if (half_spaces_.count() > 0)
      for (int i = 0; i < n_; ++i)
        for (int d = 0; d < Dim; ++d) anchor_(i, d) = double(x_(i, d)) - z(d);
    const bool direct = built_ == ShapeMatchingSolver::Direct;
    cg_iterations_ = 0;
    system_.set_threads(threads_);  // set_options() may have changed them
    auto solve_column = [&](const double* e, double* c) {
      if (direct) return llt_.solve(e, c, 1);
      // one column through the Dim-column CG: the other columns are zero
      column_rhs_.setZero();
      column_rhs_.col(0) = Eigen::Map<const Eigen::VectorXd>(e, n_);
      column_x_.setZero();
      Status st = solve_exact(column_rhs_.data(), column_x_.data());
      Eigen::Map<Eigen::VectorXd>(c, n_) = column_x_.col(0);
      return st;
    };
    auto solve_all = [&](const double* b, double* x) { return solve_exact(b, x); };
    if (!direct && half_spaces_.count() > 0) column_rhs_.resize(n_, Dim), column_x_.resize(n_, Dim);
    double change = 0;
    int it = 0;
    bool converged = false;
    while (it < opt_.max_iterations) {
      ++it;
      fit_clusters(xn_, num_clusters(), dt);  // local step
      // global: A x = M x~ / dt^2 + sum_c k_c w_i G_c q_i
      if (lattice_.enabled() && !quad) {
        const Scalar* S = lattice_goal_sums(Base::LatticeGoalSums::ImplicitRhs);
        detail::parallel_for(n_, threads_, [&](int i) {
          if (pinned_[i]) {
            for (int d = 0; d < Dim; ++d) B_(i, d) = double(pin_target_[i](d)) - z(d);
            return;
          }
          const Scalar* p = S + static_cast<std::ptrdiff_t>(lattice_.cell(i)) * (Dim * Dim + Dim);
          const Mat SG = Eigen::Map<const Eigen::Matrix<Scalar, Dim, Dim, Eigen::RowMajor>>(p);
          const Vec b = w_[i] * (SG * x0c_.row(i).transpose() + Eigen::Map<const Vec>(p + Dim * Dim));
          for (int d = 0; d < Dim; ++d) B_(i, d) = double(b(d)) + inv_h2 * double(mass_[i]) * (double(xp_(i, d)) - z(d));
        });
      } else
      detail::parallel_for(n_, threads_, [&](int i) {
        if (pinned_[i]) {
          for (int d = 0; d < Dim; ++d) B_(i, d) = double(pin_target_[i](d)) - z(d);
          return;
        }
        Vec b = Vec::Zero();
        for (int t = pinc_offset_[i]; t < pinc_offset_[i + 1]; ++t) {
          const int j = pinc_[t], c = inc_cluster_[j];
          b += Scalar(cluster_k(c)) * (quad ? Vec(GQ_[c] * qq_[j]) : Vec(G_[c] * q_[j]));
        }
        b *= w_[i];
        for (int d = 0; d < Dim; ++d) B_(i, d) = double(b(d)) + inv_h2 * double(mass_[i]) * (double(xp_(i, d)) - z(d));
      });
      if (direct && npinned_ > 0) {  // eliminated pins (the matrix-free product couples them itself)
        for (int j = 0; j < n_; ++j) {
          if (!pinned_[j]) continue;
          for (int p = K_.outerIndexPtr()[j]; p < K_.outerIndexPtr()[j + 1]; ++p) {
            const int i = K_.innerIndexPtr()[p];
            if (pinned_[i]) continue;
            for (int d = 0; d < Dim; ++d) B_(i, d) -= K_.valuePtr()[p] * (double(pin_target_[j](d)) - z(d));
          }
        }
      }
      if (direct) {
        s = llt_.solve(B_.data(), X_.data(), Dim);
        if (!s.ok()) return s;
      } else {  // a partial solve from the iterate: the global step's energy only falls
        for (int i = 0; i < n_; ++i)
          for (int d = 0; d < Dim; ++d) X_(i, d) = double(xn_(i, d)) - z(d);
        cg_iterations_ += cg_.solve(system_, B_.data(), X_.data(), opt_.cg_iterations, 0.0).iterations;
        if (npinned_ == 0) translate_to_momentum();
      }
      s = contacts_.enforce(half_spaces_, pinned_.data(), anchor_.data(), opt_.friction, touch, B_.data(), X_.data(), solve_column,
                            solve_all);
      if (!s.ok()) return s;
      if (cheb && it > opt_.chebyshev_delay) {
        omega = it == opt_.chebyshev_delay + 1 ? 2.0 / (2.0 - rho2) : 4.0 / (4.0 - rho2 * omega);
      }
      change = 0;
      for (int i = 0; i < n_; ++i) {
        Vec xi;
        for (int d = 0; d < Dim; ++d) xi(d) = static_cast<Scalar>(X_(i, d) + z(d));
        if (cheb && omega != 1.0 && !pinned_[i]) {
          const Vec prev = yprev_.row(i).transpose();
          yprev_.row(i) = xn_.row(i);
          xi = Scalar(omega) * (xi - prev) + prev;
        } else if (cheb) {
          yprev_.row(i) = xn_.row(i);
        }
        const Vec old = xn_.row(i).transpose();
        xn_.row(i) = xi.transpose();
        if (cheb && omega != 1.0 && !pinned_[i]) project_contacts(i, x_, xn_);  // the extrapolation may cross a plane
        change = std::max(change, double((xn_.row(i).transpose() - old).cwiseAbs().maxCoeff()));
      }
      if (!std::isfinite(change)) return Status::numerical_issue("implicit step produced a non-finite position; state kept");
      if (change <= tol) {
        converged = true;
        break;
      }
    }
    // std::max above drops NaN, so the committed state is checked as a whole.
    const int bad = first_non_finite(Scalar(1) / h);
    if (bad >= 0)
      return Status::numerical_issue("implicit step produced a non-finite position or velocity (particle " +
                                     std::to_string(bad) + "); state kept");
    for (int i = 0; i < n_; ++i) {
      if (pinned_[i]) v_.row(i).setZero();
      else v_.row(i) = (xn_.row(i) - x_.row(i)) / h;
      x_.row(i) = xn_.row(i);
    }
    r.iterations = it;
    r.converged = converged;
    r.residual = change / double(scale_);
    r.awake_particles = n_;
    r.contacts = contacts_.active_contacts();
    r.solver = built_;
    r.cg_iterations = cg_iterations_;
    return Status::Ok();
  }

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
  bool analyzed_ = false;  // A_'s pattern has been analysed by llt_
  int npinned_ = 0;
  double total_mass_ = 0;  // sum of the masses, for the momentum shift of partial CG solves
  /// The solver whose system is built (Auto: none yet).
  ShapeMatchingSolver built_ = ShapeMatchingSolver::Auto;
  detail::MatrixFreeSystem<Dim> system_;
  detail::ColumnwiseCG<Dim> cg_;
  Eigen::MatrixXd column_rhs_, column_x_;  // one column of A^-1 through the CG (contact solves)
  int cg_iterations_ = 0;                  // CG iterations of the step in progress
  /// Contact solves with CG: relative residual and iteration cap (their
  /// columns enter the contact forces, so they are solved to rounding).
  static constexpr double kContactSolveTolerance = 1e-11;
  static constexpr int kContactSolveIterations = 5000;
};

}  // namespace deform
