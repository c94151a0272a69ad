// ShapeMatching::set_state, the member template behind set_positions() and
// set_velocities(): it takes the caller's matrix type, so deform::compiled
// cannot hold it and every translation unit compiles it.
//
// Part of deform/shape_matching.hpp, which includes it after declaring the class;
// not a standalone header.
#pragma once

#ifndef DEFORM_SHAPE_MATCHING_HPP_DECLARED
#error "include <deform/shape_matching.hpp>, not detail/shape_matching/set_state.hpp"
#endif

namespace deform {

template <class Scalar, int Dim>
template <class Derived>
Status ShapeMatching<Scalar, Dim>::set_state(const Eigen::MatrixBase<Derived>& P, PointMatrix& dst, const char* what) noexcept {
  return detail::guarded([&] {
    if (!initialized_) return Status::not_initialized(std::string("set_") + what + " before compute");
    if (P.rows() != n_ || P.cols() != Dim)
      return Status::invalid_input(std::string(what) + " must be " + std::to_string(n_) + " by " +
                                   std::to_string(Dim));
    for (int i = 0; i < n_; ++i)
      if (!P.row(i).allFinite() || !P.row(i).template cast<Scalar>().allFinite())
        return Status::invalid_input(std::string(what) + " of particle " + std::to_string(i) +
                                     " is not finite in Scalar");
    dst = P.template cast<Scalar>();
    for (int i = 0; i < n_; ++i)
      if (pinned_[i]) x_.row(i) = pin_target_[i].transpose(), v_.row(i).setZero();
    wake_all();
    return Status::Ok();
  });
}

}  // namespace deform
