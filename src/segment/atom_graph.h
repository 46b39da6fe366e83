// Internal to segmentation (segment.cpp) and its tests: the graph of one side's atoms (the
// in-manifolds of the kept heart) joined by their saddles, and the roles given to them.
#pragma once

#include <cstdint>
#include <utility>
#include <vector>

#include "heartmesh/geometry.h"

namespace heartmesh::segment_detail {

/// kCutRole: cut off, in no compartment (veins at the atria, branches of the aorta).
enum Role : int8_t { kVentricleRole = 0, kAtriumRole = 1, kVesselRole = 2, kCutRole = 3 };

/// Weighted undirected graph on the atoms of one side (local ids).
struct AtomGraph {
  std::vector<int32_t> atoms;                                // local -> maximum id
  std::vector<double> volume;                                // mm³
  std::vector<Vec3> centre;                                  // centroids of the stable manifolds
  std::vector<Mat3> moment;                                  // second moments of the stable manifolds
  std::vector<double> h;                                     // distance-function value at the maximum (mm)
  std::vector<std::vector<std::pair<int32_t, double>>> adj;  // (neighbour, weight = saddle h²)
  std::vector<std::vector<Vec3>> at;                         // saddle position per adjacency
};

/// A vein inside the vessel's region (segment.h, step 4): where the atoms with role kVesselRole open
/// into both the atrium and the ventricle, the part grown (seeded clustering with the merge
/// rule) from the vessel atom with the widest passage into the atrium, against the one with the
/// widest passage into the ventricle, gets role kCutRole when it opens into the atrium through an
/// ostium at least half its own widest lumen and more widely than into the ventricle.
void split_vein(const AtomGraph& g, std::vector<int8_t>& role);
/// Veins hanging off the atrium (segment.h, step 4): within the atoms with role kAtriumRole, the
/// clusters of the merge rule at rho = 3 that do not hold the widest lumen get role kCutRole.
void split_atrial_vein(const AtomGraph& g, std::vector<int8_t>& role);
/// Branches of the aorta (docs/DESIGN.md, "Segmentation", step 5): within the atoms with role
/// kVesselRole (its most voluminous connected part), the trunk is the shortest path through the
/// atoms' centroids and saddles from the atom with the widest passage into the ventricle to the
/// atom farthest from it; every connected part off the trunk whose atoms reach beyond the trunk's
/// wall (centroid distance to the nearest trunk atom's centroid, less its h) by more than
/// kBranchLength times the part's widest lumen h gets role kCutRole. Writes the trunk's atoms
/// (local ids, root first) to `trunk` when given.
void split_artery_branches(const AtomGraph& g, std::vector<int8_t>& role, std::vector<int32_t>* trunk = nullptr);
/// A part off the aorta's trunk is a branch when it reaches beyond the trunk's wall by more than
/// this many times its widest lumen's h (one and a half of its own diameters): a bulge of the
/// wall (aortic sinus) or a second lumen lying beside the trunk (a dissection's) reaches about
/// one h, a vessel leaving the aorta keeps going.
constexpr double kBranchLength = 3.0;

}  // namespace heartmesh::segment_detail
