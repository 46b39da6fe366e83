// Rule-based fibres and ventricular coordinates (fibres.h, laplace.h) on analytic shapes with
// known answers: a truncated ellipsoidal left ventricle and a two-ventricle shape whose right
// ventricle wraps around the left one.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>

#include "heartmesh/error.h"
#include "heartmesh/fibres.h"
#include "heartmesh/labels.h"
#include "heartmesh/laplace.h"
#include "heartmesh/mesh_io.h"
#include "heartmesh/stuff.h"
#include "heartmesh/valves.h"

using namespace heartmesh;

namespace {

constexpr double kBaseZ = 20;  // the base plane; the apex is at the bottom (-z)

/// A prolate spheroid with semi-axes (a, a, c) centred at ctr: negative inside, zero on it; the
/// scaled radial coordinate is not a distance, but its zero set is exact.
struct Spheroid {
  Vec3 ctr;
  double a, c;
  double f(const Vec3& p) const {
    const Vec3 q = p - ctr;
    return (std::sqrt(q.x * q.x / (a * a) + q.y * q.y / (a * a) + q.z * q.z / (c * c)) - 1.0) * std::min(a, c);
  }
  /// Outward normal of its level set through p.
  Vec3 normal(const Vec3& p) const {
    const Vec3 q = p - ctr;
    return normalized(Vec3{q.x / (a * a), q.y / (a * a), q.z / (c * c)});
  }
};

/// The analytic shapes: surfaces, and the wall as a field.
struct Shape {
  Spheroid lv_cavity{{0, 0, 0}, 25, 50}, lv_outer{{0, 0, 0}, 35, 60};
  bool two = false;
  Spheroid rv_cavity{{-28, 0, 5}, 22, 45}, rv_outer{{-28, 0, 5}, 26, 49};
  double lv_cav(const Vec3& p) const { return lv_cavity.f(p); }
  /// The RV's cavity outside the LV's outer wall (a crescent against the septum).
  double rv_cav(const Vec3& p) const { return std::max(rv_cavity.f(p), -lv_outer.f(p)); }
  double epi(const Vec3& p) const { return two ? std::min(lv_outer.f(p), rv_outer.f(p)) : lv_outer.f(p); }
  double cavity(const Vec3& p) const { return two ? std::min(lv_cav(p), rv_cav(p)) : lv_cav(p); }
  double wall(const Vec3& p) const { return std::max({epi(p), -cavity(p), p.z - kBaseZ}); }
  /// Which surface a boundary point lies on: 11 LV endocardium, 12 RV, 20 epicardium, 0 the base.
  int16_t tag(const Vec3& p) const {
    const double d_base = std::abs(p.z - kBaseZ), d_epi = std::abs(epi(p)), d_lv = std::abs(lv_cav(p));
    const double d_rv = two ? std::abs(rv_cav(p)) : 1e300;
    const double best = std::min({d_base, d_epi, d_lv, d_rv});
    if (best == d_base) return 0;
    if (best == d_epi) return kEpicardiumTag;
    return best == d_lv ? int16_t{kEndocardiumTag + kLV} : int16_t{kEndocardiumTag + kRV};
  }
  /// The outward normal of the endocardium or epicardium at p (out of the cavity for the endocardia).
  Vec3 normal(const Vec3& p, int16_t tag) const {
    if (tag == kEndocardiumTag + kLV) return lv_cavity.normal(p);
    if (tag == kEndocardiumTag + kRV || tag == kRvSeptumTag)
      return rv_cavity.f(p) > -lv_outer.f(p) ? rv_cavity.normal(p) : -lv_outer.normal(p);
    return two && rv_outer.f(p) < lv_outer.f(p) ? rv_outer.normal(p) : lv_outer.normal(p);
  }
};

/// The shape's wall stuffed at 1.5 mm, tetrahedra labelled by the nearer cavity, boundary tagged.
TetMesh wall_mesh(const Shape& s) {
  StuffParams p;
  p.spacing_mm = 1.5;
  const Vec3 lo = s.two ? Vec3{-56, -50, -62} : Vec3{-37, -37, -62};
  TetMesh m = stuff({[&s](const Vec3& x) { return s.wall(x); }, lo, {37, 50, kBaseZ + 1}}, p);
  for (size_t t = 0; t < m.tets.size(); ++t) {
    Vec3 c{};
    for (int32_t v : m.tets[t]) c += m.vertices[static_cast<size_t>(v)];
    c = c / 4.0;
    m.tet_labels[t] = s.two && s.rv_cav(c) < s.lv_cav(c) ? kRV : kLV;
  }
  m.boundary_tags.resize(m.boundary.size());
  for (size_t f = 0; f < m.boundary.size(); ++f) {
    Vec3 c{};
    for (int32_t v : m.boundary[f]) c += m.vertices[static_cast<size_t>(v)];
    m.boundary_tags[f] = s.tag(c / 3.0);
  }
  return m;
}

/// The helix angle against the analytic frame: the shape's axis is +z.
double helix_deg(const Vec3& fibre, const Vec3& n) { return helix_angle_deg(fibre, n, {0, 0, 1}); }

Vec3 centroid(const TetMesh& m, const std::array<int32_t, 3>& f) {
  return (m.vertices[size_t(f[0])] + m.vertices[size_t(f[1])] + m.vertices[size_t(f[2])]) / 3.0;
}

struct Gradients {
  std::vector<Vec3> lv, rv, epi, psi;
};
Gradients gradients(const Ventricles& v) {
  return {tet_gradients(v.mesh, v.phi_lv), tet_gradients(v.mesh, v.phi_rv), tet_gradients(v.mesh, v.phi_epi),
          tet_gradients(v.mesh, v.psi)};
}

/// The LDRB frame on a boundary face: the face's values (where the Dirichlet values hold
/// exactly) and its tetrahedron's gradients.
FibreFrame frame_on_face(const Ventricles& v, const Gradients& g, size_t f, const FibreRules& r) {
  double pl = 0, pr = 0, pe = 0;
  for (int32_t x : v.mesh.boundary[f]) {
    pl += v.phi_lv[size_t(x)] / 3;
    pr += v.phi_rv[size_t(x)] / 3;
    pe += v.phi_epi[size_t(x)] / 3;
  }
  const auto t = size_t(v.boundary_tet[f]);
  return ldrb_frame(pl, pr, pe, r.long_axis ? v.long_axis : Vec3{}, g.psi[t], g.lv[t], g.rv[t], g.epi[t], r.angles);
}

/// Away from the apex's cap (where the meridians meet and the analytic frame is singular) and
/// from the base's rim and the RV's junctions with the septum (where two surfaces meet):
/// the faces on which the analytic frame is defined.
bool away_from_edges(const Shape& s, const Vec3& p) {
  if (p.z < -30 || p.z > kBaseZ - 4) return false;
  if (!s.two) return true;
  // The RV's insertion lines (where the RV's cavity meets the LV's outer wall) and the
  // interventricular grooves (where the two outer walls meet): creases of the surfaces.
  const auto near = [&](const Spheroid& a, const Spheroid& b) { return std::abs(a.f(p)) < 4 && std::abs(b.f(p)) < 4; };
  return !near(s.rv_cavity, s.lv_outer) && !near(s.rv_outer, s.lv_outer);
}

void check_shape(const Shape& s, const FibreRules& rules = {}) {
  const TetMesh wall = wall_mesh(s);
  const FibreAngles& an = rules.angles;
  const Ventricles v = ventricles(wall, rules);
  const TetMesh& m = v.mesh;
  ASSERT_EQ(m.tets.size(), wall.tets.size());
  EXPECT_EQ(v.dropped_mm3, 0.0);
  const Gradients g = gradients(v);

  // Fibre and sheet: unit and orthogonal.
  for (size_t t = 0; t < m.tets.size(); ++t) {
    ASSERT_NEAR(norm(v.fibre[t]), 1.0, 1e-6);
    ASSERT_NEAR(norm(v.sheet[t]), 1.0, 1e-6);
    ASSERT_NEAR(dot(v.fibre[t], v.sheet[t]), 0.0, 1e-6);
  }
  // The helix angle on the endocardia and the epicardium, seen from outside each surface.
  std::array<double, 2> worst{0, 0};
  std::array<int, 2> n_checked{0, 0};
  for (size_t f = 0; f < m.boundary.size(); ++f) {
    const int16_t tag = m.boundary_tags[f];
    if (is_base_tag(tag)) continue;
    const Vec3 c = centroid(m, m.boundary[f]);
    if (!away_from_edges(s, c)) continue;
    const bool epi = tag == kEpicardiumTag;
    const double h = helix_deg(frame_on_face(v, g, f, rules).fibre, s.normal(c, tag));
    const double want = epi ? an.alpha_epi : an.alpha_endo;
    worst[epi] = std::max(worst[epi], std::abs(h - want));
    ++n_checked[epi];
  }
  EXPECT_GT(n_checked[0], 500);
  EXPECT_GT(n_checked[1], 500);
  EXPECT_LE(worst[0], 3.0) << "endocardium";
  EXPECT_LE(worst[1], 3.0) << "epicardium";

  // Monotone across the LV's free wall: the mean helix angle of the tetrahedra by transmural
  // depth falls from endocardium to epicardium.
  constexpr int kBins = 6;
  std::array<double, kBins> sum{}, k{};
  for (size_t t = 0; t < m.tets.size(); ++t) {
    Vec3 c{};
    double e = 0;
    for (int32_t x : m.tets[t]) {
      c += m.vertices[size_t(x)] / 4.0;
      e += v.phi_epi[size_t(x)] / 4.0;
    }
    if (!away_from_edges(s, c) || (s.two && c.x < 0)) continue;  // the LV's free wall
    const auto b = static_cast<size_t>(std::clamp(int(e * kBins), 0, kBins - 1));
    sum[b] += helix_deg(v.fibre[t], s.lv_cavity.normal(c));
    ++k[b];
  }
  for (int b = 0; b + 1 < kBins; ++b) EXPECT_GT(sum[b] / k[b], sum[b + 1] / k[b + 1]) << "bin " << b;

  // Transmural coordinate: exactly 0 on the endocardia, 1 on the epicardium.
  for (size_t f = 0; f < m.boundary.size(); ++f)
    for (int32_t x : m.boundary[f]) {
      const int16_t tag = m.boundary_tags[f];
      if (tag == kEpicardiumTag) EXPECT_EQ(v.transmural[size_t(x)], 1.0);
      if (tag == kEndocardiumTag + kLV || tag == kEndocardiumTag + kRV || tag == kRvSeptumTag)
        EXPECT_EQ(v.transmural[size_t(x)], 0.0);
    }
  // Apicobasal coordinate: 0 at the apex (the bottom of the LV's epicardium), 1 on the base,
  // its mean rising from slice to slice.
  EXPECT_NEAR(m.vertices[size_t(v.apex)].z, -60, 1.5);
  EXPECT_EQ(v.apicobasal[size_t(v.apex)], 0.0);
  constexpr int kSlices = 10;
  std::array<double, kSlices> zs{}, zk{};
  for (size_t x = 0; x < m.vertices.size(); ++x) {
    const double z = m.vertices[x].z;
    const auto b = static_cast<size_t>(std::clamp(int((z + 60) / (kBaseZ + 60) * kSlices), 0, kSlices - 1));
    zs[b] += v.apicobasal[x];
    ++zk[b];
    EXPECT_GE(v.apicobasal[x], -1e-9);
    EXPECT_LE(v.apicobasal[x], 1 + 1e-9);
  }
  for (int b = 0; b + 1 < kSlices; ++b) EXPECT_LT(zs[b] / zk[b], zs[b + 1] / zk[b + 1]) << "slice " << b;
  EXPECT_GT(v.long_axis.z, std::cos(1.0 * std::numbers::pi / 180));  // within a degree of the shape's axis
  std::printf(
      "[ fibres ] %zu tetrahedra: helix within %.2f deg (endocardium) and %.2f (epicardium) of the "
      "rule on %d and %d faces; CG %d + %d iterations\n",
      m.tets.size(), worst[0], worst[1], n_checked[0], n_checked[1], v.stats.transmural_iterations,
      v.stats.apicobasal_iterations);
}

}  // namespace

// The Laplace solver on a problem with a known solution: in a slab 0 <= x <= 10 with u = 0 at
// x = 0 and u = 1 at x = 10 (zero flux on the other faces), u = x / 10, and its gradient is
// (0.1, 0, 0) in every tetrahedron.
TEST(Laplace, ALinearSolutionInASlabIsExact) {
  StuffParams p;
  p.spacing_mm = 1.0;
  const TetMesh m = stuff({[](const Vec3& x) {
                             return std::max({-x.x, x.x - 10, std::abs(x.y) - 4, std::abs(x.z) - 4});
                           },
                           {0, -4, -4},
                           {10, 4, 4}},
                          p);
  std::vector<char> fixed(m.vertices.size());
  std::vector<double> g(m.vertices.size(), 0.0);
  for (size_t v = 0; v < m.vertices.size(); ++v) {
    const double x = m.vertices[v].x;
    if (x < 1e-9 || x > 10 - 1e-9) {
      fixed[v] = 1;
      g[v] = x > 5 ? 1.0 : 0.0;
    }
  }
  const LaplaceProblem problem(m);
  const LaplaceSolve s = problem.solve(fixed, {g}, 1e-12)[0];
  EXPECT_GT(s.iterations, 0);
  for (size_t v = 0; v < m.vertices.size(); ++v) ASSERT_NEAR(s.u[v], m.vertices[v].x / 10.0, 1e-8);
  for (const Vec3& d : tet_gradients(m, s.u)) {
    ASSERT_NEAR(d.x, 0.1, 1e-8);
    ASSERT_NEAR(d.y, 0.0, 1e-8);
  }
  // A part with no fixed vertex is refused.
  std::vector<char> none(m.vertices.size(), 0);
  EXPECT_THROW((void)problem.solve(none, {g}), InvalidInput);
}

// bislerp: the ends are the two frames (up to the frame's half-turn symmetry), the middle of a
// quarter turn about the sheet axis is the eighth turn.
TEST(Fibres, BislerpInterpolatesFramesAsRotations) {
  const FibreFrame a{{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  const double r = std::sqrt(0.5);
  const FibreFrame b{{r, 0, -r}, {0, 1, 0}, {r, 0, r}};
  const FibreFrame mid = bislerp(a, b, 0.5);
  EXPECT_NEAR(std::abs(mid.fibre.x), std::cos(std::numbers::pi / 8), 1e-12);
  EXPECT_NEAR(std::abs(mid.sheet.y), 1.0, 1e-12);
  // A frame with fibre and normal reversed is the same frame: no turn between them.
  const FibreFrame flipped{{-1, 0, 0}, {0, 1, 0}, {0, 0, -1}};
  const FibreFrame same = bislerp(a, flipped, 0.5);
  EXPECT_NEAR(std::abs(same.fibre.x), 1.0, 1e-12);
  EXPECT_NEAR(std::abs(same.normal.z), 1.0, 1e-12);
}

// oriented_frame: alpha turns the fibre from circumferential towards the base, beta the sheet
// from transmural about the fibre; the frame is orthonormal and right-handed.
TEST(Fibres, TheOrientedFrameHasTheRuleAngles) {
  const Vec3 ab{0, 0, 1}, tm{1, 0, 0};  // base along +z, outward along +x: circumferential = z x x = +y
  const FibreFrame f = oriented_frame(ab, tm, 40, -65);
  EXPECT_NEAR(helix_deg(f.fibre, tm), 40, 1e-9);
  EXPECT_NEAR(dot(f.fibre, cross(f.sheet, f.normal)), 1.0, 1e-12);
  EXPECT_NEAR(std::acos(std::clamp(dot(f.sheet, tm), -1.0, 1.0)) * 180 / std::numbers::pi, 65, 1e-9);
}

TEST(Fibres, ATruncatedEllipsoidalLeftVentricle) { check_shape(Shape{}); }

// Bayer 2012's own apicobasal direction (the gradient of the apex-to-base problem) on the
// axisymmetric LV, where it runs down the meridians as the long axis does.
TEST(Fibres, TheApicobasalGradientRuleOnTheEllipsoidalLeftVentricle) {
  FibreRules r;
  r.long_axis = false;
  check_shape(Shape{}, r);
}

TEST(Fibres, TwoVentriclesWithASeptum) {
  Shape s;
  s.two = true;
  check_shape(s);
}

// The RV septum (kRvSeptumTag) is the RV endocardium against the LV's wall: on the two-ventricle
// shape, where the RV's cavity is bounded by the LV's outer spheroid, not its own.
TEST(Fibres, TheRvSeptumIsTheRvEndocardiumAgainstTheLvWall) {
  Shape s;
  s.two = true;
  const Ventricles v = ventricles(wall_mesh(s));
  std::array<std::array<int, 2>, 2> n{};  // [tagged septum][analytic septum]
  for (size_t f = 0; f < v.mesh.boundary.size(); ++f) {
    const int16_t tag = v.mesh.boundary_tags[f];
    if (tag != kRvSeptumTag && tag != kEndocardiumTag + kRV) continue;
    const Vec3 c = centroid(v.mesh, v.mesh.boundary[f]);
    if (!away_from_edges(s, c)) continue;
    ++n[tag == kRvSeptumTag][s.rv_cavity.f(c) <= -s.lv_outer.f(c)];
  }
  std::printf("RV endocardium faces (tagged, analytic): free wall %d / septum %d; septum %d / free wall %d\n", n[0][0],
              n[0][1], n[1][1], n[1][0]);
  EXPECT_GT(n[1][1], 500);
  EXPECT_GT(n[0][0], 500);
  EXPECT_LE(n[1][0], n[1][1] / 50) << "free wall tagged septum";
  EXPECT_LE(n[0][1], n[0][0] / 50) << "septum left untagged";
}

// The annuli: an LV whose upper part (z > 5) is labelled LA meets it in a ring at z = 5; every
// face of the ventricle's base is the mitral annulus, whose vector area is the flat ring's
// (between the two spheroids' sections at z = 5), and the wall's cut at the top is the atrium's.
TEST(Fibres, TheBaseAgainstTheAtriumsWallIsTheMitralAnnulus) {
  const Shape s;
  TetMesh wall = wall_mesh(s);
  for (size_t t = 0; t < wall.tets.size(); ++t) {
    double z = 0;
    for (int32_t v : wall.tets[t]) z += wall.vertices[size_t(v)].z / 4.0;
    if (z > 5) wall.tet_labels[t] = kLA;
  }
  const Ventricles v = ventricles(wall);
  Vec3 vector_area{};
  size_t n_annulus = 0;
  for (size_t f = 0; f < v.mesh.boundary.size(); ++f) {
    const int16_t tag = v.mesh.boundary_tags[f];
    EXPECT_NE(tag, kBaseTag);
    if (tag != kMitralAnnulusTag) continue;
    const auto& q = v.mesh.boundary[f];
    vector_area += 0.5 * cross(v.mesh.vertices[size_t(q[1])] - v.mesh.vertices[size_t(q[0])],
                               v.mesh.vertices[size_t(q[2])] - v.mesh.vertices[size_t(q[0])]);
    ++n_annulus;
  }
  ASSERT_GT(n_annulus, 100u);
  const auto radius = [](const Spheroid& e, double z) { return e.a * std::sqrt(1 - z * z / (e.c * e.c)); };
  const double ring = std::numbers::pi * (std::pow(radius(s.lv_outer, 5), 2) - std::pow(radius(s.lv_cavity, 5), 2));
  EXPECT_NEAR(norm(vector_area), ring, 0.03 * ring);
  EXPECT_GT(vector_area.z, 0.99 * norm(vector_area));  // outward from the ventricle: up, into the atrium's wall
}

// No model where there is nothing to make it of: a wall without LV tetrahedra, and a closed LV
// shell (no base: the apicobasal problem would have no Dirichlet value of 1).
TEST(Fibres, AWallWithoutAnLvOrABaseGivesNoModel) {
  const Shape s;
  TetMesh wall = wall_mesh(s);
  TetMesh rv_only = wall;
  for (auto& l : rv_only.tet_labels) l = kRV;
  EXPECT_THROW((void)ventricles(rv_only), EmptyResult);
  StuffParams p;
  p.spacing_mm = 2.0;
  TetMesh closed = stuff(
      {[&s](const Vec3& x) { return std::max(s.lv_outer.f(x), -s.lv_cavity.f(x)); }, {-37, -37, -62}, {37, 37, 62}}, p);
  for (auto& l : closed.tet_labels) l = kLV;
  closed.boundary_tags.resize(closed.boundary.size());
  for (size_t f = 0; f < closed.boundary.size(); ++f)
    closed.boundary_tags[f] = std::abs(s.lv_cavity.f(centroid(closed, closed.boundary[f]))) < 1.0
                                  ? int16_t{kEndocardiumTag + kLV}
                                  : int16_t{kEpicardiumTag};
  EXPECT_THROW((void)ventricles(closed), EmptyResult);
}
