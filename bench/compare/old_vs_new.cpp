// Old against new: the same timings built against two include trees (a
// refactor must not cost speed). Built and run by bench/compare/old_vs_new.sh;
// uses only API names that both trees have.
#include <deform/arap.hpp>
#include <deform/clusters.hpp>
#include <deform/mesh/generators.hpp>
#include <deform/procrustes.hpp>
#include <deform/shape_matching.hpp>
#include <deform/shape_matching_implicit.hpp>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <random>
#include <vector>
using Clock = std::chrono::steady_clock;
static double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }
static double median(std::vector<double> v) { std::sort(v.begin(), v.end()); return v[v.size() / 2]; }
int main(int argc, char** argv) {
  const char* which = argc > 1 ? argv[1] : "?";
  // ARAP: twisted tube, default options
  Eigen::MatrixXd V; Eigen::MatrixXi F;
  deform::mesh::make_tube(100, 100, 0.5, 4.0, V, F);  // 10k vertices
  std::vector<int> h;
  for (int i = 0; i < V.rows(); ++i) if (V(i, 0) < 1e-9 || V(i, 0) > 4 - 1e-9) h.push_back(i);
  Eigen::MatrixXd P(h.size(), 3);
  for (size_t k = 0; k < h.size(); ++k) { Eigen::Vector3d p = V.row(h[k]).transpose(); if (p.x() > 2) p = Eigen::AngleAxisd(1.0, Eigen::Vector3d::UnitX()) * p; P.row(k) = p.transpose(); }
  std::vector<double> tc, ti;
  for (int r = 0; r < 5; ++r) {
    deform::ArapSolver<double, 3> s;
    auto t0 = Clock::now(); s.compute(V, F, h); tc.push_back(since(t0));
    deform::ArapOptions o; o.max_iterations = 20; o.tolerance = 0; o.displacement_tolerance = 0;
    s.compute(V, F, h, o);
    Eigen::MatrixXd U = V;
    t0 = Clock::now(); auto res = s.solve(P, U); ti.push_back(since(t0) / std::max(1, res.iterations));
  }
  // shape matching, explicit, 30^3 lattice
  Eigen::MatrixXd X = deform::lattice_points<3>(Eigen::Vector3i(30, 30, 30), 0.1);
  deform::ShapeMatchingOptions so; so.threads = 1;
  deform::ShapeMatching<double, 3> sm;
  sm.compute_lattice(X, Eigen::VectorXd::Ones(X.rows()), 0.1, 1, so);
  std::vector<double> ts;
  for (int r = 0; r < 7; ++r) { auto t0 = Clock::now(); for (int k = 0; k < 5; ++k) sm.step(1.0 / 60); ts.push_back(since(t0) / 5 / X.rows()); }
  // shape matching, implicit with default options (CG on this lattice):
  // one step from a 27k block twisted by 1 rad, on 1 and 2 threads
  Eigen::MatrixXd T = X;
  for (int i = 0; i < X.rows(); ++i) {
    const double a = X(i, 1) / 2.9 - 0.5, u = X(i, 0) - 1.45, v = X(i, 2) - 1.45;
    T(i, 0) = 1.45 + std::cos(a) * u - std::sin(a) * v, T(i, 2) = 1.45 + std::sin(a) * u + std::cos(a) * v;
  }
  double implicit_us[2] = {0, 0};
  for (int threads : {1, 2}) {
    deform::ShapeMatchingOptions io; io.integrator = deform::ShapeMatchingIntegrator::Implicit; io.stiffness = 1e5; io.threads = threads;
    deform::ShapeMatchingImplicit<double, 3> im;
    im.compute_lattice(X, Eigen::VectorXd::Ones(X.rows()), 0.1, 1, io);
    std::vector<double> tm;
    for (int r = 0; r < 5; ++r) {
      im.set_positions(T); im.set_velocities(Eigen::MatrixXd::Zero(X.rows(), 3));
      auto t0 = Clock::now(); im.step(1.0 / 30); tm.push_back(since(t0) / X.rows());
    }
    implicit_us[threads - 1] = 1e6 * median(tm);
  }
  // Procrustes: closest_rotation ns on random matrices
  std::mt19937 g(7); std::normal_distribution<double> nd;
  std::vector<Eigen::Matrix3d> M(4096);
  for (auto& m : M) for (int i = 0; i < 9; ++i) m(i / 3, i % 3) = nd(g);
  std::vector<double> tr; double sink = 0;
  for (int r = 0; r < 9; ++r) { auto t0 = Clock::now(); for (auto& m : M) sink += deform::closest_rotation<double, 3>(m)(0, 0); tr.push_back(since(t0) / M.size()); }
  std::printf("%s arap_compute_ms %.3f arap_iter_ms %.4f sm_us_per_particle_step %.4f rotation_ns %.2f implicit_us_per_particle_step_1t %.3f "
              "implicit_us_per_particle_step_2t %.3f (%g)\n", which, 1e3 * median(tc), 1e3 * median(ti), 1e6 * median(ts), 1e9 * median(tr),
              implicit_us[0], implicit_us[1], sink > 1e300 ? 1.0 : 0.0);
}
