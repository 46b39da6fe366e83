// The pipeline on scans of other kinds (tools/variants.h), in their quick versions: each variant
// made from ../shared/data, run to its segmentation, judged against its exact truth with
// heartmesh::evaluate and checked by the plausibility check. bench/variants.sh runs the full-size
// versions and prints the table.
#include <gtest/gtest.h>

#include <fstream>
#include <optional>
#include <set>

#include <nlohmann/json.hpp>

#include "heartmesh/error.h"
#include "heartmesh/evaluate.h"
#include "heartmesh/pipeline.h"
#include "heartmesh/plausibility.h"
#include "heartmesh/preprocess.h"
#include "heartmesh/valves.h"
#include "helpers.h"
#include "variants.h"

using namespace heartmesh;
using heartmesh::test::TempDir;

namespace {

struct Outcome {
  Evaluation eval;
  Plausibility plausibility;
  std::vector<std::string> notes;  ///< what reading the scan changed (a DICOM series resampled)
  nlohmann::json without_artery;   ///< the summary's segmentation.read_without_artery
};

/// The variant's CT; a DICOM variant's series is written and read back through the reader.
Volume read_scan(const variants::Scan& s, const TempDir& dir, std::vector<std::string>& notes) {
  if (!s.dicom) return s.ct;
  write_dicom_series(s.dicom->slices, dir / "dicom", {}, s.dicom->positions);
  return read_volume(dir / "dicom", &notes);
}

Outcome run_variant(const variants::VariantDef& v, const std::filesystem::path& data, const TempDir& dir) {
  const variants::Scan s = variants::make(v, data, /*small=*/true);
  Outcome o;
  run_pipeline(read_scan(s, dir, o.notes), Recipe{}, dir / "run", "segment");
  const LabelMap ours = read_label_map(dir / "run/labels.nii.gz");
  if (s.ref_aorta) {
    EvaluateOptions opt;
    opt.ct = &*s.ref_ct;
    opt.min_hu = 250;  // the contrast-bright part of the references
    evaluate_mask(ours, *s.ref_aorta, kAO, opt, o.eval);
    evaluate_mask(ours, *s.ref_pa, kPA, opt, o.eval);
  } else {
    evaluate_against(ours, s.truth, reference_mapping("heartmesh"), {}, o.eval);
  }
  // The run's reading of the contrast (which sides it found enhanced) is in its recipe.
  const Recipe r = Recipe::load(dir / "run/recipe.json");
  o.plausibility = check_plausibility(ours, r.segment.enhanced.value_or(EnhancedSides::kBoth));
  nlohmann::json summary;
  std::ifstream(dir / "run/summary.json") >> summary;
  o.without_artery = summary["segmentation"]["read_without_artery"];
  return o;
}

std::string describe(const Outcome& o) {
  std::string s;
  for (int l = kLV; l <= kPA; ++l) {
    const auto& a = o.eval.compartments[static_cast<size_t>(l)];
    char b[64];
    std::snprintf(b, sizeof b, " %s %.3f", std::string(label_name(l)).c_str(), a.dice());
    s += b;
  }
  for (const auto& w : o.notes) s += "; " + w;
  for (const auto& w : o.plausibility.warnings()) s += "; " + w;
  return s;
}

/// The variant run and judged, printed on one line; unset (with the reason) when its source is
/// absent.
std::optional<Outcome> run_named(const std::string& name, const TempDir& dir, std::string& skipped) {
  const std::filesystem::path data = test::shared_data("");
  const variants::VariantDef& v = variants::find(name);
  if (data.empty() || !variants::source_present(v, data)) {
    skipped = "the shared data for " + name + " is absent (expected in ../shared/data): skipped";
    return std::nullopt;
  }
  Outcome o = run_variant(v, data, dir);
  std::printf("%s:%s\n", name.c_str(), describe(o).c_str());
  return o;
}

std::string test_name(const ::testing::TestParamInfo<std::string>& info) {
  std::string n = info.param;
  std::replace(n.begin(), n.end(), '-', '_');
  return n;
}

class Variant : public ::testing::TestWithParam<std::string> {};

}  // namespace

// Variants the pipeline handles: every truth compartment at the variant's Dice, none named wrongly,
// every compartment the variant removed reported absent (not enhanced, where the variant left its
// blood dim), and the model plausible.
TEST_P(Variant, EveryCompartmentIsFoundAndNamedRightOrReportedAbsent) {
  const variants::VariantDef& v = variants::find(GetParam());
  TempDir dir;
  std::string skipped;
  const auto run = run_named(v.name, dir, skipped);
  if (!run) GTEST_SKIP() << skipped;
  const Outcome& o = *run;
  EXPECT_TRUE(o.eval.misnamed().empty()) << describe(o);
  for (int l = kLV; l <= kPA; ++l) {
    const auto& a = o.eval.compartments[static_cast<size_t>(l)];
    const bool removed = std::find(v.absent.begin(), v.absent.end(), l) != v.absent.end();
    if (removed) {
      EXPECT_EQ(a.ours, 0) << label_name(l) << " was removed by the variant but named";
      EXPECT_EQ(o.plausibility.status[static_cast<size_t>(l)].kind,
                v.kind == "contrast" ? CompartmentStatus::kNotEnhanced : CompartmentStatus::kAbsent)
          << label_name(l);
    } else if (a.in_reference) {
      EXPECT_GE(a.dice(), v.min_dice) << label_name(l);
    }
  }
  EXPECT_TRUE(o.plausibility.implausible.empty()) << describe(o);
  // A side is read without its artery only where the variant removed the artery.
  for (const auto& a : o.without_artery) {
    const int16_t l = a.get<std::string>() == "AO" ? kAO : kPA;
    EXPECT_NE(std::find(v.absent.begin(), v.absent.end(), l), v.absent.end()) << "read without " << a;
  }
  // A DICOM series that is not a regular stack is resampled, and the reader says so.
  EXPECT_EQ(o.notes.size(), v.name.find("dicom") != std::string::npos ? 1u : 0u) << describe(o);
}

INSTANTIATE_TEST_SUITE_P(Variants, Variant,
                         ::testing::Values("A-base", "B-base", "A-separate-pools", "A-thick-slices", "A-anisotropic",
                                           "A-cardiac-fov", "A-z-gradient", "A-dilated", "A-small-heart", "A-flipped",
                                           "A-oblique", "A-padded", "A-dicom-tilt", "A-dicom-uneven", "A-pacing-lead",
                                           "A-valve-prosthesis", "A-chest-bone", "A-left-svc", "A-left-only",
                                           "A-right-phase", "A-saline-chaser", "A-no-aorta", "R-base", "R-flipped",
                                           "R-padded", "R-cardiac-fov", "R-venous-phase"),
                         test_name);

class VariantNotYetHandled : public ::testing::TestWithParam<std::string> {};

// Variants the pipeline does not yet name right (issue 19): the model must not be a confident
// wrong one. The plausibility check marks it (partial or implausible), so the CLI exits with
// kExitPartialOrImplausible and the summary says why.
TEST_P(VariantNotYetHandled, AWrongModelIsMarkedByThePlausibilityCheck) {
  TempDir dir;
  std::string skipped;
  const auto run = run_named(GetParam(), dir, skipped);
  if (!run) GTEST_SKIP() << skipped;
  EXPECT_FALSE(run->plausibility.warnings().empty()) << describe(*run);
}

INSTANTIATE_TEST_SUITE_P(Variants, VariantNotYetHandled, ::testing::Values("C-fine", "A-apex-cut", "R-thick-slices"),
                         test_name);

// A series the reader cannot place right (a missing slice) is refused with one line naming it,
// before anything is computed.
TEST(Variants, ADicomSeriesWithAMissingSliceIsRefused) {
  const std::filesystem::path data = test::shared_data("");
  const variants::VariantDef& v = variants::find("A-dicom-missing-slice");
  if (data.empty() || !variants::source_present(v, data)) GTEST_SKIP() << "the shared data is absent: skipped";
  ASSERT_FALSE(v.refused.empty());
  TempDir dir;
  const variants::Scan s = variants::make(v, data, /*small=*/true);
  std::vector<std::string> notes;
  try {
    read_scan(s, dir, notes);
    ADD_FAILURE() << "the series was read";
  } catch (const InvalidInput& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find(v.refused), std::string::npos) << what;
    EXPECT_EQ(what.find('\n'), std::string::npos) << what;
  }
}

TEST(Variants, EveryVariantHasADistinctNameAndASourceInTheData) {
  std::set<std::string> names;
  for (const auto& v : variants::all()) {
    EXPECT_TRUE(names.insert(v.name).second) << v.name;
    EXPECT_NE(std::string("ABCR").find(v.name[0]), std::string::npos) << v.name;
    EXPECT_FALSE(v.description.empty());
  }
  EXPECT_GE(names.size(), 12u);
  EXPECT_THROW(variants::find("no-such-variant"), InvalidParameter);
}

// The label maps hold the blood pools and the LV's myocardium only; the variants add what a CT
// shows around them: the RV's free wall as myocardium (the step-7 principle reads it: the valve
// lies where the muscle ends) and fat beyond the thin walls of the atria and the great arteries.
TEST(Variants, TheRvHasAMuscleWallAndTheArteriesFatAroundThem) {
  const std::filesystem::path data = test::shared_data("");
  const variants::VariantDef& v = variants::find("A-base");
  if (data.empty() || !variants::source_present(v, data)) GTEST_SKIP() << "the shared data is absent: skipped";
  const variants::Scan s = variants::make(v, data, /*small=*/true);
  ASSERT_TRUE(s.ct.grid.same_geometry(s.truth.grid));
  LabelMap rv(s.truth.grid), pa(s.truth.grid);
  for (size_t x = 0; x < s.truth.data.size(); ++x)
    rv.data[x] = s.truth.data[x] == kRV, pa.data[x] = s.truth.data[x] == kPA;
  const Volume to_rv = distance_to_mask(rv), to_pa = distance_to_mask(pa), to_any = distance_to_mask(s.truth);
  double wall = 0, fat = 0;
  int64_t n_wall = 0, n_fat = 0;
  for (size_t x = 0; x < s.truth.data.size(); ++x) {
    if (s.truth.data[x] != 0) continue;
    if (to_rv.data[x] >= 1.5 && to_rv.data[x] <= 2.5 && to_any.data[x] >= 1.5) wall += s.ct.data[x], ++n_wall;
    if (to_pa.data[x] >= 3 && to_pa.data[x] <= 6 && to_any.data[x] >= 3 && to_rv.data[x] > 8)
      fat += s.ct.data[x], ++n_fat;
  }
  ASSERT_GT(n_wall, 1000);
  ASSERT_GT(n_fat, 1000);
  EXPECT_GT(wall / double(n_wall), 80.0);  // myocardium, 110 HU before the blur and noise
  EXPECT_LT(fat / double(n_fat), -50.0);   // fat, -100 HU
}

// Two compartments' blood meets only at a valve: where the label map's LV and RV, or its aorta
// and the RV's outflow tract, touch, the variant's CT shows a wall between them.
TEST(Variants, PoolsMeetOnlyAtTheValves) {
  const std::filesystem::path data = test::shared_data("");
  const variants::VariantDef& v = variants::find("A-base");
  if (data.empty() || !variants::source_present(v, data)) GTEST_SKIP() << "the shared data is absent: skipped";
  const variants::Scan s = variants::make(v, data, /*small=*/true);
  const Grid& g = s.truth.grid;
  double at_valves = 0, elsewhere = 0;
  int64_t n_valves = 0, n_elsewhere = 0;
  for (int64_t k = 0; k + 1 < g.size[2]; ++k)
    for (int64_t j = 0; j + 1 < g.size[1]; ++j)
      for (int64_t i = 0; i + 1 < g.size[0]; ++i)
        for (const auto& [di, dj, dk] : {std::array<int64_t, 3>{1, 0, 0}, {0, 1, 0}, {0, 0, 1}}) {
          const int16_t a = s.truth.at(i, j, k), b = s.truth.at(i + di, j + dj, k + dk);
          if (!is_compartment(a) || !is_compartment(b) || a == b) continue;
          const double hu = 0.5 * (s.ct.at(i, j, k) + s.ct.at(i + di, j + dj, k + dk));
          if (joined_by_a_valve(a, b)) {
            at_valves += hu, ++n_valves;
          } else {
            elsewhere += hu, ++n_elsewhere;
          }
        }
  ASSERT_GT(n_valves, 100);
  ASSERT_GT(n_elsewhere, 50);
  EXPECT_GT(at_valves / double(n_valves), 300.0);     // blood (380 HU) on both sides
  EXPECT_LT(elsewhere / double(n_elsewhere), 150.0);  // the wall (40 HU), blurred against blood
}
