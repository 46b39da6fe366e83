// Flow complex and curation timings: the seed-sized phantom (512 x 512 x 368) surface (whole, and
// the components the pipeline triangulates), and a 351K-sample surface (the seed's size). Reports seconds for Delaunay,
// for flow + stable manifolds, for one re-clustering, and the process's peak memory. Run: scripts/bench.sh flow
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <vector>

#include "heartmesh/curate.h"
#include "heartmesh/flow.h"
#include "heartmesh/parallel.h"
#include "heartmesh/phantom.h"
#include "heartmesh/preprocess.h"
#include "heartmesh/surface.h"

using namespace heartmesh;

namespace {

/// Builds the flow complex `repeats` times (the median run's figures are printed: timings on a
/// shared virtual machine vary by 10-20 % from run to run), then times re-clustering.
void run(const char* name, const SurfaceMesh& s, int repeats = 1) {
  std::vector<FlowTimings> runs(static_cast<size_t>(repeats));
  FlowComplex fc;
  for (auto& r : runs) fc = build_flow(s, {}, &r);
  std::sort(runs.begin(), runs.end(), [](const FlowTimings& a, const FlowTimings& b) {
    return a.delaunay + a.flow + a.manifolds < b.delaunay + b.flow + b.manifolds;
  });
  const FlowTimings t = runs[runs.size() / 2];
  const ManifoldHierarchy h(fc);
  // One re-clustering (the slider): median of 21.
  std::vector<double> times;
  for (int i = 0; i < 21; ++i) {
    const auto t0 = std::chrono::steady_clock::now();
    const Clustering c = h.cluster(3.0 + 0.1 * i);
    times.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  }
  std::sort(times.begin(), times.end());
  std::printf(
      "%-28s samples %8zu  tets %9zu  Delaunay %6.2f s  flow+manifolds %6.2f s (%.2f + %.2f)  total %6.2f s  (median "
      "of %d)  recluster %6.1f ms  peak %6.0f MB\n",
      name, fc.points.size(), fc.tets.size(), t.delaunay, t.flow + t.manifolds, t.flow, t.manifolds,
      t.delaunay + t.flow + t.manifolds, repeats, 1000 * times[10], peak_memory_mb());
}

}  // namespace

int main() {
  std::printf("threads %d (seed, 2008, 4 x 2.4 GHz: Delaunay 80 s, tagging + manifolds 15 s, merge < 2 s)\n",
              thread_count());
  if (const char* f =
          std::getenv("HEARTMESH_BENCH_SURFACE")) {  // a surface with normals (e.g. OUT/initial_surface.ply)
    SurfaceMesh s = read_surface(f);
    if (s.normals.size() != s.vertices.size()) s.normals = vertex_normals(s);
    run(f, s);
    return 0;
  }
  PhantomParams p;
  p.size = phantom_size(std::getenv("HEARTMESH_BENCH_SIZE") ? std::getenv("HEARTMESH_BENCH_SIZE") : "seed");
  Volume ct = make_phantom(p).ct;
  ct = gaussian_smooth(ct, 0.5 * ct.grid.spacing.z);
  const double iso = auto_isovalue(ct).isovalue;
  const SurfaceMesh full = extract_surface(ct, iso);
  const bool only_351k = std::getenv("HEARTMESH_BENCH_ONLY_351K") != nullptr;  // skip the phantom's own runs
  if (!only_351k)
    run(std::getenv("HEARTMESH_BENCH_SIZE") ? "phantom (HEARTMESH_BENCH_SIZE)" : "seed-sized phantom", full);
  if (!only_351k) {
    // What the pipeline's flow stage triangulates: the components that can hold the kept heart.
    std::vector<int32_t> of;
    const auto comps = surface_components(full, ct.grid, of);
    const std::vector<char> chosen = first_components(comps);
    std::vector<char> keep(full.triangles.size());
    for (size_t t = 0; t < keep.size(); ++t) keep[t] = chosen[static_cast<size_t>(of[t])];
    run("  its heart's components", select_triangles(full, keep));
  }
  // A 351K-sample surface: the same phantom at the resolution whose surface has about 351K
  // vertices (resampled), as in the seed.
  // The sample count scales with the inverse square of the spacing: one correction after the
  // first estimate lands within about 1 %.
  double spacing = 0.439 * std::sqrt(double(full.vertices.size()) / 351000.0);
  SurfaceMesh s351 = extract_surface(resample(ct, spacing), iso);
  spacing *= std::sqrt(double(s351.vertices.size()) / 351000.0);
  s351 = extract_surface(resample(ct, spacing), iso);
  run("351K-sample surface", s351, 5);
  return 0;
}
