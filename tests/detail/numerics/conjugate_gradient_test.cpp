// ColumnwiseCG solves an SPD system for each column with fixed rows held at
// the right-hand side's values, lowers the energy 1/2 x^T A x - b^T x at
// every iteration from any start, and stops a column at its tolerance.
#include <catch2/catch.hpp>

#include <Eigen/Cholesky>
#include <Eigen/Core>

#include <limits>
#include <random>
#include <vector>

#include "deform/detail/numerics/conjugate_gradient.hpp"

namespace {

// A dense SPD operator with the fixed-row convention of MatrixFreeSystem.
struct DenseOperator {
  Eigen::MatrixXd A;
  std::vector<char> fixed_rows;
  Eigen::VectorXd diag;
  int products = 0;
  const double* diagonal() const { return diag.data(); }
  const char* fixed() const { return fixed_rows.data(); }
  int threads() const { return 1; }
  void apply(const double* x, double* y) {
    ++products;
    const Eigen::Index n = A.rows();
    Eigen::Map<Eigen::MatrixXd> Y(y, n, 2);
    Y = A * Eigen::Map<const Eigen::MatrixXd>(x, n, 2);
    for (Eigen::Index i = 0; i < n; ++i)
      if (fixed_rows[i]) Y.row(i).setZero();
  }
};

DenseOperator random_spd(int n) {
  std::mt19937 rng(3);
  std::normal_distribution<double> N(0, 1);
  Eigen::MatrixXd G(n, n);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) G(i, j) = N(rng);
  DenseOperator op;
  op.A = G * G.transpose() + Eigen::MatrixXd::Identity(n, n) * n * 0.1;
  op.fixed_rows.assign(n, 0);
  op.fixed_rows[1] = op.fixed_rows[n / 2] = 1;
  op.diag = op.A.diagonal();
  for (int i = 0; i < n; ++i)
    if (op.fixed_rows[i]) op.diag(i) = 1;
  return op;
}

}  // namespace

TEST_CASE("columnwise CG solves with fixed rows held", "[detail]") {
  const int n = 30;
  DenseOperator op = random_spd(n);
  Eigen::MatrixXd B = Eigen::MatrixXd::Random(n, 2), X = Eigen::MatrixXd::Zero(n, 2);
  deform::detail::ColumnwiseCG<2> cg;
  cg.resize(n);
  const auto out = cg.solve(op, B.data(), X.data(), 1000, 1e-13);
  CHECK(out.converged);
  CHECK(out.iterations <= 2 * n);
  // the reference: free rows solve against the fixed values
  std::vector<int> free_rows;
  for (int i = 0; i < n; ++i)
    if (!op.fixed_rows[i]) free_rows.push_back(i);
  for (int c = 0; c < 2; ++c) {
    Eigen::MatrixXd Aff(free_rows.size(), free_rows.size());
    Eigen::VectorXd rhs(free_rows.size());
    for (size_t a = 0; a < free_rows.size(); ++a) {
      rhs(a) = B(free_rows[a], c);
      for (int j = 0; j < n; ++j)
        if (op.fixed_rows[j]) rhs(a) -= op.A(free_rows[a], j) * B(j, c);
      for (size_t b = 0; b < free_rows.size(); ++b) Aff(a, b) = op.A(free_rows[a], free_rows[b]);
    }
    const Eigen::VectorXd xf = Aff.llt().solve(rhs);
    for (size_t a = 0; a < free_rows.size(); ++a) CHECK(X(free_rows[a], c) == Approx(xf(a)).margin(1e-9));
    for (int i = 0; i < n; ++i)
      if (op.fixed_rows[i]) CHECK(X(i, c) == B(i, c));
  }
}

TEST_CASE("every CG iteration lowers the energy, from any start", "[detail]") {
  const int n = 40;
  DenseOperator op = random_spd(n);
  for (int i = 0; i < n; ++i) op.fixed_rows[i] = 0, op.diag(i) = op.A(i, i);
  const Eigen::MatrixXd B = Eigen::MatrixXd::Random(n, 2), start = Eigen::MatrixXd::Random(n, 2);
  auto energy = [&](const Eigen::MatrixXd& X) {
    return 0.5 * (X.transpose() * op.A * X).trace() - (B.transpose() * X).trace();
  };
  deform::detail::ColumnwiseCG<2> cg;
  cg.resize(n);
  double previous = energy(start);
  for (int k = 1; k <= 12; ++k) {
    Eigen::MatrixXd X = start;
    const auto out = cg.solve(op, B.data(), X.data(), k, 0.0);
    CHECK(out.iterations == k);
    const double e = energy(X);
    CHECK(e < previous);
    previous = e;
  }
}

TEST_CASE("CG stops at once on a solved system and counts one product", "[detail]") {
  const int n = 10;
  DenseOperator op = random_spd(n);
  const Eigen::MatrixXd X0 = Eigen::MatrixXd::Random(n, 2);
  Eigen::MatrixXd B(n, 2);
  op.apply(X0.data(), B.data());
  for (int i = 0; i < n; ++i)
    if (op.fixed_rows[i]) B.row(i) = X0.row(i);
  Eigen::MatrixXd X = X0;
  deform::detail::ColumnwiseCG<2> cg;
  cg.resize(n);
  op.products = 0;
  const auto out = cg.solve(op, B.data(), X.data(), 50, 1e-10);
  CHECK(out.converged);
  CHECK(out.iterations == 0);
  CHECK(op.products == 1);
}
