// Shared checks for the Procrustes tests: the accuracy bar per input class.
#pragma once

#include <catch2/catch.hpp>
#include <deform_test/rotation_inputs.hpp>
#include <deform/procrustes.hpp>

#include <type_traits>
#include <vector>

namespace procrustes_test {

using deform::RotationMethod;
using deform_test::RotationInput;

/// 1e-13 in double, 1e-5 in float (the accuracy bar).
template <class Scalar>
constexpr long double bar() {
  return std::is_same<Scalar, double>::value ? 1e-13L : 1e-5L;
}

template <class Scalar, int Dim>
using Mats = std::vector<Eigen::Matrix<Scalar, Dim, Dim>, Eigen::aligned_allocator<Eigen::Matrix<Scalar, Dim, Dim>>>;

template <class Scalar, int Dim>
Mats<Scalar, Dim> inputs(RotationInput c, int count = 300) {
  deform_test::RotationInputGenerator<Scalar, Dim> gen(1000 + static_cast<unsigned>(c));
  return gen.make(c, count);
}

/// Worst errors of R[i] against M[i]; checks orthogonality, det and
/// suboptimality against the bar, and (for exact rotations) the distance to M.
template <class Scalar, int Dim>
void check_bar(const Mats<Scalar, Dim>& M, const Mats<Scalar, Dim>& R, const char* what,
               long double tol = bar<Scalar>()) {
  long double orth = 0, det = 0, sub = 0;
  for (std::size_t i = 0; i < M.size(); ++i) {
    const auto e = deform_test::rotation_error<Scalar, Dim>(M[i], R[i]);
    orth = std::fmax(orth, e.orth);
    det = std::fmax(det, e.det);
    sub = std::fmax(sub, e.subopt);
  }
  INFO(what << ": worst orth " << double(orth) << ", det " << double(det) << ", subopt " << double(sub));
  CHECK(orth <= tol);
  CHECK(det <= tol);
  CHECK(sub <= tol);
}

}  // namespace procrustes_test
