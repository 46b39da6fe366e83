// Initial-surface extraction on the seed-sized phantom (512 x 512 x 368), heartmesh's marching
// cubes against VTK's vtkFlyingEdges3D on the same volume and isovalue, in the same run.
// Run: scripts/bench.sh extract   (prints Google Benchmark's table, then the ratio)
#include <benchmark/benchmark.h>
#include <vtkFloatArray.h>
#include <vtkFlyingEdges3D.h>
#include <vtkImageData.h>
#include <vtkPointData.h>
#include <vtkPolyData.h>
#include <vtkSmartPointer.h>

#include <chrono>
#include <cstdio>
#include <functional>
#include <map>

#include "heartmesh/parallel.h"
#include "heartmesh/phantom.h"
#include "heartmesh/surface.h"

using namespace heartmesh;

namespace {

struct Fixture {
  Volume ct;
  double iso = 0;
  vtkSmartPointer<vtkImageData> image;
  Fixture() {
    PhantomParams p;
    p.size = phantom_size(std::getenv("HEARTMESH_BENCH_SIZE") ? std::getenv("HEARTMESH_BENCH_SIZE") : "seed");
    ct = make_phantom(p).ct;
    iso = auto_isovalue(ct).isovalue;
    image = vtkSmartPointer<vtkImageData>::New();
    image->SetDimensions(int(ct.grid.size[0]), int(ct.grid.size[1]), int(ct.grid.size[2]));
    image->SetSpacing(ct.grid.spacing.x, ct.grid.spacing.y, ct.grid.spacing.z);
    image->SetOrigin(ct.grid.origin.x, ct.grid.origin.y, ct.grid.origin.z);
    auto arr = vtkSmartPointer<vtkFloatArray>::New();
    arr->SetArray(ct.data.data(), static_cast<vtkIdType>(ct.data.size()), 1);
    image->GetPointData()->SetScalars(arr);
  }
};

Fixture& fixture() {
  static Fixture f;
  return f;
}

std::map<std::string, double> g_seconds;

void BM_heartmesh_marching_cubes(benchmark::State& state) {
  auto& f = fixture();
  set_thread_count(static_cast<int>(state.range(0)));
  size_t tris = 0;
  for (auto _ : state) {
    const SurfaceMesh m = extract_surface(f.ct, f.iso);
    tris = m.triangles.size();
    benchmark::DoNotOptimize(m.vertices.data());
  }
  state.counters["triangles"] = static_cast<double>(tris);
  state.counters["voxels"] = static_cast<double>(f.ct.data.size());
  set_thread_count(0);
}

void BM_vtk_flying_edges(benchmark::State& state) {
  auto& f = fixture();
  size_t tris = 0;
  for (auto _ : state) {
    auto fe = vtkSmartPointer<vtkFlyingEdges3D>::New();
    fe->SetInputData(f.image);
    fe->SetValue(0, f.iso);
    fe->ComputeNormalsOn();
    fe->Update();
    tris = static_cast<size_t>(fe->GetOutput()->GetNumberOfPolys());
  }
  state.counters["triangles"] = static_cast<double>(tris);
}

}  // namespace

BENCHMARK(BM_heartmesh_marching_cubes)->Arg(1)->Arg(0)->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(2.0);
BENCHMARK(BM_vtk_flying_edges)->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(2.0);

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  std::printf("building the phantom and its VTK image...\n");
  fixture();
  std::printf("volume %lld x %lld x %lld, isovalue %.1f HU\n", (long long)fixture().ct.grid.size[0],
              (long long)fixture().ct.grid.size[1], (long long)fixture().ct.grid.size[2], fixture().iso);
  benchmark::RunSpecifiedBenchmarks();
  // The headline ratio, measured here in the same run: best of three of each, all threads.
  const auto best_of = [](const std::function<size_t()>& f, size_t& tris) {
    double best = 1e300;
    for (int i = 0; i < 3; ++i) {
      const auto t0 = std::chrono::steady_clock::now();
      tris = f();
      best = std::min(best, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    }
    return best;
  };
  size_t ours_tris = 0, vtk_tris = 0;
  const double ours = best_of([] { return extract_surface(fixture().ct, fixture().iso).triangles.size(); }, ours_tris);
  const double theirs = best_of(
      [] {
        auto fe = vtkSmartPointer<vtkFlyingEdges3D>::New();
        fe->SetInputData(fixture().image);
        fe->SetValue(0, fixture().iso);
        fe->ComputeNormalsOn();
        fe->Update();
        return static_cast<size_t>(fe->GetOutput()->GetNumberOfPolys());
      },
      vtk_tris);
  std::printf(
      "\nextract: heartmesh %.3f s, %zu triangles | VTK flying edges %.3f s, %zu triangles | time ratio ours/VTK "
      "%.2f\n",
      ours, ours_tris, theirs, vtk_tris, ours / theirs);
  benchmark::Shutdown();
  return 0;
}
