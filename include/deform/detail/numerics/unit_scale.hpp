// Scaling by a power of two to unit size. It is exact in binary floating
// point, so a shape test or a dimensionless quantity computed afterwards is
// what it would be unscaled, while the squares and cross products of the
// scaled points neither overflow nor underflow, whatever the mesh's units.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cmath>

namespace deform::detail {

/// e such that the largest |coordinate| of p[0..count) lies in [2^e, 2^(e+1)),
/// so p * 2^-e is of unit size; 0 when they are all 0 or one is not finite.
template <class Vec>
int unit_exponent(const Vec* p, int count) {
  double size = 0;
  for (int k = 0; k < count; ++k) size = std::max(size, static_cast<double>(p[k].cwiseAbs().maxCoeff()));
  return size > 0 && std::isfinite(size) ? std::ilogb(size) : 0;
}

}  // namespace deform::detail
