// detail/numerics/anderson.hpp's cholesky_solve, the small normal-equations solve of
// each Anderson step: it matches Eigen's LLT on the leading k x k block for
// every window size and refuses matrices that are not positive definite.
#include <catch2/catch.hpp>

#include <Eigen/Cholesky>
#include <limits>
#include <random>

#include "deform/detail/numerics/anderson.hpp"

TEST_CASE("cholesky_solve matches Eigen's LLT on the leading block and refuses indefinite matrices", "[anderson]") {
  constexpr int M = deform::detail::Anderson<double>::kMaxWindow;
  std::mt19937 rng(11);
  std::normal_distribution<double> g;
  for (int k = 1; k <= M; ++k) {
    Eigen::MatrixXd X(k, k + 2);
    for (int i = 0; i < k; ++i)
      for (int j = 0; j < k + 2; ++j) X(i, j) = g(rng);
    const Eigen::MatrixXd A = X * X.transpose() + 1e-3 * Eigen::MatrixXd::Identity(k, k);
    Eigen::VectorXd b(k);
    for (int i = 0; i < k; ++i) b(i) = g(rng);
    double a[M][M], x[M];
    for (int i = 0; i < M; ++i)
      for (int j = 0; j < M; ++j) a[i][j] = i < k && j < k ? A(i, j) : 1e300;  // outside the block: unused
    for (int i = 0; i < k; ++i) x[i] = b(i);
    REQUIRE(deform::detail::cholesky_solve(a, k, x));
    const Eigen::VectorXd reference = A.llt().solve(b);
    for (int i = 0; i < k; ++i) CHECK(x[i] == Approx(reference(i)).epsilon(1e-9));
  }
  double indefinite[M][M] = {};
  indefinite[0][0] = 1;
  indefinite[0][1] = indefinite[1][0] = 2;
  indefinite[1][1] = 1;
  double x[M] = {1, 1};
  CHECK_FALSE(deform::detail::cholesky_solve(indefinite, 2, x));
  double nan[M][M] = {};
  nan[0][0] = std::numeric_limits<double>::quiet_NaN();
  CHECK_FALSE(deform::detail::cholesky_solve(nan, 1, x));
}
