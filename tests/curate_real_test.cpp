// Curation on the real CT angiogram, judged against TotalSegmentator's reference masks.
#include <gtest/gtest.h>

#include "heartmesh/pipeline.h"
#include "helpers.h"
#include "reference_metrics.h"

using namespace heartmesh;
using namespace heartmesh::test;

TEST(CurateRealCt, DiscardsClutterAndKeepsTheHeartBloodPool) {
  HEARTMESH_REQUIRE_DATA(ct_path, "cta-chest/ct.nii.gz");
  HEARTMESH_REQUIRE_DATA(heart_path, "cta-chest/ref_heart.nii.gz");
  HEARTMESH_REQUIRE_DATA(aorta_path, "cta-chest/ref_aorta.nii.gz");
  HEARTMESH_REQUIRE_DATA(pa_path, "cta-chest/ref_pulmonary_artery.nii.gz");
  const Volume ct = read_volume(ct_path);
  TempDir dir;
  run_pipeline(ct, Recipe{}, dir.path, "segment");
  const LabelMap kept = read_label_map(dir / "curated_labels.nii.gz");
  const LabelMap heart = read_label_map(heart_path), aorta = read_label_map(aorta_path), pa = read_label_map(pa_path);
  const Grid& g = ct.grid;
  // Union of the references on the CT grid, dilated by 3 mm.
  const LabelMap ref = union_on_grid(g, {&heart, &aorta, &pa});
  const std::vector<double> to_ref = distances_to(ref);
  std::vector<char> dil(to_ref.size());
  for (size_t i = 0; i < dil.size(); ++i) dil[i] = to_ref[i] <= 3.0 + 1e-9;
  int64_t kept_n = 0, kept_inside = 0;
  for (size_t i = 0; i < kept.data.size(); ++i) {
    kept_n += kept.data[i] > 0;
    kept_inside += kept.data[i] > 0 && dil[i];
  }
  ASSERT_GT(kept_n, 0);
  if (const char* dbg = std::getenv("HEARTMESH_DEBUG_DIR")) {  // 1 kept inside, 2 kept outside, 3 reference only
    LabelMap d(g);
    for (size_t i = 0; i < d.data.size(); ++i) d.data[i] = kept.data[i] > 0 ? (dil[i] ? 1 : 2) : (ref.data[i] ? 3 : 0);
    write_label_map(d, std::filesystem::path(dbg) / "inside_debug.nii.gz");
    write_volume(ct, std::filesystem::path(dbg) / "ct.nii.gz");
  }
  const double inside = double(kept_inside) / double(kept_n);
  // Coverage: reference heart voxels brighter than 200 HU that the kept blood pool holds.
  const double coverage = bright_coverage(ct, kept, heart, 200);
  std::printf("kept %.1f mL, %.1f %% inside the dilated references, covers %.1f %% of heart voxels > 200 HU\n",
              double(kept_n) * g.voxel_volume() / 1000, 100 * inside, 100 * coverage);
  // Issue 3's goals: >= 95 % inside, >= 90 % coverage. The kept cluster alone (rho_clean 9.4) is
  // 753 mL and 90.2 % inside: the superior vena cava, brachiocephalic and pulmonary veins and the
  // arch vessels join through openings as wide as the chambers'. Without the vessels the
  // compartments leave out (veins, the aorta's branches) it is 690 mL, 97.5 % inside, 93.8 %.
  EXPECT_GE(inside, 0.95);
  EXPECT_GE(coverage, 0.90);
}
