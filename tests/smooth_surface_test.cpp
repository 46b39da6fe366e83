#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include "heartmesh/error.h"
#include "heartmesh/parallel.h"
#include "heartmesh/smooth_surface.h"
#include "helpers.h"

using namespace heartmesh;
using namespace heartmesh::test;

namespace {

// A label map: label 1 in a ball, label 2 in a box beside it touching it, 0 elsewhere.
LabelMap ball_and_box(const Grid& g, const Vec3& c, double r) {
  LabelMap l(g);
  for (int64_t k = 0; k < g.size[2]; ++k)
    for (int64_t j = 0; j < g.size[1]; ++j)
      for (int64_t i = 0; i < g.size[0]; ++i) {
        const Vec3 p = g.to_physical({double(i), double(j), double(k)});
        if (norm(p - c) <= r)
          l.at(i, j, k) = 1;
        else if (p.x > c.x + 0.5 * r && p.x < c.x + 2 * r && std::abs(p.y - c.y) < 0.6 * r &&
                 std::abs(p.z - c.z) < 0.6 * r)
          l.at(i, j, k) = 2;
      }
  return l;
}

}  // namespace

// A voxelised ball: the smoothed indicator's isosurface is a sphere of the ball's radius (the
// 1/2 level of a Gaussian-blurred step moves inward by about sigma^2 / 2r, 0.02 mm here);
// decimated within half a voxel it keeps the volume within 1 %, is closed and free of
// self-intersections, and needs far fewer triangles than the terraced voxel surface.
TEST(SmoothSurface, AVoxelisedBallBecomesASphereWithinHalfAVoxelAndFarFewerTriangles) {
  const double h = 0.5, r = 9.0;
  const Grid g = cube_grid(48, h, {-12, -12, -12});
  const LabelMap l = ball_and_box(g, {0.1, -0.2, 0.3}, r);
  const SmoothSurfaceParams p;
  const SmoothSurface s = region_surface(
      l, [](int16_t x) { return x == 1; }, p);
  EXPECT_TRUE(s.closed);
  EXPECT_FALSE(s.self_intersecting);
  EXPECT_TRUE(s.within()) << s.hausdorff_mm << " mm against a bound of " << s.bound_mm;
  EXPECT_DOUBLE_EQ(s.bound_mm, 0.5 * h);
  EXPECT_NEAR(s.volume_mm3, s.reference_volume_mm3, 0.01 * s.reference_volume_mm3);
  const double exact = 4.0 / 3.0 * M_PI * r * r * r;
  EXPECT_NEAR(s.volume_mm3, exact, 0.02 * exact);
  EXPECT_LT(static_cast<double>(s.mesh.triangles.size()), 0.2 * static_cast<double>(s.reference_triangles));
  EXPECT_GT(s.min_angle_deg, 1.0);
  // Every vertex lies on the sphere within the bound plus the smoothing's shift.
  for (const Vec3& v : s.mesh.vertices) ASSERT_NEAR(norm(v - Vec3{0.1, -0.2, 0.3}), r, 0.5 * h + 0.05);
  // Outward: the enclosed volume is positive and every normal points away from the centre.
  ASSERT_EQ(s.mesh.normals.size(), s.mesh.vertices.size());
  for (size_t i = 0; i < s.mesh.vertices.size(); ++i)
    ASSERT_GT(dot(s.mesh.normals[i], s.mesh.vertices[i] - Vec3{0.1, -0.2, 0.3}), 0);
}

// A budget is met even where it takes the surface beyond the bound, which the result then says.
TEST(SmoothSurface, ATriangleBudgetIsMetAndABudgetTooSmallForTheBoundIsReported) {
  const Grid g = cube_grid(48, 0.5, {-12, -12, -12});
  const LabelMap l = ball_and_box(g, {0, 0, 0}, 9.0);
  SmoothSurfaceParams p;
  p.triangles = 2000;
  const SmoothSurface s = region_surface(
      l, [](int16_t x) { return x == 1; }, p);
  EXPECT_LE(s.mesh.triangles.size(), 2000U);
  EXPECT_TRUE(s.closed);
  EXPECT_FALSE(s.self_intersecting);
  p.triangles = 40;
  const SmoothSurface coarse = region_surface(
      l, [](int16_t x) { return x == 1; }, p);
  EXPECT_LE(coarse.mesh.triangles.size(), 40U);
  EXPECT_GT(coarse.hausdorff_mm, coarse.bound_mm);
  EXPECT_FALSE(coarse.within());
}

// A region the scan's border cuts is closed at the border: the box reaching past the grid's +x face.
TEST(SmoothSurface, ARegionCutByTheScansBorderIsClosedThere) {
  const Grid g = cube_grid(40, 0.5, {-10, -10, -10});
  const LabelMap l = ball_and_box(g, {2, 0, 0}, 6.0);  // the box runs to x = 14 mm, the grid to 9.5
  const SmoothSurface s = region_surface(
      l, [](int16_t x) { return x == 2; }, SmoothSurfaceParams{});
  EXPECT_TRUE(s.closed);
  EXPECT_FALSE(s.self_intersecting);
  EXPECT_TRUE(s.within()) << s.hausdorff_mm;
  double xmax = -1e9;
  for (const Vec3& v : s.mesh.vertices) xmax = std::max(xmax, v.x);
  EXPECT_NEAR(xmax, 9.75, 0.5);  // the grid's outer face, half a voxel beyond the last centre
  // The union of two touching regions is one closed surface.
  const SmoothSurface u = region_surface(
      l, [](int16_t x) { return x >= 1; }, SmoothSurfaceParams{});
  EXPECT_TRUE(u.within()) << u.hausdorff_mm;
  EXPECT_GT(u.volume_mm3, s.volume_mm3);
}

TEST(SmoothSurface, AnEmptyRegionAndBadParametersAreRefused) {
  const Grid g = cube_grid(16, 1.0);
  const LabelMap l(g);
  EXPECT_THROW(region_surface(
                   l, [](int16_t x) { return x == 1; }, SmoothSurfaceParams{}),
               EmptyResult);
  EXPECT_THROW(SmoothSurfaceParams::from_json({{"triangles", -1}}), InvalidInput);
  EXPECT_THROW(SmoothSurfaceParams::from_json({{"triangles", 10.5}}), InvalidInput);
  EXPECT_THROW(SmoothSurfaceParams::from_json({{"bound_voxels", 0}}), InvalidInput);
  EXPECT_THROW(SmoothSurfaceParams::from_json({{"sigma", 1}}), InvalidInput);
  const SmoothSurfaceParams p = SmoothSurfaceParams::from_json({{"triangles", 5000}, {"enabled", true}});
  EXPECT_EQ(p.triangles, 5000);
  EXPECT_TRUE(p.enabled);
  EXPECT_FALSE(SmoothSurfaceParams::from_json(nlohmann::json::object()).enabled);
  EXPECT_EQ(SmoothSurfaceParams::from_json(p.to_json()).to_json(), p.to_json());
}

// The same surface whatever the thread count (the checks run in parallel; the collapses do not).
TEST(SmoothSurface, TheSameSurfaceWhateverTheThreadCount) {
  const Grid g = cube_grid(40, 0.5, {-10, -10, -10});
  const LabelMap l = ball_and_box(g, {-1, 0, 0}, 6.0);
  const auto in = [](int16_t x) { return x >= 1; };
  const int before = thread_count();
  set_thread_count(1);
  const SmoothSurface a = region_surface(l, in, SmoothSurfaceParams{});
  set_thread_count(3);
  const SmoothSurface b = region_surface(l, in, SmoothSurfaceParams{});
  set_thread_count(before);
  ASSERT_EQ(a.mesh.triangles, b.mesh.triangles);
  ASSERT_EQ(a.mesh.vertices.size(), b.mesh.vertices.size());
  for (size_t i = 0; i < a.mesh.vertices.size(); ++i) ASSERT_EQ(norm(a.mesh.vertices[i] - b.mesh.vertices[i]), 0.0);
  EXPECT_EQ(a.hausdorff_mm, b.hausdorff_mm);
}
