// The graded BCC lattice (see lattice.h): a strongly balanced octree refined to level 0 within
// 2 h of the isosurface, and its tetrahedra.
#include <algorithm>
#include <atomic>
#include <limits>
#include <string>

#include "heartmesh/error.h"
#include "heartmesh/parallel.h"
#include "lattice.h"

namespace heartmesh::stuffing {
namespace {

/// Split flags of every octree level: split[L] marks the blocks of level L (edge 2^L h) that are
/// divided into eight blocks of level L - 1. A block exists when it is a root (level D) or its
/// parent is split; a leaf is an existing block that is not split (level 0 is never split).
class Octree {
 public:
  Octree(const int64_t n[3], int levels) : D_(levels) {
    for (int a = 0; a < 3; ++a) roots_[a] = (n[a] + (int64_t{1} << D_) - 1) >> D_;
    split_.resize(static_cast<size_t>(D_) + 1);
  }
  int levels() const { return D_; }
  int64_t dim(int L, int a) const { return roots_[a] << (D_ - L); }
  int64_t blocks(int L) const { return dim(L, 0) * dim(L, 1) * dim(L, 2); }
  double flag_bytes() const {
    double s = 0;
    for (int L = 1; L <= D_; ++L) s += static_cast<double>(blocks(L));
    return s;
  }
  void allocate() {
    for (int L = 1; L <= D_; ++L) split_[static_cast<size_t>(L)].assign(static_cast<size_t>(blocks(L)), 0);
  }
  bool in_range(int L, const int64_t b[3]) const {
    for (int a = 0; a < 3; ++a)
      if (b[a] < 0 || b[a] >= dim(L, a)) return false;
    return true;
  }
  int64_t index(int L, const int64_t b[3]) const { return b[0] + dim(L, 0) * (b[1] + dim(L, 1) * b[2]); }
  void coords(int L, int64_t i, int64_t b[3]) const {
    b[0] = i % dim(L, 0);
    b[1] = (i / dim(L, 0)) % dim(L, 1);
    b[2] = i / (dim(L, 0) * dim(L, 1));
  }
  bool split(int L, const int64_t b[3]) const {
    return L >= 1 && split_[static_cast<size_t>(L)][static_cast<size_t>(index(L, b))];
  }
  void set_split(int L, const int64_t b[3]) { split_[static_cast<size_t>(L)][static_cast<size_t>(index(L, b))] = 1; }
  bool exists(int L, const int64_t b[3]) const {
    if (!in_range(L, b)) return false;
    if (L == D_) return true;
    const int64_t p[3] = {b[0] >> 1, b[1] >> 1, b[2] >> 1};
    return split(L + 1, p);
  }
  /// Splits block b of level L and every ancestor, so that b's children exist.
  void split_with_ancestors(int L, const int64_t b[3]) {
    for (int M = L; M <= D_; ++M) {
      const int s = M - L;
      const int64_t p[3] = {b[0] >> s, b[1] >> s, b[2] >> s};
      set_split(M, p);
    }
  }

 private:
  int D_;
  int64_t roots_[3];
  std::vector<std::vector<uint8_t>> split_;
};

/// Whether the leaf of level L at block b (box grown by 2 h) may contain the isosurface.
bool near_surface(const Field& F, const Vec3& lo, double h, int L, const int64_t b[3]) {
  const double s = h * static_cast<double>(int64_t{1} << L), m = 2 * h;
  const Vec3 a = lo + Vec3{b[0] * s - m, b[1] * s - m, b[2] * s - m};
  const Vec3 c = lo + Vec3{(b[0] + 1) * s + m, (b[1] + 1) * s + m, (b[2] + 1) * s + m};
  std::array<double, 2> r;
  if (F.bounds) {
    r = F.bounds(a, c);
  } else {
    const double f = F.f((a + c) * 0.5), reach = F.lipschitz * 0.5 * norm(c - a);
    r = {f - reach, f + reach};
  }
  return !(r[0] > 0) && !(r[1] < 0);  // NaN refines too (reported at the vertices later)
}

constexpr int kKeyBits = 21;
uint64_t key_of(int64_t x, int64_t y, int64_t z) {
  return static_cast<uint64_t>(x) | (static_cast<uint64_t>(y) << kKeyBits) |
         (static_cast<uint64_t>(z) << (2 * kKeyBits));
}

/// Calls emit(k0, k1, k2, k3) with the vertex keys of every tetrahedron of the leaf (L, b).
template <class Emit>
void leaf_tets(const Octree& T, int L, const int64_t b[3], Emit&& emit) {
  const int64_t S = int64_t{2} << L;  // leaf edge in half units
  const int64_t lo[3] = {b[0] * S, b[1] * S, b[2] * S};
  const int64_t c[3] = {lo[0] + S / 2, lo[1] + S / 2, lo[2] + S / 2};
  const uint64_t kc = key_of(c[0], c[1], c[2]);
  for (int a = 0; a < 3; ++a) {
    const int u = (a + 1) % 3, w = (a + 2) % 3;
    for (int sg = -1; sg <= 1; sg += 2) {
      int64_t nb[3] = {b[0], b[1], b[2]};
      nb[a] += sg;
      if (!T.in_range(L, nb)) continue;
      const int64_t plane = sg > 0 ? lo[a] + S : lo[a];
      // A point on the face: (du, dw) in half units from the face's low corner.
      const auto face_key = [&](int64_t du, int64_t dw) {
        int64_t p[3];
        p[a] = plane;
        p[u] = lo[u] + du;
        p[w] = lo[w] + dw;
        return key_of(p[0], p[1], p[2]);
      };
      const int64_t sq[4][2] = {{0, 0}, {S, 0}, {S, S}, {0, S}};
      if (T.exists(L, nb) && !T.split(L, nb)) {
        if (sg < 0) continue;  // the octahedron is emitted once, from the lower leaf
        int64_t c2[3] = {c[0], c[1], c[2]};
        c2[a] += S;
        const uint64_t kc2 = key_of(c2[0], c2[1], c2[2]);
        for (int s = 0; s < 4; ++s) {
          const int64_t *p = sq[s], *q = sq[(s + 1) % 4];
          // The edge p-q runs along u (s even) or w (s odd) at the low or high side of the
          // other axis; the two other leaves around it lie beyond that side.
          const int r = (s % 2 == 0) ? w : u;
          const int64_t side = (s % 2 == 0) ? p[1] : p[0];  // 0 or S along r
          bool bisect = false;
          for (int64_t da : {int64_t{0}, int64_t{1}}) {
            if (L == 0) break;  // level-0 edges are never split
            int64_t o[3] = {b[0], b[1], b[2]};
            o[a] += da;
            o[r] += side == 0 ? -1 : 1;
            if (T.exists(L, o) && T.split(L, o)) bisect = true;
          }
          const uint64_t kp = face_key(p[0], p[1]), kq = face_key(q[0], q[1]);
          if (bisect) {
            const uint64_t km = face_key((p[0] + q[0]) / 2, (p[1] + q[1]) / 2);
            emit(kc, kc2, kp, km);
            emit(kc, kc2, km, kq);
          } else {
            emit(kc, kc2, kp, kq);
          }
        }
      } else if (T.exists(L, nb)) {
        // Finer neighbour: pyramid over the face, fanned around the face centre.
        const uint64_t kf = face_key(S / 2, S / 2);
        for (int s = 0; s < 4; ++s) {
          const int64_t *p = sq[s], *q = sq[(s + 1) % 4];
          const uint64_t kp = face_key(p[0], p[1]), kq = face_key(q[0], q[1]);
          const uint64_t km = face_key((p[0] + q[0]) / 2, (p[1] + q[1]) / 2);
          emit(kc, kf, kp, km);
          emit(kc, kf, km, kq);
        }
      } else {
        // Coarser neighbour: this face is a quarter of its face. The corner shared with the
        // larger face (K) and the larger face's centre (Fc) are opposite corners here.
        const int64_t ku = (b[u] % 2 == 0) ? 0 : S, kw = (b[w] % 2 == 0) ? 0 : S;
        const uint64_t kK = face_key(ku, kw), kF = face_key(S - ku, S - kw);
        emit(kc, kK, kF, face_key(ku, S - kw));
        emit(kc, kK, kF, face_key(S - ku, kw));
      }
    }
  }
}

/// Visits the leaves below block (L, b) depth first, children in z-y-x order.
template <class Fn>
void visit_leaves(const Octree& T, int L, const int64_t b[3], Fn&& fn) {
  if (!T.split(L, b)) {
    fn(L, b);
    return;
  }
  for (int ch = 0; ch < 8; ++ch) {
    const int64_t c[3] = {2 * b[0] + (ch & 1), 2 * b[1] + ((ch >> 1) & 1), 2 * b[2] + ((ch >> 2) & 1)};
    visit_leaves(T, L - 1, c, fn);
  }
}

}  // namespace

/// The octree and the vertex numbering of a graded lattice: half-unit coordinates map to a slot
/// (level-0 corner grid, then level-0 centres) and slots to vertex ids.
struct GradedOctree {
  GradedOctree(Octree t, const int64_t n[3]) : tree(std::move(t)) {
    for (int a = 0; a < 3; ++a) N[a] = n[a];
  }
  Octree tree;
  int64_t N[3];
  std::vector<int32_t> id;  // per slot, -1 when unused
  int64_t slot(uint64_t key) const {
    const uint64_t mask = (uint64_t{1} << kKeyBits) - 1;
    const int64_t x = static_cast<int64_t>(key & mask), y = static_cast<int64_t>((key >> kKeyBits) & mask),
                  z = static_cast<int64_t>(key >> (2 * kKeyBits));
    if ((x & 1) == 0) return x / 2 + (N[0] + 1) * (y / 2 + (N[1] + 1) * (z / 2));           // all even: a corner
    return (N[0] + 1) * (N[1] + 1) * (N[2] + 1) + x / 2 + N[0] * (y / 2 + N[1] * (z / 2));  // all odd: a level-0 centre
  }
  std::array<int32_t, 3> half_coords(int64_t s) const {
    const int64_t nc = (N[0] + 1) * (N[1] + 1) * (N[2] + 1);
    if (s < nc)
      return {static_cast<int32_t>(2 * (s % (N[0] + 1))), static_cast<int32_t>(2 * ((s / (N[0] + 1)) % (N[1] + 1))),
              static_cast<int32_t>(2 * (s / ((N[0] + 1) * (N[1] + 1))))};
    s -= nc;
    return {static_cast<int32_t>(2 * (s % N[0]) + 1), static_cast<int32_t>(2 * ((s / N[0]) % N[1]) + 1),
            static_cast<int32_t>(2 * (s / (N[0] * N[1])) + 1)};
  }
  int32_t vertex(uint64_t key) const { return id[static_cast<size_t>(slot(key))]; }
};

GradedLattice build_graded_lattice(const Field& F, const Vec3& lo, double h, const int64_t n[3], int max_level,
                                   double max_bytes) {
  if (max_level < 1 || max_level > 6)
    throw InvalidParameter("grading levels must lie in [1, 6], got " + std::to_string(max_level));
  Octree T(n, max_level);
  const int D = T.levels();
  for (int a = 0; a < 3; ++a)
    if (2 * T.dim(0, a) + 2 >= (int64_t{1} << kKeyBits))
      throw ResourceError("lattice spacing " + std::to_string(h) + " mm is too fine: " + std::to_string(T.dim(0, a)) +
                          " cubes along an axis");
  if (T.flag_bytes() > max_bytes)
    throw ResourceError("lattice spacing " + std::to_string(h) + " mm is too fine for memory: the octree needs ~" +
                        std::to_string(static_cast<int64_t>(T.flag_bytes() / 1e6)) + " MB");
  T.allocate();

  // 1. Refine top down: a block within 2 h of the surface is split.
  for (int L = D; L >= 1; --L) {
    std::vector<uint8_t> need(static_cast<size_t>(T.blocks(L)), 0);
    parallel_for(static_cast<long>(T.blocks(L)), 256, [&](long i0, long i1) {
      for (long i = i0; i < i1; ++i) {
        int64_t b[3];
        T.coords(L, i, b);
        if (T.exists(L, b) && near_surface(F, lo, h, L, b)) need[static_cast<size_t>(i)] = 1;
      }
    });
    for (int64_t i = 0; i < T.blocks(L); ++i)
      if (need[static_cast<size_t>(i)]) {
        int64_t b[3];
        T.coords(L, i, b);
        T.set_split(L, b);
      }
  }
  // 2. Strong balance, finest first: a block with a split child (leaves two levels below it)
  //    splits all 26 neighbours of its level, so no leaf touches one two levels coarser.
  for (int L = 2; L <= D; ++L)
    for (int64_t i = 0; i < T.blocks(L); ++i) {
      int64_t b[3];
      T.coords(L, i, b);
      if (!T.split(L, b)) continue;
      bool deep = false;
      for (int ch = 0; ch < 8 && !deep; ++ch) {
        const int64_t c[3] = {2 * b[0] + (ch & 1), 2 * b[1] + ((ch >> 1) & 1), 2 * b[2] + ((ch >> 2) & 1)};
        deep = T.split(L - 1, c);
      }
      if (!deep) continue;
      for (int dz = -1; dz <= 1; ++dz)
        for (int dy = -1; dy <= 1; ++dy)
          for (int dx = -1; dx <= 1; ++dx) {
            const int64_t o[3] = {b[0] + dx, b[1] + dy, b[2] + dz};
            if (T.in_range(L, o) && !T.split(L, o)) T.split_with_ancestors(L, o);
          }
    }

  // 3. Vertices: leaf corners lie on the level-0 corner grid (even half-unit coordinates) and
  //    leaf centres either there (levels >= 1) or at level-0 centres (odd coordinates). Mark the
  //    used ones (parallel over roots; shared marks are relaxed atomic stores), then number them
  //    in grid order, corners first (deterministic).
  const int64_t roots = T.blocks(D);
  int64_t N[3];
  for (int a = 0; a < 3; ++a) N[a] = T.dim(0, a);
  const int64_t corners = (N[0] + 1) * (N[1] + 1) * (N[2] + 1), centres = N[0] * N[1] * N[2];
  const double map_bytes = static_cast<double>(corners + centres) * 5.0 + T.flag_bytes();
  if (map_bytes > max_bytes || corners + centres > std::numeric_limits<int32_t>::max())
    throw ResourceError("lattice spacing " + std::to_string(h) +
                        " mm is too fine for memory: the graded lattice needs ~" +
                        std::to_string(static_cast<int64_t>(map_bytes / 1e6)) + " MB");
  auto tree = std::make_shared<GradedOctree>(std::move(T), N);
  const GradedOctree& G0 = *tree;
  std::vector<uint8_t> used(static_cast<size_t>(corners + centres), 0);
  parallel_for(static_cast<long>(roots), 1, [&](long r0, long r1) {
    for (long r = r0; r < r1; ++r) {
      int64_t b[3];
      G0.tree.coords(D, r, b);
      visit_leaves(G0.tree, D, b, [&](int L, const int64_t* lb) {
        leaf_tets(G0.tree, L, lb, [&](uint64_t k0, uint64_t k1, uint64_t k2, uint64_t k3) {
          for (uint64_t k : {k0, k1, k2, k3})
            std::atomic_ref<uint8_t>(used[static_cast<size_t>(G0.slot(k))]).store(1, std::memory_order_relaxed);
        });
      });
    }
  });
  GradedLattice out;
  out.lo = lo;
  out.h = h;
  out.roots = roots;
  int64_t nv = 0;
  for (uint8_t u : used) nv += u;
  out.coord.reserve(static_cast<size_t>(nv));
  tree->id.assign(used.size(), -1);
  for (int64_t slot = 0; slot < corners + centres; ++slot) {
    if (!used[static_cast<size_t>(slot)]) continue;
    tree->id[static_cast<size_t>(slot)] = static_cast<int32_t>(out.coord.size());
    out.coord.push_back(G0.half_coords(slot));
  }
  out.tree = tree;
  return out;
}

std::vector<std::array<int32_t, 4>> GradedLattice::chunk_tets(int64_t k) const {
  std::vector<std::array<int32_t, 4>> out;
  const GradedOctree& G = *tree;
  const int D = G.tree.levels();
  int64_t b[3];
  G.tree.coords(D, k, b);
  visit_leaves(G.tree, D, b, [&](int L, const int64_t* lb) {
    leaf_tets(G.tree, L, lb, [&](uint64_t k0, uint64_t k1, uint64_t k2, uint64_t k3) {
      out.push_back({G.vertex(k0), G.vertex(k1), G.vertex(k2), G.vertex(k3)});
    });
  });
  return out;
}

}  // namespace heartmesh::stuffing
