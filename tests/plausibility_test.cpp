// The plausibility check (src/check/plausibility.cpp) on the phantom's truth and on label maps
// changed in one known way each.
#include <gtest/gtest.h>

#include "heartmesh/phantom.h"
#include "heartmesh/plausibility.h"
#include "heartmesh/preprocess.h"
#include "helpers.h"

using namespace heartmesh;

namespace {

/// The phantom's truth, compartments only (myocardium and clutter cleared).
LabelMap phantom_compartments() {
  PhantomParams p;
  p.size = phantom_size("small");
  LabelMap m = make_phantom(p).labels;
  for (auto& l : m.data)
    if (!is_compartment(l)) l = 0;
  return m;
}

bool has_finding(const Plausibility& p, const std::string& check) {
  for (const auto& f : p.implausible)
    if (f.check == check) return true;
  return false;
}

}  // namespace

TEST(Plausibility, ThePhantomsTruthIsWholeAndPlausible) {
  const Plausibility p = check_plausibility(phantom_compartments());
  for (int l = kLV; l <= kPA; ++l) EXPECT_NE(p.status[static_cast<size_t>(l)].kind, CompartmentStatus::kAbsent);
  EXPECT_FALSE(p.partial());
  EXPECT_TRUE(p.implausible.empty()) << (p.implausible.empty() ? "" : p.implausible[0].message);
  EXPECT_TRUE(p.warnings().empty());
  EXPECT_EQ(p.to_json()["compartments"]["LV"]["status"], "found");
}

TEST(Plausibility, AnAbsentCompartmentMakesThePartialModelSaySo) {
  LabelMap m = phantom_compartments();
  for (auto& l : m.data)
    if (l == kAO) l = 0;
  const Plausibility p = check_plausibility(m);
  EXPECT_EQ(p.status[kAO].kind, CompartmentStatus::kAbsent);
  EXPECT_TRUE(p.partial());
  ASSERT_EQ(p.warnings().size(), 1u);
  EXPECT_EQ(p.warnings()[0].rfind("AO is absent", 0), 0u) << p.warnings()[0];
}

TEST(Plausibility, TheSideNotEnhancedIsReportedSoInOneLine) {
  LabelMap m = phantom_compartments();
  for (auto& l : m.data)
    if (is_compartment(l) && !is_left(l)) l = 0;
  const Plausibility p = check_plausibility(m, EnhancedSides::kLeft, 150.0);
  for (int16_t l : {kRV, kRA, kPA}) EXPECT_EQ(p.status[static_cast<size_t>(l)].kind, CompartmentStatus::kNotEnhanced);
  for (int16_t l : {kLV, kLA, kAO}) {
    EXPECT_NE(p.status[static_cast<size_t>(l)].kind, CompartmentStatus::kAbsent);
    EXPECT_NE(p.status[static_cast<size_t>(l)].kind, CompartmentStatus::kNotEnhanced);
  }
  EXPECT_TRUE(p.partial());
  EXPECT_TRUE(p.implausible.empty()) << p.implausible[0].message;
  ASSERT_EQ(p.warnings().size(), 1u);
  EXPECT_EQ(p.warnings()[0],
            "RV, RA, PA not enhanced: the model holds the left heart only; the right heart's blood (about 150.0 HU) "
            "is dimmer than the blood-pool isovalue");
  const auto j = p.to_json();
  EXPECT_EQ(j["enhanced"], "left");
  EXPECT_EQ(j["compartments"]["RA"]["status"], "not enhanced");
  // Read as both sides enhanced, the same map lacks its right heart: absent, and the left
  // heart's side of the layout checks has nothing to compare with.
  const Plausibility both = check_plausibility(m);
  EXPECT_EQ(both.status[kRV].kind, CompartmentStatus::kAbsent);
  EXPECT_EQ(both.warnings().size(), 3u);
}

TEST(Plausibility, AChamberCutByTheScansBorderIsNamedWithThatBorder) {
  // Crop the phantom just above the LV's lowest slice: the LV, and whatever else reaches that
  // far down, touch the grid's first or last slice, whichever is inferior in patient axes.
  const LabelMap full = phantom_compartments();
  int64_t k_lv_low = -1, k_lv_high = -1;
  for (int64_t k = 0; k < full.grid.size[2]; ++k)
    for (int64_t j = 0; j < full.grid.size[1]; ++j)
      for (int64_t i = 0; i < full.grid.size[0]; ++i)
        if (full.at(i, j, k) == kLV) {
          if (k_lv_low < 0) k_lv_low = k;
          k_lv_high = k;
        }
  ASSERT_GT(k_lv_high, k_lv_low + 10);
  const bool k_up = full.grid.direction(2, 2) > 0;  // slices run towards the head
  const int64_t cut = k_up ? k_lv_low + 8 : k_lv_high - 8;
  const int64_t k0 = k_up ? cut : 0, k1 = k_up ? full.grid.size[2] : cut + 1;
  const LabelMap m = crop(full, {0, full.grid.size[0], 0, full.grid.size[1], k0, k1});
  const Plausibility p = check_plausibility(m);
  ASSERT_EQ(p.status[kLV].kind, CompartmentStatus::kCutByFieldOfView);
  EXPECT_EQ(p.status[kLV].borders, std::vector<std::string>{"inferior"});
  EXPECT_TRUE(p.partial());
  bool said = false;
  for (const auto& w : p.warnings())
    said |= w == "LV is cut by the field of view (inferior border): the model holds part of it";
  EXPECT_TRUE(said);
}

TEST(Plausibility, SwappedNamesAndClutterInAChamberAreImplausible) {
  // LV and RV swapped: the layout check sees the "LV" right of the "RV".
  LabelMap m = phantom_compartments();
  for (auto& l : m.data) l = l == kLV ? int16_t(kRV) : (l == kRV ? int16_t(kLV) : l);
  EXPECT_TRUE(has_finding(check_plausibility(m), "layout"));
  // A slab of "LV" 250 mm away (bone taken for blood): the chambers' extent, and the LV's volume
  // against the RV's, are no heart's.
  LabelMap c = phantom_compartments();
  Grid g = c.grid;
  g.size[0] += static_cast<int64_t>(250 / g.spacing.x);
  LabelMap wide(g);
  for (int64_t k = 0; k < c.grid.size[2]; ++k)
    for (int64_t j = 0; j < c.grid.size[1]; ++j) {
      for (int64_t i = 0; i < c.grid.size[0]; ++i) wide.at(i, j, k) = c.at(i, j, k);
      for (int64_t i = g.size[0] - 60; i < g.size[0] - 1; ++i) wide.at(i, j, k) = kLV;
    }
  const Plausibility p = check_plausibility(wide);
  EXPECT_TRUE(has_finding(p, "extent"));
  EXPECT_TRUE(has_finding(p, "ratio"));
  EXPECT_FALSE(p.warnings().empty());
}

TEST(Plausibility, AnAtriumThatDoesNotOpenIntoItsVentricleIsImplausible) {
  // A gap of two voxels between the LA and the LV (the LA's voxels next to the LV cleared): both
  // are still found, but no atrioventricular valve joins them.
  const LabelMap full = phantom_compartments();
  LabelMap m = full;
  const Grid& g = full.grid;
  const auto lv_near = [&](int64_t i, int64_t j, int64_t k) {
    for (int64_t dk = -2; dk <= 2; ++dk)
      for (int64_t dj = -2; dj <= 2; ++dj)
        for (int64_t di = -2; di <= 2; ++di) {
          const int64_t a = i + di, b = j + dj, c = k + dk;
          if (a >= 0 && b >= 0 && c >= 0 && a < g.size[0] && b < g.size[1] && c < g.size[2] && full.at(a, b, c) == kLV)
            return true;
        }
    return false;
  };
  int64_t cleared = 0;
  for (int64_t k = 0; k < g.size[2]; ++k)
    for (int64_t j = 0; j < g.size[1]; ++j)
      for (int64_t i = 0; i < g.size[0]; ++i)
        if (full.at(i, j, k) == kLA && lv_near(i, j, k)) {
          m.at(i, j, k) = 0;
          ++cleared;
        }
  ASSERT_GT(cleared, 0);
  const Plausibility p = check_plausibility(m);
  EXPECT_EQ(p.status[kLA].kind, CompartmentStatus::kFound);
  ASSERT_TRUE(has_finding(p, "connection"));
  bool said = false;
  for (const auto& w : p.warnings()) said |= w.rfind("LA does not touch LV", 0) == 0;
  EXPECT_TRUE(said);
  EXPECT_FALSE(has_finding(check_plausibility(full), "connection"));
}

// A great artery that does not rise above its ventricle: the aorta's voxels above the LV's
// highest voxel cleared (what is left is the descending aorta beside the heart), as when the LV
// of a heart without an aorta in view was named the aorta.
TEST(Plausibility, AnArteryThatDoesNotRiseAboveItsVentricleIsImplausible) {
  LabelMap m = phantom_compartments();
  const Grid& g = m.grid;
  double lv_top = -1e300;
  for (int64_t k = 0; k < g.size[2]; ++k)
    for (int64_t j = 0; j < g.size[1]; ++j)
      for (int64_t i = 0; i < g.size[0]; ++i)
        if (m.at(i, j, k) == kLV) lv_top = std::max(lv_top, g.to_physical({double(i), double(j), double(k)}).z);
  int64_t left = 0;
  for (int64_t k = 0; k < g.size[2]; ++k)
    for (int64_t j = 0; j < g.size[1]; ++j)
      for (int64_t i = 0; i < g.size[0]; ++i)
        if (m.at(i, j, k) == kAO) {
          if (g.to_physical({double(i), double(j), double(k)}).z >= lv_top)
            m.at(i, j, k) = 0;
          else
            ++left;
        }
  ASSERT_GT(left, 0) << "the phantom's aorta should reach below the LV's top";
  const Plausibility p = check_plausibility(m);
  bool said = false;
  for (const auto& f : p.implausible)
    said |= f.check == "layout" && f.message.find("AO does not reach above LV") == 0 && f.subject == kAO;
  EXPECT_TRUE(said);
  EXPECT_TRUE(check_plausibility(phantom_compartments()).implausible.empty());
}

// The atria lie below the great arteries' highest parts. The phantom's aorta given to its LA (as
// a heart read without its aorta whose arch went to the atrium): the LA reaches above the PA, the
// one artery left, and the check says so.
TEST(Plausibility, AnAtriumReachingAboveTheGreatArteriesIsImplausible) {
  LabelMap m = phantom_compartments();
  for (auto& v : m.data)
    if (v == kAO) v = kLA;
  const Plausibility p = check_plausibility(m);
  bool said = false;
  for (const auto& f : p.implausible)
    said |= f.check == "layout" && f.message.find("LA reaches above the great arteries") == 0;
  EXPECT_TRUE(said) << p.to_json().dump();
  for (const auto& f : check_plausibility(phantom_compartments()).implausible) ADD_FAILURE() << f.message;
}
