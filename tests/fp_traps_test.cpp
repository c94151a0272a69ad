// Runs the solvers on valid input with FE_INVALID, FE_DIVBYZERO and
// FE_OVERFLOW trapping (SIGFPE), so that a NaN or Inf hidden in an
// intermediate result is caught where it is made instead of being filtered
// out later. glibc's feenableexcept; skipped elsewhere.
#include <catch2/catch.hpp>

#include <deform/arap.hpp>
#include <deform/clusters.hpp>
#include <deform/mesh/generators.hpp>
#include <deform/procrustes.hpp>
#include <deform/shape_matching_implicit.hpp>

#include <cfenv>
#include <random>
#include <utility>
#include <vector>

namespace {

#if defined(__GLIBC__) && (defined(__x86_64__) || defined(__i386__))
constexpr bool kTraps = true;
// Traps on for the scope, restored afterwards.
struct FpTraps {
  FpTraps() {
    std::feclearexcept(FE_ALL_EXCEPT);
    previous = feenableexcept(FE_INVALID | FE_DIVBYZERO | FE_OVERFLOW);
  }
  ~FpTraps() {
    fedisableexcept(FE_ALL_EXCEPT);
    if (previous > 0) feenableexcept(previous);
  }
  int previous = 0;
};
#else
constexpr bool kTraps = false;
struct FpTraps {};
#endif

}  // namespace

TEST_CASE("closest rotations raise no floating-point exception on valid input") {
  if (!kTraps) {
    WARN("floating-point traps need glibc on x86; skipped");
    return;
  }
  std::mt19937 rng(11);
  std::normal_distribution<double> g(0.0, 1.0);
  std::vector<Eigen::Matrix3d, Eigen::aligned_allocator<Eigen::Matrix3d>> M(37), R(37);
  for (auto& m : M)
    for (int k = 0; k < 9; ++k) m.data()[k] = g(rng);
  M[0].setZero();                                 // zero matrix
  M[1] = Eigen::Vector3d(1, -1, -1).asDiagonal();  // pi rotation
  M[2] = -Eigen::Matrix3d::Identity();
  FpTraps traps;
  for (auto method : {deform::RotationMethod::JacobiSvd, deform::RotationMethod::Fast}) {
    deform::closest_rotations(M.data(), R.data(), M.size(), method);
    for (const auto& r : R) CHECK(std::abs(r.determinant() - 1.0) < 1e-12);
  }
  for (auto& r : R) r.setIdentity();  // last step's rotations
  deform::closest_rotations_warm(M.data(), R.data(), M.size());
  for (const auto& r : R) CHECK(std::abs(r.determinant() - 1.0) < 1e-12);
}

TEST_CASE("ARAP raises no floating-point exception on a jittered bent bar") {
  if (!kTraps) {
    WARN("floating-point traps need glibc on x86; skipped");
    return;
  }
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  deform::mesh::GeneratorOptions jitter;
  jitter.jitter = 0.15;
  jitter.flip_fraction = 0.2;
  deform::mesh::make_tube(16, 40, 0.5, 4.0, V, F, jitter);
  std::vector<int> handles;
  for (int i = 0; i < V.rows(); ++i)
    if (V(i, 0) < 0.05 || V(i, 0) > 3.95) handles.push_back(i);
  Eigen::MatrixXd P(static_cast<Eigen::Index>(handles.size()), 3);
  for (size_t k = 0; k < handles.size(); ++k) {
    P.row(static_cast<Eigen::Index>(k)) = V.row(handles[k]);
    if (V(handles[k], 0) > 2) P(static_cast<Eigen::Index>(k), 1) += 1.0;
  }
  for (auto energy : {deform::ArapEnergy::Spokes, deform::ArapEnergy::SpokesAndRims, deform::ArapEnergy::Elements}) {
    for (auto acc : {deform::ArapAcceleration::None, deform::ArapAcceleration::Anderson, deform::ArapAcceleration::Lbfgs,
                     deform::ArapAcceleration::Nesterov}) {
      FpTraps traps;
      deform::ArapOptions opt;
      opt.energy = energy;
      opt.acceleration = acc;
      opt.max_iterations = 30;
      deform::ArapSolver<double, 3> arap;
      arap.compute(V, F, handles, opt);
      REQUIRE(arap.info().ok());
      Eigen::MatrixXd U = V;
      const deform::ArapResult r = arap.solve(P, U);
      CHECK(r.status.ok());
      CHECK(U.allFinite());
    }
  }
}

TEST_CASE("shape matching raises no floating-point exception when a body drops") {
  if (!kTraps) {
    WARN("floating-point traps need glibc on x86; skipped");
    return;
  }
  Eigen::MatrixXd V;
  Eigen::MatrixXi T;
  deform::mesh::make_tet_box(4, 4, 4, 1.0, 1.0, 1.0, V, T);
  V.col(1).array() += 0.5;
  std::vector<std::vector<int>> clusters;
  REQUIRE(deform::lattice_clusters(V, 0.25, 1, clusters).ok());
  using deform::ShapeMatchingIntegrator;
  using deform::ShapeMatchingSolver;
  const std::pair<ShapeMatchingIntegrator, ShapeMatchingSolver> runs[] = {
      {ShapeMatchingIntegrator::Explicit, ShapeMatchingSolver::Auto},
      {ShapeMatchingIntegrator::Implicit, ShapeMatchingSolver::Direct},
      {ShapeMatchingIntegrator::Implicit, ShapeMatchingSolver::ConjugateGradient}};
  for (auto [integrator, solver] : runs) {
    FpTraps traps;
    deform::ShapeMatchingOptions opt;
    opt.integrator = integrator;
    opt.solver = solver;
    opt.ground = true;
    opt.stiffness = integrator == deform::ShapeMatchingIntegrator::Explicit ? 0.5 : 1e4;
    deform::ShapeMatchingImplicit<double, 3> body;
    body.compute(V, Eigen::VectorXd::Ones(V.rows()), clusters, opt);
    REQUIRE(body.info().ok());
    for (int s = 0; s < 60; ++s) REQUIRE(body.step(1.0 / 60).status.ok());
    CHECK(body.positions().allFinite());
  }
}
