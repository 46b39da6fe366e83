// Sides not enhanced (enhancement.h): a dim lumen beside the heart, on analytic balls, and the
// pipeline on the phantom with one side's blood left dim.
#include <gtest/gtest.h>

#include <fstream>
#include <optional>

#include "heartmesh/enhancement.h"
#include "heartmesh/error.h"
#include "heartmesh/labels.h"
#include "heartmesh/parallel.h"
#include "heartmesh/phantom.h"
#include "heartmesh/pipeline.h"
#include "heartmesh/plausibility.h"
#include "helpers.h"

using namespace heartmesh;
using namespace heartmesh::test;

namespace {

/// Soft tissue (40 HU) holding a bright ball (400 HU, radius 15 mm, labelled LV) in a muscle
/// shell (120 HU, 4 mm) and, where `dim_at` is given, a dim ball (150 HU, radius 14 mm).
struct Balls {
  Volume ct;
  LabelMap heart;
};

Balls balls(const Vec3& bright_at, std::optional<Vec3> dim_at) {
  const Grid g = cube_grid(90, 1.0);
  Balls b{Volume(g), LabelMap(g)};
  for (int64_t k = 0; k < g.size[2]; ++k)
    for (int64_t j = 0; j < g.size[1]; ++j)
      for (int64_t i = 0; i < g.size[0]; ++i) {
        const Vec3 p = g.to_physical({double(i), double(j), double(k)});
        const double r = norm(p - bright_at);
        float v = r < 15 ? 400.0f : r < 19 ? 120.0f : 40.0f;
        if (dim_at && norm(p - *dim_at) < 14) v = 150.0f;
        b.ct.at(i, j, k) = v;
        b.heart.at(i, j, k) = r < 15 ? kLV : 0;
      }
  return b;
}

}  // namespace

TEST(Enhancement, ADimLumenBesideTheHeartIsTheSideNotEnhanced) {
  // LPS: +x patient left, +y posterior. The dim ball right-anterior of the heart: the heart is
  // the left side; left-posterior of it: the right side.
  const Vec3 left_posterior{55, 55, 45}, right_anterior{31.7, 31.7, 45};  // 4 mm apart: a septum
  const Balls l = balls(left_posterior, right_anterior);
  const DimSide a = find_dim_side(l.ct, l.heart, auto_isovalue(l.ct), 220, 7.5);
  ASSERT_TRUE(a.found) << a.to_json().dump();
  EXPECT_EQ(a.enhanced, EnhancedSides::kLeft);
  EXPECT_GE(a.level_hu, 110);
  EXPECT_LE(a.level_hu, 160);
  EXPECT_GT(a.core_ml, 0.2 * (a.core_ml + a.heart_core_ml));
  const Balls r = balls(right_anterior, left_posterior);
  const DimSide b = find_dim_side(r.ct, r.heart, auto_isovalue(r.ct), 220, 7.5);
  ASSERT_TRUE(b.found) << b.to_json().dump();
  EXPECT_EQ(b.enhanced, EnhancedSides::kRight);
}

TEST(Enhancement, TheMuscleShellAloneIsNoSide) {
  // The 120 HU shell is a dim histogram peak too, but 4 mm thick: it has no lumen core.
  const Balls b = balls({45, 45, 45}, std::nullopt);
  const DimSide d = find_dim_side(b.ct, b.heart, auto_isovalue(b.ct), 220, 7.5);
  EXPECT_FALSE(d.found) << d.to_json().dump();
  EXPECT_EQ(d.core_ml, 0);
  EXPECT_EQ(d.enhanced, EnhancedSides::kBoth);
}

TEST(Enhancement, AnOrganDwarfingTheHeartIsNoSide) {
  // An organ at a dim blood's intensity (150 HU, the volume's lower 44 mm) against the heart's
  // muscle: its core is far more than the heart's, so it is no half of the heart.
  Balls b = balls({45, 45, 62}, std::nullopt);
  for (int64_t k = 0; k < 44; ++k)
    for (int64_t j = 0; j < 90; ++j)
      for (int64_t i = 0; i < 90; ++i) b.ct.at(i, j, k) = 150.0f;
  const DimSide d = find_dim_side(b.ct, b.heart, auto_isovalue(b.ct), 220, 7.5);
  EXPECT_FALSE(d.found) << d.to_json().dump();
  EXPECT_GT(d.core_ml, 4 * d.heart_core_ml) << d.to_json().dump();
}

TEST(Enhancement, RecipeNamesTheSidesAndRefusesOthers) {
  const nlohmann::json j = {{"enhanced", "right"}};
  EXPECT_EQ(SegmentStageParams::from_json(j).enhanced, EnhancedSides::kRight);
  EXPECT_EQ(SegmentStageParams::from_json(j).to_json()["enhanced"], "right");
  EXPECT_FALSE(SegmentStageParams::from_json(nlohmann::json::object()).enhanced.has_value());
  EXPECT_THROW(SegmentStageParams::from_json({{"enhanced", "top"}}), InvalidInput);
  EXPECT_THROW(SegmentStageParams::from_json({{"enhanced", 1}}), InvalidInput);
}

class EnhancementPhantom : public ::testing::TestWithParam<bool> {};

// The phantom with one side's blood at 150 HU: the model holds the enhanced side, named right
// (chambers Dice >= 0.95, great vessels >= 0.80: with the left heart dim the spine is the largest
// cluster and is set aside as bone, and the PA's two branches, 4.5 % of the right heart, lie
// within rho_clean's 5 % plateau tolerance and are discarded; measured RV .987 RA .984 PA .847,
// docs/plausibility.md), reports the other side as not enhanced, passes every check, and its
// recipe replays to the same label map.
TEST_P(EnhancementPhantom, OneSideEnhancedGivesThatSideAndReportsTheOther) {
  const bool left = GetParam();
  PhantomParams p;
  p.size = phantom_size("small");
  p.noise_hu = 20;
  (left ? p.hu_blood_right : p.hu_blood_left) = 150;
  const Phantom ph = make_phantom(p);
  TempDir dir;
  run_pipeline(ph.ct, Recipe{}, dir / "run", "segment");
  const LabelMap ours = read_label_map(dir / "run/labels.nii.gz");
  const Recipe recipe = Recipe::load(dir / "run/recipe.json");
  const nlohmann::json summary = nlohmann::json::parse(std::ifstream(dir / "run/summary.json"));
  ASSERT_EQ(recipe.segment.enhanced, left ? EnhancedSides::kLeft : EnhancedSides::kRight)
      << summary["plausibility"].dump();
  std::array<double, 7> inter{}, a{}, b{};
  for (size_t x = 0; x < ours.data.size(); ++x) {
    const int t = ph.labels.data[x], o = ours.data[x];
    if (is_compartment(t)) a[size_t(t)] += 1;
    if (is_compartment(o)) b[size_t(o)] += 1;
    if (is_compartment(t) && t == o) inter[size_t(t)] += 1;
  }
  const Plausibility check = check_plausibility(ours, *recipe.segment.enhanced);
  for (int l = kLV; l <= kPA; ++l) {
    const size_t li = static_cast<size_t>(l);
    if (is_left(l) == left) {
      EXPECT_GE(2 * inter[li] / (a[li] + b[li]), l == kAO || l == kPA ? 0.80 : 0.95) << label_name(l);
    } else {
      EXPECT_EQ(b[li], 0) << label_name(l);
      EXPECT_EQ(check.status[li].kind, CompartmentStatus::kNotEnhanced) << label_name(l);
    }
  }
  EXPECT_TRUE(check.implausible.empty()) << check.implausible[0].message;
  EXPECT_EQ(summary["plausibility"]["enhanced"], left ? "left" : "right");
  EXPECT_TRUE(summary["plausibility"]["dim_side"]["found"].get<bool>());
  run_pipeline(ph.ct, recipe, dir / "replay", "segment");
  EXPECT_EQ(read_label_map(dir / "replay/labels.nii.gz").data, ours.data);
  // The same model on one thread (the dim-side search, the bone exclusion and both readings).
  set_thread_count(1);
  run_pipeline(ph.ct, Recipe{}, dir / "one_thread", "segment");
  set_thread_count(0);
  EXPECT_EQ(read_label_map(dir / "one_thread/labels.nii.gz").data, ours.data);
  EXPECT_EQ(Recipe::load(dir / "one_thread/recipe.json").to_json(), recipe.to_json());
}

INSTANTIATE_TEST_SUITE_P(LeftOrRight, EnhancementPhantom, ::testing::Values(true, false),
                         [](const auto& info) { return info.param ? "LeftOnly" : "RightOnly"; });
