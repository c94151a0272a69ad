// The implicit integrator's two global-step solvers: the matrix-free
// conjugate gradients (ShapeMatchingSolver::ConjugateGradient) and the
// direct factor converge to the same step (in double to 1e-8 of the
// diagonal, in float to 1e-4), on lattices (region sums) and on cluster
// lists, with pins and in contact; a partial CG solve never raises the
// step's energy; free flight keeps its momentum; Auto picks CG for large
// lattices and the step reports the solver it used.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "deform/clusters.hpp"
#include "deform/shape_matching_implicit.hpp"
#include "deform_test/twisted_block.hpp"

namespace {

using deform::ShapeMatchingSolver;
constexpr double kSpacing = 0.1;

Eigen::MatrixXd twisted(int n, double angle, Eigen::MatrixXd* rest = nullptr) {
  Eigen::MatrixXd lattice;
  const Eigen::MatrixXd p = deform_test::twisted_block(n, angle, kSpacing, lattice);
  if (rest) *rest = lattice;
  return p;
}

deform::ShapeMatchingOptions converged(ShapeMatchingSolver solver) {
  deform::ShapeMatchingOptions o;
  o.integrator = deform::ShapeMatchingIntegrator::Implicit;
  o.stiffness = 1e5;
  o.threads = 1;
  o.solver = solver;
  o.max_iterations = 3000;
  o.tolerance = 1e-13;
  o.cg_iterations = 40;
  return o;
}

enum class Clusters { Lattice, Lists };

/// One implicit step of the twisted block from rest velocities.
template <class Scalar>
Eigen::MatrixXd one_step(const deform::ShapeMatchingOptions& o, Clusters kind, int n, bool pins,
                         deform::ShapeMatchingStepResult* result = nullptr) {
  Eigen::MatrixXd rest;
  const Eigen::MatrixXd start = twisted(n, 1.0, &rest);
  deform::ShapeMatchingImplicit<Scalar, 3> sim;
  const Eigen::VectorXd m = Eigen::VectorXd::LinSpaced(rest.rows(), 1.0, 2.0);  // unequal masses
  if (kind == Clusters::Lattice) {
    REQUIRE(sim.compute_lattice(rest, m, kSpacing, 1, o).info().ok());
  } else {
    std::vector<std::vector<int>> clusters;
    REQUIRE(deform::lattice_clusters(rest, kSpacing, 1, clusters).ok());
    REQUIRE(sim.compute(rest, m, clusters, o).info().ok());
  }
  REQUIRE(sim.set_positions(start).ok());
  if (pins)
    for (int i = 0; i < n * n; i += 3) REQUIRE(sim.pin(i, start.row(i).transpose().template cast<Scalar>()).ok());
  const auto r = sim.step(1.0 / 30);
  REQUIRE(r.status.ok());
  CHECK(r.solver == o.solver);
  if (result) *result = r;
  return sim.positions().template cast<double>();
}

double diagonal(int n) { return std::sqrt(3.0) * kSpacing * (n - 1); }

}  // namespace

TEST_CASE("CG and the direct factor converge to the same implicit step in double", "[shape_matching_implicit]") {
  const int n = 7;
  for (Clusters kind : {Clusters::Lattice, Clusters::Lists})
    for (bool pins : {false, true}) {
      INFO((kind == Clusters::Lattice ? "lattice" : "lists") << (pins ? ", pinned bottom rows" : ""));
      deform::ShapeMatchingStepResult rc;
      const Eigen::MatrixXd direct = one_step<double>(converged(ShapeMatchingSolver::Direct), kind, n, pins);
      const Eigen::MatrixXd cg = one_step<double>(converged(ShapeMatchingSolver::ConjugateGradient), kind, n, pins, &rc);
      CHECK(rc.converged);
      CHECK(rc.cg_iterations > 0);
      CHECK((cg - direct).rowwise().norm().maxCoeff() <= 1e-8 * diagonal(n));
    }
}

TEST_CASE("CG and the direct factor converge to the same implicit step in float", "[shape_matching_implicit]") {
  const int n = 6;
  auto o = converged(ShapeMatchingSolver::Direct);
  o.max_iterations = 300;
  o.tolerance = 0;
  const Eigen::MatrixXd direct = one_step<float>(o, Clusters::Lattice, n, false);
  o.solver = ShapeMatchingSolver::ConjugateGradient;
  const Eigen::MatrixXd cg = one_step<float>(o, Clusters::Lattice, n, false);
  CHECK((cg - direct).rowwise().norm().maxCoeff() <= 1e-4 * diagonal(n));
}

TEST_CASE("a partial CG solve never raises the step's incremental potential", "[shape_matching_implicit]") {
  const int n = 6;
  const double dt = 1.0 / 30;
  Eigen::MatrixXd rest;
  const Eigen::MatrixXd start = twisted(n, 1.5, &rest);
  auto o = converged(ShapeMatchingSolver::ConjugateGradient);
  o.gravity = {{0, 0, 0}};
  o.tolerance = 0;
  o.cg_iterations = 2;
  double previous = std::numeric_limits<double>::infinity();
  for (int iterations = 1; iterations <= 10; ++iterations) {
    deform::ShapeMatchingImplicit<double, 3> sim;
    o.max_iterations = iterations;
    REQUIRE(sim.compute_lattice(rest, Eigen::VectorXd::Ones(rest.rows()), kSpacing, 1, o).info().ok());
    REQUIRE(sim.set_positions(start).ok());
    REQUIRE(sim.step(dt).status.ok());
    // at rest, the prediction is the start
    const double inertia = 0.5 / (dt * dt) * (sim.positions() - start).rowwise().squaredNorm().sum();
    const double potential = inertia + sim.elastic_energy();
    INFO("iterations " << iterations);
    CHECK(potential <= previous * (1 + 1e-12));
    previous = potential;
  }
}

TEST_CASE("CG steps keep linear momentum in free flight", "[shape_matching_implicit]") {
  const int n = 6;
  Eigen::MatrixXd rest;
  const Eigen::MatrixXd start = twisted(n, 0.8, &rest);
  auto o = converged(ShapeMatchingSolver::ConjugateGradient);
  o.gravity = {{0, 0, 0}};
  o.max_iterations = 20;  // default work per step: momentum holds at every iterate, not only at convergence
  o.cg_iterations = 4;
  o.tolerance = 1e-6;
  deform::ShapeMatchingImplicit<double, 3> sim;
  REQUIRE(sim.compute_lattice(rest, Eigen::VectorXd::Ones(rest.rows()), kSpacing, 1, o).info().ok());
  REQUIRE(sim.set_positions(start).ok());
  Eigen::MatrixXd v(rest.rows(), 3);
  for (Eigen::Index i = 0; i < v.rows(); ++i) v.row(i) << 1.0 + 0.1 * std::sin(double(i)), -0.5, 0.2 * std::cos(double(i));
  REQUIRE(sim.set_velocities(v).ok());
  const Eigen::RowVector3d before = sim.velocities().colwise().sum();
  for (int s = 0; s < 20; ++s) REQUIRE(sim.step(1.0 / 60).status.ok());
  const Eigen::RowVector3d after = sim.velocities().colwise().sum();
  CHECK((after - before).norm() <= 1e-9 * before.norm());
}

namespace {

// A 4x4x4 lattice dropped sliding onto the ground (friction 0.3): lands at
// step 11 and slides on; every step must converge. Returns the positions
// after 18 steps at 1/60.
Eigen::MatrixXd drop_sliding(ShapeMatchingSolver solver, int cg_iterations) {
  const Eigen::MatrixXd x0 = deform::lattice_points<3>(Eigen::Vector3i(4, 4, 4), kSpacing);
  Eigen::MatrixXd start = x0;
  start.col(1).array() += 0.2;
  auto o = converged(solver);
  o.ground = true;
  o.friction = 0.3;
  o.damping = 1;
  o.max_iterations = 500;
  o.tolerance = 1e-12;
  o.cg_iterations = cg_iterations;
  deform::ShapeMatchingImplicit<double, 3> sim;
  REQUIRE(sim.compute_lattice(x0, Eigen::VectorXd::Ones(x0.rows()), kSpacing, 1, o).info().ok());
  REQUIRE(sim.set_positions(start).ok());
  Eigen::MatrixXd v = Eigen::MatrixXd::Zero(x0.rows(), 3);
  v.col(0).setConstant(0.5);  // lands sliding
  REQUIRE(sim.set_velocities(v).ok());
  int contacts = 0;
  for (int s = 0; s < 18; ++s) {
    const auto r = sim.step(1.0 / 60);
    REQUIRE(r.status.ok());
    CHECK(r.converged);
    contacts = std::max(contacts, r.contacts);
  }
  CHECK(contacts >= 16);  // the bottom layer touched
  CHECK(sim.positions().col(1).minCoeff() >= -1e-9);
  return Eigen::MatrixXd(sim.positions());
}

}  // namespace

TEST_CASE("CG steps in contact rest like the direct factor's", "[shape_matching_implicit]") {
  const Eigen::MatrixXd direct = drop_sliding(ShapeMatchingSolver::Direct, 1);
  const Eigen::MatrixXd cg = drop_sliding(ShapeMatchingSolver::ConjugateGradient, 40);
  CHECK((cg - direct).rowwise().norm().maxCoeff() <= 1e-6 * diagonal(4));
}

// A partial solve (the default cg_iterations) leaves the iterate short of
// the unconstrained solution; the contact forces are found from the exact
// one, so the step still converges to the direct factor's.
TEST_CASE("CG steps in contact with the default partial solves rest like the direct factor's", "[shape_matching_implicit]") {
  const Eigen::MatrixXd direct = drop_sliding(ShapeMatchingSolver::Direct, 1);
  const Eigen::MatrixXd cg = drop_sliding(ShapeMatchingSolver::ConjugateGradient, deform::ShapeMatchingOptions{}.cg_iterations);
  CHECK((cg - direct).rowwise().norm().maxCoeff() <= 1e-6 * diagonal(4));
}

namespace {

// A cube lattice of the fewest particles above `below` (side^3 > below).
Eigen::MatrixXd cube_above(int below) {
  int side = 2;
  while (side * side * side <= below) ++side;
  return deform::lattice_points<3>(Eigen::Vector3i(side, side, side), kSpacing);
}

// Auto's options with two iterations a step: enough to see which solver runs.
deform::ShapeMatchingOptions auto_two_iterations() {
  auto o = converged(ShapeMatchingSolver::Auto);
  o.max_iterations = 2;
  return o;
}

}  // namespace

TEST_CASE("Auto picks CG for large lattices and the direct factor otherwise, and says so", "[shape_matching_implicit]") {
  using Sim = deform::ShapeMatchingImplicit<double, 3>;
  const auto o = auto_two_iterations();
  const Eigen::MatrixXd big = cube_above(Sim::kConjugateGradientFrom - 1);
  const Eigen::MatrixXd small = deform::lattice_points<3>(Eigen::Vector3i(5, 5, 5), kSpacing);
  Sim lattice, lists, few;
  REQUIRE(lattice.compute_lattice(big, Eigen::VectorXd::Ones(big.rows()), kSpacing, 1, o).info().ok());
  std::vector<std::vector<int>> clusters;
  REQUIRE(deform::lattice_clusters(big, kSpacing, 1, clusters).ok());
  REQUIRE(lists.compute(big, Eigen::VectorXd::Ones(big.rows()), clusters, o).info().ok());
  REQUIRE(few.compute_lattice(small, Eigen::VectorXd::Ones(small.rows()), kSpacing, 1, o).info().ok());
  CHECK(lattice.solver_in_use() == ShapeMatchingSolver::ConjugateGradient);
  CHECK(lists.solver_in_use() == ShapeMatchingSolver::Direct);
  CHECK(few.solver_in_use() == ShapeMatchingSolver::Direct);
  const auto r = lattice.step(1.0 / 60);
  REQUIRE(r.status.ok());
  CHECK(r.solver == ShapeMatchingSolver::ConjugateGradient);
  CHECK(r.cg_iterations > 0);
  CHECK(r.cg_iterations <= o.max_iterations * o.cg_iterations);
  CHECK(lattice.diagnostics().factorizations == 0);
  CHECK(lattice.diagnostics().solver_bytes < 1024.0 * big.rows());  // linear: no factor
  const auto rf = few.step(1.0 / 60);
  REQUIRE(rf.status.ok());
  CHECK(rf.solver == ShapeMatchingSolver::Direct);
  CHECK(few.diagnostics().factorizations == 1);
}

TEST_CASE("Auto keeps the direct factor for mid-size lattices in contact, and switches with the planes", "[shape_matching_implicit]") {
  using Sim = deform::ShapeMatchingImplicit<double, 3>;
  auto o = auto_two_iterations();
  const Eigen::MatrixXd x0 = cube_above(Sim::kConjugateGradientFrom - 1);
  REQUIRE(x0.rows() <= Sim::kDirectInContactUpTo);
  Sim sim;
  o.ground = true;
  o.ground_height = -1.0;  // below the body: no particle touches yet
  REQUIRE(sim.compute_lattice(x0, Eigen::VectorXd::Ones(x0.rows()), kSpacing, 1, o).info().ok());
  CHECK(sim.solver_in_use() == ShapeMatchingSolver::Direct);
  auto r = sim.step(1.0 / 60);
  REQUIRE(r.status.ok());
  CHECK(r.solver == ShapeMatchingSolver::Direct);
  CHECK(sim.diagnostics().factorizations == 1);
  o.ground = false;  // no plane left: CG from the next step on
  REQUIRE(sim.set_options(o).ok());
  CHECK(sim.solver_in_use() == ShapeMatchingSolver::ConjugateGradient);
  r = sim.step(1.0 / 60);
  REQUIRE(r.status.ok());
  CHECK(r.solver == ShapeMatchingSolver::ConjugateGradient);
  CHECK(r.cg_iterations > 0);
  o.planes.push_back({});  // a plane through the origin below the body: the factor again
  o.planes.back().offset = -1.0;
  REQUIRE(sim.set_options(o).ok());
  r = sim.step(1.0 / 60);
  REQUIRE(r.status.ok());
  CHECK(r.solver == ShapeMatchingSolver::Direct);
  // above the bound, contact or not: CG
  const Eigen::MatrixXd x1 = cube_above(Sim::kDirectInContactUpTo);
  Sim large;
  REQUIRE(large.compute_lattice(x1, Eigen::VectorXd::Ones(x1.rows()), kSpacing, 1, o).info().ok());
  CHECK(large.solver_in_use() == ShapeMatchingSolver::ConjugateGradient);
}

TEST_CASE("a bad cg_iterations is refused and the state kept", "[shape_matching_implicit]") {
  auto o = converged(ShapeMatchingSolver::ConjugateGradient);
  const Eigen::MatrixXd x0 = deform::lattice_points<3>(Eigen::Vector3i(3, 3, 3), kSpacing);
  deform::ShapeMatchingImplicit<double, 3> sim;
  REQUIRE(sim.compute_lattice(x0, Eigen::VectorXd::Ones(x0.rows()), kSpacing, 1, o).info().ok());
  auto bad = o;
  bad.cg_iterations = 0;
  const auto s = sim.set_options(bad);
  CHECK(s.code() == deform::StatusCode::InvalidInput);
  CHECK(s.message().find("cg_iterations") != std::string::npos);
  CHECK(sim.options().cg_iterations == o.cg_iterations);
}

TEST_CASE("CG steps on two threads agree with one thread to rounding", "[shape_matching_implicit]") {
  // large enough that the products, the region sums and CG's sums all split
  // (CG's own sums are chunked alike for every thread count; the batched
  // rotation fits of the local step are not bitwise alike)
  const int n = 26;
  Eigen::MatrixXd rest;
  const Eigen::MatrixXd start = twisted(n, 0.6, &rest);
  Eigen::MatrixXd out[2];
  for (int threads : {1, 2}) {
    auto o = converged(ShapeMatchingSolver::ConjugateGradient);
    o.max_iterations = 5;
    o.cg_iterations = 4;
    o.threads = threads;
    deform::ShapeMatchingImplicit<double, 3> sim;
    REQUIRE(sim.compute_lattice(rest, Eigen::VectorXd::Ones(rest.rows()), kSpacing, 1, o).info().ok());
    REQUIRE(sim.set_positions(start).ok());
    REQUIRE(sim.step(1.0 / 30).status.ok());
    out[threads - 1] = sim.positions();
  }
  CHECK((out[0] - out[1]).cwiseAbs().maxCoeff() <= 1e-11 * diagonal(n));
}
