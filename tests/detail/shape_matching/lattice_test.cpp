// detail::LatticeSums: the region sums of a box filter against a direct sum,
// on a full grid and on one with empty cells, in 2D (an even number of
// passes) and 3D; the next input() never overwrites the last sums, so an
// input may be filled from them (the matrix-free product does).
#include <catch2/catch.hpp>

#include <array>
#include <cstdlib>
#include <vector>

#include "deform/detail/shape_matching/lattice.hpp"

namespace {

template <int Dim>
void check_sums(const std::vector<std::array<int, 3>>& cells, int w) {
  deform::detail::LatticeSums<double, Dim> grid;
  REQUIRE(grid.build(cells, w));
  const int n = static_cast<int>(cells.size());
  auto in_region = [&](int a, int b) {  // cell of b inside the region of cell of a
    for (int d = 0; d < Dim; ++d)
      if (std::abs(cells[a][d] - cells[b][d]) > w) return false;
    return true;
  };
  auto direct = [&](const std::vector<double>& value, int i) {
    double s = 0;
    for (int j = 0; j < n; ++j)
      if (in_region(i, j)) s += value[j];
    return s;
  };
  constexpr int ch = Dim;
  std::vector<double> first(static_cast<std::size_t>(n)), second(static_cast<std::size_t>(n));
  double* in = grid.input(ch);
  for (int i = 0; i < n; ++i) {
    first[i] = 1.0 + 0.5 * i;
    for (int c = 0; c < ch; ++c) in[static_cast<std::size_t>(grid.cell(i)) * ch + c] = (c + 1) * first[i];
  }
  const double* S = grid.sum(ch);
  for (int i = 0; i < n; ++i) {
    INFO("first sums, particle " << i);
    for (int c = 0; c < ch; ++c) CHECK(S[static_cast<std::size_t>(grid.cell(i)) * ch + c] == Approx((c + 1) * direct(first, i)).epsilon(1e-12));
  }
  // the second input from the first sums: the whole input filled, then the
  // first sums read again (they must not be the buffer just written)
  in = grid.input(ch);
  for (int i = 0; i < n; ++i) {
    second[i] = S[static_cast<std::size_t>(grid.cell(i)) * ch] / 3.0;
    for (int c = 0; c < ch; ++c) in[static_cast<std::size_t>(grid.cell(i)) * ch + c] = (c + 1) * second[i];
  }
  for (int i = 0; i < n; ++i) {
    INFO("first sums after the second input, particle " << i);
    for (int c = 0; c < ch; ++c) CHECK(S[static_cast<std::size_t>(grid.cell(i)) * ch + c] == Approx((c + 1) * direct(first, i)).epsilon(1e-12));
  }
  S = grid.sum(ch);
  for (int i = 0; i < n; ++i) {
    INFO("second sums, particle " << i);
    for (int c = 0; c < ch; ++c) CHECK(S[static_cast<std::size_t>(grid.cell(i)) * ch + c] == Approx((c + 1) * direct(second, i)).epsilon(1e-12));
  }
}

std::vector<std::array<int, 3>> box(int nx, int ny, int nz, bool holes) {
  std::vector<std::array<int, 3>> cells;
  for (int z = 0; z < nz; ++z)
    for (int y = 0; y < ny; ++y)
      for (int x = 0; x < nx; ++x)
        if (!holes || (x + 2 * y + 3 * z) % 4 != 0) cells.push_back({x, y, z});
  return cells;
}

}  // namespace

TEST_CASE("lattice region sums match a direct sum, and an input may be filled from the last sums", "[lattice]") {
  for (const bool holes : {false, true}) {
    INFO((holes ? "empty cells" : "full grid"));
    check_sums<2>(box(7, 5, 1, holes), 1);
    check_sums<2>(box(9, 4, 1, holes), 2);
    check_sums<3>(box(5, 4, 6, holes), 1);
    check_sums<3>(box(6, 6, 3, holes), 3);
  }
}
