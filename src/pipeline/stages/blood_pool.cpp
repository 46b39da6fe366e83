#include "pipeline/stages/blood_pool.h"

#include "heartmesh/curate.h"
#include "heartmesh/labels.h"
#include "heartmesh/offset.h"
#include "heartmesh/parallel.h"
#include "heartmesh/segment.h"
#include "heartmesh/surface.h"
#include "pipeline/files.h"

namespace heartmesh::pipeline {

void write_blood_pool(Model& m, StageContext& c, const std::vector<int16_t>& heart, const std::vector<int16_t>& cut) {
  parallel_invoke(
      [&] {
        write_label_map(rasterize_tets(m.flow, c.input.grid, heart), c.file(files::kCuratedLabels));
        m.cut_labels = rasterize_tets(m.flow, c.input.grid, cut);
        write_label_map(m.cut_labels, c.file(files::kCutVesselsNifti));
      },
      [&] {
        // Shown grey in the report, restorable by editing the recipe's "none" list.
        m.cut_vessels = labelled_faces(m.flow, cut, FaceRule::DifferentValue);
        write_surface(m.cut_vessels, c.file(files::kCutVessels));
        m.curated = labelled_faces(m.flow, heart, FaceRule::DifferentValue);
        if (c.wants("vtp", files::kCuratedVtp)) write_surface(m.curated, c.file(files::kCuratedVtp));
        write_surface(m.curated, c.file(files::kCuratedPly));
      });
}

namespace {
std::string inner_wall_file(int label) {
  return std::string(files::kInnerWallOfPrefix) + std::string(label_name(label)) + files::kInnerWallOfSuffix;
}

}  // namespace

void write_compartments(Model& m, StageContext& c) {
  parallel_invoke(
      [&] {
        write_label_map(m.labels, c.file(files::kLabels));
        write_json(label_table_json(false), c.file(files::kLabelTable));
        if (c.recipe.segment.totalsegmentator_labels) {
          write_label_map(to_totalsegmentator(m.labels), c.file(files::kLabelsTotalSegmentator));
          write_json(label_table_json(true), c.file(files::kLabelTableTotalSegmentator));
        }
      },
      [&] {
        m.compartments = compartment_surfaces(m.flow, m.tet_label);
        if (c.wants("vtp", files::kCompartmentsVtp)) write_surface(m.compartments, c.file(files::kCompartmentsVtp));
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

void load_blood_pool(Model& m, StageContext& c) {
  m.labels = read_label_map(c.file(files::kLabels));
  m.inner = read_surface(c.file(files::kInnerWall));
  // The file keeps normals in single precision; the wall's thickness is measured along the
  // normals inner_wall() computed, which the exact vertices give again.
  m.inner.normals = vertex_normals(m.inner);
  m.curated = read_surface(c.file(files::kCuratedPly));
  m.compartments = read_surface(c.file(files::kCompartmentsPly));
  // Absent when every atom kept lies in a compartment of a run that wrote none.
  if (std::filesystem::exists(c.file(files::kCutVessels))) m.cut_vessels = read_surface(c.file(files::kCutVessels));
  if (std::filesystem::exists(c.file(files::kCutVesselsNifti)))
    m.cut_labels = read_label_map(c.file(files::kCutVesselsNifti));
}

std::vector<std::string> blood_pool_files() {
  return {files::kLabels, files::kInnerWall, files::kCuratedPly, files::kCompartmentsPly};
}

}  // namespace heartmesh::pipeline
