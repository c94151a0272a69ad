// ARAP on inputs at the edge of the arithmetic, from an adversarial review:
// needle triangles, a float mesh too large to square, an unbounded
// iteration cap.
#include <catch2/catch.hpp>

#include <climits>

#include "arap/arap_fixtures.hpp"

using deform::ArapAcceleration;
using deform::ArapOptions;
using deform::ArapSolver;

TEST_CASE("ARAP: plain solves on needle triangles report the energy of U and never rise") {
  // A 2D grid whose interior vertices are pushed to 1e-11 (then 1e-8) from
  // their left neighbour's rest position: needles, not degenerate at the default tolerance, whose
  // cotangents reach 1e11. The previous code took the energy's quadratic term
  // from the solve there: 1.8e-5 off, and the history rose by 4.7e-6 E0.
  for (double eps : {1e-11, 1e-8}) {
    INFO("eps " << eps);
    Eigen::MatrixXd V;
    Eigen::MatrixXi F;
    deform::mesh::make_grid(10, 4, 2.0, 0.8, V, F);
    const auto h = arap_test::ends(V, 1e-9, 2.0 - 1e-9);
    const Eigen::MatrixXd P = arap_test::targets(V, h, 1e-9, 0.0, 0.7, 2.0).leftCols(2);
    Eigen::MatrixXd V2 = V.leftCols(2);
    for (int j = 1; j < 4; ++j)
      for (int i = 1; i < 10; ++i) V2(i + 11 * j, 0) = V(i - 1 + 11 * j, 0) + eps;
    ArapOptions o;
    o.acceleration = ArapAcceleration::None;
    o.tolerance = 0;
    o.displacement_tolerance = 0;
    o.max_iterations = 50;
    ArapSolver<double, 2> solver;
    REQUIRE(solver.compute(V2, F, h, o).info().ok());
    REQUIRE(solver.diagnostics().degenerate_simplices == 0);
    Eigen::MatrixXd U = V2;
    const deform::ArapResult r = solver.solve(P, U);
    REQUIRE(r.status.ok());
    const double E0 = r.energy_history.front();
    CHECK(arap_test::max_increase(r.energy_history) <= 1e-12 * E0);
    CHECK(std::abs(r.energy - solver.energy(U)) <= 1e-10 * r.energy);
  }
}

TEST_CASE("ARAP: a float solver rejects a mesh too large to square, and names the reason") {
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  deform::mesh::make_grid(6, 2, 2.0, 1.0, V, F);
  const auto h = arap_test::ends(V, 1e-9, 2.0 - 1e-9);
  ArapSolver<float, 3> solver;
  REQUIRE(solver.compute(V, F, h).info().ok());
  // Before, compute() said Ok at 1e20 and every solve then failed with a
  // non-finite energy.
  const Eigen::MatrixXd big = V * 1e20;
  solver.compute(big, F, h);
  CHECK(solver.info().code() == deform::StatusCode::InvalidInput);
  CHECK(solver.info().message().find("single-precision") != std::string::npos);
  ArapSolver<double, 3> wide;
  CHECK(wide.compute(big, F, h).info().ok());
}

TEST_CASE("ARAP: an iteration cap of INT_MAX reserves a bounded history") {
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  deform::mesh::make_grid(6, 2, 2.0, 1.0, V, F);
  const auto h = arap_test::ends(V, 1e-9, 2.0 - 1e-9);
  ArapOptions o;
  o.max_iterations = INT_MAX;
  ArapSolver<double, 3> solver;
  Eigen::MatrixXd U;
  const deform::ArapResult r =
      arap_test::compute_and_solve(solver, V, F, h, arap_test::targets(V, h, 1e-9, 0.0, 0.5, 2.0), o, U);
  CHECK(r.converged);
  CHECK(r.energy_history.capacity() <= std::size_t(1) << 20);  // the previous code asked for 16 GiB
}

TEST_CASE("ARAP: a 3D triangle mesh in any units solves as the same mesh at unit size") {
  // The degeneracy test's cross products are fourth powers of the units: at
  // 1e80 they overflowed and the previous code called every triangle
  // degenerate (and at 1e-100 they underflowed).
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  deform::mesh::make_grid(8, 3, 2.0, 1.0, V, F, {0.2, 0.1, 1});
  const auto h = arap_test::ends(V, 1e-9, 2.0 - 1e-9);
  const Eigen::MatrixXd P = arap_test::targets(V, h, 1e-9, 0.4, 0.6, 2.0);
  ArapOptions o;
  o.acceleration = ArapAcceleration::None;
  o.tolerance = 0;
  o.displacement_tolerance = 0;
  o.max_iterations = 20;
  ArapSolver<double, 3> unit;
  Eigen::MatrixXd U1;
  arap_test::compute_and_solve(unit, V, F, h, P, o, U1);
  for (double scale : {1e80, 1e-100}) {
    INFO("scale " << scale);
    ArapSolver<double, 3> solver;
    REQUIRE(solver.compute(V * scale, F, h, o).info().ok());
    CHECK(solver.diagnostics().degenerate_simplices == 0);
    Eigen::MatrixXd U = V * scale;
    REQUIRE(solver.solve(P * scale, U).status.ok());
    CHECK((U / scale - U1).cwiseAbs().maxCoeff() <= 1e-9);
  }
}
