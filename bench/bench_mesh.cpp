// Mesh generator speed at about 1M vertices (the issue asks for "well under a
// second"), against allocating and zero-filling outputs of the same size
// (the least any generator must do). Output: bench_mesh.csv in --out DIR.
#include <deform/mesh/generators.hpp>

#include <cstdio>
#include <filesystem>
#include <functional>

#include "bench_common.hpp"

int main(int argc, char** argv) {
  const bench::Args args = bench::parse_args(argc, argv);
  const int s = args.quick() ? 300 : args.full() ? 2000 : 1000;  // ~s^2 vertices
  const int repeats = args.quick() ? 3 : 5;
  std::printf("# %s\n", bench::machine_description().c_str());
  deform::mesh::GeneratorOptions jit;
  jit.jitter = 0.2;
  jit.flip_fraction = 0.3;
  const int sub = args.quick() ? 7 : args.full() ? 10 : 9;  // icosphere levels
  const int c = static_cast<int>(std::cbrt(static_cast<double>(s) * s));  // tet box cells per side

  struct Case {
    const char* name;
    std::function<void(Eigen::MatrixXd&, Eigen::MatrixXi&)> run;
  };
  const Case cases[] = {
      {"grid", [&](auto& V, auto& F) { deform::mesh::make_grid(s - 1, s - 1, 1, 1, V, F); }},
      {"grid_jitter_flip", [&](auto& V, auto& F) { deform::mesh::make_grid(s - 1, s - 1, 1, 1, V, F, jit); }},
      {"tube", [&](auto& V, auto& F) { deform::mesh::make_tube(s, s - 1, 0.1, 1, V, F); }},
      {"torus_jitter_flip", [&](auto& V, auto& F) { deform::mesh::make_torus(s, s, 1, 0.3, V, F, jit); }},
      {"icosphere", [&](auto& V, auto& F) { deform::mesh::make_icosphere(sub, 1, V, F); }},
      {"tet_box", [&](auto& V, auto& F) { deform::mesh::make_tet_box(c - 1, c - 1, c - 1, 1, 1, 1, V, F); }},
  };

  bench::Csv csv((std::filesystem::path(args.out) / "bench_mesh.csv").string(),
                 "case,vertices,elements,seconds,baseline_seconds,ratio_vs_zero_fill");
  std::printf("%-18s %10s %10s %10s %10s %8s\n", "case", "vertices", "elements", "seconds", "zero_fill", "ratio");
  for (const Case& k : cases) {
    Eigen::Index nv = 0, nf = 0, fc = 0;
    const double t = bench::median_time(repeats, [&] {
      Eigen::MatrixXd V;  // fresh outputs each run: allocation counts, as in the baseline
      Eigen::MatrixXi F;
      k.run(V, F);
      bench::do_not_optimize(V(0, 0));
      nv = V.rows(), nf = F.rows(), fc = F.cols();
    });
    const double t0 = bench::median_time(repeats, [&] {
      Eigen::MatrixXd V0 = Eigen::MatrixXd::Zero(nv, 3);
      Eigen::MatrixXi F0 = Eigen::MatrixXi::Zero(nf, fc);
      bench::do_not_optimize(V0(0, 0));
      bench::do_not_optimize(F0(0, 0));
    });
    std::printf("%-18s %10ld %10ld %10.4f %10.4f %8.1f\n", k.name, static_cast<long>(nv), static_cast<long>(nf), t,
                t0, t / t0);
    csv.row(k.name, nv, nf, t, t0, t / t0);
  }
  return 0;
}
