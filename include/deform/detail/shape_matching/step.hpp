// ShapeMatching's explicit step (Mueller et al. 2005, Eq. 3-4): predict, fit,
// pull towards the goals, contacts, velocities; and the checks before a step commits.
//
// Part of deform/shape_matching.hpp, which includes it after declaring the class;
// not a standalone header.
#pragma once

#ifndef DEFORM_SHAPE_MATCHING_HPP_DECLARED
#error "include <deform/shape_matching.hpp>, not detail/shape_matching/step.hpp"
#endif

namespace deform {

template <class Scalar, int Dim>
bool ShapeMatching<Scalar, Dim>::unit_plane(const std::array<double, 3>& n, double d, Vec& unit_n, Scalar& unit_d) {
  double big = 0;
  for (int k = 0; k < Dim; ++k) big = std::max(big, std::abs(n[k]));
  if (!(big > 0) || !std::isfinite(big) || !std::isfinite(d)) return false;
  double sum = 0;
  for (int k = 0; k < Dim; ++k) sum += (n[k] / big) * (n[k] / big);
  const double len = big * std::sqrt(sum);
  for (int k = 0; k < Dim; ++k) unit_n(k) = static_cast<Scalar>(n[k] / len);
  unit_d = static_cast<Scalar>(d / len);
  return std::isfinite(len) && len > 0 && unit_n.allFinite() && std::isfinite(unit_d);
}

template <class Scalar, int Dim>
void ShapeMatching<Scalar, Dim>::setup_planes() {
  const std::vector<Vec> old_n = plane_n_;
  const std::vector<Scalar> old_d = plane_d_;
  plane_n_.clear();
  plane_d_.clear();
  auto add = [&](const std::array<double, 3>& n, double d) {
    Vec un;
    Scalar ud;
    if (!unit_plane(n, d, un, ud)) return;  // validate_options() rejected it
    plane_n_.push_back(un);
    plane_d_.push_back(ud);
  };
  if (opt_.ground) add({{0.0, 1.0, 0.0}}, opt_.ground_height);
  for (const auto& p : opt_.planes) add(p.normal, p.offset);
  if (plane_n_ != old_n || plane_d_ != old_d) ++planes_version_;
  for (int k = 0; k < Dim; ++k) gravity_(k) = static_cast<Scalar>(opt_.gravity[k]);
}

template <class Scalar, int Dim>
void ShapeMatching<Scalar, Dim>::project_contacts(int i, const PointMatrix& x_old, PointMatrix& y) const {
  for (size_t p = 0; p < plane_n_.size(); ++p) {
    const Vec n = plane_n_[p];
    Vec xi = y.row(i).transpose();
    const Scalar depth = plane_d_[p] - n.dot(xi);
    if (depth > Scalar(0)) {
      xi += depth * n;
      if (opt_.friction > 0) {
        // Coulomb friction at the position level (Macklin et al. 2014, Eq. 24):
        // the normal correction `depth` bounds the tangential one by mu depth;
        // within it the particle sticks.
        const Vec d = xi - x_old.row(i).transpose();
        const Vec tang = d - n.dot(d) * n;
        const Scalar slip = tang.norm(), limit = Scalar(opt_.friction) * depth;
        xi -= slip <= limit ? tang : Vec(tang * (limit / slip));
      }
      y.row(i) = xi.transpose();
    }
  }
}

template <class Scalar, int Dim>
int ShapeMatching<Scalar, Dim>::first_non_finite(Scalar inv_h) const {
  for (int i = 0; i < n_; ++i)
    if (!xn_.row(i).allFinite() || !((xn_.row(i) - x_.row(i)) * inv_h).allFinite()) return i;
  return -1;
}

template <class Scalar, int Dim>
Status ShapeMatching<Scalar, Dim>::step_impl(double dt, ShapeMatchingStepResult& r) {
  if (!initialized_) return Status::not_initialized("ShapeMatching: step before a successful compute");
  if (!(dt > 0) || !std::isfinite(dt)) return Status::invalid_input("dt must be positive and finite, got " + detail::format_number(dt));
  // dt^2 and 1/dt^2 must stay finite and non-zero (velocities are dx/dt)
  if (!(dt * dt > 0) || !std::isfinite(1.0 / (dt * dt)))
    return Status::invalid_input("dt is too small (dt^2 underflows), got " + detail::format_number(dt));
  if (!std::isfinite(dt * dt)) return Status::invalid_input("dt is too large (dt^2 overflows), got " + detail::format_number(dt));
  const Scalar h = static_cast<Scalar>(dt);  // the same checks in a float Scalar
  if (!(h * h > Scalar(0)) || !std::isfinite(Scalar(1) / (h * h)) || !std::isfinite(h * h))
    return Status::invalid_input("dt is out of Scalar's range (dt^2 or 1/dt^2 is not finite), got " + detail::format_number(dt));
  if (opt_.integrator == ShapeMatchingIntegrator::Implicit) return step_implicit(dt, r);
  return step_explicit(dt, r);
}

template <class Scalar, int Dim>
Status ShapeMatching<Scalar, Dim>::step_explicit(double dt, ShapeMatchingStepResult& r) {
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
  const PointMatrix& y = opt_.explicit_goals == ShapeMatchingExplicitGoals::Current ? x_ : xp_;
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

}  // namespace deform
