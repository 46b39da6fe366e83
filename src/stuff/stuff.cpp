// Isosurface stuffing on a uniform or graded BCC lattice (lattice.h).
//
// Steps: field at lattice vertices; cut points on edges with a strict sign change, by bisection
// on the field itself (they lie on the true surface); warping: a vertex closer to a cut point on
// one of its edges than alpha * edge length moves onto the closest such cut point and becomes a
// zero; then each lattice tetrahedron is filled with the stencil for its sign pattern. A stencil is
// the clipped polyhedron {f <= 0} of the tetrahedron, coned from one of its vertices; a
// quadrilateral on a lattice face is split by a rule that reads only that quadrilateral (below),
// so both tetrahedra sharing the face split it alike and the mesh is conforming. When no vertex
// can be the apex (a prism whose three diagonals turn the same way), a Steiner point at the
// polyhedron's centroid is the apex.
#include "heartmesh/stuff.h"
#include "core/union_find.h"
#include "core/vertex_simplices.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>
#include <map>
#include <numeric>

#include "core/parallel_sort.h"
#include "heartmesh/error.h"
#include "heartmesh/parallel.h"
#include "lattice.h"

namespace heartmesh {
namespace {

uint64_t edge_key(int64_t a, int64_t b) {
  const auto x = static_cast<uint64_t>(std::min(a, b)), y = static_cast<uint64_t>(std::max(a, b));
  return (x << 32) | y;
}

struct Cut {
  uint64_t key;
  Vec3 p;
};

/// The point where f = level on the segment from a (fa = f(a) - level, nonzero) to b (fb on the
/// other side): the Illinois variant of regula falsi, bracketing, to 1e-9 of the segment's length
/// (a few evaluations where bisection took 40, and it never leaves the bracket).
Vec3 find_root(const Field& F, double level, Vec3 a, double fa, Vec3 b, double fb) {
  double ta = 0, tb = 1;
  int side = 0;
  for (int it = 0; it < 60 && tb - ta > 1e-9; ++it) {
    double t = (ta * fb - tb * fa) / (fb - fa);
    if (!(t > ta && t < tb)) t = 0.5 * (ta + tb);  // rounding at a tiny bracket
    const double ft = F.f(a + (b - a) * t) - level;
    if (ft == 0) return a + (b - a) * t;
    if ((ft < 0) == (fa < 0)) {
      ta = t;
      fa = ft;
      if (side == -1) fb *= 0.5;
      side = -1;
    } else {
      tb = t;
      fb = ft;
      if (side == 1) fa *= 0.5;
      side = 1;
    }
  }
  return a + (b - a) * (0.5 * (ta + tb));
}

/// Where the domain touches itself at a vertex (two walls whose outer sheets meet within a
/// lattice cell: {g <= iso} pinches there), the tetrahedra around the vertex fall into several
/// groups that share no face through it, and the boundary is not a 2-manifold. Returns the
/// tetrahedra of every group but the largest (ties: the group of the smallest tetrahedron
/// stays), in ascending order. Splitting the vertex instead (a copy per group at the same
/// position) keeps every tetrahedron but leaves coincident nodes, which solvers and Gmsh's
/// checks refuse.
std::vector<int32_t> minor_groups_at_pinched_vertices(const TetMesh& m,
                                                      const std::vector<std::array<int32_t, 3>>& boundary) {
  const size_t nv = m.vertices.size();
  // Only boundary vertices can be pinched (an interior vertex's star is a ball).
  std::vector<char> on_boundary(nv, 0);
  for (const auto& f : boundary)
    for (int32_t v : f) on_boundary[static_cast<size_t>(v)] = 1;
  const VertexSimplices<4> stars(nv, m.tets);
  const std::vector<int64_t>& start = stars.start();
  const std::vector<int32_t>& star = stars.entries();
  // Per star entry: its group (0 = the group of the smallest tetrahedron). Parallel, read-only.
  std::vector<int32_t> group(star.size(), 0);
  std::vector<char> pinched(nv, 0);
  parallel_for(static_cast<long>(nv), 1 << 12, [&](long v0, long v1) {
    std::vector<std::pair<std::array<int32_t, 2>, int32_t>> faces;  // (other two vertices, local tet)
    UnionFind uf;
    for (long v = v0; v < v1; ++v) {
      const int64_t b = start[static_cast<size_t>(v)], e = start[static_cast<size_t>(v) + 1];
      if (e - b < 2 || !on_boundary[static_cast<size_t>(v)]) continue;
      faces.clear();
      uf.reset(static_cast<size_t>(e - b));
      for (int64_t s2 = b; s2 < e; ++s2) {
        const auto& T = m.tets[static_cast<size_t>(star[static_cast<size_t>(s2)])];
        int32_t others[3], n = 0;
        for (int32_t u : T)
          if (u != v) others[n++] = u;
        for (int x = 0; x < 3; ++x) {
          std::array<int32_t, 2> key{others[x], others[(x + 1) % 3]};
          if (key[0] > key[1]) std::swap(key[0], key[1]);
          faces.push_back({key, static_cast<int32_t>(s2 - b)});
        }
      }
      std::sort(faces.begin(), faces.end());
      const auto find = [&](int32_t x) { return uf.find(x); };
      for (size_t i = 0; i + 1 < faces.size(); ++i)
        if (faces[i].first == faces[i + 1].first) uf.unite(faces[i].second, faces[i + 1].second);
      // Star entries are in ascending tetrahedron order, so root 0 holds the smallest tetrahedron;
      // number the groups by their first entry.
      std::vector<int32_t> id(static_cast<size_t>(e - b), -1);
      int32_t groups = 0;
      for (int64_t s2 = b; s2 < e; ++s2) {
        const int32_t r = find(static_cast<int32_t>(s2 - b));
        if (id[static_cast<size_t>(r)] < 0) id[static_cast<size_t>(r)] = groups++;
        group[static_cast<size_t>(s2)] = id[static_cast<size_t>(r)];
      }
      pinched[static_cast<size_t>(v)] = groups > 1;
    }
  });
  std::vector<int32_t> out;
  for (size_t v = 0; v < nv; ++v) {
    if (!pinched[v]) continue;
    std::vector<int64_t> size;
    for (int64_t s2 = start[v]; s2 < start[v + 1]; ++s2) {
      const auto gidx = static_cast<size_t>(group[static_cast<size_t>(s2)]);
      if (size.size() <= gidx) size.resize(gidx + 1, 0);
      ++size[gidx];
    }
    const auto keep = static_cast<int32_t>(std::max_element(size.begin(), size.end()) - size.begin());
    for (int64_t s2 = start[v]; s2 < start[v + 1]; ++s2)
      if (group[static_cast<size_t>(s2)] != keep) out.push_back(star[static_cast<size_t>(s2)]);
  }
  std::sort(out.begin(), out.end());
  out.erase(std::unique(out.begin(), out.end()), out.end());
  return out;
}

/// The vertices of a clipped lattice tetrahedron (at most 8: four lattice vertices and four cut
/// points) with the planes each lies on (at most 4), in ascending id order — a flat map that
/// never allocates.
struct PlanesOf {
  struct Entry {
    int64_t id;
    int planes[5];
    int n;
  };
  std::array<Entry, 8> e{};
  int count = 0;
  void add(int64_t id, int plane) {
    int i = 0;
    while (i < count && e[static_cast<size_t>(i)].id < id) ++i;
    if (i == count || e[static_cast<size_t>(i)].id != id) {
      for (int j = count; j > i; --j) e[static_cast<size_t>(j)] = e[static_cast<size_t>(j - 1)];
      e[static_cast<size_t>(i)] = Entry{id, {}, 0};
      ++count;
    }
    Entry& x = e[static_cast<size_t>(i)];
    x.planes[x.n++] = plane;
  }
  const Entry* begin() const { return e.data(); }
  const Entry* end() const { return e.data() + count; }
  size_t size() const { return static_cast<size_t>(count); }
};

/// Outward unit normals n_i of the faces opposite vertex i of tetrahedron (a, b, c, d).
std::array<Vec3, 4> outward_face_normals(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& d) {
  const Vec3 p[4] = {a, b, c, d};
  std::array<Vec3, 4> n;
  for (int i = 0; i < 4; ++i) {
    const Vec3 &q0 = p[(i + 1) % 4], &q1 = p[(i + 2) % 4], &q2 = p[(i + 3) % 4];
    Vec3 nn = normalized(cross(q1 - q0, q2 - q0));
    if (dot(nn, p[i] - q0) > 0) nn = -nn;
    n[static_cast<size_t>(i)] = nn;
  }
  return n;
}

/// The smallest dot product n_k . n_l of outward unit normals of two faces of a tetrahedron;
/// its smallest dihedral angle is 180° - acos of it (see dihedral_angles).
double min_normal_dot(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& d) {
  std::array<Vec3, 4> n = outward_face_normals(a, b, c, d);
  double m = 2;
  for (int k = 0; k < 4; ++k)
    for (int l = k + 1; l < 4; ++l) m = std::min(m, dot(n[k], n[l]));
  return m;
}

/// A face of a tetrahedron: kTetFace[face] of m.tets[tet].
struct FaceRef {
  int32_t tet;
  int32_t face;
};

/// Faces grouped by their sorted vertices, bucketed by their smallest vertex (linear, parallel
/// over buckets); pick(first, last) gets each group of equal faces and returns the face to keep
/// or nullptr. The order is by smallest vertex, then by the sorted face (deterministic).
/// Face f (kTetFace) of tetrahedron T, its vertex ids sorted: the key that identifies a face.
std::array<int32_t, 3> sorted_face(const std::array<int32_t, 4>& T, int32_t f) {
  const auto& F = kTetFace[static_cast<size_t>(f)];
  std::array<int32_t, 3> k{T[static_cast<size_t>(F[0])], T[static_cast<size_t>(F[1])], T[static_cast<size_t>(F[2])]};
  std::sort(k.begin(), k.end());
  return k;
}

struct BucketFace {
  std::array<int32_t, 3> sorted;
  FaceRef ref;
};
template <class Pick>
std::vector<FaceRef> select_faces(const TetMesh& m, Pick&& pick) {
  using Face = BucketFace;
  const size_t nv = m.vertices.size();
  std::vector<int64_t> start(nv + 1, 0);
  for (const auto& t : m.tets)
    for (const auto& f : kTetFace)
      ++start[static_cast<size_t>(std::min(
                  {t[static_cast<size_t>(f[0])], t[static_cast<size_t>(f[1])], t[static_cast<size_t>(f[2])]})) +
              1];
  for (size_t v = 0; v < nv; ++v) start[v + 1] += start[v];
  std::vector<Face> faces(static_cast<size_t>(start[nv]));
  {
    // Filled in parallel through atomic bucket cursors: the order inside a bucket depends on the
    // threads, but every bucket is sorted below by (face, tetrahedron), which is unique.
    std::vector<int64_t> fill(start.begin(), start.end() - 1);
    parallel_for(static_cast<long>(m.tets.size()), 1 << 14, [&](long t0, long t1) {
      for (long t = t0; t < t1; ++t)
        for (int32_t f = 0; f < 4; ++f) {
          const auto& T = m.tets[static_cast<size_t>(t)];
          Face F2;
          F2.sorted = sorted_face(T, f);
          F2.ref = {static_cast<int32_t>(t), f};
          const int64_t slot =
              std::atomic_ref<int64_t>(fill[static_cast<size_t>(F2.sorted[0])]).fetch_add(1, std::memory_order_relaxed);
          faces[static_cast<size_t>(slot)] = F2;
        }
    });
  }
  std::vector<int64_t> kept(nv + 1, 0);
  parallel_for(static_cast<long>(nv), 1 << 12, [&](long v0, long v1) {
    for (long v = v0; v < v1; ++v) {
      auto b = faces.begin() + start[static_cast<size_t>(v)], e = faces.begin() + start[static_cast<size_t>(v) + 1];
      // Within a group, by tetrahedron: the fill order, whatever it was, does not matter.
      std::sort(b, e, [](const Face& x, const Face& y) {
        return std::tie(x.sorted, x.ref.tet) < std::tie(y.sorted, y.ref.tet);
      });
      int64_t c = 0;
      for (auto i = b; i != e;) {
        auto j = i + 1;
        while (j != e && j->sorted == i->sorted) ++j;
        c += pick(&*i, &*i + (j - i)) != nullptr;
        i = j;
      }
      kept[static_cast<size_t>(v) + 1] = c;
    }
  });
  for (size_t v = 0; v < nv; ++v) kept[v + 1] += kept[v];
  std::vector<FaceRef> out(static_cast<size_t>(kept[nv]));
  parallel_for(static_cast<long>(nv), 1 << 12, [&](long v0, long v1) {
    for (long v = v0; v < v1; ++v) {
      auto b = faces.begin() + start[static_cast<size_t>(v)], e = faces.begin() + start[static_cast<size_t>(v) + 1];
      int64_t w = kept[static_cast<size_t>(v)];
      for (auto i = b; i != e;) {
        auto j = i + 1;
        while (j != e && j->sorted == i->sorted) ++j;
        if (const Face* f = pick(&*i, &*i + (j - i))) out[static_cast<size_t>(w++)] = f->ref;
        i = j;
      }
    }
  });
  return out;
}

/// The faces of kept tetrahedra that a tetrahedron marked `gone` shares (they become boundary
/// when the gone ones are removed), as faces of the kept ones. Only tetrahedra with three
/// vertices of gone ones can share a face with them.
std::vector<FaceRef> faces_exposed_by(const TetMesh& m, const std::vector<char>& gone) {
  std::vector<char> near(m.vertices.size(), 0);
  std::vector<std::array<int32_t, 3>> dropped;
  for (size_t t = 0; t < m.tets.size(); ++t) {
    if (!gone[t]) continue;
    const auto& T = m.tets[t];
    for (int32_t v : T) near[static_cast<size_t>(v)] = 1;
    for (int32_t f = 0; f < 4; ++f) dropped.push_back(sorted_face(T, f));
  }
  std::sort(dropped.begin(), dropped.end());
  std::vector<FaceRef> out;
  for (size_t t = 0; t < m.tets.size(); ++t) {
    if (gone[t]) continue;
    const auto& T = m.tets[t];
    if (near[static_cast<size_t>(T[0])] + near[static_cast<size_t>(T[1])] + near[static_cast<size_t>(T[2])] +
            near[static_cast<size_t>(T[3])] <
        3)
      continue;
    for (int32_t f = 0; f < 4; ++f)
      if (std::binary_search(dropped.begin(), dropped.end(), sorted_face(T, f)))
        out.push_back({static_cast<int32_t>(t), f});
  }
  return out;
}

/// Faces of exactly one tetrahedron.
std::vector<FaceRef> boundary_refs(const TetMesh& m) {
  return select_faces(m, [](const BucketFace* b, const BucketFace* e) { return e - b == 1 ? b : nullptr; });
}

/// The referenced faces with their tetrahedra's current vertex ids, oriented outward.
std::vector<std::array<int32_t, 3>> faces_of(const TetMesh& m, const std::vector<FaceRef>& refs) {
  std::vector<std::array<int32_t, 3>> out(refs.size());
  parallel_for(static_cast<long>(refs.size()), 1 << 14, [&](long b, long e) {
    for (long i = b; i < e; ++i) {
      const auto& T = m.tets[static_cast<size_t>(refs[static_cast<size_t>(i)].tet)];
      const auto& F = kTetFace[static_cast<size_t>(refs[static_cast<size_t>(i)].face)];
      out[static_cast<size_t>(i)] = {T[static_cast<size_t>(F[0])], T[static_cast<size_t>(F[1])],
                                     T[static_cast<size_t>(F[2])]};
    }
  });
  return out;
}

/// Faces shared by two tetrahedra of different labels, as faces of the lower-labelled one
/// (outward from it).
std::vector<std::array<int32_t, 3>> region_interface(const TetMesh& m) {
  const auto refs = select_faces(m, [&](const BucketFace* b, const BucketFace* e) -> const BucketFace* {
    if (e - b != 2) return nullptr;
    const int16_t l0 = m.tet_labels[static_cast<size_t>(b[0].ref.tet)],
                  l1 = m.tet_labels[static_cast<size_t>(b[1].ref.tet)];
    if (l0 == l1) return nullptr;
    return l0 < l1 ? b : b + 1;
  });
  return faces_of(m, refs);
}

/// Boundary edges shared by more than two boundary faces, where the tetrahedra around the edge
/// form two or more fans sharing no face (the fans stay face-connected elsewhere around both end
/// vertices, so splitting vertices cannot separate them). Returns the tetrahedra of every fan but
/// the largest (ties: the fan holding the smallest tetrahedron stays).
std::vector<int32_t> minor_fans_at_pinched_edges(const TetMesh& m,
                                                 const std::vector<std::array<int32_t, 3>>& boundary) {
  std::vector<std::array<int32_t, 2>> be;
  be.reserve(boundary.size() * 3);
  for (const auto& f : boundary)
    for (int x = 0; x < 3; ++x)
      be.push_back({std::min(f[static_cast<size_t>(x)], f[static_cast<size_t>((x + 1) % 3)]),
                    std::max(f[static_cast<size_t>(x)], f[static_cast<size_t>((x + 1) % 3)])});
  std::sort(be.begin(), be.end());
  std::vector<std::array<int32_t, 2>> bad;
  for (size_t i = 0; i < be.size();) {
    size_t j = i;
    while (j < be.size() && be[j] == be[i]) ++j;
    if (j - i > 2) bad.push_back(be[i]);
    i = j;
  }
  if (bad.empty()) return {};
  // Tetrahedra around each bad edge: scan once, keyed by the edge.
  std::map<std::array<int32_t, 2>, std::vector<int32_t>> around;
  std::vector<char> on_bad(m.vertices.size(), 0);  // cheap test before the map lookup
  for (const auto& e : bad) {
    around[e];
    on_bad[static_cast<size_t>(e[0])] = on_bad[static_cast<size_t>(e[1])] = 1;
  }
  for (size_t t = 0; t < m.tets.size(); ++t)
    for (int a = 0; a < 4; ++a)
      for (int b = a + 1; b < 4; ++b) {
        const int32_t u = m.tets[t][static_cast<size_t>(a)], v = m.tets[t][static_cast<size_t>(b)];
        if (!on_bad[static_cast<size_t>(u)] || !on_bad[static_cast<size_t>(v)]) continue;
        const auto it = around.find({std::min(u, v), std::max(u, v)});
        if (it != around.end()) it->second.push_back(static_cast<int32_t>(t));
      }
  std::vector<int32_t> out;
  for (const auto& [e, tets] : around) {
    const size_t n = tets.size();
    UnionFind uf(n);
    std::vector<std::pair<int32_t, int32_t>> third;  // (vertex off the edge, local tet)
    for (size_t q = 0; q < n; ++q)
      for (int32_t w : m.tets[static_cast<size_t>(tets[q])])
        if (w != e[0] && w != e[1]) third.push_back({w, static_cast<int32_t>(q)});
    std::sort(third.begin(), third.end());
    const auto find = [&](int32_t x) { return uf.find(x); };
    for (size_t q = 0; q + 1 < third.size(); ++q)
      if (third[q].first == third[q + 1].first) uf.unite(third[q].second, third[q + 1].second);
    std::map<int32_t, int32_t> size;
    for (size_t q = 0; q < n; ++q) ++size[find(static_cast<int32_t>(q))];
    if (size.size() < 2) continue;
    int32_t keep = size.begin()->first;
    for (const auto& [r, c] : size)
      if (c > size[keep]) keep = r;
    for (size_t q = 0; q < n; ++q)
      if (find(static_cast<int32_t>(q)) != keep) out.push_back(tets[q]);
  }
  std::sort(out.begin(), out.end());
  out.erase(std::unique(out.begin(), out.end()), out.end());
  return out;
}

}  // namespace

/// Makes the boundary a 2-manifold where the domain pinches, without coincident nodes: at
/// pinched vertices the smaller groups of tetrahedra around the vertex are removed, then at
/// pinched edges the smaller fans (a sub-lattice sliver of the domain where two sheets of the
/// isosurface meet; a few tetrahedra in millions), repeated until no pinch is left. Removing
/// tetrahedra keeps every angle bound. Unused vertices are dropped; tet_labels follow the
/// tetrahedra. An internal Error if pinches remain after kPinchRounds rounds (none seen).
void resolve_pinches(TetMesh& m, std::vector<int32_t>* origin) {
  constexpr int kPinchRounds = 64;
  bool removed = false;
  if (origin) {
    origin->resize(m.tets.size());
    for (size_t t = 0; t < m.tets.size(); ++t) (*origin)[t] = static_cast<int32_t>(t);
  }
  std::vector<FaceRef> refs = boundary_refs(m);
  for (int round = 0;; ++round) {
    m.boundary = faces_of(m, refs);
    std::vector<int32_t> drop = minor_groups_at_pinched_vertices(m, m.boundary);
    if (drop.empty()) drop = minor_fans_at_pinched_edges(m, m.boundary);
    if (drop.empty()) break;
    if (round == kPinchRounds)
      throw Error("the mesh still pinches after " + std::to_string(kPinchRounds) + " rounds of removal");
    removed = true;
    std::vector<char> gone(m.tets.size(), 0);
    for (int32_t t : drop) gone[static_cast<size_t>(t)] = 1;
    std::vector<FaceRef> exposed = faces_exposed_by(m, gone);
    std::vector<int32_t> new_index(m.tets.size(), -1);
    size_t w = 0;
    for (size_t t = 0; t < m.tets.size(); ++t)
      if (!gone[t]) {
        new_index[t] = static_cast<int32_t>(w);
        if (origin) (*origin)[w] = (*origin)[t];
        m.tet_labels[w] = m.tet_labels[t];
        m.tets[w++] = m.tets[t];
      }
    m.tets.resize(w);
    m.tet_labels.resize(w);
    if (origin) origin->resize(w);
    // The boundary without the dropped tetrahedra, updated in place of a pass over all faces:
    // the old boundary's faces of kept tetrahedra and the faces the dropped ones shared with
    // kept ones, in boundary_refs' order (by sorted face; a boundary face has one tetrahedron).
    std::vector<FaceRef> next;
    next.reserve(refs.size() + exposed.size());
    for (const FaceRef& r : refs)
      if (!gone[static_cast<size_t>(r.tet)]) next.push_back({new_index[static_cast<size_t>(r.tet)], r.face});
    for (const FaceRef& r : exposed) next.push_back({new_index[static_cast<size_t>(r.tet)], r.face});
    struct Keyed {
      std::array<int32_t, 3> face;  // sorted vertex ids
      FaceRef ref;
      bool operator<(const Keyed& o) const { return face != o.face ? face < o.face : ref.tet < o.ref.tet; }
    };
    std::vector<Keyed> keyed(next.size());
    parallel_for(static_cast<long>(next.size()), 1 << 14, [&](long b, long e) {
      for (long i = b; i < e; ++i) {
        const FaceRef& r = next[static_cast<size_t>(i)];
        keyed[static_cast<size_t>(i)] = {sorted_face(m.tets[static_cast<size_t>(r.tet)], r.face), r};
      }
    });
    sort_in_parallel(keyed.begin(), keyed.end());  // unique keys: the order does not depend on threads
    for (size_t i = 0; i < keyed.size(); ++i) next[i] = keyed[i].ref;
    refs = std::move(next);
  }
  if (!removed) return;
  std::vector<int32_t> remap(m.vertices.size(), -1);
  std::vector<Vec3> kept;
  for (auto& t : m.tets)
    for (int32_t& v : t) {
      auto& r = remap[static_cast<size_t>(v)];
      if (r < 0) {
        r = static_cast<int32_t>(kept.size());
        kept.push_back(m.vertices[static_cast<size_t>(v)]);
      }
      v = r;
    }
  m.vertices = std::move(kept);
  for (auto& f : m.boundary)
    for (int32_t& v : f) v = remap[static_cast<size_t>(v)];
}

Field grid_field(const Volume& v, double offset) {
  Field F;
  const Grid g = v.grid;
  const Mat3 Minv = inverse(g.index_to_physical());
  const Volume* vp = &v;
  F.f = [g, Minv, vp, offset](const Vec3& p) {
    const Vec3 q = Minv * (p - g.origin);
    double x[3];
    int64_t i0[3];
    for (int a = 0; a < 3; ++a) {
      const double c = std::clamp(q[a], 0.0, static_cast<double>(g.size[static_cast<size_t>(a)] - 1));
      i0[a] = std::min<int64_t>(static_cast<int64_t>(c), g.size[static_cast<size_t>(a)] - 2);
      x[a] = c - static_cast<double>(i0[a]);
    }
    double r = 0;
    for (int c = 0; c < 8; ++c) {
      const int dx = c & 1, dy = (c >> 1) & 1, dz = (c >> 2) & 1;
      const double w = (dx ? x[0] : 1 - x[0]) * (dy ? x[1] : 1 - x[1]) * (dz ? x[2] : 1 - x[2]);
      if (w != 0) r += w * vp->at(i0[0] + dx, i0[1] + dy, i0[2] + dz);
    }
    return r - offset;
  };
  F.bounds = [g, Minv, vp, offset](const Vec3& a, const Vec3& b) -> std::array<double, 2> {
    double qlo[3] = {1e300, 1e300, 1e300}, qhi[3] = {-1e300, -1e300, -1e300};
    for (int c = 0; c < 8; ++c) {
      const Vec3 q = Minv * (Vec3{(c & 1) ? b.x : a.x, (c & 2) ? b.y : a.y, (c & 4) ? b.z : a.z} - g.origin);
      for (int x = 0; x < 3; ++x) {
        qlo[x] = std::min(qlo[x], q[x]);
        qhi[x] = std::max(qhi[x], q[x]);
      }
    }
    int64_t i0[3], i1[3];
    for (int x = 0; x < 3; ++x) {
      const int64_t last = g.size[static_cast<size_t>(x)] - 1;
      i0[x] = std::clamp<int64_t>(static_cast<int64_t>(std::floor(qlo[x])), 0, last);
      i1[x] = std::clamp<int64_t>(static_cast<int64_t>(std::ceil(qhi[x])), 0, last);
    }
    float mn = std::numeric_limits<float>::infinity(), mx = -mn;
    for (int64_t k = i0[2]; k <= i1[2]; ++k)
      for (int64_t j = i0[1]; j <= i1[1]; ++j) {
        const float* row = &vp->at(0, j, k);
        for (int64_t i = i0[0]; i <= i1[0]; ++i) {
          mn = std::min(mn, row[i]);
          mx = std::max(mx, row[i]);
        }
      }
    return {static_cast<double>(mn) - offset, static_cast<double>(mx) - offset};
  };
  F.lipschitz = 0;  // unused: bounds are exact
  F.lo = g.to_physical({0, 0, 0});
  F.hi = F.lo;
  for (int c = 0; c < 8; ++c) {
    const Vec3 p = g.to_physical({static_cast<double>((c & 1) * (g.size[0] - 1)),
                                  static_cast<double>(((c >> 1) & 1) * (g.size[1] - 1)),
                                  static_cast<double>(((c >> 2) & 1) * (g.size[2] - 1))});
    for (int a = 0; a < 3; ++a) {
      F.lo[a] = std::min(F.lo[a], p[a]);
      F.hi[a] = std::max(F.hi[a], p[a]);
    }
  }
  return F;
}

Field interval_field(const Field& g, double a, double b) {
  Field F = g;
  const auto inner = g.f;
  F.f = [inner, a, b](const Vec3& p) {
    const double x = inner(p);
    return std::max(a - x, x - b);
  };
  if (g.bounds) {
    const auto inner_bounds = g.bounds;
    F.bounds = [inner_bounds, a, b](const Vec3& lo, const Vec3& hi) -> std::array<double, 2> {
      const auto r = inner_bounds(lo, hi);  // g in [r0, r1]: each term of the max is bounded alike
      return {std::max(a - r[1], r[0] - b), std::max(a - r[0], r[1] - b)};
    };
  }
  return F;
}

namespace {

/// The levels of a stuffing run: region r is levels[r - 1] <= f <= levels[r] (levels[-1] = -inf).
/// One level meshes {f <= level}; two levels mesh two regions in one conforming mesh, the section
/// at the shared level triangulated by a rule that reads only the section (like lattice faces).
struct Levels {
  std::vector<double> at;
  int regions() const { return static_cast<int>(at.size()); }
  /// Whether the section at level l separates two meshed regions (its triangulation is fixed).
  bool shared(int l) const { return l + 1 < regions(); }
};

/// A polygon on the boundary of a clipped lattice tetrahedron, with the "plane" it lies in
/// (0..3 = lattice face opposite vertex i, 4 + l = the section at level l).
struct Poly {
  std::vector<int64_t> v;
  int plane;
};

/// A clipped lattice tetrahedron: its boundary polygons and the planes each vertex lies on.
struct Clipped {
  std::vector<Poly> polys;
  PlanesOf planes_of;
};

/// The triangles of polygon p fanned from its vertex s0.
std::vector<std::array<int64_t, 3>> fan(const Poly& p, size_t s0) {
  std::vector<std::array<int64_t, 3>> tris;
  const size_t n = p.v.size();
  for (size_t i = 1; i + 1 < n; ++i) tris.push_back({p.v[s0], p.v[(s0 + i) % n], p.v[(s0 + i + 1) % n]});
  return tris;
}

/// The position of x in p's vertices, or p.v.size().
size_t index_of(const Poly& p, int64_t x) {
  for (size_t i = 0; i < p.v.size(); ++i)
    if (p.v[i] == x) return i;
  return p.v.size();
}

/// The smallest angle of triangle xyz.
double min_angle(const Vec3& x, const Vec3& y, const Vec3& z) {
  const auto ang = [](const Vec3& o, const Vec3& u, const Vec3& w) {
    return std::acos(std::clamp(dot(normalized(u - o), normalized(w - o)), -1.0, 1.0));
  };
  return std::min({ang(x, y, z), ang(y, z, x), ang(z, x, y)});
}

/// Isosurface stuffing on one lattice (the paper's steps, in order): the field at the lattice
/// vertices, cut points where it changes sign, warping, the stencils, the warps improved where
/// a tetrahedron came out below the bound, and the compacted mesh.
template <class Lat>
class Stuffing {
 public:
  Stuffing(const Field& f, const StuffParams& params, const Lat& lattice, const Levels& levels)
      : F(f), P(params), L(lattice), LV(levels), NV(lattice.size()), K(levels.regions()) {}

  TetMesh run() {
    sample_field();
    find_cuts();
    warp();
    stencils();
    improve_warps();
    return compact();
  }

 private:
  const Field& F;
  const StuffParams& P;
  const Lat& L;
  const Levels& LV;
  const int64_t NV;
  const int K;                                        // 1 or 2 regions
  std::vector<double> val;                            ///< the field at each lattice vertex (a warped vertex: its level)
  std::vector<Cut> cuts;                              ///< every cut point, by key (edge << 1) | level
  std::vector<int64_t> snap;                          ///< per vertex: the cut it is warped onto, or -1
  std::vector<std::pair<int64_t, int64_t>> on_edges;  ///< (vertex, cut) for every cut on its edges, sorted
  std::vector<Cut> live;                              ///< the cut points that survive warping
  /// Steiner points (rare, see the stencils) get ids steiner_base + (layer << 20) + index.
  int64_t steiner_base = 0;
  std::vector<std::vector<Vec3>> layer_steiner;
  std::vector<std::vector<std::array<int64_t, 4>>> layer_tets;
  std::vector<std::vector<int16_t>> layer_regions;

  static bool crosses(double a, double b, double level) { return (a < level && b > level) || (a > level && b < level); }
  static int64_t cut_u(uint64_t key) { return static_cast<int64_t>(key >> 33); }
  static int64_t cut_w(uint64_t key) { return static_cast<int64_t>((key >> 1) & 0xffffffffu); }
  static int cut_level(uint64_t key) { return static_cast<int>(key & 1); }
  int64_t cut_id(int64_t u, int64_t w, int level) const {
    const uint64_t key = (edge_key(u, w) << 1) | static_cast<uint64_t>(level);
    const auto it = std::lower_bound(live.begin(), live.end(), key, [](const Cut& c, uint64_t k) { return c.key < k; });
    return NV + (it - live.begin());
  }
  Vec3 vertex_pos(int64_t id) const {
    if (id >= steiner_base) {
      const int64_t x = id - steiner_base;
      return layer_steiner[static_cast<size_t>(x >> 20)][static_cast<size_t>(x & ((1 << 20) - 1))];
    }
    if (id >= NV) return live[static_cast<size_t>(id - NV)].p;
    const int64_t s = snap[static_cast<size_t>(id)];
    return s >= 0 ? cuts[static_cast<size_t>(s)].p : L.position(id);
  }

  /// 1. The field at the lattice vertices.
  void sample_field() {
    val.resize(static_cast<size_t>(NV));
    parallel_for(static_cast<long>(NV), 4096, [&](long b, long e) {
      for (long v = b; v < e; ++v) val[static_cast<size_t>(v)] = F.f(L.position(v));
    });
    int64_t inside = 0;
    for (double x : val) {
      if (std::isnan(x)) throw InvalidInput("the field is NaN at a lattice vertex");
      inside += x < LV.at.back();
    }
    if (inside == 0) throw EmptyResult("empty domain: the field is nowhere negative on the lattice");
  }

  // Cut points on edges with a strict sign change (per level): the edges, chunk by chunk
  // (parallel; a lattice may list an edge more than once), sorted and made unique, then one
  // root each. Key: (edge << 1) | level.
  void find_cuts() {
    std::vector<std::vector<uint64_t>> chunk_keys(static_cast<size_t>(L.edge_chunks()));
    parallel_for(static_cast<long>(L.edge_chunks()), 1, [&](long k0, long k1) {
      for (int64_t k = k0; k < k1; ++k)
        L.edges_of_chunk(k, [&](int64_t u, int64_t w) {
          const double fu = val[static_cast<size_t>(u)], fw = val[static_cast<size_t>(w)];
          for (int l = 0; l < K; ++l)
            if (crosses(fu, fw, LV.at[static_cast<size_t>(l)]))
              chunk_keys[static_cast<size_t>(k)].push_back((edge_key(u, w) << 1) | static_cast<uint64_t>(l));
        });
    });
    {
      std::vector<uint64_t> keys;
      for (auto& ck : chunk_keys) {
        keys.insert(keys.end(), ck.begin(), ck.end());
        std::vector<uint64_t>().swap(ck);
      }
      parallel_sort(keys);
      keys.erase(std::unique(keys.begin(), keys.end()), keys.end());
      cuts.resize(keys.size());
      parallel_for(static_cast<long>(keys.size()), 1 << 10, [&](long b, long e) {
        for (long i = b; i < e; ++i) {
          const uint64_t key = keys[static_cast<size_t>(i)];
          const int64_t u = cut_u(key), w = cut_w(key);
          const double level = LV.at[static_cast<size_t>(cut_level(key))];
          cuts[static_cast<size_t>(i)] = {key, find_root(F, level, L.position(u), val[static_cast<size_t>(u)] - level,
                                                         L.position(w), val[static_cast<size_t>(w)] - level)};
        }
      });
    }
  }

  // Warping. A vertex is violated by a cut point on one of its edges closer than alpha times
  // the edge length; it moves onto its closest violating cut point and takes that cut's level,
  // and the cut points on its other edges disappear — so a vertex whose violating cut points
  // have all disappeared is no longer violated and stays. Vertices are warped one at a time,
  // the most violated first (distance / edge length; ties by vertex, then cut), so the outcome
  // is one fixed sequence. (Warping every violated vertex at once can move a vertex onto the cut
  // point of an edge whose far end is warped elsewhere, which breaks the angle bound.)
  // With two regions, the shared level is warped first: a vertex violated by both levels (an
  // interval thinner than the lattice) keeps the shared surface right, as its single-region
  // mesh would, and the outer level takes what is left.
  void warp() {
    snap.assign(static_cast<size_t>(NV), -1);
    {
      struct Candidate {
        int pass;  // 0: a level shared by two meshed regions, 1: an outer level
        double ratio;
        int64_t v;
        int64_t cut;
      };
      std::vector<Candidate> cand;
      std::vector<std::pair<int64_t, int64_t>> incident;  // (vertex, cut) for both ends of every cut
      incident.reserve(2 * cuts.size());
      for (size_t c = 0; c < cuts.size(); ++c) {
        const int64_t u = cut_u(cuts[c].key), w = cut_w(cuts[c].key);
        double len = 0;
        const double alpha = L.edge_is_long(u, w, &len) ? P.alpha_long : P.alpha_short;
        for (int64_t v : {u, w}) {
          incident.push_back({v, static_cast<int64_t>(c)});
          const double d = norm(cuts[c].p - L.position(v));
          if (d < alpha * len)
            cand.push_back({LV.shared(cut_level(cuts[c].key)) ? 0 : 1, d / len, v, static_cast<int64_t>(c)});
        }
      }
      std::sort(cand.begin(), cand.end(), [](const Candidate& x, const Candidate& y) {
        return std::tie(x.pass, x.ratio, x.v, x.cut) < std::tie(y.pass, y.ratio, y.v, y.cut);
      });
      std::sort(incident.begin(), incident.end());
      on_edges = incident;
      std::vector<char> cut_alive(cuts.size(), 1);
      for (const Candidate& k : cand) {
        if (snap[static_cast<size_t>(k.v)] >= 0 || !cut_alive[static_cast<size_t>(k.cut)]) continue;
        snap[static_cast<size_t>(k.v)] = k.cut;
        for (auto it = std::lower_bound(incident.begin(), incident.end(), std::pair<int64_t, int64_t>{k.v, -1});
             it != incident.end() && it->first == k.v; ++it)
          cut_alive[static_cast<size_t>(it->second)] = 0;
      }
    }
    for (int64_t v = 0; v < NV; ++v)
      if (snap[static_cast<size_t>(v)] >= 0)
        val[static_cast<size_t>(v)] =
            LV.at[static_cast<size_t>(cut_level(cuts[static_cast<size_t>(snap[static_cast<size_t>(v)])].key))];
    // Cut points survive only on edges whose endpoints still lie strictly on both sides of the level.
    for (const Cut& c : cuts)
      if (crosses(val[static_cast<size_t>(cut_u(c.key))], val[static_cast<size_t>(cut_w(c.key))],
                  LV.at[static_cast<size_t>(cut_level(c.key))]))
        live.push_back(c);
    // Steiner points' ids follow the lattice's and the cut points'.
    steiner_base = NV + static_cast<int64_t>(live.size());
    layer_steiner.resize(static_cast<size_t>(L.tet_chunks()));
  }

  /// 4. The stencils of every lattice tetrahedron, chunk by chunk.
  void stencils() {
    layer_tets.resize(static_cast<size_t>(L.tet_chunks()));
    layer_regions.resize(static_cast<size_t>(L.tet_chunks()));
    parallel_for(static_cast<long>(L.tet_chunks()), 1, [&](long k0, long k1) {
      for (int64_t k = k0; k < k1; ++k)
        L.tets_of_chunk(k, [&](int64_t a, int64_t b, int64_t c, int64_t d) {
          const int64_t T[4] = {a, b, c, d};
          for (int region = 0; region < K; ++region) stencil(k, T, region);
        });
    });
  }

  /// Lattice tetrahedron T's part in `region` (levels region - 1 .. region), as tetrahedra of chunk k.
  void stencil(int64_t k, const int64_t (&T)[4], int region) {
    auto& out = layer_tets[static_cast<size_t>(k)];
    auto& out_region = layer_regions[static_cast<size_t>(k)];
    const int lo_level = region - 1, hi_level = region;  // lo_level < 0: unbounded below
    const double lo = lo_level >= 0 ? LV.at[static_cast<size_t>(lo_level)] : -std::numeric_limits<double>::infinity();
    const double hi = LV.at[static_cast<size_t>(hi_level)];
    // Per vertex: -1 inside (strictly), 0 on a bounding level, 1 outside.
    int sg[4], nin = 0, nout = 0;
    for (int i = 0; i < 4; ++i) {
      const double x = val[static_cast<size_t>(T[i])];
      sg[i] = (x > lo && x < hi) ? -1 : ((x == lo || x == hi) ? 0 : 1);
      nin += sg[i] < 0;
      nout += sg[i] > 0;
    }
    // No vertex strictly inside: nothing to mesh here (an all-zero tetrahedron lies on the
    // surface and would be a sliver).
    if (nin == 0) return;
    const auto emit = [&](int64_t p, int64_t q, int64_t r, int64_t s) {
      const Vec3 A = vertex_pos(p), B = vertex_pos(q), C = vertex_pos(r), D = vertex_pos(s);
      const double vol = dot(B - A, cross(C - A, D - A));
      if (vol > 0)
        out.push_back({p, q, r, s});
      else if (vol < 0)
        out.push_back({p, r, q, s});
      else
        return;  // vol == 0 only for degenerate input (cannot happen for a valid stencil)
      out_region.push_back(static_cast<int16_t>(region));
    };
    if (nout == 0) {
      emit(T[0], T[1], T[2], T[3]);
      return;
    }
    const Clipped clipped = clip(T, sg, lo_level, hi_level, hi);
    const std::vector<Poly>& polys = clipped.polys;
    std::vector<size_t> fixed_start(polys.size(), 0);
    for (size_t i = 0; i < polys.size(); ++i)
      if (is_fixed(polys[i])) fixed_start[i] = index_of(polys[i], fixed_fan_vertex(polys[i]));
    std::vector<std::array<int64_t, 3>> best_tris;
    const int64_t best_apex = best_cone(clipped, fixed_start, best_tris);
    if (best_apex >= 0) {
      for (const auto& t : best_tris) emit(best_apex, t[0], t[1], t[2]);
      return;
    }
    // No vertex sees every face (a prism whose three quadrilateral diagonals turn the same
    // way): cone from a Steiner point at the polyhedron's vertex centroid.
    Vec3 cen{};
    for (const auto& entry : clipped.planes_of) cen += vertex_pos(entry.id);
    cen = cen / static_cast<double>(clipped.planes_of.size());
    auto& st = layer_steiner[static_cast<size_t>(k)];
    const int64_t sid = steiner_base + (k << 20) + static_cast<int64_t>(st.size());
    st.push_back(cen);
    for (size_t pi = 0; pi < polys.size(); ++pi)
      for (const auto& t : fan(polys[pi], fixed_start[pi])) emit(sid, t[0], t[1], t[2]);
  }

  /// The clipped polyhedron of T between levels lo_level and hi_level: boundary polygons (the
  /// lattice faces, clipped, and the sections at the levels, ordered around their centroids).
  Clipped clip(const int64_t (&T)[4], const int (&sg)[4], int lo_level, int hi_level, double hi) const {
    Clipped out;
    std::vector<Poly>& polys = out.polys;
    PlanesOf& planes_of = out.planes_of;
    const int bounding[2] = {lo_level, hi_level};
    const auto level_of_zero = [&](int i) { return val[static_cast<size_t>(T[i])] == hi ? hi_level : lo_level; };
    for (int i = 0; i < 4; ++i) {
      if (sg[i] <= 0) {
        for (int f = 0; f < 4; ++f)
          if (f != i) planes_of.add(T[i], f);
        if (sg[i] == 0) planes_of.add(T[i], 4 + level_of_zero(i));
      }
    }
    std::vector<int64_t> section[2];  // per bounding level (index 0: lo, 1: hi)
    for (int i = 0; i < 4; ++i)
      for (int j = i + 1; j < 4; ++j)
        for (int s = 0; s < 2; ++s) {
          const int l = bounding[s];
          if (l < 0 ||
              !crosses(val[static_cast<size_t>(T[i])], val[static_cast<size_t>(T[j])], LV.at[static_cast<size_t>(l)]))
            continue;
          const int64_t cp = cut_id(T[i], T[j], l);
          section[s].push_back(cp);
          for (int f = 0; f < 4; ++f)
            if (f != i && f != j) planes_of.add(cp, f);
          planes_of.add(cp, 4 + l);
        }
    for (int i = 0; i < 4; ++i)
      if (sg[i] == 0) section[level_of_zero(i) == hi_level ? 1 : 0].push_back(T[i]);
    // Lattice faces, clipped: each vertex in the region, then the cut points of the edge to
    // the next vertex in their order along it.
    for (int f = 0; f < 4; ++f) {
      const int idx[3] = {(f + 1) % 4, (f + 2) % 4, (f + 3) % 4};
      Poly p;
      p.plane = f;
      for (int s = 0; s < 3; ++s) {
        const int x = idx[s], y = idx[(s + 1) % 3];
        if (sg[x] <= 0) p.v.push_back(T[x]);
        const double vx = val[static_cast<size_t>(T[x])], vy = val[static_cast<size_t>(T[y])];
        const int order[2] = {vx < vy ? 0 : 1, vx < vy ? 1 : 0};  // lo first when rising
        for (int o : order) {
          const int l = bounding[o];
          if (l >= 0 && crosses(vx, vy, LV.at[static_cast<size_t>(l)])) p.v.push_back(cut_id(T[x], T[y], l));
        }
      }
      if (p.v.size() >= 3) polys.push_back(p);
    }
    // The sections, ordered around their centroids.
    for (int s = 0; s < 2; ++s) {
      auto& sec = section[s];
      if (sec.size() < 3) continue;
      Vec3 cen{};
      for (int64_t x : sec) cen += vertex_pos(x);
      cen = cen / static_cast<double>(sec.size());
      Vec3 in{};
      int ni = 0;
      for (int i = 0; i < 4; ++i)
        if (sg[i] < 0) {
          in += vertex_pos(T[i]);
          ++ni;
        }
      const Vec3 nrm = normalized(cen - in / ni);
      const Vec3 e1 = normalized(vertex_pos(sec[0]) - cen), e2 = cross(nrm, e1);
      std::sort(sec.begin(), sec.end(), [&](int64_t x, int64_t y) {
        const Vec3 px = vertex_pos(x) - cen, py = vertex_pos(y) - cen;
        return std::atan2(dot(px, e2), dot(px, e1)) < std::atan2(dot(py, e2), dot(py, e1));
      });
      polys.push_back({sec, 4 + bounding[s]});
    }
    return out;
  }

  /// Polygons whose triangulation is fixed by a rule that reads only the polygon, so both sides
  /// agree: lattice faces, and sections shared by two meshed regions.
  bool is_fixed(const Poly& p) const { return p.v.size() >= 4 && (p.plane < 4 || LV.shared(p.plane - 4)); }

  /// A quadrilateral is split by the diagonal whose two triangles have the larger smallest angle
  /// (ties: the diagonal through the smaller vertex id); a larger polygon is fanned from the
  /// vertex whose fan has the largest smallest angle (ties: smaller vertex id).
  int64_t fixed_fan_vertex(const Poly& p) const {
    if (p.v.size() == 4) {
      const Vec3 q[4] = {vertex_pos(p.v[0]), vertex_pos(p.v[1]), vertex_pos(p.v[2]), vertex_pos(p.v[3])};
      const double through02 = std::min(min_angle(q[0], q[1], q[2]), min_angle(q[0], q[2], q[3]));
      const double through13 = std::min(min_angle(q[1], q[2], q[3]), min_angle(q[1], q[3], q[0]));
      if (std::abs(through02 - through13) > 1e-12) return through02 > through13 ? p.v[0] : p.v[1];
      return std::min(p.v[0], p.v[2]) < std::min(p.v[1], p.v[3]) ? p.v[0] : p.v[1];
    }
    const size_t n = p.v.size();
    int64_t best = -1;
    double best_angle = -1;
    for (size_t s0 = 0; s0 < n; ++s0) {
      double worst = 10;
      for (size_t i = 1; i + 1 < n; ++i)
        worst = std::min(
            worst, min_angle(vertex_pos(p.v[s0]), vertex_pos(p.v[(s0 + i) % n]), vertex_pos(p.v[(s0 + i + 1) % n])));
      if (worst > best_angle + 1e-12 || (std::abs(worst - best_angle) <= 1e-12 && p.v[s0] < best)) {
        if (worst > best_angle + 1e-12) best_angle = worst;
        best = p.v[s0];
      }
    }
    return best;
  }

  /// Triangulate polygons; the apex must not lie in the plane of a triangle it is not in. Fixed
  /// polygons follow their rule; a free section (interior to this tetrahedron, or bounding the
  /// meshed part) may take any diagonal: among all valid apexes and free section fans, the
  /// decomposition with the largest smallest dihedral angle. Returns its apex (-1: none).
  int64_t best_cone(const Clipped& clipped, const std::vector<size_t>& fixed_start,
                    std::vector<std::array<int64_t, 3>>& best_tris) const {
    const std::vector<Poly>& polys = clipped.polys;
    int64_t best_apex = -1;
    double best_angle = -1;
    for (const auto& entry : clipped.planes_of) {
      const int64_t apex = entry.id;
      const int* apl_begin = entry.planes;
      const int* apl_end = entry.planes + entry.n;
      // Free section fans to try: through the apex if it lies on the section, else from each vertex.
      size_t options = 1;
      for (const auto& p : polys)
        if (p.plane >= 4 && !is_fixed(p) && index_of(p, apex) == p.v.size()) options = p.v.size();
      for (size_t opt = 0; opt < options; ++opt) {
        bool ok = true;
        std::vector<std::array<int64_t, 3>> tris;
        for (size_t pi = 0; pi < polys.size() && ok; ++pi) {
          const Poly& p = polys[pi];
          size_t s0 = 0;
          const size_t ia = index_of(p, apex);
          if (is_fixed(p))
            s0 = fixed_start[pi];
          else if (ia < p.v.size())
            s0 = ia;
          else if (p.plane >= 4)
            s0 = opt;
          for (const auto& t : fan(p, s0)) {
            if (t[0] == apex || t[1] == apex || t[2] == apex) continue;
            if (std::find(apl_begin, apl_end, p.plane) != apl_end) {
              ok = false;  // the apex lies in this polygon's plane but off this triangle
              break;
            }
            tris.push_back(t);
          }
        }
        if (!ok) continue;
        // The smallest dihedral angle, 180° - acos(min n_k . n_l), compared through the
        // smallest normal dot product (monotone; no acos per candidate).
        double worst = 2;
        for (const auto& t : tris)
          worst =
              std::min(worst, min_normal_dot(vertex_pos(apex), vertex_pos(t[0]), vertex_pos(t[1]), vertex_pos(t[2])));
        if (worst > best_angle) {
          best_angle = worst;
          best_tris = tris;
          best_apex = apex;
        }
      }
    }
    return best_apex;
  }

  // Where a warped lattice tetrahedron still came out below the bound (a rare chain of
  // warps: DESIGN.md), move its warped vertices among the other cut points on their edges
  // (same level): the vertex stays a zero on the isosurface, so every stencil stays as it
  // is, and only the geometry of its tetrahedra changes. A move is kept when it raises the smallest
  // dihedral angle of the vertex's tetrahedra and inverts none. Vertices in id order.
  void improve_warps() {
    {
      // Smallest dihedral angle below 10.7° <=> smallest outward normal dot below -cos(10.7°).
      const double trigger = -std::cos(10.7 * M_PI / 180.0);
      const auto worst_dot = [&](const std::array<int64_t, 4>& t) {
        return min_normal_dot(vertex_pos(t[0]), vertex_pos(t[1]), vertex_pos(t[2]), vertex_pos(t[3]));
      };
      const auto warped = [&](int64_t id) { return id < NV && snap[static_cast<size_t>(id)] >= 0; };
      std::vector<std::vector<int64_t>> chunk_bad(layer_tets.size());
      parallel_for(static_cast<long>(layer_tets.size()), 1, [&](long k0, long k1) {
        for (long k = k0; k < k1; ++k)
          for (const auto& t : layer_tets[static_cast<size_t>(k)])
            if (std::any_of(t.begin(), t.end(), warped) && worst_dot(t) < trigger)
              for (int64_t id : t)
                if (warped(id)) chunk_bad[static_cast<size_t>(k)].push_back(id);
      });
      std::vector<int64_t> movable;
      for (const auto& cb : chunk_bad) movable.insert(movable.end(), cb.begin(), cb.end());
      std::sort(movable.begin(), movable.end());
      movable.erase(std::unique(movable.begin(), movable.end()), movable.end());
      if (!movable.empty()) {
        // The tetrahedra of each movable vertex (chunk, index), in chunk order.
        std::vector<std::vector<std::pair<int64_t, std::pair<int64_t, size_t>>>> chunk_inc(layer_tets.size());
        parallel_for(static_cast<long>(layer_tets.size()), 1, [&](long k0, long k1) {
          for (long k = k0; k < k1; ++k) {
            const auto& lt = layer_tets[static_cast<size_t>(k)];
            for (size_t j = 0; j < lt.size(); ++j)
              for (int64_t id : lt[j])
                if (id < NV && std::binary_search(movable.begin(), movable.end(), id))
                  chunk_inc[static_cast<size_t>(k)].push_back({id, {k, j}});
          }
        });
        std::vector<std::pair<int64_t, std::pair<int64_t, size_t>>> inc;
        for (const auto& ci : chunk_inc) inc.insert(inc.end(), ci.begin(), ci.end());
        std::stable_sort(inc.begin(), inc.end(), [](const auto& x, const auto& y) { return x.first < y.first; });
        const auto worst_around = [&](size_t b, size_t e, bool& inverted) {
          double w = 2;
          inverted = false;
          for (size_t i = b; i < e; ++i) {
            const auto& t = layer_tets[static_cast<size_t>(inc[i].second.first)][inc[i].second.second];
            const Vec3 A = vertex_pos(t[0]), B = vertex_pos(t[1]), C = vertex_pos(t[2]), D = vertex_pos(t[3]);
            if (!(dot(B - A, cross(C - A, D - A)) > 0)) inverted = true;
            w = std::min(w, worst_dot(t));
          }
          return w;
        };
        for (size_t b = 0; b < inc.size();) {
          size_t e = b;
          while (e < inc.size() && inc[e].first == inc[b].first) ++e;
          const int64_t v = inc[b].first;
          const int64_t current = snap[static_cast<size_t>(v)];
          const int level = cut_level(cuts[static_cast<size_t>(current)].key);
          bool inv = false;
          double best = worst_around(b, e, inv);
          int64_t best_cut = current;
          for (auto it = std::lower_bound(on_edges.begin(), on_edges.end(), std::pair<int64_t, int64_t>{v, -1});
               it != on_edges.end() && it->first == v; ++it) {
            if (it->second == current || cut_level(cuts[static_cast<size_t>(it->second)].key) != level) continue;
            snap[static_cast<size_t>(v)] = it->second;
            const double w = worst_around(b, e, inv);
            if (!inv && w > best) {
              best = w;
              best_cut = it->second;
            }
          }
          snap[static_cast<size_t>(v)] = best_cut;
          b = e;
        }
      }
    }
  }

  // Compact: used vertices only, lattice and cut points in id order, then Steiner points in
  // chunk order (parallel marking and mapping; the numbering does not depend on threads).
  TetMesh compact() {
    TetMesh m;
    for (const auto& lr : layer_regions) m.tet_labels.insert(m.tet_labels.end(), lr.begin(), lr.end());
    std::vector<int64_t> offset(layer_tets.size() + 1, 0);
    for (size_t k = 0; k < layer_tets.size(); ++k)
      offset[k + 1] = offset[k] + static_cast<int64_t>(layer_tets[k].size());
    std::vector<int32_t> remap(static_cast<size_t>(steiner_base), 0);
    parallel_for(static_cast<long>(layer_tets.size()), 1, [&](long k0, long k1) {
      for (long k = k0; k < k1; ++k)
        for (const auto& t : layer_tets[static_cast<size_t>(k)])
          for (int64_t id : t)
            if (id < steiner_base)
              std::atomic_ref<int32_t>(remap[static_cast<size_t>(id)]).store(1, std::memory_order_relaxed);
    });
    int64_t used = 0;
    for (auto& r : remap) r = r ? static_cast<int32_t>(used++) : -1;
    std::vector<int64_t> steiner_first(layer_steiner.size() + 1, used);
    for (size_t k = 0; k < layer_steiner.size(); ++k)
      steiner_first[k + 1] = steiner_first[k] + static_cast<int64_t>(layer_steiner[k].size());
    if (steiner_first.back() > std::numeric_limits<int32_t>::max())
      throw ResourceError("too many mesh vertices for 32-bit indices");
    m.vertices.resize(static_cast<size_t>(steiner_first.back()));
    parallel_for(static_cast<long>(steiner_base), 1 << 14, [&](long b0, long b1) {
      for (long id = b0; id < b1; ++id)
        if (remap[static_cast<size_t>(id)] >= 0)
          m.vertices[static_cast<size_t>(remap[static_cast<size_t>(id)])] = vertex_pos(id);
    });
    for (size_t k = 0; k < layer_steiner.size(); ++k)
      for (size_t i = 0; i < layer_steiner[k].size(); ++i)
        m.vertices[static_cast<size_t>(steiner_first[k]) + i] = layer_steiner[k][i];
    m.tets.resize(static_cast<size_t>(offset.back()));
    parallel_for(static_cast<long>(layer_tets.size()), 1, [&](long k0, long k1) {
      for (long k = k0; k < k1; ++k) {
        const auto& lt = layer_tets[static_cast<size_t>(k)];
        for (size_t j = 0; j < lt.size(); ++j)
          for (int i = 0; i < 4; ++i) {
            const int64_t id = lt[j][static_cast<size_t>(i)];
            int32_t r;
            if (id < steiner_base) {
              r = remap[static_cast<size_t>(id)];
            } else {
              const int64_t x = id - steiner_base;
              r = static_cast<int32_t>(steiner_first[static_cast<size_t>(x >> 20)] + (x & ((1 << 20) - 1)));
            }
            m.tets[static_cast<size_t>(offset[static_cast<size_t>(k)]) + j][static_cast<size_t>(i)] = r;
          }
      }
    });
    std::vector<std::vector<std::array<int64_t, 4>>>().swap(layer_tets);
    if (m.tets.empty()) throw EmptyResult("empty domain: isosurface stuffing produced no tetrahedra");
    resolve_pinches(m);  // also computes m.boundary
    m.boundary_tags.assign(m.boundary.size(), 0);
    return m;
  }
};

template <class Lat>
TetMesh stuff_on(const Field& F, const StuffParams& P, const Lat& L, const Levels& LV) {
  return Stuffing<Lat>(F, P, L, LV).run();
}

}  // namespace

namespace {
TetMesh stuff_levels(const Field& F, const Levels& LV, const StuffParams& P);
}  // namespace

TetMesh stuff(const Field& F, const StuffParams& P) {
  return stuff_levels(F, Levels{{0.0}}, P);  // one region: every label is 0
}

TetMesh stuff_regions(const Field& g, double a, double b, const StuffParams& P) {
  if (!(a < b)) throw InvalidParameter("stuff_regions needs a < b");
  TetMesh m = stuff_levels(g, Levels{{a, b}}, P);
  m.interface = region_interface(m);
  return m;
}

namespace {

TetMesh stuff_levels(const Field& F, const Levels& LV, const StuffParams& P) {
  check_params(P);
  stuffing::UniformLattice L;
  L.h = P.spacing_mm;
  L.lo = F.lo - Vec3{L.h, L.h, L.h};
  for (int a = 0; a < 3; ++a) L.n[a] = static_cast<int64_t>(std::ceil((F.hi[a] - F.lo[a]) / L.h)) + 2;
  if (P.graded) {
    // Refine near every level: the zero set of max(a - f, f - b) is {f = a} and {f = b}.
    const Field near = LV.regions() == 1 ? F : interval_field(F, LV.at[0], LV.at[1]);
    return stuff_on(F, P, stuffing::build_graded_lattice(near, L.lo, L.h, L.n, P.grading_levels, P.max_bytes), LV);
  }
  const double bytes = static_cast<double>(L.size()) * 16.0;  // values + bookkeeping, before cut points
  if (bytes > P.max_bytes || L.size() > std::numeric_limits<int32_t>::max() / 2)
    throw ResourceError("lattice spacing " + std::to_string(P.spacing_mm) +
                        " mm is too fine for memory: " + std::to_string(L.size()) + " lattice vertices (~" +
                        std::to_string(static_cast<int64_t>(bytes / 1e6)) + " MB)");
  return stuff_on(F, P, L, LV);
}

}  // namespace

std::array<double, 6> dihedral_angles(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& d) {
  // The dihedral angle at edge (i, j) is pi - angle(n_k, n_l), k and l the other two vertices.
  const std::array<Vec3, 4> n = outward_face_normals(a, b, c, d);
  std::array<double, 6> out{};
  int e = 0;
  for (int i = 0; i < 4; ++i)
    for (int j = i + 1; j < 4; ++j) {
      // Edge (i, j) is shared by the faces opposite the other two vertices k, l.
      int k = -1, l = -1;
      for (int x = 0; x < 4; ++x)
        if (x != i && x != j) (k < 0 ? k : l) = x;
      out[static_cast<size_t>(e++)] = 180.0 - std::acos(std::clamp(dot(n[k], n[l]), -1.0, 1.0)) * 180.0 / M_PI;
    }
  return out;
}

TetQuality tet_quality(const TetMesh& m) {
  // Fixed blocks reduced in block order: the same figures whatever the thread count.
  constexpr size_t kBlock = size_t{1} << 16;
  const size_t blocks = (m.tets.size() + kBlock - 1) / kBlock;
  std::vector<TetQuality> part(blocks);
  parallel_for(static_cast<long>(blocks), 1, [&](long b0, long b1) {
    for (long bi = b0; bi < b1; ++bi) {
      TetQuality& q = part[static_cast<size_t>(bi)];
      const size_t end = std::min(m.tets.size(), (static_cast<size_t>(bi) + 1) * kBlock);
      for (size_t ti = static_cast<size_t>(bi) * kBlock; ti < end; ++ti) {
        const auto& t = m.tets[ti];
        const Vec3 &a = m.vertices[static_cast<size_t>(t[0])], &b = m.vertices[static_cast<size_t>(t[1])],
                   &c = m.vertices[static_cast<size_t>(t[2])], &d = m.vertices[static_cast<size_t>(t[3])];
        const double vol = dot(b - a, cross(c - a, d - a)) / 6.0;
        if (vol < 0) ++q.inverted;
        if (std::abs(vol) < 1e-12) ++q.degenerate;
        q.volume_mm3 += vol;
        for (double x : dihedral_angles(a, b, c, d)) {
          q.min_dihedral_deg = std::min(q.min_dihedral_deg, x);
          q.max_dihedral_deg = std::max(q.max_dihedral_deg, x);
          ++q.dihedral_histogram[static_cast<size_t>(std::clamp(static_cast<int>(x / 10.0), 0, 17))];
        }
        // Radius ratio: 3 r_in / R_circ.
        const double A = 0.5 * (norm(cross(b - a, c - a)) + norm(cross(b - a, d - a)) + norm(cross(c - a, d - a)) +
                                norm(cross(c - b, d - b)));
        const double rin = 3.0 * std::abs(vol) / A;
        const Vec3 u = b - a, v = c - a, w = d - a;
        const Vec3 cc =
            (norm2(u) * cross(v, w) + norm2(v) * cross(w, u) + norm2(w) * cross(u, v)) / (2.0 * dot(u, cross(v, w)));
        q.min_radius_ratio = std::min(q.min_radius_ratio, 3.0 * rin / norm(cc));
      }
    }
  });
  TetQuality q;
  for (const TetQuality& p : part) {
    q.min_dihedral_deg = std::min(q.min_dihedral_deg, p.min_dihedral_deg);
    q.max_dihedral_deg = std::max(q.max_dihedral_deg, p.max_dihedral_deg);
    q.min_radius_ratio = std::min(q.min_radius_ratio, p.min_radius_ratio);
    q.inverted += p.inverted;
    q.degenerate += p.degenerate;
    q.volume_mm3 += p.volume_mm3;
    for (size_t i = 0; i < q.dihedral_histogram.size(); ++i) q.dihedral_histogram[i] += p.dihedral_histogram[i];
  }
  return q;
}

std::vector<std::array<int32_t, 3>> boundary_faces(const TetMesh& m, std::vector<int32_t>* tet_of_face) {
  const std::vector<FaceRef> refs = boundary_refs(m);
  if (tet_of_face) {
    tet_of_face->resize(refs.size());
    for (size_t i = 0; i < refs.size(); ++i) (*tet_of_face)[i] = refs[i].tet;
  }
  return faces_of(m, refs);
}

SurfaceMesh boundary_surface(const TetMesh& m) {
  SurfaceMesh s;
  std::vector<int32_t> remap(m.vertices.size(), -1);
  for (size_t i = 0; i < m.boundary.size(); ++i) {
    std::array<int32_t, 3> t{};
    for (int k = 0; k < 3; ++k) {
      auto& r = remap[static_cast<size_t>(m.boundary[i][static_cast<size_t>(k)])];
      if (r < 0) {
        r = static_cast<int32_t>(s.vertices.size());
        s.vertices.push_back(m.vertices[static_cast<size_t>(m.boundary[i][static_cast<size_t>(k)])]);
      }
      t[static_cast<size_t>(k)] = r;
    }
    s.triangles.push_back(t);
    s.labels.push_back(m.boundary_tags.empty() ? 0 : m.boundary_tags[i]);
  }
  s.normals = vertex_normals(s);
  return s;
}

}  // namespace heartmesh
