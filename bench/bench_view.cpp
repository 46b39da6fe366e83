// The 3-D view's surface reduction (src/render/view.h vertex_clustering) against the library's
// way, CGAL's edge-collapse simplification (Lindstrom-Turk cost and placement) to the same number
// of triangles, on a run's surfaces: seconds and triangles for each.
// Run: build/bench/bench_view RUN_DIR [SURFACE...]   (default: the initial surface,
// the compartments and the outer wall)
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Polygon_mesh_processing/orient_polygon_soup.h>
#include <CGAL/Polygon_mesh_processing/polygon_soup_to_polygon_mesh.h>
#include <CGAL/Polygon_mesh_processing/repair_polygon_soup.h>
#include <CGAL/Surface_mesh.h>
#include <CGAL/Surface_mesh_simplification/Policies/Edge_collapse/Count_stop_predicate.h>
#include <CGAL/Surface_mesh_simplification/edge_collapse.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "heartmesh/surface.h"
#include "render/view.h"

using namespace heartmesh;
using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
using Mesh = CGAL::Surface_mesh<Kernel::Point_3>;
namespace PMP = CGAL::Polygon_mesh_processing;
namespace SMS = CGAL::Surface_mesh_simplification;

namespace {

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

void compare(const std::filesystem::path& p) {
  const SurfaceMesh s = read_surface(p);
  auto t0 = std::chrono::steady_clock::now();
  const view::ViewMesh v = view::vertex_clustering(s, {});
  const double ours = seconds_since(t0);
  std::printf("%-22s %9zu triangles -> vertex clustering %7zu in %6.3f s", p.filename().c_str(), s.triangles.size(),
              v.value.size(), ours);
  if (v.value.size() == s.triangles.size()) {
    std::printf(" (within the budget: kept whole)\n");
    return;
  }
  // CGAL needs a manifold mesh: the soup repaired and oriented first (not counted).
  std::vector<Kernel::Point_3> points;
  for (const Vec3& x : s.vertices) points.emplace_back(x.x, x.y, x.z);
  std::vector<std::vector<size_t>> polygons;
  for (const auto& t : s.triangles)
    polygons.push_back({static_cast<size_t>(t[0]), static_cast<size_t>(t[1]), static_cast<size_t>(t[2])});
  PMP::repair_polygon_soup(points, polygons);
  PMP::orient_polygon_soup(points, polygons);
  Mesh m;
  PMP::polygon_soup_to_polygon_mesh(points, polygons, m);
  t0 = std::chrono::steady_clock::now();
  const auto edges = static_cast<size_t>(num_edges(m));
  // Edges left for about the same number of faces (a closed surface has 3 edges per 2 faces).
  SMS::Count_stop_predicate<Mesh> stop(v.value.size() * 3 / 2);
  const int removed = SMS::edge_collapse(m, stop);
  const double cgal = seconds_since(t0);
  m.collect_garbage();
  std::printf("; CGAL edge collapse %7zu in %6.3f s (%.0fx; %d of %zu edges collapsed)\n",
              static_cast<size_t>(m.number_of_faces()), cgal, cgal / ours, removed, edges);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: bench_view RUN_DIR [SURFACE...]\n");
    return 2;
  }
  const std::filesystem::path dir = argv[1];
  std::vector<std::string> names;
  for (int i = 2; i < argc; ++i) names.emplace_back(argv[i]);
  if (names.empty()) names = {"initial_surface.ply", "compartments.ply", "outer_wall.ply"};
  std::printf("budget %lld triangles per surface\n", static_cast<long long>(view::kViewTriangles));
  for (const auto& n : names) compare(dir / n);
  return 0;
}
