// A user's TU: explicit shape matching, compute and one step.
#include "deform/shape_matching.hpp"

bool drop(const Eigen::MatrixXd& X, const std::vector<std::vector<int>>& clusters) {
  deform::ShapeMatching<double, 3> sim;
  if (!sim.compute(X, Eigen::VectorXd::Ones(X.rows()), clusters).info().ok()) return false;
  return sim.step(1.0 / 60).status.ok();
}
