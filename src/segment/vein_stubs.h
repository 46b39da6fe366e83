// Internal to segmentation (segment.cpp) and its tests: the stubs of cut-off veins that lie
// inside an atrium's stable manifolds (segment.h, step 9).
#pragma once

#include <cstdint>
#include <vector>

#include "heartmesh/flow.h"

namespace heartmesh::segment_detail {

/// The atrium's body is the union of the Delaunay balls of its tetrahedra that are at least this
/// fraction of its widest lumen's h: the same "at least half as wide" that makes an atom a lumen
/// core (segment.h, step 1).
constexpr double kAtrialBodyFraction = 0.5;

/// A vein's stub: the tetrahedra of compartment `atrium` (by `tet_label`) whose centroid lies in
/// no Delaunay ball of the atrium's body (radius >= kAtrialBodyFraction x the atrium's widest
/// h) and that connect, through such uncovered tetrahedra of the atrium, to a tetrahedron of a
/// cut-off vessel (`cut_tet`). A stable manifold ends where its distance function has a pass,
/// and a vein widening into the atrium has none at its ostium, so the atrium's widest manifolds
/// reach into the veins; the body's balls end at the ostium. Serial and deterministic.
/// Returns tetrahedron ids, ascending.
std::vector<int32_t> vein_stubs(const FlowComplex& fc, const std::vector<int16_t>& tet_label,
                                const std::vector<char>& cut_tet, int16_t atrium);

}  // namespace heartmesh::segment_detail

namespace heartmesh::segment_detail {

/// How much wider than the vein its lumen must become for the vein to have opened into a
/// chamber (section area ratio): more than a tube's own variation (a vein's section varies by
/// about a tenth over a radius), far less than any chamber's section. It only decides that there
/// is an opening; where the cut falls is decided by the vein's own range (vein_tubes), so the
/// labels do not depend on its value between 1.25 and 3 (docs/segmentation.md, step 10).
constexpr double kOstiumAreaRatio = 1.5;

/// How far beyond its junction with the atrium's manifolds a vein is followed (vein radii).
constexpr double kTubeReach = 4.0;

/// A vein's end as a tube inside the atrium (segment.h, step 10). A stable manifold ends at a
/// pass of the distance function; a wide vein (the superior vena cava, as wide as the atrium's
/// body balls, so step 9 cannot see its stub) has none at its ostium, and the atrium's atoms
/// reach into it. For each connected part of the cut vessels (`cut_tet`) that meets compartment
/// `atrium`: the axis runs from the centroid of the part's tetrahedra near the junction to the
/// junction's centroid. The lumen's section at s along the axis is the connected piece (through
/// faces the plane crosses) of the part's and the atrium's tetrahedra cut by the plane
/// perpendicular to it that comes nearest the axis. The vein's own section is taken behind the
/// junction, from the first plane that meets no atrium tetrahedron, over one vein radius (its
/// median and largest). Going into the atrium, the vein has opened at the first section more than
/// kOstiumAreaRatio times its median (none within kTubeReach radii: nothing is cut); the ostium
/// is the last section before it no larger than the vein's largest. The atrium's tetrahedra
/// before the ostium, within two vein radii of the axis and connected to the part through such
/// tetrahedra, are the vein's tube. Serial and deterministic. Returns tetrahedron ids, ascending.
std::vector<int32_t> vein_tubes(const FlowComplex& fc, const std::vector<int16_t>& tet_label,
                                const std::vector<char>& cut_tet, int16_t atrium);

}  // namespace heartmesh::segment_detail
