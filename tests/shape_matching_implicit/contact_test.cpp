// ShapeMatchingImplicit in contact: the ground and the contact planes take
// part in every global step, so a dropped box comes to rest on the ground in
// its shape, at the same height whatever dt; Coulomb friction holds a box on
// a slope gentler than atan(mu) and lets it slide, as Coulomb's law says, on
// a steeper one; without friction the incremental potential of a step never
// rises across its iterations, and every iterate is above the ground.
#include <catch2/catch.hpp>

#include <cmath>
#include <limits>
#include <vector>

#include "deform/clusters.hpp"
#include "deform/shape_matching_implicit.hpp"

namespace {

using Sim = deform::ShapeMatchingImplicit<double, 3>;
constexpr double kSpacing = 0.1;

/// An n^3 lattice box with its bottom at height `bottom`, unit masses.
Eigen::MatrixXd box(int n, double bottom) {
  Eigen::MatrixXd x = deform::lattice_points<3>(Eigen::Vector3i(n, n, n), kSpacing);
  x.col(1).array() += bottom - x.col(1).minCoeff();
  return x;
}

deform::ShapeMatchingOptions implicit(double k) {
  deform::ShapeMatchingOptions o;
  o.integrator = deform::ShapeMatchingIntegrator::Implicit;
  o.stiffness = k;
  o.damping = 1;  // light: 1/s
  o.threads = 1;
  return o;
}

/// Largest relative difference of the pairwise distances of a and b.
double shape_difference(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  double worst = 0;
  for (Eigen::Index i = 0; i < a.rows(); ++i)
    for (Eigen::Index j = i + 1; j < a.rows(); ++j) {
      const double da = (a.row(i) - a.row(j)).norm(), db = (b.row(i) - b.row(j)).norm();
      worst = std::max(worst, std::abs(da - db) / db);
    }
  return worst;
}

struct Rest {
  Eigen::MatrixXd x;
  double speed = 0;   // largest particle speed at the end
  double lowest = 0;  // lowest particle height
  double height() const { return x.col(1).maxCoeff() - x.col(1).minCoeff(); }
};

/// Drops an n^3 box from 1 m onto the ground (y >= 0) and runs `seconds`.
Rest drop(int n, double k, double dt, double seconds) {
  Sim sim;
  auto o = implicit(k);
  o.ground = true;
  const Eigen::MatrixXd x0 = box(n, 1.0);
  REQUIRE(sim.compute_lattice(x0, Eigen::VectorXd::Ones(x0.rows()), kSpacing, 1, o).info().ok());
  const int steps = static_cast<int>(std::lround(seconds / dt));
  deform::ShapeMatchingStepResult last;
  for (int s = 0; s < steps; ++s) {
    last = sim.step(dt);
    REQUIRE(last.status.ok());
  }
  CHECK(last.contacts >= n * n);  // at least its bottom layer pushes on the ground
  Rest r;
  r.x = sim.positions();
  r.speed = sim.velocities().rowwise().norm().maxCoeff();
  r.lowest = r.x.col(1).minCoeff();
  return r;
}

}  // namespace

TEST_CASE("implicit contact: stiff boxes dropped on the ground rest on it in shape at every dt", "[shape_matching_implicit]") {
  for (const int n : {4, 6})
    for (const double k : {1e5, 1e6}) {
      const Eigen::MatrixXd rest = box(n, 0.0);
      const double diagonal = std::sqrt(3.0) * kSpacing * (n - 1);
      const Rest fine = drop(n, k, 1.0 / 240, 5.0);
      for (const double dt : {1.0 / 10, 1.0 / 60, 1.0 / 240}) {
        INFO("n " << n << ", k " << k << ", dt 1/" << 1 / dt);
        const Rest r = dt == 1.0 / 240 ? fine : drop(n, k, dt, 5.0);
        CHECK(r.speed <= 1e-3);
        CHECK(r.lowest >= -1e-3 * diagonal);
        CHECK(std::abs(r.height() - fine.height()) <= 0.01 * fine.height());
        CHECK(shape_difference(r.x, fine.x) <= 0.01);
        if (k >= 1e6) CHECK(shape_difference(r.x, rest) <= 0.01);  // its sag is far below 1%
      }
    }
}

TEST_CASE("implicit contact: a soft box sags under its weight alike at every dt", "[shape_matching_implicit]") {
  const Eigen::MatrixXd rest = box(4, 0.0);
  const double rest_height = rest.col(1).maxCoeff();
  const Rest fine = drop(4, 1e3, 1.0 / 240, 10.0), coarse = drop(4, 1e3, 1.0 / 10, 10.0);
  CHECK(fine.height() < 0.9 * rest_height);  // it does sag
  CHECK(std::abs(coarse.height() - fine.height()) <= 0.05 * fine.height());
  CHECK(coarse.lowest >= -1e-6);
}

namespace {

/// Moves a 4^3 box resting on a slope of `degrees` with Coulomb coefficient
/// mu for `seconds` from rest; returns how far its centre went down the slope.
double slide(double degrees, double mu, double dt, double seconds, bool* converged = nullptr) {
  const double a = degrees * M_PI / 180;
  Eigen::Matrix3d R;
  R << std::cos(a), -std::sin(a), 0, std::sin(a), std::cos(a), 0, 0, 0, 1;
  const Eigen::MatrixXd x = box(4, 0.0) * R.transpose();
  auto o = implicit(1e6);
  o.damping = 0;
  o.friction = mu;
  deform::ShapeMatchingContactPlane plane;
  plane.normal = {{-std::sin(a), std::cos(a), 0.0}};
  o.planes.push_back(plane);
  Sim sim;
  REQUIRE(sim.compute_lattice(x, Eigen::VectorXd::Ones(x.rows()), kSpacing, 1, o).info().ok());
  const Eigen::Vector3d start = x.colwise().mean();
  const int steps = static_cast<int>(std::lround(seconds / dt));
  bool all = true;
  for (int s = 0; s < steps; ++s) {
    const auto r = sim.step(dt);
    REQUIRE(r.status.ok());
    all = all && r.converged;
  }
  if (converged) *converged = all;
  const Eigen::Vector3d centre = sim.positions().colwise().mean();
  return (centre - start).dot(Eigen::Vector3d(-std::cos(a), -std::sin(a), 0));
}

}  // namespace

TEST_CASE("implicit contact: Coulomb friction holds a box on a gentle slope and lets it slide on a steep one", "[shape_matching_implicit]") {
  const double dt = 1.0 / 60, T = 2.0, g = 9.81;
  // tan(20 deg) = 0.364: mu 0.5 holds, mu 0.2 slides
  CHECK(std::abs(slide(20, 0.5, dt, T)) <= 1e-3);
  const double a = 20 * M_PI / 180;
  const int steps = static_cast<int>(std::lround(T / dt));
  // implicit Euler under constant acceleration c moves c dt^2 n (n + 1) / 2 in n steps
  const double coulomb = g * (std::sin(a) - 0.2 * std::cos(a)) * dt * dt * steps * (steps + 1) / 2;
  const double moved = slide(20, 0.2, dt, T);
  CHECK(std::abs(moved - coulomb) <= 0.02 * coulomb);
  const double frictionless = g * std::sin(a) * dt * dt * steps * (steps + 1) / 2;
  CHECK(std::abs(slide(20, 0.0, dt, T) - frictionless) <= 0.02 * frictionless);
}

TEST_CASE("implicit contact: the incremental potential never rises across a step's iterations", "[shape_matching_implicit]") {
  const double dt = 1.0 / 30;
  auto o = implicit(1e5);
  o.ground = true;
  o.tolerance = 0;  // run every iteration asked for
  const Eigen::MatrixXd x0 = box(4, 0.05);
  // The box falls until the next step's prediction is below the ground.
  auto fallen = [&](Sim& sim) {
    REQUIRE(sim.compute_lattice(x0, Eigen::VectorXd::Ones(x0.rows()), kSpacing, 1, o).info().ok());
    for (int s = 0; s < 100; ++s) {
      Eigen::MatrixXd pred = sim.positions() + dt * (1 - o.damping * dt) * sim.velocities();
      if (pred.col(1).minCoeff() - 9.81 * dt * dt < 0) return;
      REQUIRE(sim.step(dt).status.ok());
    }
    FAIL("the box never reached the ground");
  };
  Sim probe;
  fallen(probe);
  Eigen::MatrixXd predicted = probe.positions() + dt * (1 - o.damping * dt) * probe.velocities();
  predicted.col(1).array() -= 9.81 * dt * dt;
  REQUIRE(predicted.col(1).minCoeff() < 0);
  double previous = std::numeric_limits<double>::infinity();
  for (int iterations = 1; iterations <= 12; ++iterations) {
    Sim trial;
    fallen(trial);
    auto ot = o;
    ot.max_iterations = iterations;
    REQUIRE(trial.set_options(ot).ok());
    REQUIRE(trial.step(dt).status.ok());
    CHECK(trial.positions().col(1).minCoeff() >= -1e-9);  // every iterate is feasible
    const double inertia = 0.5 / (dt * dt) * (trial.positions() - predicted).rowwise().squaredNorm().sum();
    const double potential = inertia + trial.elastic_energy();
    INFO("iterations " << iterations);
    CHECK(potential <= previous * (1 + 1e-12));
    previous = potential;
  }
}

TEST_CASE("implicit contact: a pinned particle takes no contact, bad input keeps the state", "[shape_matching_implicit]") {
  Sim sim;
  auto o = implicit(1e5);
  o.ground = true;
  const Eigen::MatrixXd x0 = box(4, 0.0);
  REQUIRE(sim.compute_lattice(x0, Eigen::VectorXd::Ones(x0.rows()), kSpacing, 1, o).info().ok());
  Eigen::Vector3d below = x0.row(0).transpose();
  below.y() = -0.05;  // a pin may hold a particle below the ground
  REQUIRE(sim.pin(0, below).ok());
  for (int s = 0; s < 30; ++s) REQUIRE(sim.step(1.0 / 60).status.ok());
  CHECK(sim.positions()(0, 1) == Approx(-0.05));
  for (Eigen::Index i = 1; i < x0.rows(); ++i) CHECK(sim.positions()(i, 1) >= -1e-9);
  const Eigen::MatrixXd before = sim.positions();
  auto bad = o;
  bad.friction = -1;
  CHECK(sim.set_options(bad).code() == deform::StatusCode::InvalidInput);
  CHECK(sim.positions() == before);
}

TEST_CASE("changing the planes with set_options lets go of the contacts on the old ones") {
  deform::ShapeMatchingOptions o = implicit(1e5);
  o.planes = {{{{1, 0, 0}}, -10}, {{{0, 1, 0}}, 0}};  // the floor is plane 1
  Sim sim;
  REQUIRE(sim.compute_lattice(box(3, 0.0), Eigen::VectorXd::Ones(27), kSpacing, 1, o).info().ok());
  for (int k = 0; k < 30; ++k) REQUIRE(sim.step(1.0 / 60).status.ok());
  REQUIRE(sim.positions().col(1).minCoeff() > -1e-6);  // resting on the floor
  deform::ShapeMatchingOptions lower = o;
  lower.planes = {{{{0, 1, 0}}, -1}};  // one plane: the floor, 1 m lower
  REQUIRE(sim.set_options(lower).ok());
  for (int k = 0; k < 120; ++k) REQUIRE(sim.step(1.0 / 60).status.ok());
  // it fell the metre and rests on the new floor
  CHECK(sim.positions().col(1).minCoeff() == Approx(-1.0).margin(1e-3));
  CHECK(sim.positions().col(1).minCoeff() > -1.0 - 1e-6);
}
