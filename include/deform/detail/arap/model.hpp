// The state an ArapSolver keeps between calls: the model compute() builds
// (mesh, handles, operator, factor) and the per-solve buffers, so that solve()
// allocates nothing. Options is ArapOptions (a template parameter, so that
// detail/ needs no public header).
#pragma once

#include <algorithm>
#include <string>
#include <vector>

#include "deform/detail/arap/anderson_accelerator.hpp"
#include "deform/detail/arap/followers.hpp"
#include "deform/detail/arap/lbfgs.hpp"
#include "deform/detail/arap/nesterov.hpp"
#include "deform/detail/arap/operator.hpp"
#include "deform/detail/sparse/cholmod.hpp"
#include "deform/detail/common/parallel.hpp"

namespace deform {
namespace detail {

/// Threads of a solver: one thread-count rule for the library (resolve_threads),
/// at most kArapMaxThreads (the local step's parts).
constexpr int kArapMaxThreads = 64;
template <class Options>
int arap_thread_count(const Options& o) {
  return std::min(resolve_threads(o.parallel, o.threads), kArapMaxThreads);
}

/// Per-thread right-hand-side buffers of evaluate(); zero between calls.
template <class Scalar, int Dim>
struct ArapWorkspace {
  std::vector<double> scratch;           // (threads - 1) * n * Dim
  std::vector<RowRange> rows;    // per thread: rows it wrote into its buffer
  std::vector<RowRange> shared;  // per thread: rows its cells share with other threads'
  /// Thread t takes cells [op.cell_split(t, threads), op.cell_split(t + 1, threads));
  /// thread 0 adds straight into B, the others only their shared rows into
  /// their buffers (with a banded vertex order, a thin band) and the rest
  /// into B too.
  void size_for(int threads, const ArapOperator<Scalar, Dim>& op) {
    const std::size_t T = static_cast<std::size_t>(std::max(threads, 1));
    scratch.assign((T - 1) * static_cast<std::size_t>(op.n) * Dim, 0.0);
    rows.assign(T, RowRange{});
    std::vector<RowRange> own(T);
    for (std::size_t t = 0; t < T; ++t)
      own[t] = cell_rows(op, op.cell_split(static_cast<long>(t), static_cast<long>(T)),
                                 op.cell_split(static_cast<long>(t + 1), static_cast<long>(T)));
    shared.assign(T, RowRange{});
    for (std::size_t t = 1; t < T; ++t) {
      RowRange others;
      for (std::size_t u = 0; u < T; ++u)
        if (u != t && own[u].lo <= own[u].hi) others.add(own[u].lo), others.add(own[u].hi);
      shared[t] = {std::max(own[t].lo, others.lo), std::min(own[t].hi, others.hi)};
    }
  }
};

template <class Scalar, int Dim, class Options>
struct ArapModel {
  int n_input = 0;  // #V
  int nv = 3;       // corners per simplex
  int n_free = 0;
  int threads = 1;
  int degenerate = 0;
  int unreferenced = 0;               // vertices in no row of F
  int kept_in_place = 0;              // components without handles left where U has them
  double diagonal = 0;                // bounding-box diagonal at rest (vertices in some row of F)
  ArapFollowers<Dim> followers;
  Options opts;
  std::vector<int> handles;
  std::vector<int> handle_of;         // per input vertex: index in handles or -1
  std::vector<int> act2glob;          // active -> input vertex
  std::vector<int> glob2act;          // input vertex -> active index or -1
  std::vector<int> comp;              // per input vertex: component (good simplices; singletons for the rest)
  std::vector<int> comp_anchors;      // per component: handles + vertices outside the ROI
  std::vector<unsigned char> comp_excluded;  // per component: kept in place (no anchor)
  std::vector<unsigned char> in_problem;     // per input vertex: in the ROI, referenced, not excluded
  std::vector<double> V_in;           // #V by Dim row-major, as given (for handle changes)
  std::vector<int> F_in;              // #F by nv row-major
  std::string note;                   // what compute() skipped, repeated by handle changes
  std::vector<int> handle_act;        // per handle: active index or -1
  std::vector<unsigned char> free;    // per active vertex
  ArapOperator<Scalar, Dim> op;
  CholmodLLT llt;
  bool energy_from_solve = true;       // plain steps may take the energy's quadratic term from the solve
  // Per-solve buffers, allocated in compute().
  std::vector<Scalar> x, g, x0;        // n by Dim, row-major
  std::vector<double> B, X;            // n by Dim, row-major
  std::vector<int> bfix_rows;          // rows where bfix (fixed positions, -L_fixed x_fixed) is nonzero, ascending
  std::vector<double> bfix_vals;       // bfix_rows by Dim
  WarmRotations<Scalar, Dim> warm;  // the last local step's rotations
  ArapAnderson<Scalar> aa;
  Lbfgs<Scalar> lbfgs;
  Nesterov<Scalar> nesterov;
  ArapWorkspace<Scalar, Dim> ws;
};

}  // namespace detail
}  // namespace deform
