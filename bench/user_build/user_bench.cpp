// The workloads of the user-build bars, as a user's program runs them with
// the default options: ARAP compute and 10-iteration solves on a generated
// 100k-vertex grid and on a real mesh, explicit shape-matching steps on a
// 27k-particle lattice, and 10^5 closest rotations (single Fast, double and
// float batches). Prints "name value" lines (ms, ns); one fresh process is one
// sample (bench/user_build/run.sh takes medians over processes).
//   user_bench [MESH.obj]
#include <deform/arap.hpp>
#include <deform/io/obj.hpp>
#include <deform/mesh/generators.hpp>
#include <deform/procrustes.hpp>
#include <deform/shape_matching.hpp>
#include <deform/simd.hpp>

#include <Eigen/Geometry>

#include "../bench_handles.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

namespace {

using Clock = std::chrono::steady_clock;
double ms_since(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }
double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

/// compute(), then the first 10-iteration solve and the median of three more.
void arap(const char* name, const Eigen::MatrixXd& V, const Eigen::MatrixXi& F) {
  std::vector<int> h;
  Eigen::MatrixXd P;
  bench::cli_handles(V, h, P);
  deform::ArapOptions o;  // the defaults, with a fixed iteration count
  o.max_iterations = 10;
  o.tolerance = 0;
  o.displacement_tolerance = 0;
  const auto t0 = Clock::now();
  deform::ArapSolver<double, 3> solver;
  solver.compute(V, F, h, o);
  const double compute = ms_since(t0);
  if (!solver.info().ok()) {
    std::printf("# %s: %s\n", name, solver.info().message().c_str());
    return;
  }
  std::vector<double> solves;
  double energy = 0;
  for (int r = 0; r < 4; ++r) {
    Eigen::MatrixXd U = V;
    const auto t1 = Clock::now();
    const deform::ArapResult res = solver.solve(P, U);
    solves.push_back(ms_since(t1));
    energy = res.energy;
  }
  const double first = solves.front();
  solves.erase(solves.begin());
  std::printf("arap_%s_compute_ms %.4g\narap_%s_first_solve_ms %.4g\narap_%s_solve_ms %.4g\narap_%s_energy %.17g\n", name,
              compute, name, first, name, median(solves), name, energy);
}

void shape_matching() {
  const int side = 30;  // 27,000 particles
  const double h = 1.0 / side;
  const Eigen::MatrixXd X = deform::lattice_points<3>(Eigen::Vector3i(side, side, side), h);
  deform::ShapeMatching<double, 3> body;  // explicit, default options
  body.compute_lattice(X, Eigen::VectorXd::Ones(X.rows()), h, 1);
  if (!body.info().ok()) return;
  std::vector<double> t;
  for (int s = 0; s < 25; ++s) {
    const auto t0 = Clock::now();
    body.step(1.0 / 60);
    if (s >= 5) t.push_back(ms_since(t0));
  }
  std::printf("sm_step_27k_ms %.4g\n", median(t));
}

template <class Scalar>
std::vector<Eigen::Matrix<Scalar, 3, 3>> random_matrices(int n) {
  std::mt19937 rng(5);
  std::normal_distribution<double> g;
  std::vector<Eigen::Matrix<Scalar, 3, 3>> M(static_cast<std::size_t>(n));
  for (auto& m : M)
    for (int k = 0; k < 9; ++k) m.data()[k] = static_cast<Scalar>(g(rng));
  return M;
}

template <class Scalar>
double batch_ns(int n) {
  const auto M = random_matrices<Scalar>(n);
  std::vector<Eigen::Matrix<Scalar, 3, 3>> R(M.size());
  std::vector<double> t;
  for (int r = 0; r < 7; ++r) {
    const auto t0 = Clock::now();
    deform::closest_rotations<Scalar, 3>(M.data(), R.data(), M.size(), deform::RotationMethod::Fast, 1);
    t.push_back(ms_since(t0) * 1e6 / n);
  }
  return median(t);
}

double single_ns(int n) {
  const auto M = random_matrices<double>(n);
  std::vector<Eigen::Matrix3d> R(M.size());
  std::vector<double> t;
  for (int r = 0; r < 7; ++r) {
    const auto t0 = Clock::now();
    for (std::size_t i = 0; i < M.size(); ++i) R[i] = deform::closest_rotation<double, 3>(M[i]);
    t.push_back(ms_since(t0) * 1e6 / n);
  }
  return median(t);
}

}  // namespace

int main(int argc, char** argv) {
  std::printf("# isa %s (cpu %s)\n", deform::simd_isa(), deform::cpu_simd_isa());
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  deform::mesh::GeneratorOptions g;
  g.jitter = 0.2;
  g.flip_fraction = 0.3;
  deform::mesh::make_grid(631, 157, 4.0, 1.0, V, F, g);  // 632 x 158 = 99,856 vertices
  arap("grid100k", V, F);
  if (argc > 1) {
    if (deform::read_obj(argv[1], V, F).ok())
      arap("mesh", V, F);
    else
      std::printf("# cannot read %s\n", argv[1]);
  }
  shape_matching();
  const int n = 100000;
  std::printf("rotation_fast_ns %.4g\n", single_ns(n));
  std::printf("rotation_batch_double_ns %.4g\n", batch_ns<double>(n));
  std::printf("rotation_batch_float_ns %.4g\n", batch_ns<float>(n));
  return 0;
}
