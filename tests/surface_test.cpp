#include <gtest/gtest.h>

#include <deque>
#include <optional>

#include "heartmesh/error.h"
#include "heartmesh/parallel.h"
#include "heartmesh/phantom.h"
#include "heartmesh/preprocess.h"
#include "heartmesh/surface.h"
#include "helpers.h"

using namespace heartmesh;
using namespace heartmesh::test;

TEST(Extract, BallIsWatertightManifoldOutwardWithTheRightVolume) {
  const Grid g = cube_grid(48, 0.5, {-12, -12, -12});
  const Volume v = ball_volume(g, {0.1, -0.2, 0.3}, 9.0, 400, 0);
  const SurfaceMesh m = extract_surface(v, 200);
  const SurfaceCheck c = check_surface(m);
  EXPECT_TRUE(c.watertight()) << c.boundary_edges << " boundary, " << c.nonmanifold_edges << " non-manifold edges";
  EXPECT_TRUE(c.oriented());
  EXPECT_EQ(c.degenerate_triangles, 0);
  const double exact = 4.0 / 3.0 * M_PI * 9 * 9 * 9;
  EXPECT_NEAR(enclosed_volume(m), exact, 0.01 * exact);
  int32_t ncomp = 0;
  triangle_components(m, &ncomp);
  EXPECT_EQ(ncomp, 1);
  // Outward normals: pointing away from the centre.
  ASSERT_EQ(m.normals.size(), m.vertices.size());
  for (size_t i = 0; i < m.vertices.size(); ++i) ASSERT_GT(dot(m.normals[i], m.vertices[i] - Vec3{0.1, -0.2, 0.3}), 0);
}

TEST(Extract, ABallCutByTheScansBorderIsClosedThereWithThePartInside) {
  // Voxel centres -12 .. 11.5 mm: the scan's box ends half a voxel beyond them, at 11.75 mm. The
  // ball (r 9 around z = 8) reaches 17 mm: the border cuts a cap of height 5.25 mm off it.
  const Grid g = cube_grid(48, 0.5, {-12, -12, -12});
  const Volume v = ball_volume(g, {0.1, -0.2, 8.0}, 9.0, 400, 0);
  EXPECT_FALSE(check_surface(extract_surface(v, 200)).watertight());  // open where the scan cuts it
  const SurfaceMesh m = extract_surface(closed_at_border(v, 200), 200);
  const SurfaceCheck c = check_surface(m);
  EXPECT_TRUE(c.watertight()) << c.boundary_edges << " boundary edges";
  EXPECT_TRUE(c.oriented());
  const double r = 9, h = 17 - 11.75;
  const double inside = 4.0 / 3.0 * M_PI * r * r * r - M_PI * h * h * (3 * r - h) / 3;
  EXPECT_NEAR(enclosed_volume(m), inside, 0.015 * inside);
  double top = -1e300;
  for (const Vec3& p : m.vertices) top = std::max(top, p.z);
  EXPECT_NEAR(top, 11.75, 1e-6);  // the cap lies on the scan's border
}

TEST(Extract, LeftHandedAndRotatedFramesStayOutward) {
  Grid g = cube_grid(40, 0.6, {10, -5, 3});
  const double c = std::cos(0.4), s = std::sin(0.4);
  g.direction.m = {c, 0, -s, 0, -1, 0, s, 0, c};  // a rotation composed with a mirror
  ASSERT_LT(g.direction.determinant(), 0);
  const Vec3 centre = g.to_physical({20, 20, 20});
  const Volume v = ball_volume(g, centre, 8.0, 500, -100);
  const SurfaceMesh m = extract_surface(v, 200);
  EXPECT_GT(enclosed_volume(m), 0);
  const double exact = 4.0 / 3.0 * M_PI * 512;
  EXPECT_NEAR(enclosed_volume(m), exact, 0.015 * exact);
  for (size_t i = 0; i < m.vertices.size(); ++i) ASSERT_GT(dot(m.normals[i], m.vertices[i] - centre), 0);
}

TEST(Extract, AmbiguousCasesNoiseStaysManifold) {
  // Pure noise exercises every marching-cubes case, including the ambiguous ones.
  Grid g = cube_grid(24, 1.0);
  Volume v(g);
  uint64_t x = 12345;
  for (auto& f : v.data) {
    x = x * 6364136223846793005ULL + 1442695040888963407ULL;
    f = static_cast<float>((x >> 33) % 1000);
  }
  // Pad with a low border so the surface is closed.
  for (int64_t k = 0; k < 24; ++k)
    for (int64_t j = 0; j < 24; ++j)
      for (int64_t i = 0; i < 24; ++i)
        if (i == 0 || j == 0 || k == 0 || i == 23 || j == 23 || k == 23) v.at(i, j, k) = -1;
  const SurfaceMesh m = extract_surface(v, 500);
  const SurfaceCheck c = check_surface(m);
  EXPECT_TRUE(c.watertight()) << c.boundary_edges << " boundary, " << c.nonmanifold_edges << " non-manifold";
  EXPECT_TRUE(c.oriented()) << c.inconsistent_edges;
  // The enclosed volume is positive and below the box's.
  EXPECT_GT(enclosed_volume(m), 0);
}

TEST(Extract, SameSurfaceWhateverTheThreadCount) {
  const Grid g = cube_grid(40, 0.5, {-10, -10, -10});
  const Volume v = ball_volume(g, {0, 0, 0}, 7.0, 400, 0);
  set_thread_count(1);
  const SurfaceMesh a = extract_surface(v, 150);
  set_thread_count(0);
  const SurfaceMesh b = extract_surface(v, 150);
  ASSERT_EQ(a.triangles, b.triangles);
  ASSERT_EQ(a.vertices.size(), b.vertices.size());
  for (size_t i = 0; i < a.vertices.size(); ++i) ASSERT_EQ(norm(a.vertices[i] - b.vertices[i]), 0.0);
}

TEST(Extract, PhantomLvIsClosedWithTheAnalyticVolume) {
  PhantomParams p;
  p.size = phantom_size("small");
  const Phantom ph = make_phantom(p);
  LabelMap lv(ph.labels.grid);
  for (size_t i = 0; i < lv.data.size(); ++i) lv.data[i] = ph.labels.data[i] == kLV ? 1 : 0;
  FromLabelsParams fp;
  fp.hu = {{1, 1000}, {0, 0}};
  fp.blur_mm = 0.8;
  fp.noise_hu = 0;
  const Volume ct = ct_from_labels(lv, fp);
  const SurfaceMesh m = extract_surface(ct, 500);
  const SurfaceCheck c = check_surface(m);
  EXPECT_TRUE(c.watertight());
  EXPECT_TRUE(c.oriented());
  const Vec3 s = phantom_lv_semi_axes();
  const double exact = 4.0 / 3.0 * M_PI * s.x * s.y * s.z;
  EXPECT_NEAR(enclosed_volume(m), exact, 0.01 * exact);
}

TEST(Extract, PhantomAutomaticIsovalueLiesBetweenTissueAndBlood) {
  PhantomParams p;
  p.size = phantom_size("tiny");
  const Phantom ph = make_phantom(p);
  const IsovalueChoice c = auto_isovalue(ph.ct);
  EXPECT_NEAR(c.blood_mode, p.hu_blood_left, 50);  // left or right blood peak
  EXPECT_GT(c.isovalue, p.hu_myocardium + 50);
  EXPECT_LT(c.isovalue, p.hu_blood_right - 50);
}

namespace {
/// Soft tissue (40 HU) with a bright ball (380 HU) in a myocardium-like shell (110 HU) and, when
/// `dim` is set, a ball of dim blood at that level: the histogram's levels for the isovalue.
Volume two_level_volume(std::optional<float> dim) {
  const Grid g = cube_grid(80, 1.0);
  Volume v(g);
  for (int64_t k = 0; k < 80; ++k)
    for (int64_t j = 0; j < 80; ++j)
      for (int64_t i = 0; i < 80; ++i) {
        const Vec3 p{double(i), double(j), double(k)};
        const double r = norm(p - Vec3{25, 40, 40});
        float x = r < 14 ? 380.0f : r < 22 ? 110.0f : 40.0f;
        if (dim && norm(p - Vec3{62, 40, 40}) < 14) x = *dim;
        v.at(i, j, k) = x;
      }
  return v;
}
}  // namespace

TEST(Extract, BloodOfTwoLevelsGetsAnIsovalueForEach) {
  // One level: the midpoint of tissue and blood, clear of the shell.
  const IsovalueChoice one = auto_isovalue(two_level_volume(std::nullopt));
  EXPECT_NEAR(one.isovalue, 210, 5);
  EXPECT_FALSE(one.dim_isovalue.has_value());
  // Dim blood at 190 HU: the bright lumens keep their midpoint; the dim ones get the midpoint of
  // tissue and dim blood (115 HU), raised to 25 HU above the shell it would cut in half.
  const Volume v = two_level_volume(190.0f);
  const IsovalueChoice two = auto_isovalue(v);
  EXPECT_NEAR(two.isovalue, 210, 5);
  ASSERT_TRUE(two.dim_isovalue.has_value());
  EXPECT_NEAR(*two.dim_blood_mode, 190, 5);
  ASSERT_TRUE(two.wall_mode.has_value());
  EXPECT_NEAR(*two.wall_mode, 110, 5);
  EXPECT_NEAR(*two.dim_isovalue, 135, 5);
  EXPECT_NEAR(*two.bright_blood_hu, 285, 5);
  // Levelled: the dim ball reads above the isovalue, the shell next to the bright ball does not,
  // nor does the shell beyond the bright ball's rim; one surface bounds both balls.
  const Volume l = levelled(v, two.isovalue, *two.dim_isovalue, *two.bright_blood_hu);
  set_thread_count(1);
  EXPECT_EQ(levelled(v, two.isovalue, *two.dim_isovalue, *two.bright_blood_hu).data, l.data);
  set_thread_count(0);
  EXPECT_GT(l.at(62, 40, 40), two.isovalue);
  EXPECT_LT(l.at(25 + 15, 40, 40), two.isovalue);  // the shell, one voxel beyond the bright ball
  EXPECT_LT(l.at(25 + 20, 40, 40), two.isovalue);  // the shell, farther out
  EXPECT_EQ(l.at(25, 40, 40), v.at(25, 40, 40));
  const SurfaceMesh m = extract_surface(l, two.isovalue);
  int32_t count = 0;
  triangle_components(m, &count);
  EXPECT_EQ(count, 2);
  const double expected = 2 * 4.0 / 3.0 * M_PI * 14 * 14 * 14;
  EXPECT_NEAR(enclosed_volume(m), expected, 0.05 * expected);
}

TEST(Extract, CancellousBoneAtABloodLikeLevelIsNoSecondBloodLevel) {
  // Beside the bright lumen, a bone: cancellous bone at 220 HU (a second peak 160 HU below the
  // blood's) inside a 1.5 mm cortex at 1000 HU. Bone, not blood: one isovalue.
  Volume v = two_level_volume(std::nullopt);
  for (int64_t k = 0; k < 80; ++k)
    for (int64_t j = 0; j < 80; ++j)
      for (int64_t i = 0; i < 80; ++i) {
        const double r = norm(Vec3{double(i), double(j), double(k)} - Vec3{62, 40, 40});
        if (r < 14) v.at(i, j, k) = r < 12.5 ? 220.0f : 1000.0f;
      }
  const IsovalueChoice c = auto_isovalue(v);
  EXPECT_NEAR(c.isovalue, 210, 5);
  EXPECT_FALSE(c.dim_isovalue.has_value());
  // The same level without the cortex is dim blood.
  EXPECT_TRUE(auto_isovalue(two_level_volume(220.0f)).dim_isovalue.has_value());
}

TEST(SurfaceParams, TheDimIsovalueAndTheBrightLevelGoTogether) {
  const nlohmann::json j = {{"isovalue", 210}, {"dim_isovalue", 132.5}, {"bright_blood_hu", 282.5}};
  const SurfaceParams p = SurfaceParams::from_json(j);
  EXPECT_EQ(p.dim_isovalue, 132.5);
  EXPECT_EQ(SurfaceParams::from_json(p.to_json()).bright_blood_hu, 282.5);
  EXPECT_THROW(SurfaceParams::from_json({{"dim_isovalue", 132.5}}), InvalidInput);
}

TEST(Extract, NoContrastIsAClearError) {
  const Grid g = cube_grid(20, 1.0);
  Volume v = ball_volume(g, {10, 10, 10}, 5, 60, 40);  // soft tissue only
  EXPECT_THROW(auto_isovalue(v), InvalidInput);
}

TEST(Extract, IsovalueOutsideTheDataRange) {
  const Grid g = cube_grid(16, 1.0);
  const Volume v = ball_volume(g, {8, 8, 8}, 4, 400, 0);
  EXPECT_THROW(extract_surface(v, 401), EmptyResult);
  EXPECT_THROW(extract_surface(v, -5), InvalidParameter);
  EXPECT_THROW(extract_surface(v, std::nan("")), InvalidParameter);
}

TEST(SurfaceIo, WritesAndReadsEveryFormat) {
  TempDir dir;
  const Volume v = ball_volume(cube_grid(20, 1.0), {10, 10, 10}, 5, 400, 0);
  SurfaceMesh m = extract_surface(v, 200);
  m.labels.assign(m.triangles.size(), 3);
  for (const char* ext : {".ply", ".off", ".obj", ".stl"}) {
    write_surface(m, dir / (std::string("s") + ext));
    const SurfaceMesh r = read_surface(dir / (std::string("s") + ext));
    EXPECT_EQ(r.triangles.size(), m.triangles.size()) << ext;
    EXPECT_NEAR(enclosed_volume(r), enclosed_volume(m), 1e-3 * enclosed_volume(m)) << ext;
    EXPECT_TRUE(check_surface(r).watertight()) << ext;
  }
  EXPECT_EQ(read_surface(dir / "s.ply").labels, m.labels);
  write_surface(m, dir / "s.vtp");
  EXPECT_GT(std::filesystem::file_size(dir / "s.vtp"), 1000u);
  EXPECT_THROW(write_surface(m, dir / "s.xyz"), IoError);
}

// On the real CT: the largest component of the default isosurface bounds the region holding
// the heart's blood pool (reference heart mask voxels brighter than the isovalue).
TEST(ExtractRealCt, LargestComponentEnclosesTheHeartBloodPool) {
  HEARTMESH_REQUIRE_DATA(ct_path, "cta-chest/ct.nii.gz");
  HEARTMESH_REQUIRE_DATA(heart_path, "cta-chest/ref_heart.nii.gz");
  const Volume ct = read_volume(ct_path);
  const LabelMap heart = read_label_map(heart_path);
  const IsovalueChoice c = auto_isovalue(ct);
  EXPECT_GT(c.isovalue, 120);
  EXPECT_LT(c.isovalue, 330);
  const SurfaceMesh m = extract_surface(ct, c.isovalue);
  const auto comp = triangle_components(m);
  // Seeds: the inside end of the grid edge of every vertex of the largest component.
  const auto& g = ct.grid;
  std::vector<char> region(ct.data.size(), 0);
  std::deque<int64_t> queue;
  for (size_t t = 0; t < m.triangles.size(); ++t) {
    if (comp[t] != 0) continue;
    for (int32_t vi : m.triangles[t]) {
      const Vec3 q = g.to_index(m.vertices[size_t(vi)]);
      for (int corner = 0; corner < 8; ++corner) {
        const int64_t i = int64_t(corner & 1 ? std::ceil(q.x) : std::floor(q.x)),
                      j = int64_t(corner & 2 ? std::ceil(q.y) : std::floor(q.y)),
                      k = int64_t(corner & 4 ? std::ceil(q.z) : std::floor(q.z));
        if (i < 0 || j < 0 || k < 0 || i >= g.size[0] || j >= g.size[1] || k >= g.size[2]) continue;
        const int64_t idx = g.index(i, j, k);
        if (ct.data[size_t(idx)] >= c.isovalue && !region[size_t(idx)]) {
          region[size_t(idx)] = 1;
          queue.push_back(idx);
        }
      }
    }
  }
  while (!queue.empty()) {
    const int64_t idx = queue.front();
    queue.pop_front();
    const int64_t i = idx % g.size[0], j = (idx / g.size[0]) % g.size[1], k = idx / (g.size[0] * g.size[1]);
    const int64_t nb[6][3] = {{i - 1, j, k}, {i + 1, j, k}, {i, j - 1, k}, {i, j + 1, k}, {i, j, k - 1}, {i, j, k + 1}};
    for (const auto& n : nb) {
      if (n[0] < 0 || n[1] < 0 || n[2] < 0 || n[0] >= g.size[0] || n[1] >= g.size[1] || n[2] >= g.size[2]) continue;
      const int64_t id2 = g.index(n[0], n[1], n[2]);
      if (!region[size_t(id2)] && ct.data[size_t(id2)] >= c.isovalue) {
        region[size_t(id2)] = 1;
        queue.push_back(id2);
      }
    }
  }
  int64_t blood = 0, inside = 0;
  const auto& hg = heart.grid;
  for (int64_t k = 0; k < hg.size[2]; ++k)
    for (int64_t j = 0; j < hg.size[1]; ++j)
      for (int64_t i = 0; i < hg.size[0]; ++i) {
        if (heart.at(i, j, k) == 0) continue;
        const Vec3 q = g.to_index(hg.to_physical({double(i), double(j), double(k)}));
        const int64_t a = std::lround(q.x), b = std::lround(q.y), cc = std::lround(q.z);
        if (a < 0 || b < 0 || cc < 0 || a >= g.size[0] || b >= g.size[1] || cc >= g.size[2]) continue;
        if (ct.at(a, b, cc) < c.isovalue) continue;
        ++blood;
        inside += region[size_t(g.index(a, b, cc))];
      }
  ASSERT_GT(blood, 10000);
  EXPECT_GT(double(inside) / double(blood), 0.97) << inside << " of " << blood;
}
