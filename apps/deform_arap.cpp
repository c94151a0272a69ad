// deform-arap: as-rigid-as-possible deformation of any OBJ from the command line.
//
//   deform-arap in.obj --fix "y<0.1" --move "y>0.9" --by 0,0.2,0 [--rotate 1,0,0,45]
//               [--energy spokes|spokes-and-rims|elements] [--iterations N]
//               [--tolerance T] [--accelerate] [--keep-unhandled] -o out.obj
//
// Selections: "x<0.1", "y>=0.9", "z<0.5" compare a coordinate normalised to the
// bounding box (0 = min, 1 = max); "abs:x<1.5" compares the raw coordinate;
// "3,7,10-20" lists 0-based vertex indices. Several rules are joined with '&'.
#include <deform/arap.hpp>
#include <deform/io/obj.hpp>
#include <deform/mesh/checks.hpp>

#include <Eigen/Geometry>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <sstream>
#include <string>
#include <unistd.h>
#include <vector>

namespace {

const char* kUsage =
    "usage: deform-arap IN.obj --fix SEL [--move SEL --by DX,DY,DZ [--rotate AX,AY,AZ,DEG]]\n"
    "                   [--energy spokes|spokes-and-rims|elements] [--iterations N]\n"
    "                   [--tolerance T] [--accelerate] [--keep-unhandled] -o OUT.obj\n"
    "\n"
    "Deforms IN.obj as rigidly as possible: the --fix vertices stay, the --move vertices are\n"
    "rotated about their centroid by --rotate (axis, degrees), then translated by --by.\n"
    "SEL: 'x<0.1' (coordinate normalised to the bounding box, 0..1), 'abs:y>=2.5' (raw\n"
    "coordinate), '0,5,10-20' (0-based vertex indices); join rules with '&'.\n"
    "Polygons are fan-triangulated; components without a handle are an error unless\n"
    "--keep-unhandled, which leaves them in place.\n";

struct Cli {
  std::string input, output, fix, move;
  Eigen::Vector3d by = Eigen::Vector3d::Zero();
  Eigen::Vector4d rotate = Eigen::Vector4d(1, 0, 0, 0);
  deform::ArapOptions options;
};

bool parse_numbers(const std::string& s, int count, double* out) {
  std::istringstream in(s);
  for (int i = 0; i < count; ++i) {
    if (!(in >> out[i])) return false;
    if (i + 1 < count && in.get() != ',') return false;
  }
  return in.peek() == EOF;
}

// Returns an empty string on success, else the error.
std::string parse_cli(int argc, char** argv, Cli& cli) {
  cli.options.max_iterations = 50;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&](std::string& v) -> bool {
      if (i + 1 >= argc) return false;
      v = argv[++i];
      return true;
    };
    std::string v;
    if (a == "-h" || a == "--help") return "help";
    if (a == "--fix") {
      if (!value(cli.fix)) return "--fix needs a selection";
    } else if (a == "--move") {
      if (!value(cli.move)) return "--move needs a selection";
    } else if (a == "--by") {
      if (!value(v) || !parse_numbers(v, 3, cli.by.data())) return "--by needs DX,DY,DZ";
    } else if (a == "--rotate") {
      if (!value(v) || !parse_numbers(v, 4, cli.rotate.data())) return "--rotate needs AX,AY,AZ,DEG";
      if (cli.rotate.head<3>().norm() == 0) return "--rotate: the axis is zero";
    } else if (a == "--energy") {
      if (!value(v)) return "--energy needs a name";
      if (v == "spokes") cli.options.energy = deform::ArapEnergy::Spokes;
      else if (v == "spokes-and-rims") cli.options.energy = deform::ArapEnergy::SpokesAndRims;
      else if (v == "elements") cli.options.energy = deform::ArapEnergy::Elements;
      else return "--energy: unknown energy '" + v + "'";
    } else if (a == "--iterations") {
      double n = 0;
      if (!value(v) || !parse_numbers(v, 1, &n) || n < 1 || n > 1e6 || n != static_cast<int>(n))
        return "--iterations needs a whole number >= 1";
      cli.options.max_iterations = static_cast<int>(n);
    } else if (a == "--tolerance") {
      if (!value(v) || !parse_numbers(v, 1, &cli.options.tolerance) || cli.options.tolerance < 0)
        return "--tolerance needs a number >= 0";
    } else if (a == "--accelerate") {
      cli.options.acceleration = deform::ArapAcceleration::Anderson;
    } else if (a == "--keep-unhandled") {
      cli.options.unhandled_components = deform::UnhandledComponents::KeepInPlace;
    } else if (a == "-o") {
      if (!value(cli.output)) return "-o needs a file name";
    } else if (!a.empty() && a[0] == '-') {
      return "unknown option '" + a + "'";
    } else if (cli.input.empty()) {
      cli.input = a;
    } else {
      return "more than one input file ('" + cli.input + "', '" + a + "')";
    }
  }
  if (cli.input.empty()) return "no input file";
  if (cli.output.empty()) return "no output file (-o OUT.obj)";
  if (cli.fix.empty() && cli.move.empty()) return "nothing to hold: give --fix and/or --move";
  return "";
}

// One rule: a predicate on vertex i. Returns an error string or "".
std::string parse_rule(const std::string& rule, const Eigen::MatrixXd& V,
                       std::function<bool(int)>& pred) {
  if (rule.find_first_of("<>") == std::string::npos) {  // index list
    std::vector<std::pair<long, long>> ranges;
    std::istringstream in(rule);
    for (std::string tok; std::getline(in, tok, ',');) {
      char* end = nullptr;
      const long lo = std::strtol(tok.c_str(), &end, 10);
      long hi = lo;
      if (end == tok.c_str()) return "'" + tok + "' is not a vertex index";
      if (*end == '-') hi = std::strtol(end + 1, &end, 10);
      if (*end != '\0' || lo < 0 || hi < lo || hi >= V.rows())
        return "'" + tok + "' is not an index range within 0.." + std::to_string(V.rows() - 1);
      ranges.emplace_back(lo, hi);
    }
    pred = [ranges](int i) {
      for (const auto& r : ranges)
        if (i >= r.first && i <= r.second) return true;
      return false;
    };
    return "";
  }
  std::string r = rule;
  const bool absolute = r.rfind("abs:", 0) == 0;
  if (absolute) r = r.substr(4);
  if (r.size() < 3 || (r[0] != 'x' && r[0] != 'y' && r[0] != 'z'))
    return "'" + rule + "': a rule starts with x, y or z";
  const int axis = r[0] - 'x';
  const bool less = r[1] == '<';
  if (!less && r[1] != '>') return "'" + rule + "': expected < or > after the axis";
  const bool or_equal = r[2] == '=';
  double bound = 0;
  if (!parse_numbers(r.substr(or_equal ? 3 : 2), 1, &bound)) return "'" + rule + "': bad number";
  const double lo = V.col(axis).minCoeff(), extent = V.col(axis).maxCoeff() - lo;
  pred = [&V, axis, less, or_equal, bound, absolute, lo, extent](int i) {
    const double c = absolute ? V(i, axis) : (extent > 0 ? (V(i, axis) - lo) / extent : 0.0);
    return less ? (or_equal ? c <= bound : c < bound) : (or_equal ? c >= bound : c > bound);
  };
  return "";
}

std::string select(const std::string& sel, const Eigen::MatrixXd& V, std::vector<int>& out) {
  out.clear();
  if (sel.empty()) return "";
  std::vector<std::function<bool(int)>> preds;
  std::istringstream in(sel);
  for (std::string rule; std::getline(in, rule, '&');) {
    preds.emplace_back();
    const std::string err = parse_rule(rule, V, preds.back());
    if (!err.empty()) return err;
  }
  for (int i = 0; i < V.rows(); ++i) {
    bool all = true;
    for (const auto& p : preds) all = all && p(i);
    if (all) out.push_back(i);
  }
  if (out.empty()) return "selection '" + sel + "' matches no vertex";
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
  if (!cli_error.empty()) {
    std::fprintf(stderr, "deform-arap: %s\n\n%s", cli_error.c_str(), kUsage);
    return 2;
  }
  using Clock = std::chrono::steady_clock;
  const auto t0 = Clock::now();
  auto since = [](Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); };

  deform::ObjMesh mesh;
  deform::ObjReadInfo info;
  const deform::Status read = deform::read_obj(cli.input, mesh, &info);
  if (!read.ok()) {
    std::fprintf(stderr, "deform-arap: %s\n", read.message().c_str());
    return 1;
  }
  const Eigen::MatrixXd& V = mesh.V;
  const Eigen::MatrixXi& F = mesh.F;
  std::fprintf(stderr, "read %s: %lld vertices, %lld triangles (%lld polygons split) in %.3f s\n",
               cli.input.c_str(), info.vertices, info.triangles, info.polygons_split, since(t0));
  const deform::mesh::MeshReport report = deform::mesh::check_mesh(V, F);
  if (!report.non_manifold.empty() || !report.degenerate.empty() || report.components > 1 ||
      !report.unreferenced.empty())
    std::fprintf(stderr, "note: %d components, %zu non-manifold edges, %zu degenerate faces, %zu unreferenced vertices\n",
                 report.components, report.non_manifold.size(), report.degenerate.size(), report.unreferenced.size());

  std::vector<int> fixed, moved;
  std::string err = select(cli.fix, V, fixed);
  if (err.empty()) err = select(cli.move, V, moved);
  if (!err.empty()) {
    std::fprintf(stderr, "deform-arap: %s\n", err.c_str());
    return 2;
  }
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

  if (isatty(fileno(stderr)) || std::getenv("DEFORM_PROGRESS"))
    cli.options.on_iteration = [](int iteration, double energy, double seconds) {
      std::fprintf(stderr, "iteration %4d  energy %.9g  time %.3f s\n", iteration, energy, seconds);
      return true;
    };
  const auto tc = Clock::now();
  deform::ArapSolver<double, 3> solver;
  solver.compute(V, F, handles, cli.options);
  if (!solver.info().ok()) {
    std::fprintf(stderr, "deform-arap: %s\n", solver.info().message().c_str());
    return 1;
  }
  std::fprintf(stderr, "precompute: %.3f s (%d unknown vertices, %s factor)\n", since(tc),
               solver.free_vertices(), solver.is_supernodal() ? "supernodal" : "simplicial");

  Eigen::MatrixXd U = V;
  const deform::ArapResult result = solver.solve(targets, U);
  if (!result.status.ok()) {
    std::fprintf(stderr, "deform-arap: %s\n", result.status.message().c_str());
    return 1;
  }

  const deform::Status wrote = deform::write_obj(cli.output, U, F);
  if (!wrote.ok()) {
    std::fprintf(stderr, "deform-arap: %s\n", wrote.message().c_str());
    return 1;
  }
  std::fprintf(stderr, "%d iterations (%s), energy %.6g -> %.6g, solve %.3f s; wrote %s (total %.3f s)\n",
               result.iterations, result.converged ? "converged" : "iteration cap", result.initial_energy,
               result.energy, result.time_history.empty() ? 0.0 : result.time_history.back(),
               cli.output.c_str(), since(t0));
  return 0;
}
