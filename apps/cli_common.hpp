// Helpers shared by the command-line programs in apps/: argument reading,
// number parsing, vertex selections, mesh loading and progress switches.
// Not part of the library (it prints); header only so each app stays one file.
#pragma once

#include <deform/io/obj.hpp>
#include <deform/mesh/checks.hpp>

#include <Eigen/Core>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <sstream>
#include <string>
#include <unistd.h>
#include <utility>
#include <vector>

namespace cli {

/// Help text for selections, for the apps' usage strings.
#define DEFORM_CLI_SELECTION_HELP                                                            \
  "SEL: 'x<0.1' (coordinate normalised to the bounding box, 0..1), 'abs:y>=2.5' (raw\n"    \
  "coordinate), '0,5,10-20' (0-based vertex indices); join rules with '&'.\n"

/// Walks argv; `take` reads the value after the current option.
class Args {
 public:
  Args(int argc, char** argv) : argc_(argc), argv_(argv) {}
  bool next() { return ++i_ < argc_; }
  const char* current() const { return argv_[i_]; }
  bool take(std::string& v) {
    if (i_ + 1 >= argc_) return false;
    v = argv_[++i_];
    return true;
  }
  /// For an argument no option claimed: the input file, unless it looks like
  /// an option or a second input. Returns an error or "".
  std::string positional(std::string& input) const {
    const std::string a = current();
    if (!a.empty() && a[0] == '-') return "unknown option '" + a + "'";
    if (!input.empty()) return "more than one input file ('" + input + "', '" + a + "')";
    input = a;
    return "";
  }

 private:
  int argc_;
  char** argv_;
  int i_ = 0;
};

/// "a,b,c" with exactly `count` numbers.
inline bool parse_numbers(const std::string& s, int count, double* out) {
  std::istringstream in(s);
  for (int i = 0; i < count; ++i) {
    if (!(in >> out[i])) return false;
    if (i + 1 < count && in.get() != ',') return false;
  }
  return in.peek() == EOF;
}

/// A whole number in [lo, hi].
inline bool parse_int(const std::string& s, int lo, int hi, int& out) {
  double n = 0;
  if (!parse_numbers(s, 1, &n) || !(n >= lo && n <= hi) || n != static_cast<int>(n)) return false;
  out = static_cast<int>(n);
  return true;
}

/// A finite number in [lo, hi].
inline bool parse_real(const std::string& s, double lo, double hi, double& out) {
  double x = 0;
  if (!parse_numbers(s, 1, &x) || !(x >= lo && x <= hi)) return false;
  out = x;
  return true;
}

/// Error text for a bad option value: "--opt: 'v' is not what".
inline std::string bad_value(const std::string& option, const std::string& value, const std::string& what) {
  return option + ": '" + value + "' is not " + what;
}

/// One selection rule as a predicate on vertex i. Returns an error or "".
inline std::string parse_rule(const std::string& rule, const Eigen::MatrixXd& V, std::function<bool(int)>& pred) {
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

/// Vertices matching every '&'-joined rule of `sel` (empty sel: none).
/// Returns an error or "" (a selection that matches nothing is an error).
inline std::string select(const std::string& sel, const Eigen::MatrixXd& V, std::vector<int>& out) {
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

using Clock = std::chrono::steady_clock;
inline double seconds_since(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

/// Live progress lines: on when stderr is a terminal or DEFORM_PROGRESS is set.
inline bool progress_wanted() { return isatty(fileno(stderr)) || std::getenv("DEFORM_PROGRESS"); }

/// Prints "prog: message" and the usage to stderr; returns exit code 2.
inline int usage_error(const char* prog, const std::string& message, const char* usage) {
  std::fprintf(stderr, "%s: %s\n\n%s", prog, message.c_str(), usage);
  return 2;
}

/// Prints "prog: message"; returns exit code 1 (a failed file or solve).
inline int failure(const char* prog, const std::string& message) {
  std::fprintf(stderr, "%s: %s\n", prog, message.c_str());
  return 1;
}

/// Reads an OBJ and prints what it holds (and any mesh problems) to stderr.
/// On failure prints "prog: <the reader's message, naming file and line>"
/// and returns false.
inline bool load_mesh(const char* prog, const std::string& path, deform::ObjMesh& mesh) {
  const auto t0 = Clock::now();
  deform::ObjReadInfo info;
  const deform::Status read = deform::read_obj(path, mesh, &info);
  if (!read.ok()) {
    failure(prog, read.message());  // names the file and line
    return false;
  }
  std::fprintf(stderr, "read %s: %lld vertices, %lld triangles (%lld polygons split) in %.3f s\n", path.c_str(),
               info.vertices, info.triangles, info.polygons_split, seconds_since(t0));
  if (mesh.V.rows() == 0) {  // every rule and bound below needs a vertex
    failure(prog, path + ": no vertices");
    return false;
  }
  const deform::mesh::MeshReport report = deform::mesh::check_mesh(mesh.V, mesh.F);
  if (!report.non_manifold.empty() || !report.degenerate.empty() || report.components > 1 ||
      !report.unreferenced.empty())
    std::fprintf(stderr, "note: %d components, %zu non-manifold edges, %zu degenerate faces, %zu unreferenced vertices\n",
                 report.components, report.non_manifold.size(), report.degenerate.size(), report.unreferenced.size());
  return true;
}

}  // namespace cli
