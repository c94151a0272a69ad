// Soak run: many solves / steps in one process, checking every result and
// that memory does not grow. Cases, in order of increasing footprint (so each
// case's peak RSS is mostly its own):
//   sm_explicit  shape matching, explicit, a lattice body dropped on the
//                ground and kicked up again every 10 simulated seconds
//   sm_implicit  the same body with the implicit integrator
//   arap         ArapSolver<double,3> on a jittered grid, one compute, then
//                solves with the handles bending and twisting back and forth,
//                each warm started from the previous result
// Every result is checked (status, finiteness, bounds, factorization count);
// RSS (current from /proc/self/statm, peak from getrusage) is read after a
// warm-up and at the end. Exits 1 if any check fails or current or peak RSS
// grows by more than 1 MiB + 1% between the two readings.
//   bench_soak [--quick|--full] [--out DIR]
// Default and --full: 1000 solves at ~100k vertices, 10^5 steps of each
// integrator (explicit: 2744 particles, implicit: 1000, which keeps it to a
// few minutes). --quick: 20 solves at ~10k vertices, 1000 steps each.
// Writes DIR/soak.csv and DIR/soak_progress.csv (soak_quick*.csv with --quick).
#include <deform/arap.hpp>
#include <deform/clusters.hpp>
#include <deform/mesh/generators.hpp>
#include <deform/shape_matching_implicit.hpp>

#include <Eigen/Geometry>
#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <string>
#include <vector>

#include "bench_common.hpp"

namespace {

long current_rss_kib() {
  std::ifstream in("/proc/self/statm");
  long size = 0, resident = 0;
  in >> size >> resident;
  return resident * (sysconf(_SC_PAGESIZE) / 1024);
}

long peak_rss_kib() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return u.ru_maxrss;  // KiB on Linux
}

// One soak case: counts failures, reads RSS after the warm-up and at the end,
// prints a progress line per 10% and writes rows to both CSVs.
class Soak {
 public:
  Soak(std::string name, long size, int count, int warmup, bench::Csv& progress)
      : name_(std::move(name)), size_(size), count_(count), warmup_(std::min(warmup, count)), progress_(progress) {
    std::fprintf(stderr, "[soak] %s: size %ld, %d runs (RSS read after %d)\n", name_.c_str(), size_, count_, warmup_);
  }

  // Call after run i (0-based) with its outcome.
  void done(int i, bool ok, const char* what = "") {
    ++checks_;
    if (!ok) {
      if (failures_ < 5) std::fprintf(stderr, "[soak] %s: run %d FAILED: %s\n", name_.c_str(), i, what);
      ++failures_;
    }
    if (i + 1 == warmup_) {
      rss_start_ = current_rss_kib();
      peak_start_ = peak_rss_kib();
      t0_ = bench::Clock::now();
    }
    const int decile = static_cast<int>(10LL * (i + 1) / count_);
    if (decile > last_decile_) {
      last_decile_ = decile;
      const double s = bench::seconds_since(t_begin_);
      std::fprintf(stderr, "[soak] %s: %3d%% (%d/%d) %.1f s, RSS %ld KiB, peak %ld KiB, failures %d\n", name_.c_str(),
                   10 * decile, i + 1, count_, s, current_rss_kib(), peak_rss_kib(), failures_);
      progress_.row(name_, i + 1, s, current_rss_kib(), peak_rss_kib(), failures_);
    }
  }

  void energy(double e) { max_energy_ = std::max(max_energy_, e); }

  // Writes the summary row; returns true when every check passed and memory stayed flat.
  bool finish(bench::Csv& csv) {
    const double seconds = bench::seconds_since(t_begin_), timed = bench::seconds_since(t0_);
    const long rss_end = current_rss_kib(), peak_end = peak_rss_kib();
    const long bound = 1024 + rss_start_ / 100;
    const bool flat = rss_end - rss_start_ <= bound && peak_end - peak_start_ <= bound;
    std::printf("%-12s size %7ld  %7d runs  %8.1f s (%.3f ms each after warm-up)  RSS %ld -> %ld KiB  peak %ld -> %ld KiB"
                "  (bound +%ld)  max energy %.6g  failures %d%s\n",
                name_.c_str(), size_, count_, seconds, 1e3 * timed / std::max(1, count_ - warmup_), rss_start_, rss_end,
                peak_start_, peak_end, bound, max_energy_, failures_, flat ? "" : "  MEMORY GREW");
    csv.row(name_, size_, count_, seconds, rss_start_, rss_end, peak_start_, peak_end, max_energy_, checks_, failures_,
            flat ? 1 : 0);
    return failures_ == 0 && flat && checks_ == count_;
  }

 private:
  std::string name_;
  long size_;
  int count_, warmup_;
  bench::Csv& progress_;
  bench::Clock::time_point t_begin_ = bench::Clock::now(), t0_ = t_begin_;
  long rss_start_ = 0, peak_start_ = 0;
  int checks_ = 0, failures_ = 0, last_decile_ = 0;
  double max_energy_ = -1e300;
};

// ---------------------------------------------------------------------------
// Shape matching: a side^3 lattice box, 0.65 m wide, dropped from 0.5 m onto
// the ground with friction; every 2400 steps (10 s at dt = 1/240) it is thrown up
// again with a spin, so contact, flight and rest all recur.
bool soak_shape_matching(bool implicit, int side, int steps, bench::Csv& csv, bench::Csv& progress) {
  const double h = 0.65 / (side - 1), dt = 1.0 / 240, lift = 0.5;
  Eigen::MatrixXd X = deform::lattice_points<3>(Eigen::Vector3i(side, side, side), h);
  X.col(1).array() += lift;
  const double diag0 = (X.colwise().maxCoeff() - X.colwise().minCoeff()).norm();
  deform::ShapeMatchingOptions o;
  o.integrator = implicit ? deform::ShapeMatchingIntegrator::Implicit : deform::ShapeMatchingIntegrator::Explicit;
  o.mode = deform::ShapeMatchingMode::Linear;
  o.beta = 0.2;
  o.stiffness = implicit ? 2e4 : 0.5;  // implicit: k in 1/s^2; explicit: alpha
  o.max_iterations = 5;
  o.ground = true;
  o.friction = 0.5;
  o.damping = 0.5;
  o.threads = 1;  // steps of a few ms: OpenMP's fork/join dominates, and on a loaded machine it stalls
  deform::ShapeMatchingImplicit<double, 3> sim;
  sim.compute_lattice(X, Eigen::VectorXd::Ones(X.rows()), h, 1, o);
  if (!sim.info().ok()) {
    std::fprintf(stderr, "[soak] shape matching compute failed: %s\n", sim.info().to_string().c_str());
    return false;
  }
  const int n = sim.num_particles();
  const int warmup = 100;
  Soak soak(implicit ? "sm_implicit" : "sm_explicit", n, steps, warmup, progress);
  Eigen::MatrixXd kick(n, 3);
  int factorizations = -1;
  for (int t = 0; t < steps; ++t) {
    if (t % 2400 == 1200) {  // thrown up with a spin, half-way through each 10 s
      const Eigen::Vector3d c = sim.positions().colwise().mean().transpose();
      const Eigen::Vector3d w(1.0, 2.0, -0.5), up(0.3, 3.0, -0.2);
      for (int i = 0; i < n; ++i)
        kick.row(i) = (up + w.cross(Eigen::Vector3d(sim.positions().row(i).transpose() - c))).transpose();
      if (!sim.set_velocities(kick).ok()) soak.done(t, false, "set_velocities");
    }
    const deform::ShapeMatchingStepResult r = sim.step(dt);
    const auto& P = sim.positions();
    const char* why = "";
    if (!r.status.ok()) why = "status";
    else if (!P.allFinite() || !sim.velocities().allFinite()) why = "non-finite state";
    else if (P.col(1).minCoeff() < -1e-9) why = "below the ground";
    else if ((P.colwise().maxCoeff() - P.colwise().minCoeff()).norm() > 2 * diag0 || P.col(1).maxCoeff() > 10)
      why = "out of bounds";
    if (implicit && t == warmup - 1) factorizations = sim.diagnostics().factorizations;
    if (implicit && t >= warmup && sim.diagnostics().factorizations != factorizations) why = "refactored";
    if (t % 1000 == 999) {
      const double e = sim.energy();
      if (!std::isfinite(e)) why = "non-finite energy";
      soak.energy(e);
    }
    soak.done(t, *why == '\0', why);
  }
  return soak.finish(csv);
}

// ---------------------------------------------------------------------------
// ARAP: a 4 x 1 jittered grid, left edge fixed, right edge bent about y (up to
// 0.8 rad, as an arc would end) and twisted about its centre line (up to 0.6
// rad) with incommensurate periods; warm started, max_iterations each.
bool soak_arap(int n_target, int solves, int max_iterations, bench::Csv& csv, bench::Csv& progress) {
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  const int ny = std::max(2, static_cast<int>(std::sqrt(n_target / 4.0)));
  const double L = 4.0, tol = 1e-9;
  deform::mesh::make_grid(4 * ny, ny, L, 1.0, V, F, {0.2, 0.1, 7});
  std::vector<int> handles, moving;
  for (int i = 0; i < V.rows(); ++i)
    if (V(i, 0) <= tol || V(i, 0) >= L - tol) handles.push_back(i);
  const Eigen::Index nh = static_cast<Eigen::Index>(handles.size());
  deform::ArapOptions o;
  o.max_iterations = max_iterations;
  o.tolerance = 0;
  o.displacement_tolerance = 0;
  o.parallel = false;  // on a shared, loaded machine OpenMP's barriers stall (x5-10); the point is the long run
  deform::ArapSolver<double, 3> solver;
  solver.compute(V, F, handles, o);
  if (!solver.info().ok()) {
    std::fprintf(stderr, "[soak] ARAP compute failed: %s\n", solver.info().to_string().c_str());
    return false;
  }
  // Energies near the rest pose are rounding noise of size eps * sum w |e|^2
  // (the energy of U = 2 V), so the monotonicity check allows that much.
  const double noise = 1e-12 * solver.energy(2.0 * V);
  Soak soak("arap", V.rows(), solves, 10, progress);
  Eigen::MatrixXd U = V, P(nh, 3);
  const double pi = std::acos(-1.0);
  for (int k = 0; k < solves; ++k) {
    const double bend = 0.8 * std::sin(2 * pi * k / 250.0), twist = 0.6 * std::sin(2 * pi * k / 170.0);
    const Eigen::Vector3d end = std::abs(bend) < 1e-12
                                    ? Eigen::Vector3d(L, 0.5, 0)
                                    : Eigen::Vector3d(L * std::sin(bend) / bend, 0.5, L * (1 - std::cos(bend)) / bend);
    const Eigen::Matrix3d R = (Eigen::AngleAxisd(-bend, Eigen::Vector3d::UnitY()) *
                               Eigen::AngleAxisd(twist, Eigen::Vector3d::UnitX())).toRotationMatrix();
    for (Eigen::Index j = 0; j < nh; ++j) {
      const Eigen::Vector3d p = V.row(handles[static_cast<size_t>(j)]).transpose();
      P.row(j) = (p.x() <= tol ? p : Eigen::Vector3d(end + R * (p - Eigen::Vector3d(L, 0.5, 0)))).transpose();
    }
    const deform::ArapResult r = solver.solve(P, U);
    const char* why = "";
    if (!r.status.ok()) why = "status";
    else if (!U.allFinite()) why = "non-finite U";
    else if (!std::isfinite(r.energy) || !std::isfinite(r.initial_energy)) why = "non-finite energy";
    else if (r.iterations != max_iterations) why = "iteration count";
    else if (r.energy > r.initial_energy * (1 + 1e-9) + noise) why = "energy rose above the initial guess's";
    else if (solver.diagnostics().factorizations != 1) why = "refactored";
    else
      for (Eigen::Index j = 0; j < nh; ++j)
        if (U.row(handles[static_cast<size_t>(j)]) != P.row(j)) why = "handle off target";
    soak.energy(r.energy);
    soak.done(k, *why == '\0', why);
  }
  return soak.finish(csv);
}

}  // namespace

int main(int argc, char** argv) {
  const bench::Args args = bench::parse_args(argc, argv);
  std::setvbuf(stdout, nullptr, _IOLBF, 0);
  std::printf("# %s\n", bench::machine_description().c_str());
  const bool q = args.quick();
  const std::string base = args.out + (q ? "/soak_quick" : "/soak");
  bench::Csv csv(base + ".csv",
                 "case,size,count,seconds,rss_start_kib,rss_end_kib,peak_start_kib,peak_end_kib,max_energy,checks,"
                 "failures,memory_flat");
  bench::Csv progress(base + "_progress.csv", "case,done,seconds,rss_kib,peak_kib,failures");
  if (!csv.ok() || !progress.ok()) {
    std::fprintf(stderr, "cannot write %s.csv\n", base.c_str());
    return 2;
  }
  bool ok = soak_shape_matching(false, 14, q ? 1000 : 100000, csv, progress);
  ok = soak_shape_matching(true, 10, q ? 1000 : 100000, csv, progress) && ok;
  ok = soak_arap(q ? 10000 : 100000, q ? 20 : 1000, 4, csv, progress) && ok;
  std::printf("soak: %s\n", ok ? "passed" : "FAILED");
  return ok ? 0 : 1;
}
