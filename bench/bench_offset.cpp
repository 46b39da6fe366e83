// Generalized distance volume on a 257^3 grid for the segmented seed-sized phantom: seconds,
// peak memory, and accuracy against brute force (all triangles) on a random sample of voxels in
// the wall band; for the seed's parameter set (its workload: walls of 0.7-1.5 mm) and for the
// anatomical defaults (LV wall 10 mm: the band, and the voxels in it, are 4x larger).
// Run: scripts/bench.sh offset   (HEARTMESH_BENCH_SIZE=small for a quick run;
// HEARTMESH_BENCH_REUSE=1 reuses the segmented wall of an earlier run;
// HEARTMESH_BENCH_SAMPLES=N brute-force checks, default 500)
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
  if (dot(cross(b - a, q - a), n) >= 0 && dot(cross(c - b, q - b), n) >= 0 && dot(cross(a - c, q - c), n) >= 0)
    return std::abs(dot(p - a, n));
  const auto seg = [&](const Vec3& u, const Vec3& v) {
    const double t = std::clamp(dot(p - u, v - u) / norm2(v - u), 0.0, 1.0);
    return norm(p - (u + (v - u) * t));
  };
  return std::min({seg(a, b), seg(b, c), seg(c, a)});
}

void run(const SurfaceMesh& wall, const char* preset, int nsample) {
  const OffsetParams p = offset_preset(preset);  // bands 5 mm, 257 cells along the longest side
  std::vector<double> secs;
  DistanceVolume d;
  for (int i = 0; i < 5; ++i) {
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
  std::vector<double> err;
  const auto& g = e.g.grid;
  while (static_cast<int>(err.size()) < nsample) {
    const int64_t i = rng() % g.size[0], j = rng() % g.size[1], k = rng() % g.size[2];
    const int16_t l = e.nearest.at(i, j, k);
    if (l <= 0) continue;
    const double w = q.iso / q.thickness_mm[static_cast<size_t>(l)];
    const double ours = std::abs(e.g.at(i, j, k)) / w;
    if (ours > 1.5 * q.thickness_mm[static_cast<size_t>(l)]) continue;  // where g shapes the wall: |g| <= 1.5 iso
    const Vec3 x = g.to_physical({double(i), double(j), double(k)});
    double best = 1e300;
    for (const auto& t : wall.triangles)
      best = std::min(best, point_triangle(x, wall.vertices[size_t(t[0])], wall.vertices[size_t(t[1])],
                                           wall.vertices[size_t(t[2])]));
    err.push_back(std::abs(best - ours));
  }
  std::sort(err.begin(), err.end());
  const auto over = std::count_if(err.begin(), err.end(), [](double x) { return x > 1e-3; });
  std::printf(
      "offset %-10s grid %lld x %lld x %lld (%.3f mm), band limit %.1f mm: median of 5 %.2f s (min %.2f), peak memory "
      "%.0f MB\n",
      preset, (long long)g.size[0], (long long)g.size[1], (long long)g.size[2], g.spacing.x, d.band_limit, secs[2],
      secs[0], peak_memory_mb());
  std::printf(
      "offset %-10s |error| vs brute force on %zu voxels with |g| <= 1.5 iso: median %.1e, 99th pct %.1e, worst %.1e "
      "mm; %ld over 1e-3 mm\n",
      preset, err.size(), err[err.size() / 2], err[err.size() * 99 / 100], err.back(), static_cast<long>(over));
}
}  // namespace

int main() {
  PhantomParams pp;
  pp.size = phantom_size(std::getenv("HEARTMESH_BENCH_SIZE") ? std::getenv("HEARTMESH_BENCH_SIZE") : "seed");
  const auto dir = std::filesystem::temp_directory_path() / "heartmesh-bench-offset";
  if (!(std::getenv("HEARTMESH_BENCH_REUSE") && std::filesystem::exists(dir / "inner_wall.ply"))) {
    std::printf("segmenting the %lld x %lld x %lld phantom...\n", (long long)pp.size[0], (long long)pp.size[1],
                (long long)pp.size[2]);
    run_pipeline(make_phantom(pp).ct, Recipe{}, dir, "segment");
  }
  const SurfaceMesh wall = read_surface(dir / "inner_wall.ply");
  const int nsample = std::getenv("HEARTMESH_BENCH_SAMPLES") ? std::atoi(std::getenv("HEARTMESH_BENCH_SAMPLES")) : 500;
  std::printf("offset: %zu wall triangles, threads %d (seed: ~120 s for 257^3 with its parameters)\n",
              wall.triangles.size(), thread_count());
  run(wall, "seed", nsample);
  run(wall, "anatomical", nsample);
  return 0;
}
