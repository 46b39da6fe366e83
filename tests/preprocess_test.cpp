#include <gtest/gtest.h>

#include "heartmesh/error.h"
#include "heartmesh/preprocess.h"
#include "helpers.h"

using namespace heartmesh;
using namespace heartmesh::test;

TEST(Preprocess, CropKeepsPhysicalPositions) {
  const Grid g = cube_grid(20, 0.8, {5, -3, 2});
  Volume v(g);
  for (size_t i = 0; i < v.data.size(); ++i) v.data[i] = float(i);
  const Volume c = crop(v, {2, 12, 3, 9, 4, 20});
  EXPECT_EQ(c.grid.size, (std::array<int64_t, 3>{10, 6, 16}));
  EXPECT_EQ(c.at(0, 0, 0), v.at(2, 3, 4));
  const Vec3 a = c.grid.to_physical({1, 2, 3}), b = g.to_physical({3, 5, 7});
  EXPECT_NEAR(norm(a - b), 0, 1e-12);
  EXPECT_THROW(crop(v, {0, 30, 0, 5, 0, 5}), InvalidParameter);
}

TEST(Preprocess, ResampleKeepsTheFieldOfViewAndTheValues) {
  const Grid g = cube_grid(40, 0.5, {-10, -10, -10});
  const Volume v = ball_volume(g, {0, 0, 0}, 6, 400, 0);
  const Volume r = resample(v, 1.0);
  EXPECT_EQ(r.grid.size[0], 20);
  EXPECT_NEAR(r.grid.spacing.x, 1.0, 1e-12);
  // The outer corner of the field of view is unchanged.
  EXPECT_NEAR(r.grid.origin.x - 0.5, g.origin.x - 0.25, 1e-9);
  const Vec3 centre_idx = r.grid.to_index({0, 0, 0});
  EXPECT_GT(r.at(std::lround(centre_idx.x), std::lround(centre_idx.y), std::lround(centre_idx.z)), 390);
  EXPECT_THROW(resample(v, 0), InvalidParameter);
}

TEST(Preprocess, DenoisingLowersNoiseAndKeepsTheMean) {
  const Grid g = cube_grid(24, 1.0);
  Volume v(g);
  uint64_t x = 99;
  for (auto& f : v.data) {
    x = x * 6364136223846793005ULL + 1442695040888963407ULL;
    f = 100.f + float(int((x >> 33) % 200) - 100);
  }
  const auto stddev = [](const Volume& w) {
    double m = 0, s = 0;
    for (float f : w.data) m += f;
    m /= double(w.data.size());
    for (float f : w.data) s += (f - m) * (f - m);
    return std::make_pair(m, std::sqrt(s / double(w.data.size())));
  };
  const auto [m0, s0] = stddev(v);
  const auto [m1, s1] = stddev(gaussian_smooth(v, 1.0));
  const auto [m2, s2] = stddev(anisotropic_diffusion(v, 5));
  EXPECT_LT(s1, 0.5 * s0);
  EXPECT_LT(s2, 0.8 * s0);
  EXPECT_NEAR(m1, m0, 2);
  EXPECT_NEAR(m2, m0, 2);
}

// The Gaussian's impulse response: mass 1, centred, variance sigma^2 along each axis (anisotropic
// spacing), and a linear ramp is left unchanged away from the edges.
TEST(Preprocess, GaussianImpulseResponseHasUnitMassAndSigmaSquaredVariance) {
  Grid g;
  g.size = {41, 41, 41};
  g.spacing = {0.4, 0.5, 0.7};
  g.origin = {0, 0, 0};
  Volume v(g);
  v.at(20, 20, 20) = 1000;
  const double sigma = 1.2;
  const Volume s = gaussian_smooth(v, sigma);
  double mass = 0, m[3] = {0, 0, 0}, var[3] = {0, 0, 0};
  for (int64_t k = 0; k < 41; ++k)
    for (int64_t j = 0; j < 41; ++j)
      for (int64_t i = 0; i < 41; ++i) {
        const double f = s.at(i, j, k) / 1000.0;
        const double x[3] = {(i - 20) * 0.4, (j - 20) * 0.5, (k - 20) * 0.7};
        mass += f;
        for (int a = 0; a < 3; ++a) {
          m[a] += f * x[a];
          var[a] += f * x[a] * x[a];
        }
      }
  EXPECT_NEAR(mass, 1.0, 1e-5);
  for (int a = 0; a < 3; ++a) {
    EXPECT_NEAR(m[a], 0.0, 1e-6);
    EXPECT_NEAR(var[a], sigma * sigma, 0.03 * sigma * sigma) << "axis " << a;  // truncation at 3 sigma and sampling
  }
  Volume ramp(g);
  for (int64_t k = 0; k < 41; ++k)
    for (int64_t j = 0; j < 41; ++j)
      for (int64_t i = 0; i < 41; ++i) ramp.at(i, j, k) = static_cast<float>(2.0 * i - 3.0 * j + 0.5 * k);
  const Volume rs = gaussian_smooth(ramp, sigma);
  for (int64_t k = 8; k < 33; k += 6)
    for (int64_t j = 8; j < 33; j += 6)
      for (int64_t i = 10; i < 31; i += 5) EXPECT_NEAR(rs.at(i, j, k), ramp.at(i, j, k), 1e-3);
}

TEST(Preprocess, CombinedStepsCropThenResampleThenDenoise) {
  const Grid g = cube_grid(40, 0.5, {-10, -10, -10});
  const Volume v = ball_volume(g, {0, 0, 0}, 6, 400, 0);
  PreprocessParams p;
  p.crop = std::array<int64_t, 6>{4, 36, 4, 36, 4, 36};
  p.spacing_mm = 1.0;
  p.gaussian_mm = 0.5;
  const Volume out = preprocess(v, p);
  EXPECT_EQ(out.grid.size, (std::array<int64_t, 3>{16, 16, 16}));
  EXPECT_NEAR(out.grid.spacing.x, 1.0, 1e-12);
  const Vec3 c = out.grid.to_index({0, 0, 0});
  EXPECT_GT(out.at(std::lround(c.x), std::lround(c.y), std::lround(c.z)), 380);
}
