// The valve planes of a labelled blood mesh (valves.h) on an analytic shape with known answers.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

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
