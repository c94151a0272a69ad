// A project that only knows deform through find_package(deform).
#include <deform/status.hpp>
#include <deform/io/obj.hpp>

#include <sstream>

int main() {
  std::istringstream in("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  const deform::Status s = deform::read_obj(in, V, F);
  return (s.ok() && V.rows() == 3 && F.rows() == 1) ? 0 : 1;
}
