// Other elements from a linear tetrahedral mesh: 10-node tetrahedra whose boundary edges follow the
// curved surface, and all-hexahedral meshes (each tetrahedron split into four hexahedra), with the
// quality figures a solver's user checks (the Jacobian, the scaled Jacobian).
#pragma once

#include <functional>
#include <optional>

#include "heartmesh/mesh_io.h"
#include "heartmesh/stuff.h"

namespace heartmesh {

/// Quantiles of an element quality over a mesh.
struct QualityStats {
  double min = 0, p5 = 0, median = 0;
};

/// Every tetrahedron split at its edge midpoints, face centroids and centroid into four hexahedra
/// (one per corner); every boundary triangle into three quadrilaterals, with its tag. Labels are
/// the tetrahedra's. Each hexahedron has positive Jacobian at its eight corners when its
/// tetrahedron has positive volume; `scaled_jacobian` gets the distribution of the corners'
/// smallest scaled Jacobian (1 for a cube).
CellMesh hexes_from_tets(const TetMesh& m, QualityStats* scaled_jacobian = nullptr);

/// The smallest of a hexahedron's eight corner scaled Jacobians (each corner's three edge vectors,
/// normalised, their determinant; VTK's hexahedron order).
double hex_scaled_jacobian(const std::array<Vec3, 8>& x);

struct QuadraticStats {
  size_t curved_edges = 0;       ///< boundary edges whose mid-edge node moved onto the surface
  size_t straightened_tets = 0;  ///< tetrahedra whose edges were put back straight
  /// Over all tetrahedra, the smallest Jacobian determinant at the nodes and at the 4-point
  /// quadrature rule's points, relative to the straight tetrahedron's (1 = as straight).
  QualityStats jacobian_ratio;
};

/// 10-node tetrahedra from the mesh: each edge's mid-edge node at its midpoint, except that a
/// boundary edge's is moved by `to_surface(midpoint, tag)` (the boundary face's surface; nullopt:
/// leave it). A tetrahedron whose Jacobian determinant is not positive at every node and
/// quadrature point is straightened (its edges' nodes put back at their midpoints, which may
/// straighten its neighbours' edges too), until none is. Boundary triangles become 6-node
/// triangles with their tags.
CellMesh quadratic_tets(const TetMesh& m, const std::function<std::optional<Vec3>(const Vec3&, int16_t)>& to_surface,
                        QuadraticStats* stats = nullptr);

/// The Jacobian determinant of a 10-node tetrahedron (VTK's node order) at barycentric point
/// (l1, l2, l3) (l0 = 1 - l1 - l2 - l3), in mm^3; six times the volume for a straight one.
double quadratic_tet_jacobian(const std::array<Vec3, 10>& x, double l1, double l2, double l3);

}  // namespace heartmesh
