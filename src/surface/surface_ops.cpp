// Topological checks and measures on SurfaceMesh.
#include <algorithm>
#include <numeric>
#include <unordered_map>

#include "heartmesh/parallel.h"
#include "heartmesh/surface.h"

#include "core/union_find.h"

namespace heartmesh {
namespace {}  // namespace

std::vector<int32_t> triangle_components(const SurfaceMesh& m, int32_t* count) {
  UnionFind uf(m.vertices.size());
  for (const auto& t : m.triangles) {
    uf.unite(t[0], t[1]);
    uf.unite(t[0], t[2]);
  }
  std::vector<int32_t> root(m.triangles.size());
  std::unordered_map<int32_t, int64_t> sizes;
  for (size_t i = 0; i < m.triangles.size(); ++i) {
    root[i] = uf.find(m.triangles[i][0]);
    ++sizes[root[i]];
  }
  std::vector<std::pair<int64_t, int32_t>> order;  // (-size, root) so ties go by root id
  order.reserve(sizes.size());
  for (const auto& [r, s] : sizes) order.emplace_back(-s, r);
  std::sort(order.begin(), order.end());
  std::unordered_map<int32_t, int32_t> rank;
  for (size_t i = 0; i < order.size(); ++i) rank[order[i].second] = static_cast<int32_t>(i);
  for (auto& r : root) r = rank[r];
  if (count) *count = static_cast<int32_t>(order.size());
  return root;
}

SurfaceMesh select_triangles(const SurfaceMesh& m, const std::vector<char>& keep) {
  SurfaceMesh out;
  std::vector<int32_t> remap(m.vertices.size(), -1);
  for (size_t i = 0; i < m.triangles.size(); ++i) {
    if (!keep[i]) continue;
    std::array<int32_t, 3> t{};
    for (int s = 0; s < 3; ++s) {
      auto& r = remap[static_cast<size_t>(m.triangles[i][static_cast<size_t>(s)])];
      if (r < 0) {
        r = static_cast<int32_t>(out.vertices.size());
        out.vertices.push_back(m.vertices[static_cast<size_t>(m.triangles[i][static_cast<size_t>(s)])]);
        if (!m.normals.empty())
          out.normals.push_back(m.normals[static_cast<size_t>(m.triangles[i][static_cast<size_t>(s)])]);
      }
      t[static_cast<size_t>(s)] = r;
    }
    out.triangles.push_back(t);
    if (!m.labels.empty()) out.labels.push_back(m.labels[i]);
  }
  return out;
}

SurfaceCheck check_surface(const SurfaceMesh& m) {
  // Directed edges sorted: an interior edge appears once in each direction.
  std::vector<std::pair<uint64_t, int8_t>> edges;
  edges.reserve(m.triangles.size() * 3);
  SurfaceCheck c;
  for (const auto& t : m.triangles) {
    if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2]) ++c.degenerate_triangles;
    for (int s = 0; s < 3; ++s) {
      const uint32_t a = static_cast<uint32_t>(t[static_cast<size_t>(s)]),
                     b = static_cast<uint32_t>(t[static_cast<size_t>((s + 1) % 3)]);
      const uint64_t key = (static_cast<uint64_t>(std::min(a, b)) << 32) | std::max(a, b);
      edges.emplace_back(key, a < b ? 1 : -1);
    }
  }
  std::sort(edges.begin(), edges.end());
  for (size_t i = 0; i < edges.size();) {
    size_t j = i;
    int fwd = 0, bwd = 0;
    while (j < edges.size() && edges[j].first == edges[i].first) {
      (edges[j].second > 0 ? fwd : bwd)++;
      ++j;
    }
    const size_t n = j - i;
    if (n == 1) ++c.boundary_edges;
    if (n > 2) ++c.nonmanifold_edges;
    if (n == 2 && fwd != 1) ++c.inconsistent_edges;
    i = j;
  }
  return c;
}

double enclosed_volume(const SurfaceMesh& m) {
  // Divergence theorem; positions taken relative to the first vertex to limit cancellation.
  if (m.vertices.empty()) return 0;
  const Vec3 o = m.vertices.front();
  double v = 0;
  for (const auto& t : m.triangles) {
    const Vec3 a = m.vertices[static_cast<size_t>(t[0])] - o, b = m.vertices[static_cast<size_t>(t[1])] - o,
               c = m.vertices[static_cast<size_t>(t[2])] - o;
    v += dot(a, cross(b, c));
  }
  return v / 6.0;
}

double surface_area(const SurfaceMesh& m) {
  double a = 0;
  for (const auto& t : m.triangles) {
    const Vec3& p = m.vertices[static_cast<size_t>(t[0])];
    a += 0.5 * norm(cross(m.vertices[static_cast<size_t>(t[1])] - p, m.vertices[static_cast<size_t>(t[2])] - p));
  }
  return a;
}

std::vector<Vec3> vertex_normals(const SurfaceMesh& m) {
  std::vector<Vec3> n(m.vertices.size());
  for (const auto& t : m.triangles) {
    const Vec3& p = m.vertices[static_cast<size_t>(t[0])];
    const Vec3 f = cross(m.vertices[static_cast<size_t>(t[1])] - p, m.vertices[static_cast<size_t>(t[2])] - p);
    for (int s = 0; s < 3; ++s) n[static_cast<size_t>(t[static_cast<size_t>(s)])] += f;
  }
  for (auto& x : n) x = normalized(x);
  return n;
}

}  // namespace heartmesh

namespace heartmesh {

Volume closed_at_border(const Volume& ct, double isovalue) {
  const Grid& g = ct.grid;
  Grid p = g;
  for (size_t a = 0; a < 3; ++a) p.size[a] += 2;
  p.origin = g.to_physical({-1, -1, -1});
  Volume out(p);
  const float iso = static_cast<float>(isovalue);
  const int64_t nx = g.size[0], ny = g.size[1], nz = g.size[2], px = p.size[0];
  // Row by row: a row of the scan is copied, with its two ends mirrored about the isovalue; a row
  // outside the scan is its nearest row, mirrored whole.
  parallel_for(p.size[2], 1, [&](long kb, long ke) {
    for (int64_t k = kb; k < ke; ++k)
      for (int64_t j = 0; j < p.size[1]; ++j) {
        const int64_t sj = j - 1, sk = k - 1;
        const bool inside = sj >= 0 && sk >= 0 && sj < ny && sk < nz;
        const float* src = &ct.data[static_cast<size_t>(
            ((std::clamp<int64_t>(sk, 0, nz - 1) * ny) + std::clamp<int64_t>(sj, 0, ny - 1)) * nx)];
        float* dst = &out.data[static_cast<size_t>((k * p.size[1] + j) * px)];
        const auto mirrored = [iso](float v) { return std::min(v, 2 * iso - v); };
        if (inside) {
          std::copy(src, src + nx, dst + 1);
        } else {
          for (int64_t i = 0; i < nx; ++i) dst[i + 1] = mirrored(src[i]);
        }
        dst[0] = mirrored(src[0]);
        dst[px - 1] = mirrored(src[nx - 1]);
      }
  });
  return out;
}

}  // namespace heartmesh
