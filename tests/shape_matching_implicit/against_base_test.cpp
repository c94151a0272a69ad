// ShapeMatchingImplicit against ShapeMatching: the base refuses the Implicit
// integrator with a status that names the class to use and keeps its state;
// the derived class steps explicitly bit for bit like the base, and keeps
// its factor across steps until a ShapeMatchingSystem setting changes.
#include <catch2/catch.hpp>

#include <string>

#include "deform/clusters.hpp"
#include "deform/mesh/generators.hpp"
#include "deform/shape_matching_implicit.hpp"

namespace {

struct Body {
  Eigen::MatrixXd x = deform::lattice_points<3>(Eigen::Vector3i(4, 4, 4), 0.1);
  Eigen::VectorXd m = Eigen::VectorXd::Ones(64);
  std::vector<std::vector<int>> clusters;
  Body() { REQUIRE(deform::lattice_clusters(x, 0.1, 1, clusters).ok()); }
};

deform::ShapeMatchingOptions dropped(deform::ShapeMatchingIntegrator integrator) {
  deform::ShapeMatchingOptions o;
  o.integrator = integrator;
  o.stiffness = integrator == deform::ShapeMatchingIntegrator::Implicit ? 1e4 : 0.5;
  o.ground = true;
  o.ground_height = -0.2;
  o.threads = 1;
  return o;
}

}  // namespace

TEST_CASE("ShapeMatching refuses the Implicit integrator and names ShapeMatchingImplicit", "[shape_matching_implicit]") {
  const Body b;
  deform::ShapeMatching<double, 3> sim;
  sim.compute(b.x, b.m, b.clusters, dropped(deform::ShapeMatchingIntegrator::Implicit));
  CHECK(sim.info().code() == deform::StatusCode::InvalidInput);
  CHECK(sim.info().message().find("ShapeMatchingImplicit") != std::string::npos);

  REQUIRE(sim.compute(b.x, b.m, b.clusters, dropped(deform::ShapeMatchingIntegrator::Explicit)).info().ok());
  REQUIRE(sim.step(0.01).status.ok());
  const Eigen::MatrixXd before = sim.positions().cast<double>();
  const deform::Status s = sim.set_options(dropped(deform::ShapeMatchingIntegrator::Implicit));
  CHECK(s.code() == deform::StatusCode::InvalidInput);
  CHECK(s.message().find("deform::cholmod") != std::string::npos);
  CHECK(sim.options().integrator == deform::ShapeMatchingIntegrator::Explicit);
  CHECK(sim.info().ok());
  CHECK(sim.step(0.01).status.ok());
  CHECK(sim.positions().cast<double>() != before);
}

TEST_CASE("ShapeMatchingImplicit steps explicitly exactly like ShapeMatching", "[shape_matching_implicit]") {
  const Body b;
  const auto o = dropped(deform::ShapeMatchingIntegrator::Explicit);
  deform::ShapeMatching<double, 3> base;
  deform::ShapeMatchingImplicit<double, 3> derived;
  REQUIRE(base.compute(b.x, b.m, b.clusters, o).info().ok());
  REQUIRE(derived.compute(b.x, b.m, b.clusters, o).info().ok());
  for (int k = 0; k < 30; ++k) {
    REQUIRE(base.step(0.01).status.ok());
    REQUIRE(derived.step(0.01).status.ok());
  }
  CHECK(base.positions() == derived.positions());
  CHECK(base.velocities() == derived.velocities());
  CHECK(derived.diagnostics().factorizations == 0);
}

TEST_CASE("ShapeMatchingImplicit factors once for a fixed dt and again when k or dt change", "[shape_matching_implicit]") {
  const Body b;
  auto o = dropped(deform::ShapeMatchingIntegrator::Implicit);
  deform::ShapeMatchingImplicit<double, 3> sim;
  CHECK(sim.prefactor(0.01).code() == deform::StatusCode::NotInitialized);
  REQUIRE(sim.compute(b.x, b.m, b.clusters, o).info().ok());
  CHECK(sim.diagnostics().factor_nonzeros == 0);
  CHECK(sim.prefactor(-1).code() == deform::StatusCode::InvalidInput);
  REQUIRE(sim.prefactor(0.01).ok());
  CHECK(sim.diagnostics().factorizations == 1);
  CHECK(sim.diagnostics().factor_nonzeros >= 64);
  for (int k = 0; k < 20; ++k) REQUIRE(sim.step(0.01).status.ok());
  CHECK(sim.diagnostics().factorizations == 1);
  REQUIRE(sim.step(0.02).status.ok());
  CHECK(sim.diagnostics().factorizations == 2);
  o.stiffness = 2e4;
  REQUIRE(sim.set_options(o).ok());
  REQUIRE(sim.step(0.02).status.ok());
  CHECK(sim.diagnostics().factorizations == 3);
  // it fell onto the ground and rests above it
  CHECK(sim.positions().col(1).minCoeff() >= -0.2 - 1e-9);
}

TEST_CASE("ShapeMatchingImplicit refactors when a system setting changes and only then", "[shape_matching_implicit]") {
  const Body b;
  const auto base = dropped(deform::ShapeMatchingIntegrator::Implicit);
  deform::ShapeMatchingImplicit<double, 3> sim;
  REQUIRE(sim.compute(b.x, b.m, b.clusters, base).info().ok());
  REQUIRE(sim.step(0.01).status.ok());
  REQUIRE(sim.diagnostics().factorizations == 1);
  auto per_step = base;  // none of these shapes the matrix
  per_step.damping = 0.5;
  per_step.max_iterations = 7;
  per_step.tolerance = 1e-4;
  per_step.friction = 0.3;
  per_step.beta = 0.7;
  REQUIRE(sim.set_options(per_step).ok());
  REQUIRE(sim.step(0.01).status.ok());
  CHECK(sim.diagnostics().factorizations == 1);
  auto per_cluster = per_step;
  per_cluster.cluster_stiffness.assign(b.clusters.size(), base.stiffness);  // same k, a different field value
  CHECK(static_cast<const deform::ShapeMatchingSystem&>(per_cluster) != static_cast<const deform::ShapeMatchingSystem&>(per_step));
  REQUIRE(sim.set_options(per_cluster).ok());
  REQUIRE(sim.step(0.01).status.ok());
  CHECK(sim.diagnostics().factorizations == 2);
  auto stiffer = per_cluster;
  stiffer.cluster_stiffness.assign(b.clusters.size(), 3e4);
  REQUIRE(sim.set_options(stiffer).ok());
  REQUIRE(sim.step(0.01).status.ok());
  CHECK(sim.diagnostics().factorizations == 3);
}
