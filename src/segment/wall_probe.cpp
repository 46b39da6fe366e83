#include "wall_probe.h"

#include <cmath>

namespace heartmesh::segment_detail {

namespace {

/// Trilinear CT value at a physical point; NaN outside the grid.
double sample(const Volume& ct, const Vec3& p) {
  const Vec3 q = ct.grid.to_index(p);
  const double fx = std::floor(q.x), fy = std::floor(q.y), fz = std::floor(q.z);
  const int64_t i = static_cast<int64_t>(fx), j = static_cast<int64_t>(fy), k = static_cast<int64_t>(fz);
  const auto& n = ct.grid.size;
  if (i < 0 || j < 0 || k < 0 || i + 1 >= n[0] || j + 1 >= n[1] || k + 1 >= n[2]) return std::nan("");
  const double tx = q.x - fx, ty = q.y - fy, tz = q.z - fz;
  double v = 0;
  for (int c = 0; c < 8; ++c) {
    const int dx = c & 1, dy = (c >> 1) & 1, dz = c >> 2;
    const double w = (dx ? tx : 1 - tx) * (dy ? ty : 1 - ty) * (dz ? tz : 1 - tz);
    if (w != 0) v += w * ct.at(i + dx, j + dy, k + dz);
  }
  return v;
}

}  // namespace

WallProbes probe_walls(const FlowComplex& fc, const std::vector<char>& atom, const Volume& ct, double isovalue,
                       double depth) {
  WallProbes out;
  out.outer.assign(fc.maxima.size(), 0.0);
  out.fat.assign(fc.maxima.size(), 0.0);
  for (size_t t = 0; t < fc.tets.size(); ++t) {
    const int32_t m = fc.manifold[t];
    if (m < 0 || !atom[static_cast<size_t>(m)] || !fc.maxima[static_cast<size_t>(m)].in) continue;
    for (int f = 0; f < 4; ++f) {
      const int32_t nb = fc.neighbors[t][static_cast<size_t>(f)];
      if (nb >= 0 && fc.tet_in(nb)) continue;
      Vec3 c{}, n{};
      Vec3 p[3];
      for (int e = 0, k = 0; e < 4; ++e) {
        if (e == f) continue;
        const auto v = static_cast<size_t>(fc.tets[t][static_cast<size_t>(e)]);
        p[k++] = fc.points[v];
        c += fc.points[v];
        n += fc.normals[v];
      }
      const double len = norm(n);
      if (!(len > 0)) continue;
      const double hu = sample(ct, c / 3.0 + n * (depth / len));
      if (std::isnan(hu) || hu >= isovalue) continue;
      const double area = 0.5 * norm(cross(p[1] - p[0], p[2] - p[0]));
      out.outer[static_cast<size_t>(m)] += area;
      if (hu < kFatHu) out.fat[static_cast<size_t>(m)] += area;
    }
  }
  return out;
}

}  // namespace heartmesh::segment_detail
