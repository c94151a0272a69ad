// ARAP with two threads (parallel local step, split factorization and
// solve) against one thread, on meshes past CholmodLLT::kMinSplitSize.
#include <catch2/catch.hpp>

#include "arap_fixtures.hpp"

namespace {

template <class Scalar>
void compare_thread_counts(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F, deform::ArapEnergy energy, double tol) {
  const std::vector<int> h = arap_test::ends(V, 1e-9, V.col(0).maxCoeff() - 1e-9);
  const Eigen::MatrixXd P = arap_test::targets(V, h, 1e-9, 0.6, 0.5, V.col(0).maxCoeff());
  deform::ArapOptions o;
  o.energy = energy;
  o.max_iterations = 8;
  o.tolerance = 0;
  deform::ArapSolver<Scalar, 3> one, two;
  o.parallel = false;
  REQUIRE(one.compute(V, F, h, o).info().ok());
  o.parallel = true;
  o.threads = 2;
  REQUIRE(two.compute(V, F, h, o).info().ok());
  CHECK_FALSE(one.split_factor());
#ifdef _OPENMP
  CHECK(two.split_factor());
#endif
  Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic> U1 = V.cast<Scalar>(), U2 = U1;
  const auto r1 = one.solve(P, U1);
  const auto r2 = two.solve(P, U2);
  REQUIRE(r1.status.ok());
  REQUIRE(r2.status.ok());
  REQUIRE(r2.energy_history.size() == r1.energy_history.size());
  for (std::size_t i = 0; i < r1.energy_history.size(); ++i)
    CHECK(std::abs(r2.energy_history[i] - r1.energy_history[i]) <= tol * r1.energy_history[i]);
  CHECK(arap_test::max_increase(r2.energy_history) <= tol * r2.energy_history.front());
  CHECK((U2 - U1).template cast<double>().norm() <= tol * U1.template cast<double>().norm());
  CHECK(std::abs(two.energy(U2) - r2.energy) <= tol * r2.energy);
}

}  // namespace

TEST_CASE("ARAP: two threads give the one-thread result (triangles, tets, float)") {
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  deform::mesh::make_grid(200, 110, 4.0, 2.2, V, F, {0.2, 0.1, 3});  // 22,311 vertices
  compare_thread_counts<double>(V, F, deform::ArapEnergy::SpokesAndRims, 1e-9);
  compare_thread_counts<double>(V, F, deform::ArapEnergy::Spokes, 1e-9);
  compare_thread_counts<float>(V, F, deform::ArapEnergy::SpokesAndRims, 1e-4);
  Eigen::MatrixXd T;
  Eigen::MatrixXi E;
  deform::mesh::make_tet_box(40, 24, 24, 4.0, 2.4, 2.4, T, E);  // 25,625 vertices
  compare_thread_counts<double>(T, E, deform::ArapEnergy::Elements, 1e-9);
}
