// Internal to segmentation (segment.cpp) and its tests: what lies just beyond the blood pool's
// wall of each atom, read from the CT (segment.h, step 7).
#pragma once

#include <vector>

#include "heartmesh/flow.h"
#include "heartmesh/volume.h"

namespace heartmesh::segment_detail {

/// Fat and lung are below this (HU): the upper end of the usual adipose window (-190 to -30 HU).
/// Myocardium, vessel walls and other soft tissue are above it.
constexpr double kFatHu = -30.0;

/// How far beyond the blood pool's wall the CT is read (mm): between the great arteries' walls
/// and the right ventricle's, the thinnest chamber wall (the offset's defaults: PA 2, AO 2.5,
/// RV 4 mm). Beyond an artery's wall this is the fat around it; a ventricle is still muscle.
constexpr double kWallProbeDepth = 3.0;

/// Per maximum of `fc` with atom[m] set: the probes of its outer wall. Every boundary face of
/// its stable manifold (a face of one of its tetrahedra against a tetrahedron outside the blood
/// pool or the hull) is probed at its centroid moved `depth` mm along the mean outward normal of
/// its three samples (trilinear CT). Probes landing in blood (CT >= isovalue: another lumen
/// touching this one) say nothing about the wall and are left out; the others count with the
/// face's area. `outer[m]` is their total area, `fat[m]` the area of those below kFatHu.
struct WallProbes {
  std::vector<double> outer, fat;
};
WallProbes probe_walls(const FlowComplex& fc, const std::vector<char>& atom, const Volume& ct, double isovalue,
                       double depth = kWallProbeDepth);

}  // namespace heartmesh::segment_detail
