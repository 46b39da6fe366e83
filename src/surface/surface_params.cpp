#include "core/json_section.h"
#include "heartmesh/surface.h"

namespace heartmesh {

nlohmann::json SurfaceParams::to_json() const {
  return {{"smooth_mm", smooth_mm}, {"isovalue", json_or_null(isovalue)}};
}

SurfaceParams SurfaceParams::from_json(const nlohmann::json& j) {
  const JsonSection s(j, "surface", {"smooth_mm", "isovalue"});
  SurfaceParams p;
  s.read("smooth_mm", p.smooth_mm);
  p.isovalue = s.number("isovalue");
  return p;
}

}  // namespace heartmesh
