// Fuzz target: closest_rotation for every method, double and float, 3D and 2D.
// Input bytes are reinterpreted as matrix entries (NaN, Inf, denormals, huge
// and tiny values included). Invariant: every call returns in finite time;
// for finite input the result is a rotation (orthogonal, det = +1); for any
// input the result is finite.
#include <deform/procrustes.hpp>

#include <cmath>
#include <cstdint>
#include <cstring>

#include "fuzz_check.hpp"

namespace {

template <class Scalar, int Dim>
void check_all_methods(const uint8_t* data, size_t size) {
  using Mat = Eigen::Matrix<Scalar, Dim, Dim>;
  if (size < sizeof(Scalar) * Dim * Dim) return;
  Mat M;
  std::memcpy(M.data(), data, sizeof(Scalar) * Dim * Dim);
  const Scalar tol = std::is_same<Scalar, float>::value ? Scalar(1e-4) : Scalar(1e-10);
  for (auto method : {deform::RotationMethod::JacobiSvd, deform::RotationMethod::Fast}) {
    const Mat R = deform::closest_rotation<Scalar, Dim>(M, method);
    FUZZ_CHECK(R.allFinite());
    FUZZ_CHECK((R.transpose() * R - Mat::Identity()).norm() < tol);
    FUZZ_CHECK(std::abs(R.determinant() - Scalar(1)) < tol);
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  check_all_methods<double, 3>(data, size);
  check_all_methods<float, 3>(data, size);
  check_all_methods<double, 2>(data, size);
  check_all_methods<float, 2>(data, size);
  return 0;
}
