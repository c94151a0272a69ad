// Aligns two point clouds with deform::fit_rigid: recovers a known rotation
// and translation from noisy copies, with outliers given zero weight.
#include <deform/procrustes.hpp>

#include <Eigen/Geometry>
#include <cstdio>
#include <random>

int main() {
  std::mt19937 rng(7);
  std::normal_distribution<double> gauss(0.0, 1.0);
  const int n = 1000;

  // A: random points (#points by 3). B = R A + t, plus noise and 5% outliers.
  Eigen::MatrixX3d A(n, 3), B(n, 3);  // fixed column count: Dim is known at compile time
  for (int i = 0; i < n; ++i)
    for (int d = 0; d < 3; ++d) A(i, d) = gauss(rng);
  const Eigen::Matrix3d R_true = Eigen::AngleAxisd(0.8, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  const Eigen::Vector3d t_true(0.5, -1.0, 2.0);
  Eigen::VectorXd w = Eigen::VectorXd::Ones(n);
  for (int i = 0; i < n; ++i) {
    B.row(i) = (R_true * A.row(i).transpose() + t_true).transpose();
    for (int d = 0; d < 3; ++d) B(i, d) += 1e-3 * gauss(rng);
    if (i % 20 == 0) {  // an outlier: far off, and weighted out
      B.row(i) += Eigen::RowVector3d(10, 10, 10);
      w(i) = 0.0;
    }
  }

  const auto fit = deform::fit_rigid(A, B, w);
  if (!fit.status.ok()) {
    std::fprintf(stderr, "fit_rigid: %s\n", fit.status.message().c_str());
    return 1;
  }
  const double angle_error = Eigen::AngleAxisd(fit.R * R_true.transpose()).angle();
  std::printf("fit_rigid on %d points: rotation error %.2e rad, translation error %.2e, residual %.3e\n", n,
              angle_error, (fit.t - t_true).norm(), static_cast<double>(fit.residual));
  return angle_error < 1e-3 ? 0 : 1;
}
