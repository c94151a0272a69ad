// Explicit instantiations of ShapeMatching<float, 2 and 3> for deform::compiled.
#include "deform/shape_matching.hpp"

namespace deform {
template class ShapeMatching<float, 2>;
template class ShapeMatching<float, 3>;
}  // namespace deform
