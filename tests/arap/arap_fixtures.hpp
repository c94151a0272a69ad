// Shared meshes and scenarios for the ARAP tests.
#pragma once

#include <catch2/catch.hpp>
#include <deform/arap.hpp>
#include <deform/io/obj.hpp>
#include <deform/mesh/generators.hpp>

#include <Eigen/Geometry>
#include <cmath>
#include <fstream>
#include <string>
#include <vector>

namespace arap_test {

/// Vertices with x <= x0 (fixed) and x >= x1 (moved), in that order.
inline std::vector<int> ends(const Eigen::MatrixXd& V, double x0, double x1) {
  std::vector<int> h;
  for (Eigen::Index i = 0; i < V.rows(); ++i)
    if (V(i, 0) <= x0) h.push_back(static_cast<int>(i));
  for (Eigen::Index i = 0; i < V.rows(); ++i)
    if (V(i, 0) >= x1) h.push_back(static_cast<int>(i));
  return h;
}

/// Targets: vertices with x <= x0 stay, the others rotate by `angle` about
/// the x axis (twist) and/or about the y axis through (x1, 0, 0) (bend).
inline Eigen::MatrixXd targets(const Eigen::MatrixXd& V, const std::vector<int>& h, double x0, double twist,
                               double bend, double x1) {
  Eigen::MatrixXd P(static_cast<Eigen::Index>(h.size()), V.cols());
  const Eigen::Matrix3d Rt = Eigen::AngleAxisd(twist, Eigen::Vector3d::UnitX()).toRotationMatrix();
  const Eigen::Matrix3d Rb = Eigen::AngleAxisd(bend, Eigen::Vector3d::UnitY()).toRotationMatrix();
  for (std::size_t k = 0; k < h.size(); ++k) {
    Eigen::Vector3d p = Eigen::Vector3d::Zero();
    p.head(V.cols()) = V.row(h[k]).transpose();
    if (p.x() > x0) {
      p = Rt * p;
      const Eigen::Vector3d c(x1 * 0.5, 0, 0);
      p = Rb * (p - c) + c;
    }
    P.row(static_cast<Eigen::Index>(k)) = p.head(V.cols()).transpose();
  }
  return P;
}

/// compute() with options o, then solve() towards P from U = V (both must
/// succeed); U receives the result.
inline deform::ArapResult compute_and_solve(deform::ArapSolver<double, 3>& solver, const Eigen::MatrixXd& V,
                                            const Eigen::MatrixXi& F, const std::vector<int>& h,
                                            const Eigen::MatrixXd& P, const deform::ArapOptions& o, Eigen::MatrixXd& U) {
  REQUIRE(solver.compute(V, F, h, o).info().ok());
  U = V;
  deform::ArapResult r = solver.solve(P, U);
  REQUIRE(r.status.ok());
  return r;
}

/// Reads ../shared/meshes/NAME.obj into V, F; false, with a WARN saying the
/// test is skipped, when the shared folder is absent.
inline bool shared_mesh(const std::string& name, Eigen::MatrixXd& V, Eigen::MatrixXi& F) {
  const std::string path = DEFORM_SHARED_DIR "/meshes/" + name + ".obj";
  if (!std::ifstream(path)) {
    WARN("skipped: " << path << " not found");
    return false;
  }
  REQUIRE(deform::read_obj(path, V, F).ok());
  return true;
}

/// Largest increase along an energy history (<= 0 when non-increasing).
inline double max_increase(const std::vector<double>& e) {
  double worst = -1e300;
  for (std::size_t i = 1; i < e.size(); ++i) worst = std::max(worst, e[i] - e[i - 1]);
  return e.size() < 2 ? 0.0 : worst;
}

}  // namespace arap_test
