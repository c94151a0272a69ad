// Explicit instantiations of ArapSolver<double, 2 and 3> for deform::compiled.
#include "deform/arap.hpp"

namespace deform {
template class ArapSolver<double, 2>;
template class ArapSolver<double, 3>;
}  // namespace deform
