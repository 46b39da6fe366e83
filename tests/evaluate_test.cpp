// Agreement with reference segmentations (include/heartmesh/evaluate.h) and `heartmesh evaluate`.
#include <gtest/gtest.h>

#include <fstream>

#include "heartmesh/error.h"
#include "heartmesh/evaluate.h"
#include "heartmesh/labels.h"
#include "heartmesh/phantom.h"
#include "heartmesh/pipeline.h"
#include "helpers.h"

using namespace heartmesh;
using namespace heartmesh::test;

namespace {

/// A 20^3 grid of 1 mm voxels split into slabs along x: [0, 5) LV, [5, 10) RV, [10, 15) AO.
LabelMap slabs(int16_t a = kLV, int16_t b = kRV, int16_t c = kAO) {
  LabelMap m(cube_grid(20, 1.0));
  for (int64_t k = 0; k < 20; ++k)
    for (int64_t j = 0; j < 20; ++j)
      for (int64_t i = 0; i < 15; ++i) m.at(i, j, k) = i < 5 ? a : (i < 10 ? b : c);
  return m;
}

}  // namespace

TEST(Evaluate, IdenticalMapsAgreeAndAbsentCompartmentsAreSaid) {
  const LabelMap m = slabs();
  Evaluation ev;
  evaluate_against(m, m, reference_mapping("heartmesh"), {}, ev);
  for (int16_t l : {kLV, kRV, kAO}) {
    EXPECT_DOUBLE_EQ(ev.compartments[static_cast<size_t>(l)].dice(), 1.0) << l;
    EXPECT_TRUE(ev.compartments[static_cast<size_t>(l)].in_reference);
  }
  EXPECT_FALSE(ev.compartments[kLA].in_reference);
  EXPECT_TRUE(ev.misnamed().empty());
  EXPECT_FALSE(ev.to_json()["compartments"].contains("LA"));
}

TEST(Evaluate, SwappedNamesAreMisnamedAndOtherNumberingsAreMapped) {
  // Ours swaps LV and RV; the reference is in the MM-WHS challenge's numbering.
  const LabelMap ours = slabs(kRV, kLV, kAO);
  const LabelMap ref = slabs(500, 600, 820);
  Evaluation ev;
  evaluate_against(ours, ref, reference_mapping("mmwhs"), {}, ev);
  EXPECT_DOUBLE_EQ(ev.compartments[kLV].dice(), 0.0);
  EXPECT_DOUBLE_EQ(ev.compartments[kAO].dice(), 1.0);
  EXPECT_EQ(ev.misnamed(), (std::vector<int16_t>{kLV, kRV}));
  // An explicit mapping, and a reference on another grid (2 mm voxels): nearest-voxel sampling.
  const ReferenceMapping m = reference_mapping("500=LV,600=RV,820=AO");
  EXPECT_EQ(m.at(820), kAO);
  LabelMap coarse(cube_grid(10, 2.0, {0.5, 0.5, 0.5}));
  for (int64_t k = 0; k < 10; ++k)
    for (int64_t j = 0; j < 10; ++j)
      for (int64_t i = 0; i < 10; ++i) coarse.at(i, j, k) = i < 3 ? 500 : 0;  // x in [0.5, 5.5)
  Evaluation ev2;
  evaluate_against(slabs(), coarse, m, {}, ev2);
  // The coarse centres x = 0.5, 2.5, 4.5 sample our voxels 1, 3 and 5 (halves round away from
  // zero), and voxel 5 is RV: ours 2 of the reference's 3 columns.
  EXPECT_DOUBLE_EQ(ev2.compartments[kLV].dice(), 2.0 * 2 / (2 + 3));
  EXPECT_THROW(reference_mapping("500=XX"), InvalidParameter);
  EXPECT_THROW(reference_mapping("nonsense"), InvalidParameter);
}

TEST(Evaluate, AMaskAndADarkPartOfTheReference) {
  const LabelMap ours = slabs();
  // The AO mask covers x in [10, 20): ours has [10, 15). Half of it is dark in the CT.
  LabelMap mask(ours.grid);
  Volume ct(ours.grid, 400.0f);
  for (int64_t k = 0; k < 20; ++k)
    for (int64_t j = 0; j < 20; ++j)
      for (int64_t i = 10; i < 20; ++i) {
        mask.at(i, j, k) = 1;
        if (i >= 15) ct.at(i, j, k) = 100.0f;
      }
  Evaluation all, bright;
  evaluate_mask(ours, mask, kAO, {}, all);
  EXPECT_NEAR(all.compartments[kAO].dice(), 2.0 * 5 / 15, 1e-12);
  EvaluateOptions o;
  o.ct = &ct;
  o.min_hu = 250;
  evaluate_mask(ours, mask, kAO, o, bright);
  EXPECT_DOUBLE_EQ(bright.compartments[kAO].dice(), 1.0);
  EXPECT_FALSE(bright.compartments[kLV].in_reference);  // a mask speaks for its compartment only
}

TEST(EvaluateCli, PhantomRunAgainstItsTruthWithJsonReadBack) {
  TempDir dir;
  PhantomParams p;
  p.size = phantom_size("small");
  const Phantom ph = make_phantom(p);
  write_volume(ph.ct, dir / "ct.nii.gz");
  write_label_map(ph.labels, dir / "truth.nii.gz");
  ASSERT_EQ(run_cli("-q segment " + (dir / "ct.nii.gz").string() + " -o " + (dir / "out").string()).exit_code, 0);
  const auto r = run_cli("evaluate " + (dir / "out").string() + " " + (dir / "truth.nii.gz").string() + " --json " +
                         (dir / "ev.json").string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("misnamed: none"), std::string::npos) << r.output;
  const auto j = read_back("json", dir / "ev.json");
  for (const char* c : {"LV", "RV", "LA", "RA", "AO", "PA"}) {
    ASSERT_TRUE(j.count(std::string(c) + ".dice")) << c;
    EXPECT_GE(std::stod(j.at(std::string(c) + ".dice")), 0.95) << c;
  }
  // Bad input: one line, the exit code of its kind.
  const auto bad = run_cli("evaluate " + (dir / "out").string() + " " + (dir / "truth.nii.gz").string() + " --map x");
  EXPECT_EQ(bad.exit_code, 5);
  EXPECT_EQ(std::count(bad.output.begin(), bad.output.end(), '\n'), 1) << bad.output;
  EXPECT_EQ(run_cli("evaluate " + (dir / "none").string() + " " + (dir / "truth.nii.gz").string()).exit_code, 3);
}

// The real CT's aorta and pulmonary artery against the contrast-bright part (>= 250 HU) of
// TotalSegmentator's masks, on the masks' grids: the reference aorta holds the dissection's
// unenhanced false lumen, which is no contrast-bright blood.
TEST(EvaluateCli, RealCtArteriesAgainstTheBrightPartOfTheReferences) {
  HEARTMESH_REQUIRE_DATA(ct, "cta-chest/ct.nii.gz");
  HEARTMESH_REQUIRE_DATA(aorta, "cta-chest/ref_aorta.nii.gz");
  HEARTMESH_REQUIRE_DATA(pa, "cta-chest/ref_pulmonary_artery.nii.gz");
  TempDir dir;
  ASSERT_EQ(run_cli("-q segment " + ct.string() + " -o " + (dir / "out").string()).exit_code, 0);
  const auto r = run_cli("evaluate " + (dir / "out").string() + " AO=" + aorta.string() + " PA=" + pa.string() +
                         " --ct " + ct.string() + " --min-hu 250 --json " + (dir / "ev.json").string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  std::printf("%s", r.output.c_str());
  const auto j = read_back("json", dir / "ev.json");
  EXPECT_GE(std::stod(j.at("AO.dice")), 0.90);  // 0.913 measured
  EXPECT_GE(std::stod(j.at("PA.dice")), 0.90);  // 0.913 measured
  EXPECT_NE(r.output.find("misnamed: none"), std::string::npos);
}
