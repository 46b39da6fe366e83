// The recipe's "surfaces" section (apart from the stage's CGAL code, so that the recipe's fuzzer
// links without it).
#include "core/json_section.h"
#include "heartmesh/error.h"
#include "heartmesh/smooth_surface.h"

namespace heartmesh {

nlohmann::json SmoothSurfaceParams::to_json() const {
  return {
      {"enabled", enabled}, {"sigma_voxels", sigma_voxels}, {"triangles", triangles}, {"bound_voxels", bound_voxels}};
}

SmoothSurfaceParams SmoothSurfaceParams::from_json(const nlohmann::json& j) {
  const JsonSection s(j, "surfaces", {"enabled", "sigma_voxels", "triangles", "bound_voxels"});
  SmoothSurfaceParams p;
  p.enabled = s.boolean("enabled", false);
  s.read("sigma_voxels", p.sigma_voxels);
  s.read("bound_voxels", p.bound_voxels);
  p.triangles = s.integer("triangles", 0, 0, 1 << 30, "an integer >= 0 (0: no budget)");
  if (!(p.sigma_voxels >= 0 && p.sigma_voxels <= 10))
    throw InvalidInput("recipe key 'surfaces.sigma_voxels' must lie in [0, 10]");
  if (!(p.bound_voxels > 0 && p.bound_voxels <= 10))
    throw InvalidInput("recipe key 'surfaces.bound_voxels' must lie in (0, 10]");
  return p;
}

}  // namespace heartmesh
