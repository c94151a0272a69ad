// ARAP solver: core behaviour (3D surfaces, Spokes and SpokesAndRims).
#include <catch2/catch.hpp>

#include <algorithm>

#include "arap/arap_fixtures.hpp"

using deform::ArapEnergy;
using deform::ArapOptions;
using deform::ArapSolver;

TEST_CASE("ARAP twists a tube with monotone energy, handles exact") {
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  deform::mesh::make_tube(12, 20, 0.5, 4.0, V, F);
  const auto h = arap_test::ends(V, 1e-9, 4.0 - 1e-9);
  const Eigen::MatrixXd P = arap_test::targets(V, h, 1e-9, 1.2, 0.5, 4.0);
  for (auto energy : {ArapEnergy::Spokes, ArapEnergy::SpokesAndRims, ArapEnergy::Elements}) {
    ArapOptions o;
    o.energy = energy;
    o.max_iterations = 50;
    o.tolerance = 0;
    o.displacement_tolerance = 0;
    ArapSolver<double, 3> solver;
    Eigen::MatrixXd U;
    const deform::ArapResult r = arap_test::compute_and_solve(solver, V, F, h, P, o, U);
    CHECK(r.iterations == 50);
    REQUIRE(r.energy_history.size() == 50);
    CHECK(arap_test::max_increase(r.energy_history) <= 1e-12 * r.initial_energy);
    CHECK(r.energy < 0.5 * r.initial_energy);
    CHECK(r.energy == Approx(solver.energy(U)).epsilon(1e-9));
    for (std::size_t k = 0; k < h.size(); ++k) CHECK((U.row(h[k]) - P.row(static_cast<Eigen::Index>(k))).norm() == 0.0);
  }
}

TEST_CASE("ARAP reuses its factorization across solves") {
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  deform::mesh::make_grid(12, 6, 2.0, 1.0, V, F, {0.1, 0.2, 3});
  const auto h = arap_test::ends(V, 1e-9, 2.0 - 1e-9);
  ArapSolver<double, 3> solver;
  REQUIRE(solver.compute(V, F, h).info().ok());
  CHECK(solver.diagnostics().factorizations == 1);
  Eigen::MatrixXd U = V;
  for (double bend : {0.3, 0.6, 0.9}) {
    const deform::ArapResult r = solver.solve(arap_test::targets(V, h, 1e-9, 0.0, bend, 2.0), U);
    REQUIRE(r.status.ok());
    CHECK(r.iterations > 0);
  }
  CHECK(solver.diagnostics().factorizations == 1);
}

TEST_CASE("ARAP stops on the tolerance and reports iterations") {
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  deform::mesh::make_grid(16, 4, 4.0, 1.0, V, F);
  const auto h = arap_test::ends(V, 1e-9, 4.0 - 1e-9);
  ArapOptions o;
  o.max_iterations = 1000;
  o.tolerance = 1e-4;
  o.displacement_tolerance = 0;  // the energy rule alone
  ArapSolver<double, 3> solver;
  REQUIRE(solver.compute(V, F, h, o).info().ok());
  Eigen::MatrixXd U = V;
  const auto r = solver.solve(arap_test::targets(V, h, 1e-9, 0.0, 1.0, 4.0), U);
  REQUIRE(r.status.ok());
  CHECK(r.converged);
  CHECK(r.stop == deform::ArapStop::EnergyTolerance);
  CHECK(r.iterations < 1000);
  CHECK(static_cast<int>(r.energy_history.size()) == r.iterations);
  const auto& e = r.energy_history;
  REQUIRE(e.size() >= 2);
  CHECK(e[e.size() - 2] - e.back() <= 1e-4 * e[e.size() - 2]);
}

TEST_CASE("ARAP with every vertex a handle returns the targets") {
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  deform::mesh::make_grid(4, 3, 1.0, 1.0, V, F);
  std::vector<int> all(static_cast<std::size_t>(V.rows()));
  for (int i = 0; i < V.rows(); ++i) all[i] = i;
  ArapSolver<double, 3> solver;
  REQUIRE(solver.compute(V, F, all).info().ok());
  CHECK(solver.diagnostics().free_vertices == 0);
  Eigen::MatrixXd U = Eigen::MatrixXd::Zero(V.rows(), 3);
  const auto r = solver.solve(V, U);
  REQUIRE(r.status.ok());
  CHECK((U - V).norm() == 0.0);
  CHECK(std::abs(r.energy) < 1e-12);
}

TEST_CASE("ARAP: a rigid motion of the handles moves the mesh rigidly, every energy") {
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  deform::mesh::make_tube(10, 8, 0.4, 2.0, V, F, {0.1, 0.3, 5});
  const auto h = arap_test::ends(V, 1e-9, 2.0 - 1e-9);
  const Eigen::Matrix3d Q = Eigen::AngleAxisd(0.8, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  const Eigen::RowVector3d t(0.3, -1.0, 2.0);
  const Eigen::MatrixXd W = (V * Q.transpose()).rowwise() + t;
  Eigen::MatrixXd P(static_cast<Eigen::Index>(h.size()), 3);
  for (std::size_t k = 0; k < h.size(); ++k) P.row(static_cast<Eigen::Index>(k)) = W.row(h[k]);
  for (auto energy : {ArapEnergy::Spokes, ArapEnergy::SpokesAndRims, ArapEnergy::Elements}) {
    ArapOptions o;
    o.energy = energy;
    o.max_iterations = 1000;
    o.tolerance = 0;
    o.displacement_tolerance = 0;
    ArapSolver<double, 3> solver;
    REQUIRE(solver.compute(V, F, h, o).info().ok());
    Eigen::MatrixXd U = V;
    const auto r = solver.solve(P, U);
    REQUIRE(r.status.ok());
    CHECK(std::abs(solver.energy(W)) < 1e-9);
    INFO("energy " << static_cast<int>(energy) << " iterations " << r.iterations);
    CHECK(arap_test::max_increase(r.energy_history) <= 1e-12 * r.initial_energy);
    // Per-triangle rotations of a surface admit isometric bends at zero
    // energy, so for Elements only the energy must vanish; the shape is
    // checked where it is well posed (2D, tets: arap/variants_test.cpp).
    if (energy == ArapEnergy::Elements) {
      CHECK(r.energy < 1e-9);
      continue;
    }
    CHECK((U - W).cwiseAbs().maxCoeff() < 1e-6);
    CHECK(r.energy < 1e-9);
  }
}

namespace {

// Dense, independent Spokes ARAP (Sorkine & Alexa 2007) for tiny meshes:
// weights from angles, per-vertex edge sums, dense LDLT of the free block.
Eigen::MatrixXd dense_spokes_arap(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F, const std::vector<int>& h,
                                  const Eigen::MatrixXd& P, int iterations) {
  const int n = static_cast<int>(V.rows());
  Eigen::MatrixXd W = Eigen::MatrixXd::Zero(n, n);
  for (int f = 0; f < F.rows(); ++f)
    for (int k = 0; k < 3; ++k) {
      const int a = F(f, k), b = F(f, (k + 1) % 3), c = F(f, (k + 2) % 3);
      const Eigen::Vector3d u = V.row(b) - V.row(a), v = V.row(c) - V.row(a);
      const double angle = std::acos(u.normalized().dot(v.normalized()));
      W(b, c) += 0.5 / std::tan(angle);
      W(c, b) += 0.5 / std::tan(angle);
    }
  std::vector<int> fixed(n, -1);
  for (std::size_t k = 0; k < h.size(); ++k) fixed[h[k]] = static_cast<int>(k);
  Eigen::MatrixXd L = Eigen::MatrixXd::Zero(n, n);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j)
      if (i != j && W(i, j) != 0) L(i, i) += W(i, j), L(i, j) -= W(i, j);
  std::vector<int> freev;
  for (int i = 0; i < n; ++i)
    if (fixed[i] < 0) freev.push_back(i);
  const int nf = static_cast<int>(freev.size());
  Eigen::MatrixXd Lff(nf, nf);
  for (int a = 0; a < nf; ++a)
    for (int b = 0; b < nf; ++b) Lff(a, b) = L(freev[a], freev[b]);
  Eigen::LDLT<Eigen::MatrixXd> ldlt(Lff);
  Eigen::MatrixXd U = V;
  for (std::size_t k = 0; k < h.size(); ++k) U.row(h[k]) = P.row(static_cast<Eigen::Index>(k));
  std::vector<Eigen::Matrix3d> R(n);
  for (int it = 0; it < iterations; ++it) {
    for (int i = 0; i < n; ++i) {
      Eigen::Matrix3d S = Eigen::Matrix3d::Zero();
      for (int j = 0; j < n; ++j)
        if (W(i, j) != 0) S += W(i, j) * (U.row(i) - U.row(j)).transpose() * (V.row(i) - V.row(j));
      Eigen::JacobiSVD<Eigen::Matrix3d> svd(S, Eigen::ComputeFullU | Eigen::ComputeFullV);
      Eigen::Matrix3d Uu = svd.matrixU();
      if ((Uu * svd.matrixV().transpose()).determinant() < 0) Uu.col(2) *= -1;
      R[i] = Uu * svd.matrixV().transpose();
    }
    Eigen::MatrixXd b(nf, 3);
    for (int a = 0; a < nf; ++a) {
      const int i = freev[a];
      Eigen::RowVector3d r = Eigen::RowVector3d::Zero();
      for (int j = 0; j < n; ++j) {
        if (W(i, j) == 0) continue;
        r += 0.5 * W(i, j) * ((R[i] + R[j]) * (V.row(i) - V.row(j)).transpose()).transpose();
        if (fixed[j] >= 0) r += W(i, j) * U.row(j);
      }
      b.row(a) = r;
    }
    const Eigen::MatrixXd X = ldlt.solve(b);
    for (int a = 0; a < nf; ++a) U.row(freev[a]) = X.row(a);
  }
  return U;
}

}  // namespace

TEST_CASE("ARAP Spokes at convergence matches a dense reference") {
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  deform::mesh::make_grid(6, 3, 2.0, 1.0, V, F, {0.15, 0.3, 7});
  const auto h = arap_test::ends(V, 1e-9, 2.0 - 1e-9);
  const Eigen::MatrixXd P = arap_test::targets(V, h, 1e-9, 0.7, 0.9, 2.0);
  const Eigen::MatrixXd ref = dense_spokes_arap(V, F, h, P, 2000);
  ArapOptions o;
  o.energy = ArapEnergy::Spokes;
  o.max_iterations = 2000;
  o.tolerance = 0;
  o.displacement_tolerance = 0;
  ArapSolver<double, 3> solver;
  REQUIRE(solver.compute(V, F, h, o).info().ok());
  Eigen::MatrixXd U = V;
  REQUIRE(solver.solve(P, U).status.ok());
  CHECK((U - ref).cwiseAbs().maxCoeff() < 1e-8);
  CHECK((U - V).cwiseAbs().maxCoeff() > 0.1);  // it did deform
}

// Plain steps take the quadratic term from the global step's own equations,
// (L x)_free = B - bfix, instead of a pass over L; the reported energy must
// still be the energy of the returned positions, on one thread and two
// (threads split from 4096 cells), for every energy, with many fixed rows.
TEST_CASE("ARAP plain steps report the energy of the returned positions") {
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  deform::mesh::make_grid(100, 50, 4.0, 2.0, V, F, {0.2, 0.1, 7});
  std::vector<int> h = arap_test::ends(V, 1e-9, 4.0 - 1e-9);
  for (int i = 0; i < V.rows(); i += 9) h.push_back(i);  // scattered handles: fixed rows inside too
  std::sort(h.begin(), h.end());
  h.erase(std::unique(h.begin(), h.end()), h.end());
  const Eigen::MatrixXd P = arap_test::targets(V, h, 1e-9, 0.7, 0.6, 4.0);
  for (auto energy : {ArapEnergy::Spokes, ArapEnergy::SpokesAndRims, ArapEnergy::Elements})
    for (bool parallel : {false, true}) {
      ArapOptions o;
      o.energy = energy;
      o.acceleration = deform::ArapAcceleration::None;
      o.parallel = parallel;
      o.max_iterations = 12;
      o.tolerance = 0;
      o.displacement_tolerance = 0;
      ArapSolver<double, 3> solver;
      Eigen::MatrixXd U;
      const deform::ArapResult r = arap_test::compute_and_solve(solver, V, F, h, P, o, U);
      CHECK(arap_test::max_increase(r.energy_history) <= 1e-12 * r.initial_energy);
      CHECK(std::abs(r.energy - solver.energy(U)) <= 1e-11 * r.initial_energy);
    }
}

// The energy is a difference of terms that grow with |U|^2; taken about a
// point of the shape (detail::laplacian_row_quadratic) it must not depend on
// where the mesh sits. Taken about the origin, a rest pose 1e5 away read
// 1.6e-3 instead of 0 and the bent grid's energy 14% too high, and at 1e7 the
// history rose.
TEST_CASE("ARAP energies do not depend on where the mesh sits") {
  Eigen::MatrixXd V0;
  Eigen::MatrixXi F;
  deform::mesh::make_grid(40, 10, 4.0, 1.0, V0, F, {0.2, 0.1, 1});
  const auto h = arap_test::ends(V0, 1e-9, 4.0 - 1e-9);
  const Eigen::MatrixXd P0 = arap_test::targets(V0, h, 1e-9, 0.5, 0.8, 4.0);
  for (auto energy : {ArapEnergy::Spokes, ArapEnergy::SpokesAndRims, ArapEnergy::Elements})
    for (auto acceleration :
         {deform::ArapAcceleration::None, deform::ArapAcceleration::Lbfgs, deform::ArapAcceleration::Nesterov}) {
      ArapOptions o;
      o.energy = energy;
      o.acceleration = acceleration;
      o.max_iterations = 40;
      o.tolerance = 0;
      o.displacement_tolerance = 0;
      double reference = 0;
      for (double offset : {0.0, 1e5, 1e7}) {
        CAPTURE(static_cast<int>(energy), static_cast<int>(acceleration), offset);
        const Eigen::MatrixXd V = V0.array() + offset, P = P0.array() + offset;
        ArapSolver<double, 3> solver;
        Eigen::MatrixXd U;
        const deform::ArapResult r = arap_test::compute_and_solve(solver, V, F, h, P, o, U);
        if (offset == 0) reference = r.energy;
        CHECK(std::abs(solver.energy(V)) <= 1e-12 * r.initial_energy);
        CHECK(arap_test::max_increase(r.energy_history) <= 1e-12 * r.initial_energy);
        // L-BFGS's line searches make its path sensitive: 2e-8 apart at 1e5.
        CHECK(r.energy == Approx(reference).epsilon(1e-7));
        // U itself is rounded to eps |offset| when written out.
        CHECK(solver.energy(U) == Approx(r.energy).epsilon(offset < 1e6 ? 1e-9 : 1e-7));
      }
    }
}

// solve() iterates on positions less the fixed rows' centroid, so a float
// solver keeps its precision on a mesh far from the origin, or with handles
// dragged far from the guess (at 1e5 a float position by itself is only
// good to 4e-3): it matches the double solver on the same scene.
TEST_CASE("ARAP in float solves a mesh far from the origin as well as near it") {
  Eigen::MatrixXd V0;
  Eigen::MatrixXi F;
  deform::mesh::make_grid(40, 10, 4.0, 1.0, V0, F, {0.2, 0.1, 1});
  const auto h = arap_test::ends(V0, 1e-9, 4.0 - 1e-9);
  const Eigen::MatrixXd P0 = arap_test::targets(V0, h, 1e-9, 0.5, 0.8, 4.0);
  ArapOptions o;
  o.acceleration = deform::ArapAcceleration::None;
  o.max_iterations = 40;
  o.tolerance = 0;
  o.displacement_tolerance = 0;
  // (mesh and guess, targets) offsets.
  for (auto [mesh_offset, target_offset] : {std::pair{0.0, 0.0}, {1e5, 1e5}, {0.0, 1e5}}) {
    CAPTURE(mesh_offset, target_offset);
    const Eigen::MatrixXd V = V0.array() + mesh_offset, P = P0.array() + target_offset;
    ArapSolver<double, 3> reference;
    Eigen::MatrixXd Ud;
    const deform::ArapResult rd = arap_test::compute_and_solve(reference, V, F, h, P, o, Ud);
    ArapSolver<float, 3> solver;
    REQUIRE(solver.compute(V, F, h, o).info().ok());
    Eigen::MatrixXd U = V;
    const deform::ArapResult r = solver.solve(P, U);
    REQUIRE(r.status.ok());
    CHECK((U - Ud).cwiseAbs().maxCoeff() < 1e-3);  // float rounding over 40 iterations: 1.2e-4 without -march=native
    CHECK(r.energy == Approx(rd.energy).epsilon(1e-3));
  }
}
