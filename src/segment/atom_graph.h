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
  /// Probes of each atom's outer wall (wall_probe.h): probed area and its part with fat or lung
  /// beyond the wall (mm²). Empty when segmentation has no CT.
  std::vector<double> wall_outer, wall_fat;
  /// Per atom: a great vessel curation kept beyond rho_clean (curate.h). It continues a lumen of
  /// the heart and is named with it, but is never a seed. Empty: none.
  std::vector<char> appended;
  bool seedable(size_t a) const { return appended.empty() || !appended[a]; }
};

/// A passage between two atoms: the saddle's width (mm) and the atoms (a < b).
struct Passage {
  double h;
  int32_t a, b;
};
/// Every passage of `g` once, widest first (ties by atoms): the order all merging walks use.
std::vector<Passage> passages_widest_first(const AtomGraph& g);
/// Seeded clustering on the saddle graph with the merge rule: rho rises from 1 in 2 % steps and
/// at each rho clusters merge by decreasing saddle value when should_merge() allows it, except
/// two clusters holding different seeds. Each atom ends with the seed its cluster reached first;
/// so boundaries fall at the passes that are deepest relative to the lumens they separate (a cut
/// of the merge hierarchy). Returns the seed index per atom (-1 unreached).
std::vector<int32_t> watershed(const AtomGraph& g, const std::vector<int32_t>& seeds);
/// Per atom, the width of the narrowest passage on its widest path to any seed (Kruskal by
/// decreasing width; an atom's value is the width at which its component first reaches a seed).
/// Seeds get +infinity; atoms never connected get 0.
std::vector<double> bottleneck_to(const AtomGraph& g, const std::vector<int32_t>& seeds);
/// The widest passage between the regions of seeds i and j (0 when they do not touch).
double boundary_width(const AtomGraph& g, const std::vector<int32_t>& region, int32_t i, int32_t j);
/// The connected parts of the atoms where in[a] holds (through passages between such atoms);
/// each part's atoms in increasing order, parts by their smallest atom.
std::vector<std::vector<int32_t>> connected_parts(const AtomGraph& g, const std::vector<char>& in);
/// The atoms of `g` where keep[a] holds, as a graph of their own; `back` maps its ids to g's.
AtomGraph subgraph(const AtomGraph& g, const std::vector<char>& keep, std::vector<int32_t>& back);

/// A vein inside the vessel's region (segment.h, step 5): where the atoms with role kVesselRole open
/// into both the atrium and the ventricle, the part grown (seeded clustering with the merge
/// rule) from the vessel atom with the widest passage into the atrium, against the one with the
/// widest passage into the ventricle, gets role kCutRole when it opens into the atrium through an
/// ostium at least half its own widest lumen and more widely than into the ventricle. Then again
/// with the part just cut in the atrium's place, seeded from the vessel atom with the widest
/// passage into it if that atom is at least as wide as the cut part (the vein's body beyond its
/// mouth), until nothing more is cut.
void split_vein(const AtomGraph& g, std::vector<int8_t>& role);
/// Veins hanging off the atrium (segment.h, step 6): within the atoms with role kAtriumRole, the
/// clusters of the merge rule at rho = 3 that do not hold the widest lumen get role kCutRole.
void split_atrial_vein(const AtomGraph& g, std::vector<int8_t>& role);
/// Branches of the aorta (segment.h, step 8): within the atoms with role
/// kVesselRole (its most voluminous connected part), the trunk is the shortest path through the
/// atoms' centroids and saddles from the atom with the widest passage into the ventricle to the
/// atom farthest from it; every connected part off the trunk whose atoms reach beyond the trunk's
/// wall (centroid distance to the nearest trunk atom's centroid, less its h) by more than
/// kBranchLength times the part's widest lumen h gets role kCutRole, and so does every vessel
/// atom not connected to the trunk through vessel atoms (no part of the tube). Writes the trunk's atoms
/// (local ids, root first) to `trunk` when given.
void split_artery_branches(const AtomGraph& g, std::vector<int8_t>& role, std::vector<int32_t>* trunk = nullptr);
/// Where a great artery leaves its ventricle (segment.h, step 7): a
/// ventricle's outflow tract and the artery's root can be one tube of one width (the right
/// ventricle's outflow tract and the pulmonary trunk often are), so no passage marks the valve; their
/// walls do. A ventricle is muscle a few mm thick, an artery's wall is thin with fat around it.
/// The atoms with role kVentricleRole that connect to the kVesselRole atoms through atoms whose
/// outer wall has more fat or lung beyond it (share of probed area) than halfway between the
/// ventricle's share and the vessel's get role kVesselRole; then so does every unprobed
/// ventricle atom (no outer wall: inside the lumen) whose widest passage leads to one of them.
/// Nothing moves without wall probes, or when the vessel's share is not above the ventricle's.
/// A `free_standing` artery (the pulmonary trunk, which leaves the heart in the pericardial fat,
/// where the aortic root is wrapped by the atria and the outflow tract) is also cut back: its
/// atoms wider than `artery_seed`'s lumen (the outflow tract is the ventricle's funnel into the
/// artery) walled by less than that share of fat, connected to the ventricle through such atoms,
/// get role kVentricleRole, and so do its unprobed atoms whose widest passage then leads into the
/// ventricle. Returns the volume given to the artery
/// less the volume given back (mm³).
double artery_beyond_muscle(const AtomGraph& g, std::vector<int8_t>& role, int32_t artery_seed = -1,
                            bool free_standing = false);
/// A part off the aorta's trunk is a branch when it reaches beyond the trunk's wall by more than
/// this many times its widest lumen's h (one and a half of its own diameters): a bulge of the
/// wall (aortic sinus) or a second lumen lying beside the trunk (a dissection's) reaches about
/// one h, a vessel leaving the aorta keeps going.
constexpr double kBranchLength = 3.0;

}  // namespace heartmesh::segment_detail
