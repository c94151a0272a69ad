// ARAP variants: Elements on tets and 2D triangles, 2D, float, Anderson, L-BFGS, ROI.
#include <catch2/catch.hpp>

#include "arap/arap_fixtures.hpp"

using deform::ArapAcceleration;
using deform::ArapEnergy;
using deform::ArapOptions;
using deform::ArapSolver;

namespace {

template <class Scalar, int Dim, class DV>
void check_rigid(const DV& V, const Eigen::MatrixXi& F, const std::vector<int>& h, ArapEnergy energy,
                 const Eigen::Matrix<double, Dim, Dim>& Q, double tol) {
  using MatX = Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>;
  const Eigen::MatrixXd W = V * Q.transpose();
  MatX P(static_cast<Eigen::Index>(h.size()), Dim);
  for (std::size_t k = 0; k < h.size(); ++k) P.row(static_cast<Eigen::Index>(k)) = W.row(h[k]).template cast<Scalar>();
  ArapOptions o;
  o.energy = energy;
  o.max_iterations = 500;
  o.tolerance = 0;
  o.displacement_tolerance = 0;
  ArapSolver<Scalar, Dim> solver;
  const MatX Vs = V.template cast<Scalar>();
  REQUIRE(solver.compute(Vs, F, h, o).info().ok());
  MatX U = Vs;
  const auto r = solver.solve(P, U);
  REQUIRE(r.status.ok());
  INFO("energy type " << static_cast<int>(energy));
  CHECK((U.template cast<double>() - W).cwiseAbs().maxCoeff() < tol);
  CHECK(arap_test::max_increase(r.energy_history) <= 1e-6 * r.initial_energy);
}

}  // namespace

TEST_CASE("ARAP on tets: rigid motions for every energy, bending is monotone") {
  Eigen::MatrixXd V;
  Eigen::MatrixXi T;
  deform::mesh::make_tet_box(6, 2, 2, 3.0, 1.0, 1.0, V, T, {0.1, 0, 2});
  const auto h = arap_test::ends(V, 1e-9, 3.0 - 1e-9);
  const Eigen::Matrix3d Q = Eigen::AngleAxisd(0.6, Eigen::Vector3d(0, 1, 1).normalized()).toRotationMatrix();
  for (auto e : {ArapEnergy::Spokes, ArapEnergy::SpokesAndRims, ArapEnergy::Elements})
    check_rigid<double, 3>(V, T, h, e, Q, 1e-7);
  ArapOptions o;
  o.energy = ArapEnergy::Elements;
  o.tolerance = 0;
  o.displacement_tolerance = 0;
  o.max_iterations = 40;
  ArapSolver<double, 3> solver;
  REQUIRE(solver.compute(V, T, h, o).info().ok());
  CHECK(solver.diagnostics().cells == T.rows());
  Eigen::MatrixXd U = V;
  const auto r = solver.solve(arap_test::targets(V, h, 1e-9, 0.8, 0.6, 3.0), U);
  REQUIRE(r.status.ok());
  CHECK(arap_test::max_increase(r.energy_history) <= 1e-12 * r.initial_energy);
  CHECK(r.energy < 0.5 * r.initial_energy);
}

TEST_CASE("ARAP in 2D, double and float, every energy") {
  Eigen::MatrixXd V3;
  Eigen::MatrixXi F;
  deform::mesh::make_grid(8, 4, 2.0, 1.0, V3, F, {0.15, 0.3, 9});
  const Eigen::MatrixXd V = V3.leftCols(2);
  const auto h = arap_test::ends(V, 1e-9, 2.0 - 1e-9);
  const Eigen::Matrix2d Q = Eigen::Rotation2Dd(0.9).toRotationMatrix();
  for (auto e : {ArapEnergy::Spokes, ArapEnergy::SpokesAndRims, ArapEnergy::Elements}) {
    check_rigid<double, 2>(V, F, h, e, Q, 1e-7);
    check_rigid<float, 2>(V, F, h, e, Q, 2e-4);
  }
}

TEST_CASE("ARAP float agrees with double in 3D") {
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  deform::mesh::make_tube(10, 10, 0.5, 3.0, V, F);
  const auto h = arap_test::ends(V, 1e-9, 3.0 - 1e-9);
  const Eigen::MatrixXd P = arap_test::targets(V, h, 1e-9, 0.9, 0.4, 3.0);
  ArapOptions o;
  o.max_iterations = 30;
  o.tolerance = 0;
  o.displacement_tolerance = 0;
  ArapSolver<double, 3> sd;
  ArapSolver<float, 3> sf;
  REQUIRE(sd.compute(V, F, h, o).info().ok());
  const Eigen::MatrixXf Vf = V.cast<float>();
  REQUIRE(sf.compute(Vf, F, h, o).info().ok());
  Eigen::MatrixXd Ud = V;
  Eigen::MatrixXf Uf = Vf;
  const auto rd = sd.solve(P, Ud);
  const Eigen::MatrixXf Pf = P.cast<float>();
  const auto rf = sf.solve(Pf, Uf);
  REQUIRE(rd.status.ok());
  REQUIRE(rf.status.ok());
  CHECK((Uf.cast<double>() - Ud).cwiseAbs().maxCoeff() < 1e-3);
  CHECK(rf.energy == Approx(rd.energy).epsilon(1e-3));
}

namespace {

/// Plain local-global and an accelerated solve from the rest pose to a 1e-6
/// relative energy change: the accelerated one is monotone, needs at most
/// 1 / min_speedup of the iterations and ends no higher (up to the
/// tolerance's slack).
template <class Scalar, int Dim>
void check_against_plain(ArapAcceleration acceleration, const Eigen::MatrixXd& V, const Eigen::MatrixXi& F,
                         const std::vector<int>& h, const Eigen::MatrixXd& P, ArapEnergy energy, double min_speedup) {
  using MatX = Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>;
  ArapOptions o;
  o.energy = energy;
  o.max_iterations = 20000;
  o.tolerance = 1e-6;
  o.displacement_tolerance = 0;  // the energy rule alone
  o.acceleration = ArapAcceleration::None;
  ArapSolver<Scalar, Dim> plain, fast;
  const MatX Vs = V.template cast<Scalar>(), Ps = P.template cast<Scalar>();
  REQUIRE(plain.compute(Vs, F, h, o).info().ok());
  o.acceleration = acceleration;
  REQUIRE(fast.compute(Vs, F, h, o).info().ok());
  MatX Up = Vs, Ul = Vs;
  const auto rp = plain.solve(Ps, Up);
  const auto rl = fast.solve(Ps, Ul);
  REQUIRE(rp.status.ok());
  REQUIRE(rl.status.ok());
  INFO("Dim " << Dim << (sizeof(Scalar) == 4 ? " float" : " double") << ", energy " << static_cast<int>(energy)
                << ": plain " << rp.iterations << " (E " << rp.energy << "), acceleration "
                << static_cast<int>(acceleration) << " " << rl.iterations << " (E " << rl.energy << ", rejected "
                << rl.rejected_accelerations << ")");
  CHECK(rp.converged);
  CHECK(rl.converged);
  // Accepted steps lower the energy as computed; a plain step (a rejected
  // one's replacement) lowers it in exact arithmetic: only rounding may show.
  const double noise = (sizeof(Scalar) == 4 ? 1e-5 : 1e-12) * rl.initial_energy;
  CHECK(arap_test::max_increase(rl.energy_history) <= noise);
  CHECK(rl.iterations * min_speedup <= static_cast<double>(rp.iterations));
  CHECK(rl.energy <= rp.energy * (1 + 1e-3));
  // The reported energy is the returned U's.
  CHECK(fast.energy(Ul) == Approx(rl.energy).epsilon(1e-4));
  for (std::size_t k = 0; k < h.size(); ++k)
    CHECK((Ul.row(h[k]) - Ps.row(static_cast<Eigen::Index>(k))).norm() == 0);
  if (acceleration == ArapAcceleration::Nesterov) {
    // Its tolerance is tested on a plain step: one more from the result
    // lowers the energy by less than the tolerance.
    o.acceleration = ArapAcceleration::None;
    o.max_iterations = 1;
    o.tolerance = 0;
    o.displacement_tolerance = 0;
    REQUIRE(plain.compute(Vs, F, h, o).info().ok());
    MatX U1 = Ul;
    const auto r1 = plain.solve(Ps, U1);
    REQUIRE(r1.status.ok());
    // Slack for the energy's rounding.
    CHECK(r1.initial_energy - r1.energy <= (sizeof(Scalar) == 4 ? 2e-6 : 1.2e-6) * r1.initial_energy);
  }
}

}  // namespace

TEST_CASE("ARAP Anderson: monotone, at least 3x fewer iterations, no higher energy") {
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  deform::mesh::make_tube(12, 24, 0.5, 6.0, V, F);
  const auto h = arap_test::ends(V, 1e-9, 6.0 - 1e-9);
  const Eigen::MatrixXd P = arap_test::targets(V, h, 1e-9, 1.5, 0.8, 6.0);
  check_against_plain<double, 3>(ArapAcceleration::Anderson, V, F, h, P, ArapEnergy::SpokesAndRims, 3);
}

namespace {

/// check_against_plain on a twisted tube (two energies, float), a bent grid,
/// a tet bar and a 2D strip.
void check_bench_shapes(ArapAcceleration acceleration) {
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  deform::mesh::make_tube(12, 24, 0.5, 6.0, V, F);
  auto h = arap_test::ends(V, 1e-9, 6.0 - 1e-9);
  Eigen::MatrixXd P = arap_test::targets(V, h, 1e-9, 1.5, 0.8, 6.0);
  check_against_plain<double, 3>(acceleration, V, F, h, P, ArapEnergy::SpokesAndRims, 3);
  check_against_plain<double, 3>(acceleration, V, F, h, P, ArapEnergy::Spokes, 3);
  check_against_plain<float, 3>(acceleration, V, F, h, P, ArapEnergy::SpokesAndRims, 3);

  deform::mesh::make_grid(40, 10, 4.0, 1.0, V, F, {0.2, 0.1, 7});
  h = arap_test::ends(V, 1e-9, 4.0 - 1e-9);
  P = arap_test::targets(V, h, 1e-9, 0.0, 0.9, 4.0);
  check_against_plain<double, 3>(acceleration, V, F, h, P, ArapEnergy::SpokesAndRims, 3);

  Eigen::MatrixXi T;
  deform::mesh::make_tet_box(10, 3, 3, 4.0, 1.0, 1.0, V, T, {0.1, 0, 2});
  h = arap_test::ends(V, 1e-9, 4.0 - 1e-9);
  P = arap_test::targets(V, h, 1e-9, 0.8, 0.6, 4.0);
  check_against_plain<double, 3>(acceleration, V, T, h, P, ArapEnergy::Elements, 3);

  // 2D: a strip bent in its plane by turning its right end.
  deform::mesh::make_grid(30, 6, 5.0, 1.0, V, F, {0.1, 0.2, 4});
  const Eigen::MatrixXd V2 = V.leftCols(2);
  h = arap_test::ends(V2, 1e-9, 5.0 - 1e-9);
  Eigen::MatrixXd P2(static_cast<Eigen::Index>(h.size()), 2);
  const Eigen::Matrix2d turn = Eigen::Rotation2Dd(1.0).toRotationMatrix();
  for (std::size_t k = 0; k < h.size(); ++k) {
    const Eigen::Vector2d p = V2.row(h[k]).transpose();
    P2.row(static_cast<Eigen::Index>(k)) = (p.x() > 1 ? Eigen::Vector2d(turn * (p - Eigen::Vector2d(5, 0)) + Eigen::Vector2d(4, 1.5)) : p).transpose();
  }
  // Plain local-global needs only ~75 iterations here: ask for 2x, and 1.5x
  // of Nesterov, whose momentum k / (k + 3) takes iterations to build up.
  const double short_speedup = acceleration == ArapAcceleration::Nesterov ? 1.5 : 2;
  check_against_plain<double, 2>(acceleration, V2, F, h, P2, ArapEnergy::SpokesAndRims, short_speedup);
  check_against_plain<float, 2>(acceleration, V2, F, h, P2, ArapEnergy::Elements, short_speedup);
}

}  // namespace

TEST_CASE("ARAP L-BFGS: monotone, at least 3x fewer iterations, no higher energy (tube, grid, tets, 2D, float)") {
  check_bench_shapes(ArapAcceleration::Lbfgs);
}

TEST_CASE("ARAP Nesterov: monotone, at least 3x fewer iterations (1.5x on a short 2D run), no higher energy (tube, grid, tets, 2D, float)") {
  check_bench_shapes(ArapAcceleration::Nesterov);
}

// Momentum can carry the energy through a near-flat stretch before it turns,
// where a step drops less than the tolerance while a plain step from the
// same point drops far more (a scratch prototype of this scheme stopped so
// on this grid, 4% above the minimum). solve() tests the tolerance on plain
// steps. The library's own run does not stall here (a reviewer's probe: a
// stop on any step ends at iteration 662, the same shape), so this checks
// the contract on the bench's scene; it does not reproduce the stall.
TEST_CASE("ARAP Nesterov: stops where a plain step lowers the energy by less than the tolerance (10k grid)") {
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  deform::mesh::make_grid(200, 50, 4.0, 1.0, V, F, {0.2, 0.1, 1});
  const auto h = arap_test::ends(V, 1e-9, 4.0 - 1e-9);
  // bench_arap's grid: the right end turned by 0.8 about y and lifted.
  Eigen::MatrixXd P(static_cast<Eigen::Index>(h.size()), 3);
  const Eigen::Matrix3d bend = Eigen::AngleAxisd(-0.8, Eigen::Vector3d::UnitY()).toRotationMatrix();
  for (std::size_t k = 0; k < h.size(); ++k) {
    const Eigen::Vector3d p = V.row(h[k]).transpose();
    P.row(static_cast<Eigen::Index>(k)) =
        (p.x() > 1 ? Eigen::Vector3d(bend * (p - Eigen::Vector3d(4, 0, 0)) + Eigen::Vector3d(3.2, 0, 1.6)) : p).transpose();
  }
  ArapOptions o;
  o.acceleration = ArapAcceleration::Nesterov;
  o.max_iterations = 5000;
  o.tolerance = 1e-6;
  o.displacement_tolerance = 0;  // the energy rule alone
  ArapSolver<double, 3> solver;
  REQUIRE(solver.compute(V, F, h, o).info().ok());
  Eigen::MatrixXd U = V;
  const auto r = solver.solve(P, U);
  REQUIRE(r.status.ok());
  CHECK(r.converged);
  CHECK(arap_test::max_increase(r.energy_history) <= 1e-12 * r.initial_energy);
  o.acceleration = ArapAcceleration::None;
  o.max_iterations = 1;
  o.tolerance = 0;
  o.displacement_tolerance = 0;
  REQUIRE(solver.compute(V, F, h, o).info().ok());
  const auto r1 = solver.solve(P, U);
  REQUIRE(r1.status.ok());
  INFO("Nesterov: " << r.iterations << " iterations, E " << r.energy << "; a plain step from there drops "
                    << (r1.initial_energy - r1.energy) / r1.initial_energy);
  CHECK(r1.initial_energy - r1.energy <= 1.2e-6 * r1.initial_energy);
}

TEST_CASE("ARAP L-BFGS and Nesterov: rigid handle motions stay rigid, switching to them keeps the factor") {
  for (const ArapAcceleration acceleration : {ArapAcceleration::Lbfgs, ArapAcceleration::Nesterov}) {
    INFO("acceleration " << static_cast<int>(acceleration));
    Eigen::MatrixXd V;
    Eigen::MatrixXi F;
    deform::mesh::make_tube(10, 16, 0.5, 4.0, V, F);
    const auto h = arap_test::ends(V, 1e-9, 4.0 - 1e-9);
    const Eigen::Matrix3d Q = Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
    const Eigen::MatrixXd W = V * Q.transpose();
    Eigen::MatrixXd Pr(static_cast<Eigen::Index>(h.size()), 3);
    for (std::size_t k = 0; k < h.size(); ++k) Pr.row(static_cast<Eigen::Index>(k)) = W.row(h[k]);
    ArapOptions o;
    o.max_iterations = 300;
    o.tolerance = 0;
    o.displacement_tolerance = 0;
    o.acceleration = acceleration;
    ArapSolver<double, 3> solver;
    REQUIRE(solver.compute(V, F, h, o).info().ok());
    Eigen::MatrixXd U = V;
    const auto r = solver.solve(Pr, U);
    REQUIRE(r.status.ok());
    CHECK((U - W).cwiseAbs().maxCoeff() < 1e-7);
    CHECK(r.energy <= 1e-12 * r.initial_energy);
    CHECK(arap_test::max_increase(r.energy_history) <= 1e-12 * r.initial_energy);

    // Same mesh, plain first, then the acceleration by a second compute(): no new
    // factorization, and the same result as a solver built for it.
    const Eigen::MatrixXd P = arap_test::targets(V, h, 1e-9, 1.2, 0.5, 4.0);
    o.max_iterations = 40;
    o.acceleration = ArapAcceleration::None;
    ArapSolver<double, 3> switched;
    REQUIRE(switched.compute(V, F, h, o).info().ok());
    o.acceleration = acceleration;
    o.lbfgs_memory = 6;
    REQUIRE(switched.compute(V, F, h, o).info().ok());
    CHECK(switched.diagnostics().factorizations == 1);
    ArapSolver<double, 3> fresh;
    REQUIRE(fresh.compute(V, F, h, o).info().ok());
    Eigen::MatrixXd Us = V, Uf = V;
    const auto rs = switched.solve(P, Us);
    const auto rf = fresh.solve(P, Uf);
    REQUIRE(rs.status.ok());
    REQUIRE(rf.status.ok());
    CHECK((Us - Uf).cwiseAbs().maxCoeff() <= 1e-12);
    CHECK(rs.iterations == rf.iterations);
    // Solving again from the same start gives the same result: nothing
    // carries over from the last solve's pairs.
    Eigen::MatrixXd Ua = V;
    const auto ra = switched.solve(P, Ua);
    CHECK((Ua - Us).cwiseAbs().maxCoeff() == 0);
    CHECK(ra.energy == rs.energy);
  }
}

TEST_CASE("ARAP ROI: outside vertices stay, the factor is of the ROI's size, same as fixing them") {
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  deform::mesh::make_grid(30, 6, 5.0, 1.0, V, F, {0.1, 0.2, 4});
  // ROI: x in [1, 3]; handles: x <= 1.2 fixed, x in [2.8, 3] moved.
  std::vector<int> roi, h, h_move;
  for (int i = 0; i < V.rows(); ++i) {
    if (V(i, 0) >= 1 - 1e-9 && V(i, 0) <= 3 + 1e-9) roi.push_back(i);
    if (V(i, 0) >= 1 - 1e-9 && V(i, 0) <= 1.2) h.push_back(i);
  }
  for (int i = 0; i < V.rows(); ++i)
    if (V(i, 0) >= 2.8 && V(i, 0) <= 3 + 1e-9) h.push_back(i);
  Eigen::MatrixXd P(static_cast<Eigen::Index>(h.size()), 3);
  for (std::size_t k = 0; k < h.size(); ++k)
    P.row(static_cast<Eigen::Index>(k)) = V.row(h[k]) + (V(h[k], 0) > 2 ? Eigen::RowVector3d(0, 0.2, 0.3) : Eigen::RowVector3d::Zero());
  ArapOptions o;
  o.roi = roi;
  o.max_iterations = 50;
  o.tolerance = 0;
  o.displacement_tolerance = 0;
  o.acceleration = ArapAcceleration::None;  // plain: the two set-ups agree to rounding
  ArapSolver<double, 3> local;
  REQUIRE(local.compute(V, F, h, o).info().ok());
  // Unknowns: the ROI less its handles; the system adds only the rings of
  // fixed vertices whose cells reach them.
  CHECK(local.diagnostics().free_vertices == static_cast<int>(roi.size() - h.size()));
  CHECK(local.diagnostics().system_size < 0.6 * static_cast<double>(V.rows()));
  Eigen::MatrixXd U = V;
  const auto r = local.solve(P, U);
  REQUIRE(r.status.ok());
  CHECK(arap_test::max_increase(r.energy_history) <= 1e-12 * r.initial_energy);
  for (int i = 0; i < V.rows(); ++i)
    if (V(i, 0) < 1 - 1e-9 || V(i, 0) > 3 + 1e-9) CHECK(U.row(i) == V.row(i));
  // Reference: the whole mesh, every vertex outside the ROI a handle where
  // U0 has it.
  std::vector<int> hall = h;
  for (int i = 0; i < V.rows(); ++i)
    if (V(i, 0) < 1 - 1e-9 || V(i, 0) > 3 + 1e-9) hall.push_back(i);
  o.roi.clear();
  ArapSolver<double, 3> whole;
  REQUIRE(whole.compute(V, F, hall, o).info().ok());
  auto whole_solve = [&](const Eigen::MatrixXd& U0) {
    Eigen::MatrixXd Pall(static_cast<Eigen::Index>(hall.size()), 3);
    Pall.topRows(P.rows()) = P;
    for (std::size_t k = h.size(); k < hall.size(); ++k) Pall.row(static_cast<Eigen::Index>(k)) = U0.row(hall[k]);
    Eigen::MatrixXd Uw = U0;
    REQUIRE(whole.solve(Pall, Uw).status.ok());
    return Uw;
  };
  CHECK((U - whole_solve(V)).cwiseAbs().maxCoeff() < 1e-10);

  // An earlier edit moved the outside (a second region): the ROI's boundary
  // is read from U, nothing outside is written, and the result is the
  // whole-mesh solve with the outside fixed where U has it.
  Eigen::MatrixXd U0 = V;
  for (int i = 0; i < V.rows(); ++i)
    if (V(i, 0) > 3 + 1e-9) U0.row(i) += Eigen::RowVector3d(0.05 * (V(i, 0) - 3), 0.1, -0.2 * (V(i, 0) - 3));
  Eigen::MatrixXd Ue = U0;
  const auto re = local.solve(P, Ue);
  REQUIRE(re.status.ok());
  CHECK(arap_test::max_increase(re.energy_history) <= 1e-12 * re.initial_energy);
  for (int i = 0; i < V.rows(); ++i)
    if (V(i, 0) < 1 - 1e-9 || V(i, 0) > 3 + 1e-9) CHECK(Ue.row(i) == U0.row(i));
  CHECK((Ue - whole_solve(U0)).cwiseAbs().maxCoeff() < 1e-10);
}

TEST_CASE("ARAP: obtuse triangles (negative cotangents), with and without clamping") {
  // Rows of obtuse isosceles triangles: apex angles near 157 degrees, so
  // their cotangent weights are negative.
  const int columns = 12, rows = 4;
  Eigen::MatrixXd V((columns + 1) * (rows + 1), 3);
  auto id = [&](int c, int r) { return r * (columns + 1) + c; };
  for (int r = 0; r <= rows; ++r)
    for (int c = 0; c <= columns; ++c) V.row(id(c, r)) << c + 0.5 * (r % 2), 0.1 * r, 0.0;
  std::vector<Eigen::Vector3i> tris;
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < columns; ++c) {
      const int a = id(c, r), b = id(c + 1, r), p = id(c, r + 1), q = id(c + 1, r + 1);
      if (r % 2 == 0) {
        tris.emplace_back(a, b, p);
        tris.emplace_back(b, q, p);
      } else {
        tris.emplace_back(a, q, p);
        tris.emplace_back(a, b, q);
      }
    }
  Eigen::MatrixXi F(static_cast<Eigen::Index>(tris.size()), 3);
  for (std::size_t t = 0; t < tris.size(); ++t) F.row(static_cast<Eigen::Index>(t)) = tris[t].transpose();
  const std::vector<int> h = arap_test::ends(V, 0.5 + 1e-9, columns - 1e-9);
  const Eigen::MatrixXd P = arap_test::targets(V, h, 0.5 + 1e-9, 0.3, 0.5, columns);
  const Eigen::Matrix3d Q = Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  Eigen::MatrixXd results[2];
  for (const bool clamp : {false, true}) {
    INFO("clamp_negative_weights " << clamp);
    ArapOptions o;
    o.clamp_negative_weights = clamp;
    o.max_iterations = 300;
    o.tolerance = 0;
    o.displacement_tolerance = 0;
    ArapSolver<double, 3> solver;
    Eigen::MatrixXd U;
    const auto r = arap_test::compute_and_solve(solver, V, F, h, P, o, U);
    CHECK(std::isfinite(r.energy));
    CHECK(arap_test::max_increase(r.energy_history) <= 1e-12 * r.initial_energy);
    results[clamp] = U;
    // A rigid motion of the handles is still reproduced at zero energy.
    const Eigen::MatrixXd W = V * Q.transpose();
    Eigen::MatrixXd PW(static_cast<Eigen::Index>(h.size()), 3);
    for (std::size_t k = 0; k < h.size(); ++k) PW.row(static_cast<Eigen::Index>(k)) = W.row(h[k]);
    Eigen::MatrixXd UW = V;
    REQUIRE(solver.solve(PW, UW).status.ok());
    CHECK((UW - W).cwiseAbs().maxCoeff() < 1e-6);
    CHECK(std::abs(solver.energy(W)) < 1e-9);
  }
  // Clamping changes the weights, so the bent shapes differ.
  CHECK((results[0] - results[1]).cwiseAbs().maxCoeff() > 1e-4);
}
