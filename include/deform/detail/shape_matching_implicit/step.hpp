// ShapeMatchingImplicit's time step: local/global iterations that minimise
// the step's incremental potential (Bouaziz et al. 2014, Sec. 4), with the
// contact forces inside the global step and an optional acceleration.
//
// Part of deform/shape_matching_implicit.hpp, which includes it after
// declaring the class; not a standalone header.
#pragma once

#ifndef DEFORM_SHAPE_MATCHING_IMPLICIT_HPP_DECLARED
#error "include <deform/shape_matching_implicit.hpp>, not detail/shape_matching_implicit/step.hpp"
#endif

namespace deform {

/// Moves X_ by the translation that minimises the step's quadratic along
/// it: t = sum_i r_i / sum_i (m_i / dt^2), r the CG residual. A translation
/// leaves the cluster terms alone (K 1 = 0), so this is exact line search
/// along the rigid shift, and after it sum_i m_i x_i = dt^2 sum_i b_i: the
/// partial solve conserves momentum like the exact one (no pins).
template <class Scalar, int Dim>
void ShapeMatchingImplicit<Scalar, Dim>::translate_to_momentum() {
  const double* r = cg_.residual();
  const double inv_h2 = 1.0 / (factor_dt_ * factor_dt_);
  for (int d = 0; d < Dim; ++d) {
    const double* rd = r + std::size_t(d) * n_;
    const double t = detail::ordered_sum(n_, threads_, partial_.data(), [&](int i) { return rd[i]; }) / (inv_h2 * total_mass_);
    detail::parallel_for(n_, threads_, [&](int i) { X_(i, d) += t; });
  }
}

/// X = A^-1 B to the precision of the contact solves: exact (Direct) or CG
/// from X's values to kContactSolveTolerance (or its cap: a CG iterate
/// short of it is still the better point).
template <class Scalar, int Dim>
Status ShapeMatchingImplicit<Scalar, Dim>::solve_exact(const double* b, double* x) {
  if (built_ == ShapeMatchingSolver::Direct) return llt_.solve(b, x, Dim);
  cg_iterations_ += cg_.solve(system_, b, x, kContactSolveIterations, kContactSolveTolerance).iterations;
  return Status::Ok();
}

/// The local step at the iterate xn_ (each cluster's rotation), then the
/// global step's right-hand side from it: B = M x~ / dt^2 + sum_c k_c w_i
/// G_c q_i, less the pins' coupling where the factor eliminated them; in the
/// coordinates shifted by z.
template <class Scalar, int Dim>
void ShapeMatchingImplicit<Scalar, Dim>::local_step(double dt, const Shift& z) {
  const double inv_h2 = 1.0 / (dt * dt);
  const bool quad = opt_.mode == ShapeMatchingMode::Quadratic;
  fit_clusters(xn_, num_clusters(), dt);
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
  } else {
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
  }
  if (built_ == ShapeMatchingSolver::Direct && npinned_ > 0) {  // eliminated pins (the matrix-free product couples them itself)
    for (int j = 0; j < n_; ++j) {
      if (!pinned_[j]) continue;
      for (int p = K_.outerIndexPtr()[j]; p < K_.outerIndexPtr()[j + 1]; ++p) {
        const int i = K_.innerIndexPtr()[p];
        if (pinned_[i]) continue;
        for (int d = 0; d < Dim; ++d) B_(i, d) -= K_.valuePtr()[p] * (double(pin_target_[j](d)) - z(d));
      }
    }
  }
}

/// y = A x on the free rows and 0 on the pinned ones, as the global step's
/// right-hand side B_ sees it: Direct leaves the pinned columns out (B_
/// holds their coupling), the matrix-free operator couples them itself.
/// x, y: #P by Dim, column-major.
template <class Scalar, int Dim>
void ShapeMatchingImplicit<Scalar, Dim>::apply_system(const double* x, double* y) {
  if (built_ == ShapeMatchingSolver::ConjugateGradient) {
    system_.apply(x, y);
    return;
  }
  const double inv_h2 = 1.0 / (factor_dt_ * factor_dt_);
  detail::parallel_for(n_, threads_, [&](int i) {
    for (int d = 0; d < Dim; ++d) {
      const std::size_t o = std::size_t(d) * n_;
      double yi = 0;
      if (!pinned_[i]) {
        yi = inv_h2 * double(mass_[i]) * x[o + i];
        for (int p = K_.outerIndexPtr()[i]; p < K_.outerIndexPtr()[i + 1]; ++p) {  // K is symmetric: column i is row i
          const int j = K_.innerIndexPtr()[p];
          if (!pinned_[j]) yi += K_.valuePtr()[p] * x[o + j];
        }
      }
      y[o + i] = yi;
    }
  });
}

/// Anderson's per-step state: the history sized once, the prediction x~ in
/// the shifted coordinates and A x~ (the energy's linear term needs it).
template <class Scalar, int Dim>
void ShapeMatchingImplicit<Scalar, Dim>::prepare_anderson(const Shift& z) {
  const Eigen::Index size = Eigen::Index(n_) * Dim;
  if (anderson_.size() != size || anderson_.window() != opt_.anderson_window) anderson_.init(size, opt_.anderson_window);
  anderson_.set_threads(threads_);
  anderson_.reset();
  predicted_.resize(n_, Dim), predicted_product_.resize(n_, Dim), iterate_.resize(n_, Dim);
  if (built_ == ShapeMatchingSolver::Direct) displacement_.resize(n_, Dim), displacement_product_.resize(n_, Dim);
  for (int i = 0; i < n_; ++i)
    for (int d = 0; d < Dim; ++d) predicted_(i, d) = double(xp_(i, d)) - z(d);
  apply_system(predicted_.data(), predicted_product_.data());
}

/// The step's incremental potential at the iterate xn_ with the rotations
/// of its local step (B_ from local_step()), less a constant of the step.
/// The global step's quadratic E = x^T A x / 2 - B^T x, written about x~
/// with d = x - x~ (0 on the pins) so that nothing of the size of |x|^2
/// cancels: E = d^T A d / 2 - d^T (B - A x~) - B^T x~. Of B^T x~ only the
/// cluster part B - M x~ / dt^2 changes with the rotations; the rest is the
/// constant left out.
template <class Scalar, int Dim>
double ShapeMatchingImplicit<Scalar, Dim>::iterate_energy(const Shift& z) {
  // A d: under CG from the product its start took at the iterate, A x - A x~;
  // under Direct one product with d
  const bool cg = built_ == ShapeMatchingSolver::ConjugateGradient;
  auto offset = [&](int i, int d) { return pinned_[i] ? 0.0 : double(xn_(i, d)) - z(d) - predicted_(i, d); };
  if (!cg) {
    for (int i = 0; i < n_; ++i)
      for (int d = 0; d < Dim; ++d) displacement_(i, d) = offset(i, d);
    apply_system(displacement_.data(), displacement_product_.data());
  }
  const double* Ax = cg_.start_product();
  const double inv_h2 = 1.0 / (factor_dt_ * factor_dt_);
  double e = 0;  // in fixed chunks: the same bits (and decisions) for every thread count
  for (int d = 0; d < Dim; ++d)
    e += detail::ordered_sum(n_, threads_, partial_.data(), [&](int i) {
      if (pinned_[i]) return 0.0;
      const double dx = offset(i, d), b = B_(i, d), p = predicted_(i, d), Ap = predicted_product_(i, d);
      const double Ad = cg ? Ax[std::size_t(d) * n_ + i] - Ap : displacement_product_(i, d);
      return dx * (0.5 * Ad - (b - Ap)) - (b - inv_h2 * double(mass_[i]) * p) * p;
    });
  return e;
}

/// CG's start at the iterate xn_ for the right-hand side B_: the product
/// A x that the energy check reads too.
template <class Scalar, int Dim>
void ShapeMatchingImplicit<Scalar, Dim>::start_cg(const Shift& z) {
  detail::parallel_for(n_, threads_, [&](int i) {
    for (int d = 0; d < Dim; ++d) X_(i, d) = double(xn_(i, d)) - z(d);
  });
  cg_.start(system_, B_.data(), X_.data(), 0.0);
}

/// Minimises 1/(2 dt^2) |x - x~|_M^2 + sum_c k_c/2 sum_i w_i |(x_i - xcm_c) -
/// R_c q_i|^2 by local (rotations) / global (one prefactored solve) steps
/// (Bouaziz et al. 2014, Sec. 4). Each global step is the exact minimiser
/// over the contact half-spaces (detail/shape_matching_implicit/contact.hpp), so the
/// iteration converges to the constrained minimiser of the step.
template <class Scalar, int Dim>
Status ShapeMatchingImplicit<Scalar, Dim>::step_implicit(double dt, ShapeMatchingStepResult& r) {
  Status s = ensure_factor(dt);
  if (!s.ok()) return s;
  const Scalar h = static_cast<Scalar>(dt);
  const Scalar keep = static_cast<Scalar>(std::max(0.0, 1.0 - opt_.damping * dt));
  detail::parallel_for(n_, threads_, [&](int i) {
    xp_.row(i) = pinned_[i] ? pin_target_[i].transpose()
                            : Vec((x_.row(i) + h * (keep * v_.row(i))).transpose() + (h * h) * gravity_).transpose();
  });
  xn_ = xp_;  // the iterate starts at the prediction (no allocation: same size)
  // The global step solves for positions less a point of the body: its
  // residual grows with |x|, and the rows of K sum to 0, so only the mass
  // and pin terms see the shift (a body at rest 1e7 away drifted 1e-6).
  Shift z = Shift::Zero();
  if (n_ > 0) z = x_.row(0).transpose().template cast<double>();
  const bool cheb = opt_.acceleration == ShapeMatchingAcceleration::Chebyshev;
  if (cheb) {
    if (yprev_.rows() != n_) yprev_.resize(n_, Dim);
    yprev_ = xn_;
  }
  const double rho2 = opt_.chebyshev_rho * opt_.chebyshev_rho;
  double omega = 1.0;
  const double tol = opt_.tolerance * double(scale_);
  if (contact_planes_version_ != planes_version_) {  // set_options() changed the planes
    contacts_.forget_contacts();
    contact_planes_version_ = planes_version_;
  }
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
  // columns of A^-1 for the contact forces, always the whole batch (the
  // columns past k are zero): one block shape with the factor, and Dim
  // columns through CG from 0
  auto solve_columns = [&](const double* e, double* c, int) {
    if (direct) return llt_.solve_block(e, c, contacts_.batch());
    std::fill(c, c + std::size_t(n_) * Dim, 0.0);
    cg_iterations_ += cg_.solve(system_, e, c, kContactSolveIterations, kContactSolveTolerance).iterations;
    return Status::Ok();
  };
  auto solve_all = [&](const double* b, double* x) { return solve_exact(b, x); };
  // Anderson (Peng et al. 2018, Alg. 2) needs a potential: Rigid goals, no
  // plastic flow, no contact force (friction has none; a pushing contact
  // turns it off for the rest of the step).
  const bool anderson = opt_.acceleration == ShapeMatchingAcceleration::Anderson &&
                        opt_.mode == ShapeMatchingMode::Rigid && !opt_.plasticity;
  if (anderson) prepare_anderson(z);
  bool extrapolated = false;  // xn_ is Anderson's extrapolation, its energy not yet checked
  bool pushing = false;       // a contact has pushed in this step
  double accepted_energy = 0;
  int rejected = 0;
  int it = 0;
  double change = 0;
  bool converged = false;
  // Replaces an extrapolation whose potential rose by the plain iterate.
  auto check_extrapolation = [&] {
    const double e = iterate_energy(z);
    if (!extrapolated || e <= accepted_energy) return accepted_energy = e, false;
    ++rejected;
    const double* g = anderson_.last_image();
    for (int i = 0; i < n_; ++i)
      for (int d = 0; d < Dim; ++d) xn_(i, d) = static_cast<Scalar>(g[std::size_t(d) * n_ + i] + z(d));
    return true;
  };
  // the local step at xn_, and CG's start there (its product serves the energy check)
  auto local = [&] {
    local_step(dt, z);
    if (!direct) start_cg(z);
  };
  while (it < opt_.max_iterations) {
    ++it;
    local();
    if (anderson && !pushing) {
      if (check_extrapolation()) local(), accepted_energy = iterate_energy(z);
      extrapolated = false;
    }
    // global: A x = B
    if (direct) {
      s = llt_.solve(B_.data(), X_.data(), Dim);
      if (!s.ok()) return s;
    } else {  // a partial solve from the iterate: the global step's energy only falls
      cg_iterations_ += cg_.iterate(system_, X_.data(), opt_.cg_iterations).iterations;
      if (npinned_ == 0) translate_to_momentum();
    }
    using Unconstrained = typename detail::ImplicitContacts<Dim>::Unconstrained;
    s = contacts_.enforce(half_spaces_, pinned_.data(), anchor_.data(), opt_.friction, touch,
                          direct ? Unconstrained::Exact : Unconstrained::Approximate, B_.data(), X_.data(), solve_columns, solve_all);
    if (!s.ok()) return s;
    pushing = pushing || contacts_.active_contacts() > 0;
    if (anderson && !pushing) {
      change = detail::max_over(n_, threads_, partial_.data(), [&](int i) {
        double c = 0;
        for (int d = 0; d < Dim; ++d) {
          iterate_(i, d) = double(xn_(i, d)) - z(d);
          c = std::max(c, std::abs(X_(i, d) - iterate_(i, d)));
        }
        return c;
      });
      if (!std::isfinite(change)) return Status::numerical_issue("implicit step produced a non-finite position; state kept");
      // converged: the plain iterate, whose potential is already below the
      // checked one; else Anderson's mix of the last images
      if (change <= tol) std::copy(X_.data(), X_.data() + X_.size(), iterate_.data());
      else extrapolated = anderson_.step(X_.data(), iterate_.data());
      const bool project = extrapolated && half_spaces_.count() > 0;  // an extrapolation may cross a plane
      detail::parallel_for(n_, threads_, [&](int i) {
        for (int d = 0; d < Dim; ++d) xn_(i, d) = static_cast<Scalar>(iterate_(i, d) + z(d));
        if (project && !pinned_[i]) project_contacts(i, x_, xn_);
      });
      if (change <= tol) {
        converged = true;
        break;
      }
      continue;
    }
    extrapolated = false;
    if (cheb && it > opt_.chebyshev_delay) {
      omega = it == opt_.chebyshev_delay + 1 ? 2.0 / (2.0 - rho2) : 4.0 / (4.0 - rho2 * omega);
    }
    change = detail::max_over(n_, threads_, partial_.data(), [&](int i) {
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
      return double((xn_.row(i).transpose() - old).cwiseAbs().maxCoeff());
    });
    if (!std::isfinite(change)) return Status::numerical_issue("implicit step produced a non-finite position; state kept");
    if (change <= tol) {
      converged = true;
      break;
    }
  }
  // The cap ended the loop on an extrapolation: checked like every other
  // one, so that a step's potential falls with max_iterations too.
  if (extrapolated) {
    local();
    check_extrapolation();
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
  r.rejected_accelerations = rejected;
  return Status::Ok();
}

}  // namespace deform
