// Explicit instantiations of ShapeMatchingImplicit<double, 2 and 3> for deform::compiled.
#include "deform/shape_matching_implicit.hpp"

namespace deform {
template class ShapeMatchingImplicit<double, 2>;
template class ShapeMatchingImplicit<double, 3>;
}  // namespace deform
