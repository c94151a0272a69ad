// ARAP: solve() and energy() take any Eigen matrix the caller holds (float or
// double, row- or column-major, a block, an expression for the targets) and
// give the same result as with plain matrices; a moved-from solver is not
// ready, and the one it moved into is.
#include <catch2/catch.hpp>

#include <utility>

#include "arap/arap_fixtures.hpp"

namespace {
struct Tube {
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  std::vector<int> handles;
  Eigen::MatrixXd P;
  Tube() {
    deform::mesh::make_tube(8, 12, 0.2, 2.0, V, F);
    handles = arap_test::ends(V, 0.1, 1.9);
    P = arap_test::targets(V, handles, 0.1, 0.8, 0.3, 1.9);
  }
};
}  // namespace

TEST_CASE("ARAP solves into a block of a row-major float matrix as into a plain one") {
  const Tube t;
  deform::ArapSolver<float, 3> plain, solver;  // two solvers: each solve starts from the same state
  REQUIRE(plain.compute(t.V, t.F, t.handles).info().ok());
  REQUIRE(solver.compute(t.V, t.F, t.handles).info().ok());
  Eigen::MatrixXf U = t.V.cast<float>();
  const Eigen::MatrixXf Pf = t.P.cast<float>();
  REQUIRE(plain.solve(Pf, U).status.ok());
  Eigen::Matrix<float, Eigen::Dynamic, 3, Eigen::RowMajor> big(t.V.rows() + 4, 3);
  big.setConstant(7.0f);
  big.middleRows(2, t.V.rows()) = t.V.cast<float>();
  REQUIRE(solver.solve(t.P.cast<float>() * 1.0f, big.middleRows(2, t.V.rows())).status.ok());
  CHECK(big.middleRows(2, t.V.rows()) == U);
  CHECK((big.topRows(2).array() == 7.0f).all());  // rows outside the block: untouched
  CHECK((big.bottomRows(2).array() == 7.0f).all());
  CHECK(solver.energy(big.middleRows(2, t.V.rows())) == solver.energy(U));
  Eigen::MatrixXf naive = t.V.cast<float>();  // handles at their targets, the rest at rest
  for (std::size_t k = 0; k < t.handles.size(); ++k) naive.row(t.handles[k]) = Pf.row(static_cast<Eigen::Index>(k));
  CHECK(solver.energy(U) < solver.energy(naive));
}

TEST_CASE("ARAP's same-mesh check reads every matrix type") {
  const Tube t;
  deform::ArapSolver<double, 3> solver;
  REQUIRE(solver.compute(t.V, t.F, t.handles).info().ok());
  const Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor> Vr = t.V;
  const Eigen::Matrix<long, Eigen::Dynamic, 3> Fl = t.F.cast<long>();
  std::vector<int> fewer(t.handles.begin(), t.handles.end() - 1);
  REQUIRE(solver.compute(Vr, Fl, fewer).info().ok());
  CHECK(solver.diagnostics().factorizations == 1);  // a handle change, not a rebuild
  CHECK(solver.diagnostics().row_updates > 0);
  Eigen::MatrixXd moved = t.V;
  moved(0, 0) += 1e-3;
  REQUIRE(solver.compute(moved, Fl, fewer).info().ok());
  CHECK(solver.diagnostics().row_updates == 0);  // another mesh: a new model, factored afresh
}

TEST_CASE("a moved-from ARAP solver is not ready and the moved-to one solves") {
  const Tube t;
  deform::ArapSolver<double, 3> reference, a;
  REQUIRE(reference.compute(t.V, t.F, t.handles).info().ok());
  REQUIRE(a.compute(t.V, t.F, t.handles).info().ok());
  Eigen::MatrixXd expected = t.V;
  REQUIRE(reference.solve(t.P, expected).status.ok());
  deform::ArapSolver<double, 3> b(std::move(a));
  Eigen::MatrixXd U = t.V;
  CHECK(a.solve(t.P, U).status.code() == deform::StatusCode::NotInitialized);  // NOLINT(bugprone-use-after-move)
  CHECK(U == t.V);
  CHECK(a.diagnostics().factorizations == 0);
  CHECK(std::isnan(a.energy(t.V)));
  CHECK(a.info().code() == deform::StatusCode::NotInitialized);  // NOLINT(bugprone-use-after-move)
  REQUIRE(b.solve(t.P, U).status.ok());
  CHECK(U == expected);
  Eigen::MatrixXd again = t.V, U2 = t.V;
  REQUIRE(reference.solve(t.P, again).status.ok());  // the second solve of each, from the same state
  deform::ArapSolver<double, 3> c;
  c = std::move(b);
  CHECK(b.info().code() == deform::StatusCode::NotInitialized);  // NOLINT(bugprone-use-after-move)
  REQUIRE(c.solve(t.P, U2).status.ok());
  CHECK(U2 == again);
  CHECK(b.solve(t.P, U).status.code() == deform::StatusCode::NotInitialized);  // NOLINT(bugprone-use-after-move)
}
