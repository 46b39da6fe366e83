// Generalized offset (seed: "generalized weighted offset"): the muscle wall as the region
// 0 <= g <= iso of the generalized signed distance g(p) = s(p) w(x) |p - x|, x the closest point of
// the inner wall, s = -1 inside the blood pool, w the compartment weight blended near interfaces.
#pragma once

#include <array>
#include <optional>
#include <string>

#include "heartmesh/flow.h"
#include "heartmesh/labels.h"
#include "heartmesh/surface.h"
#include "heartmesh/volume.h"

namespace heartmesh {

struct OffsetParams {
  /// Wall thickness per compartment (mm), index = label 1..6. Defaults (adult, end-diastole,
  /// rounded, the upper end of normal): LV 10 (normal septal/posterior wall 6-10 mm, Lang et al.,
  /// J Am Soc Echocardiogr 2015, chamber quantification), RV 4 (free wall normally < 5 mm,
  /// Rudski et al., J Am Soc Echocardiogr 2010), atria 2 (left atrial wall by CT about 1-3 mm,
  /// e.g. Beinart et al., J Cardiovasc Electrophysiol 2011), aorta 2.5 (wall 2-3 mm), pulmonary
  /// artery 2 (thinner than the aorta). Docs: docs/DESIGN.md, "Offset".
  std::array<double, 7> thickness_mm{0, 10, 4, 2, 2, 2.5, 2};
  double iso = 1.0;         ///< isovalue of the outer wall; weights are w_k = iso / t_k
  double band_mm = 5.0;     ///< smoothing band half-width b on the inner wall (0 = no bands)
  bool smoothstep = false;  ///< blend with smoothstep instead of linearly
  /// Grid: `grid_size` cells along the longest side of the model's box (the seed's 257), or an
  /// explicit spacing in mm when > 0.
  int grid_size = 257;
  double spacing_mm = 0;
  double max_bytes = 8e9;  ///< memory budget, checked before allocating

  /// The recipe's "offset" section (max_bytes is not part of it). from_json throws InvalidInput
  /// on unknown keys or values of the wrong type.
  nlohmann::json to_json() const;
  static OffsetParams from_json(const nlohmann::json& j);
};

/// Throws InvalidParameter unless every thickness and the isovalue are positive and the band is
/// not negative.
void check_params(const OffsetParams& p);

/// The seed's parameter set by name: "seed" (atria, AO, PA weight 1; RV 0.75; LV 0.5; iso 0.74),
/// or "anatomical" (the defaults above).
OffsetParams offset_preset(const std::string& name);

/// The inner wall Σ: faces between blood-pool tetrahedra (tet_label > 0) and the rest, oriented
/// out of the blood, labelled with their compartment.
SurfaceMesh inner_wall(const FlowComplex& fc, const std::vector<int16_t>& tet_label);

/// Geodesic distance (mm) along the wall from each vertex to the nearest interface between two
/// compartments (vertices whose triangles carry two labels are at 0), up to `reach` mm (farther
/// vertices: infinity). Dijkstra along edges with a through-triangle (fast-marching) update; the
/// smoothing bands blend weights by it.
std::vector<double> interface_geodesic_distance(const SurfaceMesh& wall, double reach);

struct DistanceVolume {
  Volume g;          ///< generalized signed distance (dimensionless: w * mm); iso = outer wall
  LabelMap nearest;  ///< compartment of the closest inner-wall point
  double iso = 1.0;
  double band_limit = 0;  ///< |p - x| beyond which g is clamped (mm)
};

/// Computes g on a grid covering the inner wall's box plus the largest thickness. g is the exact
/// weighted distance wherever |g| <= 1.5 iso (everything that shapes the wall and its meshes);
/// farther out the closest triangle found by propagation is kept without refinement. Sign from
/// `blood` (a mask on any grid: voxel value > 0 = blood; nearest-voxel lookup) or, when it is
/// empty, from the inner wall's orientation (ray parity; the wall must be closed).
/// Throws InvalidParameter for thickness/weights <= 0, iso <= 0, or a band wider than a
/// compartment; ResourceError for a grid over the memory budget.
DistanceVolume generalized_distance(const SurfaceMesh& inner_wall, const LabelMap& blood, const OffsetParams& p);

/// Rounds the origin and spacing of d's grids to float32, what their NIfTI files hold (the
/// values stay; their positions move by under 1 um). The pipeline meshes this field, so a run
/// that restarts from distance.nii.gz (--from mesh) meshes exactly the same one; with the double
/// grid, 138 of the real CT's 1.1 M wall vertices were warped differently on a restart.
void float_exact_grid(DistanceVolume& d);

/// The outer wall {g = iso}, labelled by nearest compartment.
SurfaceMesh outer_wall(const DistanceVolume& d);
/// Labels each triangle of a surface near the outer wall by d.nearest at its centroid.
void label_by_nearest(SurfaceMesh& s, const DistanceVolume& d);

/// Volume (mm³) of {a <= g <= b} per label, index = label (0..15): g trilinear inside each grid
/// cell, integrated on s³ sub-points per cell; a point takes the nearest compartment of its
/// nearest voxel (non-compartment -> kMyocardium), the rule the tetrahedral meshes are labelled
/// by. The reference the meshes' per-label volumes are checked against. Deterministic.
std::array<double, 16> interval_volume_per_label(const DistanceVolume& d, double a, double b, int s = 4);

struct ThicknessStats {
  double mean = 0, p5 = 0, p95 = 0;
  int64_t samples = 0;
};
/// Distance from inner to outer wall along inner-wall normals, per compartment, measured at
/// inner-wall vertices farther than the band from any interface.
std::array<ThicknessStats, 7> wall_thickness(const SurfaceMesh& inner_wall, const DistanceVolume& d,
                                             const OffsetParams& p);

}  // namespace heartmesh
