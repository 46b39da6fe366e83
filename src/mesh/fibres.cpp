#include "heartmesh/fibres.h"

#include <CGAL/AABB_traits.h>
#include <CGAL/AABB_tree.h>
#include <CGAL/AABB_triangle_primitive.h>
#include <CGAL/Simple_cartesian.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <numbers>
#include <optional>

#include "core/union_find.h"
#include "heartmesh/error.h"
#include "heartmesh/labels.h"
#include "heartmesh/laplace.h"
#include "heartmesh/mesh_io.h"
#include "heartmesh/parallel.h"
#include "heartmesh/valves.h"

namespace heartmesh {

namespace {

constexpr double kDeg = std::numbers::pi / 180.0;
/// Where the long axis is within 30 degrees of the wall's normal (the apex's cap), the
/// apicobasal direction turns to the apicobasal gradient's.
constexpr double kLongAxisSine = 0.5;
/// The apicobasal problem's relative residual: on the small phantom's ventricles, 99.9 % of the
/// fibres are within 0.2 degrees of those at 1e-10, in 600 iterations instead of 880.
constexpr double kApicobasalTolerance = 1e-6;

/// The part of v orthogonal to the unit vector e, unit; zero when v (nearly) lies along e.
Vec3 orthogonal_unit(const Vec3& v, const Vec3& e) {
  const Vec3 w = v - dot(v, e) * e;
  const double n = norm(w);
  return n > 1e-9 * std::max(norm(v), 1e-300) ? w / n : Vec3{};
}

/// Some unit vector orthogonal to the unit vector e.
Vec3 any_orthogonal(const Vec3& e) {
  const Vec3 a = std::abs(e.x) < 0.9 ? Vec3{1, 0, 0} : Vec3{0, 1, 0};
  return normalized(cross(e, a));
}

Eigen::Quaterniond to_quaternion(const FibreFrame& f) {
  Eigen::Matrix3d r;
  r << f.fibre.x, f.sheet.x, f.normal.x, f.fibre.y, f.sheet.y, f.normal.y, f.fibre.z, f.sheet.z, f.normal.z;
  return Eigen::Quaterniond(r).normalized();
}

FibreFrame to_frame(const Eigen::Quaterniond& q) {
  const Eigen::Matrix3d r = q.normalized().toRotationMatrix();
  return {{r(0, 0), r(1, 0), r(2, 0)}, {r(0, 1), r(1, 1), r(2, 1)}, {r(0, 2), r(1, 2), r(2, 2)}};
}

double lerp(double a, double b, double t) { return a * (1 - t) + b * t; }

/// A face of a tetrahedron: its sorted vertex ids, then the tetrahedron (lexicographic order).
using FaceRef = std::array<int32_t, 4>;

FaceRef face_ref(const std::array<int32_t, 4>& q, int i, int32_t tet) {
  std::array<int32_t, 3> f{q[static_cast<size_t>(kTetFace[i][0])], q[static_cast<size_t>(kTetFace[i][1])],
                           q[static_cast<size_t>(kTetFace[i][2])]};
  std::sort(f.begin(), f.end());
  return {f[0], f[1], f[2], tet};
}
bool same_face(const FaceRef& a, const FaceRef& b) { return a[0] == b[0] && a[1] == b[1] && a[2] == b[2]; }
/// Which face of q (opposite which vertex) holds the vertices of f.
int local_face(const std::array<int32_t, 4>& q, const FaceRef& f) {
  for (int i = 0; i < 4; ++i)
    if (q[static_cast<size_t>(i)] != f[0] && q[static_cast<size_t>(i)] != f[1] && q[static_cast<size_t>(i)] != f[2])
      return i;
  return 0;
}

bool is_ventricle(int l) { return l == kLV || l == kRV; }

}  // namespace

Vec3 apicobasal_direction(const Vec3& long_axis, const Vec3& grad_psi, const Vec3& transmural) {
  const Vec3 e2 = normalized(transmural);
  const Vec3 a = long_axis - dot(long_axis, e2) * e2;  // |a| = sine of the axis' angle to the wall's normal
  const Vec3 g = orthogonal_unit(grad_psi, e2);
  const double w = std::max(0.0, kLongAxisSine - norm(a)) / kLongAxisSine;
  const Vec3 d = a + w * g;
  return norm(d) > 0 ? normalized(d) : g;
}

FibreFrame oriented_frame(const Vec3& apicobasal, const Vec3& transmural, double alpha_deg, double beta_deg) {
  // The axes: e2 the transmural direction, e1 the apicobasal direction made tangent to the wall
  // (orthogonal to e2), e0 = e1 x e2 (circumferential).
  Vec3 e2 = normalized(transmural);
  if (norm(e2) == 0) e2 = {0, 0, 1};
  Vec3 e1 = orthogonal_unit(apicobasal, e2);
  if (norm(e1) == 0) e1 = any_orthogonal(e2);
  const Vec3 e0 = cross(e1, e2);
  const double ca = std::cos(alpha_deg * kDeg), sa = std::sin(alpha_deg * kDeg);
  const double cb = std::cos(beta_deg * kDeg), sb = std::sin(beta_deg * kDeg);
  const Vec3 fibre = ca * e0 + sa * e1;
  const Vec3 cross_fibre = -sa * e0 + ca * e1;  // in the wall's tangent plane
  const Vec3 sheet = sb * cross_fibre + cb * e2;
  return {fibre, sheet, cross(fibre, sheet)};
}

double helix_angle_deg(const Vec3& fibre, const Vec3& n, const Vec3& long_axis) {
  const Vec3 l = orthogonal_unit(long_axis, normalized(n));
  const Vec3 c = cross(l, normalized(n));
  double h = std::atan2(dot(fibre, l), dot(fibre, c)) / kDeg;
  if (h > 90) h -= 180;
  if (h <= -90) h += 180;
  return h;
}

FibreFrame bislerp(const FibreFrame& a, const FibreFrame& b, double t) {
  const Eigen::Quaterniond qa = to_quaternion(a), qb = to_quaternion(b);
  // The frame's half turns about its own axes (right multiplication by i, j, k) describe the
  // same fibre, sheet and normal lines; take the one nearest b.
  const std::array<Eigen::Quaterniond, 4> turns = {Eigen::Quaterniond(1, 0, 0, 0), Eigen::Quaterniond(0, 1, 0, 0),
                                                   Eigen::Quaterniond(0, 0, 1, 0), Eigen::Quaterniond(0, 0, 0, 1)};
  Eigen::Quaterniond best = qa;
  double best_dot = -1;
  for (const Eigen::Quaterniond& h : turns) {
    const Eigen::Quaterniond q = qa * h;
    const double d = std::abs(q.dot(qb));
    if (d > best_dot + 1e-12) {
      best_dot = d;
      best = q;
    }
  }
  if (best.dot(qb) < 0) best.coeffs() = -best.coeffs();
  if (t <= 0) return to_frame(best);
  if (t >= 1) return to_frame(qb);
  return to_frame(best.slerp(t, qb));
}

FibreFrame ldrb_frame(double phi_lv, double phi_rv, double phi_epi, const Vec3& long_axis, const Vec3& grad_psi,
                      const Vec3& grad_lv, const Vec3& grad_rv, const Vec3& grad_epi, const FibreAngles& an) {
  const double sum = phi_lv + phi_rv;
  const double d = sum > 0 ? std::clamp(phi_rv / sum, 0.0, 1.0) : 0.0;
  const double e = std::clamp(phi_epi, 0.0, 1.0);
  // The septum: alpha and beta turn from their endocardial values at the LV to their negatives
  // at the RV, each against its own cavity's transmural direction (so both endocardia carry
  // alpha_endo seen from their cavity).
  const double alpha_s = lerp(an.alpha_endo, -an.alpha_endo, d), beta_s = lerp(an.beta_endo, -an.beta_endo, d);
  const double alpha_w = lerp(an.alpha_endo, an.alpha_epi, e), beta_w = lerp(an.beta_endo, an.beta_epi, e);
  const bool has_lv = norm2(grad_lv) > 0, has_rv = norm2(grad_rv) > 0;
  const auto frame = [&](const Vec3& transmural, double alpha, double beta) {
    return oriented_frame(apicobasal_direction(long_axis, grad_psi, transmural), transmural, alpha, beta);
  };
  FibreFrame endo;
  if (has_lv && (!has_rv || d < 1)) {
    endo = frame(-grad_lv, alpha_s, beta_s);
    if (has_rv && d > 0) endo = bislerp(endo, frame(grad_rv, alpha_s, beta_s), d);
  } else if (has_rv) {
    endo = frame(grad_rv, alpha_s, beta_s);
  } else {
    endo = frame(grad_epi, alpha_s, beta_s);
  }
  const FibreFrame epi = frame(norm2(grad_epi) > 0 ? grad_epi : -grad_lv, alpha_w, beta_w);
  return bislerp(endo, epi, e);
}

namespace {

/// Which surfaces and ventricles each vertex of the ventricles' mesh belongs to.
struct Membership {
  std::vector<char> on_lv, on_rv, on_epi, on_base;  ///< on a face of that surface
  std::vector<char> in_lv, in_rv;                   ///< of an LV / RV tetrahedron
};

Membership membership(const TetMesh& m) {
  const size_t n = m.vertices.size();
  Membership b{std::vector<char>(n), std::vector<char>(n), std::vector<char>(n),
               std::vector<char>(n), std::vector<char>(n), std::vector<char>(n)};
  for (size_t f = 0; f < m.boundary.size(); ++f)
    for (int32_t v : m.boundary[f]) {
      const int16_t t = m.boundary_tags[f];
      (t == kEndocardiumTag + kLV                        ? b.on_lv
       : t == kEndocardiumTag + kRV || t == kRvSeptumTag ? b.on_rv
       : t == kEpicardiumTag                             ? b.on_epi
                                                         : b.on_base)[static_cast<size_t>(v)] = 1;
    }
  for (size_t t = 0; t < m.tets.size(); ++t)
    for (int32_t v : m.tets[t]) (m.tet_labels[t] == kLV ? b.in_lv : b.in_rv)[static_cast<size_t>(v)] = 1;
  return b;
}

double tet_volume(const TetMesh& m, const std::array<int32_t, 4>& q) {
  const Vec3& a = m.vertices[static_cast<size_t>(q[0])];
  return dot(m.vertices[static_cast<size_t>(q[1])] - a,
             cross(m.vertices[static_cast<size_t>(q[2])] - a, m.vertices[static_cast<size_t>(q[3])] - a)) /
         6.0;
}

/// Of the tetrahedra vt (with their faces, sorted), those in the largest face-connected part by
/// volume; adds the others' volume to `dropped`.
std::vector<char> largest_part(const TetMesh& wall, const std::vector<int32_t>& vt, const std::vector<FaceRef>& faces,
                               double& dropped) {
  UnionFind uf(vt.size());
  for (size_t i = 0; i + 1 < faces.size(); ++i)
    if (same_face(faces[i], faces[i + 1])) uf.unite(faces[i][3], faces[i + 1][3]);
  std::vector<double> part(vt.size(), 0.0), volume(vt.size());
  for (size_t i = 0; i < vt.size(); ++i) {
    volume[i] = tet_volume(wall, wall.tets[static_cast<size_t>(vt[i])]);
    part[static_cast<size_t>(uf.find(static_cast<int32_t>(i)))] += volume[i];
  }
  const auto root = static_cast<int32_t>(std::max_element(part.begin(), part.end()) - part.begin());
  std::vector<char> kept(vt.size());
  for (size_t i = 0; i < vt.size(); ++i) {
    kept[i] = uf.find(static_cast<int32_t>(i)) == root;
    if (!kept[i]) dropped += volume[i];
  }
  return kept;
}

/// The kept tetrahedra of vt without the pinches their selection makes (where an LV or RV
/// region of the wall touches itself along an edge or at a vertex beside another compartment's
/// tetrahedra): resolve_pinches on them; what it removes joins `dropped` (mm³).
void drop_pinches(const TetMesh& wall, const std::vector<int32_t>& vt, std::vector<char>& kept, double& dropped) {
  TetMesh part;
  part.vertices = wall.vertices;
  std::vector<size_t> index;  // part's tetrahedra -> vt's
  for (size_t i = 0; i < vt.size(); ++i)
    if (kept[i]) {
      part.tets.push_back(wall.tets[static_cast<size_t>(vt[i])]);
      part.tet_labels.push_back(wall.tet_labels[static_cast<size_t>(vt[i])]);
      index.push_back(i);
    }
  std::vector<int32_t> origin;
  resolve_pinches(part, &origin);
  std::vector<char> still(index.size(), 0);
  for (int32_t t : origin) still[static_cast<size_t>(t)] = 1;
  for (size_t k = 0; k < index.size(); ++k)
    if (!still[k]) {
      kept[index[k]] = 0;
      dropped += tet_volume(wall, wall.tets[static_cast<size_t>(vt[index[k]])]);
    }
}

/// The ventricles' mesh: the kept tetrahedra of vt, vertices numbered in the wall's order.
/// Returns each of vt's index in it (-1 where not kept).
std::vector<int32_t> submesh(const TetMesh& wall, const std::vector<int32_t>& vt, const std::vector<char>& kept,
                             Ventricles& out) {
  std::vector<int32_t> local(wall.vertices.size(), -1);
  for (size_t i = 0; i < vt.size(); ++i)
    if (kept[i])
      for (int32_t v : wall.tets[static_cast<size_t>(vt[i])]) local[static_cast<size_t>(v)] = 0;
  TetMesh& m = out.mesh;
  for (size_t v = 0; v < wall.vertices.size(); ++v)
    if (local[v] == 0) {
      local[v] = static_cast<int32_t>(m.vertices.size());
      m.vertices.push_back(wall.vertices[v]);
      out.wall_vertex.push_back(static_cast<int32_t>(v));
    }
  std::vector<int32_t> sub_tet(vt.size(), -1);
  for (size_t i = 0; i < vt.size(); ++i)
    if (kept[i]) {
      const auto& q = wall.tets[static_cast<size_t>(vt[i])];
      sub_tet[i] = static_cast<int32_t>(m.tets.size());
      m.tets.push_back({local[static_cast<size_t>(q[0])], local[static_cast<size_t>(q[1])],
                        local[static_cast<size_t>(q[2])], local[static_cast<size_t>(q[3])]});
      m.tet_labels.push_back(wall.tet_labels[static_cast<size_t>(vt[i])]);
      out.wall_tet.push_back(vt[i]);
    }
  return sub_tet;
}

/// The ventricles' boundary faces (outward) and their tags: the wall's own tag on its boundary
/// (the endocardium by the tetrahedron's ventricle), the base elsewhere (a face shared with
/// another tetrahedron of the wall, or one the wall tags otherwise): an annulus where the other
/// tetrahedron is of the compartment the ventricle's valve opens to (LA, RA, AO, PA).
void tag_boundary(const TetMesh& wall, const std::vector<int32_t>& vt, const std::vector<FaceRef>& faces,
                  const std::vector<char>& kept, const std::vector<int32_t>& sub_tet, Ventricles& out) {
  std::vector<std::pair<std::array<int32_t, 3>, int16_t>> wall_tags;
  wall_tags.reserve(wall.boundary.size());
  for (size_t f = 0; f < wall.boundary.size(); ++f) {
    std::array<int32_t, 3> k = wall.boundary[f];
    std::sort(k.begin(), k.end());
    wall_tags.emplace_back(k, wall.boundary_tags.empty() ? int16_t{0} : wall.boundary_tags[f]);
  }
  std::sort(wall_tags.begin(), wall_tags.end());
  // The faces of the wall's other tetrahedra at the ventricles (their labels name the annuli).
  std::vector<char> at(wall.vertices.size());
  for (size_t i = 0; i < vt.size(); ++i)
    if (kept[i])
      for (int32_t v : wall.tets[static_cast<size_t>(vt[i])]) at[static_cast<size_t>(v)] = 1;
  std::vector<std::pair<std::array<int32_t, 3>, int16_t>> beside;
  for (size_t t = 0; t < wall.tets.size(); ++t) {
    const auto& q = wall.tets[t];
    if (is_ventricle(wall.tet_labels[t]) ||
        std::none_of(q.begin(), q.end(), [&](int32_t v) { return at[static_cast<size_t>(v)]; }))
      continue;
    for (int k = 0; k < 4; ++k) {
      const FaceRef f = face_ref(q, k, 0);
      beside.emplace_back(std::array<int32_t, 3>{f[0], f[1], f[2]}, wall.tet_labels[t]);
    }
  }
  std::sort(beside.begin(), beside.end());
  const auto find = [](const auto& list, const std::array<int32_t, 3>& k) -> int {
    const auto it = std::lower_bound(list.begin(), list.end(), std::pair{k, int16_t{-32768}});
    return it != list.end() && it->first == k ? it->second : -1;
  };
  TetMesh& m = out.mesh;
  for (size_t i = 0; i < faces.size();) {
    size_t j = i, n_kept = 0, which = i;
    for (; j < faces.size() && same_face(faces[j], faces[i]); ++j)
      if (kept[static_cast<size_t>(faces[j][3])]) {
        ++n_kept;
        which = j;
      }
    if (n_kept == 1) {
      const FaceRef& f = faces[which];
      const auto t_sub = static_cast<size_t>(sub_tet[static_cast<size_t>(f[3])]);
      const auto& q = m.tets[t_sub];
      const int local = local_face(wall.tets[static_cast<size_t>(vt[static_cast<size_t>(f[3])])], f);
      m.boundary.push_back({q[static_cast<size_t>(kTetFace[local][0])], q[static_cast<size_t>(kTetFace[local][1])],
                            q[static_cast<size_t>(kTetFace[local][2])]});
      const std::array<int32_t, 3> key{f[0], f[1], f[2]};
      const int16_t own = m.tet_labels[t_sub];
      const int tag = j - i == 1 ? find(wall_tags, key) : -1;
      int16_t t = kBaseTag;
      if (tag == kEpicardiumTag) {
        t = kEpicardiumTag;
      } else if (tag >= kEndocardiumTag && tag < kEpicardiumTag) {
        t = static_cast<int16_t>(kEndocardiumTag + own);
      } else if (const int other = find(beside, key); other > 0) {
        const int16_t annulus = annulus_tag(own, static_cast<int16_t>(other));
        if (annulus > 0) t = annulus;
      }
      m.boundary_tags.push_back(t);
      out.boundary_tet.push_back(static_cast<int32_t>(t_sub));
    }
    i = j;
  }
}

/// The base's centre: the area centroid of the discs spanning the rims where the LV's
/// endocardium meets the base (its openings into the atrium and the aorta), from the rims' edges
/// oriented by the base's faces (edges inside the base cancel); else the area centroid of the
/// whole base. Not the vertices' centroid: the lattice's cut points crowd unevenly along a
/// surface (1.8 mm off the analytic LV's axis); not the LV's part of the base: the labels split
/// the septum, so it is lopsided.
Vec3 base_centre(const TetMesh& m, const std::vector<char>& on_lv) {
  std::vector<std::pair<Vec3, Vec3>> rim;
  for (size_t f = 0; f < m.boundary.size(); ++f)
    if (is_base_tag(m.boundary_tags[f]))
      for (int k = 0; k < 3; ++k) {
        const auto a = static_cast<size_t>(m.boundary[f][static_cast<size_t>(k)]);
        const auto b = static_cast<size_t>(m.boundary[f][static_cast<size_t>((k + 1) % 3)]);
        if (on_lv[a] && on_lv[b]) rim.emplace_back(m.vertices[a], m.vertices[b]);
      }
  Vec3 r{}, spanned{}, c{};
  for (const auto& [a, b] : rim) r += (a + b) / (2.0 * static_cast<double>(rim.size()));
  for (const auto& [a, b] : rim) spanned += 0.5 * cross(a - r, b - r);
  const Vec3 axis = normalized(spanned);
  double area = 0;
  for (const auto& [a, b] : rim) {
    const double w = dot(0.5 * cross(a - r, b - r), axis);
    c += w * (r + a + b) / 3.0;
    area += w;
  }
  if (area > 0) return c / area;
  for (size_t f = 0; f < m.boundary.size(); ++f)
    if (is_base_tag(m.boundary_tags[f])) {
      const auto& q = m.boundary[f];
      const Vec3 &p0 = m.vertices[static_cast<size_t>(q[0])], &p1 = m.vertices[static_cast<size_t>(q[1])],
                 &p2 = m.vertices[static_cast<size_t>(q[2])];
      const double w = 0.5 * norm(cross(p1 - p0, p2 - p0));
      c += w * (p0 + p1 + p2) / 3.0;
      area += w;
    }
  return c / area;
}

/// The apex: the LV's epicardium farthest from the base's centre (Bayer 2012's apex), as the
/// area centroid of its faces within 1 % of the largest distance (a blunt apex has many points
/// nearly as far: the farthest vertex alone tilted the analytic LV's long axis by 1.5 degrees).
Vec3 apex_point(const Ventricles& v, const Vec3& base) {
  const TetMesh& m = v.mesh;
  std::vector<double> dist(m.boundary.size(), -1), area(m.boundary.size(), 0);
  std::vector<Vec3> centre(m.boundary.size());
  double far = 0;
  for (size_t f = 0; f < m.boundary.size(); ++f)
    if (m.boundary_tags[f] == kEpicardiumTag && m.tet_labels[static_cast<size_t>(v.boundary_tet[f])] == kLV) {
      const auto& q = m.boundary[f];
      const Vec3 &p0 = m.vertices[static_cast<size_t>(q[0])], &p1 = m.vertices[static_cast<size_t>(q[1])],
                 &p2 = m.vertices[static_cast<size_t>(q[2])];
      centre[f] = (p0 + p1 + p2) / 3.0;
      area[f] = 0.5 * norm(cross(p1 - p0, p2 - p0));
      dist[f] = norm(centre[f] - base);
      far = std::max(far, dist[f]);
    }
  if (far == 0) throw EmptyResult("the left ventricle has no epicardium");
  Vec3 p{};
  double total = 0;
  for (size_t f = 0; f < m.boundary.size(); ++f)
    if (dist[f] >= 0.99 * far) {
      p += area[f] * centre[f];
      total += area[f];
    }
  return p / total;
}

/// phi_lv and phi_rv (one matrix, two right-hand sides), phi_epi by linearity.
void solve_transmural(const LaplaceProblem& problem, const Membership& b, Ventricles& out) {
  const size_t n = out.mesh.vertices.size();
  std::vector<char> fixed(n);
  std::vector<double> lv(n, 0.0), rv(n, 0.0);
  for (size_t v = 0; v < n; ++v) {
    fixed[v] = b.on_lv[v] || b.on_rv[v] || b.on_epi[v];
    lv[v] = b.on_lv[v] ? 1.0 : 0.0;  // a vertex on both endocardia (a one-element septum) goes to the LV
    rv[v] = b.on_rv[v] && !b.on_lv[v] ? 1.0 : 0.0;
  }
  const std::vector<LaplaceSolve> s = problem.solve(fixed, {lv, rv});
  out.phi_lv = s[0].u;
  out.phi_rv = s[1].u;
  out.stats.transmural_iterations = std::max(s[0].iterations, s[1].iterations);
  out.stats.transmural_residual = std::max(s[0].residual, s[1].residual);
  out.phi_epi.resize(n);
  for (size_t v = 0; v < n; ++v) out.phi_epi[v] = 1.0 - out.phi_lv[v] - out.phi_rv[v];
}

/// psi: 1 on the base, 0 at the apex; started from the height along the long axis (the slow,
/// smooth part of the solution).
void solve_apicobasal(const LaplaceProblem& problem, const Membership& b, const Vec3& base, Ventricles& out) {
  const TetMesh& m = out.mesh;
  const size_t n = m.vertices.size();
  std::vector<char> fixed(b.on_base);
  std::vector<double> value(n, 0.0), height(n);
  for (size_t v = 0; v < n; ++v) value[v] = b.on_base[v] ? 1.0 : 0.0;
  fixed[static_cast<size_t>(out.apex)] = 1;
  value[static_cast<size_t>(out.apex)] = 0.0;
  const Vec3 tip = m.vertices[static_cast<size_t>(out.apex)];
  const double length = dot(base - tip, out.long_axis);
  for (size_t v = 0; v < n; ++v) height[v] = std::clamp(dot(m.vertices[v] - tip, out.long_axis) / length, 0.0, 1.0);
  const std::vector<LaplaceSolve> s = problem.solve(fixed, {value}, kApicobasalTolerance, &height);
  out.psi = s[0].u;
  out.stats.apicobasal_iterations = s[0].iterations;
  out.stats.apicobasal_residual = s[0].residual;
}

/// Fibres and sheets per tetrahedron, at its centroid.
void fibres_of(const FibreRules& rules, Ventricles& out) {
  const TetMesh& m = out.mesh;
  const std::vector<Vec3> g_lv = tet_gradients(m, out.phi_lv), g_rv = tet_gradients(m, out.phi_rv),
                          g_epi = tet_gradients(m, out.phi_epi), g_psi = tet_gradients(m, out.psi);
  out.fibre.resize(m.tets.size());
  out.sheet.resize(m.tets.size());
  parallel_for(static_cast<long>(m.tets.size()), 1 << 12, [&](long b, long e) {
    for (long t = b; t < e; ++t) {
      double pl = 0, pr = 0, pe = 0;
      for (int32_t v : m.tets[static_cast<size_t>(t)]) {
        pl += out.phi_lv[static_cast<size_t>(v)] / 4;
        pr += out.phi_rv[static_cast<size_t>(v)] / 4;
        pe += out.phi_epi[static_cast<size_t>(v)] / 4;
      }
      const auto u = static_cast<size_t>(t);
      const FibreFrame f = ldrb_frame(pl, pr, pe, rules.long_axis ? out.long_axis : Vec3{}, g_psi[u], g_lv[u], g_rv[u],
                                      g_epi[u], rules.angles);
      out.fibre[u] = f.fibre;
      out.sheet[u] = f.sheet;
    }
  });
}

/// The ventricular coordinates, clamped to their ranges: linear elements on obtuse tetrahedra
/// overshoot the Dirichlet values by a few parts in 10^3 (no discrete maximum principle).
void coordinates_of(const Membership& b, Ventricles& out) {
  const TetMesh& m = out.mesh;
  const size_t n = m.vertices.size();
  out.ventricle.resize(n);
  out.transmural.resize(n);
  out.apicobasal.resize(n);
  Vec3 septum{};
  double n_septum = 0;
  for (size_t v = 0; v < n; ++v) {
    const bool lv_side = b.on_lv[v] || (!b.on_rv[v] && b.in_lv[v]);
    out.ventricle[v] = lv_side ? -1 : 1;
    out.transmural[v] = std::clamp(1.0 - (lv_side ? out.phi_lv[v] : out.phi_rv[v]), 0.0, 1.0);
    out.apicobasal[v] = std::clamp(out.psi[v], 0.0, 1.0);
    if (b.in_lv[v] && b.in_rv[v] && !b.on_epi[v]) {
      septum += m.vertices[v];
      ++n_septum;
    }
  }
  const Vec3 apex = m.vertices[static_cast<size_t>(out.apex)];
  const Vec3& a = out.long_axis;
  // Zero towards the septum's centre; with no septum, towards the patient's right (LPS -x).
  Vec3 zero = n_septum > 0 ? orthogonal_unit(septum / n_septum - apex, a) : Vec3{};
  if (norm(zero) == 0) zero = orthogonal_unit({-1, 0, 0}, a);
  if (norm(zero) == 0) zero = any_orthogonal(a);
  const Vec3 quarter = cross(a, zero);
  out.rotational.resize(n);
  for (size_t v = 0; v < n; ++v) {
    const Vec3 r = m.vertices[v] - apex;
    out.rotational[v] = std::atan2(dot(r, quarter), dot(r, zero));
  }
}

/// The RV endocardium's septal part retagged kRvSeptumTag: faces from which a ray into the wall
/// (against the face's outward normal) first meets the LV endocardium, not the epicardium (the
/// septum is the wall between the two cavities; behind the free wall lies the epicardium).
void tag_septum(TetMesh& m) {
  using K = CGAL::Simple_cartesian<double>;
  using Triangles = std::vector<K::Triangle_3>;
  using Tree = CGAL::AABB_tree<CGAL::AABB_traits<K, CGAL::AABB_triangle_primitive<K, Triangles::const_iterator>>>;
  const auto point = [&](int32_t v) {
    const Vec3& p = m.vertices[static_cast<size_t>(v)];
    return K::Point_3(p.x, p.y, p.z);
  };
  Triangles tris;
  std::vector<char> is_lv;  // per triangle: the LV endocardium (else the epicardium)
  for (size_t f = 0; f < m.boundary.size(); ++f) {
    const int16_t t = m.boundary_tags[f];
    if (t != kEndocardiumTag + kLV && t != kEpicardiumTag) continue;
    const auto& q = m.boundary[f];
    tris.emplace_back(point(q[0]), point(q[1]), point(q[2]));
    is_lv.push_back(t == kEndocardiumTag + kLV);
  }
  if (tris.empty()) return;
  const Tree tree(tris.cbegin(), tris.cend());
  for (size_t f = 0; f < m.boundary.size(); ++f) {
    if (m.boundary_tags[f] != kEndocardiumTag + kRV) continue;
    const auto& q = m.boundary[f];
    const Vec3 &a = m.vertices[static_cast<size_t>(q[0])], &b = m.vertices[static_cast<size_t>(q[1])],
               &c = m.vertices[static_cast<size_t>(q[2])];
    const Vec3 o = (a + b + c) / 3.0, in = -1.0 * cross(b - a, c - a);
    const auto hit = tree.first_intersection(K::Ray_3(K::Point_3(o.x, o.y, o.z), K::Vector_3(in.x, in.y, in.z)));
    if (hit && is_lv[static_cast<size_t>(hit->second - tris.cbegin())]) m.boundary_tags[f] = kRvSeptumTag;
  }
}

}  // namespace

Ventricles ventricles(const TetMesh& wall, const FibreRules& rules) {
  Ventricles out;
  std::vector<int32_t> vt;
  for (size_t t = 0; t < wall.tets.size(); ++t)
    if (is_ventricle(wall.tet_labels[t])) vt.push_back(static_cast<int32_t>(t));
  if (std::none_of(vt.begin(), vt.end(), [&](int32_t t) { return wall.tet_labels[static_cast<size_t>(t)] == kLV; }))
    throw EmptyResult("the wall has no left-ventricle tetrahedra");
  std::vector<FaceRef> faces;
  faces.reserve(4 * vt.size());
  for (size_t i = 0; i < vt.size(); ++i)
    for (int k = 0; k < 4; ++k)
      faces.push_back(face_ref(wall.tets[static_cast<size_t>(vt[i])], k, static_cast<int32_t>(i)));
  parallel_sort(faces);
  std::vector<char> kept = largest_part(wall, vt, faces, out.dropped_mm3);
  drop_pinches(wall, vt, kept, out.dropped_mm3);
  const std::vector<int32_t> sub_tet = submesh(wall, vt, kept, out);
  tag_boundary(wall, vt, faces, kept, sub_tet, out);
  tag_septum(out.mesh);
  faces = {};

  const Membership b = membership(out.mesh);
  const auto none = [](const std::vector<char>& s) { return std::find(s.begin(), s.end(), 1) == s.end(); };
  if (none(b.on_lv)) throw EmptyResult("the ventricles' wall has no left-ventricle endocardium");
  if (none(b.on_epi)) throw EmptyResult("the ventricles' wall has no epicardium");
  if (none(b.on_base)) throw EmptyResult("the ventricles' wall has no base");
  const LaplaceProblem problem(out.mesh);
  solve_transmural(problem, b, out);

  // The apex vertex: the LV's epicardial vertex (off the base) nearest the apex point. A second
  // sink at the RV's apex was tried: it bends the LV's apicobasal gradient towards it (33
  // degrees of helix on the two-ventricle shape).
  const Vec3 base = base_centre(out.mesh, b.on_lv);
  const Vec3 tip = apex_point(out, base);
  double nearest = 1e300;
  for (size_t v = 0; v < out.mesh.vertices.size(); ++v)
    if (b.on_epi[v] && b.in_lv[v] && !b.on_base[v] && norm2(out.mesh.vertices[v] - tip) < nearest) {
      nearest = norm2(out.mesh.vertices[v] - tip);
      out.apex = static_cast<int32_t>(v);
    }
  if (out.apex < 0) throw EmptyResult("the left ventricle has no epicardium away from the base");
  out.long_axis = normalized(base - tip);
  solve_apicobasal(problem, b, base, out);
  fibres_of(rules, out);
  coordinates_of(b, out);
  return out;
}

}  // namespace heartmesh
