// detail/rotation/quaternion.hpp: the single-matrix QCP kernels compiled for
// each SIMD level agree with the portable ones.
#include <catch2/catch.hpp>

#include <deform_test/rotation_inputs.hpp>

#include "deform/procrustes.hpp"

using deform::detail::SimdLevel;

namespace {

/// The worst of orthogonality, det and suboptimality of a row-major r for M.
long double worst_error(const Eigen::Matrix3d& M, const double (&r)[9]) {
  Eigen::Matrix3d R;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) R(i, j) = r[3 * i + j];
  return deform_test::rotation_error<double, 3>(M, R).worst();
}

}  // namespace

TEST_CASE("qcp_fast_at and qcp_warm_at: at every level this CPU runs (the portable one too), what is certified meets the bar", "[procrustes][simd]") {
  deform_test::RotationInputGenerator<double, 3> gen(11);
  for (auto c : {deform_test::RotationInput::Gaussian, deform_test::RotationInput::NearRotation,
                 deform_test::RotationInput::Stretch, deform_test::RotationInput::NegDet,
                 deform_test::RotationInput::NearEqual}) {
    INFO("inputs " << deform_test::to_string(c));
    const auto M = gen.make(c, 200);
    for (int l = 0; l <= static_cast<int>(deform::detail::detect_simd_level()); ++l) {
      const auto level = static_cast<SimdLevel>(l);
      INFO("SIMD level " << deform::detail::simd_level_name(level));
      int agree = 0;
      for (const Eigen::Matrix3d& Mi : M) {
        const Eigen::Matrix3d Ms = Mi / Mi.cwiseAbs().maxCoeff();
        double m[9], r0[9], r1[9];
        deform::detail::to_row_major(Ms, m);
        const bool ok0 = deform::detail::qcp_fast_at(SimdLevel::Scalar, m, r0);
        const bool ok1 = deform::detail::qcp_fast_at(level, m, r1);
        agree += ok0 == ok1;
        if (ok1) CHECK(worst_error(Ms, r1) <= 1e-13L);
        // warm start from the optimum: certified at every level, column-major out
        const Eigen::Matrix3d P = deform::closest_rotation<double, 3>(Ms, deform::RotationMethod::JacobiSvd);
        double w[9];
        if (deform::detail::qcp_warm_at(level, Ms.data(), P.data(), 1e-14, w)) {
          Eigen::Matrix3d W = Eigen::Map<const Eigen::Matrix3d>(w);
          double rw[9];
          deform::detail::to_row_major(W, rw);
          CHECK(worst_error(Ms, rw) <= 1e-13L);
        }
      }
      CHECK(agree >= 190);  // the certificate's verdict moves only on the edge cases of rounding
    }
  }
}
