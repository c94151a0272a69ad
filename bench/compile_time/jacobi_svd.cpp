// The yardstick: Eigen's 3x3 JacobiSVD, as a user's closest-rotation code would use it.
#include <Eigen/SVD>

Eigen::Matrix3d closest_rotation_svd(const Eigen::Matrix3d& M) {
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(M, Eigen::ComputeFullU | Eigen::ComputeFullV);
  return svd.matrixU() * svd.matrixV().transpose();
}
