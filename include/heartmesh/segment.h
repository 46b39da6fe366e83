// Anatomical segmentation of the curated heart into six compartments (LV RV LA RA AO PA).
//
// Atoms are the in-manifolds (stable manifolds of inside maxima) of the kept heart, joined by
// their saddles. Curation's left and right parts are labelled side by side (kept atoms in
// neither part join the side they have the wider blood passage to):
//  1. three seeds per side: the side's widest atom, then twice the atom (at least half as wide)
//     with the largest prominence h / b, b = the narrowest passage on its widest path to the
//     seeds so far, accepted when every seeded region holds at least 8 % of the side;
// 1b. on the right side, the left heart's atrioventricular plane (through the passages between
//     LA and LV, normal from the LA's centroid to the LV's) picks the seeds instead: the widest
//     lumen core beyond the plane is the ventricle, the widest before it the atrium, and the
//     vessel the most prominent lumen core before the plane, left of the atrium seed, that the
//     two-seed clustering gives to the ventricle (the artery leaves the ventricle); falls back to step 1 when no such
//     set has regions of 8 %. The tricuspid opening can be nearly as wide as both chambers, so
//     prominence alone picks an RV sub-lumen or a vein instead of the RA at some resolutions;
//     after step 2 the atrium also takes the ventricle's atoms before the plane that connect to
//     it through such atoms;
//  2. regions by seeded clustering with the merge rule (rho rising, clusters holding different
//     seeds never merge): boundaries at the passes deepest relative to the lumens they separate;
//  3. names by patient orientation (LPS from the direction cosines, so voxel order does not
//     matter): the vessel is the most superior-anterior seed (max z - y), the ventricle the more
//     inferior-anterior of the other two (min z + y);
// 3b. where the ventricle's outflow tract and the artery's root form one tube of one width, the
//     atoms of the ventricle next to the artery whose walls are walled like the artery's (fat or
//     lung within 3 mm beyond the blood) rather than like the ventricle's (muscle) join the
//     artery: the valve lies where the ventricle's muscle ends (run once step 4's veins are cut,
//     before step 5);
//  4. veins belong to no compartment: in the vessel's region, where it opens into both the
//     atrium and the ventricle, the part that opens into the atrium (through an ostium at least
//     half its own width, wider than into the ventricle), followed beyond a cut mouth into the
//     vein's wider body; in the atrium's region, the lumens joined to its body only through
//     passages narrower than a third of its widest lumen (the merge rule at rho = 3);
//  5. the aorta's branches are cut off like veins (parts off its trunk that run away from it);
//  6. a cut vein's stub inside the left atrium's stable manifolds (the tetrahedra beyond the
//     atrium's body, the union of its balls at least half as wide as its widest lumen, that
//     connect to the vein) is cut off with the vein;
// 6b. a cut vein's end inside either atrium, as a tube, up to its ostium (the last section within
//     the vein's own range before the lumen opens). Steps 6 and 6b take as an atrium's veins only
//     the cut vessels of its own side of the curation's split (or of neither side).
// docs/DESIGN.md ("Segmentation") has the measurements and the known failure on the real CT.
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
  /// The CT the surface was extracted from (not owned) and that surface's isovalue: step 3b reads
  /// what lies beyond each atom's wall from it. Unset: step 3b is skipped.
  const Volume* ct = nullptr;
  double isovalue = 0;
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
  /// Tetrahedra of atrium atoms that are a cut vein's stub (step 6, the left atrium) or its tube
  /// (step 6b, either atrium): in no compartment.
  /// Derived from the assignments, so a replayed or edited recipe recomputes them. Ascending.
  std::vector<int32_t> vein_stub_tets;
  double vein_stubs_ml = 0;  ///< their volume (part of cut_vessels_ml)
  /// Step 3b: volume of the ventricles' atoms given to the aorta [0] and the pulmonary artery [1]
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
