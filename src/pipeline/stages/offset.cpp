// Stage "offset": the generalized weighted offset of the inner wall (offset.h): the distance
// volume, the outer wall and the measured wall thickness per compartment.
#include "heartmesh/offset.h"
#include "heartmesh/labels.h"
#include "heartmesh/parallel.h"
#include "pipeline/files.h"
#include "pipeline/stage.h"

namespace heartmesh::pipeline {

namespace {

nlohmann::json offset_json(const DistanceVolume& dv, const OffsetParams& p, const std::array<ThicknessStats, 7>& th) {
  nlohmann::json tj = nlohmann::json::object();
  for (int l = kLV; l <= kPA; ++l) {
    const auto& t = th[static_cast<size_t>(l)];
    tj[std::string(label_name(l))] = {{"requested_mm", p.thickness_mm[static_cast<size_t>(l)]},
                                      {"mean_mm", t.mean},
                                      {"p5_mm", t.p5},
                                      {"p95_mm", t.p95},
                                      {"samples", t.samples}};
  }
  return {{"grid", dv.g.grid.size}, {"spacing_mm", dv.g.grid.spacing.x}, {"thickness", tj}};
}

void run_offset(Model& m, StageContext& c) {
  const OffsetParams& p = c.recipe.offset;
  // The sign comes from the inner wall itself (ray parity), so that g is continuous: a sign
  // taken from a voxel mask would flip where the mask and the wall disagree by a voxel.
  m.distance = generalized_distance(m.inner, LabelMap{}, p);
  float_exact_grid(m.distance);  // what distance.nii.gz holds: a run starting at the mesh stage meshes the same field
  // The compressed volume files (single-threaded deflate) are written beside the outer wall
  // and the thickness report.
  std::array<ThicknessStats, 7> th;
  parallel_invoke(
      [&] {
        write_volume(m.distance.g, c.file(files::kDistanceNifti));
        if (c.wants("nrrd", files::kDistanceNrrd)) write_volume(m.distance.g, c.file(files::kDistanceNrrd));
      },
      [&] {
        if (c.wants("rawiv", files::kDistanceRawiv)) write_volume(m.distance.g, c.file(files::kDistanceRawiv));
        write_label_map(m.distance.nearest, c.file(files::kNearestCompartment));
        m.outer = outer_wall(m.distance);
        write_surface(m.outer, c.file(files::kOuterWallPly));
        if (c.wants("vtp", files::kOuterWallVtp)) write_surface(m.outer, c.file(files::kOuterWallVtp));
        th = wall_thickness(m.inner, m.distance, p);
      });
  c.summary["offset"] = offset_json(m.distance, p, th);
}

void load_offset(Model& m, StageContext& c) {
  m.distance.g = read_volume(c.file(files::kDistanceNifti));
  m.distance.nearest = read_label_map(c.file(files::kNearestCompartment));
  m.distance.iso = c.recipe.offset.iso;
  m.outer = read_surface(c.file(files::kOuterWallPly));
}

}  // namespace

StageDef offset_stage() {
  StageDef s;
  s.name = "offset";
  s.sections = {"offset"};
  s.run = run_offset;
  s.load = load_offset;
  s.kept = {files::kDistanceNifti, files::kNearestCompartment, files::kOuterWallPly};
  return s;
}

}  // namespace heartmesh::pipeline
