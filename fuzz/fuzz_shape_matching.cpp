// Fuzz target: ShapeMatching::compute + step (particles, masses, clusters,
// dt, integrator, mode). Invariants: nothing crashes, hangs or throws; a failed
// compute or step leaves the previous state (positions, velocities) bit-for-bit
// unchanged; a successful step leaves finite positions.
#include <deform/shape_matching_implicit.hpp>

#include <cstdint>
#include <vector>

#include "fuzz_check.hpp"
#include "fuzz_input.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  FuzzInput in(data, size);
  deform::ShapeMatchingImplicit<double, 3> sim;
  {
    // A good state first: a unit tetrahedron in one cluster.
    Eigen::MatrixXd X(4, 3);
    X << 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1;
    sim.compute(X, Eigen::VectorXd::Ones(4), {{0, 1, 2, 3}});
    FUZZ_CHECK(sim.info().ok());
    FUZZ_CHECK(sim.step(0.01).status.ok());
  }
  const auto good_x = sim.positions();
  const auto good_v = sim.velocities();

  const int n = in.integer(0, 20);
  Eigen::MatrixXd X(n, 3);
  for (int i = 0; i < n; ++i)
    for (int d = 0; d < 3; ++d) X(i, d) = in.coordinate();
  Eigen::VectorXd m(n);
  for (int i = 0; i < n; ++i) m(i) = in.byte() % 16 == 0 ? in.coordinate() : 0.1 + in.byte() / 64.0;
  std::vector<std::vector<int>> clusters(static_cast<size_t>(in.integer(0, 6)));
  for (auto& c : clusters) {
    c.resize(static_cast<size_t>(in.integer(0, 8)));
    for (int& i : c) i = in.integer(-1, n);
  }
  deform::ShapeMatchingOptions options;
  options.integrator = in.byte() % 2 ? deform::ShapeMatchingIntegrator::Implicit
                                     : deform::ShapeMatchingIntegrator::Explicit;
  options.mode = static_cast<deform::ShapeMatchingMode>(in.byte() % 3);
  options.ground = in.byte() % 2;
  options.friction = in.byte() % 4 == 0 ? in.coordinate() : in.byte() / 128.0;  // Coulomb mu, sometimes out of range
  if (in.byte() % 2) {  // a contact plane, its normal sometimes degenerate
    deform::ShapeMatchingContactPlane plane;
    for (double& c : plane.normal) c = in.byte() % 8 == 0 ? in.coordinate() : in.byte() / 64.0 - 2.0;
    plane.offset = in.byte() / 32.0 - 4.0;
    options.planes.push_back(plane);
  }
  options.max_iterations = in.integer(1, 6);
  options.solver = static_cast<deform::ShapeMatchingSolver>(in.byte() % 3);  // Auto, Direct, ConjugateGradient
  options.cg_iterations = in.integer(0, 6);                                   // 0 is refused
  options.acceleration = static_cast<deform::ShapeMatchingAcceleration>(in.byte() % 3);  // None, Chebyshev, Anderson
  options.anderson_window = in.integer(0, 17);                                // 0 and 17 are refused

  sim.compute(X, m, clusters, options);
  if (!sim.info().ok()) {
    FUZZ_CHECK(!sim.info().message().empty());
    FUZZ_CHECK(sim.positions() == good_x && sim.velocities() == good_v);
    return 0;
  }
  const int steps = in.integer(1, 10);
  for (int s = 0; s < steps; ++s) {
    const double dt = in.byte() % 8 == 0 ? in.coordinate() : 1.0 / (10 + in.byte());
    const auto x = sim.positions();
    const auto v = sim.velocities();
    const deform::ShapeMatchingStepResult r = sim.step(dt);
    if (!r.status.ok()) {
      FUZZ_CHECK(!r.status.message().empty());
      FUZZ_CHECK(sim.positions() == x && sim.velocities() == v);
    } else {
      FUZZ_CHECK(sim.positions().allFinite());
    }
  }
  return 0;
}
