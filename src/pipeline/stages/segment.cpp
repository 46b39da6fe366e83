// Stage "segment": the kept heart's atoms named as six compartments (segment.h), veins and the
// aorta's branches cut off; the model's blood pool as label maps and surfaces.
#include "heartmesh/segment.h"
#include "heartmesh/labels.h"
#include "heartmesh/offset.h"
#include "heartmesh/parallel.h"
#include "heartmesh/plausibility.h"
#include "pipeline/files.h"
#include "pipeline/stage.h"

namespace heartmesh::pipeline {

namespace {

/// The curated blood pool (the compartments, by curation part) and what curation kept but no
/// compartment holds (veins' stubs included): per flow tetrahedron.
struct PoolTets {
  std::vector<int16_t> heart, cut;
};

PoolTets pool_tets(const Model& m) {
  const FlowComplex& fc = m.flow;
  PoolTets p{std::vector<int16_t>(fc.tets.size(), 0), std::vector<int16_t>(fc.tets.size(), 0)};
  for (size_t t = 0; t < fc.tets.size(); ++t) {
    if (!fc.tet_in(static_cast<int32_t>(t))) continue;
    const int8_t part = m.curation.part[static_cast<size_t>(fc.manifold[t])];
    if (part > 0 && m.tet_label[t] > 0) p.heart[t] = part;
    if (part > 0 && m.tet_label[t] == 0) p.cut[t] = 1;
  }
  return p;
}

/// curated_labels, cut_vessels and curated: the blood pool the compartments make of curation's
/// parts (the label map on the CT's grid is a compressed file of the whole scan, written beside
/// the surfaces).
void write_curated(Model& m, StageContext& c) {
  const PoolTets pool = pool_tets(m);
  parallel_invoke(
      [&] { write_label_map(rasterize_tets(m.flow, c.input.grid, pool.heart), c.file(files::kCuratedLabels)); },
      [&] {
        // Shown grey in the report, restorable by editing the recipe's "none" list.
        m.cut_vessels = labelled_faces(m.flow, pool.cut, FaceRule::DifferentValue);
        write_surface(m.cut_vessels, c.file(files::kCutVessels));
        m.curated = labelled_faces(m.flow, pool.heart, FaceRule::DifferentValue);
        write_surface(m.curated, c.file(files::kCuratedVtp));
        write_surface(m.curated, c.file(files::kCuratedPly));
      });
}

std::string inner_wall_file(int label) {
  return std::string(files::kInnerWallOfPrefix) + std::string(label_name(label)) + files::kInnerWallOfSuffix;
}

/// The compartments as label maps (with their tables) and as surfaces.
void write_compartments(Model& m, StageContext& c) {
  parallel_invoke(
      [&] {
        m.labels = rasterize_tets(m.flow, c.input.grid, m.tet_label);
        write_label_map(m.labels, c.file(files::kLabels));
        write_json(label_table_json(false), c.file(files::kLabelTable));
        if (c.recipe.segment.totalsegmentator_labels) {
          write_label_map(to_totalsegmentator(m.labels), c.file(files::kLabelsTotalSegmentator));
          write_json(label_table_json(true), c.file(files::kLabelTableTotalSegmentator));
        }
      },
      [&] {
        m.compartments = compartment_surfaces(m.flow, m.tet_label);
        write_surface(m.compartments, c.file(files::kCompartmentsVtp));
        write_surface(m.compartments, c.file(files::kCompartmentsPly));
        for (int l = kLV; l <= kPA; ++l) {
          std::vector<char> keep(m.compartments.triangles.size());
          for (size_t t = 0; t < keep.size(); ++t) keep[t] = m.compartments.labels[t] == l;
          write_surface(select_triangles(m.compartments, keep), c.out / inner_wall_file(l));
        }
        m.inner = inner_wall(m.flow, m.tet_label);
        write_surface(m.inner, c.file(files::kInnerWall));
      });
}

nlohmann::json segmentation_json(const Segmentation& seg) {
  nlohmann::json comps = nlohmann::json::object();
  for (int l = kLV; l <= kPA; ++l) {
    const auto& x = seg.compartments[static_cast<size_t>(l)];
    comps[std::string(label_name(l))] = {
        {"volume_ml", x.volume_ml}, {"area_mm2", x.area_mm2}, {"confidence", x.confidence}, {"atoms", x.pieces}};
  }
  return {{"compartments", comps},
          {"naming", seg.from_recipe ? "recipe" : "automatic"},
          {"cut_vessels_ml", seg.cut_vessels_ml},
          {"vein_stubs_ml", seg.vein_stubs_ml},
          {"artery_by_walls_ml", {{"AO", seg.artery_by_walls_ml[0]}, {"PA", seg.artery_by_walls_ml[1]}}},
          {"warnings", seg.warnings}};
}

void run_segment(Model& m, StageContext& c) {
  SegmentParams sp;
  sp.assignments = c.recipe.segment.assignments;
  sp.whole_heart = c.recipe.segment.whole_heart;
  sp.ct = &m.ct;
  sp.isovalue = *c.recipe.surface.isovalue;
  m.segmentation = segment(m.flow, m.curation, sp);
  c.recipe.segment.assignments = m.segmentation.assignments;
  m.tet_label = m.segmentation.label_of_tet(m.flow);
  write_curated(m, c);
  // Curation's record, completed with what the compartments leave out of the kept clusters.
  c.summary["curation"]["cut_vessels_ml"] = m.segmentation.cut_vessels_ml;
  write_json(c.summary["curation"], c.file(files::kClusters));
  write_compartments(m, c);
  c.summary["segmentation"] = segmentation_json(m.segmentation);
  c.summary["plausibility"] = check_plausibility(m.labels).to_json();
}

void load_segment(Model& m, StageContext& c) {
  m.labels = read_label_map(c.file(files::kLabels));
  m.inner = read_surface(c.file(files::kInnerWall));
  // The file keeps normals in single precision; the wall's thickness is measured along the
  // normals inner_wall() computed, which the exact vertices give again.
  m.inner.normals = vertex_normals(m.inner);
  m.curated = read_surface(c.file(files::kCuratedPly));
  m.compartments = read_surface(c.file(files::kCompartmentsPly));
  // Absent when every atom kept lies in a compartment of a run that wrote none.
  if (std::filesystem::exists(c.file(files::kCutVessels))) m.cut_vessels = read_surface(c.file(files::kCutVessels));
}

}  // namespace

StageDef segment_stage() {
  StageDef s;
  s.name = "segment";
  s.sections = {"segmentation", "plausibility"};
  s.run = run_segment;
  s.load = load_segment;
  // No later stage reads the flow complex or the smoothed CT: freed, the offset and mesh stages
  // run with the memory they had.
  s.release = [](Model& m) {
    m.flow = FlowComplex{};
    m.ct = Volume{};
    m.component_of = {};
  };
  s.kept = {files::kLabels, files::kInnerWall, files::kCuratedPly, files::kCompartmentsPly};
  s.not_resumable = "segmentation reads the flow complex and the smoothed CT, which are kept in memory only";
  return s;
}

}  // namespace heartmesh::pipeline
