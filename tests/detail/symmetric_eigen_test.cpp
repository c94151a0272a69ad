// detail/symmetric_eigen.hpp: the Jacobi eigen-decomposition matches Eigen's
// SelfAdjointEigenSolver (which it replaces) on random, graded,
// repeated-eigenvalue and rank-deficient matrices, and reports non-finite
// input; spans_too_little tells degenerate scatters.
#include <catch2/catch.hpp>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

#include "deform/detail/symmetric_eigen.hpp"

namespace {

template <int N>
using MatN = Eigen::Matrix<double, N, N>;

// A = Q diag(d) Q^T with a random orthogonal Q.
template <int N>
MatN<N> with_eigenvalues(const Eigen::Matrix<double, N, 1>& d, std::mt19937& rng) {
  std::normal_distribution<double> g;
  MatN<N> X;
  for (int i = 0; i < N; ++i)
    for (int j = 0; j < N; ++j) X(i, j) = g(rng);
  const MatN<N> Q = Eigen::HouseholderQR<MatN<N>>(X).householderQ();
  return Q * d.asDiagonal() * Q.transpose();
}

// Decomposes A with symmetric_eigen_jacobi and checks A = V D V^T, V
// orthogonal, and D against Eigen's eigenvalues.
template <int N>
void check_decomposition(const MatN<N>& A) {
  double a[N][N], v[N][N];
  for (int i = 0; i < N; ++i)
    for (int j = 0; j < N; ++j) a[i][j] = A(i, j);
  REQUIRE(deform::detail::symmetric_eigen_jacobi(a, v));
  MatN<N> V, D = MatN<N>::Zero();
  for (int i = 0; i < N; ++i) {
    D(i, i) = a[i][i];
    for (int j = 0; j < N; ++j) V(i, j) = v[i][j];
  }
  const double scale = std::max(A.norm(), 1e-300);
  CHECK((V * D * V.transpose() - A).norm() <= 1e-14 * scale);
  CHECK((V.transpose() * V - MatN<N>::Identity()).norm() <= 1e-14);
  Eigen::Matrix<double, N, 1> ours = D.diagonal();
  std::sort(ours.data(), ours.data() + N);
  const Eigen::Matrix<double, N, 1> reference = Eigen::SelfAdjointEigenSolver<MatN<N>>(A).eigenvalues();
  CHECK((ours - reference).cwiseAbs().maxCoeff() <= 1e-14 * scale);
}

template <int N>
void check_classes(std::mt19937& rng) {
  std::normal_distribution<double> g;
  using VecN = Eigen::Matrix<double, N, 1>;
  for (int trial = 0; trial < 50; ++trial) {
    MatN<N> X;
    for (int i = 0; i < N; ++i)
      for (int j = 0; j < N; ++j) X(i, j) = g(rng);
    check_decomposition<N>(X + X.transpose());                               // indefinite
    check_decomposition<N>(X * X.transpose());                               // semi-definite
    VecN graded;
    for (int i = 0; i < N; ++i) graded(i) = std::pow(10.0, -1.5 * i);  // down to 1e-12
    check_decomposition<N>(with_eigenvalues<N>(graded, rng));
    VecN repeated = VecN::Constant(2.0);
    repeated(0) = 5.0;
    check_decomposition<N>(with_eigenvalues<N>(repeated, rng));  // an N-1 fold eigenvalue
    VecN rank_one = VecN::Zero();
    rank_one(N - 1) = 3.0;
    check_decomposition<N>(with_eigenvalues<N>(rank_one, rng));
  }
  check_decomposition<N>(MatN<N>::Zero());
  check_decomposition<N>(MatN<N>::Identity() * 1e200);
  check_decomposition<N>(MatN<N>::Identity() * 1e-200);
}

}  // namespace

TEST_CASE("symmetric_eigen_jacobi matches SelfAdjointEigenSolver on every matrix class", "[symmetric_eigen]") {
  std::mt19937 rng(7);
  check_classes<2>(rng);
  check_classes<3>(rng);
  check_classes<4>(rng);
  check_classes<5>(rng);
  check_classes<9>(rng);
}

TEST_CASE("symmetric_eigen_jacobi reports non-finite input and accepts a null V", "[symmetric_eigen]") {
  double a[3][3] = {{1, 2, 0}, {2, 1, 0}, {0, 0, std::numeric_limits<double>::quiet_NaN()}};
  CHECK_FALSE(deform::detail::symmetric_eigen_jacobi<3>(a, nullptr));
  double b[3][3] = {{1, std::numeric_limits<double>::infinity(), 0}, {0, 1, 0}, {0, 0, 1}};
  b[1][0] = b[0][1];
  CHECK_FALSE(deform::detail::symmetric_eigen_jacobi<3>(b, nullptr));
  double c[2][2] = {{2, 1}, {1, 2}};
  REQUIRE(deform::detail::symmetric_eigen_jacobi<2>(c, nullptr));
  CHECK(std::min(c[0][0], c[1][1]) == Approx(1.0).epsilon(1e-15));
  CHECK(std::max(c[0][0], c[1][1]) == Approx(3.0).epsilon(1e-15));
}

TEST_CASE("spans_too_little tells collinear and coincident scatters from spread ones", "[symmetric_eigen]") {
  Eigen::Matrix3d line = Eigen::Vector3d(1, 2, 3) * Eigen::Vector3d(1, 2, 3).transpose();
  CHECK(deform::detail::spans_too_little<3>(line));
  CHECK(deform::detail::spans_too_little<3>(Eigen::Matrix3d::Zero()));
  Eigen::Matrix3d plane = line + Eigen::Vector3d(0, 3, -2) * Eigen::Vector3d(0, 3, -2).transpose();
  CHECK_FALSE(deform::detail::spans_too_little<3>(plane));
  Eigen::Matrix3d nan = Eigen::Matrix3d::Identity();
  nan(1, 1) = std::numeric_limits<double>::quiet_NaN();
  CHECK(deform::detail::spans_too_little<3>(nan));
  CHECK(deform::detail::spans_too_little<2>(Eigen::Matrix2d::Zero()));
  // 2D: collinear (rank 1) fixes the rotation; only coincident is too little
  CHECK_FALSE(deform::detail::spans_too_little<2>(Eigen::Matrix2d(Eigen::Vector2d(1, 0).asDiagonal())));
}
