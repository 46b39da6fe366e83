// A segmentation made elsewhere (TotalSegmentator's heart chambers, an MM-WHS label map, nnU-Net,
// a hand segmentation) as the model's compartments: its numbering, from a named table or a JSON
// file, and its label map renumbered as heartmesh's (labels.h). pipeline.h's
// run_pipeline_on_segmentation takes it to wall, meshes and report.
#pragma once

#include <array>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "heartmesh/flow.h"
#include "heartmesh/surface.h"
#include "heartmesh/volume.h"

namespace heartmesh {

/// What each label value of a segmentation stands for.
struct SegmentationTable {
  std::string name;  ///< "totalsegmentator", "mmwhs", "heartmesh" or the JSON file's path
  /// label value -> kLV .. kPA, kMyocardium, or kBackground for a structure known and not used
  /// (a coronary artery, the pulmonary veins of a finer table). 0 is always background.
  std::map<int, int16_t> label_of;
};

/// "totalsegmentator" (heartchambers: 1 myocardium, 2 LA, 3 LV, 4 RA, 5 RV, 6 aorta, 7 PA; also
/// the numbering of ../shared/data/mmwhs-labels), "mmwhs" (the challenge's: 205 myocardium,
/// 420 LA, 500 LV, 550 RA, 600 RV, 820 aorta, 850 PA), "heartmesh" (labels.h: 1-6 compartments,
/// 7 myocardium), or a JSON file {"<value>": "<name>", ...} whose names are LV, RV, LA, RA, AO,
/// PA, myocardium (or TotalSegmentator's: ventricle_left, atrium_right, aorta, ...) or "ignore".
/// Throws InvalidParameter for an unknown name or a bad entry, IoError for an unreadable file.
SegmentationTable segmentation_table(const std::string& spec);

/// A segmentation renumbered.
struct SegmentationInput {
  LabelMap labels;                   ///< kLV .. kPA and kMyocardium; 0 elsewhere (the input's grid)
  std::array<int64_t, 8> voxels{};   ///< per heartmesh label 0 .. 7
  std::vector<std::string> missing;  ///< compartments (LV .. PA) with no voxel, by name
  std::string table;                 ///< the table's name
  std::string source;                ///< what was read (renumber_segmentation's `what`)
};

/// Renumbers `seg` by `t`. Throws InvalidInput naming the first value the table does not hold
/// (`what` names the file) and when no compartment has a voxel.
SegmentationInput renumber_segmentation(const LabelMap& seg, const SegmentationTable& t, const std::string& what);

/// A segmentation's blood pool as the later stages take it (the flow complex's tetrahedra, each
/// with its compartment), so that the wall, meshes and report are made as for a CT:
///  - `surface`: marching cubes of the compartments' indicator (1 in LV .. PA, 0 elsewhere),
///    smoothed by half a voxel as a CT is (pipeline, surface stage), at 1/2, closed at the border;
///  - `flow`: the Delaunay tetrahedra of its vertices (flow.h);
///  - `tet_label`: per tetrahedron, 0 where the smoothed indicator at its centroid is below 1/2
///    (outside), else the compartment of the centroid's voxel, or of the nearest compartment voxel
///    within two voxels (a boundary tetrahedron's centroid may lie in a background voxel).
struct SegmentationPool {
  SurfaceMesh surface;
  FlowComplex flow;
  std::vector<int16_t> tet_label;
};
SegmentationPool segmentation_pool(const LabelMap& labels);

}  // namespace heartmesh
