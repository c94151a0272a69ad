// deform: mesh checks that solvers use to report bad input. They return data
// (index lists, counts, maps), not strings; mesh_status() turns a report into
// a Status when a caller wants one.
//
// F is #F by k with k >= 3 (triangles; tets for validate_faces,
// unreferenced_vertices and connected_components). Apart from
// validate_faces, the functions ignore rows with an index outside
// [0, n_vertices) instead of reading out of bounds: call validate_faces first
// to report those.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>  // cross()

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <numeric>
#include <string>
#include <vector>

#include "deform/detail/common/guard.hpp"
#include "deform/detail/numerics/union_find.hpp"
#include "deform/detail/numerics/unit_scale.hpp"
#include "deform/status.hpp"

namespace deform::mesh {

namespace detail {

template <class DF>
bool row_in_range(const Eigen::MatrixBase<DF>& F, Eigen::Index f, Eigen::Index n) {
  for (Eigen::Index k = 0; k < F.cols(); ++k)
    if (F(f, k) < 0 || static_cast<Eigen::Index>(F(f, k)) >= n) return false;
  return true;
}

/// One directed edge a -> b of face f, keyed by its undirected (min, max) pair.
struct HalfEdge {
  std::uint64_t key;
  int a, b, face;
};

/// The 3 #F directed edges of the valid triangles, sorted by undirected edge,
/// so each undirected edge is a run of equal keys.
template <class DF>
std::vector<HalfEdge> sorted_half_edges(const Eigen::MatrixBase<DF>& F, Eigen::Index n_vertices) {
  std::vector<HalfEdge> h;
  if (F.cols() != 3) return h;
  h.reserve(3 * static_cast<size_t>(F.rows()));
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    if (!row_in_range(F, f, n_vertices)) continue;
    for (int k = 0; k < 3; ++k) {
      const int a = static_cast<int>(F(f, k)), b = static_cast<int>(F(f, (k + 1) % 3));
      const auto lo = static_cast<std::uint64_t>(std::min(a, b)), hi = static_cast<std::uint64_t>(std::max(a, b));
      h.push_back({(lo << 32) | hi, a, b, static_cast<int>(f)});
    }
  }
  // Linear time: a stable counting sort by the lower vertex keeps faces in
  // order, then each vertex's short run is insertion-sorted by the upper one.
  const size_t n = static_cast<size_t>(std::max<Eigen::Index>(n_vertices, 0));
  std::vector<size_t> start(n + 1, 0);
  for (const HalfEdge& e : h) ++start[(e.key >> 32) + 1];
  std::partial_sum(start.begin(), start.end(), start.begin());
  std::vector<HalfEdge> sorted(h.size());
  std::vector<size_t> next(start.begin(), start.end() - 1);
  for (const HalfEdge& e : h) sorted[next[e.key >> 32]++] = e;
  const auto by_key = [](const HalfEdge& x, const HalfEdge& y) { return x.key < y.key; };
  for (size_t v = 0; v < n; ++v) {
    if (start[v + 1] - start[v] > 32) {  // a high-degree vertex (a fan): no quadratic run
      std::stable_sort(sorted.begin() + start[v], sorted.begin() + start[v + 1], by_key);
      continue;
    }
    for (size_t i = start[v] + 1; i < start[v + 1]; ++i)
      for (size_t j = i; j > start[v] && by_key(sorted[j], sorted[j - 1]); --j) std::swap(sorted[j], sorted[j - 1]);
  }
  return sorted;
}

/// Calls visit(first, last) for each run of half edges sharing an edge.
template <class Visit>
void for_each_edge(const std::vector<HalfEdge>& h, Visit&& visit) {
  for (size_t i = 0; i < h.size();) {
    size_t j = i + 1;
    while (j < h.size() && h[j].key == h[i].key) ++j;
    visit(i, j);
    i = j;
  }
}

}  // namespace detail

/// Ok if every entry of F (#F by k) lies in [0, n_vertices); otherwise
/// InvalidInput naming the first bad face (row), corner and index.
template <class DF>
Status validate_faces(const Eigen::MatrixBase<DF>& F, Eigen::Index n_vertices) {
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    for (Eigen::Index k = 0; k < F.cols(); ++k) {
      const auto i = static_cast<long long>(F(f, k));
      if (i < 0 || i >= static_cast<long long>(n_vertices))
        return Status::invalid_input("face " + std::to_string(f) + " corner " + std::to_string(k) + " has index " +
                                     std::to_string(i) + ", outside [0, " + std::to_string(n_vertices) + ")");
    }
  return Status();
}

/// Vertices in [0, n_vertices) referenced by no face, ascending.
template <class DF>
std::vector<int> unreferenced_vertices(const Eigen::MatrixBase<DF>& F, Eigen::Index n_vertices) {
  std::vector<char> used(static_cast<size_t>(std::max<Eigen::Index>(n_vertices, 0)), 0);
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    if (detail::row_in_range(F, f, n_vertices))
      for (Eigen::Index k = 0; k < F.cols(); ++k) used[static_cast<size_t>(F(f, k))] = 1;
  std::vector<int> out;
  for (size_t i = 0; i < used.size(); ++i)
    if (!used[i]) out.push_back(static_cast<int>(i));
  return out;
}

/// Triangles of zero area, ascending: a repeated index, a non-finite corner,
/// or twice the area <= relative_tolerance * (longest edge)^2 (collinear
/// corners; the default catches exact and rounding-level collinearity). The
/// test is scale-free: each triangle is scaled to unit size first
/// (detail/numerics/unit_scale.hpp), so huge and tiny triangles are judged by shape.
/// V: #V by 3 or #V by 2 (a planar mesh), F: #F by 3.
template <class DV, class DF>
std::vector<int> degenerate_faces(const Eigen::MatrixBase<DV>& V, const Eigen::MatrixBase<DF>& F,
                                  double relative_tolerance = 1e-12) {
  std::vector<int> out;
  if (F.cols() != 3 || (V.cols() != 3 && V.cols() != 2)) return out;
  const auto corner = [&](Eigen::Index i) {
    Eigen::Vector3d p = Eigen::Vector3d::Zero();
    for (Eigen::Index d = 0; d < V.cols(); ++d) p(d) = static_cast<double>(V(i, d));
    return p;
  };
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    if (!detail::row_in_range(F, f, V.rows())) continue;
    const auto a = F(f, 0), b = F(f, 1), c = F(f, 2);
    bool bad = a == b || b == c || a == c;
    if (!bad) {
      Eigen::Vector3d q[3] = {corner(a), corner(b), corner(c)};
      const double unit = std::ldexp(1.0, -deform::detail::unit_exponent(q, 3));
      const Eigen::Vector3d pa = q[0] * unit, pb = q[1] * unit, pc = q[2] * unit;
      const double l2 = std::max({(pb - pa).squaredNorm(), (pc - pb).squaredNorm(), (pa - pc).squaredNorm()});
      const double area2 = (pb - pa).cross(pc - pa).norm();
      bad = !std::isfinite(area2) || !std::isfinite(l2) || area2 <= relative_tolerance * l2;
    }
    if (bad) out.push_back(static_cast<int>(f));
  }
  return out;
}

/// Undirected edges {a, b} (a < b) shared by more than two triangles, in
/// ascending order. F: #F by 3.
template <class DF>
std::vector<std::array<int, 2>> non_manifold_edges(const Eigen::MatrixBase<DF>& F, Eigen::Index n_vertices) {
  const auto h = detail::sorted_half_edges(F, n_vertices);
  std::vector<std::array<int, 2>> out;
  detail::for_each_edge(h, [&](size_t i, size_t j) {
    if (j - i > 2) out.push_back({std::min(h[i].a, h[i].b), std::max(h[i].a, h[i].b)});
  });
  return out;
}

/// Boundary loops: chains of edges used by exactly one triangle, each loop a
/// list of vertices in the triangles' orientation (the last vertex connects
/// back to the first). Where a vertex has several boundary edges (two holes
/// touching) the first unused one is followed; with inconsistently oriented
/// faces a chain can end open: it then ends with its last vertex, which
/// does not connect back. Every boundary edge lies in exactly one loop.
/// F: #F by 3.
template <class DF>
std::vector<std::vector<int>> boundary_loops(const Eigen::MatrixBase<DF>& F, Eigen::Index n_vertices) {
  const auto h = detail::sorted_half_edges(F, n_vertices);
  // Boundary half edges grouped by start vertex (CSR).
  std::vector<std::array<int, 2>> bnd;
  detail::for_each_edge(h, [&](size_t i, size_t j) {
    if (j - i == 1) bnd.push_back({h[i].a, h[i].b});
  });
  std::sort(bnd.begin(), bnd.end());
  const auto n = static_cast<size_t>(std::max<Eigen::Index>(n_vertices, 0));
  std::vector<size_t> start(n + 1, 0);
  for (const auto& e : bnd) ++start[static_cast<size_t>(e[0]) + 1];
  std::partial_sum(start.begin(), start.end(), start.begin());
  std::vector<size_t> next_unused(start.begin(), start.end() - 1);

  std::vector<std::vector<int>> loops;
  for (const auto& e0 : bnd) {
    const auto v0 = static_cast<size_t>(e0[0]);
    if (next_unused[v0] == start[v0 + 1]) continue;  // all edges from v0 used
    std::vector<int> loop;
    size_t v = v0;
    do {
      loop.push_back(static_cast<int>(v));
      const size_t e = next_unused[v]++;
      v = static_cast<size_t>(bnd[e][1]);
    } while (v != v0 && next_unused[v] < start[v + 1]);
    if (v != v0) loop.push_back(static_cast<int>(v));  // an open chain keeps its end
    loops.push_back(std::move(loop));
  }
  return loops;
}

/// Connected components by shared vertices of the faces (rows of F, #F by k,
/// triangles or tets). component: #V vector, the component of each vertex,
/// numbered 0.. in order of their first face; vertices in no face get -1.
/// face_component (optional): #F vector, -1 for rows with a bad index.
/// Returns the number of components.
template <class DF>
int connected_components(const Eigen::MatrixBase<DF>& F, Eigen::Index n_vertices, Eigen::VectorXi& component,
                         Eigen::VectorXi* face_component = nullptr) {
  const Eigen::Index n = std::max<Eigen::Index>(n_vertices, 0);
  deform::detail::UnionFind sets(static_cast<size_t>(n));
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    if (!detail::row_in_range(F, f, n)) continue;
    for (Eigen::Index k = 1; k < F.cols(); ++k) sets.unite(static_cast<int>(F(f, 0)), static_cast<int>(F(f, k)));
  }
  Eigen::VectorXi root_label = Eigen::VectorXi::Constant(n, -1);
  Eigen::VectorXi comp = Eigen::VectorXi::Constant(n, -1);
  Eigen::VectorXi fcomp = Eigen::VectorXi::Constant(F.rows(), -1);
  int count = 0;
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    if (!detail::row_in_range(F, f, n)) continue;
    int& label = root_label[sets.find(static_cast<int>(F(f, 0)))];
    if (label < 0) label = count++;
    fcomp[f] = label;
    for (Eigen::Index k = 0; k < F.cols(); ++k) comp[F(f, k)] = label;
  }
  component.swap(comp);
  if (face_component) face_component->swap(fcomp);
  return count;
}

/// Everything the checks above find, for one triangle mesh.
struct MeshReport {
  Status indices;                                  ///< validate_faces; the rest is empty unless ok
  std::vector<int> unreferenced;                   ///< unreferenced_vertices
  std::vector<int> degenerate;                     ///< degenerate_faces
  std::vector<std::array<int, 2>> non_manifold;   ///< non_manifold_edges
  std::vector<std::vector<int>> boundary;          ///< boundary_loops
  Eigen::VectorXi component;                       ///< #V, connected_components
  int components = 0;                              ///< number of components
};

/// Runs every check on V (#V by 3, or #V by 2 for a planar mesh) and F (#F by 3).
template <class DV, class DF>
MeshReport check_mesh(const Eigen::MatrixBase<DV>& V, const Eigen::MatrixBase<DF>& F) {
  MeshReport r;
  r.indices = deform::detail::guarded([&]() -> Status {
    if (F.rows() > 0 && F.cols() != 3)
      return Status::invalid_input("F must be #F by 3, got " + std::to_string(F.cols()) + " columns");
    if (V.rows() > 0 && V.cols() != 3 && V.cols() != 2)
      return Status::invalid_input("V must be #V by 3 (or 2 for a planar mesh), got " + std::to_string(V.cols()) +
                                   " columns");
    Status s = validate_faces(F, V.rows());
    if (!s.ok()) return s;
    r.unreferenced = unreferenced_vertices(F, V.rows());
    r.degenerate = degenerate_faces(V, F);
    r.non_manifold = non_manifold_edges(F, V.rows());
    r.boundary = boundary_loops(F, V.rows());
    r.components = connected_components(F, V.rows(), r.component);
    return s;
  });
  return r;
}

/// Ok unless the report shows bad indices, degenerate faces or non-manifold
/// edges (InvalidInput naming the count and the first offender). Unreferenced
/// vertices, boundaries and several components are legitimate, so they are
/// reported by the data only.
inline Status mesh_status(const MeshReport& r) {
  if (!r.indices.ok()) return r.indices;
  if (!r.degenerate.empty())
    return Status::invalid_input(std::to_string(r.degenerate.size()) + " degenerate (zero-area) face(s), first: face " +
                                 std::to_string(r.degenerate.front()));
  if (!r.non_manifold.empty())
    return Status::invalid_input(std::to_string(r.non_manifold.size()) + " non-manifold edge(s), first: edge (" +
                                 std::to_string(r.non_manifold.front()[0]) + ", " +
                                 std::to_string(r.non_manifold.front()[1]) + ")");
  return Status();
}

}  // namespace deform::mesh
