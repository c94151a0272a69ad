// The handles of deform-arap's first example, shared by the benches that
// time a user's first solve (bench_first_use, bench/user_build): only public
// headers and Eigen, so that an out-of-tree consumer can include it.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <vector>

namespace bench {

/// deform-arap's first example: y < 0.15 fixed, y > 0.85 turned 45 degrees
/// about y and moved by a quarter of the diagonal (normalised coordinates;
/// x for the generated strips, which lie in z = 0).
inline void cli_handles(const Eigen::MatrixXd& V, std::vector<int>& h, Eigen::MatrixXd& P) {
  const Eigen::RowVector3d lo = V.colwise().minCoeff(), hi = V.colwise().maxCoeff();
  const int axis = (hi - lo)(1) >= (hi - lo)(0) ? 1 : 0;
  const double diag = (hi - lo).norm();
  std::vector<int> moved;
  for (int i = 0; i < V.rows(); ++i) {
    const double t = (V(i, axis) - lo(axis)) / (hi(axis) - lo(axis));
    if (t < 0.15) h.push_back(i);
    if (t > 0.85) moved.push_back(i);
  }
  const std::size_t n_fixed = h.size();
  h.insert(h.end(), moved.begin(), moved.end());
  Eigen::RowVector3d c = Eigen::RowVector3d::Zero();
  for (int i : moved) c += V.row(i);
  c /= std::max<double>(1, moved.size());
  const Eigen::Matrix3d R = Eigen::AngleAxisd(M_PI / 4, Eigen::Vector3d::UnitY()).toRotationMatrix();
  P.resize(static_cast<Eigen::Index>(h.size()), 3);
  for (std::size_t k = 0; k < h.size(); ++k) {
    const Eigen::RowVector3d v = V.row(h[k]);
    P.row(static_cast<Eigen::Index>(k)) =
        k < n_fixed ? v : Eigen::RowVector3d((v - c) * R.transpose() + c + Eigen::RowVector3d(0, 0, 0.25 * diag));
  }
}

}  // namespace bench
