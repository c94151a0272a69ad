// Regression tests from an adversarial review: a failed step keeps every
// piece of state (rotations, plastic rest state), float Scalar rejects input
// that is finite only in double, and the lattice clusters and the fast
// summation agree on the cells.
#include <catch2/catch.hpp>

#include <deform/clusters.hpp>
#include <deform/shape_matching_implicit.hpp>

#include <Eigen/Geometry>

namespace {

Eigen::MatrixXd unit_box() {
  Eigen::MatrixXd X(8, 3);
  for (int i = 0; i < 8; ++i) X.row(i) << (i & 1), (i >> 1 & 1), (i >> 2 & 1);
  return X;
}

deform::ShapeMatchingOptions no_gravity() {
  deform::ShapeMatchingOptions o;
  o.gravity = {0, 0, 0};
  return o;
}

const std::vector<std::vector<int>> kWholeBox{{0, 1, 2, 3, 4, 5, 6, 7}};

// A step that fails: one particle so fast that its new position overflows.
void failing_step(deform::ShapeMatchingImplicit<double, 3>& sim) {
  Eigen::MatrixXd v = Eigen::MatrixXd::Zero(8, 3);
  v(0, 0) = 1e300;
  REQUIRE(sim.set_velocities(v).ok());
  REQUIRE(sim.step(1e10).status.code() == deform::StatusCode::NumericalIssue);
}

}  // namespace

TEST_CASE("a failed step keeps the plastic rest state and the rotations") {
  for (auto integrator : {deform::ShapeMatchingIntegrator::Explicit, deform::ShapeMatchingIntegrator::Implicit}) {
    INFO("integrator " << static_cast<int>(integrator));
    deform::ShapeMatchingOptions o = no_gravity();
    o.integrator = integrator;
    o.plasticity = true;
    o.mode = deform::ShapeMatchingMode::Linear;
    Eigen::MatrixXd stretched = unit_box();
    stretched.col(0) *= 1.5;
    stretched = stretched * Eigen::AngleAxisd(0.5, Eigen::Vector3d::UnitZ()).toRotationMatrix().transpose();
    deform::ShapeMatchingImplicit<double, 3> sim, twin;
    for (auto* s : {&sim, &twin}) {
      s->compute(unit_box(), Eigen::VectorXd::Ones(8), kWholeBox, o);
      REQUIRE(s->info().ok());
      REQUIRE(s->set_positions(stretched).ok());
      REQUIRE(s->step(0.01).status.ok());
    }
    const Eigen::Matrix3d R = sim.rotation(0);
    const Eigen::MatrixXd x = sim.positions(), v = sim.velocities();
    failing_step(sim);
    CHECK(sim.rotation(0) == R);
    CHECK(sim.positions() == x);
    REQUIRE(sim.set_velocities(v).ok());
    for (int t = 0; t < 3; ++t) {
      REQUIRE(sim.step(0.01).status.ok());
      REQUIRE(twin.step(0.01).status.ok());
    }
    // The previous code had let the failed step creep the rest state: 0.44 apart.
    CHECK(sim.positions() == twin.positions());
  }
}

TEST_CASE("float shape matching rejects input that is finite only in double") {
  deform::ShapeMatchingImplicit<float, 3> sim;
  Eigen::MatrixXd X = unit_box();
  X(3, 0) = 1e39;
  sim.compute(X, Eigen::VectorXd::Ones(8), kWholeBox, no_gravity());
  CHECK(sim.info().code() == deform::StatusCode::InvalidInput);
  CHECK(sim.info().message().find("particle 3") != std::string::npos);
  for (double m : {1e-50, 1e39}) {
    Eigen::VectorXd masses = Eigen::VectorXd::Ones(8);
    masses(5) = m;
    sim.compute(unit_box(), masses, kWholeBox, no_gravity());
    CHECK(sim.info().code() == deform::StatusCode::InvalidInput);
    CHECK(sim.info().message().find("mass of particle 5") != std::string::npos);
  }
  sim.compute(unit_box(), Eigen::VectorXd::Ones(8), kWholeBox, no_gravity());
  REQUIRE(sim.info().ok());
  const Eigen::MatrixXf x = sim.positions();
  for (double dt : {1e20, 1e-40}) {
    const deform::ShapeMatchingStepResult r = sim.step(dt);
    CHECK(r.status.code() == deform::StatusCode::InvalidInput);
    CHECK(r.status.message().find("dt") != std::string::npos);
    CHECK(sim.positions() == x);
  }
  Eigen::MatrixXd P = unit_box();
  P(2, 1) = -1e39;
  CHECK(sim.set_positions(P).code() == deform::StatusCode::InvalidInput);
  CHECK(sim.positions() == x);
}

TEST_CASE("float shape matching rejects options that are finite only in double, naming them") {
  struct Case {
    const char* name;
    void (*set)(deform::ShapeMatchingOptions&);
  };
  const Case cases[] = {
      {"gravity", [](deform::ShapeMatchingOptions& o) { o.gravity = {0, -1e39, 0}; }},
      {"ground_height", [](deform::ShapeMatchingOptions& o) { o.ground = true, o.ground_height = 1e39; }},
      {"stiffness", [](deform::ShapeMatchingOptions& o) {
         o.integrator = deform::ShapeMatchingIntegrator::Implicit;
         o.stiffness = 1e39;
       }},
      {"plane 0", [](deform::ShapeMatchingOptions& o) { o.planes = {{{{0, 1, 0}}, 1e39}}; }},
  };
  deform::ShapeMatchingImplicit<float, 3> sim;
  REQUIRE(sim.compute(unit_box(), Eigen::VectorXd::Ones(8), kWholeBox, no_gravity()).info().ok());
  for (const Case& c : cases) {
    INFO(c.name);
    deform::ShapeMatchingOptions o = no_gravity();
    c.set(o);
    const deform::Status s = sim.set_options(o);
    CHECK(s.code() == deform::StatusCode::InvalidInput);
    CHECK(s.message().find(c.name) != std::string::npos);
    deform::ShapeMatchingImplicit<float, 3> fresh;
    CHECK(fresh.compute(unit_box(), Eigen::VectorXd::Ones(8), kWholeBox, o).info().code() ==
          deform::StatusCode::InvalidInput);
  }
}

TEST_CASE("a plane normal too long or too short for float is normalised in double") {
  for (double length : {1e30, 1e-30}) {
    INFO("normal length " << length);
    deform::ShapeMatchingOptions o;
    o.stiffness = 0.5;
    o.planes = {{{{0, length, 0}}, 0}};
    deform::ShapeMatching<float, 3> sim;
    Eigen::MatrixXd X = unit_box();
    X.col(1).array() += 0.5;
    REQUIRE(sim.compute(X, Eigen::VectorXd::Ones(8), kWholeBox, o).info().ok());
    for (int k = 0; k < 120; ++k) REQUIRE(sim.step(1.0 / 60).status.ok());
    CHECK(sim.positions().col(1).minCoeff() > -1e-4f);  // resting on the plane y = 0
  }
  deform::ShapeMatchingOptions o;
  o.planes = {{{{0, 1e200, 0}}, 0}};  // its squared length overflows in double
  deform::ShapeMatching<double, 3> sim;
  CHECK(sim.compute(unit_box(), Eigen::VectorXd::Ones(8), kWholeBox, o).info().ok());
}

TEST_CASE("lattice clusters: cell indices that would overflow are an error") {
  std::vector<std::vector<int>> clusters{{7}};
  Eigen::MatrixXd X(2, 3);
  X << 0, 0, 0, 1e30, 0, 0;
  CHECK(deform::lattice_clusters(X, 1.0, 1, clusters).code() == deform::StatusCode::InvalidInput);
  CHECK(deform::lattice_clusters(unit_box(), 1e-300, 1, clusters).code() == deform::StatusCode::InvalidInput);
  X << -1e300, 0, 0, 1e300, 0, 0;  // the span itself overflows
  CHECK(deform::lattice_clusters(X, 1.0, 1, clusters).code() == deform::StatusCode::InvalidInput);
  CHECK(clusters == std::vector<std::vector<int>>{{7}});  // untouched
}

TEST_CASE("float compute_lattice snaps particles to the cells its clusters used") {
  // 1.5 - 1e-9 rounds to cell 1 in double and to cell 2 once cast to float.
  Eigen::MatrixXd X(9, 3);
  const double xs[3] = {0.0, 1.5 - 1e-9, 3.0};
  for (int j = 0, k = 0; j < 3; ++j)
    for (int i = 0; i < 3; ++i) X.row(k++) << xs[i], j, 0;
  deform::ShapeMatchingImplicit<float, 3> sim;
  sim.compute_lattice(X, Eigen::VectorXd::Ones(9), 1.0, 1, no_gravity());
  REQUIRE(sim.info().ok());
  REQUIRE(sim.uses_fast_summation());
  for (int t = 0; t < 10; ++t) REQUIRE(sim.step(0.01).status.ok());
  // At rest it stays at rest; the previous code moved it 262.
  CHECK((sim.positions() - sim.rest_positions()).cwiseAbs().maxCoeff() <= 1e-5f);
}
