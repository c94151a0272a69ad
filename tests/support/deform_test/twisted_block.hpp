// A test input shared by the implicit shape-matching tests: an n^3 lattice
// block (spacing h) twisted about y by `angle` radians from bottom to top.
#pragma once

#include <Eigen/Core>
#include <cmath>

#include "deform/clusters.hpp"

namespace deform_test {

/// Returns the twisted positions; rest receives the lattice (n^3 by 3).
inline Eigen::MatrixXd twisted_block(int n, double angle, double h, Eigen::MatrixXd& rest) {
  rest = deform::lattice_points<3>(Eigen::Vector3i(n, n, n), h);
  Eigen::MatrixXd p = rest;
  const Eigen::RowVector3d c = rest.colwise().mean();
  const double height = h * (n - 1);
  for (Eigen::Index i = 0; i < rest.rows(); ++i) {
    const double a = angle * (rest(i, 1) / height - 0.5), u = rest(i, 0) - c(0), v = rest(i, 2) - c(2);
    p(i, 0) = c(0) + std::cos(a) * u - std::sin(a) * v;
    p(i, 2) = c(2) + std::sin(a) * u + std::cos(a) * v;
  }
  return p;
}

}  // namespace deform_test
