#include <gtest/gtest.h>

#include <cmath>

#include "heartmesh/error.h"
#include "heartmesh/mesh_elements.h"
#include "helpers.h"

using namespace heartmesh;
using namespace heartmesh::test;

namespace {

TetMesh ball_mesh(double r, double h) {
  const Field f{[r](const Vec3& p) { return norm(p) - r; }, {-r, -r, -r}, {r, r, r}};
  StuffParams p;
  p.spacing_mm = h;
  TetMesh m = stuff(f, p);
  m.tet_labels.assign(m.tets.size(), 1);
  for (size_t t = 0; t < m.tets.size(); ++t)
    if (m.vertices[static_cast<size_t>(m.tets[t][0])].x > 0) m.tet_labels[t] = 2;
  m.boundary_tags.assign(m.boundary.size(), kEpicardiumTag);
  return m;
}

double tet_volume(const TetMesh& m) {
  double v = 0;
  for (const auto& t : m.tets) {
    const Vec3& a = m.vertices[static_cast<size_t>(t[0])];
    v += dot(m.vertices[static_cast<size_t>(t[1])] - a,
             cross(m.vertices[static_cast<size_t>(t[2])] - a, m.vertices[static_cast<size_t>(t[3])] - a)) /
         6;
  }
  return v;
}

// The volume of a quadratic tetrahedral mesh by the 4-point rule (exact for its Jacobian, a
// quadratic polynomial, up to the rule's degree 2).
double quadratic_volume(const CellMesh& q) {
  const double a = 0.5854101966249685, b = 0.1381966011250105;
  const double pts[4][3] = {{b, b, b}, {a, b, b}, {b, a, b}, {b, b, a}};
  double v = 0;
  for (size_t c = 0; c < q.cell_count(); ++c) {
    std::array<Vec3, 10> x;
    for (size_t k = 0; k < 10; ++k) x[k] = q.vertices[static_cast<size_t>(q.cells[10 * c + k])];
    for (const auto& p : pts) v += quadratic_tet_jacobian(x, p[0], p[1], p[2]) / 24;
  }
  return v;
}

std::optional<Vec3> onto_sphere(const Vec3& p, double r) { return p * (r / norm(p)); }

}  // namespace

// A cube's corner Jacobians are 1; a flattened hexahedron's fall, an inverted corner's are
// negative.
TEST(MeshElements, HexScaledJacobianOfACubeAndOfDistortedHexahedra) {
  std::array<Vec3, 8> cube = {Vec3{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0},
                              {0, 0, 1},     {1, 0, 1}, {1, 1, 1}, {0, 1, 1}};
  EXPECT_NEAR(hex_scaled_jacobian(cube), 1.0, 1e-12);
  auto sheared = cube;
  for (size_t k = 4; k < 8; ++k) sheared[k].x += 1;  // 45 degrees: sin 45
  EXPECT_NEAR(hex_scaled_jacobian(sheared), std::sqrt(0.5), 1e-12);
  auto inverted = cube;
  inverted[6] = {0.2, 0.2, 0.2};
  EXPECT_LT(hex_scaled_jacobian(inverted), 0);
}

// Every tetrahedron of a stuffed ball becomes four hexahedra with positive corners, the same
// volume and labels, the boundary three quadrilaterals per triangle; VTK, Gmsh and meshio read
// the files, Gmsh finds every Jacobian positive.
TEST(MeshElements, TetrahedraSplitIntoFourValidHexahedraEachReadByVtkGmshAndMeshio) {
  const TetMesh m = ball_mesh(6, 1.5);
  QualityStats sj;
  const CellMesh h = hexes_from_tets(m, &sj);
  ASSERT_EQ(h.cell_count(), 4 * m.tets.size());
  EXPECT_EQ(h.faces.size(), 12 * m.boundary.size());
  EXPECT_GT(sj.min, 0.05);
  EXPECT_GT(sj.median, sj.p5);
  EXPECT_EQ(std::count(h.cell_labels.begin(), h.cell_labels.end(), int16_t{2}),
            4 * std::count(m.tet_labels.begin(), m.tet_labels.end(), int16_t{2}));
  TempDir dir;
  write_cell_mesh(h, dir / "hex.vtu");
  write_cell_mesh(h, dir / "hex.msh");
  auto v = read_back("cells", dir / "hex.vtu");
  EXPECT_EQ(v["vtk_types"], "12:" + std::to_string(h.cell_count())) << v["output"];
  EXPECT_NEAR(std::stod(v["vtk_volume"].empty() ? "0" : v["vtk_volume"]), tet_volume(m), 1e-6 * tet_volume(m));
  auto g = read_back("cells", dir / "hex.msh");
  EXPECT_EQ(g["gmsh_types"], "3:" + std::to_string(h.face_tags.size()) + ",5:" + std::to_string(h.cell_count()))
      << g["output"];
  EXPECT_GT(std::stod(g["gmsh_min_det"].empty() ? "-1" : g["gmsh_min_det"]), 0);
  EXPECT_EQ(g["groups"], "3");  // two labels, one boundary tag
  EXPECT_EQ(v["meshio_conn_sum"], g["meshio_conn_sum"]);
  ASSERT_FALSE(g["meshio_order_digest"].empty()) << g["output"];
  EXPECT_EQ(v["meshio_order_digest"], g["meshio_order_digest"]);
}

// A stuffed ball's boundary edges curved onto the sphere: the 10-node mesh holds the sphere's
// volume far better than the straight one, every Jacobian positive; VTK and Gmsh order the
// mid-edge nodes differently and meshio reads the same elements from both files.
TEST(MeshElements, QuadraticTetrahedraFollowTheCurvedBoundaryAndReadTheSameInVtkAndGmsh) {
  const double r = 6;
  const TetMesh m = ball_mesh(r, 1.5);
  QuadraticStats st;
  const CellMesh q = quadratic_tets(
      m, [r](const Vec3& p, int16_t) { return onto_sphere(p, r); }, &st);
  ASSERT_EQ(q.cell_count(), m.tets.size());
  EXPECT_GT(st.curved_edges, m.boundary.size());  // about 3/2 per boundary triangle
  EXPECT_GT(st.jacobian_ratio.min, 0);
  const double exact = 4.0 / 3.0 * M_PI * r * r * r;
  const double linear = tet_volume(m), quadratic = quadratic_volume(q);
  EXPECT_LT(std::abs(quadratic - exact), 0.25 * std::abs(linear - exact)) << linear << " " << quadratic << " " << exact;
  // Every boundary mid-edge node lies on the sphere.
  for (size_t f = 0; f < q.face_tags.size(); ++f)
    for (size_t k = 3; k < 6; ++k) ASSERT_NEAR(norm(q.vertices[static_cast<size_t>(q.faces[6 * f + k])]), r, 1e-9);
  TempDir dir;
  write_cell_mesh(q, dir / "p2.vtu");
  write_cell_mesh(q, dir / "p2.msh");
  auto v = read_back("cells", dir / "p2.vtu");
  EXPECT_EQ(v["vtk_types"], "24:" + std::to_string(q.cell_count())) << v["output"];
  auto g = read_back("cells", dir / "p2.msh");
  EXPECT_EQ(g["gmsh_types"], "9:" + std::to_string(q.face_tags.size()) + ",11:" + std::to_string(q.cell_count()))
      << g["output"];
  EXPECT_GT(std::stod(g["gmsh_min_det"].empty() ? "-1" : g["gmsh_min_det"]), 0);
  EXPECT_EQ(v["meshio_conn_sum"], g["meshio_conn_sum"]);
  ASSERT_FALSE(g["meshio_order_digest"].empty()) << g["output"];
  ASSERT_FALSE(v["meshio_order_digest"].empty()) << v["output"];
  EXPECT_EQ(v["meshio_order_digest"], g["meshio_order_digest"]) << "the two files' node orders disagree";
}

// A surface map that folds an element is undone: the tetrahedra it would invert are straightened.
TEST(MeshElements, ATetrahedronAMappingWouldInvertIsStraightened) {
  const TetMesh m = ball_mesh(6, 1.5);
  QuadraticStats st;
  // Pushes every boundary mid-edge node 3 mm inward: far beyond what a 1.5 mm element survives.
  const CellMesh q = quadratic_tets(
      m, [](const Vec3& p, int16_t) { return std::optional<Vec3>(p * ((norm(p) - 3) / norm(p))); }, &st);
  EXPECT_GT(st.straightened_tets, 0U);
  EXPECT_GT(st.jacobian_ratio.min, 0);
  std::array<Vec3, 10> x;
  for (size_t c = 0; c < q.cell_count(); ++c) {
    for (size_t k = 0; k < 10; ++k) x[k] = q.vertices[static_cast<size_t>(q.cells[10 * c + k])];
    ASSERT_GT(quadratic_tet_jacobian(x, 0.25, 0.25, 0.25), 0);
  }
  EXPECT_THROW(hexes_from_tets(TetMesh{}), EmptyResult);
  EXPECT_THROW(quadratic_tets(TetMesh{}, {}), EmptyResult);
}
