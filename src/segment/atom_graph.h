// Internal to segmentation (segment.cpp) and its tests: the graph of one side's atoms (the
// in-manifolds of the kept heart) joined by their saddles, and the roles given to them.
#pragma once

#include <cstdint>
#include <utility>
#include <vector>

#include "heartmesh/geometry.h"

namespace heartmesh::segment_detail {

enum Role : int8_t { kVentricleRole = 0, kAtriumRole = 1, kVesselRole = 2, kVeinRole = 3 };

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
/// widest passage into the ventricle, gets role kVeinRole when it opens into the atrium through an
/// ostium at least half its own widest lumen and more widely than into the ventricle.
void split_vein(const AtomGraph& g, std::vector<int8_t>& role);
/// Veins hanging off the atrium (segment.h, step 4): within the atoms with role kAtriumRole, the
/// clusters of the merge rule at rho = 3 that do not hold the widest lumen get role kVeinRole.
void split_atrial_vein(const AtomGraph& g, std::vector<int8_t>& role);

}  // namespace heartmesh::segment_detail
