// Anderson acceleration of ARAP's local-global map G (Peng et al. 2018,
// "Anderson Acceleration for Geometry Optimization and Physics Simulation",
// Alg. 2) behind the accelerator interface of detail/arap/accelerator.hpp: the trial
// is the mix of the window's last images, bounded by the current energy.
// Two rejections in a row mean the window is stale: it starts again.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <vector>

#include "deform/detail/numerics/anderson.hpp"
#include "deform/detail/arap/accelerator.hpp"

namespace deform::detail {

template <class Scalar>
class ArapAnderson {
 public:
  static constexpr int kMaxWindow = Anderson<Scalar>::kMaxWindow;
  /// N unknowns, a window of `window` images.
  void init(Eigen::Index N, int window) { mixer_.init(N, window); }

  void start() {
    mixer_.reset();
    rejected_last_ = false;
  }
  bool propose(std::vector<Scalar>& x, std::vector<Scalar>& g, double E, ArapTrial<Scalar>& t) {
    mixer_.step(g.data(), x.data());
    t.point = x.data();
    t.gradient = nullptr;
    t.guarded = true;
    t.accept_below = E;
    t.solved = false;
    return true;
  }
  bool retry(std::vector<Scalar>&, ArapTrial<Scalar>&) { return false; }
  void accept(std::vector<Scalar>&) { rejected_last_ = false; }
  void reject(std::vector<Scalar>& x, std::vector<Scalar>& g) {
    if (rejected_last_) mixer_.reset();
    rejected_last_ = true;
    std::copy(g.begin(), g.end(), x.begin());
  }
  bool restart_if_momentum() { return false; }

 private:
  Anderson<Scalar> mixer_;
  bool rejected_last_ = false;  // the previous iteration's trial was rejected
};

}  // namespace deform::detail
