// Fuzz target: ArapSolver::compute + solve on fuzzer-built small meshes
// (vertex count, faces with arbitrary indices, handles, targets, energy).
// Invariants: nothing crashes, hangs or throws; compute either succeeds or
// fails with a message; a failed compute keeps the earlier good factorization
// working; solve returns a finite U or an error with U bit-for-bit unchanged.
#include <deform/arap.hpp>

#include <cmath>
#include <cstdint>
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
  options.acceleration = in.byte() % 2 ? deform::ArapAcceleration::Anderson : deform::ArapAcceleration::None;
  if (in.byte() % 2) options.unhandled_components = deform::UnhandledComponents::KeepInPlace;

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
    // Monotone up to rounding: energies near zero carry cancellation error of
    // the order of eps times the problem's scale, and an ill-conditioned
    // system (slivers with negative weights) amplifies it by 1 / rcond.
    // The energy is a difference of terms of size |L| |U|^2, which can be far
    // larger than itself: with weights of both signs a solve can run off to
    // |U| ~ 1e8 to 1e11, where rounding reaches 1e-9 to 1e-6 of the energy
    // (corpus regress_energy_cancellation*.bin: two summation orders of one
    // U differ by 1e-9 in the first). |L| is not known here; 64 eps /
    // rcond, which grows with the spread of the weights, times |U|^2 stands
    // in for that term's rounding.
    const double scale = std::abs(r.initial_energy) + V.squaredNorm() + targets.squaredNorm();
    const double rounding = 64 * 2.2e-16 / std::max(solver.rcond(), 1e-300);
    const double relative = 1e-9 + rounding;
    const double size = U.squaredNorm();
    for (size_t i = 1; i < r.energy_history.size(); ++i)
      FUZZ_CHECK(r.energy_history[i] <= r.energy_history[i - 1] + relative * std::abs(r.energy_history[i - 1]) +
                                             rounding * size + 1e-12 * scale);
  } else {
    FUZZ_CHECK(!r.status.message().empty());
    FUZZ_CHECK(U.cwiseEqual(before).count() == U.size() || !before.allFinite());
  }
  return 0;
}
