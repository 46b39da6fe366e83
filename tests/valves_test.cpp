// The anatomical surfaces of a labelled blood mesh on analytic shapes with known answers: the
// valve planes (valves.h) and the caps' names (caps.h).
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "heartmesh/caps.h"
#include "heartmesh/labels.h"
#include "heartmesh/stuff.h"
#include "heartmesh/valves.h"

using namespace heartmesh;

namespace {

/// A cylinder of radius r along z from -l to l, flat caps (a signed distance inside, a bound outside).
Field cylinder(double r, double l) {
  return {
      [r, l](const Vec3& p) { return std::max(std::hypot(p.x, p.y) - r, std::abs(p.z) - l); }, {-r, -r, -l}, {r, r, l}};
}

}  // namespace

// A tube cut by two planes into an "LA" (z < 0), an "LV" (0 <= z < 12) and an "AO" (z >= 12):
// the mitral plane is the section at z = 0 and the aortic one at z = 12, each a disc of the
// tube's section, with normals along the flow (+z); no tricuspid or pulmonary faces.
TEST(ValvePlanes, TheSectionsOfATubeCutIntoThreeCompartments) {
  constexpr double r = 10, l = 25;
  StuffParams p;
  p.spacing_mm = 1.0;
  TetMesh m = stuff(cylinder(r, l), p);
  for (size_t t = 0; t < m.tets.size(); ++t) {
    Vec3 c{};
    for (int32_t v : m.tets[t]) c += m.vertices[static_cast<size_t>(v)];
    const double z = c.z / 4.0;
    m.tet_labels[t] = z < 0 ? kLA : (z < 12 ? kLV : kAO);
  }
  const std::vector<ValvePlane> v = valve_planes(m);
  ASSERT_EQ(v.size(), 4u);
  EXPECT_STREQ(v[0].name, "mitral");
  EXPECT_STREQ(v[2].name, "aortic");
  const double section = std::numbers::pi * r * r;
  for (const ValvePlane* a : {&v[0], &v[2]}) {
    ASSERT_FALSE(a->faces.empty()) << a->name;
    // The stuffed section is the polygon of the tube's surface: within 2 % of the circle's.
    EXPECT_NEAR(a->disc_area_mm2, section, 0.02 * section) << a->name;
    EXPECT_GE(a->area_mm2, a->disc_area_mm2 - 1e-9) << a->name;  // jagged faces: at least the disc
    EXPECT_GT(a->normal.z, 0.999) << a->name;
    EXPECT_NEAR(a->centroid.x, 0.0, 0.3) << a->name;
    EXPECT_NEAR(a->centroid.y, 0.0, 0.3) << a->name;
    // Every face is oriented from the upstream compartment into the downstream one.
    for (const auto& f : a->faces) {
      const Vec3 n = cross(m.vertices[size_t(f[1])] - m.vertices[size_t(f[0])],
                           m.vertices[size_t(f[2])] - m.vertices[size_t(f[0])]);
      EXPECT_GE(n.z, -1e-9) << a->name;
    }
  }
  EXPECT_NEAR(v[0].centroid.z, 0.0, 0.7);
  EXPECT_NEAR(v[2].centroid.z, 12.0, 0.7);
  EXPECT_TRUE(v[1].faces.empty());
  EXPECT_TRUE(v[3].faces.empty());
  EXPECT_EQ(v[0].tag, kMitralTag);
  EXPECT_EQ(v[3].tag, kPulmonaryTag);
}

namespace {

/// A blood "mesh" of one small tetrahedron per compartment, centred at `at[k]`: what name_caps
/// reads of it (each compartment's centroid).
TetMesh one_tet_per_compartment(const std::array<Vec3, 7>& at) {
  TetMesh m;
  for (int16_t l = kLV; l <= kPA; ++l) {
    const auto v0 = static_cast<int32_t>(m.vertices.size());
    const Vec3 c = at[static_cast<size_t>(l)];
    for (const Vec3& d : {Vec3{3, -1, -1}, Vec3{-1, 3, -1}, Vec3{-1, -1, 3}, Vec3{-1, -1, -1}})
      m.vertices.push_back(c + d);
    m.tets.push_back({v0, v0 + 1, v0 + 2, v0 + 3});
    m.tet_labels.push_back(l);
  }
  return m;
}

Cap cap_at(int16_t compartment, const Vec3& centroid, const Vec3& normal, double diameter, bool border = false) {
  Cap c;
  c.compartment = compartment;
  c.border = border;
  c.centroid = centroid;
  c.normal = normalized(normal);
  c.disc_area_mm2 = c.area_mm2 = std::numbers::pi * diameter * diameter / 4;
  return c;
}

}  // namespace

// The caps are named by where they lie and face (patient LPS: +x left, +z up), relative to
// their compartment's blood: four pulmonary veins, the venae cavae and a smaller vein, a
// cardiac field of view's two aortic limbs at its top with a branch, the PA's branches.
TEST(Caps, AreNamedByWhereTheyLieAndFace) {
  std::array<Vec3, 7> at{};
  at[kLA] = {20, 40, 0};
  at[kRA] = {-40, 0, 0};
  at[kAO] = {0, 0, 40};
  at[kPA] = {10, -20, 50};
  const TetMesh blood = one_tet_per_compartment(at);
  std::vector<Cap> caps = {
      cap_at(kLA, {45, 40, 15}, {1, 0, 0.3}, 15),     cap_at(kLA, {45, 40, -10}, {1, 0, -0.3}, 14),
      cap_at(kLA, {-5, 40, 12}, {-1, 0, 0.3}, 16),    cap_at(kLA, {-5, 40, -12}, {-1, 0, -0.3}, 15),
      cap_at(kRA, {-40, 0, 30}, {0, 0, 1}, 20),       cap_at(kRA, {-40, 0, -30}, {0, 0, -1}, 24),
      cap_at(kRA, {-30, 20, -20}, {0.5, 1, 0}, 8),    cap_at(kAO, {-10, -20, 90}, {0, 0, 1}, 28, true),
      cap_at(kAO, {10, 30, 90}, {0, 0, 1}, 24, true), cap_at(kAO, {0, 0, 90}, {0, 0, 1}, 8, true),
      cap_at(kPA, {40, -10, 55}, {1, 0, 0}, 18),      cap_at(kPA, {-30, -10, 55}, {-1, 0, 0.2}, 12),
      cap_at(kPA, {-30, -10, 40}, {-1, 0, -0.2}, 9)};
  name_caps(caps, blood);
  const std::vector<std::string> want = {"left pulmonary vein (superior)",
                                         "left pulmonary vein (inferior)",
                                         "right pulmonary vein (superior)",
                                         "right pulmonary vein (inferior)",
                                         "superior vena cava",
                                         "inferior vena cava",
                                         "a vein into the RA",
                                         "ascending aorta (scan border)",
                                         "descending aorta (scan border)",
                                         "arch branch 1 (right to left) (scan border)",
                                         "left pulmonary artery",
                                         "right pulmonary artery branch 1",
                                         "right pulmonary artery branch 2"};
  ASSERT_EQ(caps.size(), want.size());
  for (size_t i = 0; i < caps.size(); ++i) EXPECT_EQ(caps[i].anatomy, want[i]) << i;
}
