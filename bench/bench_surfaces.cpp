// The smoothed surfaces (smooth_surface.h) of a run's label map and distance volume, one at a time:
// seconds, triangles, Hausdorff distance and checks per surface.
// Usage: bench_surfaces OUT [triangles]   (OUT: a run's output folder)
#include <chrono>
#include <cstdio>
#include <string>

#include "heartmesh/labels.h"
#include "heartmesh/smooth_surface.h"
#include "heartmesh/volume.h"

using namespace heartmesh;

namespace {

void row(const char* name, double seconds, const SmoothSurface& s) {
  std::printf(
      "%-10s %7.2f s %8lld -> %7zu triangles  hausdorff %.3f / %.3f mm  volume %+.3f %%  min angle %5.2f  %s%s\n", name,
      seconds, static_cast<long long>(s.reference_triangles), s.mesh.triangles.size(), s.hausdorff_mm, s.bound_mm,
      100 * (s.volume_mm3 / s.reference_volume_mm3 - 1), s.min_angle_deg, s.closed ? "closed" : "OPEN",
      s.self_intersecting ? " SELF-INTERSECTING" : "");
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: bench_surfaces OUT [triangles]\n");
    return 2;
  }
  const std::string out = argv[1];
  SmoothSurfaceParams p;
  if (argc > 2) p.triangles = std::stoll(argv[2]);
  const LabelMap labels = read_label_map(out + "/labels.nii.gz");
  double total = 0;
  for (int16_t l = kLV; l <= kPA + 1; ++l) {
    const auto t0 = std::chrono::steady_clock::now();
    const SmoothSurface s = l <= kPA ? region_surface(
                                           labels, [l](int16_t x) { return x == l; }, p)
                                     : region_surface(
                                           labels, [](int16_t x) { return is_compartment(x); }, p);
    const double sec = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    total += sec;
    row(l <= kPA ? std::string(label_name(l)).c_str() : "blood", sec, s);
  }
  Volume g = read_volume(out + "/distance.nii.gz");
  for (float& x : g.data) x = -x;
  const auto t0 = std::chrono::steady_clock::now();
  const double h = std::max({g.grid.spacing.x, g.grid.spacing.y, g.grid.spacing.z});
  const SmoothSurface s = decimated_isosurface(g, -1.0, p.triangles, p.bound_voxels * h);
  const double sec = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  total += sec;
  row("outer_wall", sec, s);
  std::printf("total %.2f s (one thread per surface, in turn)\n", total);
  return 0;
}
