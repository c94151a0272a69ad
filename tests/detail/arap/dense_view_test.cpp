// detail/arap/dense_view.hpp: DenseReader and DenseWriter see every coefficient of
// the caller's matrix where the caller sees it, for column- and row-major
// storage, blocks, strided maps, float, double, integers and expressions
// without storage, and a write lands in the caller's coefficient.
#include <catch2/catch.hpp>
#include <deform/detail/arap/dense_view.hpp>

namespace {

template <class Derived>
void check_reads(const Eigen::MatrixBase<Derived>& M) {
  const deform::detail::DenseReader r(M);
  REQUIRE(r.rows() == M.rows());
  REQUIRE(r.cols() == M.cols());
  for (Eigen::Index i = 0; i < M.rows(); ++i)
    for (Eigen::Index j = 0; j < M.cols(); ++j) CHECK(r.at(i, j) == static_cast<double>(M(i, j)));
}

template <class Derived>
void check_writes(Eigen::MatrixBase<Derived>& M) {
  const deform::detail::DenseWriter w(M);
  for (Eigen::Index i = 0; i < M.rows(); ++i)
    for (Eigen::Index j = 0; j < M.cols(); ++j) w.set(i, j, static_cast<double>(100 * i + j));
  for (Eigen::Index i = 0; i < M.rows(); ++i)
    for (Eigen::Index j = 0; j < M.cols(); ++j) {
      CHECK(M(i, j) == static_cast<typename Derived::Scalar>(100 * i + j));
      CHECK(w.at(i, j) == static_cast<double>(100 * i + j));
    }
}

}  // namespace

TEST_CASE("a dense reader sees each coefficient of every matrix kind") {
  const Eigen::MatrixXd A = Eigen::MatrixXd::Random(7, 3);
  check_reads(A);
  const Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor> B = A;
  check_reads(B);
  check_reads(A.block(2, 1, 4, 2));
  check_reads(B.block(1, 0, 5, 3));
  const Eigen::MatrixXf Af = A.cast<float>();
  check_reads(Af);
  check_reads(Af.transpose());
  const Eigen::MatrixXi Ai = (A * 100).cast<int>();
  check_reads(Ai);                 // not float or double: through the coefficient reader
  check_reads(A * 2.0 + A);        // no storage at all
  const double raw[12] = {1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12};
  check_reads(Eigen::Map<const Eigen::MatrixXd, 0, Eigen::Stride<4, 2>>(raw, 2, 3));
}

TEST_CASE("a dense writer stores into the caller's coefficient") {
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(5, 3);
  check_writes(A);
  Eigen::Matrix<float, Eigen::Dynamic, 3, Eigen::RowMajor> B = Eigen::MatrixXf::Zero(6, 3);
  auto block = B.block(1, 0, 4, 3);
  check_writes(block);
  CHECK(B.row(0).isZero());  // outside the block: untouched
  CHECK(B.row(5).isZero());
  Eigen::MatrixXi C = Eigen::MatrixXi::Zero(3, 3);
  check_writes(C);
  double raw[24] = {};
  Eigen::Map<Eigen::MatrixXd, 0, Eigen::OuterStride<8>> M(raw, 3, 3);
  check_writes(M);
  CHECK(raw[3] == 0);  // between the map's columns: untouched
}
