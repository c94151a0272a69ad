// The closest-rotation methods, on their own so that option structs can name
// one without the kernels (deform/procrustes.hpp has the functions).
#pragma once

namespace deform {

/// How the closest rotation is computed (accuracy: deform/procrustes.hpp's
/// file comment and docs/procrustes.md).
enum class RotationMethod {
  JacobiSvd,     ///< Eigen::JacobiSVD with the sign fix: the reference
  Fast,          ///< the library's fastest method that meets the accuracy bar
  HornJacobi,    ///< Horn's quaternion via cyclic Jacobi on the 4x4
  QcpUnchecked,  ///< QCP without certificate/fallback: approximate
  Mueller        ///< Mueller et al. 2016, 20 iterations from identity: approximate
};

/// Short name, e.g. "Fast" (bench output).
inline const char* to_string(RotationMethod m) noexcept {
  switch (m) {
    case RotationMethod::JacobiSvd: return "JacobiSvd";
    case RotationMethod::Fast: return "Fast";
    case RotationMethod::HornJacobi: return "HornJacobi";
    case RotationMethod::QcpUnchecked: return "QcpUnchecked";
    case RotationMethod::Mueller: return "Mueller";
  }
  return "Unknown";
}

}  // namespace deform
