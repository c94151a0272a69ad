// The ARAP "covariance operator": for every rotation cell k and vertex i a
// coefficient vector c_ki such that, with E = sum over terms t=(k,i,j,w,e)
// of w |(u_i - u_j) - R_k e|^2 (Sorkine & Alexa 2007, eq. 3; e = v_i - v_j):
//   covariance  M_k = sum_i u_i c_ki^T          (eq. 5, the local step)
//   right side  b_i = sum_k R_k c_ki            (eq. 9, the global step)
//   energy      E   = tr(U^T L U) - 2 tr(U^T b) + tr(V^T L V),
// where L = sum_t w (d_i - d_j)(d_i - d_j)^T. c_ki = sum over terms of cell k
// of +w e (i first) or -w e (i second). Stored by cell: one pass over a cell
// gives M_k and, once R_k is known, scatters R_k c_ki into b.
// Each term adds +w e and -w e, so sum_i c_ki = 0, and the rows of L sum to
// 0: relative to an anchor vertex a of cell k,
//   M_k = sum_{i != a} (u_i - u_a) c_ki^T,  b_a -= sum_{i != a} R_k c_ki,
//   (L U)_k = sum_{i != k} L_ki (u_i - u_k)   (vertex cells, a = k),
// so the anchor's entry is not stored (a seventh of a triangle mesh's
// entries) and M_k's rounding does not grow with the distance to the origin.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cstddef>
#include <limits>
#include <numeric>
#include <type_traits>
#include <vector>

#include "deform/detail/sparse/cotangent_laplacian.hpp"
#include "deform/detail/rotation/simd.hpp"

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

/// The cells are stored in blocks of kLanes, one cell per SIMD lane, so that
/// the local step runs across cells: entry j of every cell of block b sits
/// at slot block_ptr[b] + j; a block has as many slots as its longest cell
/// (anchor entries left out), and the shorter cells are padded with
/// coefficient-0 entries.
template <class Scalar, int Dim>
struct ArapOperator {
  static constexpr int kLanes = 8;
  int n = 0;        ///< vertices
  int n_cells = 0;  ///< rotation cells
  int n_blocks = 0;  ///< ceil(n_cells / kLanes)
  CsrPattern L;     ///< pattern of L (n by n, symmetric, full)
  std::vector<double> L_val;
  std::vector<int> block_ptr;      ///< n_blocks + 1: each block's first slot
  std::vector<int> lane_vtx;       ///< slots by kLanes: vertex i != anchor of entry (k, i); padding: cell k's anchor
  std::vector<Scalar> lane_coef;   ///< slots by Dim by kLanes: c_ki; padding 0
  std::vector<double> lane_L;      ///< slots by kLanes: L(k, i) when cells_are_rows (else empty); padding 0
  std::vector<int> anchor;         ///< n_blocks * kLanes: cell k's anchor (vertex k for vertex cells; padding 0)
  bool cells_are_rows = false;     ///< cell k is vertex k, with L's row pattern (Spokes, SpokesAndRims)
  double rest_energy = 0;          ///< tr(V^T L V)

  /// First cell of part p of `parts` (block-aligned; p = parts gives n_cells).
  int cell_split(long p, long parts) const {
    return static_cast<int>(std::min<long>(n_cells, kLanes * (n_blocks * p / parts)));
  }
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

/// Lays out the cells given by CSR (cell k: entries cell_ptr[k] ..
/// cell_ptr[k + 1] of cell_vtx) and their anchors in op's blocks of kLanes
/// (see ArapOperator), leaving out each cell's anchor entry: lane_vtx,
/// lane_L, and lane_coef zeroed for the caller to fill. Returns, per cell,
/// the CSR index of its anchor entry (see lane_entry).
template <class Scalar, int Dim>
std::vector<int> lay_out_cells(const std::vector<int>& cell_ptr, const std::vector<int>& cell_vtx,
                               const std::vector<int>& anchor, ArapOperator<Scalar, Dim>& op) {
  constexpr int W = ArapOperator<Scalar, Dim>::kLanes;
  op.n_blocks = (op.n_cells + W - 1) / W;
  op.anchor.assign(static_cast<std::size_t>(op.n_blocks) * W, 0);
  std::copy(anchor.begin(), anchor.end(), op.anchor.begin());
  std::vector<int> anchor_entry(static_cast<std::size_t>(op.n_cells));
  op.block_ptr.assign(static_cast<std::size_t>(op.n_blocks) + 1, 0);
  for (int b = 0; b < op.n_blocks; ++b) {
    int longest = 0;
    for (int k = b * W; k < std::min(op.n_cells, (b + 1) * W); ++k) {
      anchor_entry[k] = static_cast<int>(std::find(cell_vtx.begin() + cell_ptr[k], cell_vtx.begin() + cell_ptr[k + 1], anchor[k]) -
                                         cell_vtx.begin());
      longest = std::max(longest, cell_ptr[k + 1] - cell_ptr[k] - (anchor_entry[k] < cell_ptr[k + 1] ? 1 : 0));
    }
    op.block_ptr[b + 1] = op.block_ptr[b] + longest;
  }
  const std::size_t slots = static_cast<std::size_t>(op.block_ptr[op.n_blocks]);
  op.lane_vtx.assign(slots * W, 0);
  op.lane_coef.assign(slots * Dim * W, Scalar(0));
  op.lane_L.assign(op.cells_are_rows ? slots * W : 0, 0.0);
  for (int k = 0; k < op.n_cells; ++k) {
    const int b = k / W, l = k % W;
    int j = 0;
    for (int s = cell_ptr[k]; s < cell_ptr[k + 1]; ++s) {
      if (s == anchor_entry[k]) continue;
      const std::size_t slot = static_cast<std::size_t>(op.block_ptr[b] + j++);
      op.lane_vtx[slot * W + l] = cell_vtx[s];
      if (op.cells_are_rows) op.lane_L[slot * W + l] = op.L_val[s];
    }
    for (; j < op.block_ptr[b + 1] - op.block_ptr[b]; ++j)  // padding: the anchor, so that no other row is touched
      op.lane_vtx[static_cast<std::size_t>(op.block_ptr[b] + j) * W + l] = anchor[k];
  }
  return anchor_entry;
}

/// Where CSR entry s of cell k (not its anchor entry) sits in lane_coef:
/// component d is at the result + d * kLanes.
template <class Scalar, int Dim>
std::size_t lane_entry(const ArapOperator<Scalar, Dim>& op, const std::vector<int>& cell_ptr,
                       const std::vector<int>& anchor_entry, int k, int s) {
  constexpr int W = ArapOperator<Scalar, Dim>::kLanes;
  const int j = s - cell_ptr[k] - (s > anchor_entry[k] ? 1 : 0);
  return static_cast<std::size_t>(op.block_ptr[k / W] + j) * Dim * W + static_cast<std::size_t>(k % W);
}

/// Second half, after build_arap_laplacian: the cells and their
/// coefficients, and the rest energy. V: n by Dim rest positions, row-major.
template <class Scalar, int Dim>
void build_arap_cells(CellModel model, const int* S, std::size_t ns, int nv, const double* w, const double* V,
                      ArapOperator<Scalar, Dim>& op) {
  using Vec = Eigen::Matrix<double, Dim, 1>;
  constexpr int W = ArapOperator<Scalar, Dim>::kLanes;
  const int ne = simplex_edge_count(nv);
  const int n = op.n;
  const bool vertex_cells = model != CellModel::Elements;
  op.n_cells = vertex_cells ? n : static_cast<int>(ns);
  op.cells_are_rows = vertex_cells;
  // The cells by CSR (cell k: entries cell_ptr[k] .. cell_ptr[k + 1]).
  // Vertex cells: cell k touches only k's one ring, so L's pattern is the operator's.
  std::vector<int> element_ptr, element_vtx, anchor(static_cast<std::size_t>(op.n_cells));
  if (!vertex_cells) {
    element_ptr.resize(ns + 1);
    for (std::size_t s = 0; s <= ns; ++s) element_ptr[s] = static_cast<int>(s) * nv;
    element_vtx.assign(S, S + ns * static_cast<std::size_t>(nv));
    for (std::size_t s = 0; s < ns; ++s) anchor[s] = S[s * nv];
  } else {
    std::iota(anchor.begin(), anchor.end(), 0);
  }
  const std::vector<int>& cell_ptr = vertex_cells ? op.L.ptr : element_ptr;
  const std::vector<int>& cell_vtx = vertex_cells ? op.L.idx : element_vtx;
  const std::vector<int> anchor_entry = lay_out_cells(cell_ptr, cell_vtx, anchor, op);
  // Coefficients accumulated in double: in place, or for float Scalar in a
  // double copy of lane_coef rounded once at the end.
  std::vector<double> wide(std::is_same_v<Scalar, double> ? 0 : op.lane_coef.size(), 0.0);
  double* coef = nullptr;
  if constexpr (std::is_same_v<Scalar, double>)
    coef = op.lane_coef.data();
  else
    coef = wide.data();
  auto add = [&](int k, int s, const Vec& x) {  // entry s of cell k; the anchor's is implied
    if (s == anchor_entry[k]) return;
    double* c = coef + lane_entry(op, cell_ptr, anchor_entry, k, s);
    for (int d = 0; d < Dim; ++d) c[d * W] += x(d);
  };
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
        const int k = static_cast<int>(s);
        add(k, k * nv + a, d), add(k, k * nv + b, -d);
      } else if (model == CellModel::Spokes) {
        add(c[a], slot[a * nv + a], d), add(c[a], slot[a * nv + b], -d);  // cell i: term (i, j)
        add(c[b], slot[b * nv + b], -d), add(c[b], slot[b * nv + a], d);  // cell j: term (j, i), e = -d
      } else {
        for (int k = 0; k < nv; ++k) add(c[k], slot[k * nv + a], d), add(c[k], slot[k * nv + b], -d);
      }
    }
  }
  if constexpr (!std::is_same_v<Scalar, double>)
    for (std::size_t t = 0; t < wide.size(); ++t) op.lane_coef[t] = static_cast<Scalar>(wide[t]);

  // tr(V^T L V) about V's first row, as laplacian_row_quadratic does.
  op.rest_energy = 0;
  for (int i = 0; i < n; ++i) {
    const Vec vi = Eigen::Map<const Vec>(V + i * Dim);
    Vec Lv = Vec::Zero();
    for (int s = op.L.ptr[i]; s < op.L.ptr[i + 1]; ++s)
      if (op.L.idx[s] != i) Lv += op.L_val[s] * (Eigen::Map<const Vec>(V + op.L.idx[s] * Dim) - vi);
    op.rest_energy += (vi - Eigen::Map<const Vec>(V)).dot(Lv);
  }
}

/// Row i's share of the quadratic term tr(U^T L U): (u_i - o).(L U)_i with
/// (L U)_i = sum_j L_ij (u_j - u_i). The rows of L sum to 0, so over all rows
/// both are exact rewrites of u_i.(L U)_i, and their rounding does not grow
/// with U's distance from the origin (o: Dim coordinates near U). U: n by
/// Dim, row-major. LU, if given (n by Dim, row-major), receives (L U)_i.
template <class Scalar, int Dim>
double laplacian_row_quadratic(const ArapOperator<Scalar, Dim>& op, const Scalar* U, int i, const double* origin,
                               double* LU = nullptr) {
  using Vec = Eigen::Matrix<Scalar, Dim, 1>;
  using VecD = Eigen::Matrix<double, Dim, 1>;
  const VecD ui = Eigen::Map<const Vec>(U + i * Dim).template cast<double>();
  VecD Lu = VecD::Zero();
  for (int s = op.L.ptr[i]; s < op.L.ptr[i + 1]; ++s)
    if (op.L.idx[s] != i) Lu += op.L_val[s] * (Eigen::Map<const Vec>(U + op.L.idx[s] * Dim).template cast<double>() - ui);
  if (LU) Eigen::Map<VecD>(LU + static_cast<std::size_t>(i) * Dim) = Lu;
  return (ui - Eigen::Map<const VecD>(origin)).dot(Lu);
}

/// Each cell's last rotation, where its next warm-started fit begins (Dim 3:
/// a unit quaternion in single precision, 16 bytes read and written an
/// iteration instead of a 72-byte matrix; see closest_rotations_warm3_quat.
/// Dim 2: the rotation).
template <class Scalar, int Dim>
struct WarmRotations {
  using Mat = Eigen::Matrix<Scalar, Dim, Dim>;
  std::vector<float> q;                               // Dim 3: cells by 4 (w, x, y, z)
  std::vector<Mat, Eigen::aligned_allocator<Mat>> R;  // Dim 2: cells

  /// All identities (allocates only when the count changes).
  void reset(std::size_t cells) {
    if constexpr (Dim == 3) {
      q.resize(4 * cells);
      for (std::size_t k = 0; k < cells; ++k) q[4 * k] = 1, q[4 * k + 1] = q[4 * k + 2] = q[4 * k + 3] = 0;
    } else {
      R.assign(cells, Mat::Identity());
    }
  }
  /// Rotations of cells [first, first + count) from their covariances M
  /// into out, warm-started (certified, see closest_rotations_warm); the
  /// state moves on to them.
  void fit(const Mat* M, Mat* out, std::size_t first, std::size_t count) {
    if constexpr (Dim == 3) {
      closest_rotations_warm3_quat<Scalar>(M, q.data() + 4 * first, out, count);
    } else {
      // 2D: the closed form is exact, so there is nothing to warm-start
      for (std::size_t k = 0; k < count; ++k)
        out[k] = R[first + k] = rotation_closed2(M[k].template cast<double>()).template cast<Scalar>();
    }
  }
};

/// A range of rows [lo, hi] (empty: lo > hi).
struct RowRange {
  int lo = std::numeric_limits<int>::max();
  int hi = -1;
  void add(int i) { lo = std::min(lo, i), hi = std::max(hi, i); }
  bool contains(int i) const { return i >= lo && i <= hi; }
};

/// Where arap_local_step adds the right-hand side: rows in `shared` (those
/// another thread's cells also touch) into `shared_B`, noting them in
/// `written`; the rest straight into B.
struct RhsTarget {
  double* B = nullptr;
  double* shared_B = nullptr;
  RowRange shared;
  RowRange written;
};

/// Rows that the cells [k0, k1) touch (k0 block-aligned, as cell_split gives).
template <class Scalar, int Dim>
RowRange cell_rows(const ArapOperator<Scalar, Dim>& op, int k0, int k1) {
  constexpr int W = ArapOperator<Scalar, Dim>::kLanes;
  RowRange r;
  for (int k = k0; k < k1; ++k) {
    r.add(op.anchor[k]);
    for (int s = op.block_ptr[k / W]; s < op.block_ptr[k / W + 1]; ++s) r.add(op.lane_vtx[static_cast<std::size_t>(s) * W + k % W]);
  }
  return r;
}

/// Local step and right-hand side in one pass over cells [k0, k1) (k0
/// block-aligned), a block of kLanes cells at a time across SIMD lanes, in
/// chunks whose coefficients are read from memory once and reused from cache:
///   M_k = sum_i u_i c_ki^T (eq. 5),  R_k = fit(M_k),  b_i += R_k c_ki (eq. 9),
/// the last added into out (n by Dim, row-major) at rows where free[i];
/// out.B null: energy only. U: n by Dim, row-major. With `rows` (vertex
/// cells only), u.(L U) of the cells' rows is added to the result, and LU,
/// if given, receives L U there (n by Dim, row-major; the gradient's first
/// term). fit(M, R, first, count) fits the rotations of cells [first,
/// first + count), M and R holding those cells only. origin: Dim
/// coordinates near U, where the quadratic term is taken from (see
/// laplacian_row_quadratic). Returns this range's
/// share of E - rest_energy less the quadratic term u.(L U) (unless `rows`),
/// that is -2 sum_k <R_k, M_k> (= -2 u.b).
template <class Scalar, int Dim, class Fit>
double arap_local_step(const ArapOperator<Scalar, Dim>& op, const Scalar* U, int k0, int k1,
                       Fit&& fit, const unsigned char* free, RhsTarget& out, bool rows, const double* origin,
                       double* LU = nullptr) {
  constexpr int W = ArapOperator<Scalar, Dim>::kLanes;
  constexpr int kChunk = 16 * W;  // 128 cells' coefficients: a few KiB, stay in L1/L2 between the two loops
  // The chunk's covariances and rotations: needed only until its right-hand
  // side is added, so they never go out to memory (at 100k cells an array
  // of either is 7 MB written and read back each iteration).
  Eigen::Matrix<Scalar, Dim, Dim> M[kChunk], R[kChunk];
  double quadratic = 0, cross = 0;
  double* const B = out.B;
  RowRange written = out.written;
  auto add_row = [&](int i, const Scalar (&v)[Dim][W], int l, Scalar sign) {
    if (!free[i]) return;
    double* to = B;
    if (out.shared.contains(i)) to = out.shared_B, written.add(i);
    for (int d = 0; d < Dim; ++d) to[static_cast<std::size_t>(i) * Dim + d] += static_cast<double>(sign * v[d][l]);
  };
  // M of the block's cells (and, with rows_too, L U over the same entries),
  // lane by lane in local arrays the compiler keeps in vector registers:
  // H lanes (32 bytes of Scalar) at a time, so that the accumulators, the
  // anchor and the differences fit the 16 / 32 vector registers at the
  // usual 256-bit width (a whole block of double spills).
  auto covariances = [&](auto rows_too, int c0, int b, int lanes) {
    constexpr int H = std::min(W, static_cast<int>(32 / sizeof(Scalar)));
    for (int h0 = 0; h0 < lanes; h0 += H) {
      const int* anchor = &op.anchor[static_cast<std::size_t>(b) * W + h0];
      Scalar ua[Dim][H];
      for (int a = 0; a < Dim; ++a)
        for (int l = 0; l < H; ++l) ua[a][l] = U[anchor[l] * Dim + a];
      Scalar m[Dim * Dim][H] = {};
      double lu[Dim][H] = {};
      for (int s = op.block_ptr[b]; s < op.block_ptr[b + 1]; ++s) {
        const int* vtx = &op.lane_vtx[static_cast<std::size_t>(s) * W + h0];
        const Scalar* c = &op.lane_coef[static_cast<std::size_t>(s) * Dim * W + h0];
        Scalar du[Dim][H];
        for (int a = 0; a < Dim; ++a)
          for (int l = 0; l < H; ++l) du[a][l] = U[vtx[l] * Dim + a] - ua[a][l];
        for (int e = 0; e < Dim; ++e)
          for (int a = 0; a < Dim; ++a)
            for (int l = 0; l < H; ++l) m[a + e * Dim][l] += du[a][l] * c[e * W + l];
        if constexpr (decltype(rows_too)::value) {
          const double* w = &op.lane_L[static_cast<std::size_t>(s) * W + h0];
          for (int a = 0; a < Dim; ++a)
            for (int l = 0; l < H; ++l) lu[a][l] += w[l] * static_cast<double>(du[a][l]);
        }
      }
      for (int l = 0; l < std::min(H, lanes - h0); ++l) {
        const int k = b * W + h0 + l;
        for (int e = 0; e < Dim * Dim; ++e) M[k - c0](e) = m[e][l];
        if constexpr (decltype(rows_too)::value) {
          for (int a = 0; a < Dim; ++a) {
            if (LU) LU[static_cast<std::size_t>(k) * Dim + a] = lu[a][l];
            quadratic += (static_cast<double>(ua[a][l]) - origin[a]) * lu[a][l];
          }
        }
      }
    }
  };
  // b_i += R_k c_ki for the block's cells, the products across lanes; their
  // sum leaves the anchor's row.
  auto scatter = [&](int c0, int b, int lanes) {
    Scalar r[Dim * Dim][W] = {};
    for (int l = 0; l < lanes; ++l)
      for (int e = 0; e < Dim * Dim; ++e) r[e][l] = R[b * W + l - c0](e);
    Scalar total[Dim][W] = {};
    for (int s = op.block_ptr[b]; s < op.block_ptr[b + 1]; ++s) {
      const int* vtx = &op.lane_vtx[static_cast<std::size_t>(s) * W];
      const Scalar* c = &op.lane_coef[static_cast<std::size_t>(s) * Dim * W];
      Scalar rc[Dim][W] = {};
      for (int e = 0; e < Dim; ++e)
        for (int d = 0; d < Dim; ++d)
          for (int l = 0; l < W; ++l) rc[d][l] += r[d + e * Dim][l] * c[e * W + l];
      for (int d = 0; d < Dim; ++d)
        for (int l = 0; l < W; ++l) total[d][l] += rc[d][l];
      for (int l = 0; l < lanes; ++l) add_row(vtx[l], rc, l, Scalar(1));
    }
    for (int l = 0; l < lanes; ++l) add_row(op.anchor[static_cast<std::size_t>(b) * W + l], total, l, Scalar(-1));
  };
  const bool with_rows = rows && op.cells_are_rows;
  for (int c0 = k0; c0 < k1; c0 += kChunk) {
    const int c1 = std::min(k1, c0 + kChunk);
    for (int b = c0 / W; b * W < c1; ++b) {
      const int lanes = std::min(W, c1 - b * W);
      if (with_rows)
        covariances(std::true_type{}, c0, b, lanes);
      else
        covariances(std::false_type{}, c0, b, lanes);
    }
    fit(M, R, static_cast<std::size_t>(c0), static_cast<std::size_t>(c1 - c0));
    for (int k = 0; k < c1 - c0; ++k) cross += R[k].template cast<double>().cwiseProduct(M[k].template cast<double>()).sum();
    if (!B) continue;
    for (int b = c0 / W; b * W < c1; ++b) scatter(c0, b, std::min(W, c1 - b * W));
  }
  out.written = written;
  return quadratic - 2.0 * cross;
}

}  // namespace deform::detail
