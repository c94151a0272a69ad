// Shape matching: explicit cost per particle, implicit scaling, accuracy vs
// cost, stability map, implicit contact, energy vs dt, cantilever
// consistency. CSVs in --out;
// charts by bench/plot_shape_matching.py.
#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include "bench_common.hpp"
#include "deform/clusters.hpp"
#include "deform/procrustes.hpp"
#include "deform/shape_matching_implicit.hpp"

using SM = deform::ShapeMatchingImplicit<double, 3>;
using deform::ShapeMatchingIntegrator;
using deform::ShapeMatchingOptions;
using Clusters = std::vector<std::vector<int>>;

namespace {

struct Body {
  Eigen::MatrixXd X;
  Clusters clusters;
  double h;
};

Body lattice_body(int n_side_x, int n_side_y, int n_side_z, double h, int w, double lift = 0) {
  Body b;
  b.h = h;
  b.X = deform::lattice_points<3>(Eigen::Vector3i(n_side_x, n_side_y, n_side_z), h);
  b.X.col(1).array() += lift;
  deform::lattice_clusters(b.X, h, w, b.clusters);
  return b;
}

double alpha_for(double k, double dt) { return k * dt * dt / (1 + k * dt * dt); }

void init(SM& s, const Body& b, const ShapeMatchingOptions& o) {
  s.compute(b.X, Eigen::VectorXd::Ones(b.X.rows()), b.clusters, o);
  if (!s.info().ok()) {
    std::fprintf(stderr, "compute failed: %s\n", s.info().to_string().c_str());
    std::exit(1);
  }
}

Eigen::MatrixXd spin_velocities(const Eigen::MatrixXd& X, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> N(0, 1);
  const Eigen::Vector3d c = X.colwise().mean().transpose(), w(0.5, 3.0, -1.0);
  Eigen::MatrixXd V(X.rows(), 3);
  for (int i = 0; i < X.rows(); ++i)
    V.row(i) = (w.cross(Eigen::Vector3d(X.row(i).transpose() - c)) + 0.3 * Eigen::Vector3d(N(rng), N(rng), N(rng))).transpose();
  return V;
}

// ---------------------------------------------------------------------------
void explicit_cost(const bench::Args& a) {
  const int side = a.quick() ? 22 : 47;
  bench::Csv csv(a.out + "/sm_explicit_cost.csv",
                 "particles,half_width,cluster_size,us_per_particle_step,ratio_vs_w1,generic_us_per_particle_step,"
                 "predict_ns_per_particle,procrustes_us_per_cluster");
  std::printf("\n[explicit cost] %d^3 = %d particles, 1 thread\n", side, side * side * side);
  double t_w1 = 0;
  for (int w : a.quick() ? std::vector<int>{1, 2} : std::vector<int>{1, 2, 3}) {
    Body b = lattice_body(side, side, side, 0.01, w);
    ShapeMatchingOptions o;
    o.threads = 1;
    o.gravity = {{0, 0, 0}};
    o.stiffness = 0.5;
    SM s, g;  // s: lattice fast summation; g: generic cluster lists (same clusters)
    s.compute_lattice(b.X, Eigen::VectorXd::Ones(b.X.rows()), b.h, w, o);
    init(g, b, o);
    const Eigen::MatrixXd V0 = spin_velocities(b.X, 1) * 0.1;
    s.set_velocities(V0);
    g.set_velocities(V0);
    s.step(1e-3);
    g.step(1e-3);
    const int n = s.num_particles();
    const double t = bench::median_time(a.quick() ? 3 : 7, [&] { s.step(1e-3); });
    const double tg = bench::median_time(a.quick() ? 3 : 5, [&] { g.step(1e-3); });
    // baselines in the same run: a bare predict pass and the rotations alone
    Eigen::MatrixXd x = b.X, v = Eigen::MatrixXd::Ones(n, 3);
    const double tp = bench::median_time(7, [&] {
      x += 1e-3 * v;
      bench::do_not_optimize(x);
    });
    std::vector<Eigen::Matrix3d> M(b.clusters.size()), R(b.clusters.size(), Eigen::Matrix3d::Identity());
    for (size_t c = 0; c < M.size(); ++c) M[c] = s.rotation(static_cast<int>(c)) * 2.0 + 0.01 * Eigen::Matrix3d::Random();
    const double tr = bench::median_time(5, [&] {
      deform::closest_rotations<double, 3>(M.data(), R.data(), M.size());  // what the explicit step calls
      bench::do_not_optimize(R);
    });
    if (w == 1) t_w1 = t;
    size_t sz = 0;
    for (auto& c : b.clusters) sz = std::max(sz, c.size());
    const double us = 1e6 * t / n;
    std::printf("  w=%d (clusters up to %zu): fast summation %.3f us/particle/step (x%.2f vs w=1), generic %.3f "
                "(x%.2f of fast); predict pass %.1f ns/particle; rotations alone %.3f us/cluster\n",
                w, sz, us, t / t_w1, 1e6 * tg / n, tg / t, 1e9 * tp / n, 1e6 * tr / double(M.size()));
    csv.row(n, w, sz, us, t / t_w1, 1e6 * tg / n, 1e9 * tp / n, 1e6 * tr / double(M.size()));
  }
}

// ---------------------------------------------------------------------------
void implicit_scaling(const bench::Args& a) {
  // 1M (100^3) only in --full: the direct factor of a 125-neighbour 3D
  // stencil grows like n^(4/3) in fill and may not fit in memory.
  std::vector<int> sides = a.quick() ? std::vector<int>{10, 20} : std::vector<int>{10, 20, 30};
  if (a.full()) sides.push_back(40), sides.push_back(60), sides.push_back(100);
  bench::Csv csv(a.out + "/sm_implicit_scaling.csv",
                 "particles,prefactor_s,factor_nnz,us_per_iteration,iterations_to_tol,chebyshev_iterations_to_tol");
  std::printf("\n[implicit scaling] k = 1e5, dt = 1/60, tol 1e-6, w = 1, 1 thread\n");
  for (int side : sides) {
    Body b = lattice_body(side, side, side, 0.02, 1);
    ShapeMatchingOptions o;
    o.integrator = ShapeMatchingIntegrator::Implicit;
    o.stiffness = 1e5;
    o.gravity = {{0, 0, 0}};
    o.max_iterations = 1000;
    o.tolerance = 1e-6;
    o.threads = 1;
    SM s;
    s.compute_lattice(b.X, Eigen::VectorXd::Ones(b.X.rows()), b.h, 1, o);
    const auto t0 = bench::Clock::now();
    s.prefactor(1.0 / 60);
    const double tf = bench::seconds_since(t0);
    const Eigen::MatrixXd V = spin_velocities(b.X, 2);
    int iters[2] = {0, 0};
    double t_it = 0;
    for (int acc = 0; acc < 2; ++acc) {
      o.acceleration = acc ? deform::ShapeMatchingAcceleration::Chebyshev : deform::ShapeMatchingAcceleration::None;
      s.set_options(o);
      s.set_positions(b.X);
      s.set_velocities(V);
      const auto t1 = bench::Clock::now();
      const auto r = s.step(1.0 / 60);
      const double t = bench::seconds_since(t1);
      iters[acc] = r.converged ? r.iterations : -r.iterations;
      if (!acc) t_it = t / r.iterations;
    }
    std::printf("  %7d particles: prefactor %.3f s (L nnz %.3g); %.3f ms/iteration; %d iterations to tol"
                " (Chebyshev %d)\n",
                s.num_particles(), tf, s.diagnostics().factor_nonzeros, 1e3 * t_it, iters[0], iters[1]);
    csv.row(s.num_particles(), tf, s.diagnostics().factor_nonzeros, 1e6 * t_it, iters[0], iters[1]);
  }
}

// ---------------------------------------------------------------------------
void accuracy_vs_cost(const bench::Args& a) {
  const int side = a.quick() ? 10 : 16;
  const double dt = 1.0 / 30, k = 1e5;
  Body b = lattice_body(side, side, side, 0.02, 1);
  const Eigen::MatrixXd V = spin_velocities(b.X, 3);
  Eigen::MatrixXd P = b.X;
  P.col(0) *= 1.15;  // stretched and spinning: a hard step
  bench::Csv csv(a.out + "/sm_accuracy_cost.csv", "method,iterations,ms_per_step,error");
  std::printf("\n[accuracy vs cost] %d particles, dt = 1/30, k = 1e5; error = max |x - x_ref| / diagonal\n",
              side * side * side);
  ShapeMatchingOptions o;
  o.integrator = ShapeMatchingIntegrator::Implicit;
  o.stiffness = k;
  o.gravity = {{0, 0, 0}};
  o.threads = 1;
  o.tolerance = 0;
  SM s;
  init(s, b, o);
  s.prefactor(dt);
  auto run = [&](const ShapeMatchingOptions& opt, Eigen::MatrixXd& out) {
    s.set_options(opt);
    s.set_positions(P);
    s.set_velocities(V);
    const auto t0 = bench::Clock::now();
    s.step(dt);
    const double t = bench::seconds_since(t0);
    out = s.positions();
    return t;
  };
  Eigen::MatrixXd ref, x;
  o.max_iterations = 3000;
  o.acceleration = deform::ShapeMatchingAcceleration::Chebyshev;
  run(o, ref);
  const double diag = std::sqrt(3.0) * 0.02 * (side - 1);
  auto err = [&](const Eigen::MatrixXd& y) { return (y - ref).rowwise().norm().maxCoeff() / diag; };
  for (int acc = 0; acc < 2; ++acc)
    for (int it : {1, 2, 4, 8, 16, 32, 64, 128}) {
      o.acceleration = acc ? deform::ShapeMatchingAcceleration::Chebyshev : deform::ShapeMatchingAcceleration::None;
      o.max_iterations = it;
      std::vector<double> ts;
      for (int r = 0; r < 3; ++r) ts.push_back(run(o, x));
      const char* name = acc ? "implicit_chebyshev" : "implicit";
      std::printf("  %-19s k=%3d: %.3f ms/step, error %.2e\n", name, it, 1e3 * bench::median(ts), err(x));
      csv.row(name, it, 1e3 * bench::median(ts), err(x));
    }
  ShapeMatchingOptions e;
  e.stiffness = alpha_for(k, dt);
  e.gravity = o.gravity;
  e.threads = 1;
  SM se;
  init(se, b, e);
  for (auto goals : {deform::ShapeMatchingExplicitGoals::Current, deform::ShapeMatchingExplicitGoals::Predicted}) {
    e.explicit_goals = goals;
    se.set_options(e);
    std::vector<double> ts;
    for (int r = 0; r < 3; ++r) {
      se.set_positions(P);
      se.set_velocities(V);
      const auto t0 = bench::Clock::now();
      se.step(dt);
      ts.push_back(bench::seconds_since(t0));
    }
    const char* name = goals == deform::ShapeMatchingExplicitGoals::Current ? "explicit_current" : "explicit_predicted";
    std::printf("  %-19s      : %.3f ms/step, error %.2e (alpha = %.3f)\n", name, 1e3 * bench::median(ts),
                err(se.positions()), e.stiffness);
    csv.row(name, 1, 1e3 * bench::median(ts), err(se.positions()));
  }
}

// ---------------------------------------------------------------------------
struct DropOutcome {
  bool blew_up = false;
  double penetration = 0, vmax = 0, height_ratio = 0;
  double shape_error = 0;  // largest relative change of a pairwise distance from rest, at the end
  int steps = 0;
};

DropOutcome drop(const Body& b, const ShapeMatchingOptions& o, double dt, int steps) {
  SM s;
  init(s, b, o);
  DropOutcome out;
  const double diag0 = (b.X.colwise().maxCoeff() - b.X.colwise().minCoeff()).norm();
  const double h0 = b.X.col(1).maxCoeff() - b.X.col(1).minCoeff();
  for (int t = 0; t < steps; ++t) {
    const auto r = s.step(dt);
    out.steps = t + 1;
    const auto& X = s.positions();
    if (!r.status.ok() || !X.allFinite() || (X.colwise().maxCoeff() - X.colwise().minCoeff()).norm() > 10 * diag0) {
      out.blew_up = true;
      return out;
    }
    out.penetration = std::max(out.penetration, -X.col(1).minCoeff());
  }
  out.vmax = s.velocities().rowwise().norm().maxCoeff();
  out.height_ratio = (s.positions().col(1).maxCoeff() - s.positions().col(1).minCoeff()) / h0;
  const auto& X = s.positions();
  for (Eigen::Index i = 0; i < X.rows(); ++i)
    for (Eigen::Index j = i + 1; j < X.rows(); ++j) {
      const double d0 = (b.X.row(i) - b.X.row(j)).norm();
      out.shape_error = std::max(out.shape_error, std::abs((X.row(i) - X.row(j)).norm() - d0) / d0);
    }
  return out;
}

void stability_map(const bench::Args& a) {
  const int steps = a.quick() ? 1000 : 10000;
  Body b = lattice_body(6, 6, 6, 0.1, 1, 1.0);
  bench::Csv csv(a.out + "/sm_stability.csv",
                 "integrator,dt,stiffness,blew_up,steps_run,max_penetration,final_vmax,height_ratio,shape_error");
  std::printf("\n[stability map] 216-particle box dropped from 1 m, %d steps; ground, friction 0.5, damping 1/s, "
              "default iterations\n",
              steps);
  const std::vector<double> dts{1.0 / 240, 1.0 / 120, 1.0 / 60, 1.0 / 30, 1.0 / 20, 1.0 / 10};
  int fails[2] = {0, 0}, runs[2] = {0, 0};
  for (int impl = 0; impl < 2; ++impl) {
    const std::vector<double> ks = impl ? std::vector<double>{1e2, 1e3, 1e4, 1e5, 1e6, 1e8}
                                        : std::vector<double>{0.1, 0.25, 0.5, 0.75, 0.9, 1.0};
    for (double k : ks)
      for (double dt : dts) {
        ShapeMatchingOptions o;
        o.integrator = impl ? ShapeMatchingIntegrator::Implicit : ShapeMatchingIntegrator::Explicit;
        o.stiffness = k;
        o.ground = true;
        o.friction = 0.5;
        o.damping = 1;
        o.threads = 1;
        const DropOutcome d = drop(b, o, dt, steps);
        ++runs[impl];
        fails[impl] += d.blew_up;
        const char* name = impl ? "implicit" : "explicit";
        csv.row(name, dt, k, d.blew_up ? 1 : 0, d.steps, d.penetration, d.vmax, d.height_ratio, d.shape_error);
        if (d.blew_up || d.height_ratio < 0.5 || d.height_ratio > 1.5)
          std::printf("  %s k=%g dt=1/%.0f: %s after %d steps (height ratio %.2f)\n", name, k, 1 / dt,
                      d.blew_up ? "BLEW UP" : "collapsed/expanded", d.steps, d.height_ratio);
      }
  }
  std::printf("  blow-ups: explicit %d of %d, implicit %d of %d\n", fails[0], runs[0], fails[1], runs[1]);
}

// ---------------------------------------------------------------------------
// Implicit contact: boxes dropped on the ground rest there in shape at every
// dt; Coulomb friction on a slope; what contact costs a step against the same
// box in free flight, in the same run.
void lattice_sim(SM& s, int n, double lift, const ShapeMatchingOptions& o) {
  Eigen::MatrixXd X = deform::lattice_points<3>(Eigen::Vector3i(n, n, n), 0.1);
  X.col(1).array() += lift - X.col(1).minCoeff();
  if (!s.compute_lattice(X, Eigen::VectorXd::Ones(X.rows()), 0.1, 1, o).info().ok()) {
    std::fprintf(stderr, "compute_lattice failed: %s\n", s.info().to_string().c_str());
    std::exit(1);
  }
}

double pairwise_error(const Eigen::MatrixXd& X, const Eigen::MatrixXd& X0) {
  double e = 0;
  for (Eigen::Index i = 0; i < X.rows(); ++i)
    for (Eigen::Index j = i + 1; j < X.rows(); ++j) {
      const double d0 = (X0.row(i) - X0.row(j)).norm();
      e = std::max(e, std::abs((X.row(i) - X.row(j)).norm() - d0) / d0);
    }
  return e;
}

void contact(const bench::Args& a) {
  ShapeMatchingOptions base;
  base.integrator = ShapeMatchingIntegrator::Implicit;
  base.damping = 1;
  base.threads = 1;
  bench::Csv csv(a.out + "/sm_contact.csv", "box,stiffness,dt,height_ratio,shape_error,final_vmax,lowest,ms_per_step");
  std::printf("\n[implicit contact] n^3 box dropped from 1 m on the ground, 10 s, damping 1/s, no friction, "
              "default iterations\n");
  for (int n : a.quick() ? std::vector<int>{4, 6} : std::vector<int>{4, 6, 8})
    for (double k : {1e3, 1e5, 1e6, 1e7})
      for (double inv : {10.0, 30.0, 60.0, 240.0}) {
        ShapeMatchingOptions o = base;
        o.stiffness = k;
        o.ground = true;
        SM s;
        lattice_sim(s, n, 1.0, o);
        const Eigen::MatrixXd X0 = s.rest_positions();
        const int steps = static_cast<int>(10 * inv);
        const auto t0 = bench::Clock::now();
        for (int t = 0; t < steps; ++t) s.step(1 / inv);
        const double ms = 1e3 * bench::seconds_since(t0) / steps;
        const Eigen::MatrixXd& X = s.positions();
        const double h = (X.col(1).maxCoeff() - X.col(1).minCoeff()) / (X0.col(1).maxCoeff() - X0.col(1).minCoeff());
        const double err = pairwise_error(X, X0), vmax = s.velocities().rowwise().norm().maxCoeff();
        std::printf("  %d^3 k=%-5g dt=1/%-3.0f height %.4f shape error %.4f%% vmax %.2g m/s lowest %.2g m  %.2f ms/step\n", n, k,
                    inv, h, 100 * err, vmax, X.col(1).minCoeff(), ms);
        csv.row(n, k, 1 / inv, h, err, vmax, X.col(1).minCoeff(), ms);
      }

  std::printf("\n[implicit contact] 4^3 box at rest on a 20 degree slope, k = 1e6, dt = 1/60, 2 s: distance down the slope\n");
  bench::Csv slope(a.out + "/sm_contact_slope.csv", "mu,moved,coulomb");
  const double angle = 20 * M_PI / 180, dt = 1.0 / 60;
  const int steps = 120;
  for (double mu : {0.0, 0.2, 0.5}) {
    ShapeMatchingOptions o = base;
    o.stiffness = 1e6;
    o.damping = 0;
    o.friction = mu;
    deform::ShapeMatchingContactPlane plane;
    plane.normal = {{-std::sin(angle), std::cos(angle), 0.0}};
    o.planes.push_back(plane);
    Eigen::Matrix3d R;
    R << std::cos(angle), -std::sin(angle), 0, std::sin(angle), std::cos(angle), 0, 0, 0, 1;
    Eigen::MatrixXd X = deform::lattice_points<3>(Eigen::Vector3i(4, 4, 4), 0.1) * R.transpose();
    SM s;
    if (!s.compute_lattice(X, Eigen::VectorXd::Ones(X.rows()), 0.1, 1, o).info().ok()) std::exit(1);
    const Eigen::Vector3d start = X.colwise().mean();
    for (int t = 0; t < steps; ++t) s.step(dt);
    const Eigen::Vector3d down(-std::cos(angle), -std::sin(angle), 0);
    const double moved = (Eigen::Vector3d(s.positions().colwise().mean()) - start).dot(down);
    // rigid block under Coulomb's law, implicit Euler: c dt^2 n (n + 1) / 2
    const double c = mu >= std::tan(angle) ? 0.0 : 9.81 * (std::sin(angle) - mu * std::cos(angle));
    const double coulomb = c * dt * dt * steps * (steps + 1) / 2;
    std::printf("  mu %.1f: moved %.5f m, rigid Coulomb %.5f m\n", mu, moved, coulomb);
    slope.row(mu, moved, coulomb);
  }

  std::printf("\n[implicit contact] cost: resting on the ground against free flight, same box, same run "
              "(k = 1e5, dt = 1/60, medians of 30 steps)\n");
  bench::Csv cost(a.out + "/sm_contact_cost.csv", "box,particles,contacts,free_flight_ms,resting_ms,ratio");
  for (int n : a.quick() ? std::vector<int>{12} : std::vector<int>{12, 20}) {
    ShapeMatchingOptions o = base;
    o.stiffness = 1e5;
    SM flying, resting;
    lattice_sim(flying, n, 1.0, o);
    o.ground = true;
    lattice_sim(resting, n, 0.0, o);
    for (int t = 0; t < 60; ++t) resting.step(dt);  // settle on the ground
    const double t_fly = bench::median_time(30, [&] { flying.step(dt); });
    int contacts = 0;
    const double t_rest = bench::median_time(30, [&] { contacts = resting.step(dt).contacts; });
    std::printf("  %d^3 (%d particles, %d contacts): free flight %.2f ms, resting %.2f ms a step (%.2fx)\n", n, n * n * n,
                contacts, 1e3 * t_fly, 1e3 * t_rest, t_rest / t_fly);
    cost.row(n, n * n * n, contacts, 1e3 * t_fly, 1e3 * t_rest, t_rest / t_fly);
  }
}

// ---------------------------------------------------------------------------
void energy_vs_dt(const bench::Args& a) {
  const double k = 1e3;
  Body b = lattice_body(5, 5, 5, 0.1, 1);
  Eigen::MatrixXd P = b.X;
  P.col(0) *= 1.2;
  bench::Csv csv(a.out + "/sm_energy.csv", "integrator,dt,energy_kept");
  std::printf("\n[energy after 1 s free oscillation] k = %g, explicit alpha = k dt^2 / (1 + k dt^2)\n", k);
  for (double inv : {960.0, 480.0, 240.0, 120.0, 60.0, 30.0, 20.0, 10.0}) {
    const double dt = 1.0 / inv;
    std::printf("  dt=1/%-4.0f", inv);
    for (int kind = 0; kind < 3; ++kind) {
      ShapeMatchingOptions o;
      o.gravity = {{0, 0, 0}};
      o.threads = 1;
      o.integrator = kind == 2 ? ShapeMatchingIntegrator::Implicit : ShapeMatchingIntegrator::Explicit;
      o.stiffness = kind == 2 ? k : alpha_for(k, dt);
      o.explicit_goals = kind == 1 ? deform::ShapeMatchingExplicitGoals::Predicted : deform::ShapeMatchingExplicitGoals::Current;
      o.max_iterations = 200;
      o.tolerance = 1e-10;
      SM s;
      init(s, b, o);
      s.set_positions(P);
      const double e0 = s.kinetic_energy() + s.elastic_energy(k);
      for (int t = 0; t < static_cast<int>(std::lround(inv)); ++t) s.step(dt);
      const double kept = (s.kinetic_energy() + s.elastic_energy(k)) / e0;
      const char* name = kind == 0 ? "explicit_current" : kind == 1 ? "explicit_predicted" : "implicit";
      std::printf("  %s %.3f", name, kept);
      csv.row(name, dt, kept);
    }
    std::printf("\n");
  }
}

// ---------------------------------------------------------------------------
void cantilever(const bench::Args& a) {
  const double h = 0.1, k = 1e5;
  Body b = lattice_body(10, 2, 2, h, 1);
  const int n = static_cast<int>(b.X.rows());
  bench::Csv csv(a.out + "/sm_cantilever.csv", "integrator,dt,iterations,sag,rel_diff");
  std::printf("\n[cantilever sag after 4 s] 10x2x2 particles, k = %g, one end pinned, damping 5/s\n", k);
  auto sag = [&](bool impl, double dt, int iters) {
    ShapeMatchingOptions o;
    o.integrator = impl ? ShapeMatchingIntegrator::Implicit : ShapeMatchingIntegrator::Explicit;
    o.stiffness = impl ? k : alpha_for(k, dt);
    o.damping = 5;
    o.max_iterations = iters;
    o.tolerance = 1e-10;
    o.threads = 1;
    SM s;
    init(s, b, o);
    for (int i = 0; i < n; ++i)
      if (b.X(i, 0) < 0.5 * h) s.pin(i);
    for (int t = 0; t < static_cast<int>(4.0 / dt); ++t) s.step(dt);
    double tip = 0;
    for (int i = 0; i < n; ++i)
      if (b.X(i, 0) > 8.5 * h) tip = std::min(tip, s.positions()(i, 1) - b.X(i, 1));
    return tip;
  };
  const double ref = sag(true, 1.0 / 240, 200);
  double worst[2] = {0, 0};
  for (int impl = 1; impl >= 0; --impl)
    for (double inv : {30.0, 60.0, 120.0, 240.0})
      for (int it : impl ? std::vector<int>{5, 20, 200} : std::vector<int>{1}) {
        const double s = sag(impl, 1.0 / inv, it);
        const double rel = std::abs(s - ref) / std::abs(ref);
        worst[impl] = std::max(worst[impl], rel);
        csv.row(impl ? "implicit" : "explicit", 1.0 / inv, it, s, rel);
        std::printf("  %s dt=1/%.0f iterations=%d: sag %.4f m (%.1f%% from reference)\n", impl ? "implicit" : "explicit",
                    inv, it, s, 100 * rel);
      }
  std::printf("  largest difference: implicit %.1f%%, explicit %.1f%%\n", 100 * worst[1], 100 * worst[0]);
}

// ---------------------------------------------------------------------------
// The global-step solvers against accuracy: a block twisted by 1 rad about
// its vertical axis, released at rest (k = 1e5, dt = 1/30, lattice clusters
// of half-width 1, default options but the ones swept, 1 thread). Error: the
// largest position difference from the converged step over the step's
// largest displacement. Explicit: one step on the same particles and
// clusters, same run.
Eigen::MatrixXd twisted_block(const Eigen::MatrixXd& X, double angle) {
  Eigen::MatrixXd P = X;
  const Eigen::RowVector3d c = X.colwise().mean();
  const double lo = X.col(1).minCoeff(), height = X.col(1).maxCoeff() - lo;
  for (Eigen::Index i = 0; i < X.rows(); ++i) {
    const double t = angle * ((X(i, 1) - lo) / height - 0.5), u = X(i, 0) - c(0), v = X(i, 2) - c(2);
    P(i, 0) = c(0) + std::cos(t) * u - std::sin(t) * v;
    P(i, 2) = c(2) + std::sin(t) * u + std::cos(t) * v;
  }
  return P;
}

void solvers(const bench::Args& a) {
  using deform::ShapeMatchingSolver;
  // 125k and 1M only in --full (about 12 minutes on 2 cores)
  std::vector<int> sides = a.quick() ? std::vector<int>{10, 20} : std::vector<int>{20, 30};
  if (a.full()) sides.push_back(50), sides.push_back(100);
  const double dt = 1.0 / 30, k = 1e5, h = 0.02;
  bench::Csv sweep(a.out + "/sm_solvers.csv", "particles,solver,cg_iterations,max_iterations,ms_per_step,error");
  bench::Csv summary(a.out + "/sm_solver_summary.csv",
                     "particles,solver,setup_ms,solver_bytes_per_particle,heap_bytes_per_particle,global_us_per_particle_iteration,"
                     "explicit_ms,default_ms,default_error,default_vs_explicit,default_all_threads_us_per_particle,ms_to_1e-3,ms_to_1e-5");
  std::printf("\n[solvers] twisted block, k = 1e5, dt = 1/30, w = 1, 1 thread; error = max |x - x_conv| / max displacement\n");
  for (int side : sides) {
    const Body b = lattice_body(side, side, side, h, 1);
    const Eigen::MatrixXd P = twisted_block(b.X, 1.0);
    const int n = static_cast<int>(b.X.rows());
    const Eigen::VectorXd m = Eigen::VectorXd::Ones(n);
    ShapeMatchingOptions base;
    base.integrator = ShapeMatchingIntegrator::Implicit;
    base.stiffness = k;
    base.threads = 1;
    const int repeats = n > 200000 ? 1 : 3;
    // one step from the twisted state; returns its time
    auto step = [&](SM& s, const ShapeMatchingOptions& o, Eigen::MatrixXd* out) {
      std::vector<double> ts;
      for (int r = 0; r < repeats; ++r) {
        s.set_options(o);
        s.set_positions(P);
        s.set_velocities(Eigen::MatrixXd::Zero(n, 3));
        const auto t0 = bench::Clock::now();
        const auto res = s.step(dt);
        ts.push_back(bench::seconds_since(t0));
        if (!res.status.ok()) std::fprintf(stderr, "step failed: %s\n", res.status.to_string().c_str());
      }
      if (out) *out = s.positions();
      return bench::median(ts);
    };
    // explicit, same particles and clusters
    ShapeMatchingOptions e;
    e.stiffness = alpha_for(k, dt);
    e.threads = 1;
    SM se;
    se.compute_lattice(b.X, m, h, 1, e);
    step(se, e, nullptr);
    const double t_explicit = step(se, e, nullptr);
    // the converged step (CG run far past the tolerance; at 27k the direct factor agrees to 1e-14)
    SM ref_sim;
    ShapeMatchingOptions conv = base;
    conv.solver = ShapeMatchingSolver::ConjugateGradient;
    conv.max_iterations = 3000;
    conv.tolerance = n > 200000 ? 1e-9 : 1e-12;
    conv.cg_iterations = n > 200000 ? 20 : 40;
    ref_sim.compute_lattice(b.X, m, h, 1, conv);
    Eigen::MatrixXd ref;
    {
      ref_sim.set_positions(P);
      ref_sim.set_velocities(Eigen::MatrixXd::Zero(n, 3));
      ref_sim.step(dt);
      ref = ref_sim.positions();
    }
    const double disp = (ref - P).rowwise().norm().maxCoeff();
    auto error = [&](const Eigen::MatrixXd& x) { return (x - ref).rowwise().norm().maxCoeff() / disp; };
    std::printf("  %d particles: explicit step %.2f ms\n", n, 1e3 * t_explicit);
    using Acc = deform::ShapeMatchingAcceleration;
    struct Variant {
      const char* name;
      ShapeMatchingSolver solver;
      int cg;
      Acc acceleration;
    };
    std::vector<Variant> variants = {{"cg2", ShapeMatchingSolver::ConjugateGradient, 2, Acc::None},
                                     {"cg4", ShapeMatchingSolver::ConjugateGradient, 4, Acc::None},
                                     {"cg8", ShapeMatchingSolver::ConjugateGradient, 8, Acc::None},
                                     {"cg4_chebyshev", ShapeMatchingSolver::ConjugateGradient, 4, Acc::Chebyshev},
                                     {"cg4_anderson", ShapeMatchingSolver::ConjugateGradient, 4, Acc::Anderson}};
    if (n <= 30000) {
      variants.insert(variants.begin(), Variant{"direct_anderson", ShapeMatchingSolver::Direct, 1, Acc::Anderson});
      variants.insert(variants.begin(), Variant{"direct", ShapeMatchingSolver::Direct, 1, Acc::None});
    }
    if (n > 200000) variants = {variants[1], variants[3], variants[4]};  // 1M: cg4, cg4_chebyshev, cg4_anderson
    for (const Variant& v : variants) {
      ShapeMatchingOptions o = base;
      o.solver = v.solver;
      o.cg_iterations = v.cg;
      o.acceleration = v.acceleration;
      if (v.acceleration == Acc::Chebyshev) o.chebyshev_rho = 0.8, o.chebyshev_delay = 3;
      const double heap0 = bench::heap_bytes();
      SM s;
      s.compute_lattice(b.X, m, h, 1, o);
      const auto t0 = bench::Clock::now();
      s.prefactor(dt);
      const double setup = bench::seconds_since(t0);
      Eigen::MatrixXd x;
      const double t_default = step(s, o, &x);  // default max_iterations and tolerance
      const double heap = (bench::heap_bytes() - heap0 - double(x.size()) * sizeof(double)) / n;  // the whole simulation
      const double err_default = error(x);
      ShapeMatchingOptions all_threads = o;
      all_threads.threads = 0;  // the library's default: every core
      const double t_default_mt = step(s, all_threads, nullptr);
      double to3 = -1, to5 = -1, per_cg = 0;
      ShapeMatchingOptions sw = o;
      sw.tolerance = 0;
      for (int it : {3, 4, 5, 6, 8, 10, 12, 16, 24, 32, 48, 64}) {
        if (to5 > 0) break;
        sw.max_iterations = it;
        const double t = step(s, sw, &x), err = error(x);
        sweep.row(n, v.name, v.cg, it, 1e3 * t, err);
        if (err <= 1e-3 && to3 < 0) to3 = t;
        if (err <= 1e-5 && to5 < 0) to5 = t;
      }
      if (v.solver == ShapeMatchingSolver::ConjugateGradient && v.acceleration == Acc::None) {
        // the global step alone: extra CG iterations at a fixed outer count
        ShapeMatchingOptions c1 = sw, c9 = sw;
        c1.max_iterations = c9.max_iterations = 3;
        c1.cg_iterations = 1, c9.cg_iterations = 9;
        per_cg = (step(s, c9, nullptr) - step(s, c1, nullptr)) / (3 * 8);
      }
      const double global_us = per_cg > 0 ? 1e6 * per_cg * v.cg / n : -1;  // -1: not measured
      std::printf("    %-15s set-up %8.1f ms, solver %6.0f B/particle (simulation %5.0f); default step %8.2f ms (%5.1fx explicit, error "
                  "%.1e; all threads %.2f us/particle); to 1e-3 %8.2f ms, to 1e-5 %8.2f ms; global step %.3f "
                  "us/particle-iteration\n",
                  v.name, 1e3 * setup, s.diagnostics().solver_bytes / n, heap, 1e3 * t_default, t_default / t_explicit, err_default,
                  1e6 * t_default_mt / n, 1e3 * to3, 1e3 * to5, global_us);
      summary.row(n, v.name, 1e3 * setup, s.diagnostics().solver_bytes / n, heap, global_us, 1e3 * t_explicit, 1e3 * t_default, err_default,
                  t_default / t_explicit, 1e6 * t_default_mt / n, 1e3 * to3, 1e3 * to5);
    }
  }
}


// ---------------------------------------------------------------------------
// Where Auto should switch from the direct factor to CG, below the solver
// section's sizes: what a user's small body costs under each, with default
// options otherwise (k = 1e5, lattice clusters of half-width 1, 1 thread).
// Free: one step from a block twisted by 1 rad, dt = 1/30 (set-up = compute
// + first step, then the median step, and its error against the converged
// step). Contact: the block dropped from 0.05 m onto the ground, 60 steps at
// dt = 1/60 from a fresh compute (set-up included), with the step where it
// first touches (the contact columns of A^-1), the last step (at rest) and
// the lowest particle.
void auto_threshold(const bench::Args& a) {
  using deform::ShapeMatchingSolver;
  const std::vector<int> sides = a.quick() ? std::vector<int>{6, 10} : std::vector<int>{6, 8, 10, 13, 16, 20, 30};
  const double k = 1e5, h = 0.02;
  bench::Csv csv(a.out + "/sm_auto_threshold.csv",
                 "particles,solver,free_setup_ms,free_step_ms,free_error,contact_ms_60_steps,contact_rest_height,"
                 "contact_first_touch_ms,contact_last_step_ms,contact_lowest");
  std::printf("\n[auto threshold] k = 1e5, w = 1, 1 thread; free: twisted block, dt = 1/30; contact: 60 steps at 1/60\n");
  for (int side : sides) {
    const Body b = lattice_body(side, side, side, h, 1);
    const int n = static_cast<int>(b.X.rows());
    const Eigen::VectorXd m = Eigen::VectorXd::Ones(n);
    const Eigen::MatrixXd P = twisted_block(b.X, 1.0);
    ShapeMatchingOptions base;
    base.integrator = ShapeMatchingIntegrator::Implicit;
    base.stiffness = k;
    base.threads = 1;
    Eigen::MatrixXd ref;
    {
      ShapeMatchingOptions conv = base;
      conv.solver = ShapeMatchingSolver::Direct;
      conv.max_iterations = 3000;
      conv.tolerance = 1e-12;
      SM r;
      r.compute_lattice(b.X, m, h, 1, conv);
      r.set_positions(P);
      r.step(1.0 / 30);
      ref = r.positions();
    }
    const double disp = (ref - P).rowwise().norm().maxCoeff();
    const int repeats = 5;
    for (ShapeMatchingSolver solver : {ShapeMatchingSolver::Direct, ShapeMatchingSolver::ConjugateGradient}) {
      ShapeMatchingOptions o = base;
      o.solver = solver;
      SM s;
      auto t0 = bench::Clock::now();
      s.compute_lattice(b.X, m, h, 1, o);
      s.set_positions(P);
      s.step(1.0 / 30);
      const double setup = bench::seconds_since(t0);
      const double err = (s.positions() - ref).rowwise().norm().maxCoeff() / disp;
      std::vector<double> ts;
      for (int r = 0; r < repeats; ++r) {
        s.set_positions(P);
        s.set_velocities(Eigen::MatrixXd::Zero(n, 3));
        t0 = bench::Clock::now();
        s.step(1.0 / 30);
        ts.push_back(bench::seconds_since(t0));
      }
      const double t_step = bench::median(ts);
      ShapeMatchingOptions oc = o;
      oc.ground = true;
      oc.damping = 1.0;
      Eigen::MatrixXd lifted = b.X;
      lifted.col(1).array() += 0.05;
      SM c;
      t0 = bench::Clock::now();
      c.compute_lattice(lifted, m, h, 1, oc);
      double first_touch = 0, last_step = 0;  // the step where contacts first push, and the 60th
      bool touched = false;
      for (int t = 0; t < 60; ++t) {
        const auto t1 = bench::Clock::now();
        const int contacts = c.step(1.0 / 60).contacts;
        last_step = bench::seconds_since(t1);
        if (contacts > 0 && !touched) touched = true, first_touch = last_step;
      }
      const double t_contact = bench::seconds_since(t0);
      const double rest = c.positions().col(1).maxCoeff() - c.positions().col(1).minCoeff();
      const double lowest = c.positions().col(1).minCoeff();  // the ground is y = 0
      const char* name = solver == ShapeMatchingSolver::Direct ? "direct" : "cg";
      std::printf("  %5d particles %-6s free: set-up %7.2f ms, step %7.2f ms (error %.1e); contact: 60 steps %8.1f ms (first touch "
                  "%.1f ms, last step %.1f ms, height %.4f, lowest %.1e)\n",
                  n, name, 1e3 * setup, 1e3 * t_step, err, 1e3 * t_contact, 1e3 * first_touch, 1e3 * last_step, rest, lowest);
      csv.row(n, name, 1e3 * setup, 1e3 * t_step, err, 1e3 * t_contact, rest, 1e3 * first_touch, 1e3 * last_step, lowest);
    }
  }
}

}  // namespace

int main(int argc, char** argv) {
  const bench::Args a = bench::parse_args(argc, argv);
  std::setvbuf(stdout, nullptr, _IOLBF, 0);  // progress visible when redirected
  std::printf("machine: %s\n", bench::machine_description().c_str());
  if (a.runs("explicit_cost")) explicit_cost(a);
  if (a.runs("implicit_scaling")) implicit_scaling(a);
  if (a.runs("accuracy")) accuracy_vs_cost(a);
  if (a.runs("energy")) energy_vs_dt(a);
  if (a.runs("cantilever")) cantilever(a);
  if (a.runs("stability")) stability_map(a);
  if (a.runs("contact")) contact(a);
  if (a.runs("solvers")) solvers(a);
  if (a.runs("auto_threshold")) auto_threshold(a);
  return 0;
}
