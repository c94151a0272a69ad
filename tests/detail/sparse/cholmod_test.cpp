#include <catch2/catch.hpp>

#include <deform/detail/sparse/cholmod.hpp>

#include <future>
#include <thread>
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
  for (auto mode : {deform::detail::FactorLayout::Auto, deform::detail::FactorLayout::Simplicial,
                    deform::detail::FactorLayout::Supernodal}) {
    deform::detail::CholmodLLT llt;
    llt.set_layout(mode);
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

TEST_CASE("CHOLMOD LDL^T rejects an indefinite matrix whose pivots are all nonzero") {
  // [[1, 2], [2, 1]]: pivots 1 and -3; LDL^T would factor it without a zero pivot.
  Eigen::SparseMatrix<double> A(2, 2);
  A.insert(0, 0) = 1;
  A.insert(1, 0) = 2;
  A.insert(1, 1) = 1;
  A.makeCompressed();
  deform::detail::CholmodLLT llt;
  llt.set_layout(deform::detail::FactorLayout::Simplicial);
  const deform::Status s = llt.compute(A);
  CHECK(s.code() == deform::StatusCode::NumericalIssue);
  CHECK(s.message().find("pivot 1 of 2") != std::string::npos);
  CHECK_FALSE(llt.ready());
  CHECK(llt.rcond() == 0.0);
}

TEST_CASE("CHOLMOD row deletion and addition match a fresh factorization") {
  const int n = 40;
  const Eigen::SparseMatrix<double> A = laplacian_1d(n, 0.5);
  for (auto mode : {deform::detail::FactorLayout::Simplicial, deform::detail::FactorLayout::Supernodal}) {
    deform::detail::CholmodLLT llt;
    llt.set_layout(mode);
    REQUIRE(llt.compute(A).ok());
    // Rows 5 and 17 become identity rows, then 17 comes back.
    const Eigen::MatrixXd dense = Eigen::MatrixXd(A);  // both triangles stored
    auto column = [&](int i, std::vector<int>& rows, std::vector<double>& values) {
      for (int j = 0; j < n; ++j)
        if (dense(j, i) != 0 && j != 5) rows.push_back(j), values.push_back(dense(j, i));
    };
    REQUIRE(llt.modify_rows({5, 17}, {17}, column).ok());
    CHECK(llt.row_modifications() == 3);
    CHECK(llt.factorizations() == 1);
    Eigen::MatrixXd expected = dense;
    expected.row(5).setZero();
    expected.col(5).setZero();
    expected(5, 5) = 1;
    const Eigen::MatrixXd B = Eigen::MatrixXd::Random(n, 2);
    Eigen::MatrixXd X;
    REQUIRE(llt.solve(B, X).ok());
    CHECK((expected * X - B).norm() < 1e-10 * B.norm());
    // A failing update (an out-of-range row) leaves the factor as it was.
    CHECK_FALSE(llt.modify_rows({3, n + 1}, {}, column).ok());
    Eigen::MatrixXd X2;
    REQUIRE(llt.solve(B, X2).ok());
    CHECK(X2 == X);
  }
}

TEST_CASE("CHOLMOD orderings all solve, and the choice reaches the analysis") {
  const int m = 30, n = m * m;
  std::vector<Eigen::Triplet<double>> t;
  for (int i = 0; i < m; ++i)
    for (int j = 0; j < m; ++j) {
      const int v = i * m + j;
      t.emplace_back(v, v, 4.1);
      if (j + 1 < m) t.emplace_back(v + 1, v, -1.0);
      if (i + 1 < m) t.emplace_back(v + m, v, -1.0);
    }
  Eigen::SparseMatrix<double> A(n, n);
  A.setFromTriplets(t.begin(), t.end());
  A.makeCompressed();
  const Eigen::SparseMatrix<double> full = A.selfadjointView<Eigen::Lower>();
  const Eigen::MatrixXd B = Eigen::MatrixXd::Random(n, 3);
  double fill[3];
  int k = 0;
  for (auto ordering : {deform::detail::FillOrdering::Auto, deform::detail::FillOrdering::Amd, deform::detail::FillOrdering::Metis}) {
    deform::detail::CholmodLLT llt;
    llt.set_ordering(ordering);
    REQUIRE(llt.compute(A).ok());
    Eigen::MatrixXd X;
    REQUIRE(llt.solve(B, X).ok());
    CHECK((full * X - B).norm() < 1e-10 * B.norm());
    fill[k++] = llt.factor_nonzeros();
  }
  CHECK(fill[2] != fill[1]);  // a different permutation (METIS wins on large grids only)
}

TEST_CASE("CHOLMOD calls keep OpenBLAS's own pool on one thread and restore its count after") {
  const deform::detail::BlasControls& blas = deform::detail::BlasControls::get();
  if (!blas.get_parallel || blas.get_parallel() != 1) {
    WARN("skipped: the BLAS loaded is not OpenBLAS's pthreads build");
    return;
  }
  const int before = blas.get_num_threads();
  blas.set_num_threads(2);  // the caller's own setting, whatever the machine's cores
  {
    const deform::detail::BlasThreads scope;
    CHECK(blas.get_num_threads() == 1);
  }
  CHECK(blas.get_num_threads() == 2);
  deform::detail::CholmodLLT llt;
  const auto A = laplacian_1d(50);
  REQUIRE(llt.analyze(A).ok());
  REQUIRE(llt.factorize(A).ok());
  CHECK(blas.get_num_threads() == 2);
  blas.set_num_threads(before);
}

TEST_CASE("BlasThreads held by two threads at once: one thread while either holds it, the count back after both") {
  const deform::detail::BlasControls& blas = deform::detail::BlasControls::get();
  if (!blas.get_parallel || blas.get_parallel() != 1) {
    WARN("skipped: the BLAS loaded is not OpenBLAS's pthreads build");
    return;
  }
  const int before = blas.get_num_threads();
  blas.set_num_threads(2);
  std::promise<void> held, release;
  std::shared_future<void> released = release.get_future().share();
  int seen_inside = 0;
  std::thread other([&] {
    const deform::detail::BlasThreads scope;
    held.set_value();
    released.wait();
    seen_inside = blas.get_num_threads();
  });
  held.get_future().wait();
  {
    const deform::detail::BlasThreads scope;  // the second holder: the count is already 1
    CHECK(blas.get_num_threads() == 1);
    release.set_value();
    other.join();  // the first holder has ended; this one still holds
    CHECK(seen_inside == 1);
    CHECK(blas.get_num_threads() == 1);
  }
  CHECK(blas.get_num_threads() == 2);
  blas.set_num_threads(before);
}
