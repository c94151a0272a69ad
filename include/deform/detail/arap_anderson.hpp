// Anderson acceleration of a fixed-point map x <- G(x) (Walker & Ni 2011;
// for local-global solvers: Peng et al. 2018, "Anderson Acceleration for
// Geometry Optimization and Physics Simulation", Algorithm 1). The caller
// adds the energy safeguard (Algorithm 2): reject an accelerated iterate
// whose energy rose and fall back to G(x).
//
// Storage is allocated once in init(); step() allocates nothing. The m by m
// normal equations of the least-squares problem are updated one column per
// step (Gram matrix), so a step costs about 3 m passes over length-N vectors.
#pragma once

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <algorithm>
#include <vector>

namespace deform::detail {

template <class Scalar>
class Anderson {
 public:
  static constexpr int kMaxWindow = 16;

  void init(Eigen::Index N, int window) {
    m_ = std::clamp(window, 1, kMaxWindow);
    N_ = N;
    dF_.resize(N, m_);
    dG_.resize(N, m_);
    f_prev_.resize(N);
    g_prev_.resize(N);
    reset();
  }
  void reset() {
    count_ = 0;
    have_prev_ = false;
  }

  /// x: current iterate, g = G(x). On return x holds the next iterate.
  void step(const Scalar* g, Scalar* x) {
    using MapV = Eigen::Map<Eigen::Matrix<Scalar, Eigen::Dynamic, 1>>;
    using CMapV = Eigen::Map<const Eigen::Matrix<Scalar, Eigen::Dynamic, 1>>;
    CMapV G(g, N_);
    MapV X(x, N_);
    if (!have_prev_) {
      f_prev_ = G - X;
      g_prev_ = G;
      have_prev_ = true;
      X = G;
      return;
    }
    const int slot = count_ % m_;
    // dF_slot = f - f_prev with f = g - x; dG_slot = g - g_prev.
    dF_.col(slot) = (G - X) - f_prev_;
    dG_.col(slot) = G - g_prev_;
    f_prev_ += dF_.col(slot);  // = f
    g_prev_ = G;
    ++count_;
    const int k = std::min(count_, m_);
    for (int j = 0; j < k; ++j) {
      gram_(slot, j) = gram_(j, slot) = static_cast<double>(dF_.col(j).dot(dF_.col(slot)));
      rhs_(j) = static_cast<double>(dF_.col(j).dot(f_prev_));
    }
    // theta = argmin |f - dF theta|; a relative Tikhonov term keeps it stable.
    Small A = gram_.topLeftCorner(k, k);
    double tr = A.trace();
    A.diagonal().array() += 1e-10 * (tr > 0 ? tr : 1.0);
    Eigen::LDLT<Small> ldlt(A);
    SmallVec theta = ldlt.solve(rhs_.head(k));
    if (!theta.allFinite()) {
      X = G;
      reset();
      return;
    }
    X = G;
    for (int j = 0; j < k; ++j) X -= static_cast<Scalar>(theta(j)) * dG_.col(j);
  }

 private:
  using Small = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxWindow, kMaxWindow>;
  using SmallVec = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxWindow, 1>;
  int m_ = 5;
  Eigen::Index N_ = 0;
  int count_ = 0;
  bool have_prev_ = false;
  Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic> dF_, dG_;
  Eigen::Matrix<Scalar, Eigen::Dynamic, 1> f_prev_, g_prev_;
  Eigen::Matrix<double, kMaxWindow, kMaxWindow> gram_ = Eigen::Matrix<double, kMaxWindow, kMaxWindow>::Zero();
  Eigen::Matrix<double, kMaxWindow, 1> rhs_ = Eigen::Matrix<double, kMaxWindow, 1>::Zero();
};

}  // namespace deform::detail
