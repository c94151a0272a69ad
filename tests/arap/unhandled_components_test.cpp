// ARAP: components without a handle follow the solved geometry rigidly
// (ArapUnhandledComponents::FollowNearest, the default), fall back to staying in
// place when the vertices they follow are collinear, and combine with an ROI
// and with handle changes.
#include <catch2/catch.hpp>

#include <deform/io/obj.hpp>
#include <deform/mesh/checks.hpp>

#include <fstream>

#include "arap/arap_fixtures.hpp"

using deform::ArapEnergy;
using deform::ArapOptions;
using deform::ArapSolver;
using deform::ArapUnhandledComponents;

namespace {

bool mentions(const deform::Status& s, const std::string& what) { return s.message().find(what) != std::string::npos; }

double diagonal(const Eigen::MatrixXd& V) { return (V.colwise().maxCoeff() - V.colwise().minCoeff()).norm(); }

/// Smallest distance between a vertex of component a and one of component b.
template <class M>
double gap(const M& X, const Eigen::VectorXi& comp, int a, int b) {
  double best = std::numeric_limits<double>::infinity();
  for (Eigen::Index i = 0; i < X.rows(); ++i) {
    if (comp[i] != a) continue;
    for (Eigen::Index j = 0; j < X.rows(); ++j)
      if (comp[j] == b) best = std::min(best, (X.row(i) - X.row(j)).template cast<double>().squaredNorm());
  }
  return std::sqrt(best);
}

/// Largest relative change of an edge length over the faces of components
/// other than `solved`, beyond the rounding of storing its ends in Scalar.
template <class M>
double follower_edge_error(const Eigen::MatrixXd& V, const M& U, const Eigen::MatrixXi& F, const Eigen::VectorXi& comp,
                           int solved) {
  double worst = 0;
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    for (int e = 0; e < 3; ++e) {
      const int a = F(f, e), b = F(f, (e + 1) % 3);
      if (comp[a] == solved) continue;
        // the rest lengths as the solver saw them (V in its Scalar)
      using S = typename M::Scalar;
      const double l0 = (V.row(a).template cast<S>() - V.row(b).template cast<S>()).template cast<double>().norm();
      const double l1 = (U.row(a) - U.row(b)).template cast<double>().norm();
      // Storing the four endpoints in Scalar moves the two lengths by up to
      // this much (on the teapot in float, 2.2e-5 relative for its shortest edges).
      const double size = std::max({U.row(a).template cast<double>().cwiseAbs().maxCoeff(),
                                    U.row(b).template cast<double>().cwiseAbs().maxCoeff(),
                                    V.row(a).cwiseAbs().maxCoeff(), V.row(b).cwiseAbs().maxCoeff()});
      const double rounding = 4 * std::sqrt(3.0) * std::numeric_limits<S>::epsilon() * size;
      if (l0 > 0) worst = std::max(worst, (std::abs(l1 - l0) - rounding) / l0);
    }
  return worst;
}

template <class Scalar>
void teapot_follows(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F, ArapEnergy energy, double edge_tolerance) {
  Eigen::VectorXi comp;
  REQUIRE(deform::mesh::connected_components(F, V.rows(), comp) == 4);
  std::vector<int> size(4, 0);
  for (Eigen::Index i = 0; i < V.rows(); ++i) ++size[comp[i]];
  const int body = static_cast<int>(std::max_element(size.begin(), size.end()) - size.begin());
  // Handles on the body only: its lowest 15% stay, its highest 15% turn by
  // 0.4 rad about y and shift sideways by a tenth of the diagonal.
  double lo = 1e300, hi = -1e300;
  for (Eigen::Index i = 0; i < V.rows(); ++i)
    if (comp[i] == body) lo = std::min(lo, V(i, 1)), hi = std::max(hi, V(i, 1));
  const double diag = diagonal(V);
  const Eigen::Matrix3d R = Eigen::AngleAxisd(0.4, Eigen::Vector3d::UnitY()).toRotationMatrix();
  std::vector<int> h;
  std::vector<Eigen::RowVector3d> targets;
  for (Eigen::Index i = 0; i < V.rows(); ++i) {
    if (comp[i] != body) continue;
    const Eigen::Vector3d v = V.row(i).transpose();
    if (v.y() < lo + 0.15 * (hi - lo)) h.push_back(static_cast<int>(i)), targets.push_back(v.transpose());
    if (v.y() > hi - 0.15 * (hi - lo))
      h.push_back(static_cast<int>(i)), targets.push_back((R * v + Eigen::Vector3d(0.1 * diag, 0, 0)).transpose());
  }
  using MatX = Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>;
  MatX P(static_cast<Eigen::Index>(h.size()), 3);
  for (std::size_t k = 0; k < h.size(); ++k) P.row(static_cast<Eigen::Index>(k)) = targets[k].cast<Scalar>();
  ArapOptions o;  // the default mode: FollowNearest
  o.energy = energy;
  o.max_iterations = 30;
  ArapSolver<Scalar, 3> solver;
  REQUIRE(solver.compute(V.cast<Scalar>(), F, h, o).info().ok());
  CHECK(solver.diagnostics().following_components == 3);
  CHECK(solver.diagnostics().kept_components == 0);
  CHECK(mentions(solver.info(), "3 components without handles follow"));
  MatX U = V.cast<Scalar>();
  const auto r = solver.solve(P, U);
  REQUIRE(r.status.ok());
  CHECK(arap_test::max_increase(r.energy_history) <= 1e-9 * r.initial_energy);
  CHECK(follower_edge_error(V, U, F, comp, body) <= edge_tolerance);
  for (int c = 0; c < 4; ++c) {
    if (c == body) continue;
    double moved = 0;
    for (Eigen::Index i = 0; i < V.rows(); ++i)
      if (comp[i] == c) moved = std::max(moved, (U.row(i).template cast<double>() - V.row(i)).norm());
    CHECK(moved > 0.02 * diag);  // it went with the body
    CHECK(std::abs(gap(U, comp, c, body) - gap(V, comp, c, body)) <= 0.01 * diag);
  }
}

}  // namespace

TEST_CASE("ARAP: the teapot's lid, spout and handle follow the body rigidly, every energy, float and double") {
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  if (!arap_test::shared_mesh("teapot", V, F)) return;
  for (const auto energy : {ArapEnergy::Spokes, ArapEnergy::SpokesAndRims, ArapEnergy::Elements}) {
    INFO("energy " << int(energy));
    teapot_follows<double>(V, F, energy, 1e-9);
    teapot_follows<float>(V, F, energy, 1e-5);
  }
}

namespace {

/// A handled bar (grid 8 x 3 over [0, 2] x [0, 1], bent and twisted) and a
/// small patch without handles 0.2 above its moving end: vertices
/// [0, n) are the bar's, [n, #V) the patch's; faces likewise.
struct TwoBars {
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  Eigen::VectorXi comp;
  std::vector<int> h;
  Eigen::MatrixXd P;
  Eigen::Index n = 0;       // vertices of the bar
  Eigen::Index n_faces = 0;  // faces of the bar
  Eigen::MatrixXd patch() const { return V.bottomRows(V.rows() - n); }
};

TwoBars two_bars() {
  TwoBars s;
  Eigen::MatrixXd V1, V2;
  Eigen::MatrixXi F1, F2;
  deform::mesh::make_grid(8, 3, 2.0, 1.0, V1, F1);
  deform::mesh::make_grid(2, 2, 0.3, 0.3, V2, F2);
  V2.rowwise() += Eigen::RowVector3d(1.5, 0.35, 0.2);
  s.n = V1.rows();
  s.n_faces = F1.rows();
  s.V.resize(V1.rows() + V2.rows(), 3);
  s.V << V1, V2;
  s.F.resize(F1.rows() + F2.rows(), 3);
  s.F << F1, F2.array() + static_cast<int>(s.n);
  s.h = arap_test::ends(V1, 1e-9, 2.0 - 1e-9);
  s.P = arap_test::targets(V1, s.h, 1e-9, 0.3, 0.5, 2.0);
  deform::mesh::connected_components(s.F, s.V.rows(), s.comp);
  return s;
}

}  // namespace

TEST_CASE("ARAP: a follower moves by the rigid fit of its nearest vertices' motion, and Error and KeepInPlace stay available") {
  TwoBars s = two_bars();
  ArapSolver<double, 3> solver;
  REQUIRE(solver.compute(s.V, s.F, s.h).info().ok());
  REQUIRE(solver.diagnostics().following_components == 1);
  Eigen::MatrixXd U = s.V;
  REQUIRE(solver.solve(s.P, U).status.ok());
  // Its motion is rigid and it stays next to the solved bar.
  CHECK(follower_edge_error(s.V, U, s.F, s.comp, 0) <= 1e-12);
  CHECK(std::abs(gap(U, s.comp, 1, 0) - gap(s.V, s.comp, 1, 0)) <= 0.01 * diagonal(s.V));
  CHECK((U.bottomRows(s.V.rows() - s.n) - s.patch()).norm() > 0.1);
  // The same solve with the follower taken away solves the bar alike.
  ArapSolver<double, 3> alone;
  Eigen::MatrixXd Ua;
  arap_test::compute_and_solve(alone, s.V.topRows(s.n), s.F.topRows(s.n_faces), s.h, s.P, ArapOptions(), Ua);
  CHECK((U.topRows(s.n) - Ua).norm() <= 1e-12);

  ArapOptions o;
  o.unhandled_components = ArapUnhandledComponents::KeepInPlace;
  REQUIRE(solver.compute(s.V, s.F, s.h, o).info().ok());
  CHECK(solver.diagnostics().kept_components == 1);
  U = s.V;
  REQUIRE(solver.solve(s.P, U).status.ok());
  CHECK(U.bottomRows(s.V.rows() - s.n) == s.patch());
  o.unhandled_components = ArapUnhandledComponents::Error;
  CHECK(!solver.compute(s.V, s.F, s.h, o).info().ok());
  CHECK(mentions(solver.info(), "has no handle"));
}

TEST_CASE("ARAP: a follower whose nearest vertices are collinear stays in place, and info() says so") {
  // The handled component is a fan: 21 vertices on the x axis and an apex far
  // above; the follower, a small triangle just below the axis, sees only
  // axis vertices among its nearest.
  const int m = 21;
  Eigen::MatrixXd V(m + 1 + 3, 3);
  for (int i = 0; i < m; ++i) V.row(i) << 0.1 * i, 0, 0;
  V.row(m) << 1.0, 100.0, 0;
  V.row(m + 1) << 0.9, -0.05, 0;
  V.row(m + 2) << 1.1, -0.05, 0;
  V.row(m + 3) << 1.0, -0.1, 0.01;
  Eigen::MatrixXi F(m - 1 + 1, 3);
  for (int i = 0; i + 1 < m; ++i) F.row(i) << i, i + 1, m;
  F.row(m - 1) << m + 1, m + 2, m + 3;
  const std::vector<int> h = {0, m - 1, m};
  Eigen::MatrixXd P(3, 3);
  P << V.row(0), V.row(m - 1) + Eigen::RowVector3d(0, 0.1, 0), V.row(m);
  ArapSolver<double, 3> solver;
  REQUIRE(solver.compute(V, F, h).info().ok());
  CHECK(solver.diagnostics().following_components == 0);
  CHECK(solver.diagnostics().kept_components == 1);
  CHECK(mentions(solver.info(), "1 kept in place (the vertices nearest them are collinear"));
  Eigen::MatrixXd U = V;
  REQUIRE(solver.solve(P, U).status.ok());
  CHECK(U.bottomRows(3) == V.bottomRows(3));
}

TEST_CASE("ARAP: with an ROI, a follower inside it follows and a component outside it stays") {
  TwoBars s = two_bars();
  ArapOptions o;
  for (Eigen::Index i = 0; i < s.V.rows(); ++i) o.roi.push_back(static_cast<int>(i));
  ArapSolver<double, 3> solver;
  REQUIRE(solver.compute(s.V, s.F, s.h, o).info().ok());
  CHECK(solver.diagnostics().following_components == 1);
  Eigen::MatrixXd U = s.V;
  REQUIRE(solver.solve(s.P, U).status.ok());
  CHECK((U.bottomRows(s.V.rows() - s.n) - s.patch()).norm() > 0.1);
  // ROI = the bar: the patch is outside it, so anchored where U has it.
  o.roi.resize(static_cast<std::size_t>(s.n));
  REQUIRE(solver.compute(s.V, s.F, s.h, o).info().ok());
  CHECK(solver.diagnostics().following_components == 0);
  U = s.V;
  U.bottomRows(s.V.rows() - s.n).array() += 0.5;
  const Eigen::MatrixXd second = U.bottomRows(s.V.rows() - s.n);
  REQUIRE(solver.solve(s.P, U).status.ok());
  CHECK(U.bottomRows(s.V.rows() - s.n) == second);
}

TEST_CASE("ARAP: a handle placed on a follower makes it a solved component, and removing it makes it follow again") {
  TwoBars s = two_bars();
  ArapSolver<double, 3> solver;
  REQUIRE(solver.compute(s.V, s.F, s.h).info().ok());
  REQUIRE(solver.diagnostics().following_components == 1);
  std::vector<int> h = s.h;
  h.push_back(static_cast<int>(s.n));  // a vertex of the second bar
  REQUIRE(solver.update_handles(h).info().ok());
  CHECK(solver.diagnostics().following_components == 0);
  Eigen::MatrixXd P(s.P.rows() + 1, 3);
  P << s.P, s.V.row(s.n);
  Eigen::MatrixXd U = s.V;
  REQUIRE(solver.solve(P, U).status.ok());
  REQUIRE(solver.update_handles(s.h).info().ok());
  CHECK(solver.diagnostics().following_components == 1);
}

TEST_CASE("ARAP: unreferenced vertices keep their rows bit for bit unless they are handles, float and double") {
  TwoBars s = two_bars();
  // Three vertices that no face references, as a scan leaves them.
  Eigen::MatrixXd V(s.V.rows() + 3, 3);
  V << s.V, Eigen::RowVector3d(5, 5, 5), Eigen::RowVector3d(-1, 0.3, 0.7), Eigen::RowVector3d(1e-3, 0, 0);
  const int first = static_cast<int>(s.V.rows());
  std::vector<int> h = s.h;
  h.push_back(first + 2);  // one of them is a handle: it goes to its target
  Eigen::MatrixXd P(s.P.rows() + 1, 3);
  P << s.P, Eigen::RowVector3d(0.25, 0.5, 0.75);
  for (const auto energy : {ArapEnergy::Spokes, ArapEnergy::SpokesAndRims, ArapEnergy::Elements}) {
    ArapOptions o;
    o.energy = energy;
    ArapSolver<double, 3> solver;
    REQUIRE(solver.compute(V, s.F, h, o).info().ok());
    CHECK(solver.diagnostics().unreferenced_vertices == 3);
    Eigen::MatrixXd U = V;
    U.row(first) << 0.1, 0.2, 0.3;  // the caller's rows, not the rest pose
    const Eigen::MatrixXd before = U;
    REQUIRE(solver.solve(P, U).status.ok());
    CHECK(U.row(first) == before.row(first));
    CHECK(U.row(first + 1) == before.row(first + 1));
    CHECK(U.row(first + 2) == P.bottomRows(1));
    ArapSolver<float, 3> single;
    REQUIRE(single.compute(V.cast<float>(), s.F, h, o).info().ok());
    Eigen::MatrixXf Uf = before.cast<float>();
    const Eigen::MatrixXf before_f = Uf;
    REQUIRE(single.solve(P.cast<float>(), Uf).status.ok());
    CHECK(Uf.row(first) == before_f.row(first));
    CHECK(Uf.row(first + 1) == before_f.row(first + 1));
    CHECK(Uf.row(first + 2) == P.bottomRows(1).cast<float>());
  }
}
