#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <gtest/gtest.h>

#include <functional>
#include <random>

#include "heartmesh/curate.h"
#include "heartmesh/error.h"
#include "heartmesh/flow.h"
#include "heartmesh/parallel.h"
#include "heartmesh/surface.h"
#include "helpers.h"

using namespace heartmesh;
using namespace heartmesh::test;

namespace {

double capsule(const Vec3& p, const Vec3& a, const Vec3& b, double r) {
  const Vec3 u = b - a;
  const double s = std::clamp(dot(p - a, u) / norm2(u), 0.0, 1.0);
  return norm(p - (a + u * s)) - r;
}

/// Volume (mL) of the cluster holding the maximum nearest to point p.
int32_t cluster_near(const FlowComplex& fc, const Clustering& c, const Vec3& p) {
  double best = 1e300;
  int32_t m = -1;
  for (size_t i = 0; i < fc.maxima.size(); ++i)
    if (fc.maxima[i].in && norm(fc.maxima[i].center - p) < best) {
      best = norm(fc.maxima[i].center - p);
      m = int32_t(i);
    }
  return c.cluster_of[size_t(m)];
}

}  // namespace

TEST(FlowPredicate, AgreesWithHighPrecisionCircumcentres) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> U(-1, 1);
  int checked = 0;
  for (int it = 0; it < 20000; ++it) {
    const Vec3 a{U(rng), U(rng), U(rng)}, b{U(rng), U(rng), U(rng)}, c{U(rng), U(rng), U(rng)},
        v{U(rng), U(rng), U(rng)};
    // Circumcentre in long double; which side of plane abc is it, relative to v?
    using L = long double;
    const L ux = b.x - a.x, uy = b.y - a.y, uz = b.z - a.z, vx = c.x - a.x, vy = c.y - a.y, vz = c.z - a.z,
            wx = v.x - a.x, wy = v.y - a.y, wz = v.z - a.z;
    const auto crs = [](L x1, L y1, L z1, L x2, L y2, L z2, L out[3]) {
      out[0] = y1 * z2 - z1 * y2;
      out[1] = z1 * x2 - x1 * z2;
      out[2] = x1 * y2 - y1 * x2;
    };
    L vw[3], wu[3], uv[3];
    crs(vx, vy, vz, wx, wy, wz, vw);
    crs(wx, wy, wz, ux, uy, uz, wu);
    crs(ux, uy, uz, vx, vy, vz, uv);
    const L den = 2 * (ux * vw[0] + uy * vw[1] + uz * vw[2]);
    if (std::fabs(static_cast<double>(den)) < 1e-3) continue;  // skip near-flat tetrahedra
    const L n2u = ux * ux + uy * uy + uz * uz, n2v = vx * vx + vy * vy + vz * vz, n2w = wx * wx + wy * wy + wz * wz;
    L cc[3];
    for (int k = 0; k < 3; ++k) cc[k] = (n2u * vw[k] + n2v * wu[k] + n2w * uv[k]) / den;
    // side of the circumcentre and of v with respect to plane abc (normal uv)
    const L side_c = cc[0] * uv[0] + cc[1] * uv[1] + cc[2] * uv[2];
    const L side_v = wx * uv[0] + wy * uv[1] + wz * uv[2];
    const L margin = std::fabs(side_c) / std::sqrt(uv[0] * uv[0] + uv[1] * uv[1] + uv[2] * uv[2]);
    if (margin < 1e-9) continue;
    const bool expected = (side_c > 0) != (side_v > 0);
    ASSERT_EQ(flows_across(a, b, c, v), expected) << "iteration " << it;
    ++checked;
  }
  EXPECT_GT(checked, 15000);
}

TEST(FlowPredicate, FilteredTestAgreesWithCgalsExactPredicateOnDegenerateInput) {
  // Grid points (many cospherical and coplanar quadruples: the exact fallback decides those),
  // points on a sphere (cospherical up to rounding) and random points, against CGAL's exact
  // Side_of_bounded_sphere_3 directly.
  using Kx = CGAL::Exact_predicates_inexact_constructions_kernel;
  const auto side = Kx().side_of_bounded_sphere_3_object();
  const auto exact = [&](const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& v) {
    return side(Kx::Point_3(a.x, a.y, a.z), Kx::Point_3(b.x, b.y, b.z), Kx::Point_3(c.x, c.y, c.z),
                Kx::Point_3(v.x, v.y, v.z)) == CGAL::ON_BOUNDED_SIDE;
  };
  std::mt19937_64 rng(11);
  std::uniform_int_distribution<int> G(0, 3);
  std::uniform_real_distribution<double> U(-1, 1);
  int inside = 0;
  for (int it = 0; it < 60000; ++it) {
    Vec3 x[4];
    for (auto& y : x) {
      if (it % 3 == 0)
        y = {0.5 * G(rng), 0.5 * G(rng), 0.5 * G(rng)};
      else if (it % 3 == 1)
        y = normalized(Vec3{U(rng), U(rng), U(rng)}) * 7.3 + Vec3{100, -40, 12};
      else
        y = {U(rng), U(rng), U(rng)};
    }
    if (norm2(cross(x[1] - x[0], x[2] - x[0])) == 0) continue;  // collinear: not a face
    const bool f = flows_across(x[0], x[1], x[2], x[3]);
    ASSERT_EQ(f, exact(x[0], x[1], x[2], x[3])) << "iteration " << it;
    inside += f;
  }
  EXPECT_GT(inside, 1000);
}

TEST(Flow, GridAlignedCosphericalSamplesDoNotBreakIt) {
  SurfaceMesh s;
  for (int i = 0; i < 7; ++i)
    for (int j = 0; j < 7; ++j)
      for (int k = 0; k < 7; ++k) {
        s.vertices.push_back({double(i), double(j), double(k)});
        s.normals.push_back(normalized(Vec3{i - 3.0, j - 3.0, k - 3.0 + 1e-3}));
      }
  const FlowComplex fc = build_flow(s);
  EXPECT_GT(fc.tets.size(), 6u * 6 * 6);
  double vol = 0;
  for (double v : fc.volume) {
    EXPECT_GT(v, 0);
    vol += v;
  }
  EXPECT_NEAR(vol, 216.0, 1e-9);
  EXPECT_FALSE(fc.maxima.empty());
  // Every tetrahedron with a manifold has a valid one; at most every tet is claimed once.
  for (int32_t m : fc.manifold) EXPECT_LT(m, int32_t(fc.maxima.size()));
}

TEST(Flow, TwoBallsJoinedByACylinderSeparateBelowRoverRAndMergeAbove) {
  const double R = 10, r = 2.5;  // R / r = 4
  const Vec3 c1{-16, 0, 0}, c2{16, 0, 0};
  const Grid g = box_grid({-30, -14, -14}, {30, 14, 14}, 0.5);
  const SurfaceMesh s = implicit_surface(g, [&](const Vec3& p) {
    return std::min({norm(p - c1) - R, norm(p - c2) - R, capsule(p, c1, c2, r)});
  });
  const FlowComplex fc = build_flow(s);
  double hmax = 0;
  for (const auto& m : fc.maxima)
    if (m.in) hmax = std::max(hmax, m.h);
  EXPECT_NEAR(hmax, R, 0.05 * R);
  const ManifoldHierarchy h(fc);
  const Clustering low = h.cluster(0.6 * R / r), high = h.cluster(1.6 * R / r);
  EXPECT_NE(cluster_near(fc, low, c1), cluster_near(fc, low, c2));
  EXPECT_EQ(cluster_near(fc, high, c1), cluster_near(fc, high, c2));
  // The saddle between the two balls' clusters is about r.
  const double ball = 4.0 / 3.0 * M_PI * R * R * R;
  ASSERT_GE(low.clusters.size(), 2u);
  EXPECT_NEAR(low.clusters[1].volume, ball, 0.15 * ball);
  // should_merge is the documented rule: bigger rho merges more.
  EXPECT_TRUE(should_merge(10, 8, 2.5, 4.0));
  EXPECT_FALSE(should_merge(10, 8, 2.5, 3.9));
}

TEST(Flow, BallLosesAThinTubeBelowRoverR) {
  const double R = 10, r = 1.5;
  const Grid g = box_grid({-13, -13, -13}, {40, 13, 13}, 0.4);
  const SurfaceMesh s = implicit_surface(g, [&](const Vec3& p) {
    return std::min(norm(p) - R, capsule(p, {0, 0, 0}, {36, 0, 0}, r));
  });
  const FlowComplex fc = build_flow(s);
  const Clustering c = ManifoldHierarchy(fc).cluster(0.5 * R / r);
  const int32_t ball = cluster_near(fc, c, {0, 0, 0});
  const int32_t tube_end = cluster_near(fc, c, {30, 0, 0});
  EXPECT_NE(ball, tube_end);
  const double vb = 4.0 / 3.0 * M_PI * R * R * R;
  EXPECT_NEAR(c.clusters[size_t(ball)].volume, vb, 0.1 * vb);
}

TEST(Flow, TaperingTubeDoesNotChainIntoTheBall) {
  // A tube tapering in many small steps from 6 mm to 1.2 mm radius: each step is a shallow pass,
  // so edge-by-edge merging would chain it all in; cluster-by-cluster keeps the ball's hmax.
  const double R = 10, rho = 3;
  const Grid g = box_grid({-13, -13, -13}, {60, 13, 13}, 0.4);
  const auto tube = [](const Vec3& p) {
    double d = 1e300;
    for (int s = 0; s < 12; ++s) {
      const double x0 = 5 + 4.5 * s, rr = 6.0 * std::pow(0.2, s / 11.0);
      d = std::min(d, capsule(p, {x0, 0, 0}, {x0 + 4.5, 0, 0}, rr));
    }
    return d;
  };
  const SurfaceMesh s = implicit_surface(g, [&](const Vec3& p) { return std::min(norm(p) - R, tube(p)); });
  const FlowComplex fc = build_flow(s);
  const Clustering c = ManifoldHierarchy(fc).cluster(rho);
  const int32_t ball = cluster_near(fc, c, {0, 0, 0});
  // Where the tube is thinner than R / rho / 1.5 it must not belong to the ball's cluster.
  for (size_t m = 0; m < fc.maxima.size(); ++m) {
    const auto& M = fc.maxima[m];
    if (!M.in || M.center.x < 50) continue;  // radius < 1.9 mm there
    EXPECT_NE(c.cluster_of[m], ball) << "maximum at x = " << M.center.x << " chained into the ball";
  }
}

TEST(Flow, OpenSurfaceStillGetsCorrectInOutMarks) {
  // A ball cut by the volume's box: the surface is open where it meets the box.
  const double R = 10;
  const Grid g = box_grid({-12, -12, -5}, {12, 12, 12}, 0.5);
  const SurfaceMesh s = implicit_surface(g, [&](const Vec3& p) { return norm(p) - R; });
  ASSERT_GT(check_surface(s).boundary_edges, 0);
  const FlowComplex fc = build_flow(s);
  double in_vol = 0;
  for (const auto& m : fc.maxima) {
    if (m.in) {
      in_vol += m.volume;
      EXPECT_LT(norm(m.center), R + 0.5);
    }
  }
  // The part of the ball above z = -5: cap volume formula.
  const double hcap = R + 5;
  const double part = M_PI * hcap * hcap * (3 * R - hcap) / 3.0;
  EXPECT_NEAR(in_vol, part, 0.05 * part);
}

TEST(Flow, SameComplexWhateverTheThreadCount) {
  const Grid g = box_grid({-12, -12, -12}, {12, 12, 12}, 0.6);
  const SurfaceMesh s = implicit_surface(g, [&](const Vec3& p) {
    return std::min(norm(p - Vec3{-4, 0, 0}) - 7, norm(p - Vec3{5, 1, 0}) - 5);
  });
  set_thread_count(1);
  const FlowComplex a = build_flow(s);
  set_thread_count(0);
  const FlowComplex b = build_flow(s);
  EXPECT_EQ(a.tets, b.tets);
  EXPECT_EQ(a.manifold, b.manifold);
  ASSERT_EQ(a.saddles.size(), b.saddles.size());
  for (size_t i = 0; i < a.saddles.size(); ++i) EXPECT_EQ(a.saddles[i].h, b.saddles[i].h);
}

TEST(Flow, BadInput) {
  SurfaceMesh empty;
  EXPECT_THROW(build_flow(empty), InvalidInput);
  SurfaceMesh few;
  for (int i = 0; i < 5; ++i) {
    few.vertices.push_back({double(i), double(i * i), double(i % 2)});
    few.normals.push_back({0, 0, 1});
  }
  EXPECT_THROW(build_flow(few), InvalidInput);
  SurfaceMesh flat;
  for (int i = 0; i < 10; ++i)
    for (int j = 0; j < 10; ++j) {
      flat.vertices.push_back({double(i), double(j) + 0.1 * i, 0});
      flat.normals.push_back({0, 0, 1});
    }
  EXPECT_THROW(build_flow(flat), InvalidInput);
  SurfaceMesh no_normals = flat;
  no_normals.normals.clear();
  EXPECT_THROW(build_flow(no_normals), InvalidInput);
}

// The stable manifolds are the seed's collection backwards along the
// flow with higher maxima first (a serial walk written out here), on a surface with many maxima
// whose manifolds meet; volumes and centroids agree to rounding.
TEST(Flow, ManifoldsAreTheCollectionBackwardsAlongTheFlowHigherMaximaFirst) {
  const Grid g = box_grid({-24, -16, -16}, {24, 16, 16}, 0.6);
  const SurfaceMesh s = implicit_surface(g, [&](const Vec3& p) {
    return std::min({norm(p - Vec3{-10, 0, 0}) - 9, norm(p - Vec3{9, 2, 1}) - 7, capsule(p, {-10, 0, 0}, {9, 2, 1}, 4),
                     capsule(p, {9, 2, 1}, {20, -10, 8}, 2.5)});
  });
  const FlowComplex fc = build_flow(s);
  ASSERT_GT(fc.maxima.size(), 50u);
  const size_t nt = fc.tets.size();
  std::vector<int32_t> manifold(nt, -1);
  std::vector<double> volume(fc.maxima.size(), 0);
  for (size_t m = 0; m < fc.maxima.size(); ++m) {
    std::vector<int32_t> stack{fc.maxima[m].tet};
    manifold[size_t(fc.maxima[m].tet)] = int32_t(m);
    while (!stack.empty()) {
      const int32_t tau = stack.back();
      stack.pop_back();
      volume[m] += fc.volume[size_t(tau)];
      for (int32_t sn : fc.neighbors[size_t(tau)]) {
        if (sn < 0 || manifold[size_t(sn)] >= 0) continue;
        for (int j = 0; j < 4; ++j)
          if (fc.neighbors[size_t(sn)][size_t(j)] == tau && (fc.flows[size_t(sn)] >> j & 1)) {
            manifold[size_t(sn)] = int32_t(m);
            stack.push_back(sn);
            break;
          }
      }
    }
  }
  EXPECT_EQ(fc.manifold, manifold);
  for (size_t m = 0; m < fc.maxima.size(); ++m)
    EXPECT_NEAR(fc.maxima[m].volume, volume[m], 1e-9 * std::max(1.0, volume[m]));
}
