// Explicit instantiations of ShapeMatching<double, 2 and 3> for deform::compiled.
#include "deform/shape_matching.hpp"

namespace deform {
template class ShapeMatching<double, 2>;
template class ShapeMatching<double, 3>;
}  // namespace deform
