// Limited-memory BFGS on the ARAP energy with optimal rotations, E(x), whose
// gradient is 2 (L x - b(R(x))) on the free rows (the rotations drop out by
// optimality). The initial inverse Hessian is the global step,
// H0 = (2 L_ff)^-1, so that with no history the step is the plain
// local-global one, f = G(x) - x = -H0 grad, and no solve beyond the one
// local-global already does is needed (Liu, Bouaziz & Kavan 2017,
// "Quasi-Newton Methods for Real-Time Simulation of Hyperelastic
// Materials", Sec. 4). The product H grad uses the compact form of
// Byrd, Nocedal & Schnabel 1994 ("Representations of quasi-Newton
// matrices", eq. 3.1 / Theorem 2.2):
//   H = H0 + [S Z] [[R^-T (D + Y^T Z) R^-1, -R^-T], [-R^-1, 0]] [S Z]^T,
// Z = H0 Y, R_ij = s_i.y_j (i <= j), D = diag(s_i.y_i). H0 y_i is the
// difference of two plain steps, so Z costs nothing either. One step is two
// passes over the history: the new pair and all dot products, then the mix.
// Behind the accelerator interface (detail/arap/accelerator.hpp) the trials are an
// Armijo backtracking line search on x + a d, a = 1, 1/2, 1/4, 1/8; when none
// decreases E enough the loop takes the plain step and the pairs are dropped.
//
// Storage is allocated once in init(); nothing else allocates.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <vector>

#include "deform/detail/arap/accelerator.hpp"
#include "deform/detail/common/parallel.hpp"
#include "deform/detail/numerics/lane_sums.hpp"

namespace deform::detail {

template <class Scalar>
class Lbfgs {
 public:
  static constexpr int kMaxMemory = 16;
  static constexpr int kBlock = 512;  // unknowns per block of a pass
  /// The pairs are kept in single precision: the passes over them are
  /// memory-bound, and the dot products and the mix use the stored values,
  /// so H stays a consistent BFGS matrix of slightly rounded pairs.
  using Stored = float;

  /// N unknowns, `memory` pairs kept (clamped to 1..kMaxMemory), `threads`
  /// threads for the passes (two at most, from kParallelFrom unknowns).
  void init(Eigen::Index N, int memory, int threads) {
    m_ = std::clamp(memory, 1, kMaxMemory);
    N_ = N;
    threads_ = std::max(threads, 1);
    const std::size_t n = static_cast<std::size_t>(N);
    S_.assign(n * m_, Stored(0));
    Z_.assign(n * m_, Stored(0));
    for (int b = 0; b < 2; ++b) grad_[b].assign(n, 0.0), f_[b].assign(n, 0.0);
    trial_.assign(n, Scalar(0));
    reset();
  }
  /// Forgets the pairs (after a failed line search).
  void reset() {
    count_ = 0;
    have_prev_ = false;
  }

  // ------------------------------------------ the accelerator interface
  void start() { reset(); }
  /// The full step x + d; none when d is not a descent direction.
  bool propose(std::vector<Scalar>& x, std::vector<Scalar>& g, double E, ArapTrial<Scalar>& t) {
    slope_ = direction(x.data(), g.data());
    if (!(slope_ < 0)) return false;
    energy_ = E;
    halvings_ = 0;
    t.point = trial();
    t.gradient = trial_gradient();
    t.guarded = true;
    t.accept_below = E + kSufficientDecrease * slope_;
    t.solved = false;
    return true;
  }
  /// The step halved, up to kHalvings times.
  bool retry(std::vector<Scalar>& x, ArapTrial<Scalar>& t) {
    if (halvings_ == kHalvings) return false;
    halve_step(x.data());
    ++halvings_;
    slope_ *= 0.5;
    t.accept_below = energy_ + kSufficientDecrease * slope_;
    return true;
  }
  void reject(std::vector<Scalar>& x, std::vector<Scalar>& g) {
    reset();
    std::copy(g.begin(), g.end(), x.begin());
  }
  bool restart_if_momentum() { return false; }

  /// The gradient at the current iterate x, which the caller's local step fills.
  double* gradient() { return grad_[cur_].data(); }
  /// Where the local step at trial() puts its gradient.
  double* trial_gradient() { return grad_[1 - cur_].data(); }
  /// The trial point of the last direction() or halve_step().
  Scalar* trial() { return trial_.data(); }

  /// x: the iterate, g = G(x) (the plain local-global step from x);
  /// gradient() holds the gradient at x. First records the pair of the last
  /// accepted step (s = x - x_prev, y = grad - grad_prev, H0 y = f_prev - f),
  /// dropped where s.y <= 1e-10 |s| |y| (a non-convex region), then writes
  /// the trial x + d, d = -H grad, into trial(). Returns grad.d: negative
  /// for a descent direction (the plain step's is -f^T 2L f).
  double direction(const Scalar* x, const Scalar* g) {
    const bool record = have_prev_;
    const int slot = record ? (first_ + count_) % m_ : 0;  // the oldest pair's slot when full
    if (record && count_ == m_) first_ = (first_ + 1) % m_, --count_;
    // Sums of pass 1, by slot: S^T grad and Z^T grad; then s.s, y.y, s.y and
    // z.y of the new pair. The old pairs' s_j.y and z_j.y are differences of
    // this pass's sums and the last one's (y = grad - grad_prev).
    double sums[kSums] = {};
    const int m = m_;
    Stored* S = S_.data();
    Stored* Z = Z_.data();
    const double* grad = grad_[cur_].data();
    const double* grad_prev = grad_[1 - cur_].data();
    double* f_now = f_[cur_].data();
    const double* f_prev = f_[1 - cur_].data();
    const Scalar* x_prev = trial_.data();  // accept() swapped the old iterate in here
    // Blocks of kBlock unknowns: the elementwise part, then per stored slot
    // the dot products over the block while it is in L1 (omp simd: the sums
    // may be reordered, which plain C++ forbids without -ffast-math).
    auto pass1 = [&](Eigen::Index i0, Eigen::Index i1, double* acc) {
      for (Eigen::Index b0 = i0; b0 < i1; b0 += kBlock) {
        const int nb = static_cast<int>(std::min<Eigen::Index>(kBlock, i1 - b0));
        const Scalar* xb = x + b0;
        const Scalar* gb = g + b0;
        const double* gr = grad + b0;
        double* fb = f_now + b0;
        if (record) {
          const Scalar* xp = x_prev + b0;
          const double* gp = grad_prev + b0;
          const double* fp = f_prev + b0;
          Stored* Sn = S + slot * N_ + b0;
          Stored* Zn = Z + slot * N_ + b0;
          double ss[kSumLanes] = {}, yy[kSumLanes] = {}, sy[kSumLanes] = {}, zy[kSumLanes] = {};
          for_each_lane(nb, [&](int i, int l) {
            const double xi = static_cast<double>(xb[i]);
            const double f = static_cast<double>(gb[i]) - xi;
            const Stored s = static_cast<Stored>(xi - static_cast<double>(xp[i]));
            const Stored z = static_cast<Stored>(fp[i] - f);
            const double y = gr[i] - gp[i];
            Sn[i] = s;
            Zn[i] = z;
            fb[i] = f;
            ss[l] += static_cast<double>(s) * static_cast<double>(s);
            yy[l] += y * y;
            sy[l] += static_cast<double>(s) * y;
            zy[l] += static_cast<double>(z) * y;
          });
          acc[2 * kMaxMemory] += lane_total(ss);
          acc[2 * kMaxMemory + 1] += lane_total(yy);
          acc[2 * kMaxMemory + 2] += lane_total(sy);
          acc[2 * kMaxMemory + 3] += lane_total(zy);
        } else {
          for (int i = 0; i < nb; ++i) fb[i] = static_cast<double>(gb[i]) - static_cast<double>(xb[i]);
        }
        for (int t = 0; t < count_ + (record ? 1 : 0); ++t) {  // no slots unless recording
          const int j = t < count_ ? (first_ + t) % m : slot;
          const Stored* Sj = S + j * N_ + b0;
          const Stored* Zj = Z + j * N_ + b0;
          double sg[kSumLanes] = {}, zg[kSumLanes] = {};
          for_each_lane(nb, [&](int i, int l) {
            sg[l] += static_cast<double>(Sj[i]) * gr[i];
            zg[l] += static_cast<double>(Zj[i]) * gr[i];
          });
          acc[j] += lane_total(sg);
          acc[kMaxMemory + j] += lane_total(zg);
        }
      }
    };
    parallel_sum(pass1, sums);
    have_prev_ = true;
    if (record) {
      const double sy = sums[2 * kMaxMemory + 2];
      if (sy > 1e-10 * std::sqrt(sums[2 * kMaxMemory] * sums[2 * kMaxMemory + 1])) {
        for (int t = 0; t < count_; ++t) {  // the new column of R = S^T Y and of Y^T Z
          const int j = (first_ + t) % m_;
          SY_(j, slot) = sums[j] - last_sg_[j];
          YZ_(j, slot) = YZ_(slot, j) = sums[kMaxMemory + j] - last_zg_[j];
        }
        SY_(slot, slot) = sy;
        YZ_(slot, slot) = sums[2 * kMaxMemory + 3];
        ++count_;
      }
    }
    for (int j = 0; j < m_; ++j) last_sg_[j] = sums[j], last_zg_[j] = sums[kMaxMemory + j];
    // Small system in chronological order: c = R^-1 a, p = R^-T ((D + Y^T Z) c - b),
    // a = S^T grad, b = Z^T grad; then d = -H grad = f - S p + Z c.
    double coef_s[kMaxMemory] = {}, coef_z[kMaxMemory] = {};
    if (count_ > 0) {
      const int k = count_;
      Small R = Small::Zero(k, k), YZ(k, k);
      SmallVec a(k), b(k);
      for (int t = 0; t < k; ++t) {
        const int i = (first_ + t) % m_;
        a(t) = sums[i];
        b(t) = sums[kMaxMemory + i];
        for (int u = 0; u < k; ++u) {
          const int j = (first_ + u) % m_;
          if (u >= t) R(t, u) = SY_(i, j);
          YZ(t, u) = YZ_(i, j);
        }
      }
      const SmallVec c = R.template triangularView<Eigen::Upper>().solve(a);
      SmallVec w = YZ * c - b;
      w.array() += R.diagonal().array() * c.array();
      const SmallVec p = R.template triangularView<Eigen::Upper>().transpose().solve(w);
      if (c.allFinite() && p.allFinite()) {
        for (int t = 0; t < k; ++t) {
          const int i = (first_ + t) % m_;
          coef_s[i] = p(t);
          coef_z[i] = c(t);
        }
      } else {
        count_ = 0;  // the pairs are forgotten; x stays recorded and the step is the plain one
      }
    }
    // Pass 2: d = f - S coef_s + Z coef_z, the trial x + d and grad.d.
    Scalar* xt = trial_.data();
    auto pass2 = [&](Eigen::Index i0, Eigen::Index i1, double* acc) {
      double d[kBlock];
      double slope[kSumLanes] = {};
      for (Eigen::Index b0 = i0; b0 < i1; b0 += kBlock) {
        const int nb = static_cast<int>(std::min<Eigen::Index>(kBlock, i1 - b0));
        const double* fb = f_now + b0;
        for (int i = 0; i < nb; ++i) d[i] = fb[i];
        for (int t = 0; t < count_; ++t) {
          const int j = (first_ + t) % m;
          const Stored* Sj = S + j * N_ + b0;
          const Stored* Zj = Z + j * N_ + b0;
          const double cz = coef_z[j], cs = coef_s[j];
          for (int i = 0; i < nb; ++i) d[i] += cz * static_cast<double>(Zj[i]) - cs * static_cast<double>(Sj[i]);
        }
        const Scalar* xb = x + b0;
        const double* gr = grad + b0;
        Scalar* xtb = xt + b0;
        for_each_lane(nb, [&](int i, int l) {
          xtb[i] = static_cast<Scalar>(static_cast<double>(xb[i]) + d[i]);
          slope[l] += gr[i] * d[i];
        });
      }
      acc[0] += lane_total(slope);
    };
    double slope[kSums] = {};
    parallel_sum(pass2, slope);
    return slope[0];
  }

  /// Backtracking: trial() becomes x + d / 2.
  void halve_step(const Scalar* x) {
    for (Eigen::Index i = 0; i < N_; ++i) trial_[i] = x[i] + (trial_[i] - x[i]) / 2;
  }

  /// The trial is the new iterate: swaps it into x (which must be a buffer
  /// of N) and makes trial_gradient() the current gradient. The old x stays
  /// behind for the next pair.
  void accept(std::vector<Scalar>& x) {
    x.swap(trial_);
    cur_ = 1 - cur_;
  }

 private:
  static constexpr double kSufficientDecrease = 1e-4;  // Armijo's c1 (Nocedal & Wright's usual value)
  // Large meshes need more than one halving: a search that ends on the plain
  // step loses the pairs.
  static constexpr int kHalvings = 3;
  static constexpr int kSums = 2 * kMaxMemory + 4;
  // Two threads pay from here: the local step's threads wrote the gradient's
  // halves, so each pass reads its half from its own core's cache
  // (docs/performance.md).
  static constexpr Eigen::Index kParallelFrom = 1 << 11;
  using Small = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxMemory, kMaxMemory>;
  using SmallVec = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxMemory, 1>;

  /// body(i0, i1, acc) over [0, N), on two threads from kParallelFrom unknowns;
  /// each thread's kSums partial sums start at zero and are added into out.
  template <class Body>
  void parallel_sum(Body&& body, double* out) {
    if (threads_ > 1 && N_ >= kParallelFrom) {
      double partial[2][kSums] = {};
      parallel_parts(2, 2, [&](int t) { body(N_ * t / 2, N_ * (t + 1) / 2, partial[t]); });
      for (int s = 0; s < kSums; ++s) out[s] = partial[0][s] + partial[1][s];
      return;
    }
    body(0, N_, out);
  }

  int m_ = 5;
  Eigen::Index N_ = 0;
  int threads_ = 1;
  int first_ = 0;  // slot of the oldest pair
  int count_ = 0;  // pairs kept
  int cur_ = 0;    // which of grad_ / f_ is the current iterate's
  bool have_prev_ = false;
  double energy_ = 0, slope_ = 0;  // the line search's E at x and grad.d of its current step
  int halvings_ = 0;
  // N by m, column-major: one slot (pair) per column.
  std::vector<Stored> S_, Z_;
  std::vector<double> grad_[2], f_[2];
  std::vector<Scalar> trial_;
  double last_sg_[kMaxMemory] = {}, last_zg_[kMaxMemory] = {};  // S^T grad and Z^T grad of the last direction()
  Eigen::Matrix<double, kMaxMemory, kMaxMemory> SY_ = Eigen::Matrix<double, kMaxMemory, kMaxMemory>::Zero();
  Eigen::Matrix<double, kMaxMemory, kMaxMemory> YZ_ = Eigen::Matrix<double, kMaxMemory, kMaxMemory>::Zero();
};

}  // namespace deform::detail
