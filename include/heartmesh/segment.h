// Anatomical segmentation of the curated heart into six compartments (LV RV LA RA AO PA).
//
// Atoms are the in-manifolds (stable manifolds of inside maxima) of the kept heart; they are
// grouped into pieces (clusters at a fine rho), and pieces are labelled per side (left / right
// heart from curation):
//  1. the great vessel (AO on the left, PA on the right): the tubular piece group reaching
//     highest (patient superior) — searched over the merge hierarchy of the side;
//  2. the rest splits into ventricle and atrium: by the hierarchy when it offers a two-way split
//     of balanced parts, else by a minimum-conductance cut of the piece adjacency graph
//     (edge weight = saddle radius², the cross-section of the passage) along its Fiedler vector —
//     this separates chambers joined through a wide valve (RA-RV) that no rho threshold splits;
//  3. naming: the part with the larger blood contact to the vessel is the ventricle (ventricles
//     feed the great vessels, atria do not); ties broken by orientation (atria are superior).
// Patient orientation comes from LPS physical coordinates, so the voxel axis order of the scan
// does not matter. Every decision is written to the recipe's assignment list and can be edited.
#pragma once

#include <array>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "heartmesh/curate.h"
#include "heartmesh/flow.h"
#include "heartmesh/labels.h"
#include "heartmesh/surface.h"
#include "heartmesh/volume.h"

namespace heartmesh {

/// One piece's assignment: the piece is identified by the centre (mm) of its highest maximum.
struct PieceAssignment {
  Vec3 key;
  int16_t label;  ///< kLV..kPA
};

struct SegmentParams {
  /// Label the whole kept heart at once (six prominence seeds, names by the best fit of blood
  /// connections and orientation) instead of side by side. Experimental.
  bool whole_heart = false;
  /// Replayed or edited assignments; when set, pieces are labelled from these (each piece by the
  /// entry whose key is nearest its own, within 1 mm) instead of automatically.
  std::optional<std::vector<PieceAssignment>> assignments;
};

struct CompartmentSummary {
  int16_t label = 0;
  double volume_ml = 0, area_mm2 = 0;
  double confidence = 0;  ///< 0..1, see segment.cpp (margin of the naming decision)
  int64_t pieces = 0;
};

struct Segmentation {
  std::vector<int16_t> label_of_maximum;  ///< kLV..kPA, or 0 (not kept / out)
  std::vector<PieceAssignment> assignments;
  std::array<CompartmentSummary, 7> compartments{};  ///< index = label
  std::vector<std::string> warnings;
  std::vector<int16_t> label_of_tet(const FlowComplex& fc) const;
};

/// Throws InvalidInput for an assignment with an unknown label or a key that matches no piece.
Segmentation segment(const FlowComplex& fc, const Curation& cur, const SegmentParams& params);

/// Inner-wall surface of every compartment: faces of its tetrahedra facing out-tetrahedra or
/// another compartment, oriented out of the compartment, labelled with the compartment.
SurfaceMesh compartment_surfaces(const FlowComplex& fc, const std::vector<int16_t>& tet_label);

/// Label names and numbers as JSON (for the label-map sidecar), heartmesh or TotalSegmentator.
nlohmann::json label_table_json(bool totalsegmentator);
LabelMap to_totalsegmentator(const LabelMap& m);

nlohmann::json assignments_to_json(const std::vector<PieceAssignment>& a);
/// Throws InvalidInput on unknown compartment names or malformed entries.
std::vector<PieceAssignment> assignments_from_json(const nlohmann::json& j);

}  // namespace heartmesh
