// Bends and twists a generated bar with ARAP and writes the frames as OBJ.
//   bend_bar [out_dir=out/bar] [frames=8]
// One compute() (the factorization), then one solve() per frame: every frame
// reuses the factor and starts from the previous frame's shape.
#include <deform/arap.hpp>
#include <deform/io/obj.hpp>
#include <deform/mesh/generators.hpp>

#include <Eigen/Geometry>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

int main(int argc, char** argv) {
  const std::string out = argc > 1 ? argv[1] : "out/bar";
  const int frames = argc > 2 ? std::stoi(argv[2]) : 8;
  std::filesystem::create_directories(out);

  // A closed tube along x in [0, 4], radius 0.5: 64 around, 160 along.
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  deform::mesh::make_tube(64, 160, 0.5, 4.0, V, F);

  // Handles: the ring at x = 0 stays, the ring at x = 4 is moved.
  std::vector<int> handles, moved;
  for (int i = 0; i < V.rows(); ++i) {
    if (V(i, 0) < 0.05) handles.push_back(i);
    if (V(i, 0) > 3.95) moved.push_back(i);
  }
  const size_t n_fixed = handles.size();
  handles.insert(handles.end(), moved.begin(), moved.end());

  using Clock = std::chrono::steady_clock;
  auto t0 = Clock::now();
  deform::ArapOptions options;  // spokes and rims, L-BFGS, tolerance 1e-6
  deform::ArapSolver<double, 3> arap;
  arap.compute(V, F, handles, options);
  if (!arap.info().ok()) {
    std::fprintf(stderr, "compute failed: %s\n", arap.info().message().c_str());
    return 1;
  }
  std::printf("ARAP bar: %lld vertices, precompute %.3f s\n", static_cast<long long>(V.rows()),
              std::chrono::duration<double>(Clock::now() - t0).count());

  Eigen::MatrixXd U = V, targets(static_cast<Eigen::Index>(handles.size()), 3);
  const Eigen::Vector3d end_center(4.0, 0.0, 0.0);
  for (int f = 1; f <= frames; ++f) {
    const double s = double(f) / frames;
    // Bend the far end up by 90 degrees about z and twist it by 180 about x.
    const Eigen::Matrix3d R = (Eigen::AngleAxisd(s * M_PI / 2, Eigen::Vector3d::UnitZ()) *
                               Eigen::AngleAxisd(s * M_PI, Eigen::Vector3d::UnitX())).toRotationMatrix();
    const Eigen::Vector3d shift(-1.5 * s, 1.5 * s, 0.0);
    for (size_t k = 0; k < handles.size(); ++k) {
      const Eigen::Vector3d v = V.row(handles[k]).transpose();
      targets.row(static_cast<Eigen::Index>(k)) =
          (k < n_fixed ? v : Eigen::Vector3d(R * (v - end_center) + end_center + shift)).transpose();
    }
    t0 = Clock::now();
    const deform::ArapResult r = arap.solve(targets, U);
    if (!r.status.ok()) {
      std::fprintf(stderr, "frame %d: %s\n", f, r.status.message().c_str());
      return 1;
    }
    const std::string path = out + "/bar_" + std::to_string(f) + ".obj";
    if (!deform::write_obj(path, U, F).ok()) return 1;
    std::printf("  frame %d: %3d iterations, energy %.4g, %.3f s -> %s\n", f, r.iterations, r.energy,
                std::chrono::duration<double>(Clock::now() - t0).count(), path.c_str());
  }
  std::printf("factorizations: %d (one for all frames)\n", arap.diagnostics().factorizations);
  return 0;
}
