// OBJ read/write throughput vs a plain read of the same file (`cat`-style:
// read(2) into a 1 MiB buffer, discarded). The file is read once before
// timing, so every variant sees a warm page cache; MB/s are of the file size.
// On a shared machine the wall times (medians) include time spent waiting
// for a core, so the mean CPU time per run is reported beside them.
// Output: bench_obj.csv in --out DIR.
#include <deform/io/obj.hpp>
#include <deform/mesh/generators.hpp>

#include <fcntl.h>
#include <unistd.h>

#include <cstdio>
#include <ctime>
#include <filesystem>
#include <utility>
#include <vector>

#include "bench_common.hpp"

namespace {

size_t plain_read(const std::string& path) {
  const int fd = ::open(path.c_str(), O_RDONLY);
  if (fd < 0) return 0;
  std::vector<char> buf(1 << 20);
  size_t total = 0;
  for (ssize_t n; (n = ::read(fd, buf.data(), buf.size())) > 0;) total += static_cast<size_t>(n);
  ::close(fd);
  bench::do_not_optimize(buf[0]);
  return total;
}

// Median wall time (bench::median_time) plus mean CPU seconds per run.
template <class F>
std::pair<double, double> wall_and_cpu(int repeats, F&& f) {
  const std::clock_t c0 = std::clock();
  const double wall = bench::median_time(repeats, f);
  return {wall, static_cast<double>(std::clock() - c0) / CLOCKS_PER_SEC / repeats};
}

}  // namespace

int main(int argc, char** argv) {
  const bench::Args args = bench::parse_args(argc, argv);
  // Torus with jitter: every coordinate has ~17 significant digits, as in
  // real exports written at full precision.
  const int n = args.quick() ? 300 : args.full() ? 2000 : 1000;  // n x n vertices
  const int repeats = args.quick() ? 3 : args.full() ? 7 : 5;
  std::printf("# %s\n", bench::machine_description().c_str());

  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  deform::mesh::GeneratorOptions opt;
  opt.jitter = 0.2;
  opt.flip_fraction = 0.3;
  deform::mesh::make_torus(n, n, 1.0, 0.3, V, F, opt);

  const std::string path = (std::filesystem::path(args.out) / "bench_obj_tmp.obj").string();
  deform::Status s;
  const auto t_write = wall_and_cpu(repeats, [&] { s = deform::write_obj(path, V, F); });
  if (!s.ok()) {
    std::fprintf(stderr, "write_obj failed: %s\n", s.to_string().c_str());
    return 1;
  }
  const double mb = static_cast<double>(std::filesystem::file_size(path)) / 1e6;
  plain_read(path);  // warm the page cache

  const auto t_plain = wall_and_cpu(repeats, [&] { bench::do_not_optimize(plain_read(path)); });
  Eigen::MatrixXd V2;
  Eigen::MatrixXi F2;
  const auto t_read = wall_and_cpu(repeats, [&] { s = deform::read_obj(path, V2, F2); });
  const bool same = s.ok() && V2 == V && F2 == F;
  deform::ObjMesh m;
  const auto t_read_mesh = wall_and_cpu(repeats, [&] { s = deform::read_obj(path, m); });

  bench::Csv csv((std::filesystem::path(args.out) / "bench_obj.csv").string(),
                 "case,vertices,faces,megabytes,wall_s,MB_per_s,wall_vs_plain_read,cpu_s,"
                 "MB_per_cpu_s,cpu_vs_plain_read");
  std::printf("%d vertices, %d faces, %.1f MB, exact round trip: %s\n", static_cast<int>(V.rows()),
              static_cast<int>(F.rows()), mb, same ? "yes" : "NO");
  std::printf("%-18s %8s %8s %10s %8s %10s %10s\n", "case", "wall_s", "MB/s", "wall/plain", "cpu_s",
              "MB/cpu_s", "cpu/plain");
  auto report = [&](const char* name, std::pair<double, double> t) {
    const double w = t.first, c = t.second;
    std::printf("%-18s %8.4f %8.1f %10.2f %8.4f %10.1f %10.2f\n", name, w, mb / w, w / t_plain.first, c, mb / c,
                c / t_plain.second);
    csv.row(name, V.rows(), F.rows(), mb, w, mb / w, w / t_plain.first, c, mb / c, c / t_plain.second);
  };
  report("plain_read", t_plain);
  report("read_obj_VF", t_read);
  report("read_obj_ObjMesh", t_read_mesh);
  report("write_obj", t_write);
  std::filesystem::remove(path);
  return same ? 0 : 1;
}
