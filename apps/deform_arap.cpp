// deform-arap: as-rigid-as-possible deformation of any OBJ from the command line.
//
//   deform-arap in.obj --fix "y<0.1" --move "y>0.9" --by 0,0.2,0 [--rotate 1,0,0,45]
//               [--energy spokes|spokes-and-rims|elements] [--iterations N]
//               [--tolerance T] [--displacement D] [--max-seconds S]
//               [--acceleration none|anderson|lbfgs|nesterov] [--unhandled follow|keep|error] -o out.obj
//
// Selections: "x<0.1", "y>=0.9", "z<0.5" compare a coordinate normalised to the
// bounding box (0 = min, 1 = max); "abs:x<1.5" compares the raw coordinate;
// "3,7,10-20" lists 0-based vertex indices. Several rules are joined with '&'.
#include <deform/arap.hpp>

#include <Eigen/Geometry>

#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "cli_common.hpp"

namespace {

const char* kUsage =
    "usage: deform-arap IN.obj --fix SEL [--move SEL --by DX,DY,DZ [--rotate AX,AY,AZ,DEG]]\n"
    "                   [--energy spokes|spokes-and-rims|elements] [--iterations N]\n"
    "                   [--tolerance T] [--displacement D] [--max-seconds S]\n"
    "                   [--acceleration none|anderson|lbfgs|nesterov] [--unhandled follow|keep|error] -o OUT.obj\n"
    "\n"
    "Deforms IN.obj as rigidly as possible: the --fix vertices stay, the --move vertices are\n"
    "rotated about their centroid by --rotate (axis, degrees), then translated by --by.\n"
    "  --iterations N    iteration cap (default 200)\n"
    "  --displacement D  stop when an iteration moves no vertex more than D times the bounding-box\n"
    "                    diagonal (default 1e-4; 0: off)\n"
    "  --tolerance T     stop when the energy drops by less than T (relative) in an iteration (default 1e-6)\n"
    "  --max-seconds S   stop after S seconds of solving (default: no limit)\n"
    "  --unhandled M     components without a handle: follow (default) the geometry nearest them\n"
    "                    rigidly, keep them in place (also --keep-unhandled), or error\n"
    DEFORM_CLI_SELECTION_HELP
    "Polygons are fan-triangulated; vertices that no face uses are written back unchanged.\n";

struct Cli {
  std::string input, output, fix, move;
  Eigen::Vector3d by = Eigen::Vector3d::Zero();
  Eigen::Vector4d rotate = Eigen::Vector4d(1, 0, 0, 0);
  deform::ArapOptions options;
};

// Returns an empty string on success, else the error.
std::string parse_cli(int argc, char** argv, Cli& cli) {
  cli.options.max_iterations = 200;
  for (cli::Args args(argc, argv); args.next();) {
    const std::string a = args.current();
    std::string v;
    if (a == "-h" || a == "--help") return "help";
    if (a == "--fix") {
      if (!args.take(cli.fix)) return "--fix needs a selection";
    } else if (a == "--move") {
      if (!args.take(cli.move)) return "--move needs a selection";
    } else if (a == "--by") {
      if (!args.take(v) || !cli::parse_numbers(v, 3, cli.by.data())) return "--by needs DX,DY,DZ";
    } else if (a == "--rotate") {
      if (!args.take(v) || !cli::parse_numbers(v, 4, cli.rotate.data())) return "--rotate needs AX,AY,AZ,DEG";
      // scaled before normalising: a norm of (1e200, 0, 0) overflows
      const double big = cli.rotate.head<3>().cwiseAbs().maxCoeff();
      if (!(big > 0)) return "--rotate: the axis is zero";
      cli.rotate.head<3>() = (cli.rotate.head<3>() / big).normalized();
    } else if (a == "--energy") {
      if (!args.take(v)) return "--energy needs a name";
      if (v == "spokes") cli.options.energy = deform::ArapEnergy::Spokes;
      else if (v == "spokes-and-rims") cli.options.energy = deform::ArapEnergy::SpokesAndRims;
      else if (v == "elements") cli.options.energy = deform::ArapEnergy::Elements;
      else return "--energy: unknown energy '" + v + "'";
    } else if (a == "--iterations") {
      if (!args.take(v) || !cli::parse_int(v, 1, 1000000, cli.options.max_iterations))
        return "--iterations needs a whole number >= 1";
    } else if (a == "--displacement") {
      if (!args.take(v) || !cli::parse_real(v, 0, HUGE_VAL, cli.options.displacement_tolerance))
        return "--displacement needs a number >= 0";
    } else if (a == "--max-seconds") {
      if (!args.take(v) || !cli::parse_real(v, 0, HUGE_VAL, cli.options.max_seconds))
        return "--max-seconds needs a number >= 0";
    } else if (a == "--unhandled") {
      if (!args.take(v)) return "--unhandled needs follow, keep or error";
      if (v == "follow") cli.options.unhandled_components = deform::ArapUnhandledComponents::FollowNearest;
      else if (v == "keep") cli.options.unhandled_components = deform::ArapUnhandledComponents::KeepInPlace;
      else if (v == "error") cli.options.unhandled_components = deform::ArapUnhandledComponents::Error;
      else return "--unhandled: unknown mode '" + v + "' (expected follow, keep or error)";
    } else if (a == "--tolerance") {
      if (!args.take(v) || !cli::parse_real(v, 0, HUGE_VAL, cli.options.tolerance))
        return "--tolerance needs a number >= 0";
    } else if (a == "--acceleration") {
      if (!args.take(v)) return "--acceleration needs a name";
      if (v == "none") cli.options.acceleration = deform::ArapAcceleration::None;
      else if (v == "anderson") cli.options.acceleration = deform::ArapAcceleration::Anderson;
      else if (v == "lbfgs") cli.options.acceleration = deform::ArapAcceleration::Lbfgs;
      else if (v == "nesterov") cli.options.acceleration = deform::ArapAcceleration::Nesterov;
      else return "--acceleration: unknown method '" + v + "'";
    } else if (a == "--keep-unhandled") {
      cli.options.unhandled_components = deform::ArapUnhandledComponents::KeepInPlace;
    } else if (a == "-o") {
      if (!args.take(cli.output)) return "-o needs a file name";
    } else {
      const std::string err = args.positional(cli.input);
      if (!err.empty()) return err;
    }
  }
  if (cli.input.empty()) return "no input file";
  if (cli.output.empty()) return "no output file (-o OUT.obj)";
  if (cli.fix.empty() && cli.move.empty()) return "nothing to hold: give --fix and/or --move";
  return "";
}

}  // namespace

int main(int argc, char** argv) {
  Cli cli;
  const std::string cli_error = parse_cli(argc, argv, cli);
  if (cli_error == "help") {
    std::fputs(kUsage, stdout);
    return 0;
  }
  if (!cli_error.empty()) return cli::usage_error("deform-arap", cli_error, kUsage);
  const auto t0 = cli::Clock::now();
  deform::ObjMesh mesh;
  if (!cli::load_mesh("deform-arap", cli.input, mesh)) return 1;
  const Eigen::MatrixXd& V = mesh.V;
  const Eigen::MatrixXi& F = mesh.F;

  std::vector<int> fixed, moved;
  std::string err = cli::select(cli.fix, V, fixed);
  if (err.empty()) err = cli::select(cli.move, V, moved);
  if (!err.empty()) return cli::usage_error("deform-arap", err, kUsage);
  std::vector<int> handles = fixed;
  std::vector<char> is_fixed(static_cast<size_t>(V.rows()), 0);
  for (int i : fixed) is_fixed[static_cast<size_t>(i)] = 1;
  for (int i : moved)
    if (!is_fixed[static_cast<size_t>(i)]) handles.push_back(i);

  // Targets: fixed stay; moved are rotated about their centroid, then translated.
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  for (int i : moved) centroid += V.row(i).transpose();
  if (!moved.empty()) centroid /= static_cast<double>(moved.size());
  const Eigen::Matrix3d R =
      Eigen::AngleAxisd(cli.rotate[3] * M_PI / 180.0, cli.rotate.head<3>().normalized()).toRotationMatrix();
  Eigen::MatrixXd targets(static_cast<Eigen::Index>(handles.size()), 3);
  for (size_t k = 0; k < handles.size(); ++k) {
    const Eigen::Vector3d v = V.row(handles[k]).transpose();
    const Eigen::Vector3d target = k < fixed.size() ? v : Eigen::Vector3d(R * (v - centroid) + centroid + cli.by);
    targets.row(static_cast<Eigen::Index>(k)) = target.transpose();
  }
  std::fprintf(stderr, "handles: %zu fixed, %zu moved\n", fixed.size(), handles.size() - fixed.size());

  if (cli::progress_wanted())
    cli.options.on_iteration = [](int iteration, double energy, double seconds) {
      std::fprintf(stderr, "iteration %4d  energy %.9g  time %.3f s\n", iteration, energy, seconds);
      return true;
    };
  const auto tc = cli::Clock::now();
  deform::ArapSolver<double, 3> solver;
  solver.compute(V, F, handles, cli.options);
  if (!solver.info().ok()) return cli::failure("deform-arap", solver.info().message());
  std::fprintf(stderr, "precompute: %.3f s (%d unknown vertices, %s factor)\n", cli::seconds_since(tc),
               solver.diagnostics().free_vertices, solver.diagnostics().supernodal ? "supernodal" : "simplicial");
  if (solver.diagnostics().following_components > 0 || solver.diagnostics().kept_components > 0)
    std::fprintf(stderr, "components without handles: %d followed the geometry nearest them, %d kept in place\n",
                 solver.diagnostics().following_components, solver.diagnostics().kept_components);
  if (solver.diagnostics().unreferenced_vertices > 0)
    std::fprintf(stderr, "%d vertices used by no face: written back unchanged\n", solver.diagnostics().unreferenced_vertices);

  Eigen::MatrixXd U = V;
  const deform::ArapResult result = solver.solve(targets, U);
  if (!result.status.ok()) return cli::failure("deform-arap", result.status.message());

  const deform::Status wrote = deform::write_obj(cli.output, U, F);
  if (!wrote.ok()) return cli::failure("deform-arap", wrote.message());
  const char* why = "stopped at the iteration cap";
  switch (result.stop) {
    case deform::ArapStop::DisplacementTolerance: why = "converged: the last iteration moved no vertex visibly"; break;
    case deform::ArapStop::EnergyTolerance: why = "converged: the energy stopped dropping"; break;
    case deform::ArapStop::TimeBudget: why = "stopped at the time limit"; break;
    case deform::ArapStop::Callback: why = "stopped by the progress callback"; break;
    case deform::ArapStop::NothingToSolve: why = "nothing to solve"; break;
    case deform::ArapStop::IterationCap: break;
  }
  std::fprintf(stderr, "%d iterations (%s; largest move %.2g of the diagonal), energy %.6g -> %.6g, solve %.3f s; wrote %s (total %.3f s)\n",
               result.iterations, why, result.displacement, result.initial_energy,
               result.energy, result.time_history.empty() ? 0.0 : result.time_history.back(),
               cli.output.c_str(), cli::seconds_since(t0));
  return 0;
}
