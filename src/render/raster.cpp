#include "render/raster.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace heartmesh::render {

std::array<uint8_t, 3> label_color(int l) {
  switch (l) {
    case 1:
      return {220, 40, 40};  // LV red
    case 2:
      return {50, 90, 220};  // RV blue
    case 3:
      return {245, 160, 30};  // LA orange
    case 4:
      return {40, 200, 230};  // RA cyan
    case 5:
      return {230, 60, 200};  // AO magenta
    case 6:
      return {60, 190, 70};  // PA green
    case 7:
      return {170, 110, 80};  // myocardium brown
    default:
      return {200, 200, 200};
  }
}

void draw_triangles(Image& img, const Camera& cam, const std::vector<Vec3>& v,
                    const std::vector<std::array<int32_t, 3>>& t, const std::vector<std::array<uint8_t, 3>>& color) {
  // Fit the box: project its corners.
  double umin = 1e300, umax = -1e300, vmin = 1e300, vmax = -1e300;
  for (int c = 0; c < 8; ++c) {
    const Vec3 p{c & 1 ? cam.hi.x : cam.lo.x, c & 2 ? cam.hi.y : cam.lo.y, c & 4 ? cam.hi.z : cam.lo.z};
    umin = std::min(umin, dot(p, cam.right));
    umax = std::max(umax, dot(p, cam.right));
    vmin = std::min(vmin, -dot(p, cam.up));
    vmax = std::max(vmax, -dot(p, cam.up));
  }
  const double scale = 0.94 * std::min(img.w / (umax - umin), img.h / (vmax - vmin));
  const double ou = 0.5 * (img.w - scale * (umax - umin)), ov = 0.5 * (img.h - scale * (vmax - vmin));
  std::vector<float> zbuf(static_cast<size_t>(img.w * img.h), std::numeric_limits<float>::infinity());
  const Vec3 light = normalized(-cam.forward + cam.up * 0.6 - cam.right * 0.3);
  for (size_t i = 0; i < t.size(); ++i) {
    const Vec3 &a = v[static_cast<size_t>(t[i][0])], &b = v[static_cast<size_t>(t[i][1])],
               &c = v[static_cast<size_t>(t[i][2])];
    const Vec3 n = normalized(cross(b - a, c - a));
    const double shade = 0.25 + 0.75 * std::abs(dot(n, light));
    std::array<uint8_t, 3> col{};
    for (int k = 0; k < 3; ++k)
      col[static_cast<size_t>(k)] = static_cast<uint8_t>(std::min(255.0, color[i][static_cast<size_t>(k)] * shade));
    double px[3], py[3], pz[3];
    const Vec3* P[3] = {&a, &b, &c};
    for (int k = 0; k < 3; ++k) {
      px[k] = ou + scale * (dot(*P[k], cam.right) - umin);
      py[k] = ov + scale * (-dot(*P[k], cam.up) - vmin);
      pz[k] = dot(*P[k], cam.forward);
    }
    const int x0 = std::max(0, static_cast<int>(std::floor(std::min({px[0], px[1], px[2]})))),
              x1 = std::min(img.w - 1, static_cast<int>(std::ceil(std::max({px[0], px[1], px[2]})))),
              y0 = std::max(0, static_cast<int>(std::floor(std::min({py[0], py[1], py[2]})))),
              y1 = std::min(img.h - 1, static_cast<int>(std::ceil(std::max({py[0], py[1], py[2]}))));
    const double area = (px[1] - px[0]) * (py[2] - py[0]) - (px[2] - px[0]) * (py[1] - py[0]);
    if (std::abs(area) < 1e-12) continue;
    for (int y = y0; y <= y1; ++y)
      for (int x = x0; x <= x1; ++x) {
        const double sx = x + 0.5, sy = y + 0.5;
        const double w0 = ((px[1] - sx) * (py[2] - sy) - (px[2] - sx) * (py[1] - sy)) / area;
        const double w1 = ((px[2] - sx) * (py[0] - sy) - (px[0] - sx) * (py[2] - sy)) / area;
        const double w2 = 1 - w0 - w1;
        if (w0 < 0 || w1 < 0 || w2 < 0) continue;
        const float z = static_cast<float>(w0 * pz[0] + w1 * pz[1] + w2 * pz[2]);
        auto& zb = zbuf[static_cast<size_t>(y * img.w + x)];
        if (z < zb) {
          zb = z;
          img.set(x, y, col);
        }
      }
  }
}

}  // namespace heartmesh::render
