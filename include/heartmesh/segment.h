// Anatomical segmentation of the curated heart into six compartments (LV RV LA RA AO PA).
//
// Atoms are the in-manifolds (stable manifolds of inside maxima) of the kept heart, joined by
// their saddles. Curation's left and right parts are labelled side by side, the left first (kept
// atoms in neither part join the side they have the wider blood passage to). The steps, in the
// order they run (docs/segmentation.md gives each one's principle):
//  1. seeds, three per side: on the right side, by the left heart's atrioventricular plane
//     (through the LA-LV passages, normal from the LA's centroid to the LV's): the widest lumen
//     core beyond it, the widest before it, and the most prominent core before it, left of the
//     atrium seed, that a two-seed clustering gives to the ventricle; otherwise (and when that
//     set fails) by prominence: the side's widest atom, then twice the lumen core (an atom at
//     least half as wide) with the largest h / b, b the narrowest passage on its widest path to
//     the seeds so far. A set is accepted when every seeded region holds 8 % of the side;
//  2. names by patient orientation (LPS from the direction cosines, so voxel order does not
//     matter; seeds from the plane are named by it): the vessel is the most superior-anterior
//     seed (max z - y), the ventricle the more inferior-anterior of the other two (min z + y);
//  3. regions by seeded clustering with the merge rule (rho rising, clusters holding different
//     seeds never merge): boundaries at the passes deepest relative to the lumens they separate;
//  4. with the plane, the atrium takes the ventricle's atoms before the plane that connect to it
//     through such atoms (a tricuspid opening can be as wide as both chambers);
//  5. a vein in the vessel's region, where it opens into both the atrium and the ventricle, is
//     cut off: the part opening into the atrium (through an ostium at least half its own width,
//     wider than into the ventricle), followed beyond a cut mouth into the vein's wider body;
//  6. in the atrium's region, the lumens joined to its body only through passages narrower than
//     a third of its widest lumen (the merge rule at rho = 3) are cut off as veins;
//  7. where the ventricle's outflow tract and the artery's root form one tube of one width, the
//     ventricle's atoms next to the artery whose walls read like the artery's (fat or lung within
//     3 mm beyond the blood) rather than the ventricle's (muscle) join the artery;
//  8. the aorta's branches are cut off like veins (parts off its trunk that run away from it);
// then on tetrahedra, from the names (so a replayed or edited recipe recomputes them), taking as
// an atrium's veins only the cut vessels of its own side of the curation's split (or of neither):
//  9. a cut vein's stub inside the left atrium's stable manifolds (the tetrahedra beyond the
//     atrium's body, the union of its balls at least half as wide as its widest lumen, that
//     connect to the vein) is cut off with the vein;
// 10. a cut vein's end inside either atrium, as a tube, up to its ostium (the last section within
//     the vein's own range before the lumen opens).
// Every atom's compartment is written to the recipe's assignment list and can be edited.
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
  int16_t label;  ///< kLV..kPA, or 0: no compartment ("none" in the recipe: a vein cut off)
};

struct SegmentParams {
  /// Label the whole kept heart at once (six prominence seeds, names by the best fit of blood
  /// connections and orientation) instead of side by side. Experimental.
  bool whole_heart = false;
  /// Replayed or edited assignments; when set, pieces are labelled from these (each piece by the
  /// entry whose key is nearest its own, within 1 mm) instead of automatically.
  std::optional<std::vector<PieceAssignment>> assignments;
  /// The CT the surface was extracted from (not owned) and that surface's isovalue: step 7 reads
  /// what lies beyond each atom's wall from it. Unset: step 7 is skipped.
  const Volume* ct = nullptr;
  double isovalue = 0;
  /// Sides (left, right) read without a great artery: two seeds, the ventricle and the atrium,
  /// and no vessel steps; the artery's compartment stays empty. Chosen by the segment stage when
  /// the three-seed reading's artery does not rise above its ventricle (docs/segmentation.md).
  std::array<bool, 2> no_artery{false, false};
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
  double cut_vessels_ml =
      0;  ///< kept by curation but in no compartment: veins cut off at the atria, branches of the aorta
  /// Tetrahedra of atrium atoms that are a cut vein's stub (step 9, the left atrium) or its tube
  /// (step 10, either atrium): in no compartment.
  /// Derived from the assignments, so a replayed or edited recipe recomputes them. Ascending.
  std::vector<int32_t> vein_stub_tets;
  double vein_stubs_ml = 0;  ///< their volume (part of cut_vessels_ml)
  /// Step 7: volume of the ventricles' atoms given to the aorta [0] and the pulmonary artery [1]
  /// by their walls (0 when replayed from a recipe or without a CT).
  std::array<double, 2> artery_by_walls_ml{0, 0};
  bool from_recipe = false;  ///< names replayed from assignments (confidence not computed, 0)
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
