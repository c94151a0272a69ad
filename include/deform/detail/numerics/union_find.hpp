// Disjoint sets over 0..n-1 (union by linking roots, path halving): the one
// union-find of the library (mesh components, shape-matching islands).
#pragma once

#include <cstddef>
#include <numeric>
#include <vector>

namespace deform::detail {

class UnionFind {
 public:
  explicit UnionFind(std::size_t n) : parent_(n) { std::iota(parent_.begin(), parent_.end(), 0); }

  /// The root of x's set; halves the path on the way.
  int find(int x) noexcept {
    while (parent_[static_cast<std::size_t>(x)] != x) {
      int& p = parent_[static_cast<std::size_t>(x)];
      p = parent_[static_cast<std::size_t>(p)];
      x = p;
    }
    return x;
  }

  /// Joins the sets of a and b; a's root stays the root.
  void unite(int a, int b) noexcept {
    const int ra = find(a), rb = find(b);
    if (ra != rb) parent_[static_cast<std::size_t>(rb)] = ra;
  }

 private:
  std::vector<int> parent_;
};

}  // namespace deform::detail
