#include <gtest/gtest.h>

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Heat_method_3/Surface_mesh_geodesic_distances_3.h>
#include <CGAL/Polygon_mesh_processing/orient_polygon_soup.h>
#include <CGAL/Polygon_mesh_processing/polygon_soup_to_polygon_mesh.h>
#include <CGAL/Surface_mesh.h>

#include <random>

#include "heartmesh/error.h"
#include "heartmesh/offset.h"
#include "heartmesh/volume.h"
#include "helpers.h"

using namespace heartmesh;
using namespace heartmesh::test;

namespace {

double brute_distance(const SurfaceMesh& s, const Vec3& p, int32_t* label) {
  double best = 1e300;
  for (size_t t = 0; t < s.triangles.size(); ++t) {
    // Closest point by dense sampling would be inexact: use the same exact formula through a
    // one-triangle mesh query (distance to a triangle = min over its plane/edges/vertices).
    const Vec3 &a = s.vertices[size_t(s.triangles[t][0])], &b = s.vertices[size_t(s.triangles[t][1])],
               &c = s.vertices[size_t(s.triangles[t][2])];
    const Vec3 n = normalized(cross(b - a, c - a));
    const Vec3 q = p - n * dot(p - a, n);
    const auto inside = [&](const Vec3& x) {
      return dot(cross(b - a, x - a), n) >= 0 && dot(cross(c - b, x - b), n) >= 0 && dot(cross(a - c, x - c), n) >= 0;
    };
    double d;
    if (inside(q)) {
      d = std::abs(dot(p - a, n));
    } else {
      const auto seg = [&](const Vec3& u, const Vec3& v) {
        const double t0 = std::clamp(dot(p - u, v - u) / norm2(v - u), 0.0, 1.0);
        return norm(p - (u + (v - u) * t0));
      };
      d = std::min({seg(a, b), seg(b, c), seg(c, a)});
    }
    if (d < best) {
      best = d;
      if (label) *label = s.labels[t];
    }
  }
  return best;
}

/// The seed's trisected capped cylinder: radius 8, |z| <= 24, thirds labelled LV / RV / LV.
SurfaceMesh trisected_cylinder() {
  SurfaceMesh s = implicit_surface(box_grid({-12, -12, -28}, {12, 12, 28}, 0.5), [](const Vec3& p) {
    const double dr = std::sqrt(p.x * p.x + p.y * p.y) - 8, dz = std::abs(p.z) - 24;
    return std::max(dr, dz);
  });
  s.labels.resize(s.triangles.size());
  for (size_t t = 0; t < s.triangles.size(); ++t) {
    const double z = (s.vertices[size_t(s.triangles[t][0])].z + s.vertices[size_t(s.triangles[t][1])].z +
                      s.vertices[size_t(s.triangles[t][2])].z) /
                     3;
    s.labels[t] = std::abs(z) < 8 ? kRV : kLV;
  }
  s.normals = vertex_normals(s);
  return s;
}

OffsetParams weights_05_03(double band) {
  OffsetParams p;
  p.iso = 1.0;
  p.thickness_mm = {0, 1.0 / 0.5, 1.0 / 0.3, 2, 2, 2, 2};  // LV weight 0.5, RV weight 0.3
  p.band_mm = band;
  p.spacing_mm = 0.4;
  return p;
}

}  // namespace

TEST(Offset, BallMatchesBruteForceExactDistance) {
  SurfaceMesh s = implicit_surface(box_grid({-9, -9, -9}, {9, 9, 9}, 0.5), [](const Vec3& p) { return norm(p) - 6; });
  s.labels.assign(s.triangles.size(), kLV);
  OffsetParams p;
  p.thickness_mm[kLV] = 3;
  p.band_mm = 0;
  p.spacing_mm = 0.35;
  const DistanceVolume d = generalized_distance(s, LabelMap{}, p);
  std::mt19937 rng(3);
  int checked = 0;
  for (int it = 0; it < 3000 && checked < 300; ++it) {
    const auto& g = d.g.grid;
    const int64_t i = rng() % g.size[0], j = rng() % g.size[1], k = rng() % g.size[2];
    const Vec3 x = g.to_physical({double(i), double(j), double(k)});
    const double exact = brute_distance(s, x, nullptr);
    if (exact > 3.0) continue;  // the wall band
    const double sign = norm(x) < 6 ? -1 : 1;
    ASSERT_NEAR(d.g.at(i, j, k), sign * (1.0 / 3.0) * exact, 1e-3) << "at " << x.x << " " << x.y << " " << x.z;
    ++checked;
  }
  EXPECT_GE(checked, 300);
}

TEST(Offset, AFloatExactDistanceVolumeSurvivesItsNiftiFileExactly) {
  // A restart at the mesh stage (--from mesh) reads distance.nii.gz back: its header holds the
  // origin and spacing as float32, so the pipeline makes the grid float-exact first, or the
  // restarted mesh warps differently (real CT: 138 wall vertices moved by up to 1.2 mm).
  const Vec3 c{0.1234567, -3.3333333, 7.7777777};
  SurfaceMesh s = implicit_surface(box_grid(c - Vec3{9, 9, 9}, c + Vec3{9, 9, 9}, 0.5),
                                   [&](const Vec3& p) { return norm(p - c) - 6; });
  s.labels.assign(s.triangles.size(), kLV);
  OffsetParams p;
  p.thickness_mm[kLV] = 3;
  p.band_mm = 0;
  p.spacing_mm = 0.35;  // not a float32 value
  DistanceVolume d = generalized_distance(s, LabelMap{}, p);
  float_exact_grid(d);
  TempDir dir;
  write_volume(d.g, dir / "distance.nii.gz");
  const Volume back = read_volume(dir / "distance.nii.gz");
  EXPECT_EQ(back.grid.size, d.g.grid.size);
  for (int a = 0; a < 3; ++a) {
    EXPECT_EQ(back.grid.origin[a], d.g.grid.origin[a]) << "origin " << a;
    EXPECT_EQ(back.grid.spacing[a], d.g.grid.spacing[a]) << "spacing " << a;
    for (int b = 0; b < 3; ++b) EXPECT_EQ(back.grid.direction(a, b), d.g.grid.direction(a, b));
  }
  EXPECT_TRUE(back.data == d.g.data);
}

TEST(Offset, TrisectedCylinderBruteForceAndThickness) {
  const SurfaceMesh s = trisected_cylinder();
  {
    const DistanceVolume d = generalized_distance(s, LabelMap{}, weights_05_03(0));
    std::mt19937 rng(5);
    int checked = 0;
    for (int it = 0; it < 20000 && checked < 300; ++it) {
      const auto& g = d.g.grid;
      const int64_t i = rng() % g.size[0], j = rng() % g.size[1], k = rng() % g.size[2];
      const Vec3 x = g.to_physical({double(i), double(j), double(k)});
      int32_t label = 0;
      const double exact = brute_distance(s, x, &label);
      if (exact > 3.3 || exact < 0.3) continue;  // near the wall the analytic and sampled sides differ
      const bool in = std::sqrt(x.x * x.x + x.y * x.y) < 8 && std::abs(x.z) < 24;
      // Away from the interface planes the nearest label is unambiguous.
      if (std::abs(std::abs(x.z) - 8) < 4) continue;
      const double w = label == kRV ? 0.3 : 0.5;
      if (w * exact > 1.5) continue;  // exact where |g| <= 1.5 iso: the part that shapes the wall
      ASSERT_NEAR(d.g.at(i, j, k), (in ? -1 : 1) * w * exact, 1e-3) << "at " << x.x << " " << x.y << " " << x.z;
      ++checked;
    }
    EXPECT_GE(checked, 300);
  }
  const OffsetParams p = weights_05_03(4.0);
  const DistanceVolume d = generalized_distance(s, LabelMap{}, p);
  const auto th = wall_thickness(s, d, p);
  const double h = d.g.grid.spacing.x;
  EXPECT_GT(th[kLV].samples, 100);
  EXPECT_GT(th[kRV].samples, 50);
  EXPECT_NEAR(th[kLV].mean, 2.0, h);
  EXPECT_NEAR(th[kRV].mean, 1.0 / 0.3, h);
}

// The bands' geodesic distances: on the trisected cylinder's side the distance to the interface
// circles |z| = 8 is ||z| - 8| exactly; CGAL's heat method (intrinsic Delaunay) on the same mesh
// is the library reference (too slow for the wall itself: ~9 s on the seed phantom's 380 K
// vertices, bench/bench_geodesic).
TEST(Offset, BandGeodesicsMatchTheCylinderAndCgalsHeatMethod) {
  const SurfaceMesh s = trisected_cylinder();
  const std::vector<double> d = interface_geodesic_distance(s, 1e9);
  using K = CGAL::Exact_predicates_inexact_constructions_kernel;
  using Mesh = CGAL::Surface_mesh<K::Point_3>;
  std::vector<K::Point_3> pts;
  for (const auto& v : s.vertices) pts.emplace_back(v.x, v.y, v.z);
  std::vector<std::vector<size_t>> polys;
  for (const auto& t : s.triangles) polys.push_back({size_t(t[0]), size_t(t[1]), size_t(t[2])});
  namespace PMP = CGAL::Polygon_mesh_processing;
  ASSERT_TRUE(PMP::orient_polygon_soup(pts, polys));
  Mesh m;
  PMP::polygon_soup_to_polygon_mesh(pts, polys, m);
  ASSERT_EQ(m.number_of_vertices(), s.vertices.size());  // a clean closed surface: no vertex split
  auto heat = m.add_property_map<Mesh::Vertex_index, double>("v:heat", 0).first;
  CGAL::Heat_method_3::Surface_mesh_geodesic_distances_3<Mesh, CGAL::Heat_method_3::Intrinsic_Delaunay> hm(m);
  int sources = 0;
  for (const auto v : m.vertices())
    if (d[v.idx()] == 0) {
      hm.add_source(v);
      ++sources;
    }
  ASSERT_GT(sources, 100);

  hm.estimate_geodesic_distances(heat);
  double worst_exact = 0, worst_heat = 0, sum_exact = 0, sum_heat = 0, heat_exact = 0, signed_exact = 0;
  int n = 0;
  for (size_t v = 0; v < s.vertices.size(); ++v) {
    const Vec3& x = s.vertices[v];
    const double r = std::sqrt(x.x * x.x + x.y * x.y), z = std::abs(x.z);
    if (std::abs(r - 8) > 0.3 || z > 20 || std::abs(z - 8) < 1)
      continue;  // the side, off the caps and the interface rows
    const double exact = std::abs(z - 8);
    worst_exact = std::max(worst_exact, std::abs(d[v] - exact));
    worst_heat = std::max(worst_heat, std::abs(d[v] - get(heat, Mesh::Vertex_index(static_cast<uint32_t>(v)))));
    sum_exact += std::abs(d[v] - exact);
    heat_exact += std::abs(get(heat, Mesh::Vertex_index(static_cast<uint32_t>(v))) - exact);
    signed_exact += d[v] - exact;
    sum_heat += std::abs(d[v] - get(heat, Mesh::Vertex_index(static_cast<uint32_t>(v))));
    ++n;
  }
  ASSERT_GT(n, 1000);
  std::printf(
      "band geodesics on %d side vertices: vs exact mean |e| %.3f (mean e %.3f) worst %.3f mm; vs CGAL heat method "
      "mean %.3f worst %.3f mm; "
      "heat method vs exact mean %.3f mm\n",
      n, sum_exact / n, signed_exact / n, worst_exact, sum_heat / n, worst_heat, heat_exact / n);
  // A plane front on a developable surface: the fast-marching update is exact; the heat method
  // (a smoothed distance) is within a few tenths of a millimetre.
  EXPECT_LT(worst_exact, 0.01);
  EXPECT_LT(sum_heat / n, 0.2);
  EXPECT_LT(heat_exact / n, 0.2);
  // Truncation: nothing is reported beyond the reach.
  const std::vector<double> near = interface_geodesic_distance(s, 3.0);
  for (size_t v = 0; v < near.size(); ++v) {
    if (std::isfinite(near[v])) EXPECT_LE(near[v], 3.0);
    if (d[v] < 2.5) EXPECT_NEAR(near[v], d[v], 1e-9);
  }
}

TEST(Offset, BandsMakeGContinuousAcrossInterfaces) {
  const SurfaceMesh s = trisected_cylinder();
  const auto max_jump = [&](double band) {
    const DistanceVolume d = generalized_distance(s, LabelMap{}, weights_05_03(band));
    const auto& g = d.g.grid;
    double jump = 0;
    for (int64_t k = 0; k + 1 < g.size[2]; ++k)
      for (int64_t j = 0; j < g.size[1]; ++j)
        for (int64_t i = 0; i < g.size[0]; ++i) {
          const float a = d.g.at(i, j, k), b = d.g.at(i, j, k + 1);
          if (a > 0 && a < 1.0 && b > 0 && b < 1.0 && std::abs(a - b) > jump) {
            jump = std::abs(a - b);
            if (std::getenv("DEBUG_JUMP")) {
              const Vec3 x = g.to_physical({double(i), double(j), double(k)});
              std::printf("jump %.3f at %.2f %.2f %.2f (g %.3f %.3f)\n", jump, x.x, x.y, x.z, a, b);
            }
          }
        }
    return jump;
  };
  const double h = 0.4;
  const double off = max_jump(0), on = max_jump(4.0);
  std::printf("largest jump between z-neighbours in the wall: bands off %.3f, bands on %.3f\n", off, on);
  // Lipschitz bound with bands: |grad g| <= w_max + d |grad w| <= 0.5 + 3.34 * (0.1 / 4) per mm.
  EXPECT_LE(on, (0.5 + 3.34 * 0.1 / 4.0) * h * 1.05);
  // Without bands the weight steps from 0.5 to 0.3 at the interface: g jumps by ~0.2 d (Figure 6).
  EXPECT_GT(off, 1.5 * on);
}

TEST(Offset, OuterWallIsClosedAndEnclosesTheBall) {
  SurfaceMesh s = implicit_surface(box_grid({-9, -9, -9}, {9, 9, 9}, 0.5), [](const Vec3& p) { return norm(p) - 6; });
  s.labels.assign(s.triangles.size(), kLA);
  OffsetParams p;
  p.band_mm = 0;
  p.spacing_mm = 0.3;
  const DistanceVolume d = generalized_distance(s, LabelMap{}, p);
  const SurfaceMesh o = outer_wall(d);
  EXPECT_TRUE(check_surface(o).watertight());
  const double r = 6 + p.thickness_mm[kLA];
  EXPECT_NEAR(enclosed_volume(o), 4.0 / 3.0 * M_PI * r * r * r, 0.02 * 4.0 / 3.0 * M_PI * r * r * r);
}

TEST(Offset, BadInput) {
  const SurfaceMesh s = trisected_cylinder();
  OffsetParams p = weights_05_03(0);
  p.thickness_mm[kRV] = 0;
  EXPECT_THROW(generalized_distance(s, LabelMap{}, p), InvalidParameter);
  p = weights_05_03(0);
  p.iso = 0;
  EXPECT_THROW(generalized_distance(s, LabelMap{}, p), InvalidParameter);
  p = weights_05_03(30.0);  // the middle third is 16 mm long: a 30 mm band covers it all
  EXPECT_THROW(generalized_distance(s, LabelMap{}, p), InvalidParameter);
  p = weights_05_03(0);
  p.spacing_mm = 0.001;
  EXPECT_THROW(generalized_distance(s, LabelMap{}, p), ResourceError);
  EXPECT_THROW(offset_preset("thick"), InvalidParameter);
  EXPECT_NEAR(offset_preset("seed").thickness_mm[kLV], 0.74 / 0.5, 1e-12);
}

#include "heartmesh/phantom.h"
#include "heartmesh/pipeline.h"

namespace {

/// Runs the pipeline to the offset stage and checks thickness per compartment (within 10 % of the
/// request) and that every compartment voxel lies inside the outer wall.
/// Gmsh's own check (gmsh FILE -check) finds no error or warning (duplicate nodes or elements,
/// isolated nodes) in the meshes of a run.
void check_with_gmsh(const std::filesystem::path& dir, const std::string& what,
                     const std::vector<const char*>& meshes = {"wall.msh", "blood.msh", "ventricles.msh"}) {
  for (const char* mesh : meshes) {
    auto c = read_back("check", dir / mesh);
    std::printf("%s %s: gmsh -check: %s errors, %s warnings\n", what.c_str(), mesh, c["errors"].c_str(),
                c["warnings"].c_str());
    EXPECT_EQ(c["exit"], "0") << mesh << c["output"];
    EXPECT_EQ(c["errors"], "0") << mesh << ": " << c["first"];
    EXPECT_EQ(c["warnings"], "0") << mesh << ": " << c["first"];
  }
}

/// The four valve planes are found, each a disc in its adult range (valves.h).
void expect_valves_in_adult_range(const nlohmann::json& summary, const std::string& what) {
  for (const char* name : {"mitral", "tricuspid", "aortic", "pulmonary"}) {
    const auto& v = summary["valves"][name];
    ASSERT_TRUE(v.contains("equivalent_diameter_mm")) << what << ": no " << name << " plane";
    std::printf("%s %s valve: %.1f mm across (adult %s)\n", what.c_str(), name,
                v["equivalent_diameter_mm"].get<double>(), v["adult_range_mm"].dump().c_str());
    EXPECT_TRUE(v["in_adult_range"].get<bool>()) << what << " " << name;
  }
}

/// `meshes`: run to the meshes and check them (a scan of a heart: its valve planes lie in the
/// adult ranges; the phantom's valves are narrower tunnels).
void check_wall(const Volume& ct, const std::string& what, bool meshes = false) {
  TempDir dir;
  Recipe recipe;
  recipe.output.formats = OutputParams::parse("msh");  // Gmsh's check reads the .msh files
  const auto res = run_pipeline(ct, recipe, dir.path, meshes ? "fibres" : "offset");
  if (meshes) check_with_gmsh(dir.path, what);
  if (meshes) expect_valves_in_adult_range(res.summary, what);
  if (meshes)  // issue 6: the wall and blood meshes of real anatomy pass the analytic shapes' checks
    for (const char* mesh : {"wall", "blood"}) {
      const auto& q = res.summary["mesh"][mesh];
      std::printf(
          "%s %s mesh: %lld tets, dihedral [%.2f, %.2f], per-label volume within %.2f %% of the field, %lld "
          "non-manifold edges\n",
          what.c_str(), mesh, (long long)q["tetrahedra"].get<int64_t>(), q["min_dihedral_deg"].get<double>(),
          q["max_dihedral_deg"].get<double>(), 100 * q["max_label_volume_deviation"].get<double>(),
          (long long)q["boundary_nonmanifold_edges"].get<int64_t>());
      EXPECT_GE(q["min_dihedral_deg"].get<double>(), 10.7) << mesh;
      EXPECT_LE(q["max_dihedral_deg"].get<double>(), 164.8) << mesh;
      EXPECT_EQ(q["inverted"].get<int64_t>(), 0) << mesh;
      EXPECT_EQ(q["degenerate"].get<int64_t>(), 0) << mesh;
      EXPECT_TRUE(q["boundary_closed_manifold"].get<bool>()) << mesh;
      EXPECT_EQ(q["boundary_nonmanifold_edges"].get<int64_t>(), 0) << mesh;
      EXPECT_LE(q["max_label_volume_deviation"].get<double>(), 0.02) << mesh;
      EXPECT_FALSE(q["volume_ml_per_label"].contains("background")) << mesh;
    }
  std::printf("%s\n", what.c_str());
  const auto& th = res.summary["offset"]["thickness"];
  for (const auto& [name, t] : th.items()) {
    std::printf("%s: requested %.2f mm, measured %.2f mm (5-95 %%: %.2f-%.2f, %lld samples)\n", name.c_str(),
                t["requested_mm"].get<double>(), t["mean_mm"].get<double>(), t["p5_mm"].get<double>(),
                t["p95_mm"].get<double>(), (long long)t["samples"].get<int64_t>());
    EXPECT_GT(t["samples"].get<int64_t>(), 500) << name;
    EXPECT_NEAR(t["mean_mm"].get<double>(), t["requested_mm"].get<double>(), 0.1 * t["requested_mm"].get<double>())
        << name;
  }
  // Every compartment voxel lies inside the outer wall: g < iso there.
  const LabelMap labels = read_label_map(dir / "labels.nii.gz");
  const Volume g = read_volume(dir / "distance.nii.gz");
  int64_t blood = 0, outside = 0;
  for (int64_t k = 0; k < labels.grid.size[2]; ++k)
    for (int64_t j = 0; j < labels.grid.size[1]; ++j)
      for (int64_t i = 0; i < labels.grid.size[0]; ++i) {
        if (!is_compartment(labels.at(i, j, k))) continue;
        ++blood;
        const Vec3 q = g.grid.to_index(labels.grid.to_physical({double(i), double(j), double(k)}));
        const int64_t a = std::lround(q.x), b = std::lround(q.y), c = std::lround(q.z);
        if (a < 0 || b < 0 || c < 0 || a >= g.grid.size[0] || b >= g.grid.size[1] || c >= g.grid.size[2] ||
            g.at(a, b, c) >= 1.0)
          ++outside;
      }
  EXPECT_GT(blood, 10000);
  EXPECT_EQ(outside, 0);
}

}  // namespace

// The phantom's wall to the offset: its meshes are checked by Gmsh in the end-to-end tests (the
// same phantom), and at the default lattice on the two anatomies below.
TEST(OffsetPhantom, MeasuredThicknessWithinTenPercentAndTheWallEnclosesTheBlood) {
  PhantomParams pp;
  pp.size = phantom_size("small");
  check_wall(make_phantom(pp).ct, "phantom 1.4 mm");
}

TEST(OffsetMmwhs, MeasuredThicknessWithinTenPercentTheWallEnclosesTheBloodAndItsMeshesPassTheChecks) {
  HEARTMESH_REQUIRE_DATA(path, "mmwhs-labels/mmwhs.nii.gz");
  check_wall(ct_from_labels(read_label_map(path), mmwhs_ct_params()), "mmwhs-labels CT", true);
}

// The real CT's meshes: Gmsh's check passes (no coincident nodes where the shapes pinch), and
// the ventricles' fibres hold the rule's angles on their surfaces.
TEST(MeshRealCt, GmshFindsNoErrorAndTheFibresHoldTheRulesAngles) {
  HEARTMESH_REQUIRE_DATA(path, "cta-chest/ct.nii.gz");
  TempDir dir;
  Recipe recipe;
  recipe.output.formats = OutputParams::parse("msh");
  const auto res = run_pipeline(read_volume(path), recipe, dir.path, "fibres");
  // The ventricles' mesh is a part of the wall's, on the same nodes: the wall's check covers it
  // here (the MM-WHS CT's test checks all three).
  check_with_gmsh(dir.path, "real CT", {"wall.msh", "blood.msh"});
  expect_valves_in_adult_range(res.summary, "real CT");
  const auto& f = res.summary["fibres"];
  ASSERT_TRUE(f["made"].get<bool>()) << f.dump();
  for (const char* surface : {"lv_endocardium", "rv_endocardium", "epicardium"}) {
    const double want = std::string(surface) == "epicardium" ? -50 : 40;
    EXPECT_NEAR(f["helix_deg"][surface]["median"].get<double>(), want, 3.0) << surface;
  }
  for (const char* annulus : {"mitral_annulus", "tricuspid_annulus", "aortic_annulus", "pulmonary_annulus"})
    EXPECT_GT(f["surfaces"][annulus]["faces"].get<int64_t>(), 100) << annulus;
  // The blood mesh's caps: at least the four pulmonary veins' mouths on the LA (at least 10 mm
  // across) and the two venae cavae on the RA (at least 12 mm); none on a ventricle.
  int veins = 0, cavae = 0;
  for (const auto& c : res.summary["caps"]["caps"]) {
    const std::string where = c["compartment"].get<std::string>();
    const double d = c["equivalent_diameter_mm"].get<double>();
    EXPECT_TRUE(where != "LV" && where != "RV") << c.dump();
    veins += where == "LA" && d >= 10;
    cavae += where == "RA" && d >= 12;
  }
  std::printf("real CT caps: %s; LA caps of 10 mm or more: %d, RA caps of 12 mm or more: %d\n",
              res.summary["caps"]["count"].dump().c_str(), veins, cavae);
  EXPECT_GE(veins, 4);
  EXPECT_GE(cavae, 2);
}
