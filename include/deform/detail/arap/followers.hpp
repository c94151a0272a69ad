// Components without a handle that follow the solved geometry rigidly
// (ArapUnhandledComponents::FollowNearest).
//
// Rule: each vertex c of a follower component picks the kNeighbours vertices
// nearest to it at rest among the followed vertices (those of components that
// the solve positions: anchored by a handle or by the ROI's boundary). Each
// pick adds weight 1 to the picked vertex. After the solve, the component
// moves by the weighted least-squares rigid motion (R, t) of the picked
// vertices from their rest positions a_i to their solved ones b_i (Umeyama
// 1991, eqs. 34-40 with s = 1):
//   a_cg = sum w a / sum w,  b_cg = sum w b / sum w,
//   M = sum_i w_i (b_i - b_cg)(a_i - a_cg)^T,  R = closest rotation to M,
//   t = b_cg - R a_cg,  u_c = R v_c + t for every vertex c of the component.
// Picks whose rest positions span too little (3D: collinear, 2D: one point)
// do not determine R: that component stays where U has it.
#pragma once

#include <Eigen/Core>

#include <cstddef>
#include <utility>
#include <vector>

#include "deform/detail/numerics/point_grid.hpp"

namespace deform::detail {

template <int Dim>
struct ArapFollowers {
  static constexpr int kNeighbours = Dim + 1;  // 3D: 4 picks a vertex, rarely collinear on a surface
  using MatD = Eigen::Matrix<double, Dim, Dim>;
  using VecD = Eigen::Matrix<double, Dim, 1>;

  // Per follower f: its vertices vertices[vertex_start[f] .. vertex_start[f+1]),
  // its picked vertices and their weights source[source_start[f] ..].
  std::vector<int> vertex_start{0}, vertices, source_start{0}, sources;
  std::vector<double> weights;
  std::vector<VecD, Eigen::aligned_allocator<VecD>> rest_centroid;  // a_cg per follower
  std::vector<unsigned char> moves;  // per follower: 1 if its picks determine R
  // per follower: the rigid motion u = R a + t of the last solve (sized by build())
  std::vector<MatD, Eigen::aligned_allocator<MatD>> rotation;
  std::vector<VecD, Eigen::aligned_allocator<VecD>> translation;

  int count() const { return static_cast<int>(moves.size()); }
  int kept() const {
    int k = 0;
    for (const unsigned char m : moves) k += !m;
    return k;
  }

  /// rest: #V by Dim row-major; comp: per vertex, its component;
  /// follower_components: the components that follow; followed: per vertex,
  /// 1 if it may be picked. spans_too_little(C, moment): the weighted scatter
  /// C of the picks' rest positions (moment: their uncentred sum w |a|^2)
  /// does not determine a rotation.
  template <class TooLittle>
  void build(const double* rest, int n, const int* comp, const std::vector<int>& follower_components,
             const std::vector<unsigned char>& followed, TooLittle&& spans_too_little) {
    *this = ArapFollowers();
    if (follower_components.empty()) return;
    std::vector<int> ids;
    for (int v = 0; v < n; ++v)
      if (followed[v]) ids.push_back(v);
    PointGrid<Dim> grid;
    grid.build(rest, ids);
    // Vertices by follower, in vertex order.
    std::vector<int> slot(static_cast<std::size_t>(n), -1);  // vertex -> its place in `sources` (this follower's, if in range)
    int max_comp = 0;
    for (int v = 0; v < n; ++v) max_comp = std::max(max_comp, comp[v] + 1);
    std::vector<int> follower_of(static_cast<std::size_t>(max_comp), -1);
    for (std::size_t f = 0; f < follower_components.size(); ++f) follower_of[follower_components[f]] = static_cast<int>(f);
    const std::size_t nf = follower_components.size();
    vertex_start.assign(nf + 1, 0);
    for (int v = 0; v < n; ++v)
      if (follower_of[comp[v]] >= 0) ++vertex_start[follower_of[comp[v]] + 1];
    for (std::size_t f = 0; f < nf; ++f) vertex_start[f + 1] += vertex_start[f];
    vertices.resize(vertex_start[nf]);
    std::vector<int> fill(vertex_start.begin(), vertex_start.end() - 1);
    for (int v = 0; v < n; ++v)
      if (follower_of[comp[v]] >= 0) vertices[fill[follower_of[comp[v]]]++] = v;
    // Picks, summed per picked vertex (slot: its place in this follower's list).
    std::vector<std::pair<double, int>> near;
    rest_centroid.resize(nf);
    rotation.assign(nf, MatD::Identity());
    translation.assign(nf, VecD::Zero());
    moves.assign(nf, 0);
    source_start.assign(1, 0);
    for (std::size_t f = 0; f < nf; ++f) {
      const std::size_t first = sources.size();
      for (int s = vertex_start[f]; s < vertex_start[f + 1]; ++s) {
        grid.nearest(&rest[std::size_t(vertices[s]) * Dim], kNeighbours, near);
        for (const auto& [d2, id] : near) {
          (void)d2;
          if (slot[id] < 0 || std::size_t(slot[id]) < first || std::size_t(slot[id]) >= sources.size() ||
              sources[slot[id]] != id) {
            slot[id] = static_cast<int>(sources.size());
            sources.push_back(id);
            weights.push_back(0.0);
          }
          weights[slot[id]] += 1.0;
        }
      }
      source_start.push_back(static_cast<int>(sources.size()));
      double wsum = 0, moment = 0;
      VecD ac = VecD::Zero();
      for (std::size_t i = first; i < sources.size(); ++i) {
        const Eigen::Map<const VecD> a(&rest[std::size_t(sources[i]) * Dim]);
        wsum += weights[i];
        ac += weights[i] * a;
        moment += weights[i] * a.squaredNorm();
      }
      if (wsum > 0) ac /= wsum;
      rest_centroid[f] = ac;
      MatD C = MatD::Zero();
      for (std::size_t i = first; i < sources.size(); ++i) {
        const VecD a = Eigen::Map<const VecD>(&rest[std::size_t(sources[i]) * Dim]) - ac;
        C.noalias() += weights[i] * a * a.transpose();
      }
      moves[f] = wsum > 0 && !spans_too_little(C, moment);
    }
  }

  /// M and b_cg of follower f (see the file's head): solved(i, d) is the
  /// solved position of vertex i.
  template <class Solved>
  void cross_covariance(int f, const double* rest, Solved&& solved, MatD& M, VecD& b_cg) const {
    double wsum = 0;
    b_cg.setZero();
    for (int i = source_start[f]; i < source_start[f + 1]; ++i) {
      VecD b;
      for (int d = 0; d < Dim; ++d) b[d] = solved(sources[i], d);
      wsum += weights[i];
      b_cg += weights[i] * b;
    }
    b_cg /= wsum;
    M.setZero();
    for (int i = source_start[f]; i < source_start[f + 1]; ++i) {
      VecD b;
      for (int d = 0; d < Dim; ++d) b[d] = solved(sources[i], d);
      const VecD a = Eigen::Map<const VecD>(&rest[std::size_t(sources[i]) * Dim]) - rest_centroid[f];
      M.noalias() += weights[i] * (b - b_cg) * a.transpose();
    }
  }
};

}  // namespace deform::detail
