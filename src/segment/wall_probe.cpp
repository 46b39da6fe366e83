#include "wall_probe.h"

#include <cmath>

#include "heartmesh/stuff.h"

namespace heartmesh::segment_detail {

WallProbes probe_walls(const FlowComplex& fc, const std::vector<char>& atom, const Volume& ct, double isovalue,
                       double depth) {
  WallProbes out;
  const Field hu_at = grid_field(ct);  // trilinear; probes outside the voxel centres' box are left out
  const auto inside = [&](const Vec3& p) {
    const Vec3 q = ct.grid.to_index(p);
    for (int a = 0; a < 3; ++a)
      if (!(q[a] >= 0 && q[a] < static_cast<double>(ct.grid.size[static_cast<size_t>(a)] - 1))) return false;
    return true;
  };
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
      const Vec3 probe = c / 3.0 + n * (depth / len);
      if (!inside(probe)) continue;
      const double hu = hu_at.f(probe);
      if (hu >= isovalue) continue;
      const double area = 0.5 * norm(cross(p[1] - p[0], p[2] - p[0]));
      out.outer[static_cast<size_t>(m)] += area;
      if (hu < kFatHu) out.fat[static_cast<size_t>(m)] += area;
    }
  }
  return out;
}

}  // namespace heartmesh::segment_detail
