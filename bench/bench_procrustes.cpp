// Closest-rotation speed and accuracy, per method and input class.
//
// Writes OUT/procrustes.csv (bench_procrustes_x86_64_v3, the same source built
// with -march=x86-64-v3: OUT/procrustes_x86-64-v3.csv): scalar, dim, method, input, ns_per_rotation
// (median over repeats of a batch, one thread), worst orthogonality
// |R^T R - I|_F, worst |det R - 1|, worst suboptimality (long-double
// reference), failures (any of the three above the bar: 1e-13 double, 1e-5
// float; 2e-6 for the float SIMD batch), count. Prints the speed-bar ratios
// measured in this run. Also writes OUT/procrustes_inputs.bin for
// bench/peer_igl_fit_rotations.py: the same 3D double inputs, 11 doubles per
// matrix (class index, M row-major, tr_opt / |M|_F from the long-double
// reference; 0 for M = 0 or non-finite M).
// Then: python3 bench/peer_igl_fit_rotations.py --out OUT (needs PyPI libigl)
//       /usr/bin/python3 bench/plot_procrustes.py --out OUT
#include <deform_test/rotation_inputs.hpp>
#include <deform/procrustes.hpp>

#include <cstdio>
#include <fstream>
#include <string>
#include <type_traits>
#include <vector>

#include "bench_common.hpp"

namespace {

using deform::RotationMethod;
using deform_test::RotationInput;

template <class Scalar, int Dim>
using Mats = std::vector<Eigen::Matrix<Scalar, Dim, Dim>, Eigen::aligned_allocator<Eigen::Matrix<Scalar, Dim, Dim>>>;

struct Row {
  double ns = 0;
  long double orth = 0, det = 0, sub = 0;
  int failures = 0;
};

template <class Scalar, int Dim>
Row accuracy(const Mats<Scalar, Dim>& M, const Mats<Scalar, Dim>& R, long double bar) {
  Row r;
  for (std::size_t i = 0; i < M.size(); ++i) {
    const auto e = deform_test::rotation_error<Scalar, Dim>(M[i], R[i]);
    r.orth = std::fmax(r.orth, e.orth);
    r.det = std::fmax(r.det, e.det);
    r.sub = std::fmax(r.sub, e.subopt);
    r.failures += !(e.worst() <= bar);
  }
  return r;
}

// ns per rotation of `body(M, R)` over the whole batch, median of `repeats`.
template <class Scalar, int Dim, class Body>
double time_ns(const Mats<Scalar, Dim>& M, Mats<Scalar, Dim>& R, int repeats, Body&& body) {
  const double t = bench::median_time(repeats, [&] {
    body(M, R);
    bench::do_not_optimize(R[R.size() / 2]);
  });
  return 1e9 * t / double(M.size());
}

struct Bench {
  bench::Csv& csv;
  int count, repeats;
  double ns_jacobi_gauss = 0, ns_fast_gauss = 0, ns_batch_float = 0, ns_warm = 0, ns_warm_batch = 0;
  double ns_2d = 0, ns_2d_jacobi = 0;
  long double warm_err_rad = 0, batch_float_err = 0;

  template <class Scalar, int Dim>
  void write(const char* method, RotationInput c, const Row& r) {
    csv.row(std::is_same<Scalar, double>::value ? "double" : "float", Dim, method, deform_test::to_string(c),
            r.ns, double(r.orth), double(r.det), double(r.sub), r.failures, count);
  }

  std::ofstream* dump = nullptr;

  // class, M (row-major), tr_opt / |M|_F: the peer computes its errors against this
  void dump_inputs(RotationInput c, const Mats<double, 3>& M) {
    for (const auto& m : M) {
      double rec[11];
      rec[0] = double(static_cast<int>(c));
      for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) rec[1 + 3 * i + j] = m(i, j);
      rec[10] = double(deform_test::optimal_trace_ratio<double, 3>(m));
      dump->write(reinterpret_cast<const char*>(rec), sizeof rec);
    }
  }

  template <class Scalar, int Dim>
  void run_class(RotationInput c) {
    const long double bar = std::is_same<Scalar, double>::value ? 1e-13L : 1e-5L;
    deform_test::RotationInputGenerator<Scalar, Dim> gen(2024 + static_cast<unsigned>(c));
    const Mats<Scalar, Dim> M = gen.make(c, count);
    if constexpr (std::is_same<Scalar, double>::value && Dim == 3) {
      if (dump) dump_inputs(c, M);
    }
    Mats<Scalar, Dim> R(M.size());
    const bool gauss = c == RotationInput::Gaussian;
    std::vector<RotationMethod> methods = {RotationMethod::JacobiSvd, RotationMethod::Fast};
    if (Dim == 3)
      methods.insert(methods.end(), {RotationMethod::HornJacobi, RotationMethod::QcpUnchecked, RotationMethod::Mueller});
    for (RotationMethod m : methods) {
      Row r;
      r.ns = time_ns<Scalar, Dim>(M, R, repeats, [m](const Mats<Scalar, Dim>& in, Mats<Scalar, Dim>& out) {
        for (std::size_t i = 0; i < in.size(); ++i) out[i] = deform::closest_rotation<Scalar, Dim>(in[i], m);
      });
      const double ns = r.ns;
      r = accuracy<Scalar, Dim>(M, R, bar);
      r.ns = ns;
      write<Scalar, Dim>(deform::to_string(m), c, r);
      if (gauss && std::is_same<Scalar, double>::value && Dim == 3) {
        if (m == RotationMethod::JacobiSvd) ns_jacobi_gauss = ns;
        if (m == RotationMethod::Fast) ns_fast_gauss = ns;
      }
      if (gauss && std::is_same<Scalar, double>::value && Dim == 2) {
        if (m == RotationMethod::JacobiSvd) ns_2d_jacobi = ns;
        if (m == RotationMethod::Fast) ns_2d = ns;
      }
    }
    if constexpr (Dim == 3) run_batch_warm<Scalar>(c, M, gen);
  }

  template <class Scalar>
  void run_batch_warm(RotationInput c, const Mats<Scalar, 3>& M, deform_test::RotationInputGenerator<Scalar, 3>& gen) {
    constexpr int Dim = 3;
    const long double bar = std::is_same<Scalar, double>::value ? 1e-13L : 1e-5L;
    const bool gauss = c == RotationInput::Gaussian;
    Mats<Scalar, Dim> R(M.size());
    // batch (SIMD when compiled for it), one thread
    {
      Row r;
      r.ns = time_ns<Scalar, Dim>(M, R, repeats, [](const Mats<Scalar, Dim>& in, Mats<Scalar, Dim>& out) {
        deform::closest_rotations<Scalar, Dim>(in.data(), out.data(), in.size(), RotationMethod::Fast, 1);
      });
      const double ns = r.ns;
      const long double batch_bar = std::is_same<Scalar, float>::value ? 2e-6L : bar;
      r = accuracy<Scalar, Dim>(M, R, batch_bar);
      r.ns = ns;
      write<Scalar, Dim>("FastBatch", c, r);
      if (gauss && std::is_same<Scalar, float>::value) {
        ns_batch_float = ns;
        batch_float_err = r.sub > r.orth ? r.sub : r.orth;
      }
    }
    // warm start from the optimum turned by 0.05 rad about a random axis
    {
      Mats<Scalar, Dim> Rp(M.size()), R0(M.size());
      for (std::size_t i = 0; i < M.size(); ++i) {
        R0[i] = deform::closest_rotation<Scalar, Dim>(M[i], RotationMethod::JacobiSvd);
        Eigen::Matrix<long double, 3, 1> axis(gen.normal(), gen.normal(), gen.normal());
        Rp[i] = R0[i] * Eigen::AngleAxis<long double>(0.05L, axis.normalized()).toRotationMatrix().template cast<Scalar>();
      }
      Row r;
      r.ns = time_ns<Scalar, Dim>(M, R, repeats, [&Rp](const Mats<Scalar, Dim>& in, Mats<Scalar, Dim>& out) {
        for (std::size_t i = 0; i < in.size(); ++i) out[i] = deform::closest_rotation_warm<Scalar, Dim>(in[i], Rp[i]);
      });
      const double ns = r.ns;
      r = accuracy<Scalar, Dim>(M, R, bar);
      r.ns = ns;
      write<Scalar, Dim>("Warm", c, r);
      // batch warm start (SIMD when compiled for it); the timing includes copying R_prev in
      Row wb;
      wb.ns = time_ns<Scalar, Dim>(M, R, repeats, [&Rp](const Mats<Scalar, Dim>& in, Mats<Scalar, Dim>& out) {
        out = Rp;
        deform::closest_rotations_warm<Scalar, Dim>(in.data(), out.data(), in.size());
      });
      const double nsb = wb.ns;
      wb = accuracy<Scalar, Dim>(M, R, bar);
      wb.ns = nsb;
      write<Scalar, Dim>("WarmBatch", c, wb);
      // Mueller from the same start (approximate; 20 iterations)
      Row q;
      q.ns = time_ns<Scalar, Dim>(M, R, repeats, [&Rp](const Mats<Scalar, Dim>& in, Mats<Scalar, Dim>& out) {
        for (std::size_t i = 0; i < in.size(); ++i) out[i] = deform::closest_rotation_mueller<Scalar>(in[i], Rp[i], 20);
      });
      const double nsq = q.ns;
      q = accuracy<Scalar, Dim>(M, R, bar);
      q.ns = nsq;
      write<Scalar, Dim>("MuellerWarm", c, q);
      if (gauss && std::is_same<Scalar, double>::value) {
        ns_warm = ns;
        ns_warm_batch = nsb;
        for (std::size_t i = 0; i < M.size(); ++i) {
          const auto W = deform::closest_rotation_warm<Scalar, Dim>(M[i], Rp[i]);
          const Eigen::Matrix<long double, 3, 3> D =
              (W.transpose() * R0[i]).template cast<long double>();
          const long double ct = std::fmin(std::fmax((D.trace() - 1) / 2, -1.0L), 1.0L);
          warm_err_rad = std::fmax(warm_err_rad, std::acos(ct));
        }
      }
    }
  }
};

}  // namespace

int main(int argc, char** argv) {
  const bench::Args args = bench::parse_args(argc, argv);
  const int count = args.quick() ? 512 : args.full() ? 16384 : 4096;
  const int repeats = args.quick() ? 3 : args.full() ? 31 : 11;
#ifdef DEFORM_BENCH_ISA_TAG
  const std::string tag = DEFORM_BENCH_ISA_TAG;
#else
  const std::string tag;
#endif
  const std::string path = args.out + "/procrustes" + (tag.empty() ? "" : "_" + tag) + ".csv";
  bench::Csv csv(path, "scalar,dim,method,input,ns_per_rotation,worst_orth,worst_det,worst_subopt,failures,count");
  if (!csv.ok()) {
    std::fprintf(stderr, "cannot write %s\n", path.c_str());
    return 1;
  }
  std::printf("# %s%s\n", bench::machine_description().c_str(), tag.empty() ? "" : ("; -march=" + tag).c_str());
  Bench b{csv, count, repeats};
  std::ofstream dump;  // the peer's inputs: written by the native build only
  if (tag.empty()) dump.open(args.out + "/procrustes_inputs.bin", std::ios::binary);
  if (dump.is_open() && dump) b.dump = &dump;
  for (int c = 0; c < deform_test::kRotationInputCount; ++c) {
    const auto cls = static_cast<RotationInput>(c);
    b.run_class<double, 3>(cls);
    b.run_class<float, 3>(cls);
    b.run_class<double, 2>(cls);
    b.run_class<float, 2>(cls);
  }
  std::printf("double 3x3 Gaussian, one thread, scalar: JacobiSvd %.1f ns, Fast %.1f ns, ratio %.2fx\n",
              b.ns_jacobi_gauss, b.ns_fast_gauss, b.ns_jacobi_gauss / b.ns_fast_gauss);
  std::printf("float 3x3 Gaussian, batch, one thread: %.2f ns per rotation, worst error %.2Le\n", b.ns_batch_float,
              b.batch_float_err);
  std::printf("double 3x3 warm start from 0.05 rad: %.1f ns (batch %.1f ns), worst angle error %.2Le rad\n",
              b.ns_warm, b.ns_warm_batch, b.warm_err_rad);
  std::printf("double 2x2 Gaussian: Fast %.2f ns, JacobiSvd %.1f ns\n", b.ns_2d, b.ns_2d_jacobi);
  std::printf("wrote %s\n", path.c_str());
  return 0;
}
