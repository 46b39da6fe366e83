#include <gtest/gtest.h>

#include <fstream>

#include "helpers.h"
#include "heartmesh/error.h"
#include "heartmesh/phantom.h"
#include "heartmesh/pipeline.h"

using namespace heartmesh;
using namespace heartmesh::test;

namespace {

/// Dice per compartment (heartmesh labels) of `ours` against `truth` mapped by `to_ours`.
std::array<double, 7> dice(const LabelMap& truth, const LabelMap& ours, int16_t (*to_ours)(int)) {
  std::array<double, 7> inter{}, a{}, b{}, d{};
  for (size_t i = 0; i < truth.data.size(); ++i) {
    const int t = to_ours(truth.data[i]), o = ours.data[i];
    if (is_compartment(t)) a[size_t(t)] += 1;
    if (is_compartment(o)) b[size_t(o)] += 1;
    if (is_compartment(t) && t == o) inter[size_t(t)] += 1;
  }
  for (int l = kLV; l <= kPA; ++l) d[size_t(l)] = 2 * inter[size_t(l)] / std::max(1.0, a[size_t(l)] + b[size_t(l)]);
  return d;
}

int16_t same(int l) { return static_cast<int16_t>(l); }
int16_t from_mmwhs(int l) { return from_totalsegmentator(l); }

void expect_all_above(const std::array<double, 7>& d, double bar, const std::string& what) {
  std::string line = what + ":";
  for (int l = kLV; l <= kPA; ++l) line += " " + std::string(label_name(l)) + " " + std::to_string(d[size_t(l)]).substr(0, 5);
  std::printf("%s\n", line.c_str());
  for (int l = kLV; l <= kPA; ++l) EXPECT_GE(d[size_t(l)], bar) << what << " " << label_name(l);
}

}  // namespace

class SegmentPhantom : public ::testing::TestWithParam<int> {};

TEST_P(SegmentPhantom, EveryCompartmentHasDiceAbove095) {
  PhantomParams p;
  p.size = GetParam() == 0 ? phantom_size("small") : std::array<int64_t, 3>{224, 224, 184};  // 1.4 mm, 1.0 mm
  p.noise_hu = 20;
  const Phantom ph = make_phantom(p);
  TempDir dir;
  run_pipeline(ph.ct, Recipe{}, dir.path, Stage::Segment);
  expect_all_above(dice(ph.labels, read_label_map(dir / "labels.nii.gz"), same), 0.95,
                   "phantom " + std::to_string(ph.ct.grid.spacing.x).substr(0, 4) + " mm");
}

INSTANTIATE_TEST_SUITE_P(TwoResolutions, SegmentPhantom, ::testing::Values(0, 1));

TEST(SegmentMmwhs, RealAnatomyEveryCompartmentAbove090) {
  HEARTMESH_REQUIRE_DATA(path, "mmwhs-labels/mmwhs.nii.gz");
  const LabelMap truth = read_label_map(path);
  const Volume ct = ct_from_labels(truth, mmwhs_ct_params());
  TempDir dir;
  run_pipeline(ct, Recipe{}, dir.path, Stage::Segment);
  expect_all_above(dice(truth, read_label_map(dir / "labels.nii.gz"), from_mmwhs), 0.90, "mmwhs-labels CT");
}

TEST(SegmentRecipe, EditingOneAssignmentChangesExactlyThatCompartment) {
  PhantomParams p;
  p.size = phantom_size("small");
  const Phantom ph = make_phantom(p);
  TempDir dir;
  run_pipeline(ph.ct, Recipe{}, dir / "a", Stage::Segment);
  nlohmann::json recipe;
  std::ifstream(dir / "a/recipe.json") >> recipe;
  // Move the first LA atom to LV.
  auto& la = recipe["segment"]["assignments"]["LA"];
  ASSERT_FALSE(la.empty());
  const auto moved = la[0];
  recipe["segment"]["assignments"]["LV"].push_back(moved);
  la.erase(la.begin());
  std::ofstream(dir / "edited.json") << recipe.dump(1);
  run_pipeline(ph.ct, Recipe::load(dir / "edited.json"), dir / "b", Stage::Segment);
  const LabelMap a = read_label_map(dir / "a/labels.nii.gz"), b = read_label_map(dir / "b/labels.nii.gz");
  int64_t changed = 0;
  for (size_t i = 0; i < a.data.size(); ++i) {
    if (a.data[i] == b.data[i]) continue;
    ++changed;
    ASSERT_EQ(a.data[i], kLA);
    ASSERT_EQ(b.data[i], kLV);
  }
  EXPECT_GT(changed, 0);
  // Replaying the unedited recipe gives identical files.
  run_pipeline(ph.ct, Recipe::load(dir / "a/recipe.json"), dir / "c", Stage::Segment);
  EXPECT_EQ(read_label_map(dir / "c/labels.nii.gz").data, a.data);
}

TEST(SegmentRecipe, ImpossibleAssignmentsAreErrors) {
  using J = nlohmann::json;
  EXPECT_THROW(Recipe::from_json(J{{"segment", {{"assignments", {{"LX", {{1, 2, 3}}}}}}}}), InvalidInput);
  EXPECT_THROW(Recipe::from_json(J{{"segment", {{"assignments", {{"LV", {{1, 2}}}}}}}}), InvalidInput);
  PhantomParams p;
  p.size = phantom_size("tiny");
  const Phantom ph = make_phantom(p);
  Recipe r;
  r.assignments = std::vector<PieceAssignment>{{{1000, 1000, 1000}, kLV}};
  TempDir dir;
  EXPECT_THROW(run_pipeline(ph.ct, r, dir.path, Stage::Segment), InvalidInput);
  EXPECT_FALSE(std::filesystem::exists(dir / "summary.json"));
}

TEST(SegmentOrientation, RasVoxelOrderGivesTheSameCompartments) {
  PhantomParams p;
  p.size = phantom_size("small");
  const Phantom ph = make_phantom(p);
  // The same scan stored with i and j reversed (RAS-style voxel order): same physical voxels.
  Volume flipped(ph.ct.grid);
  const auto& g = ph.ct.grid;
  flipped.grid.origin = g.to_physical({double(g.size[0] - 1), double(g.size[1] - 1), 0});
  flipped.grid.direction = g.direction * Mat3{{-1, 0, 0, 0, -1, 0, 0, 0, 1}};
  for (int64_t k = 0; k < g.size[2]; ++k)
    for (int64_t j = 0; j < g.size[1]; ++j)
      for (int64_t i = 0; i < g.size[0]; ++i) flipped.at(g.size[0] - 1 - i, g.size[1] - 1 - j, k) = ph.ct.at(i, j, k);
  TempDir dir;
  run_pipeline(ph.ct, Recipe{}, dir / "lps", Stage::Segment);
  run_pipeline(flipped, Recipe{}, dir / "ras", Stage::Segment);
  const LabelMap a = read_label_map(dir / "lps/labels.nii.gz"), b = read_label_map(dir / "ras/labels.nii.gz");
  LabelMap back(a.grid);
  for (int64_t k = 0; k < g.size[2]; ++k)
    for (int64_t j = 0; j < g.size[1]; ++j)
      for (int64_t i = 0; i < g.size[0]; ++i) back.at(i, j, k) = b.at(g.size[0] - 1 - i, g.size[1] - 1 - j, k);
  expect_all_above(dice(a, back, same), 0.99, "LPS vs RAS voxel order");
}

TEST(SegmentWholeHeart, ExperimentalWholeHeartLabellingOnThePhantom) {
  PhantomParams p;
  p.size = phantom_size("small");
  const Phantom ph = make_phantom(p);
  Recipe r;
  r.whole_heart = true;
  TempDir dir;
  run_pipeline(ph.ct, r, dir.path, Stage::Segment);
  expect_all_above(dice(ph.labels, read_label_map(dir / "labels.nii.gz"), same), 0.95, "whole-heart labelling, phantom");
}

// "none" in the recipe takes an atom out of every compartment (how a vein is recorded), and only
// that atom's voxels change.
TEST(SegmentRecipe, AssigningAnAtomToNoneRemovesExactlyIt) {
  PhantomParams p;
  p.size = phantom_size("small");
  const Phantom ph = make_phantom(p);
  TempDir dir;
  run_pipeline(ph.ct, Recipe{}, dir / "a", Stage::Segment);
  nlohmann::json recipe;
  std::ifstream(dir / "a/recipe.json") >> recipe;
  ASSERT_TRUE(recipe["segment"]["assignments"].contains("none"));
  auto& pa = recipe["segment"]["assignments"]["PA"];
  ASSERT_FALSE(pa.empty());
  recipe["segment"]["assignments"]["none"].push_back(pa[0]);
  pa.erase(pa.begin());
  std::ofstream(dir / "edited.json") << recipe.dump(1);
  run_pipeline(ph.ct, Recipe::load(dir / "edited.json"), dir / "b", Stage::Segment);
  const LabelMap a = read_label_map(dir / "a/labels.nii.gz"), b = read_label_map(dir / "b/labels.nii.gz");
  int64_t changed = 0;
  for (size_t i = 0; i < a.data.size(); ++i) {
    if (a.data[i] == b.data[i]) continue;
    ++changed;
    ASSERT_EQ(a.data[i], kPA);
    ASSERT_EQ(b.data[i], 0);
  }
  EXPECT_GT(changed, 0);
  // The edited recipe written back keeps the atom under "none".
  nlohmann::json written;
  std::ifstream(dir / "b/recipe.json") >> written;
  EXPECT_EQ(written["segment"]["assignments"]["none"].size(), recipe["segment"]["assignments"]["none"].size());
}
