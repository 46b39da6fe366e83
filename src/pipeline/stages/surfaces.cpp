// Stage "surfaces": smooth, decimated closed surfaces (smooth_surface.h) of each compartment, the
// blood pool (the inner wall) and the outer wall, for printing, CFD and viewing, in surfaces/.
#include <filesystem>

#include "heartmesh/labels.h"
#include "heartmesh/parallel.h"
#include "heartmesh/smooth_surface.h"
#include "pipeline/files.h"
#include "pipeline/stage.h"

namespace heartmesh::pipeline {

namespace {

struct Item {
  std::string name;
  int16_t label = 0;  ///< the triangles' label (a compartment; 0 for the blood pool)
  SmoothSurface s;
};

nlohmann::json item_json(const Item& it) {
  const SmoothSurface& s = it.s;
  return {{"triangles", s.mesh.triangles.size()},     {"reference_triangles", s.reference_triangles},
          {"volume_ml", s.volume_mm3 / 1000},         {"reference_volume_ml", s.reference_volume_mm3 / 1000},
          {"hausdorff_mm", s.hausdorff_mm},           {"bound_mm", s.bound_mm},
          {"min_angle_deg", s.min_angle_deg},         {"closed", s.closed},
          {"self_intersecting", s.self_intersecting}, {"within", s.within()}};
}

void run_surfaces(Model& m, StageContext& c) {
  const SmoothSurfaceParams& p = c.recipe.surfaces;
  const std::filesystem::path dir = c.out / files::kSurfacesDir;
  std::error_code ec;
  std::filesystem::remove_all(dir, ec);  // no surface of an earlier run remains beside these
  if (!p.enabled) return;
  std::vector<Item> items;
  std::array<bool, 7> present{};
  for (int16_t l : m.labels.data)
    if (is_compartment(l)) present[static_cast<size_t>(l)] = true;
  for (int16_t l = kLV; l <= kPA; ++l)
    if (present[static_cast<size_t>(l)]) items.push_back({std::string(label_name(l)), l, {}});
  if (items.empty()) return;
  items.push_back({files::kSurfacesBlood, 0, {}});
  const bool outer = !m.distance.g.data.empty();
  if (outer) items.push_back({files::kSurfacesOuterWall, 0, {}});
  const double outer_spacing =
      outer ? std::max({m.distance.g.grid.spacing.x, m.distance.g.grid.spacing.y, m.distance.g.grid.spacing.z}) : 0.0;
  parallel_for(static_cast<long>(items.size()), 1, [&](long b, long e) {
    for (long i = b; i < e; ++i) {
      Item& it = items[static_cast<size_t>(i)];
      if (it.name == files::kSurfacesOuterWall) {
        // The outer wall {g <= iso} of the distance volume, already smooth: decimated only.
        Volume neg = m.distance.g;
        for (float& x : neg.data) x = -x;
        it.s = decimated_isosurface(neg, -m.distance.iso, p.triangles, p.bound_voxels * outer_spacing);
        label_by_nearest(it.s.mesh, m.distance);
        continue;
      }
      const int16_t l = it.label;
      it.s = l > 0 ? region_surface(
                         m.labels, [l](int16_t x) { return x == l; }, p)
                   : region_surface(
                         m.labels, [](int16_t x) { return is_compartment(x); }, p);
      it.s.mesh.labels.assign(it.s.mesh.triangles.size(), l);
    }
  });
  std::filesystem::create_directories(dir);
  nlohmann::json j = nlohmann::json::object();
  SurfaceMesh all;  // the compartments in one file, each closed surface with its label
  for (const Item& it : items) {
    const SurfaceMesh& s = it.s.mesh;
    write_surface(s, dir / (it.name + ".ply"));
    if (c.recipe.output.has("vtp")) write_surface(s, dir / (it.name + ".vtp"));
    if (c.recipe.output.has("stl")) write_surface(s, dir / (it.name + ".stl"));
    j[it.name] = item_json(it);
    if (!it.s.within())
      c.note("the smoothed surface " + it.name + " is " +
             (it.s.closed && !it.s.self_intersecting ? "farther from its isosurface than the bound"
                                                     : "not a closed surface without self-intersections") +
             " (surfaces." + it.name + " in summary.json)");
    if (it.label > 0) {
      const auto base = static_cast<int32_t>(all.vertices.size());
      all.vertices.insert(all.vertices.end(), s.vertices.begin(), s.vertices.end());
      all.normals.insert(all.normals.end(), s.normals.begin(), s.normals.end());
      for (const auto& t : s.triangles) all.triangles.push_back({t[0] + base, t[1] + base, t[2] + base});
      all.labels.insert(all.labels.end(), s.labels.begin(), s.labels.end());
    }
  }
  if (c.recipe.output.has("vtp")) write_surface(all, dir / files::kSurfacesCompartmentsVtp);
  c.summary["surfaces"] = j;
}

}  // namespace

StageDef surfaces_stage() {
  StageDef s;
  s.name = "surfaces";
  s.sections = {"surfaces"};
  s.run = run_surfaces;
  s.load = [](Model&, StageContext&) {};  // no later stage reads the smoothed surfaces
  return s;
}

}  // namespace heartmesh::pipeline
