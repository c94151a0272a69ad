// ShapeMatching's model build (compute()): the options check, particles,
// clusters and their rest shapes (centroids; Aqq for Linear and Quadratic,
// Mueller et al. 2005, Sec. 4.2-4.3), islands, the lattice path.
//
// Part of deform/shape_matching.hpp, which includes it after declaring the class;
// not a standalone header.
#pragma once

#ifndef DEFORM_SHAPE_MATCHING_HPP_DECLARED
#error "include <deform/shape_matching.hpp>, not detail/shape_matching/build.hpp"
#endif

namespace deform {

template <class Scalar, int Dim>
Status ShapeMatching<Scalar, Dim>::validate_options(const ShapeMatchingOptions& o, int n_clusters) const {
  auto check_k = [&](double k, const std::string& what) -> Status {
    if (!std::isfinite(k) || k < 0 || !std::isfinite(static_cast<Scalar>(k)))
      return Status::invalid_input(what + " must be finite in Scalar and >= 0");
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
    if (!std::isfinite(g) || !std::isfinite(static_cast<Scalar>(g)))
      return Status::invalid_input("gravity must be finite in Scalar");
  if (!(o.damping >= 0) || !std::isfinite(o.damping)) return Status::invalid_input("damping must be finite and >= 0");
  if (!(o.friction >= 0) || !std::isfinite(o.friction))
    return Status::invalid_input("friction (a Coulomb coefficient) must be finite and >= 0");
  if (!std::isfinite(o.ground_height) || !std::isfinite(static_cast<Scalar>(o.ground_height)))
    return Status::invalid_input("ground_height must be finite in Scalar");
  for (size_t p = 0; p < o.planes.size(); ++p) {
    Vec unit_n;
    Scalar unit_d;
    if (!unit_plane(o.planes[p].normal, o.planes[p].offset, unit_n, unit_d))
      return Status::invalid_input("plane " + std::to_string(p) +
                                   " has a zero or non-finite normal, or an offset that is not finite in Scalar "
                                   "once the normal is unit");
  }
  if (o.max_iterations < 1) return Status::invalid_input("max_iterations must be >= 1");
  if (o.cg_iterations < 1) return Status::invalid_input("cg_iterations must be >= 1");
  if (!(o.tolerance >= 0)) return Status::invalid_input("tolerance must be >= 0");
  if (o.acceleration == ShapeMatchingAcceleration::Chebyshev && !(o.chebyshev_rho > 0 && o.chebyshev_rho < 1))
    return Status::invalid_input("chebyshev_rho must be in (0, 1)");
  if (o.chebyshev_delay < 1) return Status::invalid_input("chebyshev_delay must be >= 1");
  if (o.anderson_window < 1 || o.anderson_window > 16) return Status::invalid_input("anderson_window must be in [1, 16]");
  if (o.plasticity && o.mode == ShapeMatchingMode::Quadratic)
    return Status::invalid_input("plasticity is supported in the Rigid and Linear modes only");
  if (o.plasticity && !(o.plastic_yield >= 0 && o.plastic_creep >= 0 && o.plastic_max >= 0))
    return Status::invalid_input("plastic_yield, plastic_creep and plastic_max must be >= 0");
  if (o.sleep_steps < 1 || !(o.sleep_velocity >= 0)) return Status::invalid_input("sleep_steps must be >= 1, sleep_velocity >= 0");
  if (o.integrator == ShapeMatchingIntegrator::Implicit && !implicit_available()) return implicit_unavailable();
  return Status::Ok();
}

template <class Scalar, int Dim>
Status ShapeMatching<Scalar, Dim>::compute_impl(const Eigen::MatrixXd& X0, const Eigen::VectorXd& masses,
                                                const std::vector<std::vector<int>>& clusters,
                                                const ShapeMatchingOptions& options) {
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
      return Status::invalid_input("mass of particle " + std::to_string(i) + " is " + detail::format_number(m) +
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
    for (int j = t.offset_[c]; j < t.offset_[c + 1]; ++j) {
      const int i = t.member_[j];
      t.q_[j] = t.x0_.row(i).transpose() - cm;
      Aqq += t.w_[i] * t.q_[j] * t.q_[j].transpose();
    }
    t.Aqq_[c] = Aqq;
    t.linear_ok_[c] = detail::invert_moment(Aqq, t.Aqq_inv_[c]);
    if (!t.linear_ok_[c]) t.Aqq_inv_[c].setZero();
  }
  if (options.mode == ShapeMatchingMode::Quadratic) t.build_quadratic_rest();
  t.R_.assign(static_cast<size_t>(C), Mat::Identity());
  t.Sp_.assign(static_cast<size_t>(C), Mat::Identity());
  t.R_saved_.resize(C);
  t.Sp_saved_.resize(C);
  t.Apq_.resize(C);
  t.G_.resize(C);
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

template <class Scalar, int Dim>
void ShapeMatching<Scalar, Dim>::build_quadratic_rest() {
  const int C = num_clusters();
  // built aside and swapped in, so that a failed allocation leaves the model as it was
  std::vector<QVec> qq(member_.size());
  std::vector<QQMat> inv(static_cast<size_t>(C));
  std::vector<char> ok(static_cast<size_t>(C), 0);
  std::vector<QMat> goals(static_cast<size_t>(C));
  for (int c = 0; c < C; ++c) {
    QVec qmean = QVec::Zero();
    for (int j = offset_[c]; j < offset_[c + 1]; ++j)
      qmean += w_[member_[j]] * (qq[j] = detail::quadratic_lift<Scalar, Dim>(q_[j]));
    // Centre the quadratic terms too, so that sum_i w_i q~_i = 0 and the
    // goals stay force-free (momentum conserving) with t_c = xcm_c.
    qmean /= W_[c];
    QQMat Aqq2 = QQMat::Zero();
    for (int j = offset_[c]; j < offset_[c + 1]; ++j) {
      qq[j] -= qmean;
      Aqq2 += w_[member_[j]] * qq[j] * qq[j].transpose();
    }
    ok[c] = detail::invert_moment(Aqq2, inv[c]);
    if (!ok[c]) inv[c].setZero();
  }
  qq_.swap(qq), Aqq_quad_inv_.swap(inv), quad_ok_.swap(ok), GQ_.swap(goals);
}

template <class Scalar, int Dim>
Status ShapeMatching<Scalar, Dim>::compute_lattice_impl(const Eigen::MatrixXd& X0, const Eigen::VectorXd& masses,
                                                        double spacing, int half_width,
                                                        const ShapeMatchingOptions& options) {
  std::vector<std::vector<int>> clusters;
  if (Status s = lattice_clusters(X0, spacing, half_width, clusters); !s.ok()) return s;
  if (Status s = compute_impl(X0, masses, clusters, options); !s.ok()) return s;
  // the cells lattice_clusters() used: from the caller's positions, not the Scalar copy
  std::vector<std::array<std::int64_t, 3>> cell;
  detail::lattice_cells(X0, spacing, cell);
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
}

}  // namespace deform
