// ARAP benchmark: precompute, time per iteration (simplicial vs supernodal),
// the CHOLMOD-solve floor, iterations and time to a 1e-6 relative energy
// change (plain, Anderson, L-BFGS, Nesterov) with each acceleration's time per
// iteration against plain's, and the cost of changing the handles. Writes
// CSVs into --out DIR, and the scenes (binary) for bench/peer_igl_arap.py,
// which runs libigl on the same meshes, handles, start and iteration count.
//   bench_arap [--quick|--full] [--out DIR]
#include <deform/arap.hpp>
#include <deform/mesh/generators.hpp>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <string>
#include <vector>

#include "bench_common.hpp"

namespace {

/// A factorization set-up the bench compares: CHOLMOD mode, ordering and
/// whether threads are on (with two or more, an AMD-type simplicial factor
/// is split for a two-thread factorization and solve).
struct Variant {
  const char* name;
  deform::CholmodMode mode;
  deform::CholmodOrdering ordering;
  bool parallel;
  void apply(deform::ArapOptions& o) const {
    o.cholmod_mode = mode;
    o.ordering = ordering;
    o.parallel = parallel;
  }
};

const Variant kVariants[] = {
    {"split", deform::CholmodMode::Auto, deform::CholmodOrdering::Auto, true},  // the defaults
    {"simplicial-1t", deform::CholmodMode::Simplicial, deform::CholmodOrdering::Auto, false},
    {"supernodal", deform::CholmodMode::Supernodal, deform::CholmodOrdering::Auto, true},
    {"simplicial-metis", deform::CholmodMode::Simplicial, deform::CholmodOrdering::Metis, true}};

/// Median time of compute() on a new solver each time (a second compute()
/// on the same solver with the same problem only updates handles); the
/// last one is moved into `solver`.
template <class Solver, class... Args>
double fresh_compute_time(int reps, Solver& solver, const Args&... args) {
  std::vector<double> t;
  for (int r = 0; r < reps; ++r) {
    Solver fresh;
    t.push_back(bench::median_time(1, [&] { fresh.compute(args...); }));
    solver = std::move(fresh);
  }
  return bench::median(t);
}

template <class M>
void write_bin(const std::string& path, const M& A) {
  const Eigen::Matrix<typename M::Scalar, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> R = A;
  std::ofstream out(path, std::ios::binary);
  out.write(reinterpret_cast<const char*>(R.data()), static_cast<std::streamsize>(sizeof(typename M::Scalar) * R.size()));
}

struct Scene {
  std::string name;
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  std::vector<int> h;
  Eigen::MatrixXd P;
};

// Grid: left side fixed, right side lifted and turned (bending).
// Tube: one end fixed, the other twisted by 90 degrees and bent.
Scene make_scene(const std::string& kind, int n_target) {
  Scene s;
  s.name = kind + "_" + std::to_string(n_target);
  double length;
  if (kind == "grid") {
    const int ny = std::max(2, static_cast<int>(std::sqrt(n_target / 4.0)));
    deform::mesh::make_grid(4 * ny, ny, 4.0, 1.0, s.V, s.F, {0.2, 0.1, 1});
    length = 4.0;
  } else {
    const int na = std::max(6, static_cast<int>(std::sqrt(n_target / 8.0)));
    deform::mesh::make_tube(na, 8 * na, 0.5, 8.0, s.V, s.F, {0.1, 0.0, 1});
    length = 8.0;
  }
  const double tol = 1e-9;
  for (int i = 0; i < s.V.rows(); ++i)
    if (s.V(i, 0) <= tol) s.h.push_back(i);
  for (int i = 0; i < s.V.rows(); ++i)
    if (s.V(i, 0) >= length - tol) s.h.push_back(i);
  s.P.resize(static_cast<Eigen::Index>(s.h.size()), 3);
  const Eigen::Matrix3d twist = Eigen::AngleAxisd(kind == "tube" ? 1.57 : 0.0, Eigen::Vector3d::UnitX()).toRotationMatrix();
  const Eigen::Matrix3d bend = Eigen::AngleAxisd(-0.8, Eigen::Vector3d::UnitY()).toRotationMatrix();
  for (std::size_t k = 0; k < s.h.size(); ++k) {
    Eigen::Vector3d p = s.V.row(s.h[k]).transpose();
    if (p.x() > tol) p = bend * (twist * p - Eigen::Vector3d(length, 0, 0)) + Eigen::Vector3d(0.8 * length, 0, 0.4 * length);
    s.P.row(static_cast<Eigen::Index>(k)) = p.transpose();
  }
  return s;
}

}  // namespace

int main(int argc, char** argv) {
  const bench::Args args = bench::parse_args(argc, argv);
  std::setvbuf(stdout, nullptr, _IOLBF, 0);
  std::printf("# %s\n", bench::machine_description().c_str());
  std::vector<int> sizes = {1000, 10000, 100000};
  if (args.quick()) sizes = {1000, 10000};
  if (args.full()) sizes.push_back(1000000);
  const int K = 10;  // iterations compared against libigl

  bench::Csv modes(args.out + "/arap_modes.csv",
                   "mesh,vertices,mode,precompute_s,iteration_s,solve_floor_s,iteration_over_floor,factor_nnz");
  // The floor of an iteration is one CHOLMOD solve with Dim right-hand
  // sides; the default set-up solves with its own two-thread substitution on
  // CHOLMOD's factor, so its iteration is set against both.
  bench::Csv floor_csv(args.out + "/arap_floor.csv",
                       "mesh,vertices,default_iteration_s,own_floor_s,iteration_over_own_floor,cholmod_floor_s,"
                       "cholmod_floor_mode,iteration_over_cholmod_floor");
  bench::Csv conv(args.out + "/arap_convergence.csv",
                  "mesh,vertices,method,mode,precompute_s,iteration_s,iterations,time_to_tol_s,final_energy,energy_after_K");
  bench::Csv hist(args.out + "/arap_history.csv", "mesh,vertices,method,iteration,time_s,energy");
  bench::Csv handles(args.out + "/arap_handles.csv", "mesh,vertices,full_compute_s,add_handle_s,remove_handle_s,ratio_add,ratio_remove");
  bench::Csv accel(args.out + "/arap_acceleration.csv",
                   "mesh,vertices,method,iterations,converged,plain_iterations,plain_converged,fewer_iterations,"
                   "rejected,per_iteration_s,per_iteration_over_plain,time_to_tol_s,final_energy");
  bench::Csv converged(args.out + "/arap_converged.csv",
                       "mesh,vertices,iterations,energy_lbfgs,energy_plain,max_diff_over_diag");
  std::ofstream manifest(args.out + "/arap_scenes.csv");
  manifest << "name,vertices,faces,handles,K,converged_iterations\n";

  for (const std::string kind : {"grid", "tube"}) {
    for (int n : sizes) {
      const Scene s = make_scene(kind, n);
      const int nV = static_cast<int>(s.V.rows());
      const int reps = nV <= 200000 ? 5 : 1;  // as bench/peer_igl_arap.py
      std::printf("== %s: %d vertices, %d faces, %zu handles\n", s.name.c_str(), nV, static_cast<int>(s.F.rows()), s.h.size());

      // Each factorization set-up (kVariants): precompute, iteration, solve floor.
      double best_iter = 1e300;
      const Variant* best = &kVariants[0];
      double default_iter = 0, own_floor = 0, own_ratio = 0, cholmod_floor = 1e300;
      const char* cholmod_mode = "";
      for (const Variant& variant : kVariants) {
        deform::ArapOptions o;
        variant.apply(o);
        o.acceleration = deform::ArapAcceleration::None;  // libigl's iteration: plain local-global
        o.max_iterations = K;
        o.tolerance = 0;
        o.displacement_tolerance = 0;
        deform::ArapSolver<double, 3> solver;
        const double pre = fresh_compute_time(reps, solver, s.V, s.F, s.h, o);
        if (!solver.info().ok()) {
          std::printf("compute failed: %s\n", solver.info().to_string().c_str());
          return 1;
        }
        // Each round: a solve of K iterations, then K solves alone (the floor)
        // right after, so that the iteration / floor ratio of a round sees
        // one machine state; medians over rounds (2 * reps + 1 of them).
        std::vector<double> per, floors, ratios;
        for (int r = 0; r < 2 * reps + 1; ++r) {
          Eigen::MatrixXd U = s.V;
          const auto res = solver.solve(s.P, U);
          per.push_back(res.time_history.back() / res.iterations);
          floors.push_back(bench::median_time(K, [&] { solver.repeat_global_step(); }));
          ratios.push_back(per.back() / floors.back());
        }
        const double it = bench::median(per), floor = bench::median(floors), ratio = bench::median(ratios);
        const char* mname = variant.name;
        std::printf("  %-10s precompute %8.4f s  iteration %8.3f ms  solve floor %8.3f ms  (x%.2f)\n", mname, pre,
                    1e3 * it, 1e3 * floor, ratio);
        modes.row(kind, nV, mname, pre, it, floor, ratio, solver.diagnostics().factor_nonzeros);
        if (it < best_iter) best_iter = it, best = &variant;
        if (&variant == &kVariants[0]) {
          default_iter = it, own_floor = floor, own_ratio = ratio;
        } else if (floor < cholmod_floor) {
          cholmod_floor = floor, cholmod_mode = mname;
        }
      }
      std::printf("  default iteration %.3f ms: x%.2f its own solve, x%.2f the fastest CHOLMOD solve (%s, %.3f ms)\n",
                  1e3 * default_iter, own_ratio, default_iter / cholmod_floor, cholmod_mode, 1e3 * cholmod_floor);
      floor_csv.row(kind, nV, default_iter, own_floor, own_ratio, cholmod_floor, cholmod_mode, default_iter / cholmod_floor);

      // Plain, Anderson, L-BFGS and Nesterov to the 1e-6 tolerance, with the better mode.
      // Iteration caps keep the default run within its budget; a capped plain
      // run makes the reported speed-up a lower bound.
      const int cap = args.quick() ? 1000 : nV <= 20000 ? 25000 : nV <= 200000 ? 300 : 100;
      const deform::ArapAcceleration methods[] = {deform::ArapAcceleration::None, deform::ArapAcceleration::Anderson,
                                                  deform::ArapAcceleration::Lbfgs, deform::ArapAcceleration::Nesterov};
      const char* method_names[] = {"plain", "anderson", "lbfgs", "nesterov"};
      constexpr int kMethods = 4;
      deform::ArapSolver<double, 3> solvers[kMethods];
      deform::ArapResult to_tol[kMethods];
      Eigen::MatrixXd U_K;
      for (int a = 0; a < kMethods; ++a) {
        deform::ArapOptions o;
        best->apply(o);
        o.acceleration = methods[a];
        o.max_iterations = cap;
        o.tolerance = 1e-6;
        deform::ArapSolver<double, 3>& solver = solvers[a];
        const double pre = bench::median_time(1, [&] { solver.compute(s.V, s.F, s.h, o); });
        Eigen::MatrixXd U = s.V;
        const deform::ArapResult r = solver.solve(s.P, U);
        to_tol[a] = r;
        const double per_it = r.time_history.back() / r.iterations;
        const double eK = r.iterations >= K ? r.energy_history[K - 1] : r.energy;
        std::printf("  %-8s %5d iterations%s, %8.3f ms/iteration, %8.3f s to tol, energy %.6g (after %d: %.6g), rejected %d\n",
                    method_names[a], r.iterations, r.converged ? "" : " (cap)", 1e3 * per_it, r.time_history.back(),
                    r.energy, K, eK, r.rejected_accelerations);
        conv.row(kind, nV, method_names[a], best->name, pre, per_it, r.iterations, r.time_history.back(), r.energy, eK);
        for (std::size_t i = 0; i < r.energy_history.size(); ++i)
          hist.row(kind, nV, method_names[a], i + 1, r.time_history[i], r.energy_history[i]);
        if (a == 0) {
          o.max_iterations = K;
          o.tolerance = 0;
          o.displacement_tolerance = 0;
          deform::ArapSolver<double, 3> plain_K;
          plain_K.compute(s.V, s.F, s.h, o);
          U_K = s.V;
          plain_K.solve(s.P, U_K);
        }
      }
      // Time per iteration of each method against plain's: solves of
      // kSteady iterations, the methods in turn, 21 rounds up to 20k
      // vertices (where a round takes milliseconds), 7 to 200k; per solve the
      // median over its iterations (the first, which starts from the rest
      // pose, left out), then the median over rounds. Interleaving keeps
      // machine-load drift out of the ratios.
      {
        const int kSteady = nV <= 200000 ? 30 : 10, rounds = nV <= 20000 ? 21 : nV <= 200000 ? 7 : 3;
        std::vector<double> per[kMethods];
        for (int round = 0; round < rounds; ++round)
          for (int a = 0; a < kMethods; ++a) {
            deform::ArapOptions o;
            best->apply(o);
            o.acceleration = methods[a];
            o.max_iterations = kSteady;
            o.tolerance = 0;
            o.displacement_tolerance = 0;
            solvers[a].compute(s.V, s.F, s.h, o);  // same problem: only the solve options change
            Eigen::MatrixXd U = s.V;
            const deform::ArapResult r = solvers[a].solve(s.P, U);
            std::vector<double> dt;
            for (std::size_t i = 1; i < r.time_history.size(); ++i) dt.push_back(r.time_history[i] - r.time_history[i - 1]);
            per[a].push_back(bench::median(dt));
          }
        const double plain_per = bench::median(per[0]);
        for (int a = 0; a < kMethods; ++a) {
          const deform::ArapResult& r = to_tol[a];
          const double p = bench::median(per[a]);
          const double fewer = static_cast<double>(to_tol[0].iterations) / r.iterations;
          accel.row(kind, nV, method_names[a], r.iterations, r.converged ? 1 : 0, to_tol[0].iterations,
                    to_tol[0].converged ? 1 : 0, fewer, r.rejected_accelerations, p, p / plain_per,
                    r.time_history.back(), r.energy);
          std::printf("  %-8s %.4f ms per steady iteration (x%.3f plain's); %s%.1fx fewer iterations to tol\n",
                      method_names[a], 1e3 * p, p / plain_per, to_tol[0].converged ? "" : ">= ", fewer);
        }
      }

      // Changing the handles: compute again with one more / one fewer.
      {
        deform::ArapOptions o;
        best->apply(o);
        deform::ArapSolver<double, 3> solver;
        const double full = fresh_compute_time(reps, solver, s.V, s.F, s.h, o);
        // compute() with the same mesh and options updates rows of the factor;
        // alternate so that each timed call changes one handle.
        std::vector<int> more = s.h;
        more.push_back(nV / 2 + 7);
        std::vector<double> add_t, remove_t;
        for (int r = 0; r < std::max(reps, 3); ++r) {
          add_t.push_back(bench::median_time(1, [&] { solver.compute(s.V, s.F, more, o); }));
          remove_t.push_back(bench::median_time(1, [&] { solver.compute(s.V, s.F, s.h, o); }));
        }
        const double add = bench::median(add_t), remove = bench::median(remove_t);
        if (!solver.info().ok() || solver.diagnostics().factorizations != 1) std::printf("  handles: unexpected refactorization\n");
        handles.row(kind, nV, full, add, remove, add / full, remove / full);
        std::printf("  handles: full compute %.4f s, add one %.4f s (x%.2f), remove one %.4f s (x%.2f)\n", full, add,
                    add / full, remove, remove / full);
      }

      // Scene files for the libigl peer.
      const std::string base = args.out + "/scene_" + s.name;
      write_bin(base + "_V.bin", s.V);
      write_bin(base + "_F.bin", s.F);
      write_bin(base + "_h.bin", Eigen::Map<const Eigen::VectorXi>(s.h.data(), static_cast<Eigen::Index>(s.h.size())));
      write_bin(base + "_P.bin", s.P);
      write_bin(base + "_UK.bin", U_K);
      // Converged shapes on the small meshes, to compare with libigl's: ours
      // by L-BFGS and by plain local-global (libigl's iteration), each run for
      // kConvergedIterations with no tolerance, and how far apart they end.
      constexpr int kConvergedIterations = 20000;
      int conv_iters = 0;
      if (nV <= 2000) {
        Eigen::MatrixXd shape[2];
        double energy[2];
        for (int a = 0; a < 2; ++a) {
          deform::ArapOptions o;
          best->apply(o);
          o.acceleration = a == 0 ? deform::ArapAcceleration::Lbfgs : deform::ArapAcceleration::None;
          o.max_iterations = kConvergedIterations;
          o.tolerance = 0;
          o.displacement_tolerance = 0;
          deform::ArapSolver<double, 3> solver;
          solver.compute(s.V, s.F, s.h, o);
          shape[a] = s.V;
          energy[a] = solver.solve(s.P, shape[a]).energy;
        }
        const double diag = (s.V.colwise().maxCoeff() - s.V.colwise().minCoeff()).norm();
        const double apart = (shape[0] - shape[1]).cwiseAbs().maxCoeff() / diag;
        auto digits15 = [](double x) {  // the two energies agree to far more than the CSV's 6 digits
          char b[32];
          std::snprintf(b, sizeof b, "%.15g", x);
          return std::string(b);
        };
        converged.row(kind, nV, kConvergedIterations, digits15(energy[0]), digits15(energy[1]), apart);
        std::printf("  converged (%d iterations): L-BFGS energy %.15g, plain %.15g; shapes apart %.2e of the diagonal\n",
                    kConvergedIterations, energy[0], energy[1], apart);
        conv_iters = kConvergedIterations;
        write_bin(base + "_Uconv.bin", shape[0]);
      }
      manifest << s.name << "," << nV << "," << s.F.rows() << "," << s.h.size() << "," << K << "," << conv_iters << "\n";
      manifest.flush();
    }
  }
  return 0;
}
