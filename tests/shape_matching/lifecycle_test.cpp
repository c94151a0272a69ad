// What a simulation object does over its life: set_options() may switch the
// goal mode after compute(), a moved-from object is empty and says so, the
// accessors are safe for any index, and messages show the values given.
#include <catch2/catch.hpp>

#include <string>
#include <utility>
#include <vector>

#include <deform/clusters.hpp>
#include <deform/shape_matching_implicit.hpp>

namespace {

using Sim = deform::ShapeMatchingImplicit<double, 3>;

Eigen::MatrixXd twisted(const Eigen::MatrixXd& X) {
  Eigen::MatrixXd Y = X;
  for (Eigen::Index i = 0; i < X.rows(); ++i) {
    const double a = 2.0 * X(i, 1), c = std::cos(a), s = std::sin(a);
    Y(i, 0) = c * X(i, 0) - s * X(i, 2);
    Y(i, 2) = s * X(i, 0) + c * X(i, 2);
  }
  return Y;
}

}  // namespace

TEST_CASE("set_options switches to the Quadratic mode after a Rigid compute") {
  const Eigen::MatrixXd X = deform::lattice_points<3>(Eigen::Vector3i(4, 4, 4), 0.1);
  const Eigen::VectorXd m = Eigen::VectorXd::Ones(X.rows());
  for (auto integrator : {deform::ShapeMatchingIntegrator::Explicit, deform::ShapeMatchingIntegrator::Implicit}) {
    for (bool lattice : {false, true}) {
      INFO("integrator " << static_cast<int>(integrator) << ", lattice " << lattice);
      deform::ShapeMatchingOptions rigid;
      rigid.integrator = integrator;
      rigid.stiffness = integrator == deform::ShapeMatchingIntegrator::Explicit ? 0.5 : 1e4;
      rigid.gravity = {0, 0, 0};
      deform::ShapeMatchingOptions quad = rigid;
      quad.mode = deform::ShapeMatchingMode::Quadratic;
      Sim switched, direct;
      std::vector<std::vector<int>> clusters;
      REQUIRE(deform::lattice_clusters(X, 0.1, 1, clusters).ok());
      if (lattice) {
        switched.compute_lattice(X, m, 0.1, 1, rigid);
        direct.compute_lattice(X, m, 0.1, 1, quad);
      } else {
        switched.compute(X, m, clusters, rigid);
        direct.compute(X, m, clusters, quad);
      }
      REQUIRE(switched.info().ok());
      REQUIRE(direct.info().ok());
      REQUIRE(switched.set_options(quad).ok());
      for (Sim* s : {&switched, &direct}) {
        REQUIRE(s->set_positions(twisted(X)).ok());
        for (int k = 0; k < 5; ++k) REQUIRE(s->step(0.01).status.ok());
      }
      CHECK(switched.positions() == direct.positions());
      CHECK(switched.velocities() == direct.velocities());
    }
  }
}

TEST_CASE("a moved-from simulation is empty and says so") {
  const Eigen::MatrixXd X = deform::lattice_points<3>(Eigen::Vector3i(3, 3, 3), 0.1);
  deform::ShapeMatchingOptions o;
  o.integrator = deform::ShapeMatchingIntegrator::Implicit;
  o.stiffness = 1e4;
  Sim a, twin;  // move only (it owns a factor): the twin is computed alike
  REQUIRE(a.compute_lattice(X, Eigen::VectorXd::Ones(27), 0.1, 1, o).info().ok());
  REQUIRE(twin.compute_lattice(X, Eigen::VectorXd::Ones(27), 0.1, 1, o).info().ok());
  Sim b(std::move(a));
  Sim c;
  c = std::move(b);
  for (Sim* gone : {&a, &b}) {
    CHECK(gone->info().code() == deform::StatusCode::NotInitialized);
    CHECK(gone->num_particles() == 0);
    CHECK(gone->num_clusters() == 0);
    CHECK(gone->step(0.01).status.code() == deform::StatusCode::NotInitialized);
    CHECK(gone->set_options(o).code() == deform::StatusCode::NotInitialized);
  }
  // the target carries on exactly as the twin does
  REQUIRE(c.info().ok());
  for (int k = 0; k < 3; ++k) {
    REQUIRE(c.step(0.01).status.ok());
    REQUIRE(twin.step(0.01).status.ok());
  }
  CHECK(c.positions() == twin.positions());
  // and a moved-from object can be computed again
  REQUIRE(a.compute_lattice(X, Eigen::VectorXd::Ones(27), 0.1, 1, o).info().ok());
  CHECK(a.step(0.01).status.ok());
}

TEST_CASE("rotation of a cluster index out of range is the identity") {
  deform::ShapeMatching<double, 3> sim;
  CHECK(sim.rotation(0) == Eigen::Matrix3d::Identity());
  const Eigen::MatrixXd X = deform::lattice_points<3>(Eigen::Vector3i(2, 2, 2), 0.1);
  REQUIRE(sim.compute_lattice(X, Eigen::VectorXd::Ones(8), 0.1, 1).info().ok());
  CHECK(sim.rotation(-1) == Eigen::Matrix3d::Identity());
  CHECK(sim.rotation(sim.num_clusters()) == Eigen::Matrix3d::Identity());
}

TEST_CASE("messages show tiny values with their exponent") {
  const Eigen::MatrixXd X = deform::lattice_points<3>(Eigen::Vector3i(2, 2, 2), 0.1);
  deform::ShapeMatching<double, 3> sim;
  REQUIRE(sim.compute_lattice(X, Eigen::VectorXd::Ones(8), 0.1, 1).info().ok());
  const std::string dt_message = sim.step(1e-200).status.message();
  CHECK(dt_message.find("1e-200") != std::string::npos);
  deform::ShapeMatching<float, 3> single;
  Eigen::VectorXd m = Eigen::VectorXd::Ones(8);
  m(3) = 1e-50;  // positive, but 0 in float
  const std::string mass_message = single.compute_lattice(X, m, 0.1, 1).info().message();
  CHECK(mass_message.find("particle 3") != std::string::npos);
  CHECK(mass_message.find("1e-50") != std::string::npos);
}
