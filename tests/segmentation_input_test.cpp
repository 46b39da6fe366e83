// A segmentation made elsewhere as input (segmentation_input.h, --segmentation): the tables, the
// refusals, the blood pool of an analytic label map, and whole runs on the shared label maps.
#include <gtest/gtest.h>

#include <fstream>

#include <nlohmann/json.hpp>

#include "heartmesh/error.h"
#include "heartmesh/labels.h"
#include "heartmesh/parallel.h"
#include "heartmesh/plausibility.h"
#include "heartmesh/segmentation_input.h"
#include "heartmesh/volume.h"
#include "helpers.h"

using namespace heartmesh;
using namespace heartmesh::test;
namespace fs = std::filesystem;

namespace {

/// Two balls of radius 9 mm whose centres are 14 mm apart on a 1 mm grid, each voxel of their
/// union labelled by the nearer centre: `a` and `b`, touching over a disc.
LabelMap two_balls(int16_t a, int16_t b) {
  const Grid g = box_grid({0, 0, 0}, {40, 28, 28}, 1.0);
  LabelMap m(g, 0);
  const Vec3 ca{13, 14, 14}, cb{27, 14, 14};
  for (int64_t k = 0; k < g.size[2]; ++k)
    for (int64_t j = 0; j < g.size[1]; ++j)
      for (int64_t i = 0; i < g.size[0]; ++i) {
        const Vec3 p = g.to_physical({double(i), double(j), double(k)});
        const double da = norm(p - ca), db = norm(p - cb);
        if (std::min(da, db) <= 9.0) m.at(i, j, k) = da <= db ? a : b;
      }
  return m;
}

nlohmann::json summary_of(const fs::path& out) {
  nlohmann::json s;
  std::ifstream(out / "summary.json") >> s;
  return s;
}

}  // namespace

TEST(SegmentationTable, NamedTablesAndAJsonFileOfNames) {
  const SegmentationTable ts = segmentation_table("totalsegmentator");
  EXPECT_EQ(ts.label_of.at(3), kLV);
  EXPECT_EQ(ts.label_of.at(7), kPA);
  EXPECT_EQ(ts.label_of.at(1), kMyocardium);
  const SegmentationTable mm = segmentation_table("mmwhs");
  EXPECT_EQ(mm.label_of.at(500), kLV);
  EXPECT_EQ(mm.label_of.at(850), kPA);
  EXPECT_EQ(mm.label_of.at(205), kMyocardium);
  EXPECT_EQ(segmentation_table("heartmesh").label_of.at(kRA), kRA);
  TempDir dir;
  std::ofstream(dir.path / "t.json") << R"({"11": "ventricle_left", "12": "RV", "13": "ignore", "14": "aorta"})";
  const SegmentationTable f = segmentation_table((dir.path / "t.json").string());
  EXPECT_EQ(f.label_of.at(11), kLV);
  EXPECT_EQ(f.label_of.at(12), kRV);
  EXPECT_EQ(f.label_of.at(13), kBackground);
  EXPECT_EQ(f.label_of.at(14), kAO);
  EXPECT_THROW(segmentation_table("mmwhs2"), InvalidParameter);
  std::ofstream(dir.path / "name.json") << R"({"1": "left ventricle"})";
  EXPECT_THROW(segmentation_table((dir.path / "name.json").string()), InvalidParameter);
  std::ofstream(dir.path / "key.json") << R"({"one": "LV"})";
  EXPECT_THROW(segmentation_table((dir.path / "key.json").string()), InvalidParameter);
  std::ofstream(dir.path / "text.json") << "LV=1";
  EXPECT_THROW(segmentation_table((dir.path / "text.json").string()), InvalidParameter);
  EXPECT_THROW(segmentation_table((dir.path / "absent.json").string()), IoError);
}

TEST(SegmentationTable, ValuesTheTableDoesNotNameAreRefusedAndMissingCompartmentsListed) {
  LabelMap m = two_balls(3, 5);  // LV and RV in TotalSegmentator's numbering
  const SegmentationInput in = renumber_segmentation(m, segmentation_table("totalsegmentator"), "balls.nii.gz");
  EXPECT_GT(in.voxels[kLV], 2000);
  EXPECT_GT(in.voxels[kRV], 2000);
  EXPECT_EQ(in.missing, (std::vector<std::string>{"LA", "RA", "AO", "PA"}));
  m.at(1, 1, 1) = 42;
  m.at(2, 1, 1) = 9;
  try {
    (void)renumber_segmentation(m, segmentation_table("totalsegmentator"), "balls.nii.gz");
    ADD_FAILURE() << "unknown labels accepted";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("labels 9, 42"), std::string::npos) << e.what();
  }
  // The challenge's numbering read with TotalSegmentator's table: refused, not read as empty.
  EXPECT_THROW((void)renumber_segmentation(two_balls(500, 600), segmentation_table("totalsegmentator"), "x"),
               InvalidInput);
  EXPECT_EQ(renumber_segmentation(two_balls(500, 600), segmentation_table("mmwhs"), "x").voxels[kRV], in.voxels[kRV]);
  // Myocardium only: no compartment.
  const LabelMap myo = two_balls(1, 1);
  EXPECT_THROW((void)renumber_segmentation(myo, segmentation_table("totalsegmentator"), "myo.nii.gz"), InvalidInput);
}

// The pool of two touching balls: the tetrahedra named by the map hold each ball's volume within
// 2 % of its voxels, and the compartments' surface has both labels, sharing the disc between them.
TEST(SegmentationPool, TwoTouchingBallsKeepTheirVolumesAndLabels) {
  const LabelMap m = two_balls(kLV, kRV);
  const SegmentationPool pool = segmentation_pool(m);
  std::array<double, 7> tet_mm3{};
  for (size_t t = 0; t < pool.tet_label.size(); ++t)
    tet_mm3[static_cast<size_t>(pool.tet_label[t])] += pool.flow.volume[t];
  for (const int16_t l : {kLV, kRV}) {
    double voxels = 0;
    for (const int16_t v : m.data) voxels += v == l;
    std::printf("%s: tetrahedra %.0f mm3, voxels %.0f mm3\n", std::string(label_name(l)).c_str(),
                tet_mm3[static_cast<size_t>(l)], voxels);
    EXPECT_NEAR(tet_mm3[static_cast<size_t>(l)] / voxels, 1.0, 0.02) << label_name(l);
  }
  for (int l = kLA; l <= kPA; ++l) EXPECT_EQ(tet_mm3[static_cast<size_t>(l)], 0.0);
  const SurfaceCheck c = check_surface(pool.surface);
  EXPECT_EQ(c.boundary_edges + c.nonmanifold_edges, 0);
}

TEST(SegmentationPool, SamePoolWhateverTheThreadCount) {
  const LabelMap m = two_balls(kLA, kAO);
  set_thread_count(1);
  const SegmentationPool one = segmentation_pool(m);
  set_thread_count(0);
  const SegmentationPool all = segmentation_pool(m);
  EXPECT_EQ(one.flow.tets, all.flow.tets);
  EXPECT_EQ(one.tet_label, all.tet_label);
  EXPECT_EQ(one.surface.vertices.size(), all.surface.vertices.size());
}

// Whole runs on the shared MM-WHS label maps, one in TotalSegmentator's numbering and one in the
// challenge's: every compartment within 2 % of the map's volume, meshes within the proven angle
// bounds, read back by VTK and Gmsh; the report is written and the run is not partial.
TEST(SegmentationCli, SharedLabelMapsKeepTheirVolumesAndMeshesTheAngleBounds) {
  HEARTMESH_REQUIRE_DATA(template_map, "mmwhs-labels/mmwhs.nii.gz");
  HEARTMESH_REQUIRE_DATA(patient_map, "mmwhs-labels/ct_train_1012_label.nii.gz");
  TempDir dir;
  for (const auto& [map, table] : {std::pair{template_map, "totalsegmentator"}, std::pair{patient_map, "mmwhs"}}) {
    const fs::path out = dir.path / table;
    // 1.5 mm lattice: the angle bounds hold at any lattice; the volumes are the pool's.
    const CliResult r = run_cli("run -q --segmentation " + map.string() + " --label-table " + std::string(table) +
                                " --lattice 1.5 --formats msh -o " + out.string());
    ASSERT_EQ(r.exit_code, 0) << r.output;
    const nlohmann::json s = summary_of(out);
    EXPECT_EQ(s["segmentation"]["naming"], "segmentation");
    for (const auto& [name, c] : s["segmentation"]["compartments"].items()) {
      const double ours = c["volume_ml"].get<double>(), theirs = c["label_map_ml"].get<double>();
      std::printf("%s %s: %.2f mL of %.2f mL\n", table, name.c_str(), ours, theirs);
      EXPECT_NEAR(ours / theirs, 1.0, 0.02) << table << " " << name;
    }
    EXPECT_TRUE(s["plausibility"]["warnings"].empty()) << s["plausibility"].dump();
    for (const char* mesh : {"wall", "blood"}) {
      const auto& q = s["mesh"][mesh];
      EXPECT_GE(q["min_dihedral_deg"].get<double>(), 10.7) << table << " " << mesh;
      EXPECT_LE(q["max_dihedral_deg"].get<double>(), 164.8) << table << " " << mesh;
      EXPECT_EQ(q["inverted"].get<int64_t>(), 0) << mesh;
      EXPECT_TRUE(q["boundary_closed_manifold"].get<bool>()) << mesh;
    }
    const auto vtu = read_back("vtu", out / "wall.vtu");
    EXPECT_EQ(vtu.at("cells"), std::to_string(s["mesh"]["wall"]["tetrahedra"].get<int64_t>()));
    EXPECT_EQ(vtu.at("labels"), "1,2,3,4,5,6");
    const auto msh = read_back("msh", out / "blood.msh");
    EXPECT_EQ(msh.at("tets"), std::to_string(s["mesh"]["blood"]["tetrahedra"].get<int64_t>())) << msh.at("elements");
    EXPECT_TRUE(fs::exists(out / "report.html"));
  }
}

// With the CT it was made from, on its grid, the run reads both; a CT on another grid, a value
// the table does not name, an unknown table and no input at all are each refused in one line,
// leaving no finished-looking output.
TEST(SegmentationCli, ACtOnTheGridIsShownAndBadInputIsRefusedInOneLine) {
  HEARTMESH_REQUIRE_DATA(map, "mmwhs-labels/mmwhs.nii.gz");
  TempDir dir;
  const fs::path ct = dir.path / "ct.nii.gz";
  ASSERT_EQ(run_cli("phantom -q --from-labels " + map.string() + " -o " + ct.string()).exit_code, 0);
  LabelMap seg = read_label_map(map);
  const auto refused = [&](const std::string& args, int code, const std::string& says) {
    const fs::path out = dir.path / ("refused" + std::to_string(code) + says.substr(0, 4));
    const CliResult r = run_cli("run -q " + args + " -o " + out.string());
    EXPECT_EQ(r.exit_code, code) << args << "\n" << r.output;
    EXPECT_NE(r.output.find(says), std::string::npos) << r.output;
    EXPECT_EQ(std::count(r.output.begin(), r.output.end(), '\n'), 1) << r.output;
    EXPECT_FALSE(fs::exists(out / "summary.json"));
    EXPECT_FALSE(fs::exists(out / "labels.nii.gz"));
  };
  // A CT on another grid: the map cropped by one slice.
  Grid cropped = seg.grid;
  cropped.size[2] -= 1;
  LabelMap smaller(cropped, 0);
  std::copy(seg.data.begin(), seg.data.begin() + static_cast<long>(smaller.data.size()), smaller.data.begin());
  write_label_map(smaller, dir.path / "smaller.nii.gz");
  refused(ct.string() + " --segmentation " + (dir.path / "smaller.nii.gz").string(), 4, "not on the CT's grid");
  seg.data[0] = 12;
  write_label_map(seg, dir.path / "twelve.nii.gz");
  refused("--segmentation " + (dir.path / "twelve.nii.gz").string(), 4, "label 12");
  refused("--segmentation " + map.string() + " --label-table nnunet", 5, "unknown label table 'nnunet'");
  refused("", 5, "give a CT (input) or --segmentation");
  // The CT and its map together (3 mm lattice: the meshes are checked above).
  const fs::path out = dir.path / "with-ct";
  const CliResult r =
      run_cli("run -q " + ct.string() + " --segmentation " + map.string() + " --lattice 3 -o " + out.string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const nlohmann::json s = summary_of(out);
  EXPECT_FALSE(s.contains("flow"));
  EXPECT_TRUE(s["timings"].contains("labels"));
  EXPECT_EQ(read_label_map(out / "labels.nii.gz").grid.size, seg.grid.size);
}

// A map holding two compartments of six: the model is written from them, each missing one is a
// warning line, and the run exits 8 (partial), as a CT's would.
TEST(SegmentationCli, AMapLackingCompartmentsGivesAPartialModelWithOneWarningEach) {
  TempDir dir;
  write_label_map(two_balls(3, 5), dir.path / "two.nii.gz");  // LV and RV, TotalSegmentator's numbers
  const fs::path out = dir.path / "out";
  const CliResult r =
      run_cli("run --segmentation " + (dir.path / "two.nii.gz").string() + " --lattice 2 -o " + out.string());
  EXPECT_EQ(r.exit_code, kExitPartialOrImplausible) << r.output;
  for (const char* name : {"LA", "RA", "AO", "PA"})
    EXPECT_NE(r.output.find(std::string("heartmesh: warning: ") + name + " is absent"), std::string::npos)
        << name << "\n"
        << r.output;
  const nlohmann::json s = summary_of(out);
  EXPECT_EQ(s["segmentation"]["missing"], nlohmann::json({"LA", "RA", "AO", "PA"}));
  EXPECT_GT(s["segmentation"]["compartments"]["LV"]["volume_ml"].get<double>(), 2.5);
  EXPECT_TRUE(fs::exists(out / "wall.vtu"));
  EXPECT_TRUE(fs::exists(out / "report.html"));
}
