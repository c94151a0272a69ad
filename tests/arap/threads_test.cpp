// ARAP with two threads (parallel local step, split factorization and
// solve) against one thread, on meshes past CholmodLLT::kMinSplitSize.
#include <catch2/catch.hpp>

#include "arap_fixtures.hpp"

namespace {

/// Builds `one` with parallel = false and `two` with two threads from the
/// same options; two's factor is split, one's is not.
template <class Scalar, class DV>
void compute_on_one_and_two_threads(const DV& V, const Eigen::MatrixXi& F, const std::vector<int>& h,
                                    deform::ArapOptions o, deform::ArapSolver<Scalar, 3>& one,
                                    deform::ArapSolver<Scalar, 3>& two) {
  o.parallel = false;
  REQUIRE(one.compute(V, F, h, o).info().ok());
  o.parallel = true;
  o.threads = 2;
  REQUIRE(two.compute(V, F, h, o).info().ok());
  CHECK_FALSE(one.diagnostics().split_factor);
  CHECK(two.diagnostics().split_factor);
}

template <class Scalar>
void compare_thread_counts(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F, deform::ArapEnergy energy, double tol,
                           deform::ArapAcceleration acceleration = deform::ArapAcceleration::None) {
  INFO("acceleration " << static_cast<int>(acceleration));
  const std::vector<int> h = arap_test::ends(V, 1e-9, V.col(0).maxCoeff() - 1e-9);
  const Eigen::MatrixXd P = arap_test::targets(V, h, 1e-9, 0.6, 0.5, V.col(0).maxCoeff());
  deform::ArapOptions o;
  o.energy = energy;
  o.max_iterations = 8;
  o.tolerance = 0;
  o.displacement_tolerance = 0;
  o.acceleration = acceleration;
  deform::ArapSolver<Scalar, 3> one, two;
  compute_on_one_and_two_threads(V, F, h, o, one, two);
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
  // L-BFGS's passes over its pairs split in two as well.
  compare_thread_counts<double>(V, F, deform::ArapEnergy::SpokesAndRims, 1e-7, deform::ArapAcceleration::Lbfgs);
  // So do Nesterov's extrapolations.
  compare_thread_counts<double>(V, F, deform::ArapEnergy::SpokesAndRims, 1e-7, deform::ArapAcceleration::Nesterov);
  Eigen::MatrixXd T;
  Eigen::MatrixXi E;
  deform::mesh::make_tet_box(40, 24, 24, 4.0, 2.4, 2.4, T, E);  // 25,625 vertices
  compare_thread_counts<double>(T, E, deform::ArapEnergy::Elements, 1e-9);
  compare_thread_counts<double>(T, E, deform::ArapEnergy::Elements, 1e-7, deform::ArapAcceleration::Lbfgs);
}

TEST_CASE("ARAP: two threads give the one-thread result with a ROI, a kept-in-place part and handle changes") {
  // Two grids side by side; the second has no handle and stays in place.
  Eigen::MatrixXd V1, V2;
  Eigen::MatrixXi F1, F2;
  deform::mesh::make_grid(160, 60, 4.0, 1.5, V1, F1, {0.2, 0.1, 5});
  deform::mesh::make_grid(40, 40, 1.0, 1.0, V2, F2, {0.2, 0.1, 6});
  V2.col(1).array() += 3.0;
  Eigen::MatrixXd V(V1.rows() + V2.rows(), 3);
  V << V1, V2;
  Eigen::MatrixXi F(F1.rows() + F2.rows(), 3);
  F << F1, (F2.array() + static_cast<int>(V1.rows())).matrix();
  std::vector<int> h, roi;
  for (int i = 0; i < V1.rows(); ++i) {
    if (V(i, 0) <= 1e-9 || std::abs(V(i, 0) - 2.5) < 0.013) h.push_back(i);
    if (V(i, 0) < 3.2) roi.push_back(i);  // the right end of the first grid stays at rest
  }
  Eigen::MatrixXd P(static_cast<Eigen::Index>(h.size()), 3);
  for (std::size_t k = 0; k < h.size(); ++k)
    P.row(static_cast<Eigen::Index>(k)) = V.row(h[k]) + Eigen::RowVector3d(0, 0, V(h[k], 0) > 1 ? 0.4 : 0.0);
  deform::ArapOptions o;
  o.max_iterations = 6;
  o.tolerance = 0;
  o.displacement_tolerance = 0;
  o.roi = roi;
  o.unhandled_components = deform::ArapUnhandledComponents::KeepInPlace;
  deform::ArapSolver<double, 3> one, two;
  compute_on_one_and_two_threads(V, F, h, o, one, two);
  auto compare = [&] {
    Eigen::MatrixXd U1 = V, U2 = V;
    const auto r1 = one.solve(P, U1);
    const auto r2 = two.solve(P, U2);
    REQUIRE(r1.status.ok());
    REQUIRE(r2.status.ok());
    CHECK(std::abs(r2.energy - r1.energy) <= 1e-9 * r1.energy);
    CHECK((U2 - U1).norm() <= 1e-9 * U1.norm());
    CHECK(U2.bottomRows(V2.rows()) == V2);  // kept in place
  };
  compare();
  // One more handle (moved like the others) and one fewer: row updates of both factors.
  std::vector<int> h2 = h;
  h2.erase(h2.begin() + 3);
  h2.push_back(static_cast<int>(V1.rows()) / 2 + 11);
  P.resize(static_cast<Eigen::Index>(h2.size()), 3);
  for (std::size_t k = 0; k < h2.size(); ++k)
    P.row(static_cast<Eigen::Index>(k)) = V.row(h2[k]) + Eigen::RowVector3d(0, 0, V(h2[k], 0) > 1 ? 0.4 : 0.0);
  REQUIRE(one.update_handles(h2).info().ok());
  REQUIRE(two.update_handles(h2).info().ok());
  CHECK(two.diagnostics().factorizations == 1);
  CHECK(two.diagnostics().row_updates == 2);
  compare();
}
