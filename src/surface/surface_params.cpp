#include "core/json_section.h"
#include "heartmesh/surface.h"

namespace heartmesh {

nlohmann::json SurfaceParams::to_json() const {
  return {{"smooth_mm", smooth_mm}, {"isovalue", json_or_null(isovalue)}, {"close_at_border", close_at_border}};
}

SurfaceParams SurfaceParams::from_json(const nlohmann::json& j) {
  const JsonSection s(j, "surface", {"smooth_mm", "isovalue", "close_at_border"});
  SurfaceParams p;
  s.read("smooth_mm", p.smooth_mm);
  p.isovalue = s.number("isovalue");
  p.close_at_border = s.boolean("close_at_border", true);
  return p;
}

}  // namespace heartmesh
