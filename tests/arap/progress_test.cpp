#include <catch2/catch.hpp>

#include <deform/arap.hpp>
#include <deform/mesh/generators.hpp>

#include <vector>

namespace {

struct BentStrip {
  Eigen::MatrixXd V, P;
  Eigen::MatrixXi F;
  std::vector<int> handles;
  BentStrip() {
    deform::mesh::make_grid(20, 4, 1.0, 0.2, V, F);
    for (int i = 0; i < V.rows(); ++i)
      if (V(i, 0) < 1e-9 || V(i, 0) > 1 - 1e-9) handles.push_back(i);
    P.resize(static_cast<Eigen::Index>(handles.size()), 3);
    for (size_t k = 0; k < handles.size(); ++k) {
      P.row(static_cast<Eigen::Index>(k)) = V.row(handles[k]);
      if (V(handles[k], 0) > 0.5) P(static_cast<Eigen::Index>(k), 2) += 0.4;
    }
  }
};

}  // namespace

TEST_CASE("ArapOptions::on_iteration reports every iteration and can stop the solve") {
  const BentStrip s;
  std::vector<double> seen;
  deform::ArapOptions opt;
  opt.max_iterations = 12;
  opt.tolerance = 0;
  opt.on_iteration = [&](int iteration, double energy, double seconds) {
    CHECK(iteration == static_cast<int>(seen.size()) + 1);
    CHECK(seconds >= 0);
    seen.push_back(energy);
    return true;
  };
  deform::ArapSolver<double, 3> arap;
  arap.compute(s.V, s.F, s.handles, opt);
  REQUIRE(arap.info().ok());
  Eigen::MatrixXd U = s.V;
  const deform::ArapResult r = arap.solve(s.P, U);
  REQUIRE(r.status.ok());
  CHECK(r.iterations == 12);
  CHECK(seen == r.energy_history);

  opt.on_iteration = [](int iteration, double, double) { return iteration < 3; };
  arap.compute(s.V, s.F, s.handles, opt);
  Eigen::MatrixXd W = s.V;
  const deform::ArapResult stopped = arap.solve(s.P, W);
  REQUIRE(stopped.status.ok());
  CHECK(stopped.iterations == 3);
  CHECK_FALSE(stopped.converged);
}
