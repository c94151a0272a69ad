// ARAP's option, result and diagnostics types: ArapSetup's operator== sees
// every field (a field it missed would let compute() keep a stale factor),
// per-solve settings leave the setup equal, and a solver reports zero
// diagnostics before compute() and the model's counts after it.
#include <catch2/catch.hpp>

#include <deform/mesh/generators.hpp>

#include "deform/arap.hpp"
#include "deform/arap_options.hpp"

TEST_CASE("ArapSetup compares unequal when any one field differs", "[arap_options]") {
  const deform::ArapSetup base;
  CHECK(base == deform::ArapSetup{});
  auto energy = base;
  energy.energy = deform::ArapEnergy::Elements;
  auto mode = base;
  mode.cholmod_mode = deform::CholmodMode::Supernodal;
  auto ordering = base;
  ordering.ordering = deform::CholmodOrdering::Metis;
  auto clamp = base;
  clamp.clamp_negative_weights = true;
  auto degenerate = base;
  degenerate.degenerate_tolerance = 1e-9;
  auto unhandled = base;
  unhandled.unhandled_components = deform::ArapUnhandledComponents::Error;
  auto roi = base;
  roi.roi = {0, 1};
  for (const auto* changed : {&energy, &mode, &ordering, &clamp, &degenerate, &unhandled, &roi}) CHECK(!(*changed == base));
}

TEST_CASE("per-solve ARAP options leave the setup equal", "[arap_options]") {
  deform::ArapOptions a, b;
  b.max_iterations = 3;
  b.tolerance = 0;
  b.acceleration = deform::ArapAcceleration::Nesterov;
  b.threads = 1;
  CHECK(static_cast<const deform::ArapSetup&>(a) == static_cast<const deform::ArapSetup&>(b));
}

TEST_CASE("ARAP diagnostics are zero before compute and count the model after it", "[arap_options]") {
  deform::ArapSolver<double, 3> solver;
  const deform::ArapDiagnostics none = solver.diagnostics();
  CHECK(none.factorizations == 0);
  CHECK(none.free_vertices == 0);
  CHECK(none.cells == 0);
  CHECK(none.factor_nonzeros == 0);
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  deform::mesh::make_grid(6, 5, 1.0, 1.0, V, F);
  Eigen::MatrixXd V3 = Eigen::MatrixXd::Zero(V.rows(), 3);
  V3.leftCols(V.cols()) = V;
  const std::vector<int> handles{0, 1, int(V.rows()) - 1};
  REQUIRE(solver.compute(V3, F, handles).info().ok());
  const deform::ArapDiagnostics d = solver.diagnostics();
  CHECK(d.factorizations == 1);
  CHECK(d.row_updates == 0);
  CHECK(d.free_vertices == int(V.rows()) - 3);
  CHECK(d.system_size == int(V.rows()));
  CHECK(d.cells == int(V.rows()));  // SpokesAndRims: one cell per vertex
  CHECK(d.degenerate_simplices == 0);
  CHECK(d.unreferenced_vertices == 0);
  CHECK(d.following_components == 0);
  CHECK(d.factor_nonzeros >= d.free_vertices);
}
