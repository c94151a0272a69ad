// Input classes and long-double error metrics for the closest-rotation
// kernels: shared by the tests (tests/procrustes) and bench/bench_procrustes.cpp
// so both measure exactly the same inputs. A test and bench helper: not installed.
#pragma once

#include <Eigen/Core>
#include <Eigen/LU>
#include <Eigen/SVD>
#include <cmath>
#include <cstdint>
#include <limits>
#include <random>
#include <type_traits>
#include <vector>

namespace deform_test {

/// The input classes of the accuracy bar (fixed seeds).
enum class RotationInput {
  Gaussian,       ///< i.i.d. N(0, 1) entries
  NearRotation,   ///< R (I + E), |E|_F ~ 1e-2
  Stretch,        ///< U diag(s) V^T, s log-uniform in [1, 1e4], det > 0, extremes 1e4:1:1 included
  NegDet,         ///< det M < 0, distinct singular values in [0.1, 2]
  NegDetEqual,    ///< det M < 0 with s2 = s3 (optimum not unique)
  Rank2,          ///< M = sum b_i a_i^T with coplanar a_i
  Rank1,          ///< collinear a_i
  Zero,           ///< M = 0
  NearEqual,      ///< singular values 1 +- 1e-9, either sign of det
  Tiny,           ///< Gaussian * 1e-30 (float: 1e-18)
  Huge,           ///< Gaussian * 1e+30 (float: 1e+18)
  ExactRotation,  ///< random rotations (rounded to Scalar)
  PiRotation,     ///< diag(1,-1,-1) and its permutations, and pi rotations about random axes
  Reflection,     ///< -I, diag(1,1,-1) and permutations, Q diag(1,1,-1) Q^T, -Q
  NonFinite       ///< NaN / Inf entries
};

constexpr int kRotationInputCount = 15;

inline const char* to_string(RotationInput c) {
  constexpr const char* names[kRotationInputCount] = {
      "gaussian", "near_rotation", "stretch", "negdet", "negdet_equal", "rank2", "rank1", "zero", "near_equal",
      "tiny", "huge", "exact_rotation", "pi_rotation", "reflection", "nonfinite"};
  return names[static_cast<int>(c)];
}

template <class Scalar, int Dim>
class RotationInputGenerator {
 public:
  using Mat = Eigen::Matrix<Scalar, Dim, Dim>;
  using MatL = Eigen::Matrix<long double, Dim, Dim>;
  using VecL = Eigen::Matrix<long double, Dim, 1>;

  explicit RotationInputGenerator(std::uint64_t seed) : rng_(seed) {}

  /// `count` matrices of class c.
  std::vector<Mat, Eigen::aligned_allocator<Mat>> make(RotationInput c, int count) {
    std::vector<Mat, Eigen::aligned_allocator<Mat>> out;
    out.reserve(static_cast<std::size_t>(count));
    const bool f = std::is_same<Scalar, float>::value;
    for (int k = 0; k < count; ++k) {
      MatL M;
      switch (c) {
        case RotationInput::Gaussian: M = gauss(); break;
        case RotationInput::NearRotation: M = rot() * (MatL::Identity() + gauss() * (1e-2L / Dim)); break;
        case RotationInput::Stretch: {
          VecL s;
          for (int i = 0; i < Dim; ++i) s(i) = std::pow(10.0L, 4 * uni());
          if (k % 4 == 0) {  // the extreme 1e4 : 1 : 1
            s.setOnes();
            s(k % Dim) = 1e4L;
          }
          M = rot() * s.asDiagonal() * rot();
          break;
        }
        case RotationInput::NegDet: M = with_sv(0.1L, 2.0L, -1); break;
        case RotationInput::NegDetEqual: {
          VecL s = VecL::Constant(0.1L + uni());
          s(0) = s(1) + 0.1L + uni();
          if (k % 3 == 0) s.tail(Dim - 1).setConstant(s(0));  // all equal: -Q
          M = rot() * s.asDiagonal() * refl() * rot();
          break;
        }
        case RotationInput::Rank2: M = from_points(Dim - 1); break;
        case RotationInput::Rank1: M = from_points(1); break;
        case RotationInput::Zero: M.setZero(); break;
        case RotationInput::NearEqual: {
          VecL s;
          for (int i = 0; i < Dim; ++i) s(i) = 1 + (f ? 1e-6L : 1e-9L) * (2 * uni() - 1);
          M = rot() * s.asDiagonal() * (k % 2 ? refl() : MatL::Identity()) * rot();
          break;
        }
        case RotationInput::Tiny: M = gauss() * (f ? 1e-18L : 1e-30L); break;
        case RotationInput::Huge: M = gauss() * (f ? 1e18L : 1e30L); break;
        case RotationInput::ExactRotation: M = rot(); break;
        case RotationInput::PiRotation: {
          M = -MatL::Identity();
          M(k % Dim, k % Dim) = 1;
          if (Dim == 2) M = -MatL::Identity();
          if (k >= Dim) {
            const MatL Q = rot();
            M = Q * M * Q.transpose();
          }
          break;
        }
        case RotationInput::Reflection: {
          M = MatL::Identity();
          if (k % 4 == 0) {
            M = -M;
          } else {
            M(k % Dim, k % Dim) = -1;
          }
          if (k >= 4) {
            const MatL Q = rot();
            M = (k % 2 ? Q * M * Q.transpose() : MatL(-Q));
          }
          break;
        }
        case RotationInput::NonFinite: {
          M = gauss();
          const long double bad[3] = {std::numeric_limits<long double>::quiet_NaN(),
                                      std::numeric_limits<long double>::infinity(),
                                      -std::numeric_limits<long double>::infinity()};
          M(k % Dim, (k / Dim) % Dim) = bad[k % 3];
          if (k % 5 == 4) M.setConstant(bad[k % 3]);
          break;
        }
      }
      out.push_back(M.template cast<Scalar>());
    }
    return out;
  }

  /// A random rotation (uniform: normalized Gaussian quaternion / angle).
  MatL rot() {
    if constexpr (Dim == 2) {
      const long double a = 2 * 3.14159265358979323846L * uni();
      MatL R;
      R << std::cos(a), -std::sin(a), std::sin(a), std::cos(a);
      return R;
    } else {
      Eigen::Matrix<long double, 4, 1> q;
      for (int i = 0; i < 4; ++i) q(i) = normal();
      q.normalize();
      const long double w = q(0), x = q(1), y = q(2), z = q(3);
      MatL R;
      R << 1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y), 2 * (x * y + w * z),
          1 - 2 * (x * x + z * z), 2 * (y * z - w * x), 2 * (x * z - w * y), 2 * (y * z + w * x),
          1 - 2 * (x * x + y * y);
      return R;
    }
  }

  long double uni() { return std::uniform_real_distribution<long double>(0, 1)(rng_); }
  long double normal() { return std::normal_distribution<long double>(0, 1)(rng_); }
  MatL gauss() {
    MatL M;
    for (int i = 0; i < Dim * Dim; ++i) M.data()[i] = normal();
    return M;
  }

 private:
  static MatL refl() {
    MatL D = MatL::Identity();
    D(Dim - 1, Dim - 1) = -1;
    return D;
  }
  MatL with_sv(long double lo, long double hi, int det_sign) {
    VecL s;
    for (int i = 0; i < Dim; ++i) s(i) = lo + (hi - lo) * uni();
    return rot() * s.asDiagonal() * (det_sign < 0 ? refl() : MatL::Identity()) * rot();
  }
  // M = sum_i b_i a_i^T for 12 points a_i spanning `rank` dimensions, b_i = R a_i + t + noise.
  MatL from_points(int rank) {
    const MatL Q = rot(), R = rot();
    MatL M = MatL::Zero();
    for (int i = 0; i < 12; ++i) {
      VecL a = VecL::Zero();
      for (int d = 0; d < rank; ++d) a(d) = normal();
      a = Q * a;
      // noise only within the span keeps the rank exact
      VecL b = R * (a + 0.05L * a.norm() * Q.col(0) * normal());
      M += b * a.transpose();
    }
    return M;
  }
  std::mt19937_64 rng_;
};

/// tr_opt / |M|_F = (s1 + .. + sign(det M) s_Dim) / |M|_F in long double
/// (0 for M = 0 or non-finite M): the reference optimum.
template <class Scalar, int Dim>
long double optimal_trace_ratio(const Eigen::Matrix<Scalar, Dim, Dim>& M_in) {
  using MatL = Eigen::Matrix<long double, Dim, Dim>;
  const MatL M = M_in.template cast<long double>();
  if (!M.allFinite()) return 0;
  const long double fro = M.norm();
  if (!(fro > 0)) return 0;
  const MatL Ms = M / fro;  // avoids 1e30^2 issues
  Eigen::JacobiSVD<MatL> svd(Ms);
  auto s = svd.singularValues();
  if (Ms.determinant() < 0) s(Dim - 1) = -s(Dim - 1);
  return s.sum();
}

/// Errors of a computed rotation R for input M, in long double:
/// orthogonality |R^T R - I|_F, |det R - 1|, suboptimality (tr_opt - tr(R^T M)) / |M|_F
/// (0 for M = 0), and the max-entry distance to M (for exact-rotation inputs).
struct RotationError {
  long double orth = 0, det = 0, subopt = 0, to_input = 0;
  long double worst() const { return std::fmax(std::fmax(orth, det), subopt); }
};

template <class Scalar, int Dim>
RotationError rotation_error(const Eigen::Matrix<Scalar, Dim, Dim>& M_in, const Eigen::Matrix<Scalar, Dim, Dim>& R_in) {
  using MatL = Eigen::Matrix<long double, Dim, Dim>;
  const MatL M = M_in.template cast<long double>(), R = R_in.template cast<long double>();
  RotationError e;
  e.orth = (R.transpose() * R - MatL::Identity()).norm();
  e.det = std::fabs(R.determinant() - 1);
  e.to_input = (R - M).cwiseAbs().maxCoeff();
  if (!R.allFinite()) {
    e.orth = e.det = e.subopt = std::numeric_limits<long double>::infinity();
    return e;
  }
  if (!M.allFinite()) return e;
  const long double fro = M.norm();
  if (!(fro > 0)) return e;
  e.subopt = std::fmax(optimal_trace_ratio<Scalar, Dim>(M_in) - (R.transpose() * (M / fro)).trace(), 0.0L);
  return e;
}

}  // namespace deform_test
