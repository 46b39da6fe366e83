#include "core/json_section.h"
#include "heartmesh/error.h"
#include "heartmesh/surface.h"

namespace heartmesh {

nlohmann::json SurfaceParams::to_json() const {
  return {{"smooth_mm", smooth_mm},
          {"isovalue", json_or_null(isovalue)},
          {"dim_isovalue", json_or_null(dim_isovalue)},
          {"bright_blood_hu", json_or_null(bright_blood_hu)},
          {"close_at_border", close_at_border}};
}

SurfaceParams SurfaceParams::from_json(const nlohmann::json& j) {
  const JsonSection s(j, "surface", {"smooth_mm", "isovalue", "dim_isovalue", "bright_blood_hu", "close_at_border"});
  SurfaceParams p;
  s.read("smooth_mm", p.smooth_mm);
  p.isovalue = s.number("isovalue");
  p.dim_isovalue = s.number("dim_isovalue");
  p.bright_blood_hu = s.number("bright_blood_hu");
  if (p.dim_isovalue.has_value() != p.bright_blood_hu.has_value())
    throw InvalidInput("recipe keys 'surface.dim_isovalue' and 'surface.bright_blood_hu' go together");
  p.close_at_border = s.boolean("close_at_border", true);
  return p;
}

}  // namespace heartmesh
