// deform/cholmod_mode.hpp: every factorization mode and ordering of ARAP's
// global step gives the same deformation (they change how the factor is
// computed, not what is solved), and each reaches the factor.
#include <catch2/catch.hpp>
#include <deform/arap.hpp>
#include <deform/cholmod_mode.hpp>
#include <deform/mesh/generators.hpp>

#include <Eigen/Geometry>
#include <vector>

TEST_CASE("every CHOLMOD mode and ordering gives the same ARAP result") {
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  deform::mesh::make_tube(16, 24, 0.2, 2.0, V, F);
  std::vector<int> handles;
  for (Eigen::Index i = 0; i < V.rows(); ++i)
    if (V(i, 0) <= 0.1 || V(i, 0) >= 1.9) handles.push_back(static_cast<int>(i));
  Eigen::MatrixXd P(static_cast<Eigen::Index>(handles.size()), 3);
  const Eigen::Matrix3d twist = Eigen::AngleAxisd(1.0, Eigen::Vector3d::UnitX()).toRotationMatrix();
  for (std::size_t k = 0; k < handles.size(); ++k) {
    const Eigen::Vector3d p = V.row(handles[k]).transpose();
    P.row(static_cast<Eigen::Index>(k)) = (p.x() > 1 ? Eigen::Vector3d(twist * p) : p).transpose();
  }
  Eigen::MatrixXd reference;
  for (auto mode : {deform::CholmodMode::Auto, deform::CholmodMode::Simplicial, deform::CholmodMode::Supernodal})
    for (auto ordering : {deform::CholmodOrdering::Auto, deform::CholmodOrdering::Amd, deform::CholmodOrdering::Metis}) {
      deform::ArapOptions o;
      o.cholmod_mode = mode;
      o.ordering = ordering;
      o.acceleration = deform::ArapAcceleration::None;  // plain steps: exact factors agree to rounding
      o.max_iterations = 15;
      o.tolerance = 0;
      o.displacement_tolerance = 0;
      deform::ArapSolver<double, 3> solver;
      REQUIRE(solver.compute(V, F, handles, o).info().ok());
      // The mode reaches the factor (a split factor is simplicial at this size).
      if (mode == deform::CholmodMode::Supernodal) CHECK(solver.diagnostics().supernodal);
      if (mode == deform::CholmodMode::Simplicial) CHECK_FALSE(solver.diagnostics().supernodal);
      Eigen::MatrixXd U = V;
      const deform::ArapResult r = solver.solve(P, U);
      REQUIRE(r.status.ok());
      CHECK(r.iterations == 15);
      if (reference.size() == 0) {
        reference = U;
        CHECK((U - V).cwiseAbs().maxCoeff() > 0.05);  // it did deform
      }
      INFO("mode " << static_cast<int>(mode) << ", ordering " << static_cast<int>(ordering));
      CHECK((U - reference).cwiseAbs().maxCoeff() <= 1e-9);
    }
}
