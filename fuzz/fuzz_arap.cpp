// Fuzz target: ArapSolver::compute + solve on fuzzer-built small meshes
// (vertex count, faces with arbitrary indices, handles, targets, energy).
// Invariants: nothing crashes, hangs or throws; compute either succeeds or
// fails with a message; a failed compute keeps the earlier good factorization
// working; solve returns a finite U or an error with U bit-for-bit unchanged.
#include <deform/arap.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include "fuzz_check.hpp"
#include "fuzz_input.hpp"

namespace {

// A good problem solved first, so a failed fuzzed compute can be checked to
// leave it usable: a unit square of two triangles, one corner fixed.
void solve_square(deform::ArapSolver<double, 3>& solver, bool expect_ok) {
  Eigen::MatrixXd U(4, 3);
  U << 0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0;
  const Eigen::MatrixXd targets = U.topRows(2);
  const deform::ArapResult r = solver.solve(targets, U);
  if (expect_ok) FUZZ_CHECK(r.status.ok() && U.allFinite());
}

// The size of the terms that the energy sums: over every edge of every
// non-degenerate simplex, |w| (|u_a - u_b|^2 + |v_a - v_b|^2), each term of
// the energy being at most twice that times its weight's multiplicity. With
// weights of both signs the terms cancel, and the energy can be far smaller
// than they are (a runaway solve on slivers reached 1e-7 of them), so its
// rounding is a few eps of this sum, not of the energy.
double term_size(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F, const Eigen::MatrixXd& U,
                 const deform::ArapOptions& options) {
  const int nv = static_cast<int>(F.cols());
  double size = 0;
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    Eigen::Vector3d p[4];
    for (int c = 0; c < nv; ++c) p[c] = V.row(F(f, c)).transpose();
    double w[6];
    if (!deform::detail::simplex_cotangent_weights<3>(nv, p, options.degenerate_tolerance, w)) continue;
    for (int e = 0; e < deform::detail::simplex_edge_count(nv); ++e) {
      const int a = F(f, deform::detail::simplex_edge(nv, e)[0]), b = F(f, deform::detail::simplex_edge(nv, e)[1]);
      size += std::abs(w[e]) * ((U.row(a) - U.row(b)).squaredNorm() + (V.row(a) - V.row(b)).squaredNorm());
    }
  }
  return size;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  FuzzInput in(data, size);
  deform::ArapSolver<double, 3> solver;
  {
    Eigen::MatrixXd V(4, 3);
    V << 0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0;
    Eigen::MatrixXi F(2, 3);
    F << 0, 1, 2, 0, 2, 3;
    solver.compute(V, F, std::vector<int>{0, 1}, deform::ArapOptions{});
    FUZZ_CHECK(solver.info().ok());
  }

  const int nv = in.integer(0, 24);
  const bool tets = in.byte() % 4 == 0;
  const int corners = tets ? 4 : 3;
  const int nf = in.integer(0, 40);
  Eigen::MatrixXd V(nv, 3);
  for (int i = 0; i < nv; ++i)
    for (int d = 0; d < 3; ++d) V(i, d) = in.coordinate();
  Eigen::MatrixXi F(nf, corners);
  for (int f = 0; f < nf; ++f)
    for (int c = 0; c < corners; ++c) F(f, c) = in.integer(-2, nv + 1);
  std::vector<int> handles(static_cast<size_t>(in.integer(0, 6)));
  for (int& h : handles) h = in.integer(-1, nv);
  deform::ArapOptions options;
  options.energy = static_cast<deform::ArapEnergy>(in.byte() % 3);
  options.max_iterations = in.integer(0, 8);
  // Odd bytes: Anderson, as before L-BFGS and Nesterov were added (every
  // committed regress_* input has one here); even ones now pick among None,
  // L-BFGS and Nesterov (of the seeds, only seed_13 moved, to L-BFGS).
  const unsigned char accel = in.byte();
  options.acceleration = accel % 2        ? deform::ArapAcceleration::Anderson
                         : accel % 8 == 2 ? deform::ArapAcceleration::Lbfgs
                         : accel % 8 == 4 ? deform::ArapAcceleration::Nesterov
                                          : deform::ArapAcceleration::None;
  if (in.byte() % 2) options.unhandled_components = deform::ArapUnhandledComponents::KeepInPlace;

  solver.compute(V, F, handles, options);
  if (!solver.info().ok()) {
    FUZZ_CHECK(!solver.info().message().empty());
    solve_square(solver, true);  // the earlier factorization still works
    return 0;
  }
  Eigen::MatrixXd targets(static_cast<Eigen::Index>(handles.size()), 3);
  for (Eigen::Index k = 0; k < targets.rows(); ++k)
    for (int d = 0; d < 3; ++d) targets(k, d) = in.coordinate();
  Eigen::MatrixXd U = V;
  const Eigen::MatrixXd before = U;
  const deform::ArapResult r = solver.solve(targets, U);
  if (r.status.ok()) {
    FUZZ_CHECK(U.allFinite());
    // Monotone up to rounding. Energies near zero carry cancellation error
    // of the order of eps times the problem's scale, and an ill-conditioned
    // system (slivers with negative weights) amplifies the solve's error by
    // 1 / rcond (64 eps / rcond times |U|^2 stands in for |L| |U|^2 there).
    // The energy is a sum of terms that can be far larger than itself:
    // 16 eps times their size (term_size) at both iterates bounds that
    // rounding. The iterates come from solving again with fewer iterations,
    // which must repeat the history exactly.
    // Coordinates near 1e300 overflow these squares, and an initial guess
    // there has no finite energy (NaN from inf - inf): the bound is then
    // infinite, not NaN, since the history cannot be judged past double's range.
    double scale = std::abs(r.initial_energy) + V.squaredNorm() + targets.squaredNorm();
    if (!(scale <= std::numeric_limits<double>::max())) scale = std::numeric_limits<double>::infinity();
    const double rounding = 64 * 2.2e-16 / std::max(solver.rcond(), 1e-300);
    const double relative = 1e-9 + rounding;
    const double size = U.squaredNorm();
    std::vector<double> terms(r.energy_history.size());
    deform::ArapOptions prefix = options;
    for (size_t i = 0; i < r.energy_history.size(); ++i) {
      prefix.max_iterations = static_cast<int>(i + 1);
      deform::ArapSolver<double, 3> again;
      again.compute(V, F, handles, prefix);
      Eigen::MatrixXd Ui = V;
      const deform::ArapResult ri = again.solve(targets, Ui);
      FUZZ_CHECK(ri.status.ok() && ri.energy_history.size() == i + 1 && ri.energy == r.energy_history[i]);
      terms[i] = term_size(V, F, Ui, options);
    }
    for (size_t i = 1; i < r.energy_history.size(); ++i)
      FUZZ_CHECK(r.energy_history[i] <= r.energy_history[i - 1] + relative * std::abs(r.energy_history[i - 1]) +
                                             rounding * size + 1e-12 * scale +
                                             16 * 2.2e-16 * std::max(terms[i - 1], terms[i]));
  } else {
    FUZZ_CHECK(!r.status.message().empty());
    FUZZ_CHECK(U.cwiseEqual(before).count() == U.size() || !before.allFinite());
  }
  return 0;
}
