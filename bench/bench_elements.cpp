// The wall's other elements (mesh_elements.h) against the linear wall they are made from, on a
// run's files: seconds to stuff the wall (the linear mesh), to make its 10-node tetrahedra and its
// hexahedra, and to write each as .vtu and .msh; sizes and quality.
// Usage: bench_elements OUT [LATTICE_MM]   (OUT: a run's output folder)
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <string>

#include "heartmesh/level_set.h"
#include "heartmesh/mesh_elements.h"
#include "heartmesh/mesh_io.h"
#include "heartmesh/offset.h"
#include "heartmesh/parallel.h"
#include "heartmesh/stuff.h"
#include "heartmesh/volume.h"

using namespace heartmesh;

namespace {

double since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: bench_elements OUT [LATTICE_MM]\n");
    return 2;
  }
  const std::string out = argv[1];
  DistanceVolume dv;
  dv.g = read_volume(out + "/distance.nii.gz");
  dv.nearest = read_label_map(out + "/nearest_compartment.nii.gz");
  StuffParams sp;
  sp.spacing_mm = argc > 2 ? std::stod(argv[2]) : 1.0;
  sp.graded = true;
  auto t0 = std::chrono::steady_clock::now();
  TetMesh wall = stuff(interval_field(grid_field(dv.g), 0.0, dv.iso), sp);
  const double t_stuff = since(t0);
  wall.boundary_tags.assign(wall.boundary.size(), kEpicardiumTag);
  // The tags here: a face on g = 0 is endocardium, on g = iso epicardium (by its centroid's g).
  const Field g = grid_field(dv.g);
  for (size_t f = 0; f < wall.boundary.size(); ++f) {
    const auto& b = wall.boundary[f];
    const Vec3 c = (wall.vertices[static_cast<size_t>(b[0])] + wall.vertices[static_cast<size_t>(b[1])] +
                    wall.vertices[static_cast<size_t>(b[2])]) /
                   3.0;
    if (std::abs(g.f(c)) < std::abs(g.f(c) - dv.iso)) wall.boundary_tags[f] = kEndocardiumTag + 1;
  }
  const std::string dir = std::filesystem::temp_directory_path() / "heartmesh-bench-elements";
  std::filesystem::create_directories(dir);
  t0 = std::chrono::steady_clock::now();
  write_tet_mesh(wall, dir + "/wall.vtu");
  write_tet_mesh(wall, dir + "/wall.msh");
  const double t_write = since(t0);
  std::printf("linear wall   %9zu tetrahedra  stuffing %6.2f s  write vtu+msh %6.2f s\n", wall.tets.size(), t_stuff,
              t_write);
  t0 = std::chrono::steady_clock::now();
  QuadraticStats st;
  const CellMesh q = quadratic_tets(
      wall,
      [&](const Vec3& x, int16_t tag) -> std::optional<Vec3> {
        const auto y = newton_to_level(dv.g, tag == kEpicardiumTag ? dv.iso : 0.0, x);
        if (!y || norm(*y - x) > 0.5 * sp.spacing_mm) return std::nullopt;
        return y;
      },
      &st);
  const double t_q = since(t0);
  t0 = std::chrono::steady_clock::now();
  write_cell_mesh(q, dir + "/q.vtu");
  write_cell_mesh(q, dir + "/q.msh");
  const double t_qw = since(t0);
  std::printf(
      "order 2       %9zu tetrahedra  make     %6.2f s  write vtu+msh %6.2f s  curved %zu, straightened %zu, "
      "min Jacobian ratio %.4f\n",
      q.cell_count(), t_q, t_qw, st.curved_edges, st.straightened_tets, st.jacobian_ratio.min);
  t0 = std::chrono::steady_clock::now();
  QualityStats sj;
  const CellMesh h = hexes_from_tets(wall, &sj);
  const double t_h = since(t0);
  t0 = std::chrono::steady_clock::now();
  write_cell_mesh(h, dir + "/h.vtu");
  write_cell_mesh(h, dir + "/h.msh");
  const double t_hw = since(t0);
  std::printf(
      "hexahedra     %9zu hexahedra   make     %6.2f s  write vtu+msh %6.2f s  scaled Jacobian min %.3f p5 "
      "%.3f median %.3f\n",
      h.cell_count(), t_h, t_hw, sj.min, sj.p5, sj.median);
  std::printf("threads %d\n", thread_count());
  std::filesystem::remove_all(dir);
  return 0;
}
