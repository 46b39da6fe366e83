// Disjoint sets over 0 .. n-1: union-find with path halving. The caller decides which root a
// union keeps (link), or keeps the smaller (unite), so the partition and its roots do not depend
// on the order in which finds compress paths. Used by the surface's components, curation's
// clusters, the atom graph's walks and the stuffing's pinch resolution.
#pragma once

#include <algorithm>
#include <cstdint>
#include <numeric>
#include <vector>

namespace heartmesh {

class UnionFind {
 public:
  explicit UnionFind(size_t n = 0) { reset(n); }
  /// n singletons.
  void reset(size_t n) {
    parent_.resize(n);
    std::iota(parent_.begin(), parent_.end(), 0);
  }
  int32_t find(int32_t x) {
    while (parent_[static_cast<size_t>(x)] != x)
      x = parent_[static_cast<size_t>(x)] = parent_[static_cast<size_t>(parent_[static_cast<size_t>(x)])];
    return x;
  }
  /// Hangs root `child` under `root`.
  void link(int32_t child, int32_t root) { parent_[static_cast<size_t>(child)] = root; }
  /// Joins the sets of a and b under the smaller of their roots; false when they were one set.
  bool unite(int32_t a, int32_t b) {
    a = find(a);
    b = find(b);
    if (a == b) return false;
    link(std::max(a, b), std::min(a, b));
    return true;
  }

 private:
  std::vector<int32_t> parent_;
};

}  // namespace heartmesh
