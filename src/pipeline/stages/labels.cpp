// Stage "labels": a segmentation given as input (segmentation_input.h) as the model's blood pool,
// in place of the surface, flow, curation and segmentation stages: the flow complex of its
// surface, each tetrahedron named by the label map, then the files the segment stage writes, so
// that the offset, mesh, fibres and report stages run as they do on a CT.
#include "heartmesh/labels.h"
#include "heartmesh/curate.h"
#include "heartmesh/plausibility.h"
#include "heartmesh/segmentation_input.h"
#include "pipeline/files.h"
#include "pipeline/stage.h"
#include "pipeline/stages/blood_pool.h"

namespace heartmesh::pipeline {

namespace {

nlohmann::json segmentation_summary(const Model& m, const SegmentationInput& seg) {
  const double voxel_ml = seg.labels.grid.voxel_volume() / 1000.0;
  std::array<double, 7> ml{}, area{};
  for (size_t t = 0; t < m.tet_label.size(); ++t) ml[static_cast<size_t>(m.tet_label[t])] += m.flow.volume[t] / 1000.0;
  for (size_t t = 0; t < m.inner.triangles.size(); ++t) {
    const auto& tri = m.inner.triangles[t];
    const auto p = [&](int k) { return m.inner.vertices[static_cast<size_t>(tri[static_cast<size_t>(k)])]; };
    area[static_cast<size_t>(m.inner.labels[t])] += 0.5 * norm(cross(p(1) - p(0), p(2) - p(0)));
  }
  nlohmann::json comps = nlohmann::json::object();
  for (int l = kLV; l <= kPA; ++l) {
    const auto i = static_cast<size_t>(l);
    comps[std::string(label_name(l))] = {{"volume_ml", ml[i]},
                                         {"label_map_ml", static_cast<double>(seg.voxels[i]) * voxel_ml},
                                         {"area_mm2", area[i]},
                                         {"confidence", seg.voxels[i] > 0 ? 1.0 : 0.0},
                                         {"atoms", 0}};
  }
  return {{"compartments", comps},
          {"naming", "segmentation"},
          {"source", seg.source},
          {"label_table", seg.table},
          {"myocardium_ml", static_cast<double>(seg.voxels[kMyocardium]) * voxel_ml},
          {"cut_vessels_ml", 0.0},
          // A compartment the map lacks is the plausibility check's warning ("absent"), as on a CT.
          {"missing", seg.missing},
          {"warnings", nlohmann::json::array()}};
}

void run_labels(Model& m, StageContext& c, const SegmentationInput& seg) {
  SegmentationPool pool = segmentation_pool(seg.labels);
  m.initial = std::move(pool.surface);
  m.flow = std::move(pool.flow);
  m.tet_label = std::move(pool.tet_label);
  write_surface(m.initial, c.file(files::kInitialSurface));
  std::vector<int16_t> heart(m.tet_label.size()), cut(m.tet_label.size(), 0);
  for (size_t t = 0; t < heart.size(); ++t) heart[t] = m.tet_label[t] > 0 ? 1 : 0;
  // The model's label map is its tetrahedra's, as on a CT: the meshes and surfaces agree with it.
  m.labels = rasterize_tets(m.flow, c.input.grid, m.tet_label);
  write_blood_pool(m, c, heart, cut);
  write_compartments(m, c);
  // No atoms: the report's view shows the compartments by label (not an earlier CT run's atoms).
  std::filesystem::remove(c.file(files::kView));
  c.summary["surface"] = {{"vertices", m.initial.vertices.size()}, {"triangles", m.initial.triangles.size()}};
  c.summary["segmentation"] = segmentation_summary(m, seg);
  c.summary["plausibility"] = check_plausibility(m.labels).to_json();
}

}  // namespace

StageDef labels_stage(const SegmentationInput& seg) {
  StageDef s;
  s.name = "labels";
  s.sections = {"surface", "segmentation", "plausibility"};
  s.run = [&seg](Model& m, StageContext& c) { run_labels(m, c, seg); };
  s.load = load_blood_pool;
  s.release = [](Model& m) {
    m.flow = FlowComplex{};
    m.tet_label = {};
  };
  s.kept = blood_pool_files();
  return s;
}

}  // namespace heartmesh::pipeline
