// The background lattices of isosurface stuffing (internal to src/stuff).
//
// Both lattices offer the same narrow interface to the stuffing core (stuff.cpp):
//   size(), position(v)             lattice vertices
//   edge_chunks(), edges_of_chunk() every lattice edge, in fixed chunks (repeats allowed)
//   tet_chunks(), tets_of_chunk()   every lattice tetrahedron exactly once, in fixed chunks
//   edge_is_long(u, w, &length)     the edge's class for warping: long (axis-aligned, the
//                                   paper's black edges) or short (the red diagonals)
// Chunks are processed in parallel and concatenated in chunk order, so the result does not
// depend on the thread count.
#pragma once

#include <array>
#include <cmath>
#include <cstdint>
#include <memory>
#include <vector>

#include "heartmesh/geometry.h"
#include "heartmesh/stuff.h"

namespace heartmesh::stuffing {

/// The uniform BCC lattice, implicit. Corners at lo + h (i, j, k), i in [0, n], centres at
/// lo + h (i + 1/2, j + 1/2, k + 1/2), i in [0, n). Long edges join neighbouring corners and
/// neighbouring centres (length h), short edges join a centre to the 8 corners of its cube
/// (sqrt(3) h / 2). Tetrahedra: for two neighbouring centres and each edge of the square face
/// between their cubes, one tetrahedron (the two centres plus that edge's two corners): 12 per
/// cube volume, each with two opposite long edges and four short ones.
struct UniformLattice {
  Vec3 lo;
  double h = 1;
  int64_t n[3] = {0, 0, 0};  // cubes per axis

  int64_t corners() const { return (n[0] + 1) * (n[1] + 1) * (n[2] + 1); }
  int64_t centres() const { return n[0] * n[1] * n[2]; }
  int64_t size() const { return corners() + centres(); }
  int64_t corner(int64_t i, int64_t j, int64_t k) const { return i + (n[0] + 1) * (j + (n[1] + 1) * k); }
  int64_t centre(int64_t i, int64_t j, int64_t k) const { return corners() + i + n[0] * (j + n[1] * k); }
  bool is_centre(int64_t v) const { return v >= corners(); }
  void coords(int64_t v, int64_t c[3]) const {
    if (v < corners()) {
      c[0] = v % (n[0] + 1);
      c[1] = (v / (n[0] + 1)) % (n[1] + 1);
      c[2] = v / ((n[0] + 1) * (n[1] + 1));
    } else {
      v -= corners();
      c[0] = v % n[0];
      c[1] = (v / n[0]) % n[1];
      c[2] = v / (n[0] * n[1]);
    }
  }
  Vec3 position(int64_t v) const {
    int64_t c[3];
    coords(v, c);
    const double s = is_centre(v) ? 0.5 : 0.0;
    return lo + Vec3{(c[0] + s) * h, (c[1] + s) * h, (c[2] + s) * h};
  }
  bool edge_is_long(int64_t u, int64_t w, double* length) const {
    const bool is_long = is_centre(u) == is_centre(w);
    *length = is_long ? h : std::sqrt(3.0) * h / 2;
    return is_long;
  }

  /// Chunk k: the edges whose lower-id endpoint lies in z-layer k.
  int64_t edge_chunks() const { return n[2] + 1; }
  template <class Fn>
  void edges_of_chunk(int64_t k, Fn&& fn) const {
    for (int64_t j = 0; j <= n[1]; ++j)
      for (int64_t i = 0; i <= n[0]; ++i) {
        const int64_t c = corner(i, j, k);
        if (i < n[0]) fn(c, corner(i + 1, j, k));
        if (j < n[1]) fn(c, corner(i, j + 1, k));
        if (k < n[2]) fn(c, corner(i, j, k + 1));
      }
    if (k >= n[2]) return;
    for (int64_t j = 0; j < n[1]; ++j)
      for (int64_t i = 0; i < n[0]; ++i) {
        const int64_t c = centre(i, j, k);
        if (i + 1 < n[0]) fn(c, centre(i + 1, j, k));
        if (j + 1 < n[1]) fn(c, centre(i, j + 1, k));
        if (k + 1 < n[2]) fn(c, centre(i, j, k + 1));
        for (int d = 0; d < 8; ++d) fn(c, corner(i + (d & 1), j + ((d >> 1) & 1), k + ((d >> 2) & 1)));
      }
  }

  /// Chunk k: the tetrahedra whose first centre lies in z-layer k.
  int64_t tet_chunks() const { return n[2]; }
  template <class Fn>
  void tets_of_chunk(int64_t k, Fn&& fn) const {
    for (int64_t j = 0; j < n[1]; ++j)
      for (int64_t i = 0; i < n[0]; ++i) {
        const int64_t c1 = centre(i, j, k);
        for (int axis = 0; axis < 3; ++axis) {
          int64_t q[3] = {i, j, k};
          q[axis] += 1;
          if (q[axis] >= n[axis]) continue;
          const int64_t c2 = centre(q[0], q[1], q[2]);
          // The square face between the two cubes lies at corner index i + 1 along `axis`.
          const int u = (axis + 1) % 3, w = (axis + 2) % 3;
          int64_t sq[4];
          const int uv[4][2] = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
          for (int s = 0; s < 4; ++s) {
            int64_t p[3] = {i, j, k};
            p[axis] += 1;
            p[u] += uv[s][0];
            p[w] += uv[s][1];
            sq[s] = corner(p[0], p[1], p[2]);
          }
          for (int s = 0; s < 4; ++s) fn(c1, c2, sq[s], sq[(s + 1) % 4]);
        }
      }
  }
};

/// The graded BCC lattice of the paper's octree variant, explicit. A strongly balanced octree
/// (leaves that touch, even at a corner, differ by at most one level) whose leaves of level 0
/// are the uniform lattice's cubes of edge h and whose leaves of level L have edge 2^L h.
/// Vertices: leaf corners and leaf centres. For every face of a leaf:
///   * the neighbour is a leaf of the same size: the BCC octahedron between the two centres,
///     four tetrahedra, each bisected at the midpoint of its face edge when a smaller leaf
///     touches that edge ("bisected tetrahedra");
///   * the neighbour is split into four smaller leaves: the pyramid from the centre over the
///     face, in eight tetrahedra fanned around the face centre;
///   * the neighbour is a larger leaf: the half pyramid over this quarter of the larger face,
///     two tetrahedra split along the diagonal from the larger face's corner to its centre,
///     which matches the larger leaf's fan.
/// Every leaf within 2 h of the isosurface (bounded through Field::bounds, or f at the centre
/// and Field::lipschitz) is of level 0, so the surface, its cut points and every warped vertex
/// lie among uniform BCC tetrahedra of edge h and the paper's angle bounds carry over; the
/// coarser tetrahedra are never cut.
struct GradedOctree;  // graded_lattice.cpp

struct GradedLattice {
  Vec3 lo;
  double h = 1;
  std::vector<std::array<int32_t, 3>> coord;  ///< per vertex, in units of h / 2 from lo
  int64_t roots = 0;                          ///< octree roots: one chunk each
  std::shared_ptr<const GradedOctree> tree;

  int64_t size() const { return static_cast<int64_t>(coord.size()); }
  Vec3 position(int64_t v) const {
    const auto& c = coord[static_cast<size_t>(v)];
    return lo + Vec3{c[0] * 0.5 * h, c[1] * 0.5 * h, c[2] * 0.5 * h};
  }
  bool edge_is_long(int64_t u, int64_t w, double* length) const {
    const auto &a = coord[static_cast<size_t>(u)], &b = coord[static_cast<size_t>(w)];
    int differ = 0;
    double s = 0;
    for (int i = 0; i < 3; ++i) {
      const double d = (a[static_cast<size_t>(i)] - b[static_cast<size_t>(i)]) * 0.5 * h;
      differ += d != 0;
      s += d * d;
    }
    *length = std::sqrt(s);
    return differ == 1;
  }

  /// The tetrahedra of the leaves below root k, generated on demand (vertex ids).
  std::vector<std::array<int32_t, 4>> chunk_tets(int64_t k) const;

  int64_t edge_chunks() const { return roots; }
  /// Edges of the chunk's tetrahedra; an edge shared by several tetrahedra repeats (the
  /// stuffing core keeps each sign-changing edge once).
  template <class Fn>
  void edges_of_chunk(int64_t k, Fn&& fn) const {
    for (const auto& t : chunk_tets(k))
      for (int i = 0; i < 4; ++i)
        for (int j = i + 1; j < 4; ++j) fn(t[static_cast<size_t>(i)], t[static_cast<size_t>(j)]);
  }
  int64_t tet_chunks() const { return roots; }
  template <class Fn>
  void tets_of_chunk(int64_t k, Fn&& fn) const {
    for (const auto& t : chunk_tets(k)) fn(t[0], t[1], t[2], t[3]);
  }
};

/// Builds the graded lattice over the uniform lattice's box (lo, h, n cubes per axis, extended
/// to whole octree roots of 2^max_level cubes). Throws ResourceError when it would exceed
/// max_bytes (estimated before each allocation).
GradedLattice build_graded_lattice(const Field& F, const Vec3& lo, double h, const int64_t n[3], int max_level,
                                   double max_bytes);

}  // namespace heartmesh::stuffing
