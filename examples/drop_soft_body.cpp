// Drops a soft box (shape matching on the vertices of a tet box, k-ring
// clusters) onto the ground and writes the surface as an OBJ sequence.
//   drop_soft_body [OUT_DIR=out/drop] [--implicit]
#include <Eigen/Geometry>  // cross()
#include <algorithm>
#include <array>
#include <cstdio>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "deform/clusters.hpp"
#include "deform/io/obj.hpp"
#include "deform/mesh/generators.hpp"
#include "deform/shape_matching_implicit.hpp"

// Triangles that belong to exactly one tet, oriented outwards.
static Eigen::MatrixXi boundary_faces(const Eigen::MatrixXi& T) {
  std::map<std::array<int, 3>, std::pair<int, std::array<int, 3>>> faces;
  for (int t = 0; t < T.rows(); ++t) {
    const int a = T(t, 0), b = T(t, 1), c = T(t, 2), d = T(t, 3);
    for (const std::array<int, 3>& f : {std::array<int, 3>{a, c, b}, std::array<int, 3>{a, b, d},
                                        std::array<int, 3>{a, d, c}, std::array<int, 3>{b, c, d}}) {
      std::array<int, 3> key = f;
      std::sort(key.begin(), key.end());
      auto& e = faces[key];
      ++e.first;
      e.second = f;
    }
  }
  std::vector<std::array<int, 3>> out;
  for (const auto& kv : faces)
    if (kv.second.first == 1) out.push_back(kv.second.second);
  Eigen::MatrixXi F(static_cast<Eigen::Index>(out.size()), 3);
  for (size_t i = 0; i < out.size(); ++i) F.row(static_cast<Eigen::Index>(i)) << out[i][0], out[i][1], out[i][2];
  return F;
}

int main(int argc, char** argv) {
  std::string dir = "out/drop";
  bool implicit = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--implicit") implicit = true;
    else dir = a;
  }
  std::filesystem::create_directories(dir);

  Eigen::MatrixXd V;
  Eigen::MatrixXi T;
  deform::mesh::make_tet_box(6, 6, 6, 0.6, 0.6, 0.6, V, T);
  V.col(1).array() += 1.0;  // start 1 m above the ground
  const Eigen::MatrixXi F = boundary_faces(T);

  std::vector<std::vector<int>> clusters;
  deform::Status s = deform::kring_clusters(T, static_cast<int>(V.rows()), 2, clusters);
  if (!s.ok()) return std::fprintf(stderr, "%s\n", s.to_string().c_str()), 1;

  deform::ShapeMatchingOptions opt;
  opt.integrator = implicit ? deform::ShapeMatchingIntegrator::Implicit : deform::ShapeMatchingIntegrator::Explicit;
  opt.mode = deform::ShapeMatchingMode::Linear;
  opt.beta = 0.3;
  opt.stiffness = implicit ? 2e3 : 0.4;  // implicit: k in 1/s^2; explicit: alpha
  opt.ground = true;
  opt.friction = 0.6;
  opt.damping = 0.5;
  deform::ShapeMatchingImplicit<double, 3> sim;
  sim.compute(V, Eigen::VectorXd::Ones(V.rows()), clusters, opt);
  if (!sim.info().ok()) return std::fprintf(stderr, "%s\n", sim.info().to_string().c_str()), 1;
  // a little spin so that it lands on an edge
  Eigen::MatrixXd vel(V.rows(), 3);
  const Eigen::Vector3d c = V.colwise().mean().transpose();
  for (int i = 0; i < V.rows(); ++i)
    vel.row(i) = Eigen::Vector3d(0.5, 0, 1.5).cross(Eigen::Vector3d(V.row(i).transpose() - c)).transpose();
  sim.set_velocities(vel);

  const double dt = 1.0 / 240;
  int frame = 0;
  for (int t = 0; t <= 240 * 3; ++t) {
    if (t % 8 == 0) {
      char name[64];
      std::snprintf(name, sizeof name, "/frame_%04d.obj", frame++);
      s = deform::write_obj(dir + name, sim.positions(), F);
      if (!s.ok()) return std::fprintf(stderr, "%s\n", s.to_string().c_str()), 1;
    }
    const deform::ShapeMatchingStepResult r = sim.step(dt);
    if (!r.status.ok()) return std::fprintf(stderr, "step %d: %s\n", t, r.status.to_string().c_str()), 1;
  }
  std::printf("wrote %d frames to %s (%d particles, %zu clusters)\n", frame, dir.c_str(), sim.num_particles(),
              clusters.size());
  return 0;
}
