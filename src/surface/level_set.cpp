#include "heartmesh/level_set.h"

#include <algorithm>

namespace heartmesh {

namespace {

// v at x (trilinear, x clamped into the voxel centres' box) and its gradient in mm^-1.
double value_and_gradient(const Volume& v, const Vec3& x, Vec3& grad) {
  const Grid& g = v.grid;
  const Vec3 q = g.to_index(x);
  int64_t i0[3];
  double t[3];
  for (int a = 0; a < 3; ++a) {
    const auto n = g.size[static_cast<size_t>(a)];
    const double c = std::clamp(q[a], 0.0, static_cast<double>(n - 1));
    i0[a] = std::min<int64_t>(static_cast<int64_t>(c), n - 2);
    t[a] = c - static_cast<double>(i0[a]);
  }
  double f = 0;
  Vec3 gi{};  // d v / d index
  for (int k = 0; k < 2; ++k)
    for (int j = 0; j < 2; ++j)
      for (int i = 0; i < 2; ++i) {
        const double c = v.at(i0[0] + i, i0[1] + j, i0[2] + k);
        const double wi = i ? t[0] : 1 - t[0], wj = j ? t[1] : 1 - t[1], wk = k ? t[2] : 1 - t[2];
        f += wi * wj * wk * c;
        gi.x += (i ? 1 : -1) * wj * wk * c;
        gi.y += wi * (j ? 1 : -1) * wk * c;
        gi.z += wi * wj * (k ? 1 : -1) * c;
      }
  // physical = origin + direction * (spacing * index), the direction orthonormal.
  grad = g.direction * Vec3{gi.x / g.spacing.x, gi.y / g.spacing.y, gi.z / g.spacing.z};
  return f;
}

}  // namespace

std::optional<Vec3> newton_to_level(const Volume& v, double level, const Vec3& p) {
  const Vec3& s = v.grid.spacing;
  const double tol = 1e-3 * std::min({s.x, s.y, s.z});
  Vec3 x = p;
  for (int step = 0; step < 8; ++step) {
    Vec3 grad;
    const double r = value_and_gradient(v, x, grad) - level;
    const double g2 = dot(grad, grad);
    if (!(g2 > 0)) return std::nullopt;
    const Vec3 dx = grad * (r / g2);
    x -= dx;
    if (norm(dx) < tol) return x;
  }
  return std::nullopt;
}

}  // namespace heartmesh
