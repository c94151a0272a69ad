// The main demo (grows with the library): fits a rotation and reports it.
#include <deform/procrustes.hpp>

#include <cstdio>

int main(int argc, char** argv) {
  (void)argc;
  (void)argv;
  const Eigen::Matrix3d M = Eigen::Matrix3d::Random();
  const Eigen::Matrix3d R = deform::closest_rotation<double, 3>(M);
  std::printf("closest rotation det = %.15f\n", R.determinant());
  return 0;
}
