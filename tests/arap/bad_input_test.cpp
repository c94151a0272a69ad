// ARAP: bad input gives a clear status, leaves U untouched, never crashes.
#include <catch2/catch.hpp>

#include <deform/io/obj.hpp>
#include <deform/mesh/checks.hpp>

#include <fstream>

#include "arap/arap_fixtures.hpp"

using deform::ArapOptions;
using deform::ArapSolver;
using deform::StatusCode;
using deform::ArapUnhandledComponents;

namespace {

struct Scene {
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  std::vector<int> h;
  Eigen::MatrixXd P;
};

Scene bar() {
  Scene s;
  deform::mesh::make_grid(8, 3, 2.0, 1.0, s.V, s.F);
  s.h = arap_test::ends(s.V, 1e-9, 2.0 - 1e-9);
  s.P = arap_test::targets(s.V, s.h, 1e-9, 0.0, 0.8, 2.0);
  return s;
}

bool mentions(const deform::Status& s, const std::string& what) { return s.message().find(what) != std::string::npos; }

/// A solve of the bar from rest with solver's current factor.
struct BarSolve {
  Eigen::MatrixXd U;
  int iterations = 0;
};

BarSolve solve_bar(ArapSolver<double, 3>& solver, const Scene& s) {
  BarSolve b;
  b.U = s.V;
  const auto r = solver.solve(s.P, b.U);
  REQUIRE(r.status.ok());
  b.iterations = r.iterations;
  return b;
}

/// After failed computes: solver still solves as `before`, on its first factor.
void check_still_solves(ArapSolver<double, 3>& solver, const Scene& s, const BarSolve& before) {
  const BarSolve now = solve_bar(solver, s);
  CHECK(now.iterations == before.iterations);
  CHECK(now.U == before.U);
  CHECK(solver.diagnostics().factorizations == 1);
}

}  // namespace

TEST_CASE("ARAP bad input: empty mesh") {
  ArapSolver<double, 3> solver;
  const Eigen::MatrixXd V(0, 3);
  const Eigen::MatrixXi F(0, 3);
  CHECK(solver.compute(V, F, {}).info().code() == StatusCode::InvalidInput);
  CHECK(mentions(solver.info(), "empty"));
  Eigen::MatrixXd U(0, 3);
  CHECK(solver.solve(Eigen::MatrixXd(0, 3), U).status.code() == StatusCode::NotInitialized);
  const Eigen::MatrixXd V5 = Eigen::MatrixXd::Random(5, 3);  // vertices but no faces
  CHECK(solver.compute(V5, F, {0}).info().code() == StatusCode::InvalidInput);
  CHECK(mentions(solver.info(), "F has no rows"));
}

TEST_CASE("ARAP bad input: F index out of range, wrong shapes") {
  Scene s = bar();
  s.F(5, 1) = static_cast<int>(s.V.rows());
  ArapSolver<double, 3> solver;
  CHECK(solver.compute(s.V, s.F, s.h).info().code() == StatusCode::InvalidInput);
  CHECK(mentions(solver.info(), "F(5, 1)"));
  s.F(5, 1) = -1;
  CHECK(mentions(solver.compute(s.V, s.F, s.h).info(), "F(5, 1)"));
  const Eigen::MatrixXi F2 = s.F.leftCols(2);
  CHECK(solver.compute(s.V, F2, s.h).info().code() == StatusCode::InvalidInput);
  const Eigen::MatrixXi T(3, 4);
  ArapSolver<double, 2> flat;
  const Eigen::MatrixXd V2 = s.V.leftCols(2);
  CHECK(flat.compute(V2, T, s.h).info().code() == StatusCode::InvalidInput);  // tets need 3D
}

TEST_CASE("ARAP bad input: handles out of range or repeated") {
  Scene s = bar();
  ArapSolver<double, 3> solver;
  auto h = s.h;
  h.push_back(static_cast<int>(s.V.rows()) + 3);
  CHECK(solver.compute(s.V, s.F, h).info().code() == StatusCode::InvalidInput);
  CHECK(mentions(solver.info(), "out of range"));
  h = s.h;
  h.push_back(s.h[2]);
  CHECK(solver.compute(s.V, s.F, h).info().code() == StatusCode::InvalidInput);
  CHECK(mentions(solver.info(), "vertex " + std::to_string(s.h[2]) + " is repeated"));
}

TEST_CASE("ARAP bad input: a handle outside the ROI is named, on compute and on update_handles") {
  Scene s = bar();  // handles at both ends, x = 0 and x = 2
  ArapOptions o;
  for (Eigen::Index i = 0; i < s.V.rows(); ++i)
    if (s.V(i, 0) < 1.5) o.roi.push_back(static_cast<int>(i));
  ArapSolver<double, 3> solver;
  solver.compute(s.V, s.F, s.h, o);
  CHECK(solver.info().code() == StatusCode::InvalidInput);
  CHECK(mentions(solver.info(), "outside roi"));
  std::vector<int> left;  // the handles inside the ROI
  for (int v : s.h)
    if (s.V(v, 0) < 1.5) left.push_back(v);
  REQUIRE(solver.compute(s.V, s.F, left, o).info().ok());
  std::vector<int> more = left;
  more.push_back(s.h.back());  // at x = 2, outside
  solver.update_handles(more);
  CHECK(solver.info().code() == StatusCode::InvalidInput);
  CHECK(mentions(solver.info(), "handle " + std::to_string(more.size() - 1)));
  // the earlier handle set stays usable
  Eigen::MatrixXd U = s.V;
  CHECK(solver.solve(s.V(left, Eigen::all), U).status.ok());
}

TEST_CASE("ARAP: U's handle rows are not read unless the first rotations come from U") {
  Scene s = bar();
  ArapSolver<double, 3> solver;
  REQUIRE(solver.compute(s.V, s.F, s.h).info().ok());
  Eigen::MatrixXd clean = s.V, with_nan = s.V;
  with_nan(s.h[0], 1) = std::nan("");
  REQUIRE(solver.solve(s.P, clean).status.ok());
  REQUIRE(solver.solve(s.P, with_nan).status.ok());
  CHECK(with_nan == clean);
  ArapOptions guess;
  guess.initial_rotations = deform::ArapInitialRotations::FromGuess;
  REQUIRE(solver.compute(s.V, s.F, s.h, guess).info().ok());
  with_nan = s.V;
  with_nan(s.h[0], 1) = std::nan("");
  const auto r = solver.solve(s.P, with_nan);
  CHECK(r.status.code() == StatusCode::InvalidInput);
  CHECK(mentions(r.status, "U(" + std::to_string(s.h[0]) + ", 1)"));
}

TEST_CASE("ARAP bad input: handle_positions and U of the wrong size, NaN targets, U untouched") {
  Scene s = bar();
  ArapSolver<double, 3> solver;
  REQUIRE(solver.compute(s.V, s.F, s.h).info().ok());
  const Eigen::MatrixXd U0 = s.V * 1.5;
  Eigen::MatrixXd U = U0;
  auto r = solver.solve(s.P.topRows(s.P.rows() - 1), U);
  CHECK(r.status.code() == StatusCode::InvalidInput);
  CHECK(mentions(r.status, "handle_positions"));
  CHECK(U == U0);
  Eigen::MatrixXd P = s.P;
  P(3, 1) = std::nan("");
  r = solver.solve(P, U);
  CHECK(r.status.code() == StatusCode::InvalidInput);
  CHECK(mentions(r.status, "handle_positions(3, 1)"));
  CHECK(U == U0);
  const Eigen::MatrixXd P2 = s.P.leftCols(2);
  r = solver.solve(P2, U);
  CHECK(r.status.code() == StatusCode::InvalidInput);
  CHECK(mentions(r.status, "by 2"));
  CHECK(U == U0);
  Eigen::MatrixXd Ubad(s.V.rows() + 1, 3);
  Ubad.setZero();
  const Eigen::MatrixXd Ubad0 = Ubad;
  r = solver.solve(s.P, Ubad);
  CHECK(r.status.code() == StatusCode::InvalidInput);
  CHECK(mentions(r.status, "U must be"));
  CHECK(Ubad == Ubad0);
  Eigen::MatrixXd Unan = U0;
  const int free_vertex = 12;  // interior of the bar
  REQUIRE(std::find(s.h.begin(), s.h.end(), free_vertex) == s.h.end());
  Unan(free_vertex, 0) = std::nan("");
  const Eigen::MatrixXd Unan0 = Unan;
  r = solver.solve(s.P, Unan);
  CHECK(r.status.code() == StatusCode::InvalidInput);
  CHECK(mentions(r.status, "U(" + std::to_string(free_vertex) + ", 0)"));
  CHECK(Unan.cwiseEqual(Unan0).count() == Unan.size() - 1);  // NaN != NaN: all else equal
}

TEST_CASE("ARAP bad input: NaN or infinity in V") {
  Scene s = bar();
  ArapSolver<double, 3> solver;
  s.V(7, 2) = std::numeric_limits<double>::infinity();
  CHECK(solver.compute(s.V, s.F, s.h).info().code() == StatusCode::InvalidInput);
  CHECK(mentions(solver.info(), "V(7, 2)"));
  s.V(7, 2) = 0.5;
  s.V(3, 0) = std::nan("");
  CHECK(solver.compute(s.V, s.F, s.h).info().code() == StatusCode::InvalidInput);
  CHECK(mentions(solver.info(), "V(3, 0)"));
}

TEST_CASE("ARAP bad input: options out of range are named, on every compute path") {
  Scene s = bar();
  ArapSolver<double, 3> solver;
  REQUIRE(solver.compute(s.V, s.F, s.h).info().ok());
  const BarSolve before = solve_bar(solver, s);
  struct Case {
    const char* field;
    void (*spoil)(ArapOptions&);
  };
  const Case cases[] = {
      {"max_iterations", [](ArapOptions& o) { o.max_iterations = -1; }},
      {"tolerance", [](ArapOptions& o) { o.tolerance = std::nan(""); }},
      {"tolerance", [](ArapOptions& o) { o.tolerance = -1e-3; }},
      {"anderson_window", [](ArapOptions& o) { o.anderson_window = 0; }},
      {"anderson_window", [](ArapOptions& o) { o.anderson_window = 17; }},
      {"lbfgs_memory", [](ArapOptions& o) { o.lbfgs_memory = 0; }},
      {"threads", [](ArapOptions& o) { o.threads = -2; }},
      {"degenerate_tolerance", [](ArapOptions& o) { o.degenerate_tolerance = std::nan(""); }},
      // enumerators from outside their range (the previous code solved with identity rotations)
      {"rotation_method", [](ArapOptions& o) { o.rotation_method = static_cast<deform::RotationMethod>(9); }},
      {"energy", [](ArapOptions& o) { o.energy = static_cast<deform::ArapEnergy>(7); }},
      {"acceleration", [](ArapOptions& o) { o.acceleration = static_cast<deform::ArapAcceleration>(5); }},
      {"initial_rotations", [](ArapOptions& o) { o.initial_rotations = static_cast<deform::ArapInitialRotations>(-1); }},
  };
  for (const Case& c : cases) {
    ArapOptions o;
    c.spoil(o);
    // Same mesh (the handle-change path) and a fresh solver (the full build).
    CHECK(solver.compute(s.V, s.F, s.h, o).info().code() == StatusCode::InvalidInput);
    CHECK(mentions(solver.info(), c.field));
    ArapSolver<double, 3> fresh;
    CHECK(fresh.compute(s.V, s.F, s.h, o).info().code() == StatusCode::InvalidInput);
    CHECK(mentions(fresh.info(), c.field));
  }
  check_still_solves(solver, s, before);  // the first factor and its options are still in use
}

TEST_CASE("ARAP: a failed compute keeps the previous factorization usable") {
  Scene s = bar();
  ArapSolver<double, 3> solver;
  REQUIRE(solver.compute(s.V, s.F, s.h).info().ok());
  const BarSolve before = solve_bar(solver, s);
  // Each failure in turn, then the first factor must solve as before.
  auto still_usable = [&](const std::string& what) {
    INFO("after: " << what);
    CHECK(solver.info().code() == StatusCode::InvalidInput);
    check_still_solves(solver, s, before);
  };
  Eigen::MatrixXd V = s.V;
  V(0, 0) = std::nan("");
  solver.compute(V, s.F, s.h);
  CHECK(mentions(solver.info(), "V(0, 0)"));
  still_usable("NaN in V");
  solver.compute(Eigen::MatrixXd(0, 3), Eigen::MatrixXi(0, 3), {});
  still_usable("an empty mesh");
  Eigen::MatrixXi F = s.F;
  F(2, 0) = static_cast<int>(s.V.rows()) + 7;
  solver.compute(s.V, F, s.h);
  still_usable("F out of range");
  solver.compute(s.V, s.F, {});
  CHECK(mentions(solver.info(), "has no handle"));
  still_usable("no handles");
  // A vertex only a zero-area triangle uses is a component without a handle.
  Eigen::MatrixXd V_extra(s.V.rows() + 1, 3);
  V_extra << s.V, Eigen::RowVector3d(9, 9, 9);
  Eigen::MatrixXi F_extra(s.F.rows() + 1, 3);
  const int extra = static_cast<int>(s.V.rows());
  F_extra << s.F, Eigen::RowVector3i(extra, extra, extra);
  ArapOptions strict;
  strict.unhandled_components = ArapUnhandledComponents::Error;
  solver.compute(V_extra, F_extra, s.h, strict);
  CHECK(mentions(solver.info(), "vertex " + std::to_string(extra) + " is referenced by no non-degenerate simplex"));
  still_usable("a vertex in degenerate simplices only, under Error");
  std::vector<int> h = s.h;
  h.push_back(h.front());
  solver.compute(s.V, s.F, h);  // same mesh: the handle-change path
  still_usable("a repeated handle");
}

TEST_CASE("ARAP: a component without handles is named under Error, KeepInPlace leaves it") {
  Scene a = bar();
  // Second copy, shifted, no handles.
  const Eigen::Index n = a.V.rows();
  Eigen::MatrixXd V(2 * n, 3);
  V << a.V, a.V.rowwise() + Eigen::RowVector3d(0, 5, 0);
  Eigen::MatrixXi F(2 * a.F.rows(), 3);
  F << a.F, a.F.array() + static_cast<int>(n);
  ArapSolver<double, 3> solver;
  ArapOptions o;
  o.unhandled_components = ArapUnhandledComponents::Error;
  CHECK(solver.compute(V, F, a.h, o).info().code() == StatusCode::InvalidInput);
  CHECK(mentions(solver.info(), "component 1 of 2"));
  CHECK(mentions(solver.info(), "including vertex " + std::to_string(n)));
  o.unhandled_components = ArapUnhandledComponents::KeepInPlace;
  REQUIRE(solver.compute(V, F, a.h, o).info().ok());
  CHECK(mentions(solver.info(), "kept 1 components"));
  Eigen::MatrixXd U = V;
  U.bottomRows(n).array() += 0.25;  // whatever the caller had there stays
  const Eigen::MatrixXd bottom = U.bottomRows(n);
  const auto r = solver.solve(a.P, U);
  REQUIRE(r.status.ok());
  CHECK(U.bottomRows(n) == bottom);
  CHECK(arap_test::max_increase(r.energy_history) <= 1e-12 * r.initial_energy);
}

TEST_CASE("ARAP: an unreferenced vertex is no error in any mode and keeps its row of U") {
  Scene s = bar();
  Eigen::MatrixXd V(s.V.rows() + 1, 3);
  V << s.V, Eigen::RowVector3d(9, 9, 9);
  const int lonely = static_cast<int>(s.V.rows());
  ArapSolver<double, 3> solver;
  for (const auto mode : {ArapUnhandledComponents::Error, ArapUnhandledComponents::KeepInPlace, ArapUnhandledComponents::FollowNearest}) {
    ArapOptions o;
    o.unhandled_components = mode;
    REQUIRE(solver.compute(V, s.F, s.h, o).info().ok());
    CHECK(solver.diagnostics().unreferenced_vertices == 1);
    CHECK(mentions(solver.info(), "1 vertices referenced by no simplex"));
    CHECK(solver.diagnostics().kept_components == 0);
    CHECK(solver.diagnostics().following_components == 0);
    Eigen::MatrixXd U = V;
    U(lonely, 0) = 0.125;  // whatever the caller had there stays
    const Eigen::RowVector3d before = U.row(lonely);
    REQUIRE(solver.solve(s.P, U).status.ok());
    CHECK(U.row(lonely) == before);
  }
  Eigen::MatrixXd U = V;
  // As a handle it is fine without any option, and goes to its target.
  auto h = s.h;
  h.push_back(lonely);
  Eigen::MatrixXd P(s.P.rows() + 1, 3);
  P << s.P, Eigen::RowVector3d(1, 2, 3);
  REQUIRE(solver.compute(V, s.F, h).info().ok());
  REQUIRE(solver.solve(P, U).status.ok());
  CHECK(U.row(lonely) == Eigen::RowVector3d(1, 2, 3));
}

TEST_CASE("ARAP: degenerate triangles are skipped and counted") {
  Scene s = bar();
  // Collapse interior vertex 12 onto its neighbour 13: its faces get zero area
  // (and vertex 12 keeps its other faces, which become slivers or stay fine).
  s.F(4, 1) = s.F(4, 0);  // a repeated index: zero area
  Eigen::MatrixXd V = s.V;
  const int a = s.F(10, 0), b = s.F(10, 1), c = s.F(10, 2);
  const bool c_free = std::find(s.h.begin(), s.h.end(), c) == s.h.end();
  if (c_free) V.row(c) = 0.5 * (V.row(a) + V.row(b));  // collinear: zero area
  ArapSolver<double, 3> solver;
  REQUIRE(solver.compute(V, s.F, s.h).info().ok());
  CHECK(solver.diagnostics().degenerate_simplices >= 1 + (c_free ? 1 : 0));
  CHECK(mentions(solver.info(), "degenerate"));
  CHECK(mentions(solver.info(), "F row 4"));
  Eigen::MatrixXd U = V;
  const auto r = solver.solve(s.P, U);
  REQUIRE(r.status.ok());
  CHECK(U.allFinite());
  CHECK(arap_test::max_increase(r.energy_history) <= 1e-12 * r.initial_energy);
}

TEST_CASE("ARAP: non-manifold edges are reported and solved through") {
  Scene s = bar();
  // A fin: an extra triangle on an interior edge of the bar.
  const int a = s.F(20, 0), b = s.F(20, 1);
  Eigen::MatrixXd V(s.V.rows() + 1, 3);
  V << s.V, 0.5 * (s.V.row(a) + s.V.row(b)) + Eigen::RowVector3d(0, 0, 0.3);
  Eigen::MatrixXi F(s.F.rows() + 1, 3);
  F << s.F, Eigen::RowVector3i(a, b, static_cast<int>(s.V.rows()));
  ArapSolver<double, 3> solver;
  REQUIRE(solver.compute(V, F, s.h).info().ok());
  CHECK(mentions(solver.info(), "1 non-manifold edges"));
  Eigen::MatrixXd U = V;
  const auto r = solver.solve(s.P, U);
  REQUIRE(r.status.ok());
  CHECK(arap_test::max_increase(r.energy_history) <= 1e-12 * r.initial_energy);
}

TEST_CASE("ARAP: the teapot (4 components, seams)") {
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  if (!arap_test::shared_mesh("teapot", V, F)) return;
  Eigen::VectorXi comp;
  const int ncomp = deform::mesh::connected_components(F, V.rows(), comp);
  REQUIRE(ncomp == 4);
  // Handles: the lowest and highest vertex of component 0 only.
  std::vector<int> h;
  Eigen::Index lo = -1, hi = -1;
  for (Eigen::Index i = 0; i < V.rows(); ++i) {
    if (comp[i] != 0) continue;
    if (lo < 0 || V(i, 1) < V(lo, 1)) lo = i;
    if (hi < 0 || V(i, 1) > V(hi, 1)) hi = i;
  }
  h = {static_cast<int>(lo), static_cast<int>(hi)};
  Eigen::MatrixXd P(2, 3);
  P << V.row(lo), V.row(hi) + Eigen::RowVector3d(0.3, 0.2, 0);
  ArapSolver<double, 3> solver;
  ArapOptions o;
  o.unhandled_components = ArapUnhandledComponents::Error;
  CHECK(solver.compute(V, F, h, o).info().code() == StatusCode::InvalidInput);
  CHECK(mentions(solver.info(), "connected component 1 of 4"));
  CHECK(mentions(solver.info(), "has no handle"));
  o.unhandled_components = ArapUnhandledComponents::KeepInPlace;
  o.max_iterations = 20;
  REQUIRE(solver.compute(V, F, h, o).info().ok());
  Eigen::MatrixXd U = V;
  const auto r = solver.solve(P, U);
  REQUIRE(r.status.ok());
  CHECK(arap_test::max_increase(r.energy_history) <= 1e-12 * r.initial_energy);
  for (Eigen::Index i = 0; i < V.rows(); ++i)
    if (comp[i] != 0) CHECK(U.row(i) == V.row(i));
  CHECK((U - V).norm() > 0);
}
