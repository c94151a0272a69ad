// Built against deform::deform alone, with cholmod.h on the include path: the
// explicit integrator must compile and link without CHOLMOD, and the Implicit
// integrator must be refused with a status that names the class to use.
#include <cstdio>
#include <string>

#include "deform/clusters.hpp"
#include "deform/shape_matching.hpp"

int main() {
  Eigen::Matrix<double, Eigen::Dynamic, 3> x(4, 3);
  x << 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1;
  const Eigen::VectorXd m = Eigen::VectorXd::Ones(4);
  deform::ShapeMatching<double, 3> sim;
  deform::ShapeMatchingOptions o;
  if (!sim.compute(x, m, {{0, 1, 2, 3}}, o).info().ok()) return std::puts(sim.info().message().c_str()), 1;
  if (!sim.step(0.01).status.ok()) return 2;
  o.integrator = deform::ShapeMatchingIntegrator::Implicit;
  const deform::Status s = sim.set_options(o);
  if (s.ok() || s.message().find("ShapeMatchingImplicit") == std::string::npos) return 3;
  return sim.options().integrator == deform::ShapeMatchingIntegrator::Explicit ? 0 : 4;
}
