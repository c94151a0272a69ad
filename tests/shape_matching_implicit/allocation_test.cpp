// ShapeMatchingImplicit: once its system is built (the first step), an
// implicit step allocates nothing, iterations included, with the direct
// factor and with matrix-free CG, Chebyshev- and Anderson-accelerated, on
// one thread and on two, in float and double; and once a body rests on the
// ground (its contact columns of A^-1 known), neither do its resting steps.
#include <catch2/catch.hpp>

#include <vector>

#include "deform/clusters.hpp"
#include "deform/shape_matching_implicit.hpp"
#include "deform_test/allocation_counter.hpp"

namespace {

// Implicit lattice options: k = 1e5, the given solver, defaults otherwise.
deform::ShapeMatchingOptions implicit_options(deform::ShapeMatchingSolver solver) {
  deform::ShapeMatchingOptions o;
  o.integrator = deform::ShapeMatchingIntegrator::Implicit;
  o.stiffness = 1e5;
  o.solver = solver;
  return o;
}

// Allocations of each of 3 further steps of sim at dt = 1/60; check(r) on
// each step's result.
template <class Sim, class Check>
std::vector<long> allocations_of_steps(Sim& sim, Check&& check) {
  const CountCholmodAllocations cholmod_counter;
  std::vector<long> counts;
  for (int s = 0; s < 3; ++s) {
    allocations.store(0);
    counting.store(true);
    const deform::ShapeMatchingStepResult r = sim.step(1.0 / 60);
    counting.store(false);
    REQUIRE(r.status.ok());
    check(r);
    counts.push_back(allocations.load());
  }
  return counts;
}

template <class Scalar>
std::vector<long> allocations_per_step(deform::ShapeMatchingSolver solver, deform::ShapeMatchingAcceleration acceleration,
                                       int threads) {
  const Eigen::MatrixXd X = deform::lattice_points<3>(Eigen::Vector3i(12, 12, 12), 0.1);
  deform::ShapeMatchingOptions o = implicit_options(solver);
  o.threads = threads;
  o.tolerance = 0;
  o.max_iterations = 6;
  o.acceleration = acceleration;
  o.chebyshev_delay = 2;
  deform::ShapeMatchingImplicit<Scalar, 3> sim;
  REQUIRE(sim.compute_lattice(X, Eigen::VectorXd::Ones(X.rows()), 0.1, 1, o).info().ok());
  Eigen::MatrixXd V = Eigen::MatrixXd::Zero(X.rows(), 3);
  for (Eigen::Index i = 0; i < X.rows(); ++i) V.row(i) << X(i, 1), -X(i, 0), 0.3;  // spinning
  REQUIRE(sim.set_velocities(V).ok());
  REQUIRE(sim.pin(0, X.row(0).transpose().cast<Scalar>()).ok());
  REQUIRE(sim.step(1.0 / 60).status.ok());  // builds the system
  return allocations_of_steps(sim, [&](const deform::ShapeMatchingStepResult& r) {
    REQUIRE(r.solver == solver);
    REQUIRE(r.iterations == o.max_iterations);
  });
}

// Allocations of each of 3 steps of a lattice box resting on the ground,
// after 30 steps that let it land and settle.
std::vector<long> allocations_resting(deform::ShapeMatchingSolver solver) {
  Eigen::MatrixXd X = deform::lattice_points<3>(Eigen::Vector3i(8, 8, 8), 0.1);
  X.col(1).array() += 0.01;
  deform::ShapeMatchingOptions o = implicit_options(solver);
  o.ground = true;
  o.damping = 1;
  deform::ShapeMatchingImplicit<double, 3> sim;
  REQUIRE(sim.compute_lattice(X, Eigen::VectorXd::Ones(X.rows()), 0.1, 1, o).info().ok());
  for (int s = 0; s < 30; ++s) REQUIRE(sim.step(1.0 / 60).status.ok());
  return allocations_of_steps(sim, [&](const deform::ShapeMatchingStepResult& r) {
    REQUIRE(r.solver == solver);
    REQUIRE(r.contacts >= 64);  // the bottom layer pushes
  });
}

}  // namespace

TEST_CASE("implicit steps of a body resting on the ground allocate nothing") {
  std::vector<deform::ShapeMatchingSolver> solvers{deform::ShapeMatchingSolver::ConjugateGradient};
#ifndef DEFORM_TEST_ASAN
  solvers.push_back(deform::ShapeMatchingSolver::Direct);  // as below: BLAS inside CHOLMOD under the sanitizer's hook
#endif
  for (auto solver : solvers) {
    INFO((solver == deform::ShapeMatchingSolver::Direct ? "direct" : "CG"));
    for (long n : allocations_resting(solver)) CHECK(n == 0);
  }
}

TEST_CASE("implicit shape-matching steps allocate nothing once the system is built") {
  std::vector<deform::ShapeMatchingSolver> solvers{deform::ShapeMatchingSolver::ConjugateGradient};
#ifndef DEFORM_TEST_ASAN
  // The sanitizer's hook also sees BLAS's own allocations inside CHOLMOD's
  // solves; the normal build counts deform's and CHOLMOD's.
  solvers.push_back(deform::ShapeMatchingSolver::Direct);
#endif
  for (auto solver : solvers)
    for (auto acceleration : {deform::ShapeMatchingAcceleration::Chebyshev, deform::ShapeMatchingAcceleration::Anderson})
      for (int threads : {1, 2}) {
        INFO((solver == deform::ShapeMatchingSolver::Direct ? "direct" : "CG")
             << (acceleration == deform::ShapeMatchingAcceleration::Anderson ? ", Anderson" : ", Chebyshev") << ", threads "
             << threads);
        for (long n : allocations_per_step<double>(solver, acceleration, threads)) CHECK(n == 0);
        for (long n : allocations_per_step<float>(solver, acceleration, threads)) CHECK(n == 0);
      }
}
