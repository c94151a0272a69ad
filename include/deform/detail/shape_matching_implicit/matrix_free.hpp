// The implicit shape-matching system A = M / dt^2 + sum_c k_c (W_c - w_c
// w_c^T / W_c) (Bouaziz et al. 2014, Eq. 10 with the cluster centroids
// eliminated) applied without assembling it. Row i of the cluster part is
// w_i sum_{c contains i} k_c (x_i - xcm_c), with xcm_c the weighted centroid
// of cluster c, so a product costs two passes over the clusters: centroids,
// then their stiffness-weighted sums per particle. On a lattice whose
// clusters are the cubic regions of the cells (compute_lattice), both passes
// are region sums (detail/shape_matching/lattice.hpp): the cost per particle
// does not depend on the cluster size, and nothing of size #P x cluster size
// is stored.
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <vector>

#include "deform/detail/common/parallel.hpp"
#include "deform/detail/shape_matching/lattice.hpp"

namespace deform::detail {

/// Clusters as index lists: members of cluster c are member[offset[c] ..
/// offset[c + 1]); the incidences of particle i are pinc[pinc_offset[i] ..
/// pinc_offset[i + 1]), each an index into member whose cluster is
/// inc_cluster[that index].
struct ClusterLists {
  int clusters = 0;
  const int* offset = nullptr;
  const int* member = nullptr;
  const int* pinc_offset = nullptr;
  const int* pinc = nullptr;
  const int* inc_cluster = nullptr;
};

template <int Dim>
class MatrixFreeSystem {
 public:
  /// n particles with cluster weights w (#P, the mass share per cluster) and
  /// masses (#P); k(c): stiffness of cluster c; pinned (#P): fixed rows.
  /// lattice: when enabled, cluster c is the region of particle c's cell and
  /// products use region sums; otherwise (or null) the lists.
  template <class Scalar, class Stiffness>
  void build(int n, const ClusterLists& lists, const Scalar* w, const Scalar* mass, Stiffness&& k, const char* pinned,
             double inv_h2, const LatticeSums<Scalar, Dim>* lattice, int threads) {
    n_ = n;
    lists_ = lists;
    threads_ = threads;
    w_.resize(static_cast<std::size_t>(n));
    for (int i = 0; i < n; ++i) w_[i] = double(w[i]);
    k_over_W_.resize(static_cast<std::size_t>(lists.clusters));
    for (int c = 0; c < lists.clusters; ++c) {
      double W = 0;  // in double like the direct assembly, so that each row sums to 0
      for (int j = lists.offset[c]; j < lists.offset[c + 1]; ++j) W += w_[lists.member[j]];
      k_over_W_[c] = k(c) / W;
    }
    pinned_.assign(pinned, pinned + n);
    self_.resize(static_cast<std::size_t>(n));
    diag_.resize(static_cast<std::size_t>(n));
    for (int i = 0; i < n; ++i) {
      double ksum = 0, kw = 0;
      for (int s = lists.pinc_offset[i]; s < lists.pinc_offset[i + 1]; ++s) {
        const int c = lists.inc_cluster[lists.pinc[s]];
        ksum += k(c);
        kw += k_over_W_[c];
      }
      self_[i] = inv_h2 * double(mass[i]) + w_[i] * ksum;
      diag_[i] = pinned_[i] ? 1.0 : self_[i] - w_[i] * w_[i] * kw;
    }
    use_lattice_ = lattice != nullptr && lattice->enabled() && lists.clusters == n;
    centroid_.assign(use_lattice_ ? 0 : static_cast<std::size_t>(lists.clusters) * Dim, 0.0);  // the lists' products only
    if (use_lattice_) grid_.mirror(*lattice, Dim);
  }

  int size() const noexcept { return n_; }
  /// Threads of the products (as ShapeMatchingOptions::threads resolved).
  int threads() const noexcept { return threads_; }
  void set_threads(int threads) noexcept { threads_ = threads; }
  /// The diagonal of A (1 on pinned rows): the Jacobi preconditioner.
  const double* diagonal() const noexcept { return diag_.data(); }
  const char* fixed() const noexcept { return pinned_.data(); }

  /// y = A x on the free rows, 0 on the pinned ones (x's pinned rows are the
  /// fixed values, whose coupling enters the free rows). x, y: #P by Dim,
  /// column-major.
  void apply(const double* x, double* y) {
    constexpr int Cols = Dim;  // A acts on each coordinate alike
    const int n = n_;
    if (use_lattice_) {
      // each particle owns its cell, so the gathers and scatters split freely
      double* g = grid_.input(Cols);
      parallel_for(n, threads_, [&](int i) {
        for (int d = 0; d < Cols; ++d) g[std::size_t(grid_.cell(i)) * Cols + d] = w_[i] * x[std::size_t(d) * n + i];
      });
      const double* S = grid_.sum(Cols, threads_);  // sum_j w_j x_j over each region
      g = grid_.input(Cols);                         // another buffer than S: k_c xcm_c straight into it
      parallel_for(n, threads_, [&](int c) {
        const std::size_t cell = std::size_t(grid_.cell(c)) * Cols;
        for (int d = 0; d < Cols; ++d) g[cell + d] = k_over_W_[c] * S[cell + d];
      });
      const double* T = grid_.sum(Cols, threads_);  // sum_c k_c xcm_c over the regions holding each cell
      parallel_for(n, threads_, [&](int i) {
        for (int d = 0; d < Cols; ++d)
          y[std::size_t(d) * n + i] =
              pinned_[i] ? 0.0 : self_[i] * x[std::size_t(d) * n + i] - w_[i] * T[std::size_t(grid_.cell(i)) * Cols + d];
      });
      return;
    }
    parallel_for(lists_.clusters, threads_, [&](int c) {
      double s[Cols] = {};
      for (int j = lists_.offset[c]; j < lists_.offset[c + 1]; ++j) {
        const int m = lists_.member[j];
        for (int d = 0; d < Cols; ++d) s[d] += w_[m] * x[std::size_t(d) * n + m];
      }
      for (int d = 0; d < Cols; ++d) centroid_[std::size_t(c) * Cols + d] = k_over_W_[c] * s[d];
    });
    parallel_for(n, threads_, [&](int i) {
      double t[Cols] = {};
      for (int s = lists_.pinc_offset[i]; s < lists_.pinc_offset[i + 1]; ++s) {
        const int c = lists_.inc_cluster[lists_.pinc[s]];
        for (int d = 0; d < Cols; ++d) t[d] += centroid_[std::size_t(c) * Cols + d];
      }
      for (int d = 0; d < Cols; ++d)
        y[std::size_t(d) * n + i] = pinned_[i] ? 0.0 : self_[i] * x[std::size_t(d) * n + i] - w_[i] * t[d];
    });
  }

  /// Bytes held (the region-sum grid included).
  std::size_t memory_bytes() const noexcept {
    return sizeof(double) * (w_.size() + k_over_W_.size() + self_.size() + diag_.size() + centroid_.size()) +
           pinned_.size() + (use_lattice_ ? grid_.memory_bytes() : 0);
  }

 private:
  int n_ = 0, threads_ = 1;
  bool use_lattice_ = false;
  ClusterLists lists_;
  std::vector<double> w_, k_over_W_;
  std::vector<double> self_;      // m_i / dt^2 + w_i sum_c k_c: the coefficient of x_i in row i
  std::vector<double> diag_;      // A_ii
  std::vector<double> centroid_;  // k_c xcm_c per cluster, #C by Dim row-major
  std::vector<char> pinned_;
  LatticeSums<double, Dim> grid_;
};

}  // namespace deform::detail
