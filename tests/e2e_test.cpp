// End to end: the real CLI on a small phantom; every output checked by a real reader.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include "heartmesh/mesh_io.h"
#include "heartmesh/phantom.h"
#include "heartmesh/report.h"
#include "helpers.h"

#include <nlohmann/json.hpp>

using namespace heartmesh;
using namespace heartmesh::test;

namespace {

std::string slurp(const std::filesystem::path& p) {
  std::ifstream is(p);
  return std::string((std::istreambuf_iterator<char>(is)), {});
}

}  // namespace

/// One run of the CLI shared by every EndToEnd test, made by the CTest fixture EndToEndSetup
/// (tests/e2e_setup.sh) in HEARTMESH_E2E_DIR before any of them starts.
class EndToEnd : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new std::filesystem::path(HEARTMESH_E2E_DIR);
    std::istringstream is(slurp(*dir_ / "result"));
    int code = -1;
    is >> code;
    result_ = new CliResult{code, is.str()};
  }
  static void TearDownTestSuite() {
    delete result_;
    delete dir_;
  }
  void SetUp() override {
    if (result_->exit_code == -1)
      GTEST_FAIL() << "no run in " << *dir_ << ": run the tests through ctest (fixture EndToEndSetup)";
  }
  static std::filesystem::path out(const std::string& f) { return *dir_ / ("out/" + f); }
  static std::filesystem::path* dir_;
  static CliResult* result_;
};
std::filesystem::path* EndToEnd::dir_ = nullptr;
CliResult* EndToEnd::result_ = nullptr;

TEST_F(EndToEnd, RunSucceedsAndWritesEveryFile) {
  ASSERT_EQ(result_->exit_code, 0) << result_->output;
  for (const char* f : {"labels.nii.gz",      "labels.json",
                        "inner_wall.ply",     "compartments.vtp",
                        "outer_wall.vtp",     "distance.nii.gz",
                        "distance.nrrd",      "distance.rawiv",
                        "wall.vtu",           "wall.msh",
                        "wall.mesh",          "wall.elem",
                        "wall.pts",           "blood.vtu",
                        "blood.msh",          "heart.vtu",
                        "heart.msh",          "heart.mesh",
                        "heart.elem",         "heart.pts",
                        "recipe.json",        "summary.json",
                        "report.html",        "initial_surface.ply",
                        "curated.vtp",        "discarded.ply",
                        "cut_vessels.ply",    "valves.vtp",
                        "ventricles.vtu",     "ventricles.msh",
                        "ventricles.pts",     "ventricles.elem",
                        "ventricles.lon",     "ventricles_lv_endocardium.surf",
                        "ventricles_base.vtx"})
    EXPECT_TRUE(std::filesystem::exists(out(f))) << f;
}

TEST_F(EndToEnd, RealReadersAcceptTheOutputs) {
  ASSERT_EQ(result_->exit_code, 0) << result_->output;
  auto lab = read_back("nii", out("labels.nii.gz"));
  EXPECT_EQ(lab["dims"], "160,160,131") << lab["output"];
  EXPECT_EQ(lab["max"], "6");
  auto vtu = read_back("vtu", out("wall.vtu"));
  EXPECT_EQ(vtu["label_array"], "1") << vtu["output"];
  EXPECT_EQ(vtu["labels"], "1,2,3,4,5,6");
  auto msh = read_back("msh", out("wall.msh"));
  EXPECT_NE(msh["groups"].find("3:2:LV"), std::string::npos) << msh["output"];
  EXPECT_NE(msh["groups"].find("epicardium"), std::string::npos);
  auto vtp = read_back("vtp", out("compartments.vtp"));
  EXPECT_EQ(vtp["label_array"], "1") << vtp["output"];
  auto ply = read_back("ply", out("outer_wall.ply"));
  EXPECT_GT(std::stoi(ply["cells"].empty() ? "0" : ply["cells"]), 1000) << ply["output"];
  auto dist = read_back("nii", out("distance.nii.gz"));
  EXPECT_FALSE(dist["dims"].empty()) << dist["output"];
  // The valve planes: VTK reads their triangles with the valves' tags (31 mitral ... 34 pulmonary).
  auto blood = read_back("msh", out("blood.msh"));
  for (const char* g : {"2:131:mitral", "2:132:tricuspid", "2:133:aortic", "2:134:pulmonary"})
    EXPECT_NE(blood["groups"].find(g), std::string::npos) << g << " in " << blood["groups"];
  auto valves = read_back("vtp", out("valves.vtp"));
  EXPECT_GT(std::stoi(valves["cells"].empty() ? "0" : valves["cells"]), 100) << valves["output"];
  EXPECT_NE(valves["labels"].find("31"), std::string::npos) << valves["output"];
}

// The smoothed surfaces (--surfaces): each compartment, the blood pool and the outer wall closed,
// free of self-intersections (CGAL's checks in the summary) and within half a voxel of the
// smoothed isosurface with its volume, in a fraction of its triangles; VTK finds no open edge and
// the same volume in the .vtp, .stl and .ply, meshio the same triangles in the .stl.
TEST_F(EndToEnd, SmoothSurfacesAreClosedWithinHalfAVoxelAndReadBack) {
  ASSERT_EQ(result_->exit_code, 0) << result_->output;
  // On a copy of the run, from the surfaces stage on (the fixture's recipe has them off, so the
  // other tests' reruns do not make them).
  TempDir dir;
  std::filesystem::copy(out(""), dir / "out", std::filesystem::copy_options::recursive);
  const auto run = run_cli("-q run " + (*dir_ / "ct.nii.gz").string() + " -o " + (dir / "out").string() +
                           " --from surfaces --surfaces --formats all");
  ASSERT_EQ(run.exit_code, 0) << run.output;
  const auto copy = [&](const std::string& f) { return dir / "out" / f; };
  nlohmann::json s;
  std::ifstream(copy("summary.json")) >> s;
  const auto& j = s["surfaces"];
  for (const char* name : {"LV", "RV", "LA", "RA", "AO", "PA", "blood", "outer_wall"}) {
    ASSERT_TRUE(j.contains(name)) << name;
    const auto& e = j[name];
    EXPECT_TRUE(e["within"].get<bool>()) << name << " " << e.dump();
    EXPECT_TRUE(e["closed"].get<bool>()) << name;
    EXPECT_FALSE(e["self_intersecting"].get<bool>()) << name;
    EXPECT_LE(e["hausdorff_mm"].get<double>(), e["bound_mm"].get<double>()) << name;
    EXPECT_LT(e["triangles"].get<double>(), 0.5 * e["reference_triangles"].get<double>()) << name;
    const double v = 1000 * e["volume_ml"].get<double>();
    for (const char* ext : {".vtp", ".stl", ".ply"}) {
      auto r = read_back("surface", copy(std::string("surfaces/") + name + ext));
      EXPECT_EQ(r["open_edges"], "0") << name << ext << r["output"];
      EXPECT_EQ(r["triangles"], std::to_string(e["triangles"].get<int64_t>())) << name << ext;
      EXPECT_NEAR(std::stod(r["volume_mm3"].empty() ? "0" : r["volume_mm3"]), v, 0.01 * v) << name << ext;
      if (std::string(ext) == ".stl") EXPECT_EQ(r["meshio_triangles"], r["triangles"]) << name << ext;
    }
  }
  EXPECT_LT(j["LV"]["volume_ml"].get<double>(), j["blood"]["volume_ml"].get<double>());
  EXPECT_LT(j["blood"]["volume_ml"].get<double>(), j["outer_wall"]["volume_ml"].get<double>());
  auto all = read_back("surface", copy("surfaces/compartments.vtp"));
  EXPECT_EQ(all["labels"], "1,2,3,4,5,6") << all["output"];
}

// The wall as 10-node tetrahedra and as hexahedra (--order 2 --hex), from the mesh stage on a copy
// of the run at a 4 mm lattice: Gmsh reads both .msh files with every Jacobian positive at its
// Gauss points and nodes, VTK the .vtu cell types, meshio the same first element from the .vtu and
// the .msh in any order (whose 10-node tetrahedra order their last two mid-edge nodes the other way);
// the summary has the curved edges and the hexahedra's scaled Jacobians.
TEST_F(EndToEnd, TheWallAsQuadraticTetrahedraAndHexahedraIsReadByGmshVtkAndMeshio) {
  ASSERT_EQ(result_->exit_code, 0) << result_->output;
  TempDir dir;
  std::filesystem::copy(out(""), dir / "out", std::filesystem::copy_options::recursive);
  const auto r = run_cli("-q run " + (*dir_ / "ct.nii.gz").string() + " -o " + (dir / "out").string() +
                         " --from mesh --lattice 4 --order 2 --hex --formats vtu,msh");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  nlohmann::json s;
  std::ifstream(dir / "out/summary.json") >> s;
  const auto& q = s["mesh"]["wall_order2"];
  const auto& h = s["mesh"]["wall_hex"];
  ASSERT_TRUE(q.is_object() && h.is_object()) << s["mesh"].dump();
  EXPECT_GT(q["curved_edges"].get<int64_t>(), 1000);
  // At a 4 mm lattice an element spans the whole wall, and curving both its sides often folds it.
  EXPECT_LT(q["straightened_tetrahedra"].get<double>(), 0.2 * q["tetrahedra"].get<double>());
  EXPECT_GT(q["jacobian_ratio"]["min"].get<double>(), 0);
  EXPECT_EQ(h["hexahedra"].get<int64_t>(), 4 * s["mesh"]["wall"]["tetrahedra"].get<int64_t>());
  EXPECT_GT(h["scaled_jacobian"]["min"].get<double>(), 0);
  for (const char* stem : {"wall_order2", "wall_hex"}) {
    const bool hex = std::string(stem) == "wall_hex";
    const auto n = (hex ? h["hexahedra"] : q["tetrahedra"]).get<int64_t>();
    auto v = read_back("cells", dir / "out" / (std::string(stem) + ".vtu"));
    EXPECT_EQ(v["vtk_types"], std::string(hex ? "12:" : "24:") + std::to_string(n)) << v["output"];
    auto g = read_back("cells", dir / "out" / (std::string(stem) + ".msh"));
    EXPECT_NE(g["gmsh_types"].find(std::string(hex ? "5:" : "11:") + std::to_string(n)), std::string::npos)
        << g["output"];
    EXPECT_GT(std::stod(g["gmsh_min_det"].empty() ? "-1" : g["gmsh_min_det"]), 0) << stem;
    ASSERT_FALSE(g["meshio_order_digest"].empty()) << g["output"];
    EXPECT_EQ(v["meshio_order_digest"], g["meshio_order_digest"]) << stem;
    EXPECT_EQ(v["meshio_conn_sum"], g["meshio_conn_sum"]) << stem;
  }
  // The wall's volume as VTK sums it over the hexahedra is the tetrahedra's.
  auto hv = read_back("cells", dir / "out/wall_hex.vtu");
  EXPECT_NEAR(std::stod(hv["vtk_volume"]) / 1000, s["mesh"]["wall"]["volume_ml"].get<double>(),
              1e-3 * s["mesh"]["wall"]["volume_ml"].get<double>());
}

// The ventricles' model: rule-based fibres at the rule's angles on the endocardia and the
// epicardium (the summary's check, medians of the surface tetrahedra), unit and orthogonal as
// VTK reads them; the coordinates in their ranges; meshio and Gmsh read the meshes with the
// surfaces' groups; the openCARP files hold one fibre line per element and valid surfaces.
TEST_F(EndToEnd, TheVentriclesCarryRuleBasedFibresAndCoordinates) {
  ASSERT_EQ(result_->exit_code, 0) << result_->output;
  nlohmann::json s;
  std::ifstream(out("summary.json")) >> s;
  const auto& f = s["fibres"];
  ASSERT_TRUE(f["made"].get<bool>()) << f.dump();
  for (const char* surface : {"lv_endocardium", "rv_endocardium", "epicardium"}) {
    const double want = std::string(surface) == "epicardium" ? -50 : 40;
    EXPECT_NEAR(f["helix_deg"][surface]["median"].get<double>(), want, 3.0) << surface;
  }
  EXPECT_LT(f["dropped_ml"].get<double>(), 0.01 * f["wall_volume_ml"]["LV"].get<double>());
  auto fields = read_back("fields", out("ventricles.vtu"));
  EXPECT_EQ(fields["cell_arrays"], "label:1,fiber:3,sheet:3") << fields["output"];
  EXPECT_NE(fields["point_arrays"].find("transmural:1,apicobasal:1,rotational:1,ventricle:1"), std::string::npos);
  EXPECT_LT(std::stod(fields["fiber_unit_error"]), 1e-6);
  EXPECT_LT(std::stod(fields["sheet_unit_error"]), 1e-6);
  EXPECT_LT(std::stod(fields["fiber_sheet_dot"]), 1e-6);
  EXPECT_EQ(fields["transmural_range"], "0,1");
  EXPECT_EQ(fields["apicobasal_range"], "0,1");
  EXPECT_EQ(fields["ventricle_range"], "-1,1");
  auto mio = read_back("meshio", out("ventricles.vtu"));
  EXPECT_EQ(mio["cell_data"], "fiber,label,sheet") << mio["output"];
  EXPECT_NE(mio["point_data"].find("transmural"), std::string::npos);
  const std::string tets = fields["cells"];
  EXPECT_EQ(mio["cells"], "tetra:" + tets);
  auto mio_msh = read_back("meshio", out("ventricles.msh"));
  EXPECT_NE(mio_msh["cells"].find("tetra"), std::string::npos) << mio_msh["output"];
  auto msh = read_back("msh", out("ventricles.msh"));
  for (const char* g :
       {"endocardium_LV", "endocardium_RV", "epicardium", "2:141:mitral_annulus", "2:142:tricuspid_annulus",
        "2:143:aortic_annulus", "2:144:pulmonary_annulus", "3:2:LV", "3:3:RV"})
    EXPECT_NE(msh["groups"].find(g), std::string::npos) << g << " in " << msh["groups"];
  EXPECT_EQ(msh["tets"], tets);
  // openCARP: .lon has "2" and then one fibre and sheet per element of .elem.
  std::ifstream lon(out("ventricles.lon")), elem(out("ventricles.elem")), pts(out("ventricles.pts"));
  int dirs = 0;
  size_t n_elem = 0, n_pts = 0, lines = 0;
  lon >> dirs;
  elem >> n_elem;
  pts >> n_pts;
  EXPECT_EQ(dirs, 2);
  EXPECT_EQ(std::to_string(n_elem), tets);
  double worst = 0;
  for (std::array<double, 6> x{}; lon >> x[0] >> x[1] >> x[2] >> x[3] >> x[4] >> x[5]; ++lines) {
    worst = std::max(worst, std::abs(std::hypot(x[0], x[1], x[2]) - 1));
    worst = std::max(worst, std::abs(x[0] * x[3] + x[1] * x[4] + x[2] * x[5]));
  }
  EXPECT_EQ(lines, n_elem);
  EXPECT_LT(worst, 1e-5);
  // Each surface: .surf's triangles use vertices of .pts, and .vtx lists exactly them.
  for (const char* surface : {"lv_endocardium", "rv_endocardium", "epicardium", "mitral_annulus", "tricuspid_annulus",
                              "aortic_annulus", "pulmonary_annulus"}) {
    EXPECT_GT(f["surfaces"][surface]["area_mm2"].get<double>(), 10.0) << surface;
    std::ifstream surf(out(std::string("ventricles_") + surface + ".surf"));
    std::ifstream vtx(out(std::string("ventricles_") + surface + ".vtx"));
    size_t n_tri = 0, n_vtx = 0;
    std::string tr, intra;
    surf >> n_tri;
    vtx >> n_vtx >> intra;
    EXPECT_GT(n_tri, 100u) << surface;
    EXPECT_EQ(intra, "intra") << surface;
    std::set<size_t> used, listed;
    for (size_t i = 0, a, b, c; i < n_tri && surf >> tr >> a >> b >> c; ++i) {
      EXPECT_EQ(tr, "Tr");
      used.insert({a, b, c});
    }
    for (size_t i = 0, x; i < n_vtx && vtx >> x; ++i) listed.insert(x);
    EXPECT_EQ(used, listed) << surface;
    EXPECT_LT(*used.rbegin(), n_pts) << surface;
  }
}

// The tag table names every physical group of every .msh the run writes, with the same number
// and name, and every label of the .vtu files.
TEST_F(EndToEnd, TheTagTableNamesEveryGroupOfEveryMesh) {
  ASSERT_EQ(result_->exit_code, 0) << result_->output;
  nlohmann::json t;
  std::ifstream(out("tags.json")) >> t;
  std::set<std::string> known;
  for (const char* kind : {"volumes", "surfaces"})
    for (const auto& e : t[kind]) {
      const int dim = std::string(kind) == "volumes" ? 3 : 2;
      known.insert(std::to_string(dim) + ":" + std::to_string(e["gmsh_physical"].get<int>()) + ":" +
                   e["name"].get<std::string>());
      EXPECT_FALSE(e["meaning"].get<std::string>().empty());
    }
  for (const char* mesh : {"wall.msh", "blood.msh", "heart.msh", "ventricles.msh"}) {
    auto msh = read_back("msh", out(mesh));
    std::stringstream groups(msh["groups"]);
    size_t n = 0;
    for (std::string g; std::getline(groups, g, ',');) {
      EXPECT_TRUE(known.count(g)) << g << " of " << mesh << " is not in tags.json";
      ++n;
    }
    EXPECT_GT(n, 3u) << mesh;
  }
}

// Gmsh's own check passes on every mesh: no coincident nodes (pinches are removed, not split),
// no duplicate elements, no isolated nodes.
TEST_F(EndToEnd, GmshFindsNoErrorInAnyMesh) {
  ASSERT_EQ(result_->exit_code, 0) << result_->output;
  for (const char* mesh : {"wall.msh", "blood.msh", "heart.msh", "ventricles.msh"}) {
    auto c = read_back("check", out(mesh));
    EXPECT_EQ(c["exit"], "0") << mesh << c["output"];
    EXPECT_EQ(c["errors"], "0") << mesh << ": " << c["first"];
    EXPECT_EQ(c["warnings"], "0") << mesh << ": " << c["first"];
  }
}

// The ventricles' svMultiPhysics mesh-complete folder: VTK reads the volume and every face, the
// ids run from 1 and agree (a face's nodes are the volume's, its elements hold its triangles).
TEST_F(EndToEnd, TheMeshCompleteFolderHasConsistentGlobalIds) {
  ASSERT_EQ(result_->exit_code, 0) << result_->output;
  auto mc = read_back("meshcomplete", out("ventricles-mesh-complete"));
  EXPECT_EQ(mc["problems"], "") << mc["output"];
  EXPECT_EQ(mc["faces"], "9") << mc["output"];
  EXPECT_EQ(mc["open_edges"], "0") << mc["output"];
}

// The blood's mesh-complete folder for flow (--blood-mesh-complete): one face per compartment's
// wall and per cap, named by its anatomy, read back by VTK with consistent ids and a closed
// exterior (walls and caps together bound the blood).
TEST_F(EndToEnd, TheBloodMeshCompleteFolderHasAFacePerWallAndPerCap) {
  ASSERT_EQ(result_->exit_code, 0) << result_->output;
  auto mc = read_back("meshcomplete", out("blood-mesh-complete"));
  EXPECT_EQ(mc["problems"], "") << mc["output"];
  EXPECT_EQ(mc["open_edges"], "0") << mc["output"];
  nlohmann::json s;
  std::ifstream(out("summary.json")) >> s;
  const size_t caps = s["caps"]["caps"].size();
  ASSERT_GE(caps, 1u);
  EXPECT_EQ(mc["faces"], std::to_string(6 + caps)) << mc["output"];  // the six compartments' walls
  for (const char* wall : {"wall_LV", "wall_RV", "wall_LA", "wall_RA", "wall_AO", "wall_PA"})
    EXPECT_TRUE(std::filesystem::exists(out(std::string("blood-mesh-complete/mesh-surfaces/") + wall + ".vtp")))
        << wall;
  // Each cap's face is named by its tag's name and its anatomy; the phantom's aorta is cut at the
  // scan's top.
  size_t cap_files = 0;
  bool aorta = false;
  for (const auto& e : std::filesystem::directory_iterator(out("blood-mesh-complete/mesh-surfaces"))) {
    const std::string name = e.path().filename().string();
    cap_files += name.rfind("cap_", 0) == 0;
    aorta |= name.rfind("cap_", 0) == 0 && name.find("aorta_scan_border") != std::string::npos;
  }
  EXPECT_EQ(cap_files, caps);
  EXPECT_TRUE(aorta);
}

// The blood mesh's caps: the phantom's aorta is cut by the scan's top, so a cap of the aorta at
// the scan border is listed, tagged in blood.msh (a group of its own) and read by VTK from
// caps.vtp with its tag; no cap lies on a ventricle.
TEST_F(EndToEnd, TheCapsAreTaggedInTheBloodMesh) {
  ASSERT_EQ(result_->exit_code, 0) << result_->output;
  nlohmann::json s;
  std::ifstream(out("summary.json")) >> s;
  const auto& caps = s["caps"]["caps"];
  ASSERT_GT(caps.size(), 0u) << s["caps"].dump();
  bool aorta_at_border = false;
  auto blood = read_back("msh", out("blood.msh"));
  auto vtp = read_back("vtp", out("caps.vtp"));
  for (const auto& c : caps) {
    const std::string where = c["compartment"].get<std::string>();
    EXPECT_TRUE(where != "LV" && where != "RV") << c.dump();
    aorta_at_border |= where == "AO" && c["kind"] == "scan border" && c["equivalent_diameter_mm"].get<double>() > 15;
    const int tag = c["tag"].get<int>();
    EXPECT_NE(blood["groups"].find("2:" + std::to_string(100 + tag) + ":" + c["name"].get<std::string>()),
              std::string::npos)
        << c["name"] << " in " << blood["groups"];
    EXPECT_NE(("," + vtp["labels"] + ",").find("," + std::to_string(tag) + ","), std::string::npos) << vtp["labels"];
  }
  EXPECT_TRUE(aorta_at_border) << s["caps"].dump();
}

// The phantom's four valves are found in the blood mesh, each a disc of its valve's tunnel
// (src/phantom/phantom.cpp: cylinders of radius 10, 12, 10 and 9 mm join the chambers, narrower
// than adult mitral and tricuspid annuli) within 10 %; the adult ranges (valves.h) are asserted
// on the MM-WHS CT and the real CT (offset_test.cpp).
TEST_F(EndToEnd, TheFourValvePlanesAreFoundWithDiscsOfAnAnnulussSize) {
  ASSERT_EQ(result_->exit_code, 0) << result_->output;
  nlohmann::json s;
  std::ifstream(out("summary.json")) >> s;
  const std::map<std::string, double> tunnel_mm = {
      {"mitral", 20}, {"tricuspid", 24}, {"aortic", 20}, {"pulmonary", 18}};
  for (const auto& [name, want] : tunnel_mm) {
    const auto& v = s["valves"][name];
    ASSERT_GT(v["faces"].get<int64_t>(), 0) << name;
    const double d = v["equivalent_diameter_mm"].get<double>();
    std::printf("%s: %s, disc %.0f mm2, %.1f mm across\n", name, v["between"].get<std::string>().c_str(),
                v["disc_area_mm2"].get<double>(), d);
    EXPECT_NEAR(d, want, 0.1 * want) << name;
    EXPECT_LE(v["disc_area_mm2"].get<double>(), v["area_mm2"].get<double>() + 1e-6) << name;
  }
}

TEST_F(EndToEnd, WallAndBloodMeshesKeepTheAngleBoundsAndEveryTetIsLabelled) {
  ASSERT_EQ(result_->exit_code, 0) << result_->output;
  nlohmann::json s;
  std::ifstream(out("summary.json")) >> s;
  for (const char* mesh : {"wall", "blood"}) {
    const auto& q = s["mesh"][mesh];
    std::printf("%s: %lld tets, dihedral [%.2f, %.2f]\n", mesh, (long long)q["tetrahedra"].get<int64_t>(),
                q["min_dihedral_deg"].get<double>(), q["max_dihedral_deg"].get<double>());
    EXPECT_GE(q["min_dihedral_deg"].get<double>(), 10.7) << mesh;
    EXPECT_LE(q["max_dihedral_deg"].get<double>(), 164.8) << mesh;
    EXPECT_EQ(q["inverted"].get<int64_t>(), 0) << mesh;
    EXPECT_EQ(q["degenerate"].get<int64_t>(), 0) << mesh;
    EXPECT_EQ(q["boundary_open_edges"].get<int64_t>(), 0) << mesh;
    EXPECT_EQ(q["boundary_nonmanifold_edges"].get<int64_t>(), 0) << mesh;
    EXPECT_TRUE(q["boundary_closed_manifold"].get<bool>()) << mesh;
    // Per-label volumes: checked against the field (2 %) at the default 1 mm lattice in
    // OffsetPhantom/OffsetMmwhs; this 2 mm lattice is coarser than the 2 mm atrial walls.
    std::printf("%s: largest per-label volume deviation from the field %.2f %%\n", mesh,
                100 * q["max_label_volume_deviation"].get<double>());
    EXPECT_FALSE(q["volume_ml_per_label"].contains("background")) << mesh;
  }
}

TEST_F(EndToEnd, CombinedMeshIsConformingLabelledAndReadByGmshAndVtk) {
  ASSERT_EQ(result_->exit_code, 0) << result_->output;
  nlohmann::json s;
  std::ifstream(out("summary.json")) >> s;
  const auto& q = s["mesh"]["combined"];
  std::printf("combined: %lld tets, dihedral [%.2f, %.2f], %lld interface faces\n",
              (long long)q["tetrahedra"].get<int64_t>(), q["min_dihedral_deg"].get<double>(),
              q["max_dihedral_deg"].get<double>(), (long long)q["interface_faces"].get<int64_t>());
  EXPECT_GE(q["min_dihedral_deg"].get<double>(), 10.7);
  EXPECT_LE(q["max_dihedral_deg"].get<double>(), 164.8);
  EXPECT_EQ(q["inverted"].get<int64_t>() + q["degenerate"].get<int64_t>(), 0);
  EXPECT_TRUE(q["outer_boundary_closed_manifold"].get<bool>());
  EXPECT_GT(q["interface_faces"].get<int64_t>(), 1000);
  // Its blood and wall volumes are those of the separate meshes (same lattice and surfaces).
  double blood = 0, wall = 0;
  for (const auto& [l, v] : q["volume_ml_per_label"].items())
    (std::stoi(l) >= kBloodLabelOffset ? blood : wall) += v.get<double>();
  EXPECT_NEAR(blood, s["mesh"]["blood"]["volume_ml"].get<double>(), 0.01 * blood);
  EXPECT_NEAR(wall, s["mesh"]["wall"]["volume_ml"].get<double>(), 0.02 * wall);
  auto msh = read_back("msh", out("heart.msh"));
  EXPECT_EQ(msh["tets"], std::to_string(q["tetrahedra"].get<int64_t>())) << msh["output"];
  for (const char* g : {"3:2:LV", "3:22:blood_LV", "3:27:blood_PA", "epicardium", "endocardium_LV", "endocardium_PA"})
    EXPECT_NE(msh["groups"].find(g), std::string::npos) << g << " in " << msh["groups"];
  auto vtu = read_back("vtu", out("heart.vtu"));
  EXPECT_EQ(vtu["label_array"], "1") << vtu["output"];
  EXPECT_NE(vtu["labels"].find("21,22,23,24,25,26"), std::string::npos) << vtu["labels"];
}

TEST_F(EndToEnd, ReportReferencesEveryPicture) {
  ASSERT_EQ(result_->exit_code, 0) << result_->output;
  const std::string html = slurp(out("report.html"));
  for (const auto& id : report_pictures()) EXPECT_NE(html.find("id=\"" + id + "\""), std::string::npos) << id;
  // Nothing loaded from the network: no element takes its source from elsewhere, and the two
  // scripts, the 3-D view's data and its page (three.js inlined), are in the file.
  for (const char* ref : {"src=\"http", "href=\"http", "src='http", "href='http", "url(http", "<script src"})
    EXPECT_EQ(html.find(ref), std::string::npos) << ref;
  size_t scripts = 0;
  for (size_t p = 0; (p = html.find("<script", p)) != std::string::npos; ++p) ++scripts;
  EXPECT_EQ(scripts, 2u);
  EXPECT_NE(html.find("<script type=\"application/json\" id=\"hm-view-data\">"), std::string::npos);
  EXPECT_LT(std::filesystem::file_size(out("report.html")), 30u << 20);  // docs/report.md: under 30 MB
}

TEST_F(EndToEnd, ReplayingTheRecipeGivesIdenticalFilesAndFromOffsetRerunsOnlyLaterStages) {
  ASSERT_EQ(result_->exit_code, 0) << result_->output;
  const auto r = run_cli("run " + (*dir_ / "ct.nii.gz").string() + " -o " + (*dir_ / "again").string() + " --recipe " +
                         out("recipe.json").string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  for (const char* f : {"labels.nii.gz", "distance.nii.gz", "wall.msh", "compartments.ply"})
    EXPECT_EQ(slurp(out(f)), slurp(*dir_ / ("again/" + std::string(f)))) << f;
  // The summary and the report say the names came from the recipe (no confidence computed).
  nlohmann::json first, replayed;
  std::ifstream(out("summary.json")) >> first;
  std::ifstream(*dir_ / "again/summary.json") >> replayed;
  EXPECT_EQ(first["segmentation"]["naming"], "automatic");
  EXPECT_EQ(replayed["segmentation"]["naming"], "recipe");
  EXPECT_NE(slurp(*dir_ / "again/report.html").find("from the recipe"), std::string::npos);
  // A changed weight from the offset stage on: segmentation files untouched, the wall changes.
  const auto labels_time = std::filesystem::last_write_time(*dir_ / "again/labels.nii.gz");
  const std::string wall_before = slurp(*dir_ / "again/wall.msh");
  const auto r2 = run_cli("-v run " + (*dir_ / "ct.nii.gz").string() + " -o " + (*dir_ / "again").string() +
                          " --from offset --thickness LV=6");
  ASSERT_EQ(r2.exit_code, 0) << r2.output;
  EXPECT_EQ(r2.output.find("segment "), std::string::npos) << r2.output;
  EXPECT_NE(r2.output.find("offset "), std::string::npos) << r2.output;
  EXPECT_EQ(std::filesystem::last_write_time(*dir_ / "again/labels.nii.gz"), labels_time);
  const std::string wall_after = slurp(*dir_ / "again/wall.msh");
  EXPECT_NE(wall_after, wall_before);
  // Rerun the meshes without the combined mesh: its files from the earlier run are removed.
  ASSERT_TRUE(std::filesystem::exists(*dir_ / "again/heart.msh"));
  nlohmann::json recipe;
  std::ifstream(*dir_ / "again/recipe.json") >> recipe;
  recipe["mesh"]["combined_mesh"] = false;
  std::ofstream(*dir_ / "no_combined.json") << recipe.dump();
  const auto r3 = run_cli("-q run " + (*dir_ / "ct.nii.gz").string() + " -o " + (*dir_ / "again").string() +
                          " --from mesh --recipe " + (*dir_ / "no_combined.json").string());
  ASSERT_EQ(r3.exit_code, 0) << r3.output;
  // Restarting from the mesh stage reads the distance volume back from its file and meshes
  // exactly the field the previous run meshed.
  EXPECT_EQ(slurp(*dir_ / "again/wall.msh"), wall_after) << "a restart at the mesh stage changed the wall mesh";
  for (const char* f : {"heart.vtu", "heart.msh", "heart.mesh", "heart.elem", "heart.pts"})
    EXPECT_FALSE(std::filesystem::exists(*dir_ / "again" / f)) << f << " survived from the earlier run";
  // From the report: the meshes are read back, not remade; the report is written again.
  const auto mesh_time = std::filesystem::last_write_time(*dir_ / "again/wall.vtu");
  std::filesystem::remove(*dir_ / "again/report.html");
  const auto r4 =
      run_cli("-v run " + (*dir_ / "ct.nii.gz").string() + " -o " + (*dir_ / "again").string() + " --from report");
  ASSERT_EQ(r4.exit_code, 0) << r4.output;
  EXPECT_EQ(r4.output.find("mesh "), std::string::npos) << r4.output;
  EXPECT_NE(r4.output.find("report "), std::string::npos) << r4.output;
  EXPECT_EQ(std::filesystem::last_write_time(*dir_ / "again/wall.vtu"), mesh_time);
  const std::string html = slurp(*dir_ / "again/report.html");
  EXPECT_NE(html.find("id=\"mesh_cut_axial\""), std::string::npos);
  EXPECT_NE(html.find("id=\"mesh_cut_coronal\""), std::string::npos);
  // A corrupt view.json: the report is written with one note saying what its view lacks.
  std::ofstream(*dir_ / "again/view.json") << "{\"atoms\": [1, 2";
  const auto r7 =
      run_cli("run " + (*dir_ / "ct.nii.gz").string() + " -o " + (*dir_ / "again").string() + " --from report");
  ASSERT_EQ(r7.exit_code, 0) << r7.output;
  EXPECT_NE(r7.output.find("heartmesh: note: view.json is not readable JSON"), std::string::npos) << r7.output;
  EXPECT_TRUE(std::filesystem::exists(*dir_ / "again/report.html"));
  // The default formats from the mesh stage on: the files of the other formats that the stages
  // run would write are removed; the recipe records the list.
  const auto r6 = run_cli("-q run " + (*dir_ / "ct.nii.gz").string() + " -o " + (*dir_ / "again").string() +
                          " --from mesh --formats default");
  ASSERT_EQ(r6.exit_code, 0) << r6.output;
  for (const char* f : {"wall.msh", "wall.mesh", "wall.elem", "wall.pts", "blood.msh", "blood.elem",
                        "wall_boundary.stl", "ventricles.msh", "ventricles.lon", "ventricles.elem", "ventricles.pts",
                        "ventricles_base.vtx", "ventricles_epicardium.surf", "ventricles-mesh-complete"})
    EXPECT_FALSE(std::filesystem::exists(*dir_ / "again" / f)) << f << " survived a run without its format";
  for (const char* f : {"wall.vtu", "blood.vtu", "ventricles.vtu", "wall_boundary.vtp", "valves.vtp", "report.html"})
    EXPECT_TRUE(std::filesystem::exists(*dir_ / "again" / f)) << f;
  nlohmann::json rerun;
  std::ifstream(*dir_ / "again/recipe.json") >> rerun;
  EXPECT_EQ(rerun["output"]["formats"], nlohmann::json({"vtu", "vtp"}));
  // Without meshes there is nothing to start the report from.
  std::filesystem::remove(*dir_ / "again/wall.vtu");
  const auto r5 =
      run_cli("-q run " + (*dir_ / "ct.nii.gz").string() + " -o " + (*dir_ / "again").string() + " --from report");
  EXPECT_NE(r5.exit_code, 0);
  EXPECT_NE(r5.output.find("holds no wall.vtu"), std::string::npos) << r5.output;
}

TEST(EndToEndFailure, UnreadableInputLeavesNothingThatClaimsCompleteness) {
  TempDir dir;
  std::ofstream(dir / "bad.nii.gz") << "not a volume";
  std::filesystem::create_directories(dir / "out");
  std::ofstream(dir / "out/summary.json") << "{}";  // from an earlier run
  const auto r = run_cli("run " + (dir / "bad.nii.gz").string() + " -o " + (dir / "out").string());
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.output.find("error: "), std::string::npos);
  EXPECT_FALSE(std::filesystem::exists(dir / "out/report.html"));
}

TEST(EndToEndFailure, ScanWithoutAHeart) {
  TempDir dir;
  write_volume(ball_volume(cube_grid(30, 1.0), {15, 15, 15}, 8, 60, 40), dir / "soft.nii.gz");
  const auto r = run_cli("run " + (dir / "soft.nii.gz").string() + " -o " + (dir / "out").string());
  EXPECT_NE(r.exit_code, 0);
  int lines = 0;
  for (char c : r.output) lines += c == '\n';
  EXPECT_EQ(lines, 1) << r.output;
  EXPECT_FALSE(std::filesystem::exists(dir / "out/summary.json"));
  EXPECT_FALSE(std::filesystem::exists(dir / "out/report.html"));
}

// House rule: the same input and recipe give the same output whatever the thread count. The
// whole pipeline (every stage, every file) with 1 and with 3 threads, compared by
// scripts/compare_runs.py: summary*.json and report.html without timings and peak memory, every
// other file byte for byte.
TEST(EndToEndDeterminism, EveryOutputFileIsTheSameWhateverTheThreadCount) {
  TempDir dir;
  PhantomParams p;
  p.size = phantom_size("small");
  write_volume(make_phantom(p).ct, dir / "ct.nii.gz");
  for (const char* t : {"1", "3"}) {
    const auto r = run_cli(std::string("--threads ") + t + " -q run " + (dir / "ct.nii.gz").string() + " -o " +
                           (dir / t).string() + " --lattice 2 --formats all");
    ASSERT_EQ(r.exit_code, 0) << r.output;
  }
  int compared = 0;
  EXPECT_EQ(compare_runs(dir / "1", dir / "3", &compared), "");
  EXPECT_GE(compared, 40);
}
