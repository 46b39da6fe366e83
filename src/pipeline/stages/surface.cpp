// Stage "surface": the CT smoothed by half a voxel, the blood-pool isovalue, marching cubes.
#include <algorithm>

#include "heartmesh/error.h"
#include "heartmesh/preprocess.h"
#include "heartmesh/surface.h"
#include "pipeline/files.h"
#include "pipeline/stage.h"

namespace heartmesh::pipeline {

namespace {

void run_surface(Model& m, StageContext& c) {
  SurfaceParams& p = c.recipe.surface;
  const Grid& grid = c.input.grid;
  const double max_spacing = std::max({grid.spacing.x, grid.spacing.y, grid.spacing.z});
  if (p.smooth_mm < 0) p.smooth_mm = 0.5 * max_spacing;  // half a voxel: noise down, anatomy kept
  m.ct = p.smooth_mm > 0 ? gaussian_smooth(c.input, p.smooth_mm) : c.input;
  try {
    m.levels = auto_isovalue(m.ct);
  } catch (const InvalidInput&) {
    if (!p.isovalue) throw;  // no contrast peak, and no isovalue given
  }
  if (!p.isovalue) {
    const IsovalueChoice& choice = *m.levels;
    p.isovalue = choice.isovalue;
    p.dim_isovalue = choice.dim_isovalue;
    p.bright_blood_hu = choice.bright_blood_hu;
    c.summary["isovalue"] = {
        {"value", choice.isovalue}, {"tissue_peak", choice.tissue_mode}, {"blood_peak", choice.blood_mode}};
    if (choice.dim_isovalue)
      c.summary["isovalue"].update({{"dim_blood_peak", *choice.dim_blood_mode},
                                    {"dim_value", *choice.dim_isovalue},
                                    {"bright_blood_from", *choice.bright_blood_hu},
                                    {"wall_peak", choice.wall_mode ? nlohmann::json(*choice.wall_mode) : nullptr}});
  } else {
    c.summary["isovalue"] = {{"value", *p.isovalue}};
  }
  // Blood of two levels: one isosurface of the levelled CT bounds each lumen at its own midpoint.
  const Volume& source = p.dim_isovalue ? levelled(m.ct, *p.isovalue, *p.dim_isovalue, *p.bright_blood_hu) : m.ct;
  m.initial = extract_surface(p.close_at_border ? closed_at_border(source, *p.isovalue) : source, *p.isovalue);
  write_surface(m.initial, c.file(files::kInitialSurface));
  c.summary["surface"] = {{"vertices", m.initial.vertices.size()}, {"triangles", m.initial.triangles.size()}};
}

}  // namespace

StageDef surface_stage() {
  StageDef s;
  s.name = "surface";
  s.sections = {"isovalue", "surface"};
  s.run = run_surface;
  // The report shows the initial surface; the flow needs the smoothed CT's exact surface, so a run
  // that starts later reads this file for the picture only.
  s.load = [](Model& m, StageContext& c) { m.initial = read_surface(c.file(files::kInitialSurface)); };
  s.kept = {files::kInitialSurface};
  return s;
}

}  // namespace heartmesh::pipeline
