// The simplices (triangles, tetrahedra) around each vertex, in compressed rows: row v lists the
// simplices that have vertex v, in simplex order. Built by counting, so it is deterministic.
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <vector>

namespace heartmesh {

template <size_t K>
class VertexSimplices {
 public:
  VertexSimplices(size_t n_vertices, const std::vector<std::array<int32_t, K>>& simplices) : start_(n_vertices + 1, 0) {
    for (const auto& s : simplices)
      for (const int32_t v : s) ++start_[static_cast<size_t>(v) + 1];
    for (size_t v = 0; v < n_vertices; ++v) start_[v + 1] += start_[v];
    of_.resize(static_cast<size_t>(start_.back()));
    std::vector<int64_t> fill(start_.begin(), start_.end() - 1);
    for (size_t t = 0; t < simplices.size(); ++t)
      for (const int32_t v : simplices[t])
        of_[static_cast<size_t>(fill[static_cast<size_t>(v)]++)] = static_cast<int32_t>(t);
  }
  /// The simplices of vertex v.
  std::span<const int32_t> of(int32_t v) const {
    return {of_.data() + start_[static_cast<size_t>(v)], of_.data() + start_[static_cast<size_t>(v) + 1]};
  }
  /// Row starts (n_vertices + 1) and the rows themselves, for walks over entries.
  const std::vector<int64_t>& start() const { return start_; }
  const std::vector<int32_t>& entries() const { return of_; }

 private:
  std::vector<int64_t> start_;
  std::vector<int32_t> of_;
};

}  // namespace heartmesh
