#include <gtest/gtest.h>

#include <map>

#include "heartmesh/error.h"
#include "heartmesh/parallel.h"
#include "heartmesh/phantom.h"
#include "helpers.h"

using namespace heartmesh;

TEST(Phantom, IntegrationMatchesTheClosedFormOfTheLvEllipsoid) {
  PhantomParams p;
  const auto vols = phantom_label_volumes(p);
  const Vec3 s = phantom_lv_semi_axes();
  const double lv = 4.0 / 3.0 * M_PI * s.x * s.y * s.z / 1000.0;
  EXPECT_NEAR(vols.at(kLV), lv, 0.002 * lv);
}

TEST(Phantom, LabelVolumesMatchTheAnalyticVolumesWithinOnePercent) {
  PhantomParams p;
  p.size = phantom_size("small");  // 1.4 mm voxels
  p.noise_hu = 0;
  const Phantom ph = make_phantom(p);
  const auto truth = phantom_label_volumes(p);
  std::map<int, double> counted;
  for (int16_t l : ph.labels.data) counted[l] += ph.labels.grid.voxel_volume() / 1000.0;
  for (int l = kLV; l <= kMyocardium; ++l) {
    ASSERT_GT(truth.at(l), 1.0) << label_name(l);
    EXPECT_NEAR(counted[l], truth.at(l), 0.01 * truth.at(l)) << label_name(l);
  }
  // Anatomically plausible blood volumes (mL).
  EXPECT_GT(truth.at(kLV), 60);
  EXPECT_LT(truth.at(kLV), 120);
  EXPECT_GT(truth.at(kRV), 40);
  int64_t bone = 0;
  for (int16_t l : ph.labels.data) bone += l == kBone;
  EXPECT_GT(double(bone) * ph.labels.grid.voxel_volume(), 50e3);
}

TEST(Phantom, CtHasTheClassesAndClutter) {
  PhantomParams p;
  p.size = phantom_size("tiny");
  const Phantom ph = make_phantom(p);
  std::map<int, int64_t> n;
  for (int16_t l : ph.labels.data) ++n[l];
  for (int l : {kLV, kRV, kLA, kRA, kAO, kPA, kMyocardium, kBone, kLung}) EXPECT_GT(n[l], 0) << label_name(l);
  // Mean HU per class near its nominal value (noise and blur blur the boundaries only).
  std::map<int, double> sum;
  for (size_t i = 0; i < ph.ct.data.size(); ++i) sum[ph.labels.data[i]] += ph.ct.data[i];
  EXPECT_NEAR(sum[kLV] / double(n[kLV]), p.hu_blood_left, 40);
  EXPECT_NEAR(sum[kLung] / double(n[kLung]), p.hu_lung, 60);
}

TEST(Phantom, NoiseIsIndependentOfThreadCount) {
  PhantomParams p;
  p.size = phantom_size("tiny");
  set_thread_count(1);
  const Phantom a = make_phantom(p);
  set_thread_count(0);
  const Phantom b = make_phantom(p);
  EXPECT_EQ(a.ct.data, b.ct.data);
  EXPECT_EQ(a.labels.data, b.labels.data);
}

TEST(Phantom, FromLabelsMapsLabelsToHu) {
  Grid g;
  g.size = {20, 20, 20};
  LabelMap lm(g);
  for (int64_t k = 0; k < 20; ++k)
    for (int64_t j = 0; j < 20; ++j)
      for (int64_t i = 0; i < 20; ++i) lm.at(i, j, k) = i < 10 ? 3 : 1;
  FromLabelsParams fp = mmwhs_ct_params();
  fp.noise_hu = 0;
  fp.blur_mm = 0;
  const Volume ct = ct_from_labels(lm, fp);
  EXPECT_FLOAT_EQ(ct.at(2, 5, 5), 380);
  EXPECT_FLOAT_EQ(ct.at(15, 5, 5), 110);
  parse_hu_table("1=100,3=500,default=-5", fp);
  const Volume ct2 = ct_from_labels(lm, fp);
  EXPECT_FLOAT_EQ(ct2.at(2, 5, 5), 500);
  EXPECT_THROW(parse_hu_table("1:100", fp), InvalidParameter);
}
