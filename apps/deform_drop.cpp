// deform-drop: drops any OBJ as a shape-matching soft body and writes the frames.
//
//   deform-drop in.obj -o frames/ [--frames N] [--fps F] [--substeps K] [--drop-height H]
//               [--stiffness 0..1] [--integrator explicit|implicit] [--mode rigid|linear|quadratic]
//               [--clusters lattice|kring] [--spacing S] [--pin SEL] [--ground] ...
//
// The mesh vertices are the particles (lumped triangle area as mass unless
// --mass uniform); the faces only travel along into the output frames (and
// give the k-ring clusters). The simulation runs in units of the bounding-box
// diagonal (as if it were 1 m), so a mesh falls the same whatever its units;
// frames are written back in the input's units.
#include <deform/clusters.hpp>
#include <Eigen/Geometry>
#include <deform/shape_matching_implicit.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>
#include <system_error>
#include <vector>

#include "cli_common.hpp"

namespace {

const char* kUsage =
    "usage: deform-drop IN.obj -o DIR [--frames N] [--fps F] [--substeps K] [--drop-height H]\n"
    "                   [--stiffness S] [--integrator explicit|implicit] [--mode rigid|linear|quadratic]\n"
    "                   [--beta B] [--clusters lattice|kring] [--spacing S] [--half-width W] [--rings K]\n"
    "                   [--pin SEL] [--ground] [--friction F] [--damping D] [--mass area|uniform]\n"
    "                   [--iterations N] [--threads T]\n"
    "\n"
    "Drops IN.obj as a shape-matching soft body (Mueller et al. 2005; --integrator implicit:\n"
    "projective dynamics) and writes DIR/frame_0000.obj, ... (same faces, new positions);\n"
    "frame k is the state at time k/F. Lengths are in units of the mesh's bounding-box diagonal,\n"
    "which the simulation treats as 1 m (gravity 9.81 m/s^2).\n"
    "  --frames N        frames written, including the start (default 120)\n"
    "  --fps F           frames per second (default 60)\n"
    "  --substeps K      simulation steps per frame (default 4)\n"
    "  --drop-height H   start height of the lowest vertex above the ground (default 0.5)\n"
    "  --stiffness S     0..1, fraction of the goal offset applied per step (default 0.5);\n"
    "                    implicit: k = S / (1 - S) / dt^2, S capped at 0.999\n"
    "  --integrator I    explicit (default) or implicit (one CHOLMOD factor, 10 local/global\n"
    "                    iterations a step); lattice clusters couple every particle to its\n"
    "                    neighbours' cells, which makes the factor dense: prefer kring there\n"
    "  --mode M          rigid (default), linear or quadratic goals; --beta B blend (0.5)\n"
    "  --clusters C      lattice (default): one cluster per occupied cell of a lattice with\n"
    "                    spacing --spacing (0.1), holding the cells within --half-width (1);\n"
    "                    kring: one cluster per vertex, its --rings (2) mesh neighbourhood\n"
    "  --pin SEL         vertices held in place\n"
    "  --ground          collide with the ground plane; --friction F: Coulomb's mu (default 0.5)\n"
    "  --damping D       velocity decay rate in 1/s (default 0)\n"
    "  --mass M          area (default: a third of the adjacent triangles' area) or uniform\n"
    "  --iterations N    implicit local/global iterations per step (default 10)\n"
    "  --threads T       threads per step (default 1; 0: OpenMP's default); a mesh of a few\n"
    "                    thousand vertices steps in well under a millisecond, too little to share\n" DEFORM_CLI_SELECTION_HELP
    "A progress line per frame (time, energy: kinetic + elastic + gravity with mean particle mass 1,\n"
    "max speed, lowest y in input units) goes to stderr when it is a terminal or DEFORM_PROGRESS is set.\n";

struct Cli {
  std::string input, output, pin;
  int frames = 120, substeps = 4, half_width = 1, rings = 2, iterations = 10, threads = 1;
  double fps = 60, drop_height = 0.5, stiffness = 0.5, beta = 0.5, spacing = 0.1, friction = 0.5, damping = 0;
  bool ground = false, implicit = false, kring = false, uniform_mass = false;
  deform::ShapeMatchingMode mode = deform::ShapeMatchingMode::Rigid;
};

// Returns "" on success, "help", or the error.
std::string parse_cli(int argc, char** argv, Cli& cli) {
  for (cli::Args args(argc, argv); args.next();) {
    const std::string a = args.current();
    std::string v;
    // Read the option's value and check it; errors name the option and the value.
    auto real = [&](double lo, double hi, double& out, const char* what) -> std::string {
      if (!args.take(v)) return a + " needs a value (" + what + ")";
      return cli::parse_real(v, lo, hi, out) ? "" : cli::bad_value(a, v, what);
    };
    auto whole = [&](int lo, int hi, int& out, const char* what) -> std::string {
      if (!args.take(v)) return a + " needs a value (" + what + ")";
      return cli::parse_int(v, lo, hi, out) ? "" : cli::bad_value(a, v, what);
    };
    auto choice = [&](const char* first, const char* second, const char* third, int& out) -> std::string {
      if (!args.take(v)) return a + " needs a value";
      const char* names[] = {first, second, third};
      for (int k = 0; k < 3; ++k)
        if (names[k] && v == names[k]) {
          out = k;
          return "";
        }
      return a + ": unknown value '" + v + "' (expected " + first + ", " + second + (third ? ", " + std::string(third) : "") + ")";
    };
    std::string err;
    int pick = 0;
    if (a == "-h" || a == "--help") return "help";
    if (a == "-o") err = args.take(cli.output) ? "" : "-o needs a folder";
    else if (a == "--frames") err = whole(1, 1000000, cli.frames, "a whole number in [1, 1000000]");
    else if (a == "--fps") err = real(1e-3, 1e6, cli.fps, "a number in [0.001, 1e6]");
    else if (a == "--substeps") err = whole(1, 100000, cli.substeps, "a whole number in [1, 100000]");
    else if (a == "--drop-height") err = real(0, 1e6, cli.drop_height, "a number in [0, 1e6]");
    else if (a == "--stiffness") err = real(0, 1, cli.stiffness, "a number in [0, 1]");
    else if (a == "--beta") err = real(0, 1, cli.beta, "a number in [0, 1]");
    else if (a == "--spacing") err = real(1e-4, 1e3, cli.spacing, "a number in [1e-4, 1000]");
    else if (a == "--half-width") err = whole(0, 16, cli.half_width, "a whole number in [0, 16]");
    else if (a == "--rings") err = whole(0, 16, cli.rings, "a whole number in [0, 16]");
    else if (a == "--friction") err = real(0, 100, cli.friction, "a Coulomb coefficient in [0, 100]");
    else if (a == "--damping") err = real(0, 1e6, cli.damping, "a number in [0, 1e6]");
    else if (a == "--iterations") err = whole(1, 10000, cli.iterations, "a whole number in [1, 10000]");
    else if (a == "--threads") err = whole(0, 1024, cli.threads, "a whole number in [0, 1024]");
    else if (a == "--pin") err = args.take(cli.pin) ? "" : "--pin needs a selection";
    else if (a == "--ground") cli.ground = true;
    else if (a == "--integrator") err = choice("explicit", "implicit", nullptr, pick), cli.implicit = pick == 1;
    else if (a == "--clusters") err = choice("lattice", "kring", nullptr, pick), cli.kring = pick == 1;
    else if (a == "--mass") err = choice("area", "uniform", nullptr, pick), cli.uniform_mass = pick == 1;
    else if (a == "--mode") {
      err = choice("rigid", "linear", "quadratic", pick);
      cli.mode = pick == 0 ? deform::ShapeMatchingMode::Rigid
                           : pick == 1 ? deform::ShapeMatchingMode::Linear : deform::ShapeMatchingMode::Quadratic;
    } else err = args.positional(cli.input);
    if (!err.empty()) return err;
  }
  if (cli.input.empty()) return "no input file";
  if (cli.output.empty()) return "no output folder (-o DIR)";
  return "";
}

// A third of the area of each adjacent triangle (lumped), scaled to mean 1;
// vertices with no area (unreferenced, degenerate) get the smallest positive
// mass. Uniform when asked or when the mesh has no area at all.
Eigen::VectorXd vertex_masses(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F, bool uniform) {
  const Eigen::Index n = V.rows();
  Eigen::VectorXd m = Eigen::VectorXd::Zero(n);
  if (!uniform)
    for (Eigen::Index f = 0; f < F.rows(); ++f) {
      const Eigen::Vector3d p0 = V.row(F(f, 0)).transpose(), p1 = V.row(F(f, 1)).transpose(),
                            p2 = V.row(F(f, 2)).transpose();
      const double a = (p1 - p0).cross(p2 - p0).norm() / 6.0;  // a third of the triangle's area
      if (std::isfinite(a))
        for (int k = 0; k < 3; ++k) m(F(f, k)) += a;
    }
  double smallest = HUGE_VAL;
  for (Eigen::Index i = 0; i < n; ++i)
    if (m(i) > 0) smallest = std::min(smallest, m(i));
  if (!(smallest < HUGE_VAL)) return Eigen::VectorXd::Ones(n);
  for (Eigen::Index i = 0; i < n; ++i)
    if (!(m(i) > 0)) m(i) = smallest;
  return m * (double(n) / m.sum());
}

}  // namespace

int main(int argc, char** argv) {
  const char* prog = "deform-drop";
  Cli cli;
  const std::string cli_error = parse_cli(argc, argv, cli);
  if (cli_error == "help") {
    std::fputs(kUsage, stdout);
    return 0;
  }
  if (!cli_error.empty()) return cli::usage_error(prog, cli_error, kUsage);
  const auto t0 = cli::Clock::now();
  deform::ObjMesh mesh;
  if (!cli::load_mesh(prog, cli.input, mesh)) return 1;
  const Eigen::MatrixXd& V = mesh.V;
  const Eigen::MatrixXi& F = mesh.F;
  std::vector<int> pinned;
  const std::string sel_error = cli::select(cli.pin, V, pinned);
  if (!sel_error.empty()) return cli::usage_error(prog, "--pin: " + sel_error, kUsage);

  // Simulation frame: unit diagonal, ground at y = 0, lowest vertex at H.
  const Eigen::RowVector3d lo = V.colwise().minCoeff(), hi = V.colwise().maxCoeff();
  const double diag = (hi - lo).stableNorm();  // no overflow short of the extent's own
  if (!std::isfinite(diag))
    return cli::failure(prog, cli.input + ": the bounding box is too large (its diagonal overflows)");
  if (!(diag > 0)) return cli::failure(prog, cli.input + ": the vertices span no volume (all at one point)");
  const Eigen::RowVector3d origin(lo(0), lo(1) - cli.drop_height * diag, lo(2));
  const Eigen::MatrixXd X0 = (V.rowwise() - origin) / diag;

  const double dt = 1.0 / (cli.fps * double(cli.substeps));
  deform::ShapeMatchingOptions opt;
  opt.integrator = cli.implicit ? deform::ShapeMatchingIntegrator::Implicit : deform::ShapeMatchingIntegrator::Explicit;
  // Implicit k from the single-cluster equivalence alpha = k dt^2 / (1 + k dt^2).
  const double alpha = cli.implicit ? std::min(cli.stiffness, 0.999) : cli.stiffness;
  opt.stiffness = cli.implicit ? alpha / (1 - alpha) / (dt * dt) : alpha;
  opt.mode = cli.mode;
  opt.beta = cli.beta;
  opt.ground = cli.ground;
  opt.friction = cli.friction;
  opt.damping = cli.damping;
  opt.max_iterations = cli.iterations;
  opt.threads = cli.threads;

  const Eigen::VectorXd masses = vertex_masses(V, F, cli.uniform_mass);
  deform::ShapeMatchingImplicit<double, 3> sim;
  if (cli.kring) {
    std::vector<std::vector<int>> clusters;
    const deform::Status s = deform::kring_clusters(F, static_cast<int>(V.rows()), cli.rings, clusters);
    if (!s.ok()) return cli::failure(prog, "k-ring clusters: " + s.message());
    sim.compute(X0, masses, clusters, opt);
  } else {
    sim.compute_lattice(X0, masses, cli.spacing, cli.half_width, opt);
  }
  if (!sim.info().ok()) return cli::failure(prog, "shape matching setup: " + sim.info().message());
  for (int i : pinned) sim.pin(i);  // indices come from the selection: always in range
  std::fprintf(stderr, "%d particles, %d clusters (%s%s), %zu pinned, dt %.4g s\n", sim.num_particles(),
               sim.num_clusters(), cli.kring ? "k-ring" : "lattice",
               sim.uses_fast_summation() ? ", fast summation" : "", pinned.size(), dt);

  std::error_code ec;
  std::filesystem::create_directories(cli.output, ec);
  if (ec) return cli::failure(prog, "cannot create the folder '" + cli.output + "': " + ec.message());
  const bool progress = cli::progress_wanted();
  Eigen::MatrixXd frame(V.rows(), 3);
  double step_seconds = 0;
  long long steps = 0;
  for (int k = 0; k < cli.frames; ++k) {
    if (k > 0)
      for (int s = 0; s < cli.substeps; ++s, ++steps) {
        const auto ts = cli::Clock::now();
        const deform::ShapeMatchingStepResult r = sim.step(dt);
        step_seconds += cli::seconds_since(ts);
        if (!r.status.ok())
          return cli::failure(prog, "step " + std::to_string(steps) + " (frame " + std::to_string(k) + "): " + r.status.message());
      }
    if (k == 0) frame = V;  // bit-exact start
    else frame = (sim.positions() * diag).rowwise() + origin;
    char name[32];
    std::snprintf(name, sizeof name, "frame_%04d.obj", k);
    const std::string path = (std::filesystem::path(cli.output) / name).string();
    const deform::Status wrote = deform::write_obj(path, frame, F);
    if (!wrote.ok()) return cli::failure(prog, wrote.message());
    if (progress) {
      const double vmax = sim.velocities().rowwise().norm().maxCoeff();
      std::fprintf(stderr, "frame %4d  t %.3f s  energy %.6g  max speed %.4g m/s  lowest y %.4g\n", k, k / cli.fps,
                   sim.energy(), vmax, frame.col(1).minCoeff());
    }
  }
  std::fprintf(stderr, "%d frames, %d particles, %d clusters, %lld steps, %.4f ms per step; wrote %s/frame_0000.obj.. (total %.3f s)\n",
               cli.frames, sim.num_particles(), sim.num_clusters(), steps,
               steps ? 1e3 * step_seconds / double(steps) : 0.0, cli.output.c_str(), cli::seconds_since(t0));
  if (cli.implicit)  // the factor's size explains the cost of a step
    std::fprintf(stderr, "implicit: %d factorization(s), %.3g nonzeros in L\n", sim.diagnostics().factorizations,
                 sim.diagnostics().factor_nonzeros);
  return 0;
}
