#include <catch2/catch.hpp>

#include <deform/detail/cholmod.hpp>

#include <vector>

namespace {

// 1D Laplacian with a Dirichlet end: SPD, tridiagonal.
Eigen::SparseMatrix<double> laplacian_1d(int n, double diag_shift = 0.0) {
  std::vector<Eigen::Triplet<double>> t;
  for (int i = 0; i < n; ++i) {
    t.emplace_back(i, i, 2.0 + diag_shift);
    if (i + 1 < n) {
      t.emplace_back(i + 1, i, -1.0);
      t.emplace_back(i, i + 1, -1.0);
    }
  }
  Eigen::SparseMatrix<double> A(n, n);
  A.setFromTriplets(t.begin(), t.end());
  A.makeCompressed();
  return A;
}

}  // namespace

TEST_CASE("CHOLMOD solves an SPD system in every mode") {
  const int n = 200;
  const Eigen::SparseMatrix<double> A = laplacian_1d(n);
  const Eigen::MatrixXd B = Eigen::MatrixXd::Random(n, 3);
  for (auto mode : {deform::CholmodMode::Auto, deform::CholmodMode::Simplicial,
                    deform::CholmodMode::Supernodal}) {
    deform::detail::CholmodLLT llt;
    llt.set_mode(mode);
    REQUIRE(llt.compute(A).ok());
    Eigen::MatrixXd X;
    REQUIRE(llt.solve(B, X).ok());
    CHECK((A * X - B).norm() <= 1e-10 * B.norm());
    CHECK(llt.factorizations() == 1);
  }
}

TEST_CASE("CHOLMOD reports an indefinite matrix and keeps a swapped-in good factor") {
  const int n = 50;
  deform::detail::CholmodLLT good;
  REQUIRE(good.compute(laplacian_1d(n)).ok());

  deform::detail::CholmodLLT trial;
  const deform::Status s = trial.compute(laplacian_1d(n, -3.0));
  CHECK(s.code() == deform::StatusCode::NumericalIssue);
  CHECK_FALSE(trial.ready());
  CHECK(s.message().find("positive definite") != std::string::npos);

  // good is untouched and still solves.
  Eigen::MatrixXd X;
  const Eigen::MatrixXd B = Eigen::MatrixXd::Ones(n, 1);
  REQUIRE(good.solve(B, X).ok());
  CHECK((laplacian_1d(n) * X - B).norm() < 1e-10);
}

TEST_CASE("CHOLMOD refactorizes with the same analysis") {
  const int n = 30;
  deform::detail::CholmodLLT llt;
  REQUIRE(llt.analyze(laplacian_1d(n)).ok());
  REQUIRE(llt.factorize(laplacian_1d(n, 1.0)).ok());
  REQUIRE(llt.factorize(laplacian_1d(n, 2.0)).ok());
  CHECK(llt.analyses() == 1);
  CHECK(llt.factorizations() == 2);
  Eigen::MatrixXd X;
  const Eigen::MatrixXd B = Eigen::MatrixXd::Ones(n, 2);
  REQUIRE(llt.solve(B, X).ok());
  CHECK((laplacian_1d(n, 2.0) * X - B).norm() < 1e-10);
}

TEST_CASE("CHOLMOD rejects misuse with a status") {
  deform::detail::CholmodLLT llt;
  Eigen::MatrixXd X;
  CHECK(llt.solve(Eigen::MatrixXd::Ones(3, 1), X).code() == deform::StatusCode::NotInitialized);
  Eigen::SparseMatrix<double> rect(3, 4);
  rect.makeCompressed();
  CHECK(llt.analyze(rect).code() == deform::StatusCode::InvalidInput);
}
