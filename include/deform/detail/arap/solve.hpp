// ArapSolver's solve(): the local-global iteration with its accelerations and
// stop rules, the global step, and the follower components.
//
// Part of deform/arap.hpp, which includes it after declaring ArapSolver;
// not a standalone header.
#pragma once

#ifndef DEFORM_ARAP_HPP_DECLARED
#error "include <deform/arap.hpp>, not detail/arap/solve.hpp"
#endif

namespace deform {

template <class Scalar, int Dim>
Status ArapSolver<Scalar, Dim>::global_step() {
  Model& m = *model_;
  if constexpr (std::is_same_v<Scalar, double>) {
    return m.llt.solve_interleaved(m.B.data(), m.g.data(), Dim);
  } else {
    const Status s = m.llt.solve_interleaved(m.B.data(), m.X.data(), Dim);
    if (s.ok()) std::copy(m.X.begin(), m.X.end(), m.g.begin());
    return s;
  }
}

template <class Scalar, int Dim>
Status ArapSolver<Scalar, Dim>::run(const detail::DenseReader& P, const detail::DenseWriter& U, ArapResult& res) {
  using std::to_string;
  if (!ready_) return Status::not_initialized("ARAP: solve() before a successful compute()");
  Model& m = *model_;
  const Eigen::Index nh = static_cast<Eigen::Index>(m.handles.size());
  if (P.rows() != nh || P.cols() != Dim)
    return Status::invalid_input("ARAP: handle_positions must be " + to_string(nh) + " by " + to_string(Dim) + ", got " +
                                 to_string(P.rows()) + " by " + to_string(P.cols()));
  if (U.rows() != m.n_input || U.cols() != Dim)
    return Status::invalid_input("ARAP: U must be " + to_string(m.n_input) + " by " + to_string(Dim) + ", got " +
                                 to_string(U.rows()) + " by " + to_string(U.cols()));
  for (Eigen::Index h = 0; h < nh; ++h)
    for (int d = 0; d < Dim; ++d)
      if (!std::isfinite(P.at(h, d)))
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
  // U's handle rows are read only by FromGuess; otherwise they may hold anything.
  const bool guess_reads_handles = m.opts.initial_rotations == ArapInitialRotations::FromGuess;
  auto read_row = [&](int i) { return guess_reads_handles || m.handle_of[m.act2glob[i]] < 0; };
  for (int i = 0; i < n; ++i)
    for (int d = 0; d < Dim && read_row(i); ++d)
      if (!std::isfinite(U.at(m.act2glob[i], d)))
        return Status::invalid_input("ARAP: initial guess U(" + to_string(m.act2glob[i]) + ", " + to_string(d) +
                                     ") is not finite");
  for (Eigen::Index h = 0; h < nh; ++h)
    if (m.handle_act[h] >= 0) {
      ++n_fixed;
      for (int d = 0; d < Dim; ++d) origin[d] += P.at(h, d);
    }
  for (int i = 0; i < n; ++i)
    if (!m.free[i] && m.handle_of[m.act2glob[i]] < 0) {
      ++n_fixed;
      for (int d = 0; d < Dim; ++d) origin[d] += U.at(m.act2glob[i], d);
    }
  for (int d = 0; d < Dim && n_fixed > 0; ++d) origin[d] /= n_fixed;
  for (int d = 0; d < Dim; ++d)
    if (!std::isfinite(origin[d]))
      return Status::invalid_input("ARAP: handle_positions are too large: the centroid of the fixed rows "
                                   "(handle targets, the ROI's boundary) overflows");
  // Initial guess from U; handles at their targets. The other fixed rows
  // (the ROI's boundary) stay where U has them.
  auto internal = [&](double u, int d) { return static_cast<Scalar>(u - origin[d]); };
  for (int i = 0; i < n; ++i)
    for (int d = 0; d < Dim && read_row(i); ++d) {
      m.x[i * Dim + d] = internal(U.at(m.act2glob[i], d), d);
      if (!std::isfinite(static_cast<double>(m.x[i * Dim + d])))  // a float Scalar's range
        return Status::invalid_input("ARAP: initial guess U(" + to_string(m.act2glob[i]) + ", " + to_string(d) +
                                     ") is out of range");
    }
  for (Eigen::Index h = 0; h < nh; ++h)
    if (m.handle_act[h] >= 0)
      for (int d = 0; d < Dim; ++d) m.x[m.handle_act[h] * Dim + d] = internal(P.at(h, d), d);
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
        const Scalar u = internal(U.at(m.handles[h], d), d);
        finite = finite && std::isfinite(static_cast<double>(u));
        guess_start = guess_start || u != m.x[a * Dim + d];
        m.g[a * Dim + d] = u;
      }
    }
    guess_start = guess_start && finite;
  }
  if (Status s = iterate(guess_start, res); !s.ok()) return s;
  // Commit.
  for (int i = 0; i < n; ++i)
    if (m.free[i])
      for (int d = 0; d < Dim; ++d)
        U.set(m.act2glob[i], d, static_cast<double>(m.x[i * Dim + d]) + origin[d]);
  for (Eigen::Index h = 0; h < nh; ++h)
    for (int d = 0; d < Dim; ++d) U.set(m.handles[h], d, P.at(h, d));
  move_followers(U);
  return Status::Ok();
}

template <class Scalar, int Dim>
Status ArapSolver<Scalar, Dim>::iterate(bool guess_start, ArapResult& res) {
  Model& m = *model_;
  const auto& op = m.op;
  const int n = op.n;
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

  // Warm starts begin from the identity so that a solve's result depends
  // on its inputs only, not on earlier solves.
  m.warm.reset(static_cast<std::size_t>(op.n_cells));
  switch (m.opts.acceleration) {
    case ArapAcceleration::Anderson:
      return iterate_with(m.aa, guess_start, res);
    case ArapAcceleration::Lbfgs:
      return iterate_with(m.lbfgs, guess_start, res);
    case ArapAcceleration::Nesterov:
      return iterate_with(m.nesterov, guess_start, res);
    case ArapAcceleration::None:
      break;
  }
  detail::PlainStep<Scalar> plain;
  return iterate_with(plain, guess_start, res);
}

template <class Scalar, int Dim>
template <class Accelerator>
double ArapSolver<Scalar, Dim>::accelerated_step(Accelerator& acc, double E, ArapResult& res) {
  Model& m = *model_;
  detail::ArapTrial<Scalar> trial;
  if (acc.propose(m.x, m.g, E, trial)) {
    do {
      const double En = local_step(trial.point, trial.gradient, trial.solved && m.energy_from_solve);
      if (!trial.guarded || En <= trial.accept_below) {
        acc.accept(m.x);
        return En;
      }
    } while (acc.retry(m.x, trial));
  }
  // The safeguard: the plain step G(x) never raises E.
  ++res.rejected_accelerations;
  acc.reject(m.x, m.g);
  return local_step(m.x.data());
}

template <class Scalar, int Dim>
template <class Accelerator>
Status ArapSolver<Scalar, Dim>::iterate_with(Accelerator& acc, bool guess_start, ArapResult& res) {
  Model& m = *model_;
  const auto& op = m.op;
  const int n = op.n;
  acc.start();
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
  if (guess_start) {  // the first local step at the guess with U's handle rows
    std::copy(m.x.begin(), m.x.end(), m.x0.begin());
    local_step(m.g.data());
  }
  const double floor = 1e-13 * std::abs(op.rest_energy) + std::numeric_limits<double>::min();
  const double max_move = m.opts.displacement_tolerance * m.diagonal;
  res.stop = n > 0 && m.opts.max_iterations > 0 ? ArapStop::IterationCap : ArapStop::NothingToSolve;
  for (int it = 0; it < m.opts.max_iterations && n > 0; ++it) {
    Status s = global_step();
    if (!s.ok()) return s;
    const bool first_from_guess = guess_start && it == 0;
    double En;
    // The plain step G(x) = g moves the free vertices this far; when that is
    // small enough it is taken, whatever the acceleration, and ends the solve.
    const double moved = first_from_guess ? std::numeric_limits<double>::infinity() : plain_step_length();
    if (!first_from_guess) res.displacement = m.diagonal > 0 ? moved / m.diagonal : 0.0;
    const bool small_step = max_move > 0 && moved <= max_move;
    const bool accelerated = !small_step && !first_from_guess;
    if (accelerated) {
      En = accelerated_step(acc, E, res);
    } else {
      m.x.swap(m.g);  // g is rewritten by the next global step
      En = local_step(m.x.data(), nullptr, m.energy_from_solve);
      if (first_from_guess && !(En <= E)) {  // the guess's rotations did worse: redo from the targets'
        std::copy(m.x0.begin(), m.x0.end(), m.x.begin());
        local_step(m.x.data());
        s = global_step();
        if (!s.ok()) return s;
        std::copy(m.g.begin(), m.g.end(), m.x.begin());
        En = local_step(m.x.data());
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
      if (accelerated && acc.restart_if_momentum()) continue;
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
  return Status::Ok();
}

template <class Scalar, int Dim>
double ArapSolver<Scalar, Dim>::plain_step_length() const {
  const Model& m = *model_;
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

template <class Scalar, int Dim>
void ArapSolver<Scalar, Dim>::move_followers(const detail::DenseWriter& U) {
  auto& fl = model_->followers;
  const auto solved = [&U](int i, int d) { return U.at(i, d); };
  using VecD = Eigen::Matrix<double, Dim, 1>;
  for (int f = 0; f < fl.count(); ++f) {
    if (!fl.moves[f]) continue;
    typename detail::ArapFollowers<Dim>::MatD M;
    VecD b_cg;
    fl.cross_covariance(f, model_->V_in.data(), solved, M, b_cg);
    fl.rotation[f] = detail::closest_rotation_double<Dim>(M, RotationMethod::Fast);  // Umeyama eq. (39), s = 1
    fl.translation[f] = b_cg - fl.rotation[f] * fl.rest_centroid[f];                 // eq. (40)
  }
  for (int f = 0; f < fl.count(); ++f) {
    if (!fl.moves[f]) continue;
    for (int k = fl.vertex_start[f]; k < fl.vertex_start[f + 1]; ++k) {
      const int v = fl.vertices[k];
      const VecD u = fl.rotation[f] * Eigen::Map<const VecD>(&model_->V_in[std::size_t(v) * Dim]) + fl.translation[f];
      for (int d = 0; d < Dim; ++d) U.set(v, d, u[d]);
    }
  }
}

}  // namespace deform
