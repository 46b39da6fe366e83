// Marching cubes with a case table generated from one face rule, so the surface is a closed
// 2-manifold by construction (no hand-typed table, no cracks between ambiguous faces).
//
// Face rule: on each cube face, walk its corners counter-clockwise seen from outside the cube;
// every maximal run of inside corners (value >= iso) is cut off by one segment from the crossing
// where the walk leaves the run to the crossing where it entered it. Ambiguous faces (inside
// corners diagonal) therefore always separate the inside corners. Both cubes sharing a face see
// the same segments, traversed in opposite directions, so the loops of all cubes fit together
// into one oriented surface. Each loop is triangulated as a fan, or around its centroid when the
// loop crosses one face twice (a fan diagonal could then lie in the shared face).
//
// Extraction runs in two passes over rows of the grid (counting, then writing into pre-sized
// arrays at prefix-sum offsets), in the manner of flying edges: parallel, deterministic, and each
// crossed grid edge owns exactly one welded vertex.
#include <array>
#include <cmath>
#include <cstdio>
#include <numeric>
#include <string>
#include <vector>

#include "heartmesh/error.h"
#include "heartmesh/parallel.h"
#include "heartmesh/surface.h"

namespace heartmesh {
namespace {

constexpr int kNoEdge = -1;

struct CubeCase {
  // Triangles as triples of vertex slots: 0..11 = the vertex on cube edge e, 12 + l = centroid of
  // loop l. Listed counter-clockwise seen from outside the blood.
  std::vector<std::array<int8_t, 3>> triangles;
  // Loops that are triangulated around their centroid: their edges.
  std::vector<std::vector<int8_t>> centroid_loops;
};

struct CaseTable {
  std::array<std::array<int8_t, 2>, 12> edge_corners{};
  std::array<CubeCase, 256> cases;
};

int corner_id(int dx, int dy, int dz) { return dx | (dy << 1) | (dz << 2); }

CaseTable make_table() {
  CaseTable t;
  // Edges: 0-3 along x, 4-7 along y, 8-11 along z.
  int e = 0;
  int edge_of[8][8];
  for (auto& row : edge_of)
    for (int& x : row) x = kNoEdge;
  for (int axis = 0; axis < 3; ++axis)
    for (int a = 0; a < 8; ++a) {
      if (a & (1 << axis)) continue;
      const int b = a | (1 << axis);
      t.edge_corners[static_cast<size_t>(e)] = {static_cast<int8_t>(a), static_cast<int8_t>(b)};
      edge_of[a][b] = edge_of[b][a] = e;
      ++e;
    }
  // Faces with corners counter-clockwise seen from outside: (u, v) with e_u x e_v = outward normal.
  std::vector<std::array<int, 4>> faces;
  for (int axis = 0; axis < 3; ++axis)
    for (int side = 0; side < 2; ++side) {
      int u = (axis + 1) % 3, v = (axis + 2) % 3;
      if (side == 0) std::swap(u, v);
      std::array<int, 4> f{};
      const int uv[4][2] = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
      for (int c = 0; c < 4; ++c) {
        int d[3];
        d[axis] = side;
        d[u] = uv[c][0];
        d[v] = uv[c][1];
        f[static_cast<size_t>(c)] = corner_id(d[0], d[1], d[2]);
      }
      faces.push_back(f);
    }
  for (int code = 0; code < 256; ++code) {
    const auto inside = [&](int c) { return (code >> c) & 1; };
    std::array<int, 12> next{};
    next.fill(kNoEdge);
    std::array<int, 12> face_of_segment{};
    for (size_t fi = 0; fi < faces.size(); ++fi) {
      const auto& f = faces[fi];
      for (int i = 0; i < 4; ++i) {
        const int prev = f[static_cast<size_t>((i + 3) % 4)], cur = f[static_cast<size_t>(i)];
        if (!inside(cur) || inside(prev)) continue;  // run starts at i
        int j = i;
        while (inside(f[static_cast<size_t>((j + 1) % 4)])) j = (j + 1) % 4;
        const int entry = edge_of[prev][cur];
        const int exit = edge_of[f[static_cast<size_t>(j)]][f[static_cast<size_t>((j + 1) % 4)]];
        if (next[static_cast<size_t>(exit)] != kNoEdge) throw std::logic_error("marching cubes table: edge used twice");
        next[static_cast<size_t>(exit)] = entry;
        face_of_segment[static_cast<size_t>(exit)] = static_cast<int>(fi);
      }
    }
    std::array<bool, 12> seen{};
    auto& cc = t.cases[static_cast<size_t>(code)];
    for (int s = 0; s < 12; ++s) {
      if (next[static_cast<size_t>(s)] == kNoEdge || seen[static_cast<size_t>(s)]) continue;
      std::vector<int8_t> loop;
      std::vector<int> loop_faces;
      for (int x = s; !seen[static_cast<size_t>(x)]; x = next[static_cast<size_t>(x)]) {
        seen[static_cast<size_t>(x)] = true;
        loop.push_back(static_cast<int8_t>(x));
        loop_faces.push_back(face_of_segment[static_cast<size_t>(x)]);
        if (next[static_cast<size_t>(x)] == kNoEdge) throw std::logic_error("marching cubes table: open loop");
      }
      // The walk above leaves the loop oriented with its normal into the blood: reverse it.
      std::reverse(loop.begin(), loop.end());
      std::sort(loop_faces.begin(), loop_faces.end());
      const bool face_twice = std::adjacent_find(loop_faces.begin(), loop_faces.end()) != loop_faces.end();
      if (face_twice) {
        const auto slot = static_cast<int8_t>(12 + cc.centroid_loops.size());
        for (size_t i = 0; i < loop.size(); ++i) cc.triangles.push_back({slot, loop[i], loop[(i + 1) % loop.size()]});
        cc.centroid_loops.push_back(loop);
      } else {
        for (size_t i = 1; i + 1 < loop.size(); ++i) cc.triangles.push_back({loop[0], loop[i], loop[i + 1]});
      }
    }
  }
  return t;
}

std::string fmt_hu(double x) {
  char b[64];
  std::snprintf(b, sizeof b, "%.1f HU", x);
  return b;
}

const CaseTable& table() {
  static const CaseTable t = make_table();
  return t;
}

/// Marching cubes in two passes over rows of voxels, both parallel over slices: the first
/// counts each row's edge crossings and each cube row's triangles, the offsets follow by prefix
/// sums, and the second writes every vertex and triangle at its place, so the mesh does not
/// depend on the threads.
struct Extraction {
  const CaseTable& T = table();
  const float* v;
  int64_t nx, ny, nz;
  float iso;
  int64_t rows, cube_rows;
  // Per row (j, k): edge crossings along x, y, z, their vertices' first ids, the range of i where
  // any crosses; per cube row: triangles, centroid vertices, their first ids, the cubes' range.
  std::vector<int64_t> cnt_x, cnt_y, cnt_z, off_x, off_y, off_z, row_lo, row_hi;
  std::vector<int64_t> cnt_tri, cnt_cen, off_tri, off_cen, cube_lo, cube_hi;
  int64_t nv = 0, nt = 0;

  Extraction(const Volume& ct, float isovalue)
      : v(ct.data.data()),
        nx(ct.grid.size[0]),
        ny(ct.grid.size[1]),
        nz(ct.grid.size[2]),
        iso(isovalue),
        rows(ny * nz),
        cube_rows((ny - 1) * (nz - 1)) {
    for (auto* x : {&cnt_x, &cnt_y, &cnt_z, &off_x, &off_y, &off_z, &row_lo, &row_hi})
      x->resize(static_cast<size_t>(rows));
    for (auto* x : {&cnt_tri, &cnt_cen, &off_tri, &off_cen, &cube_lo, &cube_hi})
      x->resize(static_cast<size_t>(cube_rows));
  }
  float at(int64_t i, int64_t j, int64_t k) const { return v[i + nx * (j + ny * k)]; }
  bool in(int64_t i, int64_t j, int64_t k) const { return at(i, j, k) >= iso; }
  int cube_code(int64_t i, int64_t j, int64_t k) const {
    int code = 0;
    for (int c = 0; c < 8; ++c)
      if (in(i + (c & 1), j + ((c >> 1) & 1), k + ((c >> 2) & 1))) code |= 1 << c;
    return code;
  }

  /// Pass 1a: crossings per row, and the range of i where any edge of the row crosses.
  void count_crossings() {
    parallel_for(nz, 1, [&](long k0, long k1) {
      for (int64_t k = k0; k < k1; ++k)
        for (int64_t j = 0; j < ny; ++j) {
          const auto r = static_cast<size_t>(j + ny * k);
          int64_t cx = 0, cy = 0, cz = 0, first = nx, last = -1;
          const float* p = v + nx * (j + ny * k);
          const float* py = j + 1 < ny ? p + nx : nullptr;
          const float* pz = k + 1 < nz ? p + nx * ny : nullptr;
          for (int64_t i = 0; i < nx; ++i) {
            const bool a = p[i] >= iso;
            const bool x = i + 1 < nx && a != (p[i + 1] >= iso);
            const bool y = py && a != (py[i] >= iso);
            const bool z = pz && a != (pz[i] >= iso);
            cx += x;
            cy += y;
            cz += z;
            if (x || y || z) {
              first = std::min(first, i);
              last = i;
            }
          }
          cnt_x[r] = cx;
          cnt_y[r] = cy;
          cnt_z[r] = cz;
          row_lo[r] = first;
          row_hi[r] = last;
        }
    });
  }

  /// The cubes of cube row (j, k) that can hold surface: those touching a crossing edge of its
  /// four rows. Cube i uses edges at i (all rows) and i + 1 (y and z edges).
  void cube_ranges() {
    for (int64_t k = 0; k + 1 < nz; ++k)
      for (int64_t j = 0; j + 1 < ny; ++j) {
        int64_t lo_i = nx, hi_i = -1;
        for (int d = 0; d < 4; ++d) {
          const auto r = static_cast<size_t>((j + (d & 1)) + ny * (k + (d >> 1)));
          lo_i = std::min(lo_i, row_lo[r]);
          hi_i = std::max(hi_i, row_hi[r]);
        }
        const auto cr = static_cast<size_t>(j + (ny - 1) * k);
        cube_lo[cr] = std::max<int64_t>(0, lo_i - 1);
        cube_hi[cr] = std::min<int64_t>(nx - 2, hi_i);  // inclusive; empty when hi < lo
      }
  }

  /// Pass 1b: triangles and centroid vertices per cube row.
  void count_cubes() {
    parallel_for(nz - 1, 1, [&](long k0, long k1) {
      for (int64_t k = k0; k < k1; ++k)
        for (int64_t j = 0; j + 1 < ny; ++j) {
          const auto cr = static_cast<size_t>(j + (ny - 1) * k);
          int64_t ntri = 0, ncen = 0;
          for (int64_t i = cube_lo[cr]; i <= cube_hi[cr]; ++i) {
            const auto& cc = T.cases[static_cast<size_t>(cube_code(i, j, k))];
            ntri += static_cast<int64_t>(cc.triangles.size());
            ncen += static_cast<int64_t>(cc.centroid_loops.size());
          }
          cnt_tri[cr] = ntri;
          cnt_cen[cr] = ncen;
        }
    });
  }

  /// Offsets: per row its x, y, z edge vertices; then centroid vertices per cube row.
  void assign_offsets() {
    for (size_t r = 0; r < static_cast<size_t>(rows); ++r) {
      off_x[r] = nv;
      nv += cnt_x[r];
      off_y[r] = nv;
      nv += cnt_y[r];
      off_z[r] = nv;
      nv += cnt_z[r];
    }
    for (size_t r = 0; r < static_cast<size_t>(cube_rows); ++r) {
      off_cen[r] = nv;
      nv += cnt_cen[r];
      off_tri[r] = nt;
      nt += cnt_tri[r];
    }
  }

  /// Pass 2a: edge vertices.
  void edge_vertices(SurfaceMesh& m, const Grid& g) const {
    const Mat3 M = g.index_to_physical();
    const auto phys = [&](double i, double j, double k) { return g.origin + M * Vec3{i, j, k}; };
    const auto frac = [&](float a, float b) {
      const double t = (static_cast<double>(iso) - a) / (static_cast<double>(b) - a);
      return std::clamp(t, 1e-3, 1.0 - 1e-3);
    };
    parallel_for(nz, 1, [&](long k0, long k1) {
      for (int64_t k = k0; k < k1; ++k)
        for (int64_t j = 0; j < ny; ++j) {
          const auto r = static_cast<size_t>(j + ny * k);
          int64_t ix = off_x[r], iy = off_y[r], iz = off_z[r];
          for (int64_t i = row_lo[r]; i <= row_hi[r]; ++i) {
            const float a = at(i, j, k);
            const bool ia = a >= iso;
            if (i + 1 < nx && ia != (at(i + 1, j, k) >= iso))
              m.vertices[static_cast<size_t>(ix++)] = phys(static_cast<double>(i) + frac(a, at(i + 1, j, k)),
                                                           static_cast<double>(j), static_cast<double>(k));
            if (j + 1 < ny && ia != (at(i, j + 1, k) >= iso))
              m.vertices[static_cast<size_t>(iy++)] = phys(
                  static_cast<double>(i), static_cast<double>(j) + frac(a, at(i, j + 1, k)), static_cast<double>(k));
            if (k + 1 < nz && ia != (at(i, j, k + 1) >= iso))
              m.vertices[static_cast<size_t>(iz++)] = phys(static_cast<double>(i), static_cast<double>(j),
                                                           static_cast<double>(k) + frac(a, at(i, j, k + 1)));
          }
        }
    });
  }

  /// The running vertex counters of one cube row: x-edge rows for (dy, dz); y-edge rows for dz;
  /// z-edge rows for dy.
  struct Counters {
    int64_t cx[4], cy[2], cz[2];
    int64_t tri, cen;
  };

  /// Pass 2b for cube (i, j, k): its triangles, each crossed edge's vertex id read from the
  /// running counters, which then advance past the cube's dx = 0 edges.
  void cube_triangles(SurfaceMesh& m, int64_t i, int64_t j, int64_t k, Counters& n, bool flip) const {
    int64_t(&cx)[4] = n.cx;
    int64_t(&cy)[2] = n.cy;
    int64_t(&cz)[2] = n.cz;
    int64_t& tri = n.tri;
    int64_t& cen = n.cen;
    const int code = cube_code(i, j, k);
    bool cross[12];
    int64_t id[12];
    for (int e = 0; e < 12; ++e) {
      const int a = T.edge_corners[static_cast<size_t>(e)][0], b = T.edge_corners[static_cast<size_t>(e)][1];
      cross[e] = ((code >> a) & 1) != ((code >> b) & 1);
    }
    // x edges: e = 0..3 at corner a = (0, dy, dz) -> d = dy + 2 dz.
    for (int e = 0; e < 4; ++e) {
      const int a = T.edge_corners[static_cast<size_t>(e)][0];
      const int d = ((a >> 1) & 1) | (((a >> 2) & 1) << 1);
      id[e] = cross[e] ? cx[d] : -1;
    }
    // y edges: e = 4..7 at corner (dx, 0, dz); counter of row dz, offset by dx.
    for (int e = 4; e < 8; ++e) {
      const int a = T.edge_corners[static_cast<size_t>(e)][0];
      const int dx = a & 1, dz = (a >> 2) & 1;
      id[e] = -1;
      if (cross[e]) {
        int64_t base = cy[dz];
        if (dx == 1) {
          // the dx = 0 edge of the same row (enumerated just before) precedes this one
          if (cross[e - 1]) ++base;
        }
        id[e] = base;
      }
    }
    for (int e = 8; e < 12; ++e) {
      const int a = T.edge_corners[static_cast<size_t>(e)][0];
      const int dx = a & 1, dy = (a >> 1) & 1;
      id[e] = -1;
      if (cross[e]) {
        int64_t base = cz[dy];
        if (dx == 1 && cross[e - 1]) ++base;
        id[e] = base;
      }
    }
    const auto& cc = T.cases[static_cast<size_t>(code)];
    int64_t cen_id[4];
    for (size_t l = 0; l < cc.centroid_loops.size(); ++l) {
      Vec3 c{};
      for (int8_t e : cc.centroid_loops[l]) c += m.vertices[static_cast<size_t>(id[e])];
      cen_id[l] = cen;
      m.vertices[static_cast<size_t>(cen++)] = c / static_cast<double>(cc.centroid_loops[l].size());
    }
    for (const auto& t3 : cc.triangles) {
      std::array<int32_t, 3> out;
      for (int s = 0; s < 3; ++s)
        out[static_cast<size_t>(s)] = static_cast<int32_t>(
            t3[static_cast<size_t>(s)] < 12 ? id[t3[static_cast<size_t>(s)]] : cen_id[t3[static_cast<size_t>(s)] - 12]);
      if (flip) std::swap(out[1], out[2]);
      m.triangles[static_cast<size_t>(tri++)] = out;
    }
    // Advance the counters past this cube's dx = 0 edges.
    for (int e = 0; e < 4; ++e) {
      const int a = T.edge_corners[static_cast<size_t>(e)][0];
      if (cross[e]) ++cx[((a >> 1) & 1) | (((a >> 2) & 1) << 1)];
    }
    for (int e = 4; e < 8; ++e) {
      const int a = T.edge_corners[static_cast<size_t>(e)][0];
      if ((a & 1) == 0 && cross[e]) ++cy[(a >> 2) & 1];
    }
    for (int e = 8; e < 12; ++e) {
      const int a = T.edge_corners[static_cast<size_t>(e)][0];
      if ((a & 1) == 0 && cross[e]) ++cz[(a >> 1) & 1];
    }
  }

  /// Pass 2b: triangles.
  void triangles(SurfaceMesh& m, bool flip) const {
    parallel_for(nz - 1, 1, [&](long k0, long k1) {
      for (int64_t k = k0; k < k1; ++k)
        for (int64_t j = 0; j + 1 < ny; ++j) {
          const auto cr = static_cast<size_t>(j + (ny - 1) * k);
          Counters n;
          for (int d = 0; d < 4; ++d) n.cx[d] = off_x[static_cast<size_t>((j + (d & 1)) + ny * (k + (d >> 1)))];
          for (int d = 0; d < 2; ++d) n.cy[d] = off_y[static_cast<size_t>(j + ny * (k + d))];
          for (int d = 0; d < 2; ++d) n.cz[d] = off_z[static_cast<size_t>((j + d) + ny * k)];
          n.tri = off_tri[cr];
          n.cen = off_cen[cr];
          for (int64_t i = cube_lo[cr]; i <= cube_hi[cr]; ++i) cube_triangles(m, i, j, k, n, flip);
        }
    });
  }
};

}  // namespace

SurfaceMesh extract_surface(const Volume& ct, double isovalue) {
  const auto& g = ct.grid;
  if (g.size[0] < 2 || g.size[1] < 2 || g.size[2] < 2)
    throw InvalidInput("volume too small for an isosurface (needs at least 2 voxels per axis)");
  const auto [lo, hi] = value_range(ct);
  if (!std::isfinite(isovalue)) throw InvalidParameter("isovalue is not a number");
  if (isovalue > hi)
    throw EmptyResult("no voxel above the isovalue " + fmt_hu(isovalue) + " (the volume's maximum is " + fmt_hu(hi) +
                      ")");
  if (isovalue <= lo)
    throw InvalidParameter("isovalue " + fmt_hu(isovalue) + " is at or below the volume's minimum " + fmt_hu(lo) +
                           ": every voxel would be inside");
  Extraction x(ct, static_cast<float>(isovalue));
  x.count_crossings();
  x.cube_ranges();
  x.count_cubes();
  x.assign_offsets();
  if (x.nt == 0) throw EmptyResult("no voxel above the isovalue " + std::to_string(isovalue) + " HU: empty isosurface");
  if (x.nv > std::numeric_limits<int32_t>::max()) throw ResourceError("isosurface has more than 2^31 vertices");
  SurfaceMesh m;
  m.vertices.resize(static_cast<size_t>(x.nv));
  m.triangles.resize(static_cast<size_t>(x.nt));
  x.edge_vertices(m, g);
  x.triangles(m, g.index_to_physical().determinant() < 0);  // a left-handed voxel frame mirrors orientation
  m.normals = vertex_normals(m);
  return m;
}

}  // namespace heartmesh
