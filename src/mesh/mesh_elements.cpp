#include "heartmesh/mesh_elements.h"

#include <algorithm>
#include <cmath>

#include "heartmesh/error.h"
#include "heartmesh/parallel.h"

namespace heartmesh {

namespace {

// Each tetrahedron's six edges in VTK's order of its mid-edge nodes.
constexpr std::array<std::array<int, 2>, 6> kEdges = {{{0, 1}, {1, 2}, {2, 0}, {0, 3}, {1, 3}, {2, 3}}};

uint64_t edge_key(int32_t a, int32_t b) {
  if (a > b) std::swap(a, b);
  return (static_cast<uint64_t>(static_cast<uint32_t>(a)) << 32) | static_cast<uint32_t>(b);
}

// The mesh's distinct edges (sorted keys) and each tetrahedron's six edge indices.
struct Edges {
  std::vector<uint64_t> keys;
  std::vector<std::array<int32_t, 6>> of_tet;
  int32_t find(int32_t a, int32_t b) const {
    return static_cast<int32_t>(std::lower_bound(keys.begin(), keys.end(), edge_key(a, b)) - keys.begin());
  }
};

Edges edges_of(const TetMesh& m) {
  Edges e;
  e.keys.resize(6 * m.tets.size());
  parallel_for(static_cast<long>(m.tets.size()), 1 << 14, [&](long b, long end) {
    for (long t = b; t < end; ++t)
      for (size_t k = 0; k < 6; ++k)
        e.keys[6 * static_cast<size_t>(t) + k] =
            edge_key(m.tets[static_cast<size_t>(t)][static_cast<size_t>(kEdges[k][0])],
                     m.tets[static_cast<size_t>(t)][static_cast<size_t>(kEdges[k][1])]);
  });
  parallel_sort(e.keys);
  e.keys.erase(std::unique(e.keys.begin(), e.keys.end()), e.keys.end());
  e.of_tet.resize(m.tets.size());
  parallel_for(static_cast<long>(m.tets.size()), 1 << 12, [&](long b, long end) {
    for (long t = b; t < end; ++t)
      for (size_t k = 0; k < 6; ++k)
        e.of_tet[static_cast<size_t>(t)][k] = e.find(m.tets[static_cast<size_t>(t)][static_cast<size_t>(kEdges[k][0])],
                                                     m.tets[static_cast<size_t>(t)][static_cast<size_t>(kEdges[k][1])]);
  });
  return e;
}

Vec3 edge_midpoint(const TetMesh& m, uint64_t key) {
  const auto a = static_cast<size_t>(key >> 32), b = static_cast<size_t>(key & 0xffffffffu);
  return 0.5 * (m.vertices[a] + m.vertices[b]);
}

double det3(const Vec3& a, const Vec3& b, const Vec3& c) { return dot(a, cross(b, c)); }

QualityStats stats_of(std::vector<double> v) {
  QualityStats s;
  if (v.empty()) return s;
  std::sort(v.begin(), v.end());
  s.min = v.front();
  s.p5 = v[v.size() / 20];
  s.median = v[v.size() / 2];
  return s;
}

}  // namespace

double hex_scaled_jacobian(const std::array<Vec3, 8>& x) {
  // Each corner's three neighbours along the hexahedron's edges, in right-handed order.
  static constexpr int kNeighbours[8][3] = {{1, 3, 4}, {2, 0, 5}, {3, 1, 6}, {0, 2, 7},
                                            {7, 5, 0}, {4, 6, 1}, {5, 7, 2}, {6, 4, 3}};
  double lo = 1;
  for (int c = 0; c < 8; ++c) {
    Vec3 e[3];
    for (int k = 0; k < 3; ++k) {
      e[k] = x[static_cast<size_t>(kNeighbours[c][k])] - x[static_cast<size_t>(c)];
      const double n = norm(e[k]);
      if (!(n > 0)) return 0;
      e[k] = e[k] / n;
    }
    lo = std::min(lo, det3(e[0], e[1], e[2]));
  }
  return lo;
}

CellMesh hexes_from_tets(const TetMesh& m, QualityStats* scaled_jacobian) {
  if (m.tets.empty()) throw EmptyResult("no tetrahedra to split into hexahedra");
  const Edges edges = edges_of(m);
  // Faces: sorted corner triples, distinct.
  std::vector<std::array<int32_t, 4>> faces(4 * m.tets.size());
  const auto face_key = [](int32_t a, int32_t b, int32_t c) {
    std::array<int32_t, 4> f{a, b, c, 0};
    std::sort(f.begin(), f.begin() + 3);
    return f;
  };
  static constexpr int kFaces[4][3] = {{1, 2, 3}, {0, 2, 3}, {0, 1, 3}, {0, 1, 2}};
  for (size_t t = 0; t < m.tets.size(); ++t)
    for (size_t f = 0; f < 4; ++f)
      faces[4 * t + f] =
          face_key(m.tets[t][static_cast<size_t>(kFaces[f][0])], m.tets[t][static_cast<size_t>(kFaces[f][1])],
                   m.tets[t][static_cast<size_t>(kFaces[f][2])]);
  parallel_sort(faces);
  faces.erase(std::unique(faces.begin(), faces.end()), faces.end());
  const auto face_of = [&](int32_t a, int32_t b, int32_t c) {
    return static_cast<int32_t>(std::lower_bound(faces.begin(), faces.end(), face_key(a, b, c)) - faces.begin());
  };
  CellMesh h;
  h.kind = CellMesh::Kind::kHex;
  const auto nv = static_cast<int32_t>(m.vertices.size()), ne = static_cast<int32_t>(edges.keys.size()),
             nf = static_cast<int32_t>(faces.size());
  h.vertices.reserve(m.vertices.size() + edges.keys.size() + faces.size() + m.tets.size());
  h.vertices = m.vertices;
  for (uint64_t k : edges.keys) h.vertices.push_back(edge_midpoint(m, k));
  for (const auto& f : faces)
    h.vertices.push_back((m.vertices[static_cast<size_t>(f[0])] + m.vertices[static_cast<size_t>(f[1])] +
                          m.vertices[static_cast<size_t>(f[2])]) /
                         3.0);
  for (const auto& t : m.tets) {
    Vec3 c{};
    for (int32_t v : t) c += m.vertices[static_cast<size_t>(v)];
    h.vertices.push_back(c / 4.0);
  }
  const auto edge_node = [&](int32_t a, int32_t b) { return nv + edges.find(a, b); };
  const auto face_node = [&](int32_t a, int32_t b, int32_t c) { return nv + ne + face_of(a, b, c); };
  h.cells.resize(32 * m.tets.size());
  h.cell_labels.resize(4 * m.tets.size(), 0);
  parallel_for(static_cast<long>(m.tets.size()), 1 << 12, [&](long b, long end) {
    for (long ti = b; ti < end; ++ti) {
      const auto t = static_cast<size_t>(ti);
      const auto& T = m.tets[t];
      const int32_t centre = nv + ne + nf + static_cast<int32_t>(t);
      for (size_t c = 0; c < 4; ++c) {
        // The corner's three neighbours, turned so that they are right-handed seen from it.
        std::array<int32_t, 3> o{};
        for (size_t k = 0, n = 0; k < 4; ++k)
          if (k != c) o[n++] = T[k];
        const Vec3& x = m.vertices[static_cast<size_t>(T[c])];
        if (det3(m.vertices[static_cast<size_t>(o[0])] - x, m.vertices[static_cast<size_t>(o[1])] - x,
                 m.vertices[static_cast<size_t>(o[2])] - x) < 0)
          std::swap(o[1], o[2]);
        const int32_t v = T[c];
        const std::array<int32_t, 8> hex = {v,
                                            edge_node(v, o[0]),
                                            face_node(v, o[0], o[1]),
                                            edge_node(v, o[1]),
                                            edge_node(v, o[2]),
                                            face_node(v, o[0], o[2]),
                                            centre,
                                            face_node(v, o[1], o[2])};
        std::copy(hex.begin(), hex.end(), h.cells.begin() + static_cast<std::ptrdiff_t>(8 * (4 * t + c)));
        if (!m.tet_labels.empty()) h.cell_labels[4 * t + c] = m.tet_labels[t];
      }
    }
  });
  for (size_t f = 0; f < m.boundary.size(); ++f) {
    const auto& B = m.boundary[f];
    const int32_t centre = face_node(B[0], B[1], B[2]);
    for (size_t c = 0; c < 3; ++c) {
      const int32_t v = B[c], next = B[(c + 1) % 3], prev = B[(c + 2) % 3];
      for (int32_t id : {v, edge_node(v, next), centre, edge_node(v, prev)}) h.faces.push_back(id);
      h.face_tags.push_back(m.boundary_tags.empty() ? int16_t{0} : m.boundary_tags[f]);
    }
  }
  if (scaled_jacobian) {
    std::vector<double> q(h.cell_count());
    parallel_for(static_cast<long>(q.size()), 1 << 14, [&](long b, long end) {
      for (long i = b; i < end; ++i) {
        std::array<Vec3, 8> x;
        for (size_t k = 0; k < 8; ++k) x[k] = h.vertices[static_cast<size_t>(h.cells[8 * static_cast<size_t>(i) + k])];
        q[static_cast<size_t>(i)] = hex_scaled_jacobian(x);
      }
    });
    *scaled_jacobian = stats_of(std::move(q));
  }
  return h;
}

double quadratic_tet_jacobian(const std::array<Vec3, 10>& x, double l1, double l2, double l3) {
  const double L[4] = {1 - l1 - l2 - l3, l1, l2, l3};
  // dL_i / d(xi_a): L0 falls along every axis, L_a rises along its own.
  const auto dl = [](int i, int a) { return i == 0 ? -1.0 : (i == a + 1 ? 1.0 : 0.0); };
  Vec3 J[3];
  for (int a = 0; a < 3; ++a) {
    Vec3 d{};
    for (int i = 0; i < 4; ++i) d += ((4 * L[i] - 1) * dl(i, a)) * x[static_cast<size_t>(i)];
    for (size_t e = 0; e < 6; ++e) {
      const int i = kEdges[e][0], j = kEdges[e][1];
      d += (4 * (L[j] * dl(i, a) + L[i] * dl(j, a))) * x[4 + e];
    }
    J[a] = d;
  }
  return det3(J[0], J[1], J[2]);
}

CellMesh quadratic_tets(const TetMesh& m, const std::function<std::optional<Vec3>(const Vec3&, int16_t)>& to_surface,
                        QuadraticStats* stats) {
  if (m.tets.empty()) throw EmptyResult("no tetrahedra to make quadratic");
  const Edges edges = edges_of(m);
  const auto nv = static_cast<int32_t>(m.vertices.size());
  std::vector<Vec3> mid(edges.keys.size());
  for (size_t e = 0; e < mid.size(); ++e) mid[e] = edge_midpoint(m, edges.keys[e]);
  std::vector<char> curved(mid.size(), 0);
  QuadraticStats st;
  // Boundary edges: the node onto the surface of (the first) boundary face it borders.
  std::vector<int16_t> edge_tag(mid.size(), -1);
  for (size_t f = 0; f < m.boundary.size(); ++f)
    for (size_t c = 0; c < 3; ++c) {
      const int32_t e = edges.find(m.boundary[f][c], m.boundary[f][(c + 1) % 3]);
      if (edge_tag[static_cast<size_t>(e)] < 0)
        edge_tag[static_cast<size_t>(e)] = m.boundary_tags.empty() ? 0 : m.boundary_tags[f];
    }
  parallel_for(static_cast<long>(mid.size()), 1 << 12, [&](long b, long end) {
    for (long e = b; e < end; ++e)
      if (edge_tag[static_cast<size_t>(e)] >= 0)
        if (const auto p = to_surface(mid[static_cast<size_t>(e)], edge_tag[static_cast<size_t>(e)])) {
          mid[static_cast<size_t>(e)] = *p;
          curved[static_cast<size_t>(e)] = 1;
        }
  });
  // Nodes and quadrature points where the Jacobian is checked (barycentric l1, l2, l3).
  std::vector<std::array<double, 3>> at = {{0, 0, 0},   {1, 0, 0},  {0, 1, 0},  {0, 0, 1},   {.5, 0, 0},
                                           {.5, .5, 0}, {0, .5, 0}, {0, 0, .5}, {.5, 0, .5}, {0, .5, .5}};
  const double qa = 0.5854101966249685, qb = 0.1381966011250105;
  for (const auto& q : std::vector<std::array<double, 3>>{{qb, qb, qb}, {qa, qb, qb}, {qb, qa, qb}, {qb, qb, qa}})
    at.push_back(q);
  std::vector<double> ratio(m.tets.size(), 1.0);
  const auto nodes_of = [&](size_t t) {
    std::array<Vec3, 10> x;
    for (size_t k = 0; k < 4; ++k) x[k] = m.vertices[static_cast<size_t>(m.tets[t][k])];
    for (size_t k = 0; k < 6; ++k) x[4 + k] = mid[static_cast<size_t>(edges.of_tet[t][k])];
    return x;
  };
  for (int round = 0; round < 20; ++round) {
    std::vector<char> bad(m.tets.size(), 0);
    parallel_for(static_cast<long>(m.tets.size()), 1 << 12, [&](long b, long end) {
      for (long ti = b; ti < end; ++ti) {
        const auto t = static_cast<size_t>(ti);
        bool any_curved = false;
        for (int32_t e : edges.of_tet[t]) any_curved = any_curved || curved[static_cast<size_t>(e)];
        if (!any_curved) {
          ratio[t] = 1.0;
          continue;
        }
        const std::array<Vec3, 10> x = nodes_of(t);
        const double straight = det3(x[1] - x[0], x[2] - x[0], x[3] - x[0]);
        double lo = 1e300;
        for (const auto& p : at) lo = std::min(lo, quadratic_tet_jacobian(x, p[0], p[1], p[2]) / straight);
        ratio[t] = lo;
        bad[t] = lo <= 0 ? 1 : 0;
      }
    });
    bool any = false;
    for (size_t t = 0; t < m.tets.size(); ++t)
      if (bad[t]) {
        any = true;
        ++st.straightened_tets;
        for (int32_t e : edges.of_tet[t])
          if (curved[static_cast<size_t>(e)]) {
            curved[static_cast<size_t>(e)] = 0;
            mid[static_cast<size_t>(e)] = edge_midpoint(m, edges.keys[static_cast<size_t>(e)]);
          }
      }
    if (!any) break;
  }
  for (char c : curved) st.curved_edges += c != 0;
  st.jacobian_ratio = stats_of(ratio);
  CellMesh q;
  q.kind = CellMesh::Kind::kQuadraticTet;
  q.vertices = m.vertices;
  q.vertices.insert(q.vertices.end(), mid.begin(), mid.end());
  q.cells.reserve(10 * m.tets.size());
  for (size_t t = 0; t < m.tets.size(); ++t) {
    for (int32_t v : m.tets[t]) q.cells.push_back(v);
    for (int32_t e : edges.of_tet[t]) q.cells.push_back(nv + e);
  }
  q.cell_labels = m.tet_labels;
  for (size_t f = 0; f < m.boundary.size(); ++f) {
    const auto& B = m.boundary[f];
    for (int32_t v : B) q.faces.push_back(v);
    for (size_t c = 0; c < 3; ++c) q.faces.push_back(nv + edges.find(B[c], B[(c + 1) % 3]));
    q.face_tags.push_back(m.boundary_tags.empty() ? int16_t{0} : m.boundary_tags[f]);
  }
  if (stats) *stats = st;
  return q;
}

}  // namespace heartmesh
