// Smooth, decimated closed surfaces: the compartments, the blood pool (inner wall) and the outer
// wall as an isosurface of a smoothed volume, decimated to the fewest triangles that stay within a
// distance bound of it (the seed framework's "surface denoising and decimation"). For printing, CFD
// and viewing: closed, oriented outward, without self-intersections (each checked with CGAL).
#pragma once

#include <cmath>
#include <cstdint>
#include <functional>

#include <nlohmann/json.hpp>

#include "heartmesh/surface.h"
#include "heartmesh/volume.h"

namespace heartmesh {

/// The recipe's "surfaces" section.
struct SmoothSurfaceParams {
  /// Off by default (CLI --surfaces or --surface-triangles): several seconds on top of a run.
  bool enabled = false;
  /// Gaussian of a region's indicator before its isosurface at 1/2, in voxels of the label map's
  /// largest spacing: one voxel removes the voxel terraces and keeps every lumen wider than a few
  /// voxels.
  double sigma_voxels = 1.0;
  /// At most this many triangles per surface (0: no budget, the fewest within the bound). A budget
  /// below what the bound allows is met, and the surface then leaves the bound (summary "within").
  int64_t triangles = 0;
  /// The bound on the distance to the smoothed volume's isosurface, in voxels of its largest
  /// spacing (half a voxel: the isosurface's own placement error).
  double bound_voxels = 0.5;

  nlohmann::json to_json() const;
  /// Throws InvalidInput on unknown keys or values of the wrong type or range.
  static SmoothSurfaceParams from_json(const nlohmann::json& j);
};

/// One surface and its checks against the reference (the full isosurface it was decimated from).
struct SmoothSurface {
  SurfaceMesh mesh;  ///< closed, outward, label = the caller's label on every triangle
  int64_t reference_triangles = 0;
  double reference_volume_mm3 = 0, volume_mm3 = 0;
  double hausdorff_mm = 0;  ///< symmetric Hausdorff distance to the reference (sampled, see below)
  double bound_mm = 0;
  double min_angle_deg = 0;  ///< smallest triangle angle
  bool closed = false;       ///< a closed 2-manifold (CGAL is_closed on a valid halfedge mesh)
  bool self_intersecting = false;
  /// Within the bound, the volume within 1 % of the reference's, closed, no self-intersection.
  bool within() const {
    return hausdorff_mm <= bound_mm &&
           std::abs(volume_mm3 - reference_volume_mm3) <= 0.01 * std::abs(reference_volume_mm3) && closed &&
           !self_intersecting;
  }
};

/// The isosurface {v >= iso} of `v` (extract_surface), decimated by edge collapses (CGAL's
/// Surface_mesh_simplification, Garland-Heckbert plane quadrics) down to `triangles` (0: as far as
/// the bound allows) while the Hausdorff distance to the isosurface stays within `bound_mm`, no
/// two triangles intersect and no new angle falls below 15 degrees (or the smallest it replaces).
/// The Hausdorff distance is measured from the isosurface's vertices to the result and from
/// points of the result's triangles at most half the bound apart to the isosurface. Throws
/// EmptyResult when nothing lies above iso. Deterministic.
SmoothSurface decimated_isosurface(const Volume& v, double iso, int64_t triangles, double bound_mm);

/// The region {in(label)} of a label map as the isosurface at 1/2 of its indicator smoothed by a
/// Gaussian of `p.sigma_voxels`, decimated as above with the bound of `p.bound_voxels`; the
/// indicator is taken on the region's bounding box with a margin, so the surface closes where the
/// region reaches the scan's border. Throws EmptyResult for an empty region.
SmoothSurface region_surface(const LabelMap& labels, const std::function<bool(int16_t)>& in,
                             const SmoothSurfaceParams& p);

}  // namespace heartmesh
