// Explicit instantiations of ShapeMatchingImplicit<float, 2 and 3> for deform::compiled.
#include "deform/shape_matching_implicit.hpp"

namespace deform {
template class ShapeMatchingImplicit<float, 2>;
template class ShapeMatchingImplicit<float, 3>;
}  // namespace deform
