// Anderson acceleration of the implicit step (ShapeMatchingAcceleration::
// Anderson): it converges to the plain iteration's step, gets nearer to it in
// the same number of iterations, and keeps what the plain iteration keeps: the
// potential falls with max_iterations, free flight keeps its momentum, the
// result does not depend on the thread count. Where there is no potential to
// guard (Linear goals, a pushing contact) it iterates plainly.
#include <catch2/catch.hpp>

#include <cmath>
#include <limits>
#include <vector>

#include "deform/clusters.hpp"
#include "deform/shape_matching_implicit.hpp"
#include "deform_test/twisted_block.hpp"

namespace {

using deform::ShapeMatchingAcceleration;
using deform::ShapeMatchingSolver;
constexpr double kSpacing = 0.1;
constexpr double kDt = 1.0 / 30;

Eigen::MatrixXd twisted(int n, double angle, Eigen::MatrixXd& rest) {
  return deform_test::twisted_block(n, angle, kSpacing, rest);
}

deform::ShapeMatchingOptions implicit(ShapeMatchingSolver solver, ShapeMatchingAcceleration acceleration) {
  deform::ShapeMatchingOptions o;
  o.integrator = deform::ShapeMatchingIntegrator::Implicit;
  o.stiffness = 1e5;
  o.threads = 1;
  o.solver = solver;
  o.acceleration = acceleration;
  o.gravity = {{0, 0, 0}};
  return o;
}

struct Step {
  Eigen::MatrixXd x;
  deform::ShapeMatchingStepResult result;
};

/// One step of the twisted block (n^3, lattice clusters) from rest velocities.
template <class Scalar = double>
Step one_step(const deform::ShapeMatchingOptions& o, int n = 7, double angle = 1.0, bool pins = false) {
  Eigen::MatrixXd rest;
  const Eigen::MatrixXd start = twisted(n, angle, rest);
  deform::ShapeMatchingImplicit<Scalar, 3> sim;
  const Eigen::VectorXd m = Eigen::VectorXd::LinSpaced(rest.rows(), 1.0, 2.0);
  REQUIRE(sim.compute_lattice(rest, m, kSpacing, 1, o).info().ok());
  REQUIRE(sim.set_positions(start).ok());
  if (pins)
    for (int i = 0; i < n * n; i += 3) REQUIRE(sim.pin(i, start.row(i).transpose().template cast<Scalar>()).ok());
  Step s;
  s.result = sim.step(kDt);
  REQUIRE(s.result.status.ok());
  s.x = sim.positions().template cast<double>();
  return s;
}

double diagonal(int n) { return std::sqrt(3.0) * kSpacing * (n - 1); }

/// The step converged far past any default (the plain iteration).
Eigen::MatrixXd converged_step(ShapeMatchingSolver solver, bool pins = false) {
  auto o = implicit(solver, ShapeMatchingAcceleration::None);
  o.max_iterations = 3000;
  o.tolerance = 1e-13;
  o.cg_iterations = 40;
  return one_step(o, 7, 1.0, pins).x;
}

}  // namespace

TEST_CASE("Anderson converges to the plain iteration's implicit step", "[shape_matching_implicit]") {
  for (ShapeMatchingSolver solver : {ShapeMatchingSolver::Direct, ShapeMatchingSolver::ConjugateGradient})
    for (bool pins : {false, true}) {
      INFO((solver == ShapeMatchingSolver::Direct ? "direct" : "CG") << (pins ? ", pinned bottom rows" : ""));
      auto o = implicit(solver, ShapeMatchingAcceleration::Anderson);
      o.max_iterations = 500;
      o.tolerance = 1e-12;
      o.cg_iterations = 40;
      const Step s = one_step(o, 7, 1.0, pins);
      CHECK(s.result.converged);
      CHECK((s.x - converged_step(solver, pins)).rowwise().norm().maxCoeff() <= 1e-8 * diagonal(7));
    }
}

TEST_CASE("Anderson gets nearer to the converged step than plain iterations of the same count", "[shape_matching_implicit]") {
  for (ShapeMatchingSolver solver : {ShapeMatchingSolver::Direct, ShapeMatchingSolver::ConjugateGradient}) {
    const Eigen::MatrixXd ref = converged_step(solver);
    for (int iterations : {8, 12}) {
      INFO((solver == ShapeMatchingSolver::Direct ? "direct" : "CG") << ", " << iterations << " iterations");
      auto o = implicit(solver, ShapeMatchingAcceleration::None);
      o.max_iterations = iterations;
      o.tolerance = 0;
      const double plain = (one_step(o).x - ref).rowwise().norm().maxCoeff();
      o.acceleration = ShapeMatchingAcceleration::Anderson;
      const Step aa = one_step(o);
      const double accelerated = (aa.x - ref).rowwise().norm().maxCoeff();
      CHECK(accelerated < 0.5 * plain);
      CHECK(aa.result.rejected_accelerations < iterations);
    }
  }
}

TEST_CASE("with Anderson the step's potential never rises with max_iterations", "[shape_matching_implicit]") {
  const int n = 6;
  for (ShapeMatchingSolver solver : {ShapeMatchingSolver::Direct, ShapeMatchingSolver::ConjugateGradient}) {
    INFO((solver == ShapeMatchingSolver::Direct ? "direct" : "CG"));
    Eigen::MatrixXd rest;
    const Eigen::MatrixXd start = twisted(n, 1.5, rest);
    auto o = implicit(solver, ShapeMatchingAcceleration::Anderson);
    o.tolerance = 0;
    o.cg_iterations = 2;
    double previous = std::numeric_limits<double>::infinity();
    for (int iterations = 1; iterations <= 16; ++iterations) {
      deform::ShapeMatchingImplicit<double, 3> sim;
      o.max_iterations = iterations;
      REQUIRE(sim.compute_lattice(rest, Eigen::VectorXd::Ones(rest.rows()), kSpacing, 1, o).info().ok());
      REQUIRE(sim.set_positions(start).ok());
      const auto r = sim.step(kDt);
      REQUIRE(r.status.ok());
      const double inertia = 0.5 / (kDt * kDt) * (sim.positions() - start).rowwise().squaredNorm().sum();
      const double potential = inertia + sim.elastic_energy();
      INFO("iterations " << iterations);
      CHECK(potential <= previous * (1 + 1e-12));
      previous = potential;
    }
  }
}

TEST_CASE("Anderson steps keep linear momentum in free flight", "[shape_matching_implicit]") {
  for (ShapeMatchingSolver solver : {ShapeMatchingSolver::Direct, ShapeMatchingSolver::ConjugateGradient}) {
    INFO((solver == ShapeMatchingSolver::Direct ? "direct" : "CG"));
    const int n = 6;
    Eigen::MatrixXd rest;
    const Eigen::MatrixXd start = twisted(n, 0.8, rest);
    auto o = implicit(solver, ShapeMatchingAcceleration::Anderson);
    o.max_iterations = 10;
    deform::ShapeMatchingImplicit<double, 3> sim;
    const Eigen::VectorXd m = Eigen::VectorXd::LinSpaced(rest.rows(), 1.0, 3.0);
    REQUIRE(sim.compute_lattice(rest, m, kSpacing, 1, o).info().ok());
    REQUIRE(sim.set_positions(start).ok());
    Eigen::MatrixXd v = Eigen::MatrixXd::Zero(rest.rows(), 3);
    v.col(0).setConstant(0.3);
    v.col(2) = 0.2 * rest.col(1);  // a shear: the momentum is (0.3 sum m, 0, 0.2 sum m y)
    REQUIRE(sim.set_velocities(v).ok());
    const Eigen::RowVector3d p0 = m.transpose() * v;
    for (int s = 0; s < 5; ++s) REQUIRE(sim.step(kDt).status.ok());
    const Eigen::RowVector3d p1 = m.transpose() * sim.velocities();
    CHECK((p1 - p0).norm() <= 1e-9 * p0.norm());
  }
}

TEST_CASE("Anderson steps are the same on one and two threads", "[shape_matching_implicit]") {
  auto o = implicit(ShapeMatchingSolver::ConjugateGradient, ShapeMatchingAcceleration::Anderson);
  o.max_iterations = 12;
  o.tolerance = 0;
  const Step one = one_step(o);
  o.threads = 2;
  const Step two = one_step(o);
  CHECK(one.result.rejected_accelerations == two.result.rejected_accelerations);
  CHECK((one.x - two.x).rowwise().norm().maxCoeff() <= 1e-11 * diagonal(7));
}

TEST_CASE("Anderson works in float", "[shape_matching_implicit]") {
  auto o = implicit(ShapeMatchingSolver::ConjugateGradient, ShapeMatchingAcceleration::None);
  o.max_iterations = 300;
  o.tolerance = 0;
  o.cg_iterations = 40;
  const Eigen::MatrixXd ref = one_step<float>(o, 6).x;
  o.acceleration = ShapeMatchingAcceleration::Anderson;
  o.max_iterations = 100;
  const Step s = one_step<float>(o, 6);
  CHECK((s.x - ref).rowwise().norm().maxCoeff() <= 1e-4 * diagonal(6));
}

TEST_CASE("without a potential to guard, Anderson iterates plainly", "[shape_matching_implicit]") {
  SECTION("Linear goals") {
    auto o = implicit(ShapeMatchingSolver::Direct, ShapeMatchingAcceleration::None);
    o.mode = deform::ShapeMatchingMode::Linear;
    o.max_iterations = 6;
    o.tolerance = 0;
    const Step plain = one_step(o);
    o.acceleration = ShapeMatchingAcceleration::Anderson;
    const Step aa = one_step(o);
    CHECK(aa.x == plain.x);
    CHECK(aa.result.rejected_accelerations == 0);
  }
  SECTION("a contact that pushes from the first iteration") {
    // a block resting on the ground, gravity on: the first global step pushes
    const int n = 5;
    const Eigen::MatrixXd rest = deform::lattice_points<3>(Eigen::Vector3i(n, n, n), kSpacing);
    auto o = implicit(ShapeMatchingSolver::Direct, ShapeMatchingAcceleration::None);
    o.gravity = {{0, -9.81, 0}};
    o.ground = true;
    o.friction = 0.5;
    o.max_iterations = 8;
    o.tolerance = 0;
    auto run = [&](ShapeMatchingAcceleration acceleration) {
      o.acceleration = acceleration;
      deform::ShapeMatchingImplicit<double, 3> sim;
      REQUIRE(sim.compute_lattice(rest, Eigen::VectorXd::Ones(rest.rows()), kSpacing, 1, o).info().ok());
      for (int s = 0; s < 3; ++s) {
        const auto r = sim.step(kDt);
        REQUIRE(r.status.ok());
        CHECK(r.contacts > 0);
        CHECK(r.rejected_accelerations == 0);
      }
      return Eigen::MatrixXd(sim.positions());
    };
    CHECK(run(ShapeMatchingAcceleration::Anderson) == run(ShapeMatchingAcceleration::None));
  }
}

TEST_CASE("a bad anderson_window is refused and the state kept", "[shape_matching_implicit]") {
  Eigen::MatrixXd rest;
  const Eigen::MatrixXd start = twisted(4, 0.5, rest);
  auto o = implicit(ShapeMatchingSolver::Direct, ShapeMatchingAcceleration::Anderson);
  deform::ShapeMatchingImplicit<double, 3> sim;
  REQUIRE(sim.compute_lattice(rest, Eigen::VectorXd::Ones(rest.rows()), kSpacing, 1, o).info().ok());
  REQUIRE(sim.set_positions(start).ok());
  REQUIRE(sim.step(kDt).status.ok());
  const Eigen::MatrixXd x = sim.positions();
  for (int window : {0, 17}) {
    auto bad = o;
    bad.anderson_window = window;
    const deform::Status s = sim.set_options(bad);
    CHECK(s.code() == deform::StatusCode::InvalidInput);
    CHECK(s.message().find("anderson_window") != std::string::npos);
    CHECK(sim.options().anderson_window == o.anderson_window);
    CHECK(sim.positions() == x);
  }
  CHECK(sim.step(kDt).status.ok());
}
