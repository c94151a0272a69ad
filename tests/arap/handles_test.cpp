// ARAP: changing the set of handles by factor row updates, checked against a
// fresh compute() with the same handles; fallbacks and failures keep state.
#include <catch2/catch.hpp>

#include <deform/mesh/generators.hpp>

#include "arap_fixtures.hpp"

using deform::ArapEnergy;
using deform::ArapOptions;
using deform::ArapSolver;
using deform::StatusCode;

namespace {

struct TubeScene {
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  std::vector<int> h;
  TubeScene() {
    deform::mesh::make_tube(12, 24, 0.5, 4.0, V, F);
    h = arap_test::ends(V, 1e-9, 4.0 - 1e-9);
  }
  /// Computes `solver` on this scene with its end handles (fails the test if that fails).
  void compute(ArapSolver<double, 3>& solver, const ArapOptions& o) const {
    REQUIRE(solver.compute(V, F, h, o).info().ok());
  }
  /// Handles at rest except the moved end (x > 2), which bends.
  Eigen::MatrixXd targets(const std::vector<int>& handles) const {
    return arap_test::targets(V, handles, 2.0, 0.6, 0.4, 4.0);
  }
};

/// Solves with `solver` and with a fresh solver computed on the same handles;
/// returns the largest vertex difference and checks the energies agree.
double compare_with_fresh(ArapSolver<double, 3>& solver, const TubeScene& s, const std::vector<int>& handles,
                          const ArapOptions& o) {
  ArapSolver<double, 3> fresh;
  REQUIRE(fresh.compute(s.V, s.F, handles, o).info().ok());
  const Eigen::MatrixXd P = s.targets(handles);
  Eigen::MatrixXd U1 = s.V, U2 = s.V;
  const auto r1 = solver.solve(P, U1);
  const auto r2 = fresh.solve(P, U2);
  REQUIRE(r1.status.ok());
  REQUIRE(r2.status.ok());
  CHECK(r1.iterations == r2.iterations);
  CHECK(r1.energy == Approx(r2.energy).epsilon(1e-9));
  CHECK(solver.diagnostics().free_vertices == fresh.diagnostics().free_vertices);
  return (U1 - U2).cwiseAbs().maxCoeff();
}

/// Options that run exactly `iterations` local-global iterations.
ArapOptions fixed_iterations(int iterations) {
  ArapOptions o;
  // Plain local-global: two exact factors must then agree to rounding
  // (L-BFGS's single-precision pairs would magnify it to about 1e-9).
  o.acceleration = deform::ArapAcceleration::None;
  o.max_iterations = iterations;
  o.tolerance = 0;
  o.displacement_tolerance = 0;
  return o;
}

/// Free vertices (not handles) near the middle of the tube.
std::vector<int> middle_vertices(const Eigen::MatrixXd& V, int count) {
  std::vector<int> out;
  for (Eigen::Index i = 0; i < V.rows() && static_cast<int>(out.size()) < count; ++i)
    if (std::abs(V(i, 0) - 2.0) < 0.3) out.push_back(static_cast<int>(i));
  return out;
}

}  // namespace

TEST_CASE("ARAP: adding and removing handles updates the factor rows, same result as a fresh compute") {
  const TubeScene s;
  for (auto energy : {ArapEnergy::Spokes, ArapEnergy::SpokesAndRims, ArapEnergy::Elements}) {
    for (auto mode : {deform::CholmodMode::Simplicial, deform::CholmodMode::Supernodal}) {
      ArapOptions o = fixed_iterations(20);
      o.energy = energy;
      o.cholmod_mode = mode;
      ArapSolver<double, 3> solver;
      s.compute(solver, o);
      const int free0 = solver.diagnostics().free_vertices;

      // One more handle, through compute() with the same mesh and options.
      std::vector<int> more = s.h;
      more.push_back(middle_vertices(s.V, 1)[0]);
      REQUIRE(solver.compute(s.V, s.F, more, o).info().ok());
      CHECK(solver.diagnostics().factorizations == 1);
      CHECK(solver.diagnostics().row_updates == 1);
      CHECK(solver.diagnostics().free_vertices == free0 - 1);
      CHECK(compare_with_fresh(solver, s, more, o) < 1e-9);

      // Several at once: five added, the last added one and three end handles removed.
      std::vector<int> mixed(more.begin() + 3, more.end() - 1);
      const std::vector<int> mid = middle_vertices(s.V, 6);  // mid[0] is the one added above
      mixed.insert(mixed.end(), mid.begin() + 1, mid.end());
      REQUIRE(solver.update_handles(mixed).info().ok());
      CHECK(solver.diagnostics().factorizations == 1);
      CHECK(solver.diagnostics().row_updates > 1);
      CHECK(compare_with_fresh(solver, s, mixed, o) < 1e-9);

      // Back to the original set.
      REQUIRE(solver.update_handles(s.h).info().ok());
      CHECK(solver.diagnostics().factorizations == 1);
      CHECK(solver.diagnostics().free_vertices == free0);
      CHECK(compare_with_fresh(solver, s, s.h, o) < 1e-9);
    }
  }
}

TEST_CASE("ARAP: a handle change that cannot be a row update falls back to a full compute") {
  const TubeScene s;
  ArapOptions o = fixed_iterations(10);
  ArapSolver<double, 3> solver;
  s.compute(solver, o);
  // Far more changes than row updates pay for: every middle vertex.
  std::vector<int> many = s.h;
  for (Eigen::Index i = 0; i < s.V.rows(); ++i)
    if (std::abs(s.V(i, 0) - 2.0) < 1.0) many.push_back(static_cast<int>(i));
  REQUIRE(many.size() > s.h.size() + 100);
  REQUIRE(solver.update_handles(many).info().ok());
  CHECK(solver.diagnostics().row_updates == 0);  // a new factor
  CHECK(compare_with_fresh(solver, s, many, o) < 1e-9);
  // Different options that shape the factor: compute() rebuilds too.
  o.energy = ArapEnergy::Spokes;
  REQUIRE(solver.compute(s.V, s.F, s.h, o).info().ok());
  CHECK(solver.diagnostics().row_updates == 0);
  CHECK(compare_with_fresh(solver, s, s.h, o) < 1e-9);
}

TEST_CASE("ARAP: a failed handle change names the problem and keeps the previous state") {
  const TubeScene s;
  ArapOptions o = fixed_iterations(8);
  ArapSolver<double, 3> solver;
  s.compute(solver, o);
  const Eigen::MatrixXd P = s.targets(s.h);
  Eigen::MatrixXd before = s.V;
  REQUIRE(solver.solve(P, before).status.ok());

  std::vector<int> bad = s.h;
  bad.push_back(static_cast<int>(s.V.rows()));
  CHECK(solver.update_handles(bad).info().code() == StatusCode::InvalidInput);
  CHECK(solver.info().message().find("out of range") != std::string::npos);
  bad.back() = s.h[2];
  CHECK(solver.compute(s.V, s.F, bad, o).info().code() == StatusCode::InvalidInput);
  CHECK(solver.info().message().find("repeated") != std::string::npos);
  // Removing every handle leaves the tube without an anchor: named, not done.
  CHECK(solver.update_handles({}).info().code() == StatusCode::InvalidInput);
  CHECK(solver.info().message().find("has no handle") != std::string::npos);

  Eigen::MatrixXd after = s.V;
  const auto r = solver.solve(P, after);
  REQUIRE(r.status.ok());
  CHECK(after == before);  // bit for bit: same factor, same handles
  CHECK(solver.diagnostics().factorizations == 1);
  CHECK(solver.diagnostics().row_updates == 0);

  ArapSolver<double, 3> unready;
  CHECK(unready.update_handles(s.h).info().code() == StatusCode::NotInitialized);
}

TEST_CASE("ARAP: a handle on a kept-in-place component brings it into the problem") {
  const TubeScene a;
  const Eigen::Index n = a.V.rows();
  Eigen::MatrixXd V(2 * n, 3);
  V << a.V, a.V.rowwise() + Eigen::RowVector3d(0, 5, 0);
  Eigen::MatrixXi F(2 * a.F.rows(), 3);
  F << a.F, a.F.array() + static_cast<int>(n);
  ArapOptions o;
  o.unhandled_components = deform::ArapUnhandledComponents::KeepInPlace;
  o.max_iterations = 10;
  ArapSolver<double, 3> solver;
  REQUIRE(solver.compute(V, F, a.h, o).info().ok());
  const int free_one = solver.diagnostics().free_vertices;
  std::vector<int> both = a.h;
  for (int v : a.h) both.push_back(v + static_cast<int>(n));
  REQUIRE(solver.compute(V, F, both, o).info().ok());
  CHECK(solver.diagnostics().free_vertices == 2 * free_one);
  CHECK(solver.diagnostics().row_updates == 0);
  // And back: the second copy loses its handles and is kept in place again.
  REQUIRE(solver.compute(V, F, a.h, o).info().ok());
  CHECK(solver.diagnostics().free_vertices == free_one);
  CHECK(solver.info().message().find("kept 1 components") != std::string::npos);
}

TEST_CASE("ARAP: the first local step fits the guess's rotations, never above the initial energy") {
  const TubeScene s;
  const Eigen::MatrixXd P = s.targets(s.h);
  for (auto start : {deform::ArapInitialRotations::FromGuess, deform::ArapInitialRotations::FromTargets})
    for (auto energy : {ArapEnergy::Spokes, ArapEnergy::SpokesAndRims, ArapEnergy::Elements})
      for (auto acceleration :
           {deform::ArapAcceleration::None, deform::ArapAcceleration::Lbfgs, deform::ArapAcceleration::Nesterov}) {
        ArapOptions o = fixed_iterations(10);
        o.energy = energy;
        o.initial_rotations = start;
        o.acceleration = acceleration;
        ArapSolver<double, 3> solver;
        s.compute(solver, o);
        Eigen::MatrixXd U = s.V;
        const auto r = solver.solve(P, U);
        REQUIRE(r.status.ok());
        CHECK(r.energy_history.front() <= r.initial_energy);
        CHECK(arap_test::max_increase(r.energy_history) <= 1e-12 * r.initial_energy);
      }
  // From the rest pose the guess's rotations are the identity, so the first
  // global step is the Laplacian edit: lower than rotations fitted to the
  // handles' jump on this bend.
  ArapOptions o = fixed_iterations(1);
  ArapSolver<double, 3> guess, targets;
  REQUIRE(targets.compute(s.V, s.F, s.h, o).info().ok());
  o.initial_rotations = deform::ArapInitialRotations::FromGuess;
  REQUIRE(guess.compute(s.V, s.F, s.h, o).info().ok());
  Eigen::MatrixXd Ug = s.V, Ut = s.V;
  const double eg = guess.solve(P, Ug).energy, et = targets.solve(P, Ut).energy;
  CHECK(eg < et);
}
