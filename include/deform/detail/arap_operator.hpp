// The ARAP "covariance operator": for every rotation cell k and vertex i a
// coefficient vector c_ki such that, with E = sum over terms t=(k,i,j,w,e)
// of w |(u_i - u_j) - R_k e|^2 (Sorkine & Alexa 2007, eq. 3; e = v_i - v_j):
//   covariance  M_k = sum_i u_i c_ki^T          (eq. 5, the local step)
//   right side  b_i = sum_k R_k c_ki            (eq. 9, the global step)
//   energy      E   = tr(U^T L U) - 2 tr(U^T b) + tr(V^T L V),
// where L = sum_t w (d_i - d_j)(d_i - d_j)^T. c_ki = sum over terms of cell k
// of +w e (i first) or -w e (i second). Stored twice, by cell and by vertex,
// so both loops run race-free in parallel over tight arrays.
#pragma once

#include <Eigen/Core>
#include <cstddef>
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
  std::vector<int> vtx_ptr, vtx_cell;   ///< CSR by vertex: n + 1, nnz
  std::vector<Scalar> vtx_coef;         ///< nnz * Dim
  double rest_energy = 0;               ///< tr(V^T L V)
};

/// Builds the operator of simplices S (ns by nv, flattened, indices < n) with
/// edge weights w (ns * simplex_edge_count(nv)) and rest positions V (n by
/// Dim, row-major, double).
template <class Scalar, int Dim>
void build_arap_operator(CellModel model, const int* S, std::size_t ns, int nv, const double* w, const double* V,
                         int n, ArapOperator<Scalar, Dim>& op) {
  using Vec = Eigen::Matrix<double, Dim, 1>;
  const int ne = simplex_edge_count(nv);
  op.n = n;
  op.L = simplex_adjacency(S, ns, nv, n);
  op.L_val.assign(op.L.idx.size(), 0.0);
  add_simplex_laplacian(op.L, S, ns, nv, w, cell_multiplicity(model, nv), op.L_val);

  std::vector<double> coef;  // accumulated in double, stored in Scalar
  if (model == CellModel::Elements) {
    op.n_cells = static_cast<int>(ns);
    op.cell_ptr.resize(ns + 1);
    for (std::size_t s = 0; s <= ns; ++s) op.cell_ptr[s] = static_cast<int>(s) * nv;
    op.cell_vtx.assign(S, S + ns * static_cast<std::size_t>(nv));
    coef.assign(op.cell_vtx.size() * Dim, 0.0);
    for (std::size_t s = 0; s < ns; ++s)
      for (int e = 0; e < ne; ++e) {
        const int a = simplex_edge(nv, e)[0], b = simplex_edge(nv, e)[1];
        const double we = w[s * ne + e];
        const Vec d = Eigen::Map<const Vec>(V + S[s * nv + a] * Dim) - Eigen::Map<const Vec>(V + S[s * nv + b] * Dim);
        Eigen::Map<Vec>(&coef[(s * nv + a) * Dim]) += we * d;
        Eigen::Map<Vec>(&coef[(s * nv + b) * Dim]) -= we * d;
      }
  } else {
    // Cell k touches only k's one ring: L's pattern is the operator's.
    op.n_cells = n;
    op.cell_ptr = op.L.ptr;
    op.cell_vtx = op.L.idx;
    coef.assign(op.cell_vtx.size() * Dim, 0.0);
    auto add = [&](int k, int i, const Vec& x) { Eigen::Map<Vec>(&coef[op.L.find(k, i) * Dim]) += x; };
    for (std::size_t s = 0; s < ns; ++s) {
      const int* c = S + s * nv;
      for (int e = 0; e < ne; ++e) {
        const double we = w[s * ne + e];
        if (we == 0) continue;
        const int i = c[simplex_edge(nv, e)[0]], j = c[simplex_edge(nv, e)[1]];
        const Vec d = we * (Eigen::Map<const Vec>(V + i * Dim) - Eigen::Map<const Vec>(V + j * Dim));
        if (model == CellModel::Spokes) {
          add(i, i, d), add(i, j, -d);  // cell i: term (i, j)
          add(j, j, -d), add(j, i, d);  // cell j: term (j, i), e = -d
        } else {
          for (int k = 0; k < nv; ++k) add(c[k], i, d), add(c[k], j, -d);
        }
      }
    }
  }
  op.cell_coef.assign(coef.begin(), coef.end());

  // Transpose by counting.
  const std::size_t nnz = op.cell_vtx.size();
  op.vtx_ptr.assign(static_cast<std::size_t>(n) + 1, 0);
  for (std::size_t s = 0; s < nnz; ++s) ++op.vtx_ptr[op.cell_vtx[s] + 1];
  for (int i = 0; i < n; ++i) op.vtx_ptr[i + 1] += op.vtx_ptr[i];
  std::vector<int> fill(op.vtx_ptr.begin(), op.vtx_ptr.end() - 1);
  op.vtx_cell.resize(nnz);
  op.vtx_coef.resize(nnz * Dim);
  for (int k = 0; k < op.n_cells; ++k)
    for (int s = op.cell_ptr[k]; s < op.cell_ptr[k + 1]; ++s) {
      const int t = fill[op.cell_vtx[s]]++;
      op.vtx_cell[t] = k;
      for (int d = 0; d < Dim; ++d) op.vtx_coef[t * Dim + d] = op.cell_coef[s * Dim + d];
    }

  op.rest_energy = 0;
  for (int i = 0; i < n; ++i) {
    Vec Lv = Vec::Zero();
    for (int s = op.L.ptr[i]; s < op.L.ptr[i + 1]; ++s) Lv += op.L_val[s] * Eigen::Map<const Vec>(V + op.L.idx[s] * Dim);
    op.rest_energy += Eigen::Map<const Vec>(V + i * Dim).dot(Lv);
  }
}

/// Local step for cells [k0, k1): M_k = sum_i u_i c_ki^T (U: n by Dim, row-major).
template <class Scalar, int Dim>
void arap_covariances(const ArapOperator<Scalar, Dim>& op, const Scalar* U, int k0, int k1,
                      Eigen::Matrix<Scalar, Dim, Dim>* M) {
  using Vec = Eigen::Matrix<Scalar, Dim, 1>;
  for (int k = k0; k < k1; ++k) {
    Eigen::Matrix<Scalar, Dim, Dim> m = Eigen::Matrix<Scalar, Dim, Dim>::Zero();
    for (int s = op.cell_ptr[k]; s < op.cell_ptr[k + 1]; ++s)
      m.noalias() += Eigen::Map<const Vec>(U + op.cell_vtx[s] * Dim) *
                     Eigen::Map<const Vec>(&op.cell_coef[s * Dim]).transpose();
    M[k] = m;
  }
}

/// Right-hand side and energy for vertices [i0, i1): b_i = sum_k R_k c_ki is
/// written, plus bfix (n by Dim, column-major), into B (column-major) at rows
/// where free[i]; returns sum_i u_i.(L U)_i - 2 u_i.b_i (add rest_energy).
template <class Scalar, int Dim>
double arap_rhs_energy(const ArapOperator<Scalar, Dim>& op, const Scalar* U, const Eigen::Matrix<Scalar, Dim, Dim>* R,
                       const unsigned char* free, const double* bfix, int i0, int i1, double* B) {
  using Vec = Eigen::Matrix<Scalar, Dim, 1>;
  using VecD = Eigen::Matrix<double, Dim, 1>;
  const std::size_t n = static_cast<std::size_t>(op.n);
  double energy = 0;
  for (int i = i0; i < i1; ++i) {
    Vec b = Vec::Zero();
    for (int s = op.vtx_ptr[i]; s < op.vtx_ptr[i + 1]; ++s)
      b.noalias() += R[op.vtx_cell[s]] * Eigen::Map<const Vec>(&op.vtx_coef[s * Dim]);
    VecD Lu = VecD::Zero();
    for (int s = op.L.ptr[i]; s < op.L.ptr[i + 1]; ++s)
      Lu += op.L_val[s] * Eigen::Map<const Vec>(U + op.L.idx[s] * Dim).template cast<double>();
    const VecD u = Eigen::Map<const Vec>(U + i * Dim).template cast<double>();
    const VecD bd = b.template cast<double>();
    energy += u.dot(Lu - 2.0 * bd);
    if (free[i])
      for (int d = 0; d < Dim; ++d) B[i + d * n] = bd[d] + bfix[i + d * n];
  }
  return energy;
}

}  // namespace deform::detail
