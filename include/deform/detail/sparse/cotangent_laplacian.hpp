// Sparse assembly of the cotangent Laplacian over simplices: the vertex
// adjacency pattern (CSR, rows sorted, diagonal included) and the values.
// Stateless kernels built by counting, not by sorting triplets, so that
// precomputation stays linear in the mesh size.
#pragma once

#include <algorithm>
#include <cstddef>
#include <vector>

#include "deform/detail/sparse/cotangent.hpp"

namespace deform::detail {

/// Compressed sparse rows of a symmetric pattern. ptr: n+1, idx: nnz.
struct CsrPattern {
  std::vector<int> ptr, idx;
  int rows() const { return ptr.empty() ? 0 : static_cast<int>(ptr.size()) - 1; }
  /// Slot of (r, c), or -1. Rows are short (one-rings), so a linear scan.
  int find(int r, int c) const {
    for (int s = ptr[r]; s < ptr[r + 1]; ++s)
      if (idx[s] == c) return s;
    return -1;
  }
};

/// Pattern of "i and j share a simplex" plus the diagonal, over n vertices.
/// S: ns simplices of nv corners each, flattened (ns * nv), indices < n.
inline CsrPattern simplex_adjacency(const int* S, std::size_t ns, int nv, int n) {
  CsrPattern P;
  std::vector<int> start(static_cast<std::size_t>(n) + 1, 0);
  for (std::size_t s = 0; s < ns * static_cast<std::size_t>(nv); ++s) start[S[s] + 1] += nv - 1;
  for (int i = 0; i < n; ++i) start[i + 1] += start[i] + 1;  // +1: the diagonal
  std::vector<int> fill(start.begin(), start.end() - 1);
  std::vector<int> raw(static_cast<std::size_t>(start[n]));
  for (int i = 0; i < n; ++i) raw[fill[i]++] = i;
  for (std::size_t s = 0; s < ns; ++s) {
    const int* c = S + s * static_cast<std::size_t>(nv);
    for (int a = 0; a < nv; ++a)
      for (int b = 0; b < nv; ++b)
        if (a != b) raw[fill[c[a]]++] = c[b];
  }
  P.ptr.assign(static_cast<std::size_t>(n) + 1, 0);
  P.idx.reserve(raw.size() / 2 + static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) {
    auto b = raw.begin() + start[i], e = raw.begin() + start[i + 1];
    std::sort(b, e);
    e = std::unique(b, e);
    P.idx.insert(P.idx.end(), b, e);
    P.ptr[i + 1] = static_cast<int>(P.idx.size());
  }
  return P;
}

/// Slots of every corner pair of one simplex: slot[a * nv + b] = P.find(c[a], c[b]).
inline void simplex_slots(const CsrPattern& P, const int* c, int nv, int* slot) {
  for (int a = 0; a < nv; ++a)
    for (int b = 0; b < nv; ++b) slot[a * nv + b] = P.find(c[a], c[b]);
}

/// Adds scale * w (x_i - x_j)^2 of one simplex edge (corners a, b) to the
/// Laplacian values `val` (aligned with P.idx): L_ii += s w, L_ij -= s w.
inline void add_edge_laplacian(const int* slot, int nv, int a, int b, double scaled_weight, std::vector<double>& val) {
  val[slot[a * nv + a]] += scaled_weight;
  val[slot[b * nv + b]] += scaled_weight;
  val[slot[a * nv + b]] -= scaled_weight;
  val[slot[b * nv + a]] -= scaled_weight;
}

}  // namespace deform::detail
