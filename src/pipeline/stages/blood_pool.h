// The blood pool's files, written alike whatever named the compartments (the segment stage's
// atoms or a segmentation given as input, stages/labels.cpp): per flow tetrahedron, the pool's
// tetrahedra and its compartments become label maps on the CT's grid and surfaces.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "pipeline/stage.h"

namespace heartmesh::pipeline {

/// curated_labels, cut_vessels and curated: the compartments' pool (`heart`, per tetrahedron:
/// non-zero in the pool) and what is kept but in no compartment (`cut`); fills m.cut_labels,
/// m.cut_vessels and m.curated. The label map on the CT's grid is a compressed file of the whole
/// scan, written beside the surfaces.
void write_blood_pool(Model& m, StageContext& c, const std::vector<int16_t>& heart, const std::vector<int16_t>& cut);

/// The compartments (m.tet_label) as label maps with their tables (m.labels is the label map) and
/// as surfaces; fills m.compartments and m.inner.
void write_compartments(Model& m, StageContext& c);

/// Reads back what write_blood_pool and write_compartments wrote that later stages take (m.labels,
/// m.inner, m.curated, m.compartments, m.cut_vessels, m.cut_labels), for a run starting later.
void load_blood_pool(Model& m, StageContext& c);

/// The files load_blood_pool needs.
std::vector<std::string> blood_pool_files();

}  // namespace heartmesh::pipeline
