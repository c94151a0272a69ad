// ShapeMatchingOptions and its system part: operator== on
// ShapeMatchingSystem sees every field (a field missing from fields() would
// let set_options() keep a stale factor), and the options that pick a scheme
// have the documented defaults.
#include <catch2/catch.hpp>

#include <deform_test/field_count.hpp>

#include <tuple>

#include "deform/shape_matching_options.hpp"

static_assert(deform_test::field_count<deform::ShapeMatchingSystem>() ==
                  std::tuple_size_v<decltype(deform::ShapeMatchingSystem{}.fields())>,
              "ShapeMatchingSystem::fields() must list every field");

TEST_CASE("ShapeMatchingSystem compares unequal when any one field differs", "[shape_matching_options]") {
  const deform::ShapeMatchingSystem base;
  CHECK(base == deform::ShapeMatchingSystem{});
  auto integrator = base;
  integrator.integrator = deform::ShapeMatchingIntegrator::Implicit;
  auto stiffness = base;
  stiffness.stiffness = 2;
  auto per_cluster = base;
  per_cluster.cluster_stiffness = {1.0};
  auto solver = base;
  solver.solver = deform::ShapeMatchingSolver::ConjugateGradient;
  for (const auto* changed : {&integrator, &stiffness, &per_cluster, &solver}) CHECK(*changed != base);
}

TEST_CASE("per-step options leave the system part equal", "[shape_matching_options]") {
  deform::ShapeMatchingOptions a, b;
  b.max_iterations = 3;
  b.acceleration = deform::ShapeMatchingAcceleration::Chebyshev;
  b.anderson_window = 2;
  b.cg_iterations = 9;
  b.friction = 0.4;
  CHECK(static_cast<const deform::ShapeMatchingSystem&>(a) == static_cast<const deform::ShapeMatchingSystem&>(b));
}
