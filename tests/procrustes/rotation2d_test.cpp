// Closest rotation, 2D: the closed form against the JacobiSVD reference on
// every input class that exists in 2D; each class its own TEST_CASE.
#include "procrustes/check.hpp"

#include <limits>

using namespace procrustes_test;

namespace {

template <class Scalar>
void check_class2(RotationInput c) {
  const auto M = inputs<Scalar, 2>(c);
  for (RotationMethod method : {RotationMethod::JacobiSvd, RotationMethod::Fast, RotationMethod::Mueller}) {
    Mats<Scalar, 2> R(M.size());
    for (std::size_t i = 0; i < M.size(); ++i) R[i] = deform::closest_rotation<Scalar, 2>(M[i], method);
    check_bar<Scalar, 2>(M, R, deform::to_string(method));
  }
  Mats<Scalar, 2> R(M.size()), W(M.size());
  deform::closest_rotations<Scalar, 2>(M.data(), R.data(), M.size());
  check_bar<Scalar, 2>(M, R, "batch");
  for (std::size_t i = 0; i < M.size(); ++i)
    W[i] = deform::closest_rotation_warm<Scalar, 2>(M[i], Eigen::Matrix<Scalar, 2, 2>::Identity());
  check_bar<Scalar, 2>(M, W, "warm");
}

}  // namespace

TEMPLATE_TEST_CASE("closest rotation 2D: Gaussian", "[procrustes][2d]", float, double) {
  check_class2<TestType>(RotationInput::Gaussian);
}
TEMPLATE_TEST_CASE("closest rotation 2D: near-rotations", "[procrustes][2d]", float, double) {
  check_class2<TestType>(RotationInput::NearRotation);
}
TEMPLATE_TEST_CASE("closest rotation 2D: stretches", "[procrustes][2d]", float, double) {
  check_class2<TestType>(RotationInput::Stretch);
}
TEMPLATE_TEST_CASE("closest rotation 2D: det < 0, equal singular values", "[procrustes][2d]", float, double) {
  check_class2<TestType>(RotationInput::NegDet);
  check_class2<TestType>(RotationInput::NegDetEqual);
}
TEMPLATE_TEST_CASE("closest rotation 2D: rank 1 (collinear) and zero", "[procrustes][2d]", float, double) {
  check_class2<TestType>(RotationInput::Rank1);
  check_class2<TestType>(RotationInput::Zero);
}
TEMPLATE_TEST_CASE("closest rotation 2D: near-equal singular values", "[procrustes][2d]", float, double) {
  check_class2<TestType>(RotationInput::NearEqual);
}
TEMPLATE_TEST_CASE("closest rotation 2D: tiny and huge scales", "[procrustes][2d]", float, double) {
  check_class2<TestType>(RotationInput::Tiny);
  check_class2<TestType>(RotationInput::Huge);
}
TEMPLATE_TEST_CASE("closest rotation 2D: exact rotations within a few ulp", "[procrustes][2d]", float, double) {
  check_class2<TestType>(RotationInput::ExactRotation);
  const TestType ulp = std::numeric_limits<TestType>::epsilon();
  for (const auto& m : inputs<TestType, 2>(RotationInput::ExactRotation))
    CHECK((deform::closest_rotation<TestType, 2>(m) - m).cwiseAbs().maxCoeff() <= 4 * ulp);
}
TEMPLATE_TEST_CASE("closest rotation 2D: -I and reflections", "[procrustes][2d]", float, double) {
  check_class2<TestType>(RotationInput::PiRotation);
  check_class2<TestType>(RotationInput::Reflection);
}
TEMPLATE_TEST_CASE("closest rotation 2D: NaN/Inf gives identity", "[procrustes][2d]", float, double) {
  using Mat = Eigen::Matrix<TestType, 2, 2>;
  for (const Mat& m : inputs<TestType, 2>(RotationInput::NonFinite, 20)) {
    for (RotationMethod method : {RotationMethod::JacobiSvd, RotationMethod::Fast})
      CHECK(deform::closest_rotation<TestType, 2>(m, method) == Mat::Identity());
    Mat out = Mat::Zero();
    CHECK_FALSE(deform::closest_rotation<TestType, 2>(m, out).ok());
    CHECK(out == Mat::Zero());
  }
}

TEST_CASE("closest rotation 2D: entries near DBL_MAX", "[procrustes][2d]") {
  const double big = 0.95 * std::numeric_limits<double>::max();
  Eigen::Matrix2d minus_i = -big * Eigen::Matrix2d::Identity(), turn;
  turn << 1, -1, 1, 1;  // 45 degrees, scaled
  turn *= 0.6 * std::numeric_limits<double>::max();
  for (const Eigen::Matrix2d& M : {minus_i, turn}) {
    const Eigen::Matrix2d ref = deform::closest_rotation<double, 2>(M, RotationMethod::JacobiSvd);
    for (RotationMethod method : {RotationMethod::Fast, RotationMethod::HornJacobi}) {
      INFO(deform::to_string(method));
      CHECK((deform::closest_rotation<double, 2>(M, method) - ref).norm() < 1e-14);
    }
    Eigen::Matrix2d R;
    deform::closest_rotations<double, 2>(&M, &R, 1);
    CHECK((R - ref).norm() < 1e-14);
    CHECK((deform::closest_rotation_warm<double, 2>(M, Eigen::Matrix2d::Identity()) - ref).norm() < 1e-14);
  }
}
