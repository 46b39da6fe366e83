// The distance function to the surface samples on their Delaunay triangulation: flow relation,
// maxima with in/out marks, stable manifolds and the saddle graph between in-manifolds.
// See docs/DESIGN.md ("Flow") for the definitions and the exact predicate used.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "heartmesh/geometry.h"
#include "heartmesh/surface.h"

namespace heartmesh {

struct FlowParams {
  /// Use the parallel Delaunay construction (TBB, lock grid). The triangulation of points in
  /// general position is unique, and every array below is put in a canonical order, so the
  /// result does not depend on this or on the thread count.
  bool parallel = true;
};

/// All arrays are indexed by tetrahedron (t), sample (v) or maximum (m). Units mm.
struct FlowComplex {
  std::vector<Vec3> points;   ///< samples (distinct surface vertices) in Z-order of position, v
  std::vector<Vec3> normals;  ///< outward unit normal per sample
  /// Finite Delaunay tetrahedra, vertex ids, positively oriented; sorted lexicographically.
  std::vector<std::array<int32_t, 4>> tets;
  /// neighbors[t][i] = tetrahedron opposite vertex i of t, or -1 across the convex hull.
  std::vector<std::array<int32_t, 4>> neighbors;
  /// Bit i set: t flows into neighbors[t][i] (to infinity when that is -1), i.e. the
  /// circumcentre of t lies beyond the face opposite vertex i.
  std::vector<uint8_t> flows;
  std::vector<double> circumradius;  ///< per t: h at its Voronoi vertex
  std::vector<double> volume;        ///< per t, mm³

  struct Maximum {
    int32_t tet;        ///< the tetrahedron containing its own circumcentre
    double h;           ///< circumradius = distance-function value at the maximum (mm)
    Vec3 center;        ///< the circumcentre (mm)
    bool in;            ///< inside the surface by the normals test
    double volume = 0;  ///< of its stable manifold (mm³)
    int64_t tet_count = 0;
    Vec3 centroid{};  ///< volume-weighted centroid of its stable manifold
    /// Second moment of its stable manifold about the origin: sum over its tetrahedra of
    /// volume * c c^T (c = tetrahedron centroid), mm^5. Gives shape (covariance) of unions.
    Mat3 moment{{0, 0, 0, 0, 0, 0, 0, 0, 0}};
  };
  std::vector<Maximum> maxima;    ///< sorted by h descending (ties by tet id)
  std::vector<int32_t> manifold;  ///< per t: the maximum whose stable manifold holds t, or -1

  /// Adjacent in-manifolds: a < b index maxima; h = the largest smallest-enclosing-ball radius
  /// over their shared triangles (the saddle value). Sorted by h descending, then (a, b).
  struct Saddle {
    int32_t a, b;
    double h;
    Vec3 at{};  ///< centroid of the widest shared triangle (mm): where the passage is
  };
  std::vector<Saddle> saddles;

  /// Per tetrahedron: inside the blood pool (its manifold is an in-manifold).
  bool tet_in(int32_t t) const {
    const int32_t m = manifold[static_cast<size_t>(t)];
    return m >= 0 && maxima[static_cast<size_t>(m)].in;
  }
};

/// Timings of the stages of build_flow (seconds).
struct FlowTimings {
  double delaunay = 0, flow = 0, manifolds = 0;
};

/// Builds the flow complex of a surface's vertices. Throws InvalidInput for fewer than 8 distinct
/// samples, all-coplanar samples, or a surface without per-vertex normals.
FlowComplex build_flow(const SurfaceMesh& surface, const FlowParams& params = {}, FlowTimings* timings = nullptr);

/// The flow relation's exact test for one face: does the circumcentre of tetrahedron (a, b, c, v)
/// lie on the far side of the plane (a, b, c) from v? Equivalent to v lying strictly inside the
/// diametral ball of triangle abc; decided with exact predicates, no circumcentre computed.
bool flows_across(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& v);

/// Which faces of labelled tetrahedra form a surface: between different values (every
/// compartment's own boundary, so shared faces appear twice, once per side), or only against
/// unlabelled tetrahedra and the hull (the blood pool's inner wall).
enum class FaceRule { DifferentValue, AgainstUnlabelled };
/// The faces of tetrahedra with value(t) > 0 selected by `rule`, oriented out of their
/// tetrahedron (CCW seen from outside), labelled with value(t); vertices shared, normals outward.
/// `face_tet` (optional) receives each face's tetrahedron.
SurfaceMesh labelled_faces(const FlowComplex& fc, const std::vector<int16_t>& value, FaceRule rule,
                           std::vector<int32_t>* face_tet = nullptr);

/// Radius of the smallest ball enclosing triangle abc (half the longest edge if obtuse, else the
/// circumradius).
double smallest_enclosing_radius(const Vec3& a, const Vec3& b, const Vec3& c);

}  // namespace heartmesh
