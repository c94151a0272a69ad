// The ARAP "covariance operator": for every rotation cell k and vertex i a
// coefficient vector c_ki such that, with E = sum over terms t=(k,i,j,w,e)
// of w |(u_i - u_j) - R_k e|^2 (Sorkine & Alexa 2007, eq. 3; e = v_i - v_j):
//   covariance  M_k = sum_i u_i c_ki^T          (eq. 5, the local step)
//   right side  b_i = sum_k R_k c_ki            (eq. 9, the global step)
//   energy      E   = tr(U^T L U) - 2 tr(U^T b) + tr(V^T L V),
// where L = sum_t w (d_i - d_j)(d_i - d_j)^T. c_ki = sum over terms of cell k
// of +w e (i first) or -w e (i second). Stored by cell: one pass over a cell
// gives M_k and, once R_k is known, scatters R_k c_ki into b.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cstddef>
#include <limits>
#include <vector>

#include "deform/detail/cotangent_laplacian.hpp"

namespace deform::detail {

/// Which terms make up the energy (see ArapEnergy in deform/arap.hpp).
enum class CellModel {
  Spokes,         ///< cell i: the edges (i, j) of its one ring (Sorkine & Alexa 2007)
  SpokesAndRims,  ///< cell i: every edge of every simplex around i (Chao et al. 2010)
  Elements        ///< cell s: the edges of simplex s
};

/// Multiplicity of each simplex edge in the energy terms (L = m * cot Laplacian).
inline double cell_multiplicity(CellModel m, int nv) {
  return m == CellModel::Spokes ? 2.0 : m == CellModel::SpokesAndRims ? double(nv) : 1.0;
}

template <class Scalar, int Dim>
struct ArapOperator {
  int n = 0;        ///< vertices
  int n_cells = 0;  ///< rotation cells
  CsrPattern L;     ///< pattern of L (n by n, symmetric, full)
  std::vector<double> L_val;
  std::vector<int> cell_ptr, cell_vtx;  ///< CSR by cell: n_cells + 1, nnz
  std::vector<Scalar> cell_coef;        ///< nnz * Dim
  bool cells_are_rows = false;          ///< cell k is vertex k, with L's row pattern (Spokes, SpokesAndRims)
  double rest_energy = 0;               ///< tr(V^T L V)
};

/// First half of the operator of simplices S (ns by nv, flattened, indices
/// < n) with edge weights w (ns * simplex_edge_count(nv)): L's pattern and
/// values, all that the factorization needs.
template <class Scalar, int Dim>
void build_arap_laplacian(CellModel model, const int* S, std::size_t ns, int nv, const double* w, int n,
                          ArapOperator<Scalar, Dim>& op) {
  const int ne = simplex_edge_count(nv);
  op.n = n;
  op.L = simplex_adjacency(S, ns, nv, n);
  op.L_val.assign(op.L.idx.size(), 0.0);
  const double multiplicity = cell_multiplicity(model, nv);
  int slot[16];  // corner pairs of one simplex -> slots of L
  for (std::size_t s = 0; s < ns; ++s) {
    simplex_slots(op.L, S + s * nv, nv, slot);
    for (int e = 0; e < ne; ++e)
      if (w[s * ne + e] != 0)
        add_edge_laplacian(slot, nv, simplex_edge(nv, e)[0], simplex_edge(nv, e)[1], multiplicity * w[s * ne + e], op.L_val);
  }
}

/// Second half, after build_arap_laplacian: the cells and their
/// coefficients, and the rest energy. V: n by Dim rest positions, row-major.
template <class Scalar, int Dim>
void build_arap_cells(CellModel model, const int* S, std::size_t ns, int nv, const double* w, const double* V,
                      ArapOperator<Scalar, Dim>& op) {
  using Vec = Eigen::Matrix<double, Dim, 1>;
  const int ne = simplex_edge_count(nv);
  const int n = op.n;
  const bool vertex_cells = model != CellModel::Elements;
  op.n_cells = vertex_cells ? n : static_cast<int>(ns);
  op.cells_are_rows = vertex_cells;
  if (vertex_cells) {  // cell k touches only k's one ring: L's pattern is the operator's
    op.cell_ptr = op.L.ptr;
    op.cell_vtx = op.L.idx;
  } else {
    op.cell_ptr.resize(ns + 1);
    for (std::size_t s = 0; s <= ns; ++s) op.cell_ptr[s] = static_cast<int>(s) * nv;
    op.cell_vtx.assign(S, S + ns * static_cast<std::size_t>(nv));
  }
  std::vector<double> coef(op.cell_vtx.size() * Dim, 0.0);  // accumulated in double, stored in Scalar
  auto add = [&](int slot, const Vec& x) { Eigen::Map<Vec>(&coef[static_cast<std::size_t>(slot) * Dim]) += x; };
  int slot[16];
  for (std::size_t s = 0; s < ns; ++s) {
    const int* c = S + s * nv;
    if (vertex_cells) simplex_slots(op.L, c, nv, slot);
    for (int e = 0; e < ne; ++e) {
      const double we = w[s * ne + e];
      if (we == 0) continue;
      const int a = simplex_edge(nv, e)[0], b = simplex_edge(nv, e)[1];
      const Vec d = we * (Eigen::Map<const Vec>(V + c[a] * Dim) - Eigen::Map<const Vec>(V + c[b] * Dim));
      if (model == CellModel::Elements) {
        add(static_cast<int>(s) * nv + a, d), add(static_cast<int>(s) * nv + b, -d);
      } else if (model == CellModel::Spokes) {
        add(slot[a * nv + a], d), add(slot[a * nv + b], -d);  // cell i: term (i, j)
        add(slot[b * nv + b], -d), add(slot[b * nv + a], d);  // cell j: term (j, i), e = -d
      } else {
        for (int k = 0; k < nv; ++k) add(slot[k * nv + a], d), add(slot[k * nv + b], -d);
      }
    }
  }
  op.cell_coef.assign(coef.begin(), coef.end());

  op.rest_energy = 0;
  for (int i = 0; i < n; ++i) {
    Vec Lv = Vec::Zero();
    for (int s = op.L.ptr[i]; s < op.L.ptr[i + 1]; ++s) Lv += op.L_val[s] * Eigen::Map<const Vec>(V + op.L.idx[s] * Dim);
    op.rest_energy += Eigen::Map<const Vec>(V + i * Dim).dot(Lv);
  }
}

/// Row i's share of the quadratic term: u_i . (L U)_i (U: n by Dim, row-major).
/// LU, if given (n by Dim, row-major), receives (L U)_i.
template <class Scalar, int Dim>
double laplacian_row_quadratic(const ArapOperator<Scalar, Dim>& op, const Scalar* U, int i, double* LU = nullptr) {
  using Vec = Eigen::Matrix<Scalar, Dim, 1>;
  using VecD = Eigen::Matrix<double, Dim, 1>;
  VecD Lu = VecD::Zero();
  for (int s = op.L.ptr[i]; s < op.L.ptr[i + 1]; ++s)
    Lu += op.L_val[s] * Eigen::Map<const Vec>(U + op.L.idx[s] * Dim).template cast<double>();
  if (LU) Eigen::Map<VecD>(LU + static_cast<std::size_t>(i) * Dim) = Lu;
  return Eigen::Map<const Vec>(U + i * Dim).template cast<double>().dot(Lu);
}

/// Rows [lo, hi] of B that arap_local_step wrote (empty: lo > hi).
struct RowRange {
  int lo = std::numeric_limits<int>::max();
  int hi = -1;
};

/// Local step and right-hand side in one pass over cells [k0, k1), in chunks
/// whose coefficients are read from memory once and reused from cache:
///   M_k = sum_i u_i c_ki^T (eq. 5),  R_k = fit(M_k),  b_i += R_k c_ki (eq. 9),
/// the last added into B (n by Dim, column-major) at rows where free[i];
/// B null: energy only. U: n by Dim, row-major. LU, if given and the cells
/// are L's rows, receives L U there (n by Dim, row-major; the gradient's
/// first term). fit(M, R, count) fits a run
/// of rotations. Returns this range's share of E - rest_energy, that is
/// -2 sum_k <R_k, M_k> (= -2 u.b), plus u.(L U) of its rows when the cells
/// are L's rows (vertex cells; otherwise the caller adds that term).
template <class Scalar, int Dim, class Fit>
double arap_local_step(const ArapOperator<Scalar, Dim>& op, const Scalar* U, int k0, int k1,
                       Eigen::Matrix<Scalar, Dim, Dim>* M, Eigen::Matrix<Scalar, Dim, Dim>* R, Fit&& fit,
                       const unsigned char* free, double* B, RowRange& rows, double* LU = nullptr) {
  using Vec = Eigen::Matrix<Scalar, Dim, 1>;
  using Mat = Eigen::Matrix<Scalar, Dim, Dim>;
  constexpr int kChunk = 128;  // 128 cells' coefficients: a few KiB, stay in L1/L2 between the two loops
  const std::size_t n = static_cast<std::size_t>(op.n);
  double quadratic = 0, cross = 0;
  int lo = rows.lo, hi = rows.hi;
  for (int c0 = k0; c0 < k1; c0 += kChunk) {
    const int c1 = std::min(k1, c0 + kChunk);
    for (int k = c0; k < c1; ++k) {
      Mat m = Mat::Zero();
      for (int s = op.cell_ptr[k]; s < op.cell_ptr[k + 1]; ++s)
        m.noalias() += Eigen::Map<const Vec>(U + op.cell_vtx[s] * Dim) *
                       Eigen::Map<const Vec>(&op.cell_coef[s * Dim]).transpose();
      M[k] = m;
      if (op.cells_are_rows) quadratic += laplacian_row_quadratic(op, U, k, LU);
    }
    fit(M + c0, R + c0, static_cast<std::size_t>(c1 - c0));
    for (int k = c0; k < c1; ++k) {
      cross += R[k].template cast<double>().cwiseProduct(M[k].template cast<double>()).sum();
      if (!B) continue;
      for (int s = op.cell_ptr[k]; s < op.cell_ptr[k + 1]; ++s) {
        const int i = op.cell_vtx[s];
        if (!free[i]) continue;
        const Vec b = R[k] * Eigen::Map<const Vec>(&op.cell_coef[s * Dim]);
        for (int d = 0; d < Dim; ++d) B[i + d * n] += static_cast<double>(b[d]);
        lo = std::min(lo, i);
        hi = std::max(hi, i);
      }
    }
  }
  rows.lo = lo;
  rows.hi = hi;
  return quadratic - 2.0 * cross;
}

}  // namespace deform::detail
