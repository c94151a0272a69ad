// The interface between ARAP's solve loop and its accelerators.
//
// Each iteration starts from the iterate x (energy E) and the plain
// local-global step g = G(x), which never raises E (Sorkine & Alexa 2007,
// Sec. 3). An accelerator proposes trial points; the loop evaluates each
// (a local step) and takes the first whose energy is at or below the trial's
// bound. When the accelerator has no trial left the loop takes the plain step
// and counts a rejected acceleration (ArapResult::rejected_accelerations: an
// iteration whose accelerated proposal was replaced by the plain step). So
// the safeguard, the history and the stop rules live in the loop, once.
//
// An accelerator provides, for Scalar positions (std::vector<Scalar> x, g):
//   void start();                       a new solve: forget the history
//   bool propose(x, g, E, trial);       the first trial (false: none); may
//                                       write x, and g only if reject() needs no g
//   bool retry(x, trial);               after a trial missed its bound: the next, or false
//   void accept(x);                     the last trial becomes the iterate x
//   void reject(x, g);                  x becomes the plain step G(x)
//   bool restart_if_momentum();         a tolerance stop after an accepted step
//                                       that carried momentum: restart, go on (true)
// PlainStep below is the smallest one; Anderson (detail/arap/anderson_accelerator.hpp), L-BFGS
// (detail/arap/lbfgs.hpp) and Nesterov (detail/arap/nesterov.hpp) are the others. None
// allocates after its init().
#pragma once

#include <vector>

namespace deform::detail {

/// A point for the loop to evaluate.
template <class Scalar>
struct ArapTrial {
  Scalar* point = nullptr;      ///< where to evaluate (x itself, or the accelerator's buffer)
  double* gradient = nullptr;   ///< where the local step writes the gradient (null: the default)
  bool guarded = true;          ///< false: taken whatever its energy (it is the plain step)
  double accept_below = 0;      ///< when guarded: the largest energy that accepts the trial
  bool solved = false;          ///< point solves the global step for the current B (the plain step)
};

/// No acceleration: the trial is the plain step itself.
template <class Scalar>
struct PlainStep {
  void start() {}
  bool propose(std::vector<Scalar>& x, std::vector<Scalar>& g, double, ArapTrial<Scalar>& t) {
    x.swap(g);  // g is rewritten by the next global step
    t.point = x.data();
    t.guarded = false;
    t.solved = true;
    return true;
  }
  bool retry(std::vector<Scalar>&, ArapTrial<Scalar>&) { return false; }
  void accept(std::vector<Scalar>&) {}
  void reject(std::vector<Scalar>&, std::vector<Scalar>&) {}
  bool restart_if_momentum() { return false; }
};

}  // namespace deform::detail
