// Explicit instantiations of ArapSolver<float, 2 and 3> for deform::compiled.
#include "deform/arap.hpp"

namespace deform {
template class ArapSolver<float, 2>;
template class ArapSolver<float, 3>;
}  // namespace deform
