// Nesterov momentum on the ARAP energy with optimal rotations, E(x), with
// function restart.
//
// The plain local-global step is a gradient step in the metric of 2 L:
// G(y) = y - (2 L_ff)^-1 grad E(y), and E(., R(y)), a quadratic with Hessian
// 2 L, lies above E and touches it at y, so step length 1 is that of a
// smooth function's majorizer. Nesterov's accelerated gradient method
// (Nesterov 1983; in the form of Beck & Teboulle 2009, eq. 4.1-4.3 with
// t_k ~ (k + 2) / 2) then reads
//   x_{k+1} = G(y_k),  y_{k+1} = x_{k+1} + beta_k (x_{k+1} - x_k),
//   beta_k = k / (k + 3), k counted from the last restart,
// and costs one pass over three vectors per iteration. E is not convex, so
// it restarts (O'Donoghue & Candes 2015, "Adaptive restart for
// accelerated gradient schemes", Sec. 3.2, function scheme): when
// E(y_{k+1}) > E(y_k) the step falls back to x_{k+1}, which never raises E,
// and k starts again from 0.
//
// Storage is allocated once in init(); nothing else allocates.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <vector>

#include "deform/detail/arap/accelerator.hpp"
#include "deform/detail/common/parallel.hpp"

namespace deform::detail {

template <class Scalar>
class Nesterov {
 public:
  /// N unknowns; `threads` threads for the pass (from kParallelFrom unknowns a thread).
  void init(Eigen::Index N, int threads) {
    plain_.assign(static_cast<std::size_t>(N), Scalar(0));
    threads_ = std::max(threads, 1);
    restart();
  }
  /// The next step is the plain one (beta 0).
  void restart() { k_ = 0; }

  // ------------------------------------------ the accelerator interface
  void start() { restart(); }
  /// y_next; with beta 0 it is the plain step itself, taken unguarded.
  bool propose(std::vector<Scalar>& x, std::vector<Scalar>& g, double E, ArapTrial<Scalar>& t) {
    momentum_ = extrapolate(g, x.data()) > 0;
    t.point = x.data();
    t.gradient = nullptr;
    t.guarded = momentum_;
    t.accept_below = E;
    t.solved = !momentum_;
    return true;
  }
  bool retry(std::vector<Scalar>&, ArapTrial<Scalar>&) { return false; }
  void accept(std::vector<Scalar>&) {}
  /// The plain iterate kept by extrapolate() (g is scratch by then).
  void reject(std::vector<Scalar>& x, std::vector<Scalar>&) {
    momentum_ = false;
    fall_back(x);
  }
  /// A momentum step can stall where the energy turns; the next (plain)
  /// step decides.
  bool restart_if_momentum() {
    if (!momentum_) return false;
    restart();
    return true;
  }

  /// g = G(y), the plain step from the current point y (a buffer of N).
  /// Writes y_next = g + beta (g - x_prev) into y and keeps g as the new
  /// plain iterate, by a swap: g is left holding scratch. Returns beta
  /// (0: y_next is g itself).
  double extrapolate(std::vector<Scalar>& g, Scalar* y) {
    const double beta = static_cast<double>(k_) / (k_ + 3);
    const long n = static_cast<long>(plain_.size());
    const Scalar* gi = g.data();
    const Scalar* x = plain_.data();
    const Scalar b = static_cast<Scalar>(beta);
    if (k_ == 0) {  // x_prev may be stale (even inf, after a failed solve): not read
      std::copy(gi, gi + n, y);
    } else {
      const int parts = part_count(n, threads_, kParallelFrom);
      parallel_parts(threads_, parts, [&](int p) {
        const long b0 = part_begin(n, p, parts), b1 = part_begin(n, p + 1, parts);
        for (long i = b0; i < b1; ++i) y[i] = gi[i] + b * (gi[i] - x[i]);
      });
    }
    plain_.swap(g);
    ++k_;
    return beta;
  }

  /// The extrapolated point raised E: y becomes the plain iterate, and the
  /// momentum starts again.
  void fall_back(std::vector<Scalar>& y) {
    std::copy(plain_.begin(), plain_.end(), y.begin());
    restart();
  }

 private:
  // Unknowns per thread from which the pass is split (as Lbfgs's two-thread
  // passes: 2048 each way).
  static constexpr long kParallelFrom = 1 << 11;
  std::vector<Scalar> plain_;  // x_k, the last plain iterate G(y_{k-1})
  int threads_ = 1;
  int k_ = 0;                  // steps since the last restart
  bool momentum_ = false;      // the last proposal had beta > 0
};

}  // namespace deform::detail
