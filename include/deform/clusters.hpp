// Cluster builders for deform::ShapeMatching: overlapping lattice regions
// (Rivers & James 2007, "FastLSM", Sec. 3: one region of half-width w per
// occupied lattice cell) and k-ring neighbourhoods on a mesh.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <unordered_map>
#include <vector>

#include "deform/detail/common/guard.hpp"
#include "deform/status.hpp"

namespace deform {

/// Points of a regular lattice: counts(d) points along axis d, `spacing`
/// apart, starting at `origin`. Returns prod(counts) by Dim, x fastest;
/// 0 by Dim when a count is not positive, or when the product overflows or
/// cannot be allocated (no exception leaves it).
template <int Dim>
Eigen::Matrix<double, Eigen::Dynamic, Dim> lattice_points(const Eigen::Matrix<int, Dim, 1>& counts, double spacing,
                                                          const Eigen::Matrix<double, Dim, 1>& origin =
                                                              Eigen::Matrix<double, Dim, 1>::Zero()) noexcept {
  using Points = Eigen::Matrix<double, Eigen::Dynamic, Dim>;
  std::int64_t n = 1;
  for (int d = 0; d < Dim; ++d) {
    if (counts(d) <= 0) return Points(0, Dim);
    if (n > std::numeric_limits<std::int64_t>::max() / Dim / counts(d)) return Points(0, Dim);
    n *= counts(d);
  }
  Points P;
  try {
    P.resize(static_cast<Eigen::Index>(n), Dim);
  } catch (...) {  // std::bad_alloc
    return Points(0, Dim);
  }
  for (Eigen::Index i = 0; i < P.rows(); ++i) {
    Eigen::Index r = i;
    for (int d = 0; d < Dim; ++d) {
      P(i, d) = origin(d) + spacing * double(r % counts(d));
      r /= counts(d);
    }
  }
  return P;
}

namespace detail {

/// The lattice cell of each particle, round((x - min) / spacing) per axis
/// (0 past positions.cols()), from the positions as given, in double, so
/// that every caller snaps a particle to the same cell. False when a cell
/// index would pass 2^19 (the keys' range), checked before rounding.
/// positions: #P by 1..3, finite.
template <class Derived>
bool lattice_cells(const Eigen::MatrixBase<Derived>& positions, double spacing,
                   std::vector<std::array<std::int64_t, 3>>& cell) {
  const int dim = static_cast<int>(positions.cols());
  const Eigen::RowVectorXd lo = positions.template cast<double>().colwise().minCoeff();
  cell.assign(static_cast<size_t>(positions.rows()), {{0, 0, 0}});
  for (Eigen::Index i = 0; i < positions.rows(); ++i)
    for (int d = 0; d < dim; ++d) {
      const double t = (double(positions(i, d)) - lo(d)) / spacing;
      if (!(t <= double(1 << 19))) return false;
      cell[i][d] = static_cast<std::int64_t>(std::llround(t));
    }
  return true;
}

}  // namespace detail

/// FastLSM-style overlapping regions. Each particle is snapped to the lattice
/// cell round((x - min) / spacing); every occupied cell c gets one cluster:
/// the particles in the cells within half_width cells of c (a (2w+1)^Dim
/// block, clipped to where the body is). positions: #P by Dim.
/// clusters: one per occupied cell, in order of the cell's first particle.
template <class Derived>
Status lattice_clusters(const Eigen::MatrixBase<Derived>& positions, double spacing, int half_width,
                        std::vector<std::vector<int>>& clusters) noexcept {
  return detail::guarded([&]() -> Status {
    const int dim = static_cast<int>(positions.cols());
    if (dim < 1 || dim > 3) return Status::invalid_input("lattice_clusters: positions must have 1 to 3 columns");
    if (!(spacing > 0) || !std::isfinite(spacing)) return Status::invalid_input("lattice_clusters: spacing must be positive");
    if (half_width < 0 || half_width > 64) return Status::invalid_input("lattice_clusters: half_width must be in [0, 64]");
    const Eigen::Index n = positions.rows();
    if (n < 1) return Status::invalid_input("lattice_clusters: no particles");
    for (Eigen::Index i = 0; i < n; ++i)
      if (!positions.row(i).allFinite())
        return Status::invalid_input("lattice_clusters: position of particle " + std::to_string(i) + " is not finite");
    std::vector<std::array<std::int64_t, 3>> cell;
    if (!detail::lattice_cells(positions, spacing, cell))
      return Status::invalid_input("lattice_clusters: the body spans too many cells");
    auto key = [](std::int64_t a, std::int64_t b, std::int64_t c) {
      return (static_cast<std::uint64_t>(a + (1 << 20)) << 42) ^ (static_cast<std::uint64_t>(b + (1 << 20)) << 21) ^
             static_cast<std::uint64_t>(c + (1 << 20));
    };
    std::unordered_map<std::uint64_t, std::vector<int>> grid;
    std::vector<std::uint64_t> order;
    for (Eigen::Index i = 0; i < n; ++i) {
      const auto k = key(cell[i][0], cell[i][1], cell[i][2]);
      auto& v = grid[k];
      if (v.empty()) order.push_back(k);
      v.push_back(static_cast<int>(i));
    }
    std::vector<std::vector<int>> out;
    out.reserve(order.size());
    const int w = half_width, wy = dim > 1 ? w : 0, wz = dim > 2 ? w : 0;
    for (const auto k0 : order) {
      const auto& c = cell[static_cast<size_t>(grid[k0].front())];
      std::vector<int> members;
      for (int dz = -wz; dz <= wz; ++dz)
        for (int dy = -wy; dy <= wy; ++dy)
          for (int dx = -w; dx <= w; ++dx) {
            auto it = grid.find(key(c[0] + dx, c[1] + dy, c[2] + dz));
            if (it != grid.end()) members.insert(members.end(), it->second.begin(), it->second.end());
          }
      out.push_back(std::move(members));
    }
    clusters.swap(out);
    return Status::Ok();
  });
}

/// k-ring neighbourhoods: cluster i holds vertex i and every vertex within k
/// edges of it. Elements: #E by s (triangles, tets, any polygon); every pair
/// of vertices in a row is an edge. n_vertices: #V. Vertices referenced by no
/// element get no cluster (clusters only where the body is).
template <class DerivedF>
Status kring_clusters(const Eigen::MatrixBase<DerivedF>& elements, int n_vertices, int k,
                      std::vector<std::vector<int>>& clusters) noexcept {
  return detail::guarded([&]() -> Status {
    if (n_vertices < 1) return Status::invalid_input("kring_clusters: n_vertices must be positive");
    if (k < 0) return Status::invalid_input("kring_clusters: k must be >= 0");
    const Eigen::Index m = elements.rows(), s = elements.cols();
    std::vector<std::vector<int>> adj(static_cast<size_t>(n_vertices));
    std::vector<char> used(static_cast<size_t>(n_vertices), 0);
    for (Eigen::Index e = 0; e < m; ++e)
      for (Eigen::Index a = 0; a < s; ++a) {
        const auto va = elements(e, a);
        if (va < 0 || va >= n_vertices)
          return Status::invalid_input("kring_clusters: element " + std::to_string(e) + " references vertex " +
                                       std::to_string(va) + ", out of range");
        used[static_cast<size_t>(va)] = 1;
        for (Eigen::Index b = 0; b < s; ++b)
          if (b != a && elements(e, b) != va) adj[static_cast<size_t>(va)].push_back(static_cast<int>(elements(e, b)));
      }
    for (auto& a : adj) {
      std::sort(a.begin(), a.end());
      a.erase(std::unique(a.begin(), a.end()), a.end());
    }
    std::vector<std::vector<int>> out;
    std::vector<int> mark(static_cast<size_t>(n_vertices), -1);
    for (int v = 0; v < n_vertices; ++v) {
      if (!used[v]) continue;
      std::vector<int> ring{v};
      mark[v] = v;
      size_t begin = 0;
      for (int r = 0; r < k && begin < ring.size(); ++r) {  // stops once a ring adds nothing
        const size_t end = ring.size();
        for (size_t t = begin; t < end; ++t)
          for (int u : adj[static_cast<size_t>(ring[t])])
            if (mark[u] != v) mark[u] = v, ring.push_back(u);
        begin = end;
      }
      std::sort(ring.begin(), ring.end());
      out.push_back(std::move(ring));
    }
    if (out.empty()) return Status::invalid_input("kring_clusters: no elements");
    clusters.swap(out);
    return Status::Ok();
  });
}

}  // namespace deform
