// A user's TU: ARAP, compute and one solve.
#include "deform/arap.hpp"

bool deform_mesh(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F, const std::vector<int>& handles,
                 const Eigen::MatrixXd& targets, Eigen::MatrixXd& U) {
  deform::ArapSolver<double, 3> arap;
  if (!arap.compute(V, F, handles).info().ok()) return false;
  return arap.solve(targets, U).status.ok();
}
