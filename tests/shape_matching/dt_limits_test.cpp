// Regression tests from fuzzing: a dt whose square under- or overflows used
// to leave NaN positions behind an Ok status.
#include <catch2/catch.hpp>

#include <deform/shape_matching_implicit.hpp>

TEST_CASE("step rejects a dt whose square under- or overflows and keeps the state") {
  Eigen::MatrixXd X(4, 3);
  X << 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1;
  for (auto integrator : {deform::ShapeMatchingIntegrator::Explicit, deform::ShapeMatchingIntegrator::Implicit}) {
    deform::ShapeMatchingOptions opt;
    opt.integrator = integrator;
    opt.ground = true;
    deform::ShapeMatchingImplicit<double, 3> sim;
    sim.compute(X, Eigen::VectorXd::Ones(4), {{0, 1, 2, 3}, {0, 0, 1}}, opt);
    REQUIRE(sim.info().ok());
    REQUIRE(sim.step(0.01).status.ok());
    const auto x = sim.positions();
    const auto v = sim.velocities();
    for (double dt : {1e-300, 1e300}) {
      const deform::ShapeMatchingStepResult r = sim.step(dt);
      CHECK(r.status.code() == deform::StatusCode::InvalidInput);
      CHECK(r.status.message().find("dt") != std::string::npos);
      CHECK(sim.positions() == x);
      CHECK(sim.velocities() == v);
    }
    CHECK(sim.step(0.01).status.ok());
    CHECK(sim.positions().allFinite());
  }
}
