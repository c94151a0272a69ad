// Closest rotation, 3D: every input class of the accuracy bar is its own
// TEST_CASE, over float and double, for every exact method, the batch form
// and the warm start; approximate methods get their own (weaker) checks.
#include "procrustes/check.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

using namespace procrustes_test;

namespace {

constexpr RotationMethod kExact[] = {RotationMethod::JacobiSvd, RotationMethod::Fast, RotationMethod::HornJacobi};
constexpr RotationMethod kApprox[] = {RotationMethod::QcpUnchecked, RotationMethod::Mueller};

template <class Scalar>
void check_class(RotationInput c) {
  using Mat = Eigen::Matrix<Scalar, 3, 3>;
  const auto M = inputs<Scalar, 3>(c);
  for (RotationMethod method : kExact) {
    Mats<Scalar, 3> R(M.size());
    for (std::size_t i = 0; i < M.size(); ++i) R[i] = deform::closest_rotation<Scalar, 3>(M[i], method);
    check_bar<Scalar, 3>(M, R, deform::to_string(method));
  }
  // batch (SIMD where compiled for it), single and several threads
  for (int threads : {1, 2}) {
    Mats<Scalar, 3> R(M.size());
    deform::closest_rotations<Scalar, 3>(M.data(), R.data(), M.size(), RotationMethod::Fast, threads);
    check_bar<Scalar, 3>(M, R, threads == 1 ? "batch" : "batch, 2 threads");
    for (std::size_t i = 0; i < M.size(); ++i) CHECK(R[i].allFinite());
  }
  // warm start from the optimum turned by ~0.05 rad, and from a random rotation
  deform_test::RotationInputGenerator<Scalar, 3> gen(7);
  Mats<Scalar, 3> Rw(M.size()), Rr(M.size()), Rb(M.size());
  std::vector<float> q(4 * M.size());  // the same starts as single-precision quaternions (ARAP's warm state)
  for (std::size_t i = 0; i < M.size(); ++i) {
    const Mat R0 = deform::closest_rotation<Scalar, 3>(M[i], RotationMethod::JacobiSvd);
    Eigen::Matrix<long double, 3, 1> axis(gen.normal(), gen.normal(), gen.normal());
    const Mat turn = Eigen::AngleAxis<long double>(0.05L, axis.normalized()).toRotationMatrix().template cast<Scalar>();
    Rw[i] = deform::closest_rotation_warm<Scalar, 3>(M[i], Mat(R0 * turn));
    Rr[i] = deform::closest_rotation_warm<Scalar, 3>(M[i], Mat(gen.rot().template cast<Scalar>()));
    Rb[i] = R0 * turn;
    deform::detail::store_quaternion(deform::detail::matrix_to_quaternion(Rb[i].template cast<double>()), &q[4 * i]);
  }
  const Mats<Scalar, 3> starts = Rb;
  const std::vector<float> q_starts = q;
  check_bar<Scalar, 3>(M, Rw, "warm from 0.05 rad");
  check_bar<Scalar, 3>(M, Rr, "warm from a random rotation");
  deform::closest_rotations_warm<Scalar, 3>(M.data(), Rb.data(), M.size());
  check_bar<Scalar, 3>(M, Rb, "batch warm");
  Mats<Scalar, 3> Rq(M.size());
  deform::detail::closest_rotations_warm3_quat<Scalar>(M.data(), q.data(), Rq.data(), M.size());
  check_bar<Scalar, 3>(M, Rq, "batch warm from float quaternions");
  for (std::size_t i = 0; i < M.size(); ++i) {  // the state moved on to the results
    const Eigen::Vector4d qi(q[4 * i], q[4 * i + 1], q[4 * i + 2], q[4 * i + 3]);
    CHECK((deform::detail::quaternion_matrix(qi) - Rq[i].template cast<double>()).cwiseAbs().maxCoeff() <= 1e-6);
  }
  // the batches at every SIMD level this CPU runs, whatever the process's own
  for (int l = 0; l <= static_cast<int>(deform::detail::detect_simd_level()); ++l) {
    const auto level = static_cast<deform::detail::SimdLevel>(l);
    INFO("SIMD level " << deform::detail::simd_level_name(level));
    Mats<Scalar, 3> R(M.size()), W = starts, Q(M.size());
    std::vector<float> qs = q_starts;
    deform::detail::closest_rotations_fast3_at<Scalar>(level, M.data(), R.data(), M.size());
    check_bar<Scalar, 3>(M, R, "batch at this level");
    deform::detail::closest_rotations_warm3_at<Scalar>(level, M.data(), W.data(), M.size());
    check_bar<Scalar, 3>(M, W, "batch warm at this level");
    deform::detail::closest_rotations_warm3_quat_at<Scalar>(level, M.data(), qs.data(), Q.data(), M.size());
    check_bar<Scalar, 3>(M, Q, "batch warm from quaternions at this level");
  }
  // approximate methods: always a proper rotation, finite time
  for (RotationMethod method : kApprox) {
    for (const Mat& m : M) {
      const Mat R = deform::closest_rotation<Scalar, 3>(m, method);
      const auto e = deform_test::rotation_error<Scalar, 3>(m, R);
      INFO(deform::to_string(method));
      CHECK(e.orth <= bar<Scalar>());
      CHECK(e.det <= bar<Scalar>());
    }
  }
}

}  // namespace

TEMPLATE_TEST_CASE("closest rotation: Gaussian matrices", "[procrustes]", float, double) {
  check_class<TestType>(RotationInput::Gaussian);
}
TEMPLATE_TEST_CASE("closest rotation: near-rotations R(I+E), |E| ~ 1e-2", "[procrustes]", float, double) {
  check_class<TestType>(RotationInput::NearRotation);
}
TEMPLATE_TEST_CASE("closest rotation: stretches up to 1e4:1", "[procrustes]", float, double) {
  check_class<TestType>(RotationInput::Stretch);
}
TEMPLATE_TEST_CASE("closest rotation: det(M) < 0", "[procrustes]", float, double) {
  check_class<TestType>(RotationInput::NegDet);
}
TEMPLATE_TEST_CASE("closest rotation: det(M) < 0 with s2 = s3 (optimum not unique)", "[procrustes]", float,
                   double) {
  check_class<TestType>(RotationInput::NegDetEqual);
}
TEMPLATE_TEST_CASE("closest rotation: rank 2 (coplanar points)", "[procrustes]", float, double) {
  check_class<TestType>(RotationInput::Rank2);
}
TEMPLATE_TEST_CASE("closest rotation: rank 1 (collinear points)", "[procrustes]", float, double) {
  check_class<TestType>(RotationInput::Rank1);
}
TEMPLATE_TEST_CASE("closest rotation: zero matrix gives identity", "[procrustes]", float, double) {
  check_class<TestType>(RotationInput::Zero);
  using Mat = Eigen::Matrix<TestType, 3, 3>;
  for (RotationMethod m : kExact) CHECK(deform::closest_rotation<TestType, 3>(Mat::Zero(), m) == Mat::Identity());
}
TEMPLATE_TEST_CASE("closest rotation: near-equal singular values (1 +- 1e-9)", "[procrustes]", float, double) {
  check_class<TestType>(RotationInput::NearEqual);
}
TEMPLATE_TEST_CASE("closest rotation: tiny scale (1e-30, float 1e-18)", "[procrustes]", float, double) {
  check_class<TestType>(RotationInput::Tiny);
}
TEMPLATE_TEST_CASE("closest rotation: huge scale (1e+30, float 1e+18)", "[procrustes]", float, double) {
  check_class<TestType>(RotationInput::Huge);
}
TEMPLATE_TEST_CASE("closest rotation: exact rotations come back within a few ulp", "[procrustes]", float,
                   double) {
  check_class<TestType>(RotationInput::ExactRotation);
  const auto M = inputs<TestType, 3>(RotationInput::ExactRotation);
  const TestType ulp = std::numeric_limits<TestType>::epsilon();
  for (RotationMethod method : {RotationMethod::Fast, RotationMethod::JacobiSvd}) {
    TestType worst = 0;
    for (const auto& m : M) worst = std::max(worst, (deform::closest_rotation<TestType, 3>(m, method) - m).cwiseAbs().maxCoeff());
    INFO(deform::to_string(method) << ": max entry change " << worst / ulp << " ulp");
    CHECK(worst <= 4 * ulp);
  }
}
TEMPLATE_TEST_CASE("closest rotation: the batch returns exact rotations within a few ulp", "[procrustes]", float,
                   double) {
  // the float batch takes the eigenvector from adjugate column 0 unless |q0|
  // is small: its error must stay below float rounding (pi rotations included)
  auto M = inputs<TestType, 3>(RotationInput::ExactRotation, 512);
  const auto P = inputs<TestType, 3>(RotationInput::PiRotation, 64);
  M.insert(M.end(), P.begin(), P.end());
  Mats<TestType, 3> R(M.size());
  deform::closest_rotations<TestType, 3>(M.data(), R.data(), M.size());
  const TestType ulp = std::numeric_limits<TestType>::epsilon();
  TestType worst = 0;
  for (std::size_t i = 0; i < M.size(); ++i) worst = std::max(worst, (R[i] - M[i]).cwiseAbs().maxCoeff());
  INFO("batch: max entry change " << worst / ulp << " ulp");
  CHECK(worst <= 4 * ulp);
}
TEMPLATE_TEST_CASE("closest rotation: pi rotations diag(1,-1,-1)", "[procrustes]", float, double) {
  check_class<TestType>(RotationInput::PiRotation);
}
TEMPLATE_TEST_CASE("closest rotation: reflections -I, diag(1,1,-1)", "[procrustes]", float, double) {
  check_class<TestType>(RotationInput::Reflection);
}
TEMPLATE_TEST_CASE("closest rotation: NaN/Inf input gives identity and InvalidInput", "[procrustes]", float,
                   double) {
  using Mat = Eigen::Matrix<TestType, 3, 3>;
  const auto M = inputs<TestType, 3>(RotationInput::NonFinite, 40);
  for (const Mat& m : M) {
    for (RotationMethod method : {RotationMethod::JacobiSvd, RotationMethod::Fast, RotationMethod::HornJacobi,
                                  RotationMethod::QcpUnchecked, RotationMethod::Mueller})
      CHECK(deform::closest_rotation<TestType, 3>(m, method) == Mat::Identity());
    Mat out = Mat::Constant(TestType(7));
    const deform::Status st = deform::closest_rotation<TestType, 3>(m, out);
    CHECK(st.code() == deform::StatusCode::InvalidInput);
    CHECK(st.message().find("not finite") != std::string::npos);
    CHECK(out == Mat::Constant(TestType(7)));  // untouched on failure
    CHECK(deform::closest_rotation_warm<TestType, 3>(m, Mat::Identity()) == Mat::Identity());
  }
  Mats<TestType, 3> R(M.size());
  deform::closest_rotations<TestType, 3>(M.data(), R.data(), M.size());
  for (const Mat& r : R) CHECK(r == Mat::Identity());
}

TEST_CASE("closest rotation: Status form succeeds on finite input", "[procrustes]") {
  const Eigen::Matrix3d M = inputs<double, 3>(RotationInput::Gaussian, 1)[0];
  Eigen::Matrix3d R;
  REQUIRE(deform::closest_rotation<double, 3>(M, R).ok());
  CHECK((R - deform::closest_rotation<double, 3>(M, RotationMethod::JacobiSvd)).norm() < 1e-12);
}

TEST_CASE("closest rotation: the fast path is taken on Gaussian input", "[procrustes]") {
  // the certificate must not push common input onto the slow fallback
  const auto M = inputs<double, 3>(RotationInput::Gaussian, 500);
  int fallbacks = 0;
  for (const auto& m : M) {
    deform::detail::RotationPath path;
    deform::detail::rotation_fast3(m, path);
    fallbacks += path != deform::detail::RotationPath::Fast;
  }
  CHECK(fallbacks <= 5);
}

TEST_CASE("closest rotation: Mueller warm start converges near the optimum", "[procrustes]") {
  const auto M = inputs<double, 3>(RotationInput::NearRotation, 100);
  Mats<double, 3> R(M.size());
  for (std::size_t i = 0; i < M.size(); ++i)
    R[i] = deform::closest_rotation_mueller<double>(
        M[i], deform::closest_rotation<double, 3>(M[i], RotationMethod::JacobiSvd), 20);
  check_bar<double, 3>(M, R, "Mueller from the optimum", 1e-12L);
}

TEST_CASE("closest rotation: the warm start is certified from 0.05 rad on Gaussian input", "[procrustes]") {
  // the Kato-Temple certificate must not send common warm input to the cold path
  const auto M = inputs<double, 3>(RotationInput::Gaussian, 500);
  deform_test::RotationInputGenerator<double, 3> gen(11);
  int cold = 0;
  for (const auto& m : M) {
    const Eigen::Matrix3d R0 = deform::closest_rotation<double, 3>(m, RotationMethod::JacobiSvd);
    Eigen::Matrix<long double, 3, 1> axis(gen.normal(), gen.normal(), gen.normal());
    const Eigen::Matrix3d Rp =
        R0 * Eigen::AngleAxis<long double>(0.05L, axis.normalized()).toRotationMatrix().cast<double>();
    Eigen::Matrix3d R;
    cold += !deform::detail::rotation_warm3(m, Rp, R, 1e-14);
  }
  CHECK(cold <= 10);
}

TEST_CASE("closest rotation: warm start rejects a non-orthonormal R_prev", "[procrustes]") {
  const auto M = inputs<double, 3>(RotationInput::NearRotation, 50);
  for (const auto& m : M) {
    Eigen::Matrix3d R0 = deform::closest_rotation<double, 3>(m, RotationMethod::JacobiSvd), R;
    CHECK(deform::detail::rotation_warm3(m, R0, R, 1e-14));
    R0(1, 2) += 1e-10;
    CHECK(!deform::detail::rotation_warm3(m, R0, R, 1e-14));
    Mats<double, 3> one{m}, out{R0};
    deform::closest_rotations_warm<double, 3>(one.data(), out.data(), 1);  // cold, still at the bar
    check_bar<double, 3>(one, out, "warm from a non-orthonormal R_prev");
  }
}

TEST_CASE("closest rotation: warm start certificate survives det < 0 with s2 - s3 ~ 1e-10", "[procrustes]") {
  // regression: det B0 at rounding level passed a too-small Sylvester margin
  // (the bench's near_equal input 3951 came back 1e-8 suboptimal)
  deform_test::RotationInputGenerator<double, 3> gen(2024 + static_cast<unsigned>(RotationInput::NearEqual));
  const auto M = gen.make(RotationInput::NearEqual, 4096);
  Mats<double, 3> R(M.size());
  for (std::size_t i = 0; i < M.size(); ++i) {
    const Eigen::Matrix3d R0 = deform::closest_rotation<double, 3>(M[i], RotationMethod::JacobiSvd);
    Eigen::Matrix<long double, 3, 1> axis(gen.normal(), gen.normal(), gen.normal());
    R[i] = R0 * Eigen::AngleAxis<long double>(0.05L, axis.normalized()).toRotationMatrix().cast<double>();
  }
  Mats<double, 3> W(M.size());
  for (std::size_t i = 0; i < M.size(); ++i) W[i] = deform::closest_rotation_warm<double, 3>(M[i], R[i]);
  check_bar<double, 3>(M, W, "warm, near-equal singular values");
  deform::closest_rotations_warm<double, 3>(M.data(), R.data(), M.size());
  check_bar<double, 3>(M, R, "batch warm, near-equal singular values");
}

TEMPLATE_TEST_CASE("closest rotation: flat one-ring covariances (rank 2, s1 ~ s2) give the optimum itself",
                   "[procrustes]", float, double) {
  // The covariance of a cell of a flat, regular mesh: rest edges in a plane,
  // evenly spread (s1 ~ s2, s3 = 0), deformed edges close to a rotation of
  // them. The trace metric of the bar is second order in the rotation's
  // error, so this checks the rotation against the optimum directly: ARAP's
  // right-hand side is linear in it. libigl's single-precision fits are off
  // by up to 7e-5 on such cells of the ARAP bench's grid (bench/peer_igl_arap.py).
  using MatL = Eigen::Matrix<long double, 3, 3>;
  using VecL = Eigen::Matrix<long double, 3, 1>;
  deform_test::RotationInputGenerator<TestType, 3> gen(77);
  Mats<TestType, 3> M;
  std::vector<MatL> optimum;
  for (int k = 0; k < 400; ++k) {
    const MatL Q = gen.rot(), R = gen.rot();
    const int ring = 4 + k % 5;                          // 4 to 8 neighbours
    const long double jitter = k % 2 ? 1e-3L : 0.1L;     // how far from evenly spread
    MatL m = MatL::Zero();
    for (int j = 0; j < ring; ++j) {
      const long double a = 2 * 3.14159265358979323846L * (j + jitter * gen.normal()) / ring;
      const VecL e = Q * VecL(std::cos(a), std::sin(a), 0);
      const VecL d = R * (e + 1e-3L * VecL(gen.normal(), gen.normal(), gen.normal()));
      m += (1 + 0.1L * gen.uni()) * d * e.transpose();
    }
    M.push_back(m.cast<TestType>());
    const MatL mr = M.back().template cast<long double>();  // the optimum of the rounded input
    Eigen::JacobiSVD<MatL> svd(mr, Eigen::ComputeFullU | Eigen::ComputeFullV);
    MatL U = svd.matrixU();
    if ((U * svd.matrixV().transpose()).determinant() < 0) U.col(2) = -U.col(2);
    optimum.push_back(U * svd.matrixV().transpose());
  }
  const bool is_double = std::is_same<TestType, double>::value;
  const long double tol = is_double ? 1e-13L : 1e-6L;
  auto check = [&](const Mats<TestType, 3>& R, const char* what, long double tol) {
    long double worst = 0;
    for (std::size_t i = 0; i < M.size(); ++i)
      worst = std::max(worst, (R[i].template cast<long double>() - optimum[i]).cwiseAbs().maxCoeff());
    INFO(what << ": largest entry difference to the optimum " << double(worst));
    CHECK(worst <= tol);
  };
  for (RotationMethod method : kExact) {
    Mats<TestType, 3> R(M.size());
    for (std::size_t i = 0; i < M.size(); ++i) R[i] = deform::closest_rotation<TestType, 3>(M[i], method);
    check(R, deform::to_string(method), tol);
  }
  Mats<TestType, 3> R(M.size());
  deform::closest_rotations<TestType, 3>(M.data(), R.data(), M.size());
  check(R, "batch", tol);
  for (std::size_t i = 0; i < M.size(); ++i)  // warm from the optimum turned by ~0.05 rad
    R[i] = (optimum[i] * Eigen::AngleAxis<long double>(0.05L, VecL(1, 2, 3).normalized()).toRotationMatrix())
               .template cast<TestType>();
  // The warm start certifies the trace to 1e-15 |M|_F, which bounds the angle
  // only by ~5e-8 here; from 0.05 rad its one Newton step lands at 6e-11
  // (double), and from the last iteration's rotation, as ARAP calls it, closer.
  deform::closest_rotations_warm<TestType, 3>(M.data(), R.data(), M.size());
  check(R, "batch warm", is_double ? 1e-9L : 1e-6L);
}
