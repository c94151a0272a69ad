// ShapeMatching's state changes between steps (options, positions and
// velocities, pins) and its elastic energy (the
// cluster terms the implicit integrator minimises).
//
// Part of deform/shape_matching.hpp, which includes it after declaring the class;
// not a standalone header.
#pragma once

#ifndef DEFORM_SHAPE_MATCHING_HPP_DECLARED
#error "include <deform/shape_matching.hpp>, not detail/shape_matching/state.hpp"
#endif

namespace deform {

template <class Scalar, int Dim>
Status ShapeMatching<Scalar, Dim>::set_options(const ShapeMatchingOptions& options) noexcept {
  return detail::guarded([&] {
    if (!initialized_) return Status::not_initialized("ShapeMatching: set_options before compute");
    Status s = validate_options(options, num_clusters());
    if (!s.ok()) return s;
    const bool k_changed = static_cast<const ShapeMatchingSystem&>(options) != static_cast<const ShapeMatchingSystem&>(opt_);
    if (options.mode == ShapeMatchingMode::Quadratic && qq_.size() != member_.size()) build_quadratic_rest();
    opt_ = options;
    threads_ = detail::resolve_threads(opt_.parallel, opt_.threads);
    if (n_ >= 2 * detail::kCostlyItems) detail::reserve_threads(threads_);
    setup_planes();
    if (k_changed) factor_dirty_ = true, matrix_dirty_ = true;
    wake_all();
    return Status::Ok();
  });
}

template <class Scalar, int Dim>
Status ShapeMatching<Scalar, Dim>::pin(int i, const Vec& target) noexcept {
  if (!initialized_ || i < 0 || i >= n_) return bad_index(i);
  if (!target.allFinite()) return Status::invalid_input("pin: target of particle " + std::to_string(i) + " is not finite");
  if (!pinned_[i]) factor_dirty_ = true;
  pinned_[i] = 1;
  pin_target_[i] = target;
  x_.row(i) = target.transpose();
  v_.row(i).setZero();
  wake_all();
  return Status::Ok();
}

template <class Scalar, int Dim>
double ShapeMatching<Scalar, Dim>::elastic_energy(double k) const noexcept {
  double e = 0;
  for (int c = 0; c < num_clusters(); ++c) {
    const Vec cm = cluster_centroid(x_, c);
    Mat A = Mat::Zero();
    for (int j = offset_[c]; j < offset_[c + 1]; ++j)
      A += w_[member_[j]] * (x_.row(member_[j]).transpose() - cm) * q_[j].transpose();
    const Mat R = closest_rotation<Scalar, Dim>(A, RotationMethod::JacobiSvd);
    double ec = 0;
    for (int j = offset_[c]; j < offset_[c + 1]; ++j)
      ec += double(w_[member_[j]]) * double((x_.row(member_[j]).transpose() - cm - R * q_[j]).squaredNorm());
    e += 0.5 * (k < 0 ? cluster_k(c) : k) * ec;
  }
  return e;
}

}  // namespace deform
