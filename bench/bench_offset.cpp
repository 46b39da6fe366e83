// Generalized distance volume on a 257^3 grid for the segmented seed-sized phantom: seconds,
// peak memory, and accuracy against brute force (all triangles) on a random sample of voxels in
// the wall band. Run: scripts/bench.sh offset   (HEARTMESH_BENCH_SIZE=small for a quick run)
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <random>

#include "heartmesh/offset.h"
#include "heartmesh/parallel.h"
#include "heartmesh/phantom.h"
#include "heartmesh/pipeline.h"

using namespace heartmesh;

namespace {
double point_triangle(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c) {
  const Vec3 n = normalized(cross(b - a, c - a));
  const Vec3 q = p - n * dot(p - a, n);
  if (dot(cross(b - a, q - a), n) >= 0 && dot(cross(c - b, q - b), n) >= 0 && dot(cross(a - c, q - c), n) >= 0) return std::abs(dot(p - a, n));
  const auto seg = [&](const Vec3& u, const Vec3& v) {
    const double t = std::clamp(dot(p - u, v - u) / norm2(v - u), 0.0, 1.0);
    return norm(p - (u + (v - u) * t));
  };
  return std::min({seg(a, b), seg(b, c), seg(c, a)});
}
}  // namespace

int main() {
  PhantomParams pp;
  pp.size = phantom_size(std::getenv("HEARTMESH_BENCH_SIZE") ? std::getenv("HEARTMESH_BENCH_SIZE") : "seed");
  const auto dir = std::filesystem::temp_directory_path() / "heartmesh-bench-offset";
  std::printf("segmenting the %lld x %lld x %lld phantom...\n", (long long)pp.size[0], (long long)pp.size[1], (long long)pp.size[2]);
  run_pipeline(make_phantom(pp).ct, Recipe{}, dir, Stage::Segment);
  const SurfaceMesh wall = read_surface(dir / "inner_wall.ply");
  OffsetParams p;  // anatomical thicknesses, bands 5 mm, 257 cells along the longest side
  std::vector<double> secs;
  DistanceVolume d;
  for (int i = 0; i < 3; ++i) {
    const auto t0 = std::chrono::steady_clock::now();
    d = generalized_distance(wall, LabelMap{}, p);
    secs.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  }
  std::sort(secs.begin(), secs.end());
  // Accuracy: unsigned distance |g| / w against brute force, bands off so w is the label's weight.
  OffsetParams q = p;
  q.band_mm = 0;
  const DistanceVolume e = generalized_distance(wall, LabelMap{}, q);
  std::mt19937 rng(11);
  double worst = 0;
  int n = 0;
  const auto& g = e.g.grid;
  while (n < 200) {
    const int64_t i = rng() % g.size[0], j = rng() % g.size[1], k = rng() % g.size[2];
    const int16_t l = e.nearest.at(i, j, k);
    if (l <= 0) continue;
    const double w = q.iso / q.thickness_mm[static_cast<size_t>(l)];
    const double ours = std::abs(e.g.at(i, j, k)) / w;
    if (ours > q.thickness_mm[static_cast<size_t>(l)]) continue;  // the wall band only
    const Vec3 x = g.to_physical({double(i), double(j), double(k)});
    double best = 1e300;
    for (const auto& t : wall.triangles)
      best = std::min(best, point_triangle(x, wall.vertices[size_t(t[0])], wall.vertices[size_t(t[1])], wall.vertices[size_t(t[2])]));
    worst = std::max(worst, std::abs(best - ours));
    ++n;
  }
  std::printf("offset: grid %lld x %lld x %lld (%.3f mm), %zu wall triangles, threads %d\n", (long long)g.size[0], (long long)g.size[1],
              (long long)g.size[2], g.spacing.x, wall.triangles.size(), thread_count());
  std::printf("offset: median %.2f s (min %.2f), peak memory %.0f MB; worst |error| vs brute force on %d band voxels: %.2e mm (seed: ~120 s)\n",
              secs[1], secs[0], peak_memory_mb(), n, worst);
  return 0;
}
