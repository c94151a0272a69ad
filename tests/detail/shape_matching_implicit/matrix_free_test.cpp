// MatrixFreeSystem applies A = M / dt^2 + sum_c k_c (W_c - w_c w_c^T / W_c)
// exactly as assembled from its definition: with region sums on a lattice
// with holes and with cluster lists alike, pinned rows zero and their
// coupling in the free rows, and its diagonal the Jacobi preconditioner; one
// column at a time as all three.
#include <catch2/catch.hpp>

#include <Eigen/Core>

#include <array>
#include <random>
#include <vector>

#include "deform/detail/shape_matching_implicit/matrix_free.hpp"

namespace {

struct Lattice {
  std::vector<std::array<int, 3>> cells;
  std::vector<int> offset{0}, member, pinc_offset, pinc, inc_cluster;
};

// Cells of a 5 x 4 x 3 grid with a few holes; cluster c: the occupied cells
// within half-width 1 of particle c's cell.
Lattice holed_lattice() {
  Lattice l;
  for (int z = 0; z < 3; ++z)
    for (int y = 0; y < 4; ++y)
      for (int x = 0; x < 5; ++x)
        if ((x + 2 * y + 3 * z) % 7 != 3) l.cells.push_back({{x, y, z}});
  const int n = static_cast<int>(l.cells.size());
  for (int c = 0; c < n; ++c) {
    for (int j = 0; j < n; ++j) {
      bool in = true;
      for (int d = 0; d < 3; ++d) in = in && std::abs(l.cells[j][d] - l.cells[c][d]) <= 1;
      if (in) l.member.push_back(j), l.inc_cluster.push_back(c);
    }
    l.offset.push_back(static_cast<int>(l.member.size()));
  }
  std::vector<std::vector<int>> of(static_cast<size_t>(n));
  for (size_t s = 0; s < l.member.size(); ++s) of[l.member[s]].push_back(static_cast<int>(s));
  l.pinc_offset.push_back(0);
  for (int i = 0; i < n; ++i) {
    l.pinc.insert(l.pinc.end(), of[i].begin(), of[i].end());
    l.pinc_offset.push_back(static_cast<int>(l.pinc.size()));
  }
  return l;
}

}  // namespace

TEST_CASE("the matrix-free implicit system equals its assembled definition", "[detail]") {
  const Lattice l = holed_lattice();
  const int n = static_cast<int>(l.cells.size());
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> U(0.5, 2.0);
  std::vector<double> w(n), mass(n), k(n), x(static_cast<size_t>(n) * 3);
  std::vector<char> pinned(n, 0);
  for (int i = 0; i < n; ++i) w[i] = U(rng), mass[i] = U(rng), k[i] = 1e3 * U(rng);
  for (double& v : x) v = U(rng) - 1.25;
  pinned[2] = pinned[n - 1] = 1;
  const double inv_h2 = 900;
  // dense A from the definition
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(n, n);
  for (int c = 0; c < n; ++c) {
    double W = 0;
    for (int j = l.offset[c]; j < l.offset[c + 1]; ++j) W += w[l.member[j]];
    for (int a = l.offset[c]; a < l.offset[c + 1]; ++a)
      for (int b = l.offset[c]; b < l.offset[c + 1]; ++b) {
        const int i = l.member[a], j = l.member[b];
        A(i, j) += k[c] * ((i == j ? w[i] : 0.0) - w[i] * w[j] / W);
      }
  }
  for (int i = 0; i < n; ++i) A(i, i) += inv_h2 * mass[i];
  const Eigen::Map<const Eigen::MatrixXd> X(x.data(), n, 3);
  Eigen::MatrixXd expected = A * X;
  for (int i = 0; i < n; ++i)
    if (pinned[i]) expected.row(i).setZero();

  deform::detail::ClusterLists lists;
  lists.clusters = n;
  lists.offset = l.offset.data();
  lists.member = l.member.data();
  lists.pinc_offset = l.pinc_offset.data();
  lists.pinc = l.pinc.data();
  lists.inc_cluster = l.inc_cluster.data();
  deform::detail::LatticeSums<double, 3> grid;
  REQUIRE(grid.build(l.cells, 1));
  for (bool use_grid : {true, false}) {
    INFO((use_grid ? "region sums" : "cluster lists"));
    deform::detail::MatrixFreeSystem<3> sys;
    sys.build(n, lists, w.data(), mass.data(), [&](int c) { return k[c]; }, pinned.data(), inv_h2, use_grid ? &grid : nullptr, 1);
    Eigen::MatrixXd y(n, 3);
    sys.apply(x.data(), y.data());
    CHECK((y - expected).cwiseAbs().maxCoeff() <= 1e-10 * expected.cwiseAbs().maxCoeff());
    for (int i = 0; i < n; ++i) CHECK(sys.diagonal()[i] == Approx(pinned[i] ? 1.0 : A(i, i)).epsilon(1e-12));
  }
}
