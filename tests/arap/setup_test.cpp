// ARAP options: ArapSetup holds exactly the settings that shape the factor.
// compute() on the same mesh with an equal setup changes handles by row
// updates whatever per-solve settings change; a change to any setup field
// builds a new factor.
#include <catch2/catch.hpp>

#include <deform/mesh/generators.hpp>
#include <deform_test/field_count.hpp>

#include <numeric>
#include <tuple>

#include "arap_fixtures.hpp"

using deform::ArapOptions;
using deform::ArapSetup;
using deform::ArapSolver;

namespace {

struct FieldCountProbe {
  int a;
  double b;
  std::vector<int> c;
};
static_assert(deform_test::field_count<FieldCountProbe>() == 3, "field_count counts the fields of a plain aggregate");

// A field added to ArapSetup but not to its fields() would be ignored when
// compute() decides whether the factor can be kept.
static_assert(deform_test::field_count<ArapSetup>() == std::tuple_size_v<decltype(ArapSetup{}.fields())>,
              "ArapSetup::fields() must list every field of ArapSetup");

struct Scene {
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  std::vector<int> first, second;  // two handle sets a few rows apart
  Scene() {
    deform::mesh::make_tube(8, 16, 0.5, 4.0, V, F);
    first = arap_test::ends(V, 1e-9, 4.0 - 1e-9);
    second = first;
    second.push_back(static_cast<int>(V.rows()) / 2);  // one more handle in the middle
  }
};

/// compute(first, defaults), then compute(second, changed): true when the
/// second call kept the factor (row updates), false when it built a new one.
bool kept_factor(const Scene& s, const ArapOptions& changed) {
  ArapSolver<double, 3> solver;
  REQUIRE(solver.compute(s.V, s.F, s.first, ArapOptions{}).info().ok());
  REQUIRE(solver.diagnostics().row_updates == 0);
  REQUIRE(solver.compute(s.V, s.F, s.second, changed).info().ok());
  return solver.diagnostics().row_updates > 0;
}

}  // namespace

TEST_CASE("ARAP setup: per-solve options change without a new factor") {
  const Scene s;
  ArapOptions o;
  CHECK(kept_factor(s, o));
  o.max_iterations = 7;
  o.tolerance = 1e-3;
  o.displacement_tolerance = 0;
  o.max_seconds = 5;
  o.acceleration = deform::ArapAcceleration::Anderson;
  o.anderson_window = 3;
  o.lbfgs_memory = 2;
  o.threads = 1;
  o.rotation_method = deform::RotationMethod::JacobiSvd;
  o.warm_start_rotations = false;
  o.initial_rotations = deform::ArapInitialRotations::FromGuess;
  o.on_iteration = [](int, double, double) { return true; };
  CHECK(kept_factor(s, o));
}

TEST_CASE("ARAP setup: every setup field, changed, builds a new factor") {
  const Scene s;
  std::vector<int> all(static_cast<std::size_t>(s.V.rows()));
  std::iota(all.begin(), all.end(), 0);
  const std::vector<std::pair<const char*, void (*)(ArapOptions&, const std::vector<int>&)>> changes = {
      {"energy", [](ArapOptions& o, const std::vector<int>&) { o.energy = deform::ArapEnergy::Elements; }},
      {"cholmod_mode", [](ArapOptions& o, const std::vector<int>&) { o.cholmod_mode = deform::CholmodMode::Simplicial; }},
      {"ordering", [](ArapOptions& o, const std::vector<int>&) { o.ordering = deform::CholmodOrdering::Amd; }},
      {"clamp_negative_weights", [](ArapOptions& o, const std::vector<int>&) { o.clamp_negative_weights = true; }},
      {"degenerate_tolerance", [](ArapOptions& o, const std::vector<int>&) { o.degenerate_tolerance = 1e-10; }},
      {"unhandled_components",
       [](ArapOptions& o, const std::vector<int>&) { o.unhandled_components = deform::ArapUnhandledComponents::KeepInPlace; }},
      {"roi", [](ArapOptions& o, const std::vector<int>& every) { o.roi = every; }},
  };
  REQUIRE(changes.size() == std::tuple_size_v<decltype(ArapSetup{}.fields())>);
  for (const auto& [field, change] : changes) {
    INFO("setup field " << field);
    ArapOptions o;
    change(o, all);
    CHECK(static_cast<const ArapSetup&>(o) != ArapSetup{});
    CHECK_FALSE(kept_factor(s, o));
  }
}
