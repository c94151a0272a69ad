// Cotangent weights of simplices: small stateless kernels, in double.
//
// For a linear simplex with barycentric coordinates phi_i, the stiffness of
// the Dirichlet energy is K_ij = vol * grad phi_i . grad phi_j, and the
// Laplacian edge weight is w_ij = -K_ij (Pinkall & Polthier 1993, eq. 5;
// Meyer et al. 2003, eq. 5):
//   triangle: w_ij = cot(theta_k) / 2, theta_k the angle opposite edge ij;
//   tetrahedron: w_ij = l_kl cot(theta_kl) / 6, theta_kl the dihedral angle at
//   the opposite edge kl.
// Weights can be negative (obtuse angles); the per-simplex quadratic form
// sum_e w_e |x_i - x_j|^2 = vol |grad x|^2 stays positive semidefinite.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <Eigen/LU>
#include <cmath>

#include "deform/detail/numerics/unit_scale.hpp"

namespace deform::detail {

/// Edge e of a triangle joins corners kTriangleEdges[e]; it is opposite corner e.
inline constexpr int kTriangleEdges[3][2] = {{1, 2}, {2, 0}, {0, 1}};
/// The six edges of a tetrahedron.
inline constexpr int kTetEdges[6][2] = {{0, 1}, {0, 2}, {0, 3}, {1, 2}, {1, 3}, {2, 3}};

/// Number of edges of a simplex with nv corners (3 -> 3, 4 -> 6).
constexpr int simplex_edge_count(int nv) { return nv * (nv - 1) / 2; }
/// Corner pair of edge e of a simplex with nv corners.
constexpr const int* simplex_edge(int nv, int e) { return nv == 3 ? kTriangleEdges[e] : kTetEdges[e]; }

/// Twice the area of triangle (a, b, c) in 2D or 3D.
template <int Dim>
double triangle_double_area(const Eigen::Matrix<double, Dim, 1>& a, const Eigen::Matrix<double, Dim, 1>& b,
                            const Eigen::Matrix<double, Dim, 1>& c) {
  static_assert(Dim == 2 || Dim == 3, "triangles in 2D or 3D");
  const Eigen::Matrix<double, Dim, 1> u = b - a, v = c - a;
  if constexpr (Dim == 2) {
    return std::abs(u.x() * v.y() - u.y() * v.x());
  } else {
    return u.cross(v).norm();
  }
}

/// Half-cotangent weights w[e] = cot(angle at corner e) / 2 of the edges
/// kTriangleEdges[e] of triangle p[0..2]. Returns false (and zeros) for a
/// degenerate triangle: twice its area <= rel_tol * (sum of squared edges),
/// where the cotangents blow up.
template <int Dim>
bool triangle_cotangent_weights(const Eigen::Matrix<double, Dim, 1> p[3], double rel_tol, double w[3]) {
  const double a2 = triangle_double_area<Dim>(p[0], p[1], p[2]);
  double scale = 0;
  for (int e = 0; e < 3; ++e) scale += (p[kTriangleEdges[e][0]] - p[kTriangleEdges[e][1]]).squaredNorm();
  if (!(a2 > rel_tol * scale) || !std::isfinite(a2)) {
    w[0] = w[1] = w[2] = 0;
    return false;
  }
  for (int k = 0; k < 3; ++k) {
    const auto& u = p[kTriangleEdges[k][0]];
    const auto& v = p[kTriangleEdges[k][1]];
    // cot = (u-p_k).(v-p_k) / |(u-p_k) x (v-p_k)|, the cross norm being 2A.
    w[k] = 0.5 * (u - p[k]).dot(v - p[k]) / a2;
  }
  return true;
}

/// Cotangent weights w[e] = -vol grad phi_i . grad phi_j of the edges
/// kTetEdges[e] of tetrahedron p[0..3]. Returns false (and zeros) when
/// |det| <= rel_tol * (longest edge)^3.
inline bool tet_cotangent_weights(const Eigen::Vector3d p[4], double rel_tol, double w[6]) {
  Eigen::Matrix3d E;
  E << p[1] - p[0], p[2] - p[0], p[3] - p[0];
  const double det = E.determinant();
  double lmax2 = 0;
  for (int e = 0; e < 6; ++e) lmax2 = std::max(lmax2, (p[kTetEdges[e][0]] - p[kTetEdges[e][1]]).squaredNorm());
  if (!(std::abs(det) > rel_tol * lmax2 * std::sqrt(lmax2)) || !std::isfinite(det)) {
    for (int e = 0; e < 6; ++e) w[e] = 0;
    return false;
  }
  // Rows of E^-1 are the gradients of phi_1..phi_3; grad phi_0 = -sum.
  const Eigen::Matrix3d G = E.inverse();
  Eigen::Vector3d g[4];
  for (int i = 0; i < 3; ++i) g[i + 1] = G.row(i).transpose();
  g[0] = -(g[1] + g[2] + g[3]);
  const double vol = std::abs(det) / 6.0;
  for (int e = 0; e < 6; ++e) w[e] = -vol * g[kTetEdges[e][0]].dot(g[kTetEdges[e][1]]);
  return true;
}

/// Weights of the edges of one simplex (triangle in Dim 2/3, tet in 3D).
template <int Dim>
bool simplex_cotangent_weights(int nv, const Eigen::Matrix<double, Dim, 1>* p_in, double rel_tol, double* w) {
  // Scaled to unit size first (detail/numerics/unit_scale.hpp): the same weights, but
  // the degeneracy test's fourth powers (3D triangles) neither overflow nor
  // underflow, so a triangle's verdict does not depend on its units.
  Eigen::Matrix<double, Dim, 1> p[4];
  const int e = unit_exponent(p_in, nv);
  for (int c = 0; c < nv; ++c) p[c] = p_in[c] * std::ldexp(1.0, -e);
  if (nv == 3) return triangle_cotangent_weights<Dim>(p, rel_tol, w);  // dimensionless
  if constexpr (Dim == 3) {
    const bool ok = tet_cotangent_weights(p, rel_tol, w);  // weights scale as length
    for (int k = 0; k < 6; ++k) w[k] = std::ldexp(w[k], e);
    return ok;
  } else {
    return false;
  }
}

}  // namespace deform::detail
