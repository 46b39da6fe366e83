// Geodesic distances to the compartment interfaces on the inner wall (the smoothing bands):
// our band-limited fast marching against CGAL's heat method, seconds and agreement.
// Run after bench_offset (it reads the segmented seed phantom's wall):
//   build/bench/bench_geodesic [/tmp/heartmesh-bench-offset/inner_wall.ply]
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Heat_method_3/Surface_mesh_geodesic_distances_3.h>
#include <CGAL/Polygon_mesh_processing/orient_polygon_soup.h>
#include <CGAL/Polygon_mesh_processing/polygon_soup_to_polygon_mesh.h>
#include <CGAL/Surface_mesh.h>

#include <chrono>
#include <cstdio>
#include <filesystem>

#include "heartmesh/offset.h"
#include "heartmesh/surface.h"

using namespace heartmesh;
using K = CGAL::Exact_predicates_inexact_constructions_kernel;
using Mesh = CGAL::Surface_mesh<K::Point_3>;

int main(int argc, char** argv) {
  const std::filesystem::path path =
      argc > 1 ? argv[1] : std::filesystem::temp_directory_path() / "heartmesh-bench-offset" / "inner_wall.ply";
  const SurfaceMesh s = read_surface(path);
  const auto secs = [](auto t0) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  };
  auto t0 = std::chrono::steady_clock::now();
  const std::vector<double> band = interface_geodesic_distance(s, 7.5);  // 1.5 x the default 5 mm band
  const double t_band = secs(t0);
  t0 = std::chrono::steady_clock::now();
  const std::vector<double> all = interface_geodesic_distance(s, 1e30);
  const double t_all = secs(t0);
  t0 = std::chrono::steady_clock::now();
  std::vector<K::Point_3> pts;
  for (const auto& v : s.vertices) pts.emplace_back(v.x, v.y, v.z);
  std::vector<std::vector<size_t>> polys;
  for (const auto& t : s.triangles) polys.push_back({size_t(t[0]), size_t(t[1]), size_t(t[2])});
  namespace PMP = CGAL::Polygon_mesh_processing;
  PMP::orient_polygon_soup(pts, polys);
  Mesh m;
  PMP::polygon_soup_to_polygon_mesh(pts, polys, m);
  const double t_convert = secs(t0);
  t0 = std::chrono::steady_clock::now();
  auto heat = m.add_property_map<Mesh::Vertex_index, double>("v:heat", 0).first;
  CGAL::Heat_method_3::Surface_mesh_geodesic_distances_3<Mesh, CGAL::Heat_method_3::Direct> hm(m);
  const double t_pre = secs(t0);
  t0 = std::chrono::steady_clock::now();
  for (const auto v : m.vertices())
    if (v.idx() < all.size() && all[v.idx()] == 0) hm.add_source(v);
  hm.estimate_geodesic_distances(heat);
  const double t_est = secs(t0);
  double sum = 0;
  long n = 0;
  for (const auto v : m.vertices())
    if (v.idx() < band.size() &&
        band[v.idx()] <= 5.0) {  // vertices the bands blend (orient may append split copies: skipped)
      sum += std::abs(band[v.idx()] - get(heat, v));
      ++n;
    }
  std::printf("geodesic: wall %zu vertices, %zu triangles (%zu vertices after orienting for CGAL)\n", s.vertices.size(),
              s.triangles.size(), m.number_of_vertices());
  std::printf("geodesic: fast marching to 7.5 mm %.3f s, to the whole wall %.3f s\n", t_band, t_all);
  std::printf("geodesic: CGAL heat method: convert %.2f s, precompute %.2f s, estimate %.2f s\n", t_convert, t_pre,
              t_est);
  std::printf("geodesic: mean |fast marching - heat method| over %ld vertices within 5 mm of an interface: %.3f mm\n",
              n, sum / std::max(1L, n));
  return 0;
}
