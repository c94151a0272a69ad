// ARAP: after compute(), a solve allocates its result's histories and
// nothing else, iterations included. The counter sees every allocation:
// without AddressSanitizer by replacing the global operator new and
// CHOLMOD's allocator (SuiteSparse_config); under it (which owns operator
// new and malloc) through its malloc hook.
#include <catch2/catch.hpp>

#include "arap/arap_fixtures.hpp"
#include "deform_test/allocation_counter.hpp"

namespace {

/// Allocations per solve, after compute(): two solves in a row, then one
/// after a handle change (a row update of the factor), with o's
/// acceleration and threading.
template <class Scalar>
std::vector<long> allocations_per_solve(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F, const std::vector<int>& h,
                                        const Eigen::MatrixXd& P, int extra_handle, deform::ArapOptions o) {
  using MatX = Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>;
  o.max_iterations = 12;
  o.tolerance = 0;
  o.displacement_tolerance = 0;
  deform::ArapSolver<Scalar, 3> solver;
  REQUIRE(solver.compute(V.cast<Scalar>(), F, h, o).info().ok());
  REQUIRE(solver.diagnostics().supernodal == (o.cholmod_mode == deform::CholmodMode::Supernodal));
  REQUIRE(solver.diagnostics().split_factor == o.parallel);
  const CountCholmodAllocations cholmod_counter;
  std::vector<long> counts;
  auto counted_solve = [&](const MatX& targets) {
    MatX U = V.cast<Scalar>();
    allocations.store(0);
    counting.store(true);
    const deform::ArapResult r = solver.solve(targets, U);
    counting.store(false);
    REQUIRE(r.status.ok());
    REQUIRE(r.iterations == o.max_iterations);
    counts.push_back(allocations.load());
  };
  counted_solve(P.cast<Scalar>());
  counted_solve((0.7 * P).cast<Scalar>());
  std::vector<int> h2 = h;
  h2.push_back(extra_handle);
  Eigen::MatrixXd P2(P.rows() + 1, 3);
  P2 << P, V.row(extra_handle) + Eigen::RowVector3d(0, 0, 0.2);
  REQUIRE(solver.update_handles(h2).info().ok());
  REQUIRE(solver.diagnostics().row_updates == 1);
  counted_solve(P2.cast<Scalar>());
  return counts;
}

}  // namespace

#ifdef DEFORM_TEST_ASAN
// The sanitizer's hook also sees BLAS's own allocations, and OpenBLAS's
// small-matrix dgemm (SkylakeX) allocates in each call that CHOLMOD's
// supernodal solve makes: that set-up is checked in the normal build, whose
// counter sees deform's and CHOLMOD's allocations. (The other set-ups call
// no BLAS.)
constexpr int kSetups = 2;
#else
constexpr int kSetups = 3;
#endif

TEST_CASE("ARAP: solves allocate only their result with every acceleration and threading in float and double") {
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  // Above 4096 vertices: the threaded local step and the split factor engage.
  deform::mesh::make_grid(120, 40, 3.0, 1.0, V, F, {0.05, 0.1, 7});
  const std::vector<int> h = arap_test::ends(V, 1e-9, 3.0 - 1e-9);
  const Eigen::MatrixXd P = arap_test::targets(V, h, 1e-9, 0.6, 0.9, 3.0);
  const int extra = 20 * 121 + 60;  // the middle of the grid (121 vertices a row)
  REQUIRE(std::find(h.begin(), h.end(), extra) == h.end());
  for (const auto acceleration :
       {deform::ArapAcceleration::None, deform::ArapAcceleration::Anderson, deform::ArapAcceleration::Lbfgs,
        deform::ArapAcceleration::Nesterov})
    for (int setup = 0; setup < kSetups; ++setup) {  // one thread; two (the split factor); one, supernodal
      deform::ArapOptions o;
      o.acceleration = acceleration;
      o.parallel = setup == 1;
      o.threads = setup == 1 ? 2 : 1;
      if (setup == 2) o.cholmod_mode = deform::CholmodMode::Supernodal;
      INFO("acceleration " << static_cast<int>(acceleration) << ", set-up " << setup);
      // Each solve allocates its ArapResult's two histories, nothing else:
      // not in its set-up, not in any iteration.
      const std::vector<long> expected = {2, 2, 2};
      CHECK(allocations_per_solve<double>(V, F, h, P, extra, o) == expected);
      CHECK(allocations_per_solve<float>(V, F, h, P, extra, o) == expected);
    }
}

TEST_CASE("ARAP allocation counter: counts what it should") {
  // The counter itself must see both kinds of allocation, or the test above proves nothing.
  const CountCholmodAllocations cholmod_counter;
  allocations.store(0);
  counting.store(true);
  std::vector<double>* v = new std::vector<double>(100);
  void* p = SuiteSparse_malloc(10, sizeof(double));
  counting.store(false);
  delete v;
  SuiteSparse_free(p);
  CHECK(allocations.load() == 3);  // the vector object, its buffer, CHOLMOD's block
}
