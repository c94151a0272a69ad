// deform/procrustes_options.hpp: the rotation methods stand alone (an option
// struct names one without the kernels), and each has its own name.
#include <deform/procrustes_options.hpp>  // first: it needs nothing before it

#include <catch2/catch.hpp>
#include <set>
#include <string>

TEST_CASE("every rotation method has its own name") {
  using deform::RotationMethod;
  std::set<std::string> names;
  for (RotationMethod m : {RotationMethod::JacobiSvd, RotationMethod::Fast, RotationMethod::HornJacobi,
                           RotationMethod::QcpUnchecked, RotationMethod::Mueller}) {
    const std::string name = deform::to_string(m);
    CHECK(name != "Unknown");
    CHECK(names.insert(name).second);
  }
  CHECK(names.size() == 5);
  CHECK(std::string(deform::to_string(RotationMethod::Fast)) == "Fast");
}

TEST_CASE("a value outside the rotation methods is named Unknown") {
  CHECK(std::string(deform::to_string(static_cast<deform::RotationMethod>(99))) == "Unknown");
}
