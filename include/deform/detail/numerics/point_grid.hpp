// A uniform grid over a point set for k-nearest-neighbour queries.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <utility>
#include <vector>

namespace deform::detail {

/// Points (row-major, Dim doubles each) binned into cubic cells, about two
/// points a cell; the points are referred to by their index in `ids`.
template <int Dim>
class PointGrid {
 public:
  /// points: all positions (row-major); ids: the points of the grid.
  void build(const double* points, const std::vector<int>& ids) {
    points_ = points;
    ids_.clear();
    start_.clear();
    if (ids.empty()) return;
    for (int d = 0; d < Dim; ++d) lo_[d] = hi_[d] = points[std::size_t(ids[0]) * Dim + d];
    for (const int id : ids)
      for (int d = 0; d < Dim; ++d) {
        lo_[d] = std::min(lo_[d], points[std::size_t(id) * Dim + d]);
        hi_[d] = std::max(hi_[d], points[std::size_t(id) * Dim + d]);
      }
    double extent = 0;
    for (int d = 0; d < Dim; ++d) extent = std::max(extent, hi_[d] - lo_[d]);
    // About two points a cell if they filled the box; at most ~4 cells a point.
    const double per_axis = std::pow(std::max(1.0, double(ids.size()) / 2.0), 1.0 / Dim);
    cell_ = extent > 0 ? extent / per_axis : 1.0;
    std::size_t cells = 1;
    for (int d = 0; d < Dim; ++d) {
      dims_[d] = std::max(1, static_cast<int>(std::min((hi_[d] - lo_[d]) / cell_, 4.0 * ids.size())) + 1);
      cells *= static_cast<std::size_t>(dims_[d]);
    }
    start_.assign(cells + 1, 0);
    for (const int id : ids) ++start_[cell_of(&points[std::size_t(id) * Dim]) + 1];
    for (std::size_t c = 0; c < cells; ++c) start_[c + 1] += start_[c];
    ids_.resize(ids.size());
    std::vector<std::size_t> fill(start_.begin(), start_.end() - 1);
    for (const int id : ids) ids_[fill[cell_of(&points[std::size_t(id) * Dim])]++] = id;
  }

  bool empty() const { return ids_.empty(); }

  /// The k points nearest to p (fewer if the grid has fewer), nearest first;
  /// ties go to the lower id, so the answer does not depend on the binning.
  /// out holds (squared distance, id) pairs.
  void nearest(const double* p, int k, std::vector<std::pair<double, int>>& out) const {
    out.clear();
    if (ids_.empty() || k <= 0) return;
    int c[Dim];
    for (int d = 0; d < Dim; ++d) c[d] = axis_cell(p[d], d);
    int max_ring = 0;
    for (int d = 0; d < Dim; ++d) max_ring = std::max(max_ring, std::max(c[d], dims_[d] - 1 - c[d]));
    auto worst = [&] { return out.size() < std::size_t(k) ? std::numeric_limits<double>::infinity() : out.back().first; };
    for (int ring = 0; ring <= max_ring; ++ring) {
      // Every point outside rings 0..ring-1 is at least this far from p.
      double reach = std::numeric_limits<double>::infinity();
      for (int d = 0; d < Dim; ++d) {
        const double below = p[d] - (lo_[d] + (c[d] - ring + 1) * cell_);
        const double above = (lo_[d] + (c[d] + ring) * cell_) - p[d];
        if (c[d] - ring + 1 > 0) reach = std::min(reach, below);
        if (c[d] + ring < dims_[d]) reach = std::min(reach, above);
      }
      if (ring > 0 && reach > 0 && reach * reach > worst()) break;
      visit_ring(c, ring, [&](std::size_t cell) {
        for (std::size_t s = start_[cell]; s < start_[cell + 1]; ++s) {
          const int id = ids_[s];
          double d2 = 0;
          for (int d = 0; d < Dim; ++d) {
            const double t = points_[std::size_t(id) * Dim + d] - p[d];
            d2 += t * t;
          }
          const std::pair<double, int> cand(d2, id);
          if (out.size() == std::size_t(k) && !(cand < out.back())) continue;
          if (out.size() == std::size_t(k)) out.pop_back();
          out.insert(std::upper_bound(out.begin(), out.end(), cand), cand);
        }
      });
    }
  }

 private:
  int axis_cell(double x, int d) const {
    const double t = (x - lo_[d]) / cell_;
    if (!(t > 0)) return 0;
    return static_cast<int>(std::min<double>(t, dims_[d] - 1));
  }
  std::size_t cell_of(const double* p) const {
    std::size_t c = 0;
    for (int d = Dim - 1; d >= 0; --d) c = c * static_cast<std::size_t>(dims_[d]) + static_cast<std::size_t>(axis_cell(p[d], d));
    return c;
  }
  /// Calls f on each cell at Chebyshev distance `ring` from c, inside the grid.
  template <class Fn>
  void visit_ring(const int* c, int ring, Fn&& f) const {
    int lo[Dim], hi[Dim], at[Dim];
    for (int d = 0; d < Dim; ++d) {
      lo[d] = std::max(0, c[d] - ring);
      hi[d] = std::min(dims_[d] - 1, c[d] + ring);
      at[d] = lo[d];
    }
    auto visit = [&](int x0) {
      std::size_t cell = 0;
      for (int d = Dim - 1; d >= 1; --d) cell = cell * static_cast<std::size_t>(dims_[d]) + static_cast<std::size_t>(at[d]);
      f(cell * static_cast<std::size_t>(dims_[0]) + static_cast<std::size_t>(x0));
    };
    while (true) {  // an odometer over axes 1..Dim-1; axis 0 is a row
      bool on_ring = ring == 0;
      for (int d = 1; d < Dim; ++d) on_ring = on_ring || at[d] == c[d] - ring || at[d] == c[d] + ring;
      if (on_ring) {
        for (int x0 = lo[0]; x0 <= hi[0]; ++x0) visit(x0);
      } else {  // inside the box on the other axes: only the row's two ends are on the ring
        if (c[0] - ring >= 0) visit(c[0] - ring);
        if (c[0] + ring < dims_[0]) visit(c[0] + ring);
      }
      int d = 1;
      for (; d < Dim; ++d) {
        if (at[d] < hi[d]) {
          ++at[d];
          break;
        }
        at[d] = lo[d];
      }
      if (d == Dim) return;
    }
  }

  const double* points_ = nullptr;
  double lo_[Dim] = {}, hi_[Dim] = {};
  double cell_ = 1;
  int dims_[Dim] = {};
  std::vector<std::size_t> start_;  // per cell: first slot in ids_
  std::vector<int> ids_;
};

}  // namespace deform::detail
