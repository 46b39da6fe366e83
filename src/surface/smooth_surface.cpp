// Decimated isosurfaces with CGAL: Surface_mesh_simplification for the edge collapses, Polygon_mesh_
// processing for the checks (closed, self-intersections, volume, Hausdorff distance). The isosurface
// itself is ours (extract_surface), so the reference the bound is measured against is the very
// surface the rest of the pipeline would extract from the same volume.
#include "heartmesh/smooth_surface.h"

#include <CGAL/AABB_traits.h>
#include <CGAL/AABB_tree.h>
#include <CGAL/AABB_triangle_primitive.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Polygon_mesh_processing/bbox.h>
#include <CGAL/Polygon_mesh_processing/connected_components.h>
#include <CGAL/Polygon_mesh_processing/measure.h>
#include <CGAL/Polygon_mesh_processing/self_intersections.h>
#include <CGAL/Surface_mesh.h>
#include <CGAL/Surface_mesh_simplification/Policies/Edge_collapse/GarlandHeckbert_plane_policies.h>
#include <CGAL/Surface_mesh_simplification/edge_collapse.h>
#include <CGAL/boost/graph/helpers.h>
#include <boost/property_map/function_property_map.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include "heartmesh/error.h"
#include "heartmesh/level_set.h"
#include "heartmesh/parallel.h"
#include "heartmesh/preprocess.h"

namespace heartmesh {

namespace {

using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
using Point = Kernel::Point_3;
using Mesh = CGAL::Surface_mesh<Point>;
namespace SMS = CGAL::Surface_mesh_simplification;
namespace PMP = CGAL::Polygon_mesh_processing;

// Our surface as a halfedge mesh; false where a triangle cannot be added (not a 2-manifold).
bool to_cgal(const SurfaceMesh& s, Mesh& m) {
  m.reserve(static_cast<Mesh::size_type>(s.vertices.size()), static_cast<Mesh::size_type>(3 * s.triangles.size() / 2),
            static_cast<Mesh::size_type>(s.triangles.size()));
  std::vector<Mesh::Vertex_index> v;
  v.reserve(s.vertices.size());
  for (const Vec3& p : s.vertices) v.push_back(m.add_vertex(Point(p.x, p.y, p.z)));
  bool manifold = true;
  for (const auto& t : s.triangles)
    if (m.add_face(v[static_cast<size_t>(t[0])], v[static_cast<size_t>(t[1])], v[static_cast<size_t>(t[2])]) ==
        Mesh::null_face())
      manifold = false;
  return manifold;
}

SurfaceMesh from_cgal(Mesh& m) {
  m.collect_garbage();
  SurfaceMesh s;
  s.vertices.reserve(m.number_of_vertices());
  for (const auto v : m.vertices()) {
    const Point& p = m.point(v);
    s.vertices.push_back({p.x(), p.y(), p.z()});
  }
  s.triangles.reserve(m.number_of_faces());
  for (const auto f : m.faces()) {
    std::array<int32_t, 3> t{};
    int k = 0;
    for (const auto v : CGAL::vertices_around_face(m.halfedge(f), m))
      t[static_cast<size_t>(k++)] = static_cast<int32_t>(v.idx());
    s.triangles.push_back(t);
  }
  s.normals = vertex_normals(s);
  s.labels.assign(s.triangles.size(), 0);
  return s;
}

double min_angle_deg(const SurfaceMesh& s) {
  double lo = 180;
  for (const auto& t : s.triangles)
    for (int c = 0; c < 3; ++c) {
      const Vec3& a = s.vertices[static_cast<size_t>(t[static_cast<size_t>(c)])];
      const Vec3 u = s.vertices[static_cast<size_t>(t[static_cast<size_t>((c + 1) % 3)])] - a;
      const Vec3 w = s.vertices[static_cast<size_t>(t[static_cast<size_t>((c + 2) % 3)])] - a;
      const double nu = norm(u), nw = norm(w);
      if (!(nu > 0 && nw > 0)) return 0;
      lo = std::min(lo, std::acos(std::clamp(dot(u, w) / (nu * nw), -1.0, 1.0)) * 180 / std::numbers::pi);
    }
  return lo;
}

// The distance of a point to the isosurface {v = iso} along the Newton steps onto it
// (newton_to_level): at least the distance, since the end is a point of the surface, and close to
// it where the level sets are near parallel; infinite where the steps do not reach the surface,
// for the caller to measure otherwise.
class IsoDistance {
 public:
  IsoDistance(const Volume& v, double iso) : v_(&v), iso_(iso) {}
  double operator()(const Point& p) const {
    const Vec3 x{p.x(), p.y(), p.z()};
    const auto end = newton_to_level(*v_, iso_, x);
    return end ? norm(*end - x) : std::numeric_limits<double>::infinity();
  }

 private:
  const Volume* v_;
  double iso_;
};

double min_angle_deg(const Point& a, const Point& b, const Point& c) {
  const Point q[3] = {a, b, c};
  double lo = 180;
  for (int i = 0; i < 3; ++i) {
    const auto u = q[(i + 1) % 3] - q[i], w = q[(i + 2) % 3] - q[i];
    const double nu = std::sqrt(u.squared_length()), nw = std::sqrt(w.squared_length());
    if (!(nu > 0 && nw > 0)) return 0;
    lo = std::min(lo, std::acos(std::clamp(u * w / (nu * nw), -1.0, 1.0)) * 180 / std::numbers::pi);
  }
  return lo;
}

// Points of triangle (a, b, c) on a barycentric grid no coarser than `spacing`.
template <class F>
void sample_triangle(const Point& a, const Point& b, const Point& c, double spacing, F&& f) {
  const double longest =
      std::sqrt(std::max({CGAL::squared_distance(a, b), CGAL::squared_distance(b, c), CGAL::squared_distance(c, a)}));
  const int n = std::max(1, static_cast<int>(std::ceil(longest / spacing)));
  for (int i = 0; i <= n; ++i)
    for (int j = 0; i + j <= n; ++j) {
      const double u = double(i) / n, v = double(j) / n, w = 1 - u - v;
      f(Point(u * a.x() + v * b.x() + w * c.x(), u * a.y() + v * b.y() + w * c.y(), u * a.z() + v * b.z() + w * c.z()));
    }
}

// A collapse is taken only when the new vertex lies within `bound` of the isosurface, the edge's
// two vertices stay within it of the triangles that replace them (plane quadrics alone would let a vertex slide along a
// crevice's wall, closing it) and no triangle it makes has an angle below kMinAngleDeg, unless a triangle it replaces
// had a smaller one: the decimated surface is no worse a mesh than the isosurface, and its new triangles are fit for a
// CFD surface mesh.
constexpr double kMinAngleDeg = 15;
class KeepsShape {
 public:
  KeepsShape(double bound, const IsoDistance* iso)
      : bound_(bound > 0 ? bound : std::numeric_limits<double>::infinity()), sq_(bound_ * bound_), iso_(iso) {}
  template <class Profile>
  boost::optional<typename Profile::Point> operator()(const Profile& profile,
                                                      boost::optional<typename Profile::Point> op) const {
    if (!op) return op;
    if (iso_ && (*iso_)(*op) > bound_) return boost::none;
    const auto at = [&](auto v) { return get(profile.vertex_point_map(), v); };
    double old_angle = 180;
    for (const auto& t : profile.triangles())
      old_angle = std::min(old_angle, min_angle_deg(at(t.v0), at(t.v1), at(t.v2)));
    const double floor = std::min(kMinAngleDeg, old_angle);
    const Point ends[] = {at(profile.v0()), at(profile.v1())};
    double near[2] = {std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity()};
    const auto& link = profile.link();
    Point a = at(link.back());
    for (const auto w : link) {
      const Point b = at(w);
      if (min_angle_deg(*op, a, b) < floor) return boost::none;
      const Kernel::Triangle_3 t(*op, a, b);
      for (int e = 0; e < 2; ++e) near[e] = std::min(near[e], CGAL::squared_distance(ends[e], t));
      a = b;
    }
    if (near[0] > sq_ || near[1] > sq_) return boost::none;
    return op;
  }

 private:
  double bound_, sq_;
  const IsoDistance* iso_;
};

// Stops at `edges` edges or when the cheapest collapse's quadric error (the sum of squared
// distances to the planes of the isosurface's triangles it merges, so at least the largest
// squared distance to one of them) exceeds `limit_sq`.
struct CountOrError {
  size_t edges;
  double limit_sq;
  template <class F, class Profile>
  bool operator()(const F& cost, const Profile&, std::size_t, std::size_t current) const {
    return current < edges || cost > limit_sq;
  }
};

using Triangle = Kernel::Triangle_3;
using Tree = CGAL::AABB_tree<
    CGAL::AABB_traits<Kernel, CGAL::AABB_triangle_primitive<Kernel, std::vector<Triangle>::const_iterator>>>;

std::vector<Triangle> triangles_of(const Mesh& m) {
  std::vector<Triangle> t;
  t.reserve(m.number_of_faces());
  for (const auto f : m.faces()) {
    const auto h = m.halfedge(f);
    t.emplace_back(m.point(m.source(h)), m.point(m.target(h)), m.point(m.target(m.next(h))));
  }
  return t;
}

// The larger of the two one-sided distances: from the reference's vertices to m (its triangles are
// a voxel across, so its vertices stand for it), and from points of m's triangles at most half the
// bound apart to the reference's triangles.
double hausdorff(const Mesh& m, const std::vector<Point>& ref_points, const Tree& ref_tree, const IsoDistance& iso,
                 double bound) {
  const std::vector<Triangle> tris = triangles_of(m);
  Tree tree(tris.begin(), tris.end());
  tree.accelerate_distance_queries();
  const auto chunks = static_cast<long>((ref_points.size() + 4095) / 4096);
  std::vector<double> worst(static_cast<size_t>(chunks), 0.0);
  parallel_for(chunks, 1, [&](long b, long e) {
    for (long c = b; c < e; ++c) {
      double w = 0;
      const size_t lo = static_cast<size_t>(c) * 4096, hi = std::min(ref_points.size(), lo + 4096);
      for (size_t i = lo; i < hi; ++i) w = std::max(w, tree.squared_distance(ref_points[i]));
      worst[static_cast<size_t>(c)] = std::sqrt(w);
    }
  });
  // IsoDistance bounds each exact distance from above, so a sample whose bound does not exceed the
  // largest distance found so far cannot raise it and is not measured on the reference's
  // triangles: the same maximum, a few exact queries.
  const auto blocks = static_cast<long>((tris.size() + 255) / 256);
  worst.resize(static_cast<size_t>(chunks + blocks), 0.0);
  parallel_for(blocks, 1, [&](long b, long e) {
    for (long blk = b; blk < e; ++blk) {
      double w = 0;
      const size_t lo = static_cast<size_t>(blk) * 256, hi = std::min(tris.size(), lo + 256);
      for (size_t f = lo; f < hi; ++f) {
        const Triangle& t = tris[f];
        sample_triangle(t[0], t[1], t[2], 0.5 * bound, [&](const Point& q) {
          if (iso(q) > w) w = std::max(w, std::sqrt(ref_tree.squared_distance(q)));
        });
      }
      worst[static_cast<size_t>(chunks + blk)] = w;
    }
  });
  return *std::max_element(worst.begin(), worst.end());
}

// Collapses edges of m until it has at most `faces` triangles or the next collapse would take it
// farther than `bound` from the isosurface's planes (bound <= 0: no such limit); edges marked in
// `locked` stay. Garland-Heckbert plane quadrics (CGAL), whose cost is a squared distance.
void collapse(Mesh& m, size_t faces, double bound, const IsoDistance* iso, const std::vector<char>& locked) {
  // A closed triangle mesh has 3/2 edges per triangle.
  const CountOrError stop{3 * faces / 2, bound > 0 ? bound * bound : std::numeric_limits<double>::infinity()};
  SMS::GarlandHeckbert_plane_policies<Mesh, Kernel> gh(m);
  const auto is_locked = boost::make_function_property_map<Mesh::Edge_index>(
      [&locked](Mesh::Edge_index e) { return e.idx() < locked.size() && locked[e.idx()] != 0; });
  SMS::edge_collapse(m, stop,
                     CGAL::parameters::get_cost(gh.get_cost())
                         .get_placement(gh.get_placement())
                         .filter(KeepsShape(bound, iso))
                         .edge_is_constrained_map(is_locked));
}

/// The decimated surface encloses the isosurface's volume within this share of it.
constexpr double kVolumeShare = 0.01;

// A component of the isosurface with fewer triangles than this is kept as it is: decimated, a
// bubble a voxel or two across would shrink to a tetrahedron, farther from it than the bound.
constexpr size_t kSmallComponent = 100;

// Marks the edges of the components of m with fewer than n triangles.
std::vector<char> small_components(Mesh& m, size_t n) {
  auto [comp, created] = m.add_property_map<Mesh::Face_index, std::size_t>("f:smooth_component", 0);
  const std::size_t count = PMP::connected_components(m, comp);
  std::vector<size_t> size(count, 0);
  for (const auto f : m.faces()) ++size[comp[f]];
  std::vector<char> locked(m.number_of_edges(), 0);
  for (const auto e : m.edges()) {
    const auto f = m.face(m.halfedge(e));
    if (f != Mesh::null_face() && size[comp[f]] < n) locked[e.idx()] = 1;
  }
  m.remove_property_map(comp);
  return locked;
}

// Locks the reference's edges within `reach` of the faces of m that intersect another face.
bool lock_self_intersections(const Mesh& m, const Mesh& ref, double reach, std::vector<char>& locked) {
  std::vector<std::pair<Mesh::Face_index, Mesh::Face_index>> pairs;
  PMP::self_intersections<CGAL::Parallel_if_available_tag>(m, std::back_inserter(pairs));
  if (pairs.empty()) return false;
  std::vector<CGAL::Bbox_3> boxes;
  for (const auto& [f, g] : pairs)
    for (const auto h : {f, g}) {
      CGAL::Bbox_3 bb = PMP::face_bbox(h, m);
      boxes.emplace_back(bb.xmin() - reach, bb.ymin() - reach, bb.zmin() - reach, bb.xmax() + reach, bb.ymax() + reach,
                         bb.zmax() + reach);
    }
  locked.resize(ref.number_of_edges(), 0);
  for (const auto e : ref.edges()) {
    const Point& p = ref.point(ref.vertex(e, 0));
    for (const auto& bb : boxes)
      if (CGAL::do_overlap(bb, p.bbox())) {
        locked[e.idx()] = 1;
        break;
      }
  }
  return true;
}

}  // namespace

SmoothSurface decimated_isosurface(const Volume& v, double iso, int64_t triangles, double bound_mm) {
  SmoothSurface out;
  out.bound_mm = bound_mm;
  const SurfaceMesh reference = extract_surface(v, iso);
  out.reference_triangles = static_cast<int64_t>(reference.triangles.size());
  out.reference_volume_mm3 = enclosed_volume(reference);
  Mesh ref;
  const bool manifold = to_cgal(reference, ref);
  std::vector<Point> ref_points;
  ref_points.reserve(ref.number_of_vertices());
  for (const auto x : ref.vertices()) ref_points.push_back(ref.point(x));
  std::vector<Triangle> ref_tris = triangles_of(ref);
  Tree ref_tree(ref_tris.begin(), ref_tris.end());
  ref_tree.accelerate_distance_queries();
  const IsoDistance iso_distance(v, iso);
  const auto target = static_cast<size_t>(triangles > 0 ? triangles : 4);
  // The collapses stop where the plane quadric error reaches a share of the bound; the Hausdorff
  // distance and the volume measured afterwards decide, and where either is out of bounds the
  // share is tightened. Where two sheets of the surface lie closer than the bound lets them move,
  // decimation can make them cross: the edges there are locked and the collapses redone.
  Mesh m;
  bool within = false;
  std::vector<char> locked = small_components(ref, kSmallComponent);
  for (const double share : {0.8, 0.5, 0.3}) {
    bool crossing = true;
    for (int round = 0; round < 4 && crossing; ++round) {
      m = ref;
      collapse(m, target, share * bound_mm, &iso_distance, locked);
      crossing = lock_self_intersections(m, ref, 2 * bound_mm, locked);
    }
    out.hausdorff_mm = hausdorff(m, ref_points, ref_tree, iso_distance, bound_mm);
    within = !crossing && out.hausdorff_mm <= bound_mm &&
             std::abs(PMP::volume(m) - out.reference_volume_mm3) <= kVolumeShare * out.reference_volume_mm3;
    if (within) break;
  }
  if (!within) {  // the isosurface itself
    m = ref;
    out.hausdorff_mm = 0;
  }
  if (triangles > 0 && m.number_of_faces() > static_cast<Mesh::size_type>(triangles)) {
    collapse(m, target, 0, nullptr, {});  // the budget before the bound
    out.hausdorff_mm = hausdorff(m, ref_points, ref_tree, iso_distance, bound_mm);
  }
  out.closed = manifold && CGAL::is_valid_polygon_mesh(m) && CGAL::is_closed(m);
  out.self_intersecting = PMP::does_self_intersect<CGAL::Parallel_if_available_tag>(m);
  out.mesh = from_cgal(m);
  out.volume_mm3 = enclosed_volume(out.mesh);
  out.min_angle_deg = min_angle_deg(out.mesh);
  return out;
}

SmoothSurface region_surface(const LabelMap& labels, const std::function<bool(int16_t)>& in,
                             const SmoothSurfaceParams& p) {
  const Grid& g = labels.grid;
  std::array<int64_t, 3> lo{g.size[0], g.size[1], g.size[2]}, hi{-1, -1, -1};
  for (int64_t k = 0; k < g.size[2]; ++k)
    for (int64_t j = 0; j < g.size[1]; ++j)
      for (int64_t i = 0; i < g.size[0]; ++i)
        if (in(labels.at(i, j, k))) {
          const std::array<int64_t, 3> x{i, j, k};
          for (size_t a = 0; a < 3; ++a) {
            lo[a] = std::min(lo[a], x[a]);
            hi[a] = std::max(hi[a], x[a]);
          }
        }
  if (hi[0] < 0) throw EmptyResult("the region holds no voxel");
  const double smax = std::max({g.spacing.x, g.spacing.y, g.spacing.z});
  const double sigma_mm = p.sigma_voxels * smax;
  // Margin: the Gaussian's reach (3 sigma) and one voxel of background beyond it, so that the
  // indicator is 0 on the box's faces and the isosurface closes, at the scan's border too.
  Grid box = g;
  std::array<int64_t, 3> m{};
  for (size_t a = 0; a < 3; ++a) {
    m[a] = static_cast<int64_t>(std::ceil(3 * sigma_mm / g.spacing[static_cast<int>(a)])) + 2;
    box.size[a] = hi[a] - lo[a] + 1 + 2 * m[a];
  }
  box.origin = g.to_physical(
      {static_cast<double>(lo[0] - m[0]), static_cast<double>(lo[1] - m[1]), static_cast<double>(lo[2] - m[2])});
  Volume indicator(box);
  for (int64_t k = 0; k < box.size[2]; ++k)
    for (int64_t j = 0; j < box.size[1]; ++j)
      for (int64_t i = 0; i < box.size[0]; ++i) {
        const std::array<int64_t, 3> x{i + lo[0] - m[0], j + lo[1] - m[1], k + lo[2] - m[2]};
        indicator.at(i, j, k) = g.contains(x) && in(labels.at(x)) ? 1.0f : 0.0f;
      }
  const Volume smooth = sigma_mm > 0 ? gaussian_smooth(indicator, sigma_mm) : indicator;
  return decimated_isosurface(smooth, 0.5, p.triangles, p.bound_voxels * smax);
}

}  // namespace heartmesh
