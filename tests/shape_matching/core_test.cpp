// ShapeMatching: bad input, degenerate clusters, momentum in free flight, the
// implicit factor's reuse and energy, resting contact and sleeping, pins and
// plasticity, the cluster builders, 2D float, the lattice fast summation, and
// a body at rest far from the origin.
#include <catch2/catch.hpp>

#include <Eigen/Geometry>
#include <cmath>
#include <random>

#include "deform/clusters.hpp"
#include "deform/mesh/generators.hpp"
#include "deform/shape_matching_implicit.hpp"

using SM = deform::ShapeMatchingImplicit<double, 3>;
using Mat3 = Eigen::Matrix3d;
using Vec3 = Eigen::Vector3d;
using deform::ShapeMatchingOptions;

namespace {

ShapeMatchingOptions free_flight() {
  ShapeMatchingOptions o;
  o.gravity = {{0, 0, 0}};
  o.threads = 1;
  return o;
}

Eigen::MatrixXd box_points(int nx, int ny, int nz, double h) {
  return deform::lattice_points<3>(Eigen::Vector3i(nx, ny, nz), h);
}

Vec3 linear_momentum(const SM& s, const Eigen::VectorXd& m) {
  return (s.velocities().transpose() * m);
}
Vec3 angular_momentum(const SM& s, const Eigen::VectorXd& m) {
  Vec3 L = Vec3::Zero();
  for (int i = 0; i < s.num_particles(); ++i)
    L += m(i) * Vec3(s.positions().row(i)).cross(Vec3(s.velocities().row(i)));
  return L;
}

// Largest change of a pairwise distance against the rest shape.
double shape_error(const SM& s) {
  double e = 0;
  const auto& X = s.positions();
  const auto& X0 = s.rest_positions();
  for (int i = 0; i < X.rows(); ++i)
    for (int j = i + 1; j < X.rows(); ++j)
      e = std::max(e, std::abs((X.row(i) - X.row(j)).norm() - (X0.row(i) - X0.row(j)).norm()));
  return e;
}

}  // namespace

TEST_CASE("bad input gives a clear status and keeps the state", "[shape_matching]") {
  const Eigen::MatrixXd X = box_points(2, 2, 2, 1.0);
  const Eigen::VectorXd m = Eigen::VectorXd::Ones(8);
  std::vector<std::vector<int>> cl{{0, 1, 2, 3, 4, 5, 6, 7}};
  SM s;
  CHECK(s.info().code() == deform::StatusCode::NotInitialized);
  CHECK(s.step(0.01).status.code() == deform::StatusCode::NotInitialized);
  s.compute(X, m, cl, free_flight());
  REQUIRE(s.info().ok());
  Eigen::MatrixXd V = Eigen::MatrixXd::Zero(8, 3);
  V(0, 0) = 1;
  REQUIRE(s.set_velocities(V).ok());
  REQUIRE(s.step(0.01).status.ok());
  const Eigen::MatrixXd P = s.positions();

  auto expect_bad = [&](const deform::Status& st, const std::string& needle) {
    CHECK(st.code() == deform::StatusCode::InvalidInput);
    CHECK_THAT(st.message(), Catch::Contains(needle));
    CHECK(s.positions() == P);
    CHECK(s.num_particles() == 8);
  };
  std::vector<std::vector<int>> out_of_range{{0, 1}, {2, 9}};
  expect_bad(s.compute(X, m, out_of_range, free_flight()).info(), "cluster 1");
  expect_bad(s.compute(X, m, {{0, 1}, {}}, free_flight()).info(), "cluster 1 is empty");
  Eigen::VectorXd bad = m;
  bad(3) = 0;
  expect_bad(s.compute(X, bad, cl, free_flight()).info(), "particle 3");
  bad(3) = -1;
  expect_bad(s.compute(X, bad, cl, free_flight()).info(), "particle 3");
  bad(3) = std::nan("");
  expect_bad(s.compute(X, bad, cl, free_flight()).info(), "particle 3");
  Eigen::MatrixXd Xb = X;
  Xb(5, 1) = std::nan("");
  expect_bad(s.compute(Xb, m, cl, free_flight()).info(), "particle 5");
  expect_bad(s.set_positions(Xb), "particle 5");
  expect_bad(s.step(0).status, "dt");
  expect_bad(s.step(-1).status, "dt");
  expect_bad(s.step(std::nan("")).status, "dt");
  expect_bad(s.pin(8), "8");
  ShapeMatchingOptions o = free_flight();
  o.stiffness = 2;  // alpha > 1 for the explicit scheme
  expect_bad(s.compute(X, m, cl, o).info(), "alpha");
  // still usable after all that
  CHECK(s.step(0.01).status.ok());
}

TEST_CASE("degenerate clusters stay finite, proper and recover", "[shape_matching]") {
  std::mt19937 rng(7);
  std::normal_distribution<double> N(0, 1);
  struct Case {
    const char* name;
    Eigen::MatrixXd X;
  };
  std::vector<Case> cases;
  cases.push_back({"coplanar", box_points(3, 3, 1, 1.0)});
  cases.push_back({"collinear", box_points(4, 1, 1, 1.0)});
  cases.push_back({"coincident", Eigen::MatrixXd::Ones(5, 3)});
  cases.push_back({"single", Eigen::MatrixXd::Ones(1, 3)});
  cases.push_back({"two", box_points(2, 1, 1, 1.0)});
  cases.push_back({"inverted", box_points(2, 2, 2, 1.0)});
  for (auto mode : {deform::ShapeMatchingMode::Rigid, deform::ShapeMatchingMode::Linear,
                    deform::ShapeMatchingMode::Quadratic}) {
    for (auto integrator : {deform::ShapeMatchingIntegrator::Explicit, deform::ShapeMatchingIntegrator::Implicit}) {
      for (auto& c : cases) {
        INFO(c.name << " mode " << int(mode) << " integrator " << int(integrator));
        const int n = static_cast<int>(c.X.rows());
        std::vector<int> all(n);
        for (int i = 0; i < n; ++i) all[i] = i;
        ShapeMatchingOptions o = free_flight();
        o.mode = mode;
        o.integrator = integrator;
        o.damping = 20;
        o.stiffness = integrator == deform::ShapeMatchingIntegrator::Explicit ? 0.5 : 1e4;
        SM s;
        s.compute(c.X, Eigen::VectorXd::Ones(n), {all}, o);
        REQUIRE(s.info().ok());
        Eigen::MatrixXd P = c.X;
        if (std::string(c.name) == "inverted") {
          P.col(0) *= -1.0;  // mirror: det Apq < 0
        } else {
          for (int i = 0; i < n; ++i)
            for (int d = 0; d < 3; ++d) P(i, d) += 0.3 * N(rng);
        }
        REQUIRE(s.set_positions(P).ok());
        for (int t = 0; t < 400; ++t) {
          auto r = s.step(1.0 / 60);
          REQUIRE(r.status.ok());
          REQUIRE(s.positions().allFinite());
          REQUIRE(s.rotation(0).determinant() == Approx(1.0).margin(1e-9));
          REQUIRE((s.rotation(0) * s.rotation(0).transpose() - Mat3::Identity()).norm() < 1e-9);
        }
        CHECK(shape_error(s) < 1e-3);
      }
    }
  }
}

TEST_CASE("explicit free flight conserves linear and angular momentum", "[shape_matching]") {
  const Eigen::MatrixXd X = box_points(5, 4, 3, 0.1);
  const int n = static_cast<int>(X.rows());
  std::vector<std::vector<int>> cl;
  REQUIRE(deform::lattice_clusters(X, 0.1, 1, cl).ok());
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> U(0.5, 2.0);
  std::normal_distribution<double> N(0, 1);
  Eigen::VectorXd m(n);
  for (int i = 0; i < n; ++i) m(i) = U(rng);
  for (int variant = 0; variant < 5; ++variant) {
    // 0-2: Rigid, Linear, Quadratic on cluster lists; 3-4: Rigid, Linear with lattice fast summation
    const auto mode = static_cast<deform::ShapeMatchingMode>(variant % 3);
    INFO("variant " << variant);
    ShapeMatchingOptions o = free_flight();
    o.mode = mode;
    o.stiffness = 0.7;
    o.threads = 2;
    SM s;
    if (variant < 3) s.compute(X, m, cl, o);
    else s.compute_lattice(X, m, 0.1, 1, o);
    REQUIRE(s.uses_fast_summation() == (variant >= 3));
    REQUIRE(s.info().ok());
    // spin about a tilted axis plus a translation plus noise
    Eigen::MatrixXd V(n, 3);
    const Vec3 w(0.3, 2.0, -1.0), u(0.5, -0.2, 0.1);
    for (int i = 0; i < n; ++i) V.row(i) = (u + w.cross(Vec3(X.row(i))) + 0.2 * Vec3(N(rng), N(rng), N(rng))).transpose();
    REQUIRE(s.set_velocities(V).ok());
    Vec3 p = linear_momentum(s, m), L = angular_momentum(s, m);
    for (int t = 0; t < 200; ++t) {
      REQUIRE(s.step(1.0 / 60).status.ok());
      const Vec3 p1 = linear_momentum(s, m), L1 = angular_momentum(s, m);
      REQUIRE((p1 - p).norm() <= 1e-10 * p.norm());
      REQUIRE((L1 - L).norm() <= 1e-10 * L.norm());
      p = p1, L = L1;
    }
  }
}

TEST_CASE("implicit free oscillation never gains energy", "[shape_matching]") {
  const Eigen::MatrixXd X = box_points(4, 3, 3, 0.1);
  const int n = static_cast<int>(X.rows());
  std::vector<std::vector<int>> cl;
  REQUIRE(deform::lattice_clusters(X, 0.1, 1, cl).ok());
  ShapeMatchingOptions o = free_flight();
  o.integrator = deform::ShapeMatchingIntegrator::Implicit;
  o.stiffness = 1e3;
  o.tolerance = 1e-12;
  o.max_iterations = 200;
  SM s;
  s.compute(X, Eigen::VectorXd::Ones(n), cl, o);
  REQUIRE(s.info().ok());
  Eigen::MatrixXd P = X;
  P.col(0) *= 1.3;  // stretched: released, it oscillates
  REQUIRE(s.set_positions(P).ok());
  Eigen::MatrixXd V = Eigen::MatrixXd::Zero(n, 3);
  for (int i = 0; i < n; ++i) V.row(i) = Vec3(0, 0, 1).cross(Vec3(X.row(i))).transpose();
  REQUIRE(s.set_velocities(V).ok());
  double e = s.energy();
  const double e0 = e;
  for (int t = 0; t < 60; ++t) {
    auto r = s.step(1.0 / 60);
    REQUIRE(r.status.ok());
    const double e1 = s.energy();
    REQUIRE(e1 <= e * (1 + 1e-9));
    e = e1;
  }
  CHECK(e < e0);
}

TEST_CASE("implicit factor is reused until dt, stiffness or pins change", "[shape_matching]") {
  const Eigen::MatrixXd X = box_points(4, 2, 2, 0.1);
  const int n = static_cast<int>(X.rows());
  std::vector<std::vector<int>> cl;
  REQUIRE(deform::lattice_clusters(X, 0.1, 1, cl).ok());
  ShapeMatchingOptions o;
  o.integrator = deform::ShapeMatchingIntegrator::Implicit;
  o.stiffness = 1e4;
  o.max_iterations = 5;
  SM s;
  s.compute(X, Eigen::VectorXd::Ones(n), cl, o);
  REQUIRE(s.info().ok());
  CHECK(s.diagnostics().factorizations == 0);
  for (int t = 0; t < 10; ++t) REQUIRE(s.step(0.01).status.ok());
  CHECK(s.diagnostics().factorizations == 1);
  REQUIRE(s.step(0.02).status.ok());
  CHECK(s.diagnostics().factorizations == 2);
  REQUIRE(s.step(0.02).status.ok());
  CHECK(s.diagnostics().factorizations == 2);
  REQUIRE(s.pin(0).ok());
  const Eigen::RowVector3d p0 = s.positions().row(0);
  REQUIRE(s.step(0.02).status.ok());
  CHECK(s.diagnostics().factorizations == 3);
  CHECK(s.positions().row(0) == p0);
  o.stiffness = 2e4;
  REQUIRE(s.set_options(o).ok());
  REQUIRE(s.step(0.02).status.ok());
  REQUIRE(s.step(0.02).status.ok());
  CHECK(s.diagnostics().factorizations == 4);
}

TEST_CASE("implicit cantilever sag is consistent across dt and iterations", "[shape_matching]") {
  const double h = 0.1;
  const Eigen::MatrixXd X = box_points(10, 2, 2, h);
  const int n = static_cast<int>(X.rows());
  std::vector<std::vector<int>> cl;
  REQUIRE(deform::lattice_clusters(X, h, 1, cl).ok());
  auto sag = [&](double dt, int iters) {
    ShapeMatchingOptions o;
    o.integrator = deform::ShapeMatchingIntegrator::Implicit;
    o.stiffness = 1e4;
    o.damping = 5;
    o.max_iterations = iters;
    o.tolerance = 1e-9;
    SM s;
    s.compute(X, Eigen::VectorXd::Ones(n), cl, o);
    for (int i = 0; i < n; ++i)
      if (X(i, 0) < 0.5 * h) s.pin(i);
    for (int t = 0; t < static_cast<int>(3.0 / dt); ++t) s.step(dt);
    double tip = 0;
    for (int i = 0; i < n; ++i)
      if (X(i, 0) > 8.5 * h) tip = std::min(tip, s.positions()(i, 1) - X(i, 1));
    return tip;
  };
  const double ref = sag(1.0 / 240, 100);
  INFO("reference sag " << ref);
  REQUIRE(ref < -1e-3);
  CHECK(std::abs(sag(1.0 / 30, 100) - ref) < 0.05 * std::abs(ref));
  CHECK(std::abs(sag(1.0 / 60, 200) - ref) < 0.05 * std::abs(ref));
}

TEST_CASE("dropped box rests on the ground and falls asleep", "[shape_matching]") {
  const Eigen::MatrixXd X = (box_points(4, 4, 4, 0.1).rowwise() + Eigen::RowVector3d(0, 0.5, 0)).eval();
  const int n = static_cast<int>(X.rows());
  std::vector<std::vector<int>> cl;
  REQUIRE(deform::lattice_clusters(X, 0.1, 1, cl).ok());
  for (auto integrator : {deform::ShapeMatchingIntegrator::Explicit, deform::ShapeMatchingIntegrator::Implicit}) {
    ShapeMatchingOptions o;
    o.integrator = integrator;
    o.stiffness = integrator == deform::ShapeMatchingIntegrator::Explicit ? 0.8 : 1e5;
    o.ground = true;
    o.friction = 0.5;
    o.damping = 2;
    o.sleeping = integrator == deform::ShapeMatchingIntegrator::Explicit;
    o.sleep_velocity = 5e-3;
    SM s;
    s.compute(X, Eigen::VectorXd::Ones(n), cl, o);
    REQUIRE(s.info().ok());
    int awake = n;
    for (int t = 0; t < 600; ++t) {
      auto r = s.step(1.0 / 60);
      REQUIRE(r.status.ok());
      awake = r.awake_particles;
    }
    CHECK(s.positions().col(1).minCoeff() >= -1e-9);
    CHECK(s.positions().col(1).maxCoeff() < 0.45);
    CHECK(shape_error(s) < 0.05);
    if (o.sleeping) {
      CHECK(awake == 0);
      Eigen::MatrixXd V = Eigen::MatrixXd::Zero(n, 3);
      V(0, 0) = 1;
      REQUIRE(s.set_velocities(V).ok());
      CHECK(s.step(1.0 / 60).awake_particles == n);
    }
  }
}

TEST_CASE("pinned particles hold, plasticity keeps a permanent set", "[shape_matching]") {
  const Eigen::MatrixXd X = box_points(6, 2, 2, 0.1);
  const int n = static_cast<int>(X.rows());
  std::vector<std::vector<int>> cl;
  REQUIRE(deform::lattice_clusters(X, 0.1, 1, cl).ok());
  ShapeMatchingOptions o;
  o.mode = deform::ShapeMatchingMode::Linear;
  o.beta = 0.8;
  o.stiffness = 0.3;
  o.damping = 5;
  o.plasticity = true;
  o.plastic_yield = 0.02;
  SM s;
  s.compute(X, Eigen::VectorXd::Ones(n), cl, o);
  REQUIRE(s.info().ok());
  for (int i = 0; i < n; ++i)
    if (X(i, 0) < 0.05) REQUIRE(s.pin(i).ok());
  for (int t = 0; t < 300; ++t) REQUIRE(s.step(1.0 / 60).status.ok());
  for (int i = 0; i < n; ++i)
    if (X(i, 0) < 0.05) CHECK((s.positions().row(i) - X.row(i)).norm() == 0);
  // release gravity: a plastic beam stays bent
  o.gravity = {{0, 0, 0}};
  REQUIRE(s.set_options(o).ok());
  for (int t = 0; t < 300; ++t) REQUIRE(s.step(1.0 / 60).status.ok());
  double tip = 0;
  for (int i = 0; i < n; ++i) tip = std::min(tip, s.positions()(i, 1) - X(i, 1));
  CHECK(tip < -0.02);
}

TEST_CASE("cluster builders", "[shape_matching]") {
  const Eigen::MatrixXd X = box_points(3, 3, 3, 0.5);
  std::vector<std::vector<int>> cl;
  REQUIRE(deform::lattice_clusters(X, 0.5, 1, cl).ok());
  REQUIRE(cl.size() == 27);
  size_t biggest = 0, smallest = 100;
  for (auto& c : cl) biggest = std::max(biggest, c.size()), smallest = std::min(smallest, c.size());
  CHECK(biggest == 27);
  CHECK(smallest == 8);
  CHECK(deform::lattice_clusters(X, 0.0, 1, cl).code() == deform::StatusCode::InvalidInput);
  // a 2D grid: the 1-ring of an interior vertex of a triangulated grid
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  deform::mesh::make_grid(4, 4, 1.0, 1.0, V, F);
  REQUIRE(deform::kring_clusters(F, static_cast<int>(V.rows()), 1, cl).ok());
  REQUIRE(cl.size() == static_cast<size_t>(V.rows()));
  const int center = 2 * 5 + 2;
  CHECK(cl[center].size() >= 7);  // itself + 6 neighbours in a triangulated grid
  CHECK(std::find(cl[center].begin(), cl[center].end(), center) != cl[center].end());
  REQUIRE(deform::kring_clusters(F, static_cast<int>(V.rows()), 2, cl).ok());
  CHECK(cl[center].size() > 7);
  Eigen::MatrixXi Fbad = F;
  Fbad(3, 1) = 99;
  const auto st = deform::kring_clusters(Fbad, static_cast<int>(V.rows()), 1, cl);
  CHECK(st.code() == deform::StatusCode::InvalidInput);
  CHECK_THAT(st.message(), Catch::Contains("element 3"));
}

TEST_CASE("2D float instantiation steps", "[shape_matching]") {
  deform::ShapeMatchingImplicit<float, 2> s;
  const Eigen::MatrixXf X = deform::lattice_points<2>(Eigen::Vector2i(4, 4), 0.1).cast<float>();
  std::vector<std::vector<int>> cl;
  REQUIRE(deform::lattice_clusters(X, 0.1, 1, cl).ok());
  ShapeMatchingOptions o;
  o.ground = true;
  o.ground_height = -1;
  o.mode = deform::ShapeMatchingMode::Quadratic;
  s.compute(X, Eigen::VectorXf::Ones(16), cl, o);
  REQUIRE(s.info().ok());
  for (int t = 0; t < 200; ++t) REQUIRE(s.step(1.0 / 60).status.ok());
  CHECK(s.positions().col(1).minCoeff() >= -1.0f - 1e-5f);
  o.integrator = deform::ShapeMatchingIntegrator::Implicit;
  o.stiffness = 1e4;
  REQUIRE(s.set_options(o).ok());
  for (int t = 0; t < 50; ++t) REQUIRE(s.step(1.0 / 60).status.ok());
  CHECK(s.positions().allFinite());
}

TEST_CASE("lattice fast summation matches the cluster-list path", "[shape_matching]") {
  const double h = 0.1;
  const Eigen::MatrixXd X = box_points(5, 4, 6, h);
  const int n = static_cast<int>(X.rows());
  for (int w : {1, 2}) {
    std::vector<std::vector<int>> cl;
    REQUIRE(deform::lattice_clusters(X, h, w, cl).ok());
    for (auto integrator : {deform::ShapeMatchingIntegrator::Explicit, deform::ShapeMatchingIntegrator::Implicit}) {
      INFO("w " << w << " integrator " << int(integrator));
      ShapeMatchingOptions o;
      o.integrator = integrator;
      o.stiffness = integrator == deform::ShapeMatchingIntegrator::Explicit ? 0.6 : 1e4;
      o.ground = true;
      o.ground_height = -0.05;
      o.threads = 1;
      SM a, b;
      a.compute(X, Eigen::VectorXd::Ones(n), cl, o);
      b.compute_lattice(X, Eigen::VectorXd::Ones(n), h, w, o);
      REQUIRE(a.info().ok());
      REQUIRE(b.info().ok());
      CHECK_FALSE(a.uses_fast_summation());
      CHECK(b.uses_fast_summation());
      Eigen::MatrixXd P = X;
      P.col(0) *= 1.2;
      REQUIRE(a.set_positions(P).ok());
      REQUIRE(b.set_positions(P).ok());
      REQUIRE(a.pin(2).ok());
      REQUIRE(b.pin(2).ok());
      for (int t = 0; t < 30; ++t) {
        REQUIRE(a.step(1.0 / 60).status.ok());
        REQUIRE(b.step(1.0 / 60).status.ok());
      }
      CHECK((a.positions() - b.positions()).cwiseAbs().maxCoeff() < 1e-9);
    }
  }
  // two particles in one cell: no fast path, same clusters still work
  Eigen::MatrixXd Y = X;
  Y.row(1) = Y.row(0);
  SM c;
  c.compute_lattice(Y, Eigen::VectorXd::Ones(n), h, 1, ShapeMatchingOptions{});
  REQUIRE(c.info().ok());
  CHECK_FALSE(c.uses_fast_summation());
  CHECK(c.step(1.0 / 60).status.ok());
}

namespace {

// A box at rest, no gravity, `offset` from the origin: largest distance from
// the rest positions and largest speed after 20 steps, and the elastic
// energy at the end; every integrator and summation path.
template <class Scalar>
void check_rest_far_away(double offset, double drift_tol, double energy_tol) {
  using Sim = deform::ShapeMatchingImplicit<Scalar, 3>;
  const double h = 0.125;
  const Eigen::MatrixXd X = (box_points(6, 5, 4, h).array() + offset).matrix();
  const int n = static_cast<int>(X.rows());
  std::vector<std::vector<int>> cl;
  REQUIRE(deform::lattice_clusters(X, h, 1, cl).ok());
  for (auto integrator : {deform::ShapeMatchingIntegrator::Explicit, deform::ShapeMatchingIntegrator::Implicit})
    for (auto mode : {deform::ShapeMatchingMode::Rigid, deform::ShapeMatchingMode::Linear})
      for (bool lattice : {false, true}) {
        INFO("offset " << offset << " integrator " << int(integrator) << " mode " << int(mode) << " lattice " << lattice);
        ShapeMatchingOptions o = free_flight();
        o.integrator = integrator;
        o.mode = mode;
        o.stiffness = integrator == deform::ShapeMatchingIntegrator::Explicit ? 0.6 : 1e4;
        Sim s;
        if (lattice) s.compute_lattice(X, Eigen::VectorXd::Ones(n), h, 1, o);
        else s.compute(X, Eigen::VectorXd::Ones(n), cl, o);
        REQUIRE(s.info().ok());
        REQUIRE(s.uses_fast_summation() == lattice);
        for (int t = 0; t < 20; ++t) REQUIRE(s.step(1.0 / 60).status.ok());
        CHECK((s.positions() - s.rest_positions()).cwiseAbs().maxCoeff() <= drift_tol);
        CHECK(s.velocities().cwiseAbs().maxCoeff() <= 60 * drift_tol);
        CHECK(s.elastic_energy() <= energy_tol);
      }
}

}  // namespace

// Centroids summed in absolute coordinates differ from those of the step by
// eps |x|, the rows of the implicit matrix summed to eps, not 0, and its
// solve ran on absolute positions: a float box at rest 1e5 away drifted 0.3
// to 6 in 20 steps and read elastic energies of 0.03 to 3.6e3, and a double
// one 1e7 away drifted 4e-7 (explicit) and 1.4e-6 (implicit).
TEST_CASE("a body at rest far from the origin stays at rest", "[shape_matching]") {
  check_rest_far_away<float>(1e5, 8e-3, 1e-6);  // 8e-3: one float step at 1e5
  check_rest_far_away<double>(1e7, 1e-8, 1e-12);
}
