// detail/numerics/union_find.hpp: sets join transitively, stay apart otherwise, and
// the first argument's root stays the root.
#include <catch2/catch.hpp>

#include "deform/detail/numerics/union_find.hpp"

TEST_CASE("UnionFind joins sets transitively and keeps the first argument's root", "[union_find]") {
  deform::detail::UnionFind sets(8);
  for (int i = 0; i < 8; ++i) CHECK(sets.find(i) == i);
  sets.unite(0, 1);
  sets.unite(2, 3);
  sets.unite(1, 3);  // joins {0, 1} and {2, 3}
  sets.unite(5, 6);
  sets.unite(6, 5);  // already joined: no change
  CHECK(sets.find(3) == 0);
  CHECK(sets.find(2) == 0);
  CHECK(sets.find(6) == 5);
  CHECK(sets.find(4) == 4);
  CHECK(sets.find(7) == 7);
  // a long chain is found from either end
  deform::detail::UnionFind chain(1000);
  for (int i = 1; i < 1000; ++i) chain.unite(i - 1, i);
  CHECK(chain.find(999) == 0);
  CHECK(chain.find(500) == 0);
}
