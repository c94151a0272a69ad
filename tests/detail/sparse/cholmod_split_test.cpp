// The two-thread split factorization and solve (CholmodLLT::set_threads)
// against the one-thread factor, on systems past kMinSplitSize.
#include <catch2/catch.hpp>

#include <deform/detail/sparse/cholmod.hpp>

#include <algorithm>
#include <numeric>
#include <random>
#include <vector>

namespace {

using deform::detail::CholmodLLT;
using SpMat = CholmodLLT::SparseMatrix;

/// Lower triangle of the 5-point Laplacian of `copies` disjoint m by m grids
/// plus `shift` on the diagonal, vertex ids shuffled (seeded) so that the
/// cut cannot lean on the numbering.
SpMat grid_laplacian(int m, double shift, int copies = 1) {
  const int n = copies * m * m;
  std::vector<int> id(static_cast<std::size_t>(n));
  std::iota(id.begin(), id.end(), 0);
  std::mt19937 rng(7);
  std::shuffle(id.begin(), id.end(), rng);
  std::vector<Eigen::Triplet<double>> t;
  auto add = [&](int a, int b, double v) { t.emplace_back(std::max(id[a], id[b]), std::min(id[a], id[b]), v); };
  for (int g = 0; g < copies; ++g)
    for (int i = 0; i < m; ++i)
      for (int j = 0; j < m; ++j) {
        const int v = g * m * m + i * m + j;
        add(v, v, 4.0 + shift);
        if (j + 1 < m) add(v, v + 1, -1.0);
        if (i + 1 < m) add(v, v + m, -1.0);
      }
  SpMat A(n, n);
  A.setFromTriplets(t.begin(), t.end());
  A.makeCompressed();
  return A;
}

SpMat full(const SpMat& lower) { return SpMat(lower.selfadjointView<Eigen::Lower>()); }

}  // namespace

TEST_CASE("CHOLMOD split factor on two threads solves like the one-thread factor") {
  const SpMat A = grid_laplacian(150, 0.01);  // 22,500 rows
  const SpMat Af = full(A);
  const bool supernodal = GENERATE(false, true);  // large sizes: supernodal, then converted for the split solve
  CAPTURE(supernodal);
  CholmodLLT one, two;
  two.set_threads(2);
  if (supernodal) two.set_supernodal_split_size(10000);
  REQUIRE(one.compute(A).ok());
  REQUIRE(two.compute(A).ok());
  CHECK_FALSE(one.is_split());
  CHECK(two.is_split());
  CHECK(two.factorizations() == 1);
  // The cut is one step of nested dissection: no more fill than AMD alone, give or take.
  CHECK(two.factor_nonzeros() < 1.2 * one.factor_nonzeros());
  for (int k : {1, 2, 3, 4}) {  // 4: CHOLMOD's own solve on the split factor
    const Eigen::MatrixXd B = Eigen::MatrixXd::Random(A.rows(), k);
    Eigen::MatrixXd X1, X2;
    REQUIRE(one.solve(B, X1).ok());
    REQUIRE(two.solve(B, X2).ok());
    CHECK((Af * X2 - B).norm() <= 1e-10 * B.norm());
    CHECK((X2 - X1).norm() <= 1e-10 * X1.norm());
    // Row-major B and X: the split path in place, CHOLMOD's path (one, and
    // two with k = 4) through its transpose buffer.
    using RowMajor = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
    const RowMajor Br = B;
    for (CholmodLLT* llt : {&one, &two}) {
      RowMajor Xr = RowMajor::Constant(A.rows(), k, -1.0);
      REQUIRE(llt->solve_interleaved(Br.data(), Xr.data(), k).ok());
      CHECK((Eigen::MatrixXd(Xr) - X1).norm() <= 1e-10 * X1.norm());
    }
  }
  // Refactorization with the same analysis: 3 A has the solution X / 3.
  const SpMat A3 = 3.0 * A;
  REQUIRE(two.factorize(A3).ok());
  CHECK(two.factorizations() == 2);
  CHECK(two.analyses() == 1);
  const Eigen::MatrixXd B = Eigen::MatrixXd::Random(A.rows(), 3);
  Eigen::MatrixXd X1, X3;
  REQUIRE(one.solve(B, X1).ok());
  REQUIRE(two.solve(B, X3).ok());
  CHECK((3.0 * X3 - X1).norm() <= 1e-10 * X1.norm());
}

TEST_CASE("CHOLMOD split factor: row updates, indefinite input, refused cuts") {
  SECTION("row deletion and addition on a split factor") {
    const SpMat A = grid_laplacian(150, 0.01);
    const int n = static_cast<int>(A.rows());
    SpMat Af = full(A);
    CholmodLLT llt;
    llt.set_threads(2);
    REQUIRE(llt.compute(A).ok());
    REQUIRE(llt.is_split());
    const std::vector<int> removed = {5, 777, 15000};
    auto is_removed = [&](int j) { return std::find(removed.begin(), removed.end(), j) != removed.end(); };
    auto column = [&](int i, std::vector<int>& rows, std::vector<double>& values) {
      for (SpMat::InnerIterator it(Af, i); it; ++it) {
        const int r = static_cast<int>(it.row());
        if (!is_removed(r) || r == 777) rows.push_back(r), values.push_back(it.value());  // 5, 15000: identity rows now
      }
    };
    // 777 becomes an identity row and comes back; 5 and 15000 stay identity rows.
    REQUIRE(llt.modify_rows({5, 777, 15000}, {777}, column).ok());
    CHECK(llt.factorizations() == 1);
    std::vector<Eigen::Triplet<double>> t;
    for (int j = 0; j < n; ++j)
      for (SpMat::InnerIterator it(Af, j); it; ++it) {
        const int i = static_cast<int>(it.row());
        const bool gone = (is_removed(i) && i != 777) || (is_removed(j) && j != 777);
        if (!gone) t.emplace_back(i, j, it.value());
      }
    for (int r : {5, 15000}) t.emplace_back(r, r, 1.0);
    SpMat expected(n, n);
    expected.setFromTriplets(t.begin(), t.end());
    const Eigen::MatrixXd B = Eigen::MatrixXd::Random(n, 3);
    Eigen::MatrixXd X;
    REQUIRE(llt.solve(B, X).ok());
    CHECK((expected * X - B).norm() <= 1e-10 * B.norm());
  }
  SECTION("an indefinite matrix fails on the split path too") {
    CholmodLLT llt;
    llt.set_threads(2);
    const deform::Status s = llt.compute(grid_laplacian(150, -6.0));
    CHECK(s.code() == deform::StatusCode::NumericalIssue);
    CHECK(s.message().find("positive definite") != std::string::npos);
    CHECK_FALSE(llt.ready());
  }
  SECTION("no edges: no cut, the usual analysis") {
    const int n = 30000;
    SpMat D(n, n);
    D.setIdentity();
    D.makeCompressed();
    CholmodLLT llt;
    llt.set_threads(2);
    REQUIRE(llt.compute(D).ok());
    CHECK_FALSE(llt.is_split());
  }
  SECTION("two components: the second joins a half, and the result still solves") {
    const SpMat A = grid_laplacian(110, 0.01, 2);  // 24,200 rows in two disjoint grids
    CholmodLLT llt;
    llt.set_threads(2);
    REQUIRE(llt.compute(A).ok());
    CHECK(llt.is_split());
    const Eigen::MatrixXd B = Eigen::MatrixXd::Random(A.rows(), 3);
    Eigen::MatrixXd X;
    REQUIRE(llt.solve(B, X).ok());
    CHECK((full(A) * X - B).norm() <= 1e-10 * B.norm());
  }
  SECTION("small parts first: the cut starts in the largest component") {
    const SpMat G = grid_laplacian(150, 0.01);
    const int pairs = 500, offset = 2 * pairs, n = offset + static_cast<int>(G.rows());
    std::vector<Eigen::Triplet<double>> t;
    for (int i = 0; i < pairs; ++i) {  // rows 0 .. 999: 500 two-vertex parts
      t.emplace_back(2 * i, 2 * i, 2.01);
      t.emplace_back(2 * i + 1, 2 * i + 1, 2.01);
      t.emplace_back(2 * i + 1, 2 * i, -1.0);
    }
    for (int j = 0; j < G.outerSize(); ++j)
      for (SpMat::InnerIterator it(G, j); it; ++it) t.emplace_back(offset + static_cast<int>(it.row()), offset + j, it.value());
    SpMat A(n, n);
    A.setFromTriplets(t.begin(), t.end());
    A.makeCompressed();
    CholmodLLT llt;
    llt.set_threads(2);
    REQUIRE(llt.compute(A).ok());
    CHECK(llt.is_split());
    const Eigen::MatrixXd B = Eigen::MatrixXd::Random(n, 3);
    Eigen::MatrixXd X;
    REQUIRE(llt.solve(B, X).ok());
    CHECK((full(A) * X - B).norm() <= 1e-10 * B.norm());
  }
  SECTION("set_layout(Supernodal) and METIS keep CHOLMOD's own analysis") {
    const SpMat A = grid_laplacian(150, 0.01);
    CholmodLLT super, metis;
    super.set_threads(2);
    super.set_layout(deform::detail::FactorLayout::Supernodal);
    metis.set_threads(2);
    metis.set_ordering(deform::detail::FillOrdering::Metis);
    REQUIRE(super.compute(A).ok());
    REQUIRE(metis.compute(A).ok());
    CHECK_FALSE(super.is_split());
    CHECK_FALSE(metis.is_split());
  }
}
