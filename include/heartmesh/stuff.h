// Isosurface stuffing (Labelle & Shewchuk 2007): tetrahedral meshes of {f <= 0} with guaranteed
// dihedral angles, from a BCC lattice, cut points found by root finding on the field, warping,
// and stencils. Interval volumes a <= g <= b are meshed as {max(a - g, g - b) <= 0}.
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <vector>

#include "heartmesh/geometry.h"
#include "heartmesh/surface.h"
#include "heartmesh/volume.h"

namespace heartmesh {

/// A tetrahedral mesh in mm, patient LPS. Tetrahedra are positively oriented
/// (dot(b - a, cross(c - a, d - a)) > 0). `tet_labels` per tetrahedron (0 where unlabelled);
/// `boundary` lists the boundary triangles, outward, with `boundary_tags` per triangle.
struct TetMesh {
  std::vector<Vec3> vertices;
  std::vector<std::array<int32_t, 4>> tets;
  std::vector<int16_t> tet_labels;
  std::vector<std::array<int32_t, 3>> boundary;
  std::vector<int16_t> boundary_tags;
  /// Meshes of two regions (stuff_regions): the triangles between them, outward from region 0.
  std::vector<std::array<int32_t, 3>> interface;
};

struct StuffParams {
  double spacing_mm = 1.0;  ///< BCC lattice spacing h (cube edge = long edge length), mm
  /// Warping thresholds as fractions of edge length. The defaults are the paper's first set
  /// (dihedral angles proven in [10.7°, 164.8°]); {0.21509, 0.35900} is the second ([8.9°, 158.8°]).
  double alpha_long = 0.24999, alpha_short = 0.41189;
  /// Graded lattice (the paper's octree variant): cubes of edge h within 2 h of the isosurface,
  /// coarsening by factors of two away from it up to 2^grading_levels h. The surface and every
  /// warped vertex stay among uniform tetrahedra of edge h, so the angle bounds are the same.
  bool graded = false;
  int grading_levels = 4;
  /// Memory budget for the lattice (bytes); exceeding it is a ResourceError before allocating.
  double max_bytes = 8e9;
};

/// Throws InvalidParameter unless the spacing is positive and both alphas lie in (0, 0.5).
void check_params(const StuffParams& p);

/// The paper's two parameter sets by name: "angles-10.7" (default) and "angles-8.9".
StuffParams stuff_preset(const std::string& name);

/// A scalar field: negative inside the domain to mesh, with the box that contains {f <= 0}.
struct Field {
  std::function<double(const Vec3&)> f;
  Vec3 lo, hi;  ///< mm; the lattice covers this box plus one cell
  /// Optional: bounds {min, max} of f over an axis-aligned box (lo, hi), used only to grade the
  /// lattice. When absent, f(centre) -/+ lipschitz * half-diagonal bounds it.
  std::function<std::array<double, 2>(const Vec3&, const Vec3&)> bounds;
  double lipschitz = 1.0;  ///< a bound on |grad f| (1 for a distance function)
};

/// Meshes {f <= 0}. Throws InvalidParameter for spacing <= 0, ResourceError when the lattice
/// would exceed the memory budget (estimated first), EmptyResult for an empty domain, and
/// InvalidInput when the field is NaN at a lattice vertex.
TetMesh stuff(const Field& field, const StuffParams& params);

/// Meshes {g <= a} (tet_labels 0) and {a <= g <= b} (tet_labels 1) in one conforming mesh: one
/// lattice, the cut points of both levels, warping onto either, and the section g = a
/// triangulated by a rule that reads only the section, so the two regions share every face on
/// it (TetMesh::interface). Same errors as stuff(). Where the interval is thinner than the
/// lattice, a vertex may be violated by cut points of both levels and take only one, so the
/// angle bounds are measured, not proven.
TetMesh stuff_regions(const Field& g, double a, double b, const StuffParams& params);

/// A grid field with trilinear interpolation (values outside the grid are clamped to the edge);
/// its bounds over a box are the extremes of the samples of the voxels covering it (exact for
/// trilinear interpolation).
Field grid_field(const Volume& v, double offset = 0.0);
/// max(a - g, g - b): the interval volume a <= g <= b as a field.
Field interval_field(const Field& g, double a, double b);

/// Mesh quality.
struct TetQuality {
  double min_dihedral_deg = 180, max_dihedral_deg = 0;
  double min_radius_ratio = 1;  ///< 3 * inradius / circumradius (1 for the regular tetrahedron)
  int64_t inverted = 0, degenerate = 0;
  std::array<int64_t, 18> dihedral_histogram{};  ///< 10° bins over [0°, 180°]
  double volume_mm3 = 0;
};
TetQuality tet_quality(const TetMesh& m);
/// The six dihedral angles of a tetrahedron, degrees.
std::array<double, 6> dihedral_angles(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& d);

/// The faces of exactly one tetrahedron, outward (for a mesh whose `boundary` is not set, e.g.
/// one region of a stuff_regions mesh). Ordered by sorted vertex ids; `tet_of_face`, when given,
/// receives each face's tetrahedron.
std::vector<std::array<int32_t, 3>> boundary_faces(const TetMesh& m, std::vector<int32_t>* tet_of_face = nullptr);
/// Makes a tetrahedral domain's boundary a 2-manifold without coincident nodes, as stuff() does
/// for its meshes: the smaller groups of tetrahedra at a pinched vertex, then the smaller fans at
/// a pinched edge, are removed until none is left; unused vertices are dropped and `boundary`
/// set (untagged). `origin`, when given, receives each remaining tetrahedron's index before.
void resolve_pinches(TetMesh& m, std::vector<int32_t>* origin = nullptr);
/// The boundary as a surface (tags as labels).
SurfaceMesh boundary_surface(const TetMesh& m);

}  // namespace heartmesh
