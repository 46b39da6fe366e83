// The triangulated surfaces every stage exchanges: the initial blood-pool isosurface, inner and
// outer walls, discarded parts. Extraction of the initial surface from a CT lives here too.
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "heartmesh/geometry.h"
#include "heartmesh/volume.h"

namespace heartmesh {

/// An indexed triangle mesh in mm, patient LPS.
/// Triangles list vertex indices counter-clockwise seen from outside (the normal
/// (b - a) × (c - a) points out of the blood pool / away from the enclosed region).
/// `normals` (optional, one per vertex, unit, outward) and `labels` (optional, one per triangle,
/// meaning documented by the producer) are either empty or full-length.
struct SurfaceMesh {
  std::vector<Vec3> vertices;
  std::vector<std::array<int32_t, 3>> triangles;
  std::vector<Vec3> normals;
  std::vector<int32_t> labels;

  bool empty() const { return triangles.empty(); }
};

/// The recipe's "surface" section: how the initial surface is extracted from the CT.
struct SurfaceParams {
  double smooth_mm = -1;           ///< Gaussian denoising sigma (mm); < 0: half the largest spacing
  std::optional<double> isovalue;  ///< HU; unset: auto_isovalue()
  /// Blood of two levels (a saline chaser): the isovalue of the dim blood's lumens, used away from
  /// the bright blood (CT >= bright_blood_hu within two voxels); see levelled(). Unset: one level.
  /// Chosen with the isovalue when that is automatic.
  std::optional<double> dim_isovalue, bright_blood_hu;
  /// Close the blood pool where the scan's border cuts it (closed_at_border), so that a chamber or
  /// vessel the field of view cuts is a closed lumen like any other.
  bool close_at_border = true;

  nlohmann::json to_json() const;
  /// Throws InvalidInput on unknown keys or values of the wrong type.
  static SurfaceParams from_json(const nlohmann::json& j);
};

/// How the automatic isovalue was chosen, for the recipe and report.
struct IsovalueChoice {
  double isovalue = 0;     ///< HU
  double tissue_mode = 0;  ///< HU of the soft-tissue / myocardium histogram peak
  double blood_mode = 0;   ///< HU of the contrast-blood histogram peak
  /// A second blood level (a second peak, 25 HU smoothing, 100 HU or more from the first, within
  /// contrast blood's 150-650 HU, holding 0.1 % of the voxels): blood_mode is the brighter one and the isovalue is
  /// taken against it; the dim lumens get dim_isovalue, the midpoint of soft tissue and the dim blood, kept 25 HU above
  /// a tissue peak it would cut in half (wall_mode: the myocardium), and the bright blood is what lies above the
  /// midpoint of the two levels (bright_blood_hu).
  std::optional<double> dim_blood_mode, dim_isovalue, bright_blood_hu, wall_mode;
  /// HU of a peak between the two, more than 25 HU from both (10 HU smoothing): enhanced
  /// myocardium, or blood that the contrast reached less (a side not enhanced, a saline chaser).
  std::optional<double> dim_mode;
};

/// Chooses the blood-pool isovalue from the histogram: the midpoint between the contrast-blood
/// peak (the highest peak in [150, 1000] HU) and the soft-tissue/myocardium peak (the highest peak
/// in [-100, min(200, blood - 100)] HU: soft tissue and enhanced myocardium). The midpoint of the two intensities is
/// where partial-volume blurring puts the true boundary. Blood of two levels: see
/// IsovalueChoice::dim_blood_mode. Throws InvalidInput when no contrast peak exists.
IsovalueChoice auto_isovalue(const Volume& ct);

/// The CT for marching cubes where the blood has two levels: shifted by isovalue - dim_isovalue
/// wherever no voxel within two voxels (a 5 x 5 x 5 box: the bright lumen's partial-volume rim)
/// reaches bright_blood_hu, so that one isosurface at `isovalue` bounds the bright lumens at their
/// midpoint and the dim ones at theirs.
Volume levelled(const Volume& ct, double isovalue, double dim_isovalue, double bright_blood_hu);

/// Isosurface {value = isovalue} by marching cubes with a consistent face rule (the surface is a
/// closed 2-manifold wherever it does not reach the volume's border; there it is open). Vertices
/// are welded (one per crossed grid edge), triangles oriented outward, normals outward.
/// Throws InvalidParameter for an isovalue outside the data range and EmptyResult when no voxel
/// lies above it. Deterministic for any thread count.
SurfaceMesh extract_surface(const Volume& ct, double isovalue);

/// The CT with one more voxel on every side whose value puts the isosurface exactly on the scan's
/// border (half a voxel beyond the outermost voxel centres) wherever the blood reaches it: each
/// added voxel takes min(v, 2 iso - v), v its nearest voxel's value. Marching cubes on it gives a
/// surface closed at the field of view, so a lumen the scan cuts still encloses its blood (the
/// distance function's flow would otherwise leave through the opening and lose the lumen).
Volume closed_at_border(const Volume& ct, double isovalue);

/// Connected components by shared vertices; returns a component id per triangle, 0 = largest.
std::vector<int32_t> triangle_components(const SurfaceMesh& m, int32_t* count = nullptr);
/// The sub-mesh of the triangles with component id `c` (unused vertices dropped).
SurfaceMesh select_triangles(const SurfaceMesh& m, const std::vector<char>& keep);

/// Topological checks.
struct SurfaceCheck {
  int64_t boundary_edges = 0;      ///< edges with one triangle
  int64_t nonmanifold_edges = 0;   ///< edges with more than two triangles
  int64_t inconsistent_edges = 0;  ///< interior edges traversed in the same direction twice
  int64_t degenerate_triangles = 0;
  bool watertight() const { return boundary_edges == 0 && nonmanifold_edges == 0; }
  bool oriented() const { return inconsistent_edges == 0; }
};
SurfaceCheck check_surface(const SurfaceMesh& m);

/// Signed enclosed volume (mm³, positive when triangles face outward); meaningful when closed.
double enclosed_volume(const SurfaceMesh& m);
double surface_area(const SurfaceMesh& m);
/// Area-weighted vertex normals from the triangles (unit, outward for an outward mesh).
std::vector<Vec3> vertex_normals(const SurfaceMesh& m);

/// Writes by extension: .ply (binary, with `label` face property), .off, .stl (binary), .obj,
/// .vtp (VTK XML PolyData with a `label` cell array). Temporary name + rename.
void write_surface(const SurfaceMesh& m, const std::filesystem::path& path);
/// Reads .ply (ours: binary little endian or ascii), .off, .obj, .stl.
SurfaceMesh read_surface(const std::filesystem::path& path);

}  // namespace heartmesh
