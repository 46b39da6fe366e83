// Muscle-wall tetrahedral meshing: heartmesh's isosurface stuffing against CGAL Mesh_3 on the
// same domain (the interval volume 0 <= g <= iso of a distance volume), in the same run:
// seconds, tetrahedra, tetrahedra per second, worst dihedral angles; and uniform against graded
// lattices on the wall and on the blood volume.
// Run: build/bench/bench_mesh [distance.nii.gz] [lattice_mm] [--no-mesh3] [--only-both | --only-wall]   (default: the
// small phantom's wall, computed first; bench/pipeline.sh leaves seed-sized volumes in /tmp/heartmesh-bench)
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Labeled_mesh_domain_3.h>
#include <CGAL/Mesh_complex_3_in_triangulation_3.h>
#include <CGAL/Mesh_criteria_3.h>
#include <CGAL/Mesh_triangulation_3.h>
#include <CGAL/make_mesh_3.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>

#include "heartmesh/phantom.h"
#include "heartmesh/pipeline.h"
#include "heartmesh/stuff.h"

using namespace heartmesh;

using K = CGAL::Exact_predicates_inexact_constructions_kernel;
using Domain = CGAL::Labeled_mesh_domain_3<K>;
using Tr = CGAL::Mesh_triangulation_3<Domain, CGAL::Default, CGAL::Sequential_tag>::type;
using C3t3 = CGAL::Mesh_complex_3_in_triangulation_3<Tr>;
using Criteria = CGAL::Mesh_criteria_3<Tr>;

int main(int argc, char** argv) {
  // Positional arguments, then flags: --no-mesh3 (the stuffing rows only), --only-both (the
  // combined rows only), --only-wall (the uniform wall row only).
  std::vector<std::string> pos;
  bool no_mesh3 = false, only_both = false, only_wall = false;
  for (int a = 1; a < argc; ++a) {
    const std::string s = argv[a];
    if (s == "--no-mesh3")
      no_mesh3 = true;
    else if (s == "--only-both")
      only_both = true;
    else if (s == "--only-wall")
      only_wall = true;
    else if (s.rfind("--", 0) == 0) {
      std::fprintf(stderr, "bench_mesh: unknown option %s\n", s.c_str());
      return 2;
    } else
      pos.push_back(s);
  }
  std::filesystem::path dist = pos.size() > 0 ? pos[0] : "";
  const double h = pos.size() > 1 ? std::atof(pos[1].c_str()) : 1.0;
  if (dist.empty()) {
    PhantomParams p;
    p.size = phantom_size("small");
    const auto dir = std::filesystem::temp_directory_path() / "heartmesh-bench-mesh";
    run_pipeline(make_phantom(p).ct, Recipe{}, dir, "offset");
    dist = dir / "distance.nii.gz";
  }
  const Volume g = read_volume(dist);
  const double iso = 1.0;
  const Field wall = interval_field(grid_field(g), 0.0, iso);
  const auto seconds_since = [](auto t0) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  };

  // Uniform and graded lattices, on the wall and on the blood volume {g <= 0}.
  double t_ours = 0;
  for (const bool blood : {false, true})
    for (const bool graded : {false, true}) {
      if (only_both || (only_wall && (blood || graded))) continue;
      const auto t = std::chrono::steady_clock::now();
      StuffParams sp;
      sp.spacing_mm = h;
      sp.graded = graded;
      const TetMesh m = stuff(blood ? grid_field(g) : wall, sp);
      const double secs = seconds_since(t);
      if (!blood && !graded) t_ours = secs;
      const TetQuality q = tet_quality(m);
      std::printf("stuffing %-5s %-7s %8.2f s  %9zu tets  %9.0f tets/s  dihedral [%6.2f, %6.2f]  volume %.1f mL\n",
                  blood ? "blood" : "wall", graded ? "graded" : "uniform", secs, m.tets.size(),
                  static_cast<double>(m.tets.size()) / secs, q.min_dihedral_deg, q.max_dihedral_deg,
                  q.volume_mm3 / 1000);
    }

  // Both in one conforming mesh: each part's angles and the time against the two meshes above.
  for (const bool graded : {false, true}) {
    if (only_wall) break;
    const auto t = std::chrono::steady_clock::now();
    StuffParams sp;
    sp.spacing_mm = h;
    sp.graded = graded;
    const TetMesh m = stuff_regions(grid_field(g), 0.0, iso, sp);
    const double secs = seconds_since(t);
    TetMesh part[2];
    for (size_t i = 0; i < m.tets.size(); ++i) part[m.tet_labels[i]].tets.push_back(m.tets[i]);
    for (int r = 0; r < 2; ++r) part[r].vertices = m.vertices;
    const TetQuality qb = tet_quality(part[0]), qw = tet_quality(part[1]);
    std::printf(
        "stuffing both  %-7s %8.2f s  %9zu tets  blood [%6.2f, %6.2f] %.1f mL  wall [%6.2f, %6.2f] %.1f mL  %zu "
        "interface faces\n",
        graded ? "graded" : "uniform", secs, m.tets.size(), qb.min_dihedral_deg, qb.max_dihedral_deg,
        qb.volume_mm3 / 1000, qw.min_dihedral_deg, qw.max_dihedral_deg, qw.volume_mm3 / 1000, m.interface.size());
  }
  if (no_mesh3) return 0;  // the stuffing rows only
  auto t0 = std::chrono::steady_clock::now();
  const Vec3 c = (wall.lo + wall.hi) * 0.5;
  const double r = 0.5 * norm(wall.hi - wall.lo) + 2 * h;
  const auto f = wall.f;
  Domain domain = Domain::create_implicit_mesh_domain(
      [f](const K::Point_3& p) {
        return f({p.x(), p.y(), p.z()});
      },
      K::Sphere_3(K::Point_3(c.x, c.y, c.z), r * r), CGAL::parameters::relative_error_bound = 1e-6);
  namespace P = CGAL::parameters;
  Criteria criteria(P::facet_angle = 25, P::facet_size = h, P::facet_distance = 0.2 * h, P::cell_radius_edge_ratio = 3,
                    P::cell_size = h);
  const C3t3 c3t3 = CGAL::make_mesh_3<C3t3>(domain, criteria, P::no_perturb(), P::no_exude());
  const double t_cgal = seconds_since(t0);
  double lo = 180, hi = 0;
  size_t n = 0;
  for (auto cit = c3t3.cells_in_complex_begin(); cit != c3t3.cells_in_complex_end(); ++cit, ++n) {
    Vec3 v[4];
    for (int i = 0; i < 4; ++i) {
      const auto& p = cit->vertex(i)->point().point();
      v[i] = {p.x(), p.y(), p.z()};
    }
    for (double a : dihedral_angles(v[0], v[1], v[2], v[3])) {
      lo = std::min(lo, a);
      hi = std::max(hi, a);
    }
  }
  std::printf("Mesh_3    %8.2f s  %9zu tets  %9.0f tets/s  dihedral [%6.2f, %6.2f]  (no perturb/exude)\n", t_cgal, n,
              static_cast<double>(n) / t_cgal, lo, hi);
  std::printf("speed ratio Mesh_3 / stuffing (wall, uniform): %.1f\n", t_cgal / t_ours);
  return 0;
}
