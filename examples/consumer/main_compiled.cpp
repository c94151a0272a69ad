// Links deform::compiled: the class templates come from the installed library
// (DEFORM_EXTERN_TEMPLATES), so this file compiles none of their members.
#include "deform/arap.hpp"
#include "deform/shape_matching_implicit.hpp"

#ifndef DEFORM_EXTERN_TEMPLATES
#error "deform::compiled must define DEFORM_EXTERN_TEMPLATES for its users"
#endif

int main() {
  Eigen::MatrixXd V(4, 3);
  V << 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1;
  Eigen::MatrixXi F(1, 4);
  F << 0, 1, 2, 3;
  deform::ArapSolver<double, 3> arap;
  if (!arap.compute(V, F, {0, 1, 2}).info().ok()) return 1;
  Eigen::MatrixXd P = V.topRows(3), U = V;
  P.col(0).array() += 0.5;  // a translation of the handles: the tet follows
  if (!arap.solve(P, U).status.ok() || std::abs(U(3, 0) - 0.5) > 1e-6) return 2;

  deform::ShapeMatchingImplicit<double, 3> sim;
  deform::ShapeMatchingOptions o;
  o.integrator = deform::ShapeMatchingIntegrator::Implicit;
  if (!sim.compute(V, Eigen::VectorXd::Ones(4), {{0, 1, 2, 3}}, o).info().ok()) return 3;
  if (!sim.step(0.01).status.ok()) return 4;
  return sim.positions().allFinite() ? 0 : 5;
}
