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
  opt.displacement_tolerance = 0;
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

TEST_CASE("ARAP reports which rule stopped a solve: cap, callback, time budget, and none is a failure") {
  const BentStrip s;
  deform::ArapOptions opt;
  opt.max_iterations = 3;
  opt.tolerance = 0;
  opt.displacement_tolerance = 0;
  deform::ArapSolver<double, 3> arap;
  REQUIRE(arap.compute(s.V, s.F, s.handles, opt).info().ok());
  Eigen::MatrixXd U = s.V;
  auto r = arap.solve(s.P, U);
  REQUIRE(r.status.ok());
  CHECK(r.stop == deform::ArapStop::IterationCap);
  CHECK_FALSE(r.converged);
  CHECK(r.displacement > 0);

  opt.max_iterations = 1000;
  opt.max_seconds = 1e-9;  // past after the first iteration
  REQUIRE(arap.compute(s.V, s.F, s.handles, opt).info().ok());
  U = s.V;
  r = arap.solve(s.P, U);
  REQUIRE(r.status.ok());
  CHECK(r.stop == deform::ArapStop::TimeBudget);
  CHECK(r.iterations == 1);
  CHECK((U - s.V).norm() > 0);  // U is the result so far

  opt.max_seconds = 0;
  opt.on_iteration = [](int iteration, double, double) { return iteration < 2; };
  REQUIRE(arap.compute(s.V, s.F, s.handles, opt).info().ok());
  U = s.V;
  r = arap.solve(s.P, U);
  CHECK(r.stop == deform::ArapStop::Callback);
  CHECK(r.iterations == 2);

  opt.on_iteration = nullptr;
  opt.max_seconds = -1;
  CHECK(arap.compute(s.V, s.F, s.handles, opt).info().message().find("max_seconds") != std::string::npos);
  opt.max_seconds = 0;
  opt.displacement_tolerance = -1;
  CHECK(arap.compute(s.V, s.F, s.handles, opt).info().message().find("displacement_tolerance") != std::string::npos);
}

TEST_CASE("ARAP's default stop: the plain step from the result moves no vertex more than 1e-4 of the diagonal, every acceleration, in the mesh's units") {
  const BentStrip s;
  const double diagonal = (s.V.colwise().maxCoeff() - s.V.colwise().minCoeff()).norm();
  int iterations_at_unit_scale[4] = {};
  for (const double scale : {1.0, 1000.0}) {
    const Eigen::MatrixXd V = scale * s.V, P = scale * s.P;
    for (const auto acceleration : {deform::ArapAcceleration::None, deform::ArapAcceleration::Anderson,
                                    deform::ArapAcceleration::Lbfgs, deform::ArapAcceleration::Nesterov}) {
      INFO("acceleration " << int(acceleration) << ", scale " << scale);
      deform::ArapOptions opt;  // default rules
      opt.acceleration = acceleration;
      opt.max_iterations = 5000;
      opt.tolerance = 0;  // the displacement rule alone
      deform::ArapSolver<double, 3> arap;
      REQUIRE(arap.compute(V, s.F, s.handles, opt).info().ok());
      Eigen::MatrixXd U = V;
      const auto r = arap.solve(P, U);
      REQUIRE(r.status.ok());
      CHECK(r.stop == deform::ArapStop::DisplacementTolerance);
      CHECK(r.converged);
      CHECK(r.displacement <= 1e-4);
      CHECK(r.iterations > 1);
      // Checked independently: one more plain iteration from U.
      deform::ArapOptions one;
      one.acceleration = deform::ArapAcceleration::None;
      one.max_iterations = 1;
      one.tolerance = 0;
      one.displacement_tolerance = 0;
      deform::ArapSolver<double, 3> plain;
      REQUIRE(plain.compute(V, s.F, s.handles, one).info().ok());
      Eigen::MatrixXd U1 = U;
      REQUIRE(plain.solve(P, U1).status.ok());
      CHECK((U1 - U).rowwise().norm().maxCoeff() <= 1e-4 * scale * diagonal);
      int& unit = iterations_at_unit_scale[int(acceleration)];
      if (scale == 1.0) unit = r.iterations;
      else CHECK(std::abs(r.iterations - unit) <= 1);  // the rule is scale-free
    }
  }
}
