// detail/numerics/symmetric_eigen.hpp: the Jacobi eigen-decomposition matches Eigen's
// SelfAdjointEigenSolver (which it replaces) on random, graded,
// repeated-eigenvalue and rank-deficient matrices, and reports non-finite
// input; spans_too_little tells degenerate point sets, rounding included.
#include <catch2/catch.hpp>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <type_traits>

#include "deform/detail/numerics/symmetric_eigen.hpp"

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

TEST_CASE("spans_too_little tells collinear and coincident sets from spread ones, rounding included", "[symmetric_eigen]") {
  using deform::detail::spans_too_little;
  // scatter and uncentred moment of points (rows), as fit_rigid forms them
  const auto judge = [](const auto& P) {
    constexpr int Dim = std::decay_t<decltype(P)>::ColsAtCompileTime;
    const Eigen::Matrix<double, 1, Dim> c = P.colwise().mean();
    Eigen::Matrix<double, Dim, Dim> C = Eigen::Matrix<double, Dim, Dim>::Zero();
    double moment = 0;
    for (Eigen::Index i = 0; i < P.rows(); ++i) {
      C += (P.row(i) - c).transpose() * (P.row(i) - c);
      moment += P.row(i).squaredNorm();
    }
    return spans_too_little<Dim>(C, moment);
  };
  Eigen::Matrix<double, 10, 3> P3;
  Eigen::Matrix<double, 10, 2> P2;
  // coincident at a point that is not a binary fraction: the centroid rounds
  for (int i = 0; i < 10; ++i) P3.row(i) << 0.1, 0.7, -0.3, P2.row(i) << 0.1, 0.7;
  CHECK(judge(P3));
  CHECK(judge(P2));
  // 3D collinear (degenerate), 2D collinear (not: it fixes the rotation)
  for (int i = 0; i < 10; ++i) P3.row(i) << 0.1 * i, 0.2 * i + 0.3, -0.7 * i, P2.row(i) << 0.1 * i, 0.3 - 0.2 * i;
  CHECK(judge(P3));
  CHECK_FALSE(judge(P2));
  // 3D coplanar, and a 2D set spread tightly far from the origin: not degenerate
  for (int i = 0; i < 10; ++i) P3.row(i) << std::cos(i), std::sin(i), 0.5, P2.row(i) << 1e3 + 1e-6 * i, 1e3 - 1e-6 * (i % 3);
  CHECK_FALSE(judge(P3));
  CHECK_FALSE(judge(P2));
  CHECK(spans_too_little<3>(Eigen::Matrix3d::Zero(), 0.0));
  Eigen::Matrix3d nan = Eigen::Matrix3d::Identity();
  nan(1, 1) = std::numeric_limits<double>::quiet_NaN();
  CHECK(spans_too_little<3>(nan, 3.0));
}
