// Internal to segmentation (segment.cpp) and its tests: the stubs of cut-off veins that lie
// inside an atrium's stable manifolds (docs/DESIGN.md, "Segmentation", step 6).
#pragma once

#include <cstdint>
#include <vector>

#include "heartmesh/flow.h"

namespace heartmesh::segment_detail {

/// The atrium's body is the union of the Delaunay balls of its tetrahedra that are at least this
/// fraction of its widest lumen's h: the same "at least half as wide" that makes an atom a lumen
/// core (segmentation step 1).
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
