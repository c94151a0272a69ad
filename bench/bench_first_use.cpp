// What a user sees first: one compute() and one solve (ARAP, 10 iterations)
// or one compute() and 10 steps (explicit shape matching), each in a fresh
// process, with the default threading against one thread and against the
// default threading with OPENBLAS_NUM_THREADS=1, on an idle machine and with
// one busy spin loop per core.
//
//   bench_first_use [--quick|--full] [--out DIR] [--scene KIND:SCENE]...
//                                                   driver: writes DIR/first_use.csv
//                                                   (--scene: only these, e.g. arap:grid:6000)
//   bench_first_use --one arap|sm SCENE default|1    one fresh run: prints one CSV row
//   bench_first_use --dump SCENE OUT.obj             writes a generated scene's mesh
//
// SCENE: an OBJ path, grid:N or tube:N (ARAP, about N vertices) or cube:N
// (shape matching, a lattice block of about N particles).
#include <deform/arap.hpp>
#include <deform/io/obj.hpp>
#include <deform/mesh/generators.hpp>
#include <deform/shape_matching.hpp>

#include <Eigen/Geometry>

#include <csignal>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>
#include <sys/wait.h>
#include <unistd.h>
#include <vector>

#include "bench_common.hpp"
#include "bench_handles.hpp"

namespace {

constexpr int kRepeats = 7;      // fresh processes per configuration (median; the issue asks for 5 or more)
constexpr int kArapIterations = 10;
constexpr int kSteps = 10;

bool scene_mesh(const std::string& scene, Eigen::MatrixXd& V, Eigen::MatrixXi& F) {
  const auto colon = scene.find(':');
  if (colon == std::string::npos) return deform::read_obj(scene, V, F).ok();
  const std::string kind = scene.substr(0, colon);
  const double n = std::stod(scene.substr(colon + 1));
  if (kind == "grid") {  // 4:1 strip, bent out of its plane
    const int ny = std::max(2, static_cast<int>(std::sqrt(n / 4)));
    deform::mesh::make_grid(4 * ny, ny, 4.0, 1.0, V, F);
    return true;
  }
  if (kind == "tube") {  // radius 0.5, length 4: n_along = 4 n_around / pi
    const int around = std::max(6, static_cast<int>(std::sqrt(n * 3.14159 / 4)));
    deform::mesh::make_tube(around, std::max(2, static_cast<int>(n / around)), 0.5, 4.0, V, F);
    return true;
  }
  return false;
}

int run_one(const std::string& kind, const std::string& scene, const std::string& threads) {
  const bool one = threads == "1";
  if (kind == "arap") {
    Eigen::MatrixXd V, P;
    Eigen::MatrixXi F;
    if (!scene_mesh(scene, V, F)) return 2;
    std::vector<int> h;
    bench::cli_handles(V, h, P);
    deform::ArapOptions o;  // the defaults, but a fixed iteration count, as libigl's peer runs
    o.max_iterations = kArapIterations;
    o.tolerance = 0;
    o.displacement_tolerance = 0;
    if (one) o.parallel = false;
    const auto t0 = bench::Clock::now();
    deform::ArapSolver<double, 3> solver;
    solver.compute(V, F, h, o);
    const double compute = bench::seconds_since(t0);
    if (!solver.info().ok()) return 3;
    Eigen::MatrixXd U = V;
    const auto t1 = bench::Clock::now();
    const auto r = solver.solve(P, U);
    const double solve = bench::seconds_since(t1);
    if (!r.status.ok()) return 4;
    std::printf("%ld,%.6g,%.6g,%d\n", static_cast<long>(V.rows()), compute, solve, r.iterations);
    return 0;
  }
  if (kind == "sm") {
    const int side = std::max(2, static_cast<int>(std::lround(std::cbrt(std::stod(scene.substr(scene.find(':') + 1))))));
    const double h = 1.0 / side;
    const Eigen::MatrixXd X = deform::lattice_points<3>(Eigen::Vector3i(side, side, side), h);
    deform::ShapeMatchingOptions o;  // explicit, default threads
    o.threads = one ? 1 : 0;
    const auto t0 = bench::Clock::now();
    deform::ShapeMatching<double, 3> body;
    body.compute_lattice(X, Eigen::VectorXd::Ones(X.rows()), h, 1, o);
    const double compute = bench::seconds_since(t0);
    if (!body.info().ok()) return 3;
    const auto t1 = bench::Clock::now();
    for (int s = 0; s < kSteps; ++s)
      if (!body.step(1.0 / 60).status.ok()) return 4;
    std::printf("%ld,%.6g,%.6g,%d\n", static_cast<long>(X.rows()), compute, bench::seconds_since(t1), kSteps);
    return 0;
  }
  return 2;
}

/// Runs this binary with args in a fresh process (with the environment
/// setting `env`, NAME=VALUE, if given); returns its stdout.
std::string fresh(const std::vector<std::string>& args, const char* env = nullptr) {
  int pipefd[2];
  if (pipe(pipefd) != 0) return "";
  const pid_t pid = fork();
  if (pid == 0) {
    dup2(pipefd[1], 1);
    close(pipefd[0]);
    if (env) putenv(const_cast<char*>(env));
    std::vector<char*> argv;
    static char self[] = "/proc/self/exe";
    argv.push_back(self);
    for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    execv("/proc/self/exe", argv.data());
    _exit(127);
  }
  close(pipefd[1]);
  std::string out;
  char buf[256];
  for (ssize_t n; (n = read(pipefd[0], buf, sizeof buf)) > 0;) out.append(buf, static_cast<std::size_t>(n));
  close(pipefd[0]);
  int status = 0;
  waitpid(pid, &status, 0);
  return WIFEXITED(status) && WEXITSTATUS(status) == 0 ? out : "";
}

/// One busy spin loop per core, as a compiler or a viewer would keep them.
struct Spinners {
  std::vector<pid_t> pids;
  explicit Spinners(int n) {
    for (int i = 0; i < n; ++i) {
      const pid_t p = fork();
      if (p == 0) {
        volatile unsigned long x = 0;
        for (;;) x = x + 1;
      }
      pids.push_back(p);
    }
    usleep(100000);
  }
  ~Spinners() {
    for (pid_t p : pids) kill(p, SIGKILL);
    for (pid_t p : pids) waitpid(p, nullptr, 0);
  }
};

}  // namespace

int main(int argc, char** argv) {
  if (argc >= 5 && std::strcmp(argv[1], "--one") == 0) return run_one(argv[2], argv[3], argv[4]);
  if (argc >= 4 && std::strcmp(argv[1], "--dump") == 0) {
    Eigen::MatrixXd V;
    Eigen::MatrixXi F;
    return scene_mesh(argv[2], V, F) && deform::write_obj(argv[3], V, F).ok() ? 0 : 1;
  }
  std::vector<std::pair<std::string, std::string>> scenes;  // (kind, scene)
  std::vector<char*> rest{argv[0]};
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--scene") == 0 && i + 1 < argc) {
      const std::string ks = argv[++i];
      const auto colon = ks.find(':');
      if (colon != std::string::npos) scenes.push_back({ks.substr(0, colon), ks.substr(colon + 1)});
    } else {
      rest.push_back(argv[i]);
    }
  }
  const bench::Args args = bench::parse_args(static_cast<int>(rest.size()), rest.data());
  const std::string meshes = DEFORM_SHARED_MESHES;
  const bool chosen = !scenes.empty();
  for (const char* m : {"spot", "teapot", "nefertiti"}) {
    const std::string path = meshes + "/" + m + ".obj";
    if (!chosen && access(path.c_str(), R_OK) == 0 && (!args.quick() || std::string(m) == "spot"))
      scenes.push_back({"arap", path});
  }
  std::vector<int> sizes = {1000, 10000, 100000};
  if (args.quick()) sizes = {1000};
  if (args.full()) sizes.push_back(1000000);
  if (chosen) sizes.clear();
  for (int n : sizes) scenes.push_back({"arap", "grid:" + std::to_string(n)});
  for (int n : sizes) scenes.push_back({"arap", "tube:" + std::to_string(n)});
  for (int n : sizes) scenes.push_back({"sm", "cube:" + std::to_string(n)});
  const int cores = static_cast<int>(sysconf(_SC_NPROCESSORS_ONLN));
  bench::Csv csv(args.out + "/first_use.csv",
                 "kind,scene,vertices,load,threads,compute_s,solve_s,iterations,repeats");
  std::printf("# %s\n", bench::machine_description().c_str());
  std::printf("%-5s %-28s %8s %-5s %11s %11s %11s %11s %11s %11s\n", "kind", "scene", "n", "load", "compute 1t",
              "default/1t", "default/b1", "solve 1t", "default/1t", "default/b1");
  for (const auto& [kind, scene] : scenes) {
    for (const bool busy : {false, true}) {
      // [threads default, 1, default with OPENBLAS_NUM_THREADS=1][compute, solve]
      double median[3][2] = {};
      long n = 0;
      int iterations = 0;
      std::vector<double> c[3], s[3];
      static char blas_one[] = "OPENBLAS_NUM_THREADS=1";
      for (int r = 0; r < kRepeats; ++r)
        for (int t = 0; t < 3; ++t) {  // interleaved, so that drift reaches all alike
          std::string out;
          {
            const Spinners load(busy ? cores : 0);
            out = fresh({"--one", kind, scene, t == 1 ? "1" : "default"}, t == 2 ? blas_one : nullptr);
          }
          double ci = 0, si = 0;
          if (std::sscanf(out.c_str(), "%ld,%lf,%lf,%d", &n, &ci, &si, &iterations) != 4) {
            std::fprintf(stderr, "bench_first_use: %s %s failed\n", kind.c_str(), scene.c_str());
            return 1;
          }
          c[t].push_back(ci);
          s[t].push_back(si);
        }
      const char* label[3] = {"default", "1", "default_blas1"};
      for (int t = 0; t < 3; ++t) {
        median[t][0] = bench::median(c[t]);
        median[t][1] = bench::median(s[t]);
        csv.row(kind, scene.substr(scene.find_last_of('/') + 1), n, busy ? "busy" : "idle", label[t], median[t][0],
                median[t][1], iterations, kRepeats);
      }
      std::printf("%-5s %-28s %8ld %-5s %10.4fs %11.3f %11.3f %10.4fs %11.3f %11.3f\n", kind.c_str(),
                  scene.substr(scene.find_last_of('/') + 1).c_str(), n, busy ? "busy" : "idle", median[1][0],
                  median[0][0] / median[1][0], median[0][0] / median[2][0], median[1][1],
                  median[0][1] / median[1][1], median[0][1] / median[2][1]);
      std::fflush(stdout);
    }
  }
  return 0;
}
