// detail/parallel.hpp: the one thread-count rule of ArapOptions and
// ShapeMatchingOptions (parallel, threads).
#include <catch2/catch.hpp>

#include "deform/detail/parallel.hpp"

TEST_CASE("parallel = false is one thread whatever threads says, else threads with 0 the default", "[parallel]") {
  CHECK(deform::detail::resolve_threads(false, 0) == 1);
  CHECK(deform::detail::resolve_threads(false, 8) == 1);
#ifdef _OPENMP
  CHECK(deform::detail::resolve_threads(true, 3) == 3);
  CHECK(deform::detail::resolve_threads(true, 0) == deform::detail::resolve_threads(0));
  CHECK(deform::detail::resolve_threads(true, 0) >= 1);
#else
  CHECK(deform::detail::resolve_threads(true, 3) == 1);
#endif
}
