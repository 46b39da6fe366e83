// The generalized signed distance volume and the outer wall.
//
// Distance: exact closest points on triangles, band-limited. Voxels within half a voxel of a
// triangle's box are initialised by direct evaluation; the closest-triangle labels are then
// propagated outward by synchronous waves (each voxel next to a change tries its neighbours'
// triangles) and refined by a local search over the wall where g shapes the meshes. Every
// distance stored is an exact point-triangle distance; propagation and search decide only
// which triangles are tried.
// Weights: w_k = iso / t_k per compartment, blended within the smoothing band around interfaces
// between compartments on the inner wall, using the geodesic distance to the nearest interface
// (Dijkstra along mesh edges, refined through triangles).
#include "heartmesh/offset.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <queue>
#include <span>

#include "core/vertex_simplices.h"
#include "heartmesh/error.h"
#include "heartmesh/parallel.h"
#include "heartmesh/stuff.h"

namespace heartmesh {
namespace {

/// Closest point on triangle abc to p (Ericson, Real-Time Collision Detection, 5.1.5), with its
/// barycentric coordinates.
Vec3 closest_on_triangle(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c, double bary[3]) {
  const Vec3 ab = b - a, ac = c - a, ap = p - a;
  const double d1 = dot(ab, ap), d2 = dot(ac, ap);
  if (d1 <= 0 && d2 <= 0) {
    bary[0] = 1;
    bary[1] = bary[2] = 0;
    return a;
  }
  const Vec3 bp = p - b;
  const double d3 = dot(ab, bp), d4 = dot(ac, bp);
  if (d3 >= 0 && d4 <= d3) {
    bary[1] = 1;
    bary[0] = bary[2] = 0;
    return b;
  }
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) {
    const double v = d1 / (d1 - d3);
    bary[0] = 1 - v;
    bary[1] = v;
    bary[2] = 0;
    return a + ab * v;
  }
  const Vec3 cp = p - c;
  const double d5 = dot(ab, cp), d6 = dot(ac, cp);
  if (d6 >= 0 && d5 <= d6) {
    bary[2] = 1;
    bary[0] = bary[1] = 0;
    return c;
  }
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) {
    const double w = d2 / (d2 - d6);
    bary[0] = 1 - w;
    bary[1] = 0;
    bary[2] = w;
    return a + ac * w;
  }
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) {
    const double w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
    bary[0] = 0;
    bary[1] = 1 - w;
    bary[2] = w;
    return b + (c - b) * w;
  }
  const double denom = 1.0 / (va + vb + vc);
  const double v = vb * denom, w = vc * denom;
  bary[0] = 1 - v - w;
  bary[1] = v;
  bary[2] = w;
  return a + ab * v + ac * w;
}

/// Leaves elements default-initialised, so a large buffer is first touched by the parallel fill
/// below rather than by one thread (page faults dominate allocating a 257^3 grid).
template <class T>
struct UninitAllocator : std::allocator<T> {
  template <class U>
  struct rebind {  // NOLINT(readability-identifier-naming): the name std::allocator_traits looks for
    using other = UninitAllocator<U>;
  };
  template <class U>
  void construct(U* p) noexcept {
    ::new (static_cast<void*>(p)) U;
  }
  template <class U, class... A>
  void construct(U* p, A&&... a) {
    ::new (static_cast<void*>(p)) U(std::forward<A>(a)...);
  }
};
template <class T>
using Buffer = std::vector<T, UninitAllocator<T>>;

/// n copies of x, written in parallel.
template <class T>
Buffer<T> filled(int64_t n, T x) {
  Buffer<T> v(static_cast<size_t>(n));
  parallel_for(static_cast<long>(n), 1 << 16, [&](long a, long b) { std::fill(v.begin() + a, v.begin() + b, x); });
  return v;
}

/// The triangles around each vertex of a surface.
struct VertexTriangles : VertexSimplices<3> {
  explicit VertexTriangles(const SurfaceMesh& s) : VertexSimplices<3>(s.vertices.size(), s.triangles) {}
};

/// Per vertex of the wall: geodesic distance to the nearest interface between compartments and
/// the two compartments meeting at that interface: fast marching in Dijkstra order (edge updates
/// and the planar-front update through each triangle), up to max_dist.
void interface_distance(const SurfaceMesh& s, const VertexTriangles& vt, double max_dist, std::vector<double>& dist,
                        std::vector<std::array<int16_t, 2>>& src) {
  const size_t nv = s.vertices.size();
  dist.assign(nv, std::numeric_limits<double>::infinity());
  src.assign(nv, {0, 0});
  using Item = std::pair<double, int32_t>;
  std::vector<Item> heap;
  // Interface vertices: their triangles carry two or more compartments; the pair recorded is
  // the two smallest labels present, which every later vertex inherits from its source.
  for (size_t v = 0; v < nv; ++v) {
    int first = -1, second = -1;
    for (const int32_t t : vt.of(static_cast<int32_t>(v))) {
      const int l = s.labels[static_cast<size_t>(t)];
      if (l == first || l == second) continue;
      if (first < 0 || l < first) {
        second = first;
        first = l;
      } else if (second < 0 || l < second) {
        second = l;
      }
    }
    if (second >= 0) {
      dist[v] = 0;
      src[v] = {static_cast<int16_t>(first), static_cast<int16_t>(second)};
      heap.push_back({0.0, static_cast<int32_t>(v)});
    }
  }
  std::make_heap(heap.begin(), heap.end(), std::greater<>());
  while (!heap.empty()) {
    std::pop_heap(heap.begin(), heap.end(), std::greater<>());
    const auto [d, v] = heap.back();
    heap.pop_back();
    if (d > dist[static_cast<size_t>(v)]) continue;
    for (const int32_t t : vt.of(v)) {
      const auto& T = s.triangles[static_cast<size_t>(t)];
      for (int k = 0; k < 3; ++k) {
        const int32_t u = T[static_cast<size_t>(k)];
        if (u == v) continue;
        // Edge update.
        double nd = d + norm(s.vertices[static_cast<size_t>(u)] - s.vertices[static_cast<size_t>(v)]);
        // Through-triangle update from the edge (v, w) with both ends known.
        const int32_t w = T[0] != u && T[0] != v ? T[0] : (T[1] != u && T[1] != v ? T[1] : T[2]);
        if (std::isfinite(dist[static_cast<size_t>(w)])) {
          const Vec3 &P = s.vertices[static_cast<size_t>(v)], &Q = s.vertices[static_cast<size_t>(w)],
                     &X = s.vertices[static_cast<size_t>(u)];
          const double dv = d, dw = dist[static_cast<size_t>(w)];
          // Planar front across the triangle (Kimmel and Sethian's fast-marching update): the
          // linear function with values dv at P, dw at Q and unit gradient, valid when its
          // characteristic through X enters the triangle across the edge PQ.
          const double L = norm(Q - P);
          if (L > 0 && std::abs(dw - dv) < L) {
            const Vec3 e = (Q - P) / L;
            const Vec3 xp = X - P;
            const double xa = dot(xp, e);
            const double xh = norm(xp - e * xa);
            const double gx = (dw - dv) / L, gy = std::sqrt(1 - gx * gx);
            const double foot = xa - gx * xh / gy;  // where the characteristic meets the line PQ
            if (xh > 0 && foot >= 0 && foot <= L) nd = std::min(nd, dv + gx * xa + gy * xh);
          }
        }
        if (nd < dist[static_cast<size_t>(u)] && nd <= max_dist) {
          dist[static_cast<size_t>(u)] = nd;
          src[static_cast<size_t>(u)] = src[static_cast<size_t>(v)];
          heap.push_back({nd, u});
          std::push_heap(heap.begin(), heap.end(), std::greater<>());
        }
      }
    }
  }
}

/// Interface distances are needed up to 1.5 bands (the thickness report skips vertices closer
/// than that); farther vertices are left at infinity.
constexpr double kInterfaceReach = 1.5;

/// The compartment across the nearest interface, seen from compartment k.
int16_t across(const std::array<int16_t, 2>& pair, int16_t k) { return pair[0] == k ? pair[1] : pair[0]; }

}  // namespace

std::vector<double> interface_geodesic_distance(const SurfaceMesh& wall, double reach) {
  std::vector<double> dist;
  std::vector<std::array<int16_t, 2>> pair;
  interface_distance(wall, VertexTriangles(wall), reach, dist, pair);
  return dist;
}

OffsetParams offset_preset(const std::string& name) {
  OffsetParams p;
  if (name == "anatomical") return p;
  if (name == "seed") {
    p.iso = 0.74;
    const double w[7] = {0, 0.5, 0.75, 1, 1, 1, 1};
    for (int l = 1; l <= 6; ++l) p.thickness_mm[static_cast<size_t>(l)] = p.iso / w[l];
    return p;
  }
  throw InvalidParameter("unknown offset preset '" + name + "' (use anatomical or seed)");
}

SurfaceMesh inner_wall(const FlowComplex& fc, const std::vector<int16_t>& tl) {
  return labelled_faces(fc, tl, FaceRule::AgainstUnlabelled);
}

namespace {

/// The generalized distance's computation: the grid, the closest triangle and its distance per
/// voxel (seeds, propagation, refinement), the sign, the blended weights and g.
struct OffsetField {
  const SurfaceMesh& S;
  const OffsetParams& p;
  std::array<double, 7> w{};  ///< weight per compartment, iso / thickness
  double tmax = 0;            ///< the largest thickness
  Grid g;
  double h = 0;
  int64_t N = 0;
  double limit = 0;  ///< the band limit: distances beyond are clamped
  Buffer<float> dist;
  Buffer<int32_t> tri;
  /// Triangle corners relative to the grid origin, side by side in single precision (one cache
  /// line per distance, not four; 1e-5 mm at 200 mm from the origin).
  std::vector<std::array<float, 9>> corner;
  /// Fixed blocks of z-slices: every parallel pass writes per block, so results do not depend
  /// on the thread count.
  int64_t plane = 0, nblock = 0;
  std::vector<int32_t> block_of_slice;
  std::vector<double> vdist;                  ///< per wall vertex: geodesic distance to an interface
  std::vector<std::array<int16_t, 2>> vpair;  ///< the interface's two compartments
  std::vector<int32_t> adj_start, adj;        ///< edge-adjacent triangles per triangle
  std::vector<char> inside;                   ///< per voxel: in the blood

  struct Update {
    int64_t v;
    float d;
    int32_t t;
  };

  OffsetField(const SurfaceMesh& wall, const OffsetParams& params) : S(wall), p(params) {
    if (S.triangles.empty()) throw InvalidInput("empty inner wall: nothing to offset");
    check_params(p);
    for (int l = 1; l <= 6; ++l) {
      const double t = p.thickness_mm[static_cast<size_t>(l)];
      w[static_cast<size_t>(l)] = p.iso / t;
      tmax = std::max(tmax, t);
    }
    // Box of the wall plus the largest thickness and a margin.
    Vec3 lo{1e300, 1e300, 1e300}, hi{-1e300, -1e300, -1e300};
    for (const auto& v : S.vertices)
      for (int a = 0; a < 3; ++a) {
        lo[a] = std::min(lo[a], v[a]);
        hi[a] = std::max(hi[a], v[a]);
      }
    const double margin = 1.5 * tmax;
    lo = lo - Vec3{margin, margin, margin};
    hi = hi + Vec3{margin, margin, margin};
    h = p.spacing_mm;
    if (!(h > 0)) {
      if (p.grid_size < 8) throw InvalidParameter("grid size must be >= 8");
      h = std::max({hi.x - lo.x, hi.y - lo.y, hi.z - lo.z}) / (p.grid_size - 1);
    }
    g.spacing = {h, h, h};
    g.origin = lo;
    for (int a = 0; a < 3; ++a)
      g.size[static_cast<size_t>(a)] = static_cast<int64_t>(std::ceil((hi[a] - lo[a]) / h)) + 1;
    const double bytes = static_cast<double>(g.voxel_count()) * (4 + 2 + 4 + 4 + 1);
    if (bytes > p.max_bytes)
      throw ResourceError("distance grid " + std::to_string(g.size[0]) + " x " + std::to_string(g.size[1]) + " x " +
                          std::to_string(g.size[2]) + " needs ~" + std::to_string(static_cast<int64_t>(bytes / 1e6)) +
                          " MB, over the budget");
    N = g.voxel_count();
    limit = 1.5 * tmax + 2 * h;
    dist = filled<float>(N, std::numeric_limits<float>::infinity());
    tri = filled<int32_t>(N, -1);
    corner.resize(S.triangles.size());
    parallel_for(static_cast<long>(S.triangles.size()), 1 << 14, [&](long t0, long t1) {
      for (long t = t0; t < t1; ++t)
        for (int c = 0; c < 3; ++c)
          for (int x = 0; x < 3; ++x)
            corner[static_cast<size_t>(t)][static_cast<size_t>(3 * c + x)] = static_cast<float>(
                S.vertices[static_cast<size_t>(S.triangles[static_cast<size_t>(t)][static_cast<size_t>(c)])][x] -
                g.origin[x]);
    });
    plane = g.size[0] * g.size[1];
    nblock = std::min<int64_t>(g.size[2], 64);
    block_of_slice.resize(static_cast<size_t>(g.size[2]));
    for (int64_t b = 0; b < nblock; ++b)
      for (int64_t k = block_z(b); k < block_z(b + 1); ++k)
        block_of_slice[static_cast<size_t>(k)] = static_cast<int32_t>(b);
    adj_start.assign(S.triangles.size() + 1, 0);
  }

  Vec3 pos(int64_t i, int64_t j, int64_t k) const { return Vec3{i * h, j * h, k * h}; }
  Vec3 corner_of(int32_t t, int c) const {
    const float* f = corner[static_cast<size_t>(t)].data() + 3 * static_cast<size_t>(c);
    return Vec3{f[0], f[1], f[2]};
  }
  float tri_dist(const Vec3& q, int32_t t) const {
    double bary[3];
    return static_cast<float>(
        norm(q - closest_on_triangle(q, corner_of(t, 0), corner_of(t, 1), corner_of(t, 2), bary)));
  }
  /// A candidate wins by smaller distance, ties by smaller triangle index (order-independent).
  static bool better(float d, int32_t t, float d0, int32_t t0) { return d < d0 || (d == d0 && t < t0); }
  int64_t block_z(int64_t b) const { return g.size[2] * b / nblock; }
  bool has_neighbour(int64_t v, int n) const {
    switch (n) {
      case 0:
        return v % g.size[0] > 0;
      case 1:
        return v % g.size[0] + 1 < g.size[0];
      case 2:
        return (v / g.size[0]) % g.size[1] > 0;
      case 3:
        return (v / g.size[0]) % g.size[1] + 1 < g.size[1];
      case 4:
        return v >= plane;
      default:
        return v + plane < N;
    }
  }
  Vec3 voxel_pos(int64_t v) const { return pos(v % g.size[0], (v / g.size[0]) % g.size[1], v / plane); }

  /// Work on the wall alone (sequential): triangles sharing an edge with each triangle (all of
  /// them at a non-manifold edge), for the refinement, and the geodesic distances to the
  /// interfaces, for the bands.
  void wall_work() {
    const VertexTriangles vt(S);
    // Triangles sharing an edge with each triangle (all of them at a non-manifold edge), for the
    // refinement below.
    for (size_t t = 0; t < S.triangles.size(); ++t) {
      const auto& T = S.triangles[t];
      for (int c = 0; c < 3; ++c) {
        const int32_t x = T[static_cast<size_t>(c)], y = T[static_cast<size_t>((c + 1) % 3)];
        for (const int32_t u : vt.of(x)) {
          const auto& U = S.triangles[static_cast<size_t>(u)];
          if (u != static_cast<int32_t>(t) && (U[0] == y || U[1] == y || U[2] == y)) adj.push_back(u);
        }
      }
      adj_start[t + 1] = static_cast<int32_t>(adj.size());
    }
    if (p.band_mm > 0) interface_distance(S, vt, kInterfaceReach * p.band_mm, vdist, vpair);
  }

  // Seeds: every voxel within half a voxel of a triangle's box gets the triangle's exact
  // distance (the nearest of all such triangles). Per block in parallel: triangles are
  // bucketed by the block of their lowest slice, a block reads the buckets that can reach
  // it and writes only its own slices.
  void seed() {
    const auto box_of = [&](int32_t t) {
      std::array<int64_t, 6> B{};
      for (int x = 0; x < 3; ++x) {
        const float* f = corner[static_cast<size_t>(t)].data();
        const double a = std::min({f[x], f[3 + x], f[6 + x]}), b = std::max({f[x], f[3 + x], f[6 + x]});
        B[static_cast<size_t>(2 * x)] = std::max<int64_t>(0, static_cast<int64_t>(std::ceil(a / h - 0.5)));
        B[static_cast<size_t>(2 * x + 1)] =
            std::min<int64_t>(g.size[static_cast<size_t>(x)] - 1, static_cast<int64_t>(std::floor(b / h + 0.5)));
      }
      return B;
    };
    {
      std::vector<int32_t> bucket_start(static_cast<size_t>(nblock) + 1, 0), bucket(S.triangles.size());
      std::vector<int32_t> first_block(S.triangles.size());
      int64_t reach = 0;  // blocks a triangle's box spans beyond its first
      for (size_t t = 0; t < S.triangles.size(); ++t) {
        const auto B = box_of(static_cast<int32_t>(t));
        const int32_t b0 = block_of_slice[static_cast<size_t>(std::min(B[4], g.size[2] - 1))];
        first_block[t] = b0;
        reach = std::max<int64_t>(reach, block_of_slice[static_cast<size_t>(std::max(B[5], B[4]))] - b0);
        ++bucket_start[static_cast<size_t>(b0) + 1];
      }
      for (int64_t b = 0; b < nblock; ++b)
        bucket_start[static_cast<size_t>(b) + 1] += bucket_start[static_cast<size_t>(b)];
      {
        std::vector<int32_t> fill(bucket_start.begin(), bucket_start.end() - 1);
        for (size_t t = 0; t < S.triangles.size(); ++t)
          bucket[static_cast<size_t>(fill[static_cast<size_t>(first_block[t])]++)] = static_cast<int32_t>(t);
      }
      parallel_for(static_cast<long>(nblock), 1, [&](long b0, long b1) {
        for (int64_t b = b0; b < b1; ++b)
          for (int32_t e = bucket_start[static_cast<size_t>(std::max<int64_t>(0, b - reach))];
               e < bucket_start[static_cast<size_t>(b) + 1]; ++e) {
            const int32_t t = bucket[static_cast<size_t>(e)];
            const auto B = box_of(t);
            for (int64_t k = std::max(B[4], block_z(b)); k <= std::min(B[5], block_z(b + 1) - 1); ++k)
              for (int64_t j = B[2]; j <= B[3]; ++j)
                for (int64_t i = B[0]; i <= B[1]; ++i) {
                  const auto v = static_cast<size_t>(g.index(i, j, k));
                  const float d = tri_dist(pos(i, j, k), t);
                  if (better(d, t, dist[v], tri[v])) {
                    dist[v] = d;
                    tri[v] = t;
                  }
                }
          }
      });
    }
  }

  // Propagation to the band limit by synchronous waves: each round, every voxel next to one
  // that changed in the previous round tries those neighbours' closest triangles and keeps
  // the best. A round reads only the previous round's state and applies its changes
  // afterwards (Jacobi), so the fixed point reached does not depend on the order of work or
  // the thread count. Every stored distance is an exact point-triangle distance; the waves
  // only decide which triangles are tried.
  void propagate() {
    const int64_t step[6] = {-1, 1, -g.size[0], g.size[0], -plane, plane};
    {
      std::vector<std::vector<int64_t>> changed(static_cast<size_t>(nblock));  // per block, in index order
      std::vector<uint8_t> fresh(static_cast<size_t>(N), 0);                   // changed in the last round
      parallel_for(static_cast<long>(nblock), 1, [&](long b0, long b1) {
        for (int64_t b = b0; b < b1; ++b)
          for (int64_t v = block_z(b) * plane; v < block_z(b + 1) * plane; ++v)
            if (tri[static_cast<size_t>(v)] >= 0) {
              changed[static_cast<size_t>(b)].push_back(v);
              fresh[static_cast<size_t>(v)] = 1;
            }
      });
      std::vector<uint8_t> queued(static_cast<size_t>(N), 0);
      std::vector<std::vector<Update>> staged(static_cast<size_t>(nblock));
      for (bool any = true; any;) {
        parallel_for(static_cast<long>(nblock), 1, [&](long b0, long b1) {
          std::vector<int64_t> todo;
          for (int64_t b = b0; b < b1; ++b) {
            const int64_t lo = block_z(b) * plane, hi = block_z(b + 1) * plane;
            todo.clear();
            for (int64_t c = std::max<int64_t>(0, b - 1); c <= std::min(nblock - 1, b + 1); ++c)
              for (const int64_t x : changed[static_cast<size_t>(c)])
                for (int n = 0; n < 6; ++n) {
                  const int64_t u = x + step[n];
                  if (u < lo || u >= hi || !has_neighbour(x, n) || queued[static_cast<size_t>(u)]) continue;
                  queued[static_cast<size_t>(u)] = 1;
                  todo.push_back(u);
                }
            auto& out = staged[static_cast<size_t>(b)];
            out.clear();
            for (const int64_t v : todo) {
              queued[static_cast<size_t>(v)] = 0;
              const int32_t own = tri[static_cast<size_t>(v)];
              float bd = dist[static_cast<size_t>(v)];
              int32_t bt = own;
              int32_t tried[6];
              int ntried = 0;
              Vec3 q;
              for (int n = 0; n < 6; ++n) {
                const int64_t u = v + step[n];
                if (!has_neighbour(v, n) || !fresh[static_cast<size_t>(u)]) continue;
                const int32_t t = tri[static_cast<size_t>(u)];
                if (t == own || dist[static_cast<size_t>(u)] > limit ||
                    std::find(tried, tried + ntried, t) != tried + ntried)
                  continue;
                if (ntried == 0) q = voxel_pos(v);
                tried[ntried++] = t;
                const float d = tri_dist(q, t);
                if (better(d, t, bd, bt)) {
                  bd = d;
                  bt = t;
                }
              }
              if (bt != own) out.push_back({v, bd, bt});
            }
          }
        });
        any = false;
        for (int64_t b = 0; b < nblock; ++b) {
          for (const int64_t v : changed[static_cast<size_t>(b)]) fresh[static_cast<size_t>(v)] = 0;
          changed[static_cast<size_t>(b)].clear();
        }
        for (int64_t b = 0; b < nblock; ++b)
          for (const Update& u : staged[static_cast<size_t>(b)]) {
            dist[static_cast<size_t>(u.v)] = u.d;
            tri[static_cast<size_t>(u.v)] = u.t;
            fresh[static_cast<size_t>(u.v)] = 1;
            changed[static_cast<size_t>(b)].push_back(u.v);
            any = true;
          }
      }
    }
  }

  // Refinement where g shapes the wall or the blood surface (|g| <= 1.6 iso with the
  // compartment's own weight, a margin over the 1.5 iso the meshes use): the propagated
  // triangle can be a near miss, since triangles are smaller than voxels and a voxel's closest
  // triangle need not be any neighbour's. Each such voxel tries its 26 neighbours' triangles,
  // then searches the wall outward from the best over edge-adjacent triangles, going on
  // through every triangle within a slack of 1/20 voxel of the best distance so far (the
  // inner wall is made of Delaunay faces and has many shallow local minima; a plain
  // descent stopped in them 0.05 mm short). Jacobi again: candidates come from the
  // propagated state, results are staged per block and applied afterwards.
  void refine() {
    {
      constexpr int kMaxVisit = 96;
      const float slack = static_cast<float>(0.05 * h);
      std::vector<std::vector<Update>> staged(static_cast<size_t>(nblock));
      parallel_for(static_cast<long>(nblock), 1, [&](long b0, long b1) {
        for (int64_t b = b0; b < b1; ++b) {
          auto& out = staged[static_cast<size_t>(b)];
          out.clear();
          for (int64_t v = block_z(b) * plane; v < block_z(b + 1) * plane; ++v) {
            const int32_t own = tri[static_cast<size_t>(v)];
            if (own < 0 || dist[static_cast<size_t>(v)] > limit) continue;
            if (dist[static_cast<size_t>(v)] * w[static_cast<size_t>(S.labels[static_cast<size_t>(own)])] > 1.6 * p.iso)
              continue;
            const int64_t i = v % g.size[0], j = (v / g.size[0]) % g.size[1], k = v / plane;
            const Vec3 q = pos(i, j, k);
            float bd = dist[static_cast<size_t>(v)];
            int32_t bt = own;
            int32_t seen[27];
            int nseen = 0;
            seen[nseen++] = own;
            for (int64_t c = std::max<int64_t>(0, k - 1); c <= std::min(g.size[2] - 1, k + 1); ++c)
              for (int64_t bb = std::max<int64_t>(0, j - 1); bb <= std::min(g.size[1] - 1, j + 1); ++bb)
                for (int64_t a = std::max<int64_t>(0, i - 1); a <= std::min(g.size[0] - 1, i + 1); ++a) {
                  const int32_t t = tri[static_cast<size_t>(g.index(a, bb, c))];
                  if (t < 0 || std::find(seen, seen + nseen, t) != seen + nseen) continue;
                  seen[nseen++] = t;
                  const float d = tri_dist(q, t);
                  if (better(d, t, bd, bt)) {
                    bd = d;
                    bt = t;
                  }
                }
            // Search outward over edge-adjacent triangles while they come within `slack` of the
            // best distance so far (a bumpy wall has many shallow local minima).
            int32_t visit[kMaxVisit];
            int nvisit = 0, head = 0;
            visit[nvisit++] = bt;
            while (head < nvisit) {
              const int32_t t0 = visit[head++];
              for (int32_t e = adj_start[static_cast<size_t>(t0)]; e < adj_start[static_cast<size_t>(t0) + 1]; ++e) {
                const int32_t t = adj[static_cast<size_t>(e)];
                if (std::find(visit, visit + nvisit, t) != visit + nvisit) continue;
                const float d = tri_dist(q, t);
                if (better(d, t, bd, bt)) {
                  bd = d;
                  bt = t;
                }
                if (d <= bd + slack && nvisit < kMaxVisit) visit[nvisit++] = t;
              }
            }
            if (bt != own) out.push_back({v, bd, bt});
          }
        }
      });
      for (const auto& out : staged)
        for (const Update& u : out) {
          dist[static_cast<size_t>(u.v)] = u.d;
          tri[static_cast<size_t>(u.v)] = u.t;
        }
    }
  }

  /// The sign: blood mask, or ray parity along x through the closed wall.
  void sign(const LabelMap& blood) {
    inside.assign(static_cast<size_t>(N), 0);
    if (!blood.data.empty()) {
      parallel_for(static_cast<long>(g.size[2]), 1, [&](long k0, long k1) {
        for (int64_t k = k0; k < k1; ++k)
          for (int64_t j = 0; j < g.size[1]; ++j)
            for (int64_t i = 0; i < g.size[0]; ++i) {
              const auto v = blood.grid.nearest_voxel(g.origin + pos(i, j, k));
              if (!blood.grid.contains(v)) continue;
              inside[static_cast<size_t>(g.index(i, j, k))] = blood.at(v) > 0;
            }
      });
    } else {
      std::vector<std::vector<double>> hits(static_cast<size_t>(g.size[1] * g.size[2]));
      for (const auto& T : S.triangles) {
        const Vec3 &A = S.vertices[static_cast<size_t>(T[0])], &B = S.vertices[static_cast<size_t>(T[1])],
                   &C = S.vertices[static_cast<size_t>(T[2])];
        const double ylo = std::min({A.y, B.y, C.y}), yhi = std::max({A.y, B.y, C.y}), zlo = std::min({A.z, B.z, C.z}),
                     zhi = std::max({A.z, B.z, C.z});
        for (int64_t k = std::max<int64_t>(0, static_cast<int64_t>(std::ceil((zlo - g.origin.z) / h)));
             k < g.size[2] && g.origin.z + k * h <= zhi; ++k)
          for (int64_t j = std::max<int64_t>(0, static_cast<int64_t>(std::ceil((ylo - g.origin.y) / h)));
               j < g.size[1] && g.origin.y + j * h <= yhi; ++j) {
            // Ray (y, z) = row centre, slightly perturbed so it never meets an edge exactly.
            const double y = g.origin.y + j * h + 1.234567e-7 * h, z = g.origin.z + k * h + 2.345678e-7 * h;
            const double d0 = (B.y - A.y) * (C.z - A.z) - (C.y - A.y) * (B.z - A.z);
            if (d0 == 0) continue;
            const double u = ((y - A.y) * (C.z - A.z) - (C.y - A.y) * (z - A.z)) / d0;
            const double v = ((B.y - A.y) * (z - A.z) - (y - A.y) * (B.z - A.z)) / d0;
            if (u < 0 || v < 0 || u + v > 1) continue;
            hits[static_cast<size_t>(j + g.size[1] * k)].push_back(A.x + u * (B.x - A.x) + v * (C.x - A.x));
          }
      }
      for (int64_t k = 0; k < g.size[2]; ++k)
        for (int64_t j = 0; j < g.size[1]; ++j) {
          auto& row = hits[static_cast<size_t>(j + g.size[1] * k)];
          std::sort(row.begin(), row.end());
          for (size_t r = 0; r + 1 < row.size(); r += 2)
            for (int64_t i = 0; i < g.size[0]; ++i) {
              const double x = g.origin.x + i * h;
              if (x > row[r] && x < row[r + 1]) inside[static_cast<size_t>(g.index(i, j, k))] = 1;
            }
        }
    }
  }

  /// A band wider than a compartment leaves it no unblended core: refuse it.
  void check_band() const {
    {
      std::array<double, 7> far{};
      for (size_t t = 0; t < S.triangles.size(); ++t)
        for (int32_t v : S.triangles[t])
          far[static_cast<size_t>(S.labels[t])] =
              std::max(far[static_cast<size_t>(S.labels[t])],
                       std::isfinite(vdist[static_cast<size_t>(v)]) ? vdist[static_cast<size_t>(v)] : 1e300);
      for (int l = 1; l <= 6; ++l)
        if (far[static_cast<size_t>(l)] > 0 && far[static_cast<size_t>(l)] < p.band_mm)
          throw InvalidParameter("smoothing band " + std::to_string(p.band_mm) + " mm is wider than compartment " +
                                 std::string(label_name(l)) + " (no point farther than " +
                                 std::to_string(far[static_cast<size_t>(l)]) + " mm from an interface)");
    }
  }

  /// The weights blended across the bands, and g; each voxel's nearest compartment.
  void field(DistanceVolume& out) const {
    parallel_for(static_cast<long>(N), 1 << 14, [&](long b0, long b1) {
      for (long v = b0; v < b1; ++v) {
        const int32_t t = tri[static_cast<size_t>(v)];
        const double s = inside[static_cast<size_t>(v)] ? -1.0 : 1.0;
        if (t < 0) {
          out.g.data[static_cast<size_t>(v)] = static_cast<float>(s * limit * 2.0);
          continue;
        }
        const int16_t k = static_cast<int16_t>(S.labels[static_cast<size_t>(t)]);
        double wk = w[static_cast<size_t>(k)];
        if (p.band_mm > 0) {
          const int64_t i = v % g.size[0], j = (v / g.size[0]) % g.size[1], kk = v / (g.size[0] * g.size[1]);
          const auto& T = S.triangles[static_cast<size_t>(t)];
          double bary[3];
          closest_on_triangle(pos(i, j, kk), corner_of(t, 0), corner_of(t, 1), corner_of(t, 2), bary);
          double delta = 0;
          int best = 0;
          for (int c = 0; c < 3; ++c) {
            const double dv = vdist[static_cast<size_t>(T[static_cast<size_t>(c)])];
            delta += bary[c] * (std::isfinite(dv) ? dv : 1e9);
            if (vdist[static_cast<size_t>(T[static_cast<size_t>(c)])] <
                vdist[static_cast<size_t>(T[static_cast<size_t>(best)])])
              best = c;
          }
          const int16_t other = across(vpair[static_cast<size_t>(T[static_cast<size_t>(best)])], k);
          if (delta < p.band_mm && other > 0 && other != k) {
            const double x = delta / p.band_mm;
            const double f = p.smoothstep ? 1.0 - x * x * (3 - 2 * x) : 1.0 - x;
            wk += (0.5 * (w[static_cast<size_t>(k)] + w[static_cast<size_t>(other)]) - wk) * f;
          }
        }
        out.g.data[static_cast<size_t>(v)] =
            static_cast<float>(s * wk * std::min<double>(dist[static_cast<size_t>(v)], limit));
        out.nearest.data[static_cast<size_t>(v)] = k;
      }
    });
  }

  // Blood deeper than the band limit has no closest triangle: give it the compartment of the
  // nearest labelled voxel (breadth-first, 6-neighbours, seeds in index order: deterministic),
  // so every blood tetrahedron gets a compartment.
  void fill_deep_blood(DistanceVolume& out) const {
    {
      // Only labelled voxels next to unlabelled blood can claim anything: start from those.
      const auto open_neighbour = [&](int64_t i, int64_t j, int64_t k) {
        const int64_t nb[6][3] = {{i - 1, j, k}, {i + 1, j, k}, {i, j - 1, k},
                                  {i, j + 1, k}, {i, j, k - 1}, {i, j, k + 1}};
        for (const auto& q : nb) {
          if (q[0] < 0 || q[1] < 0 || q[2] < 0 || q[0] >= g.size[0] || q[1] >= g.size[1] || q[2] >= g.size[2]) continue;
          const auto u = static_cast<size_t>(g.index(q[0], q[1], q[2]));
          if (inside[u] && out.nearest.data[u] <= 0) return true;
        }
        return false;
      };
      std::vector<std::vector<int64_t>> front(static_cast<size_t>(g.size[2]));
      parallel_for(static_cast<long>(g.size[2]), 1, [&](long k0, long k1) {
        for (int64_t k = k0; k < k1; ++k)
          for (int64_t j = 0; j < g.size[1]; ++j)
            for (int64_t i = 0; i < g.size[0]; ++i) {
              const int64_t v = g.index(i, j, k);
              if (out.nearest.data[static_cast<size_t>(v)] > 0 && open_neighbour(i, j, k))
                front[static_cast<size_t>(k)].push_back(v);
            }
      });
      std::vector<int64_t> queue;
      for (const auto& f : front) queue.insert(queue.end(), f.begin(), f.end());
      for (size_t head = 0; head < queue.size(); ++head) {
        const int64_t v = queue[head];
        const int64_t i = v % g.size[0], j = (v / g.size[0]) % g.size[1], k = v / (g.size[0] * g.size[1]);
        const int64_t nb[6][3] = {{i - 1, j, k}, {i + 1, j, k}, {i, j - 1, k},
                                  {i, j + 1, k}, {i, j, k - 1}, {i, j, k + 1}};
        for (const auto& q : nb) {
          if (q[0] < 0 || q[1] < 0 || q[2] < 0 || q[0] >= g.size[0] || q[1] >= g.size[1] || q[2] >= g.size[2]) continue;
          const int64_t u = g.index(q[0], q[1], q[2]);
          if (!inside[static_cast<size_t>(u)] || out.nearest.data[static_cast<size_t>(u)] > 0) continue;
          out.nearest.data[static_cast<size_t>(u)] = out.nearest.data[static_cast<size_t>(v)];
          queue.push_back(u);
        }
      }
    }
  }
};

}  // namespace

DistanceVolume generalized_distance(const SurfaceMesh& S, const LabelMap& blood, const OffsetParams& p) {
  OffsetField x(S, p);
  parallel_invoke([&] { x.wall_work(); },
                  [&] {
                    x.seed();
                    x.propagate();
                  });
  x.refine();
  x.sign(blood);
  if (p.band_mm > 0) x.check_band();
  DistanceVolume out;
  out.iso = p.iso;
  out.band_limit = x.limit;
  out.g = Volume(x.g);
  out.nearest = LabelMap(x.g);
  x.field(out);
  x.fill_deep_blood(out);
  return out;
}

void float_exact_grid(DistanceVolume& d) {
  // Stored through a volatile: GCC 12.2 at -O2 drops the rounding of two of three components
  // when Vec3{float(x), float(y), float(z)} is vectorized (seen in its assembly).
  const auto f32 = [](double v) {
    volatile float f = static_cast<float>(v);
    return static_cast<double>(f);
  };
  for (Grid* gr : {&d.g.grid, &d.nearest.grid}) {
    gr->origin = {f32(gr->origin.x), f32(gr->origin.y), f32(gr->origin.z)};
    gr->spacing = {f32(gr->spacing.x), f32(gr->spacing.y), f32(gr->spacing.z)};
  }
}

std::array<double, 16> interval_volume_per_label(const DistanceVolume& d, double a, double b, int s) {
  const Grid& G = d.g.grid;
  const auto& n = G.size;
  if (n[0] < 2 || n[1] < 2 || n[2] < 2 || s < 1) return {};
  const double cell = G.voxel_volume(), sub = cell / (double(s) * s * s);
  std::vector<std::array<double, 16>> per_k(static_cast<size_t>(n[2] - 1));
  const auto lab = [&](int64_t i, int64_t j, int64_t k) {
    const int16_t l = d.nearest.at(i, j, k);
    return static_cast<size_t>(is_compartment(l) ? static_cast<int>(l) : static_cast<int>(kMyocardium));
  };
  parallel_for(static_cast<long>(n[2] - 1), 1, [&](long k0, long k1) {
    for (int64_t k = k0; k < k1; ++k) {
      auto& acc = per_k[static_cast<size_t>(k)];
      acc.fill(0.0);
      for (int64_t j = 0; j + 1 < n[1]; ++j)
        for (int64_t i = 0; i + 1 < n[0]; ++i) {
          float c[8];
          float lo = 1e30f, hi = -1e30f;
          for (int q = 0; q < 8; ++q) {
            c[q] = d.g.at(i + (q & 1), j + ((q >> 1) & 1), k + ((q >> 2) & 1));
            lo = std::min(lo, c[q]);
            hi = std::max(hi, c[q]);
          }
          if (hi < a || lo > b) continue;
          if (lo >= a && hi <= b) {  // the whole cell: each octant to its corner's label
            for (int q = 0; q < 8; ++q) acc[lab(i + (q & 1), j + ((q >> 1) & 1), k + ((q >> 2) & 1))] += cell / 8;
            continue;
          }
          for (int z = 0; z < s; ++z)
            for (int y = 0; y < s; ++y)
              for (int x = 0; x < s; ++x) {
                const double u = (x + 0.5) / s, v = (y + 0.5) / s, w = (z + 0.5) / s;
                const double g = (1 - w) * ((1 - v) * ((1 - u) * c[0] + u * c[1]) + v * ((1 - u) * c[2] + u * c[3])) +
                                 w * ((1 - v) * ((1 - u) * c[4] + u * c[5]) + v * ((1 - u) * c[6] + u * c[7]));
                if (g < a || g > b) continue;
                acc[lab(i + (u >= 0.5), j + (v >= 0.5), k + (w >= 0.5))] += sub;
              }
        }
    }
  });
  std::array<double, 16> out{};
  for (const auto& acc : per_k)
    for (size_t l = 0; l < 16; ++l) out[l] += acc[l];
  return out;
}

SurfaceMesh outer_wall(const DistanceVolume& d) {
  Volume neg = d.g;
  for (auto& x : neg.data) x = -x;
  SurfaceMesh s = extract_surface(neg, -d.iso);
  label_by_nearest(s, d);
  return s;
}

void label_by_nearest(SurfaceMesh& s, const DistanceVolume& d) {
  s.labels.resize(s.triangles.size());
  for (size_t t = 0; t < s.triangles.size(); ++t) {
    const auto& T = s.triangles[t];
    const Vec3 c = (s.vertices[static_cast<size_t>(T[0])] + s.vertices[static_cast<size_t>(T[1])] +
                    s.vertices[static_cast<size_t>(T[2])]) /
                   3.0;
    s.labels[t] = d.nearest.at_point(c);
  }
}

std::array<ThicknessStats, 7> wall_thickness(const SurfaceMesh& S, const DistanceVolume& d, const OffsetParams& p) {
  std::array<std::vector<double>, 7> samples;
  const std::vector<double> vdist =
      p.band_mm > 0 ? interface_geodesic_distance(S, kInterfaceReach * p.band_mm) : std::vector<double>{};
  const Field gf = grid_field(d.g);
  std::vector<int16_t> vlabel(S.vertices.size(), 0);
  for (size_t t = 0; t < S.triangles.size(); ++t)
    for (int32_t v : S.triangles[t]) vlabel[static_cast<size_t>(v)] = static_cast<int16_t>(S.labels[t]);
  const std::vector<Vec3> normals = S.normals.size() == S.vertices.size() ? S.normals : vertex_normals(S);
  const double h = d.g.grid.spacing.x;
  for (size_t v = 0; v < S.vertices.size(); ++v) {
    const int16_t l = vlabel[v];
    if (l <= 0) continue;
    if (p.band_mm > 0 && !(vdist[v] > 1.5 * p.band_mm)) continue;
    const double t = p.thickness_mm[static_cast<size_t>(l)];
    double prev_s = 0, prev_g = gf.f(S.vertices[v]);
    for (double s = 0.25 * h; s < 3 * t + 4 * h; s += 0.25 * h) {
      const double gv = gf.f(S.vertices[v] + normals[v] * s);
      if (gv >= d.iso) {
        const double frac = (d.iso - prev_g) / (gv - prev_g);
        // Count it only where the outer wall still belongs to this compartment.
        const Vec3 at = S.vertices[v] + normals[v] * (prev_s + frac * (s - prev_s));
        if (d.nearest.at_point_or(at, 0) == l) samples[static_cast<size_t>(l)].push_back(prev_s + frac * (s - prev_s));
        break;
      }
      if (gv < prev_g - 1e-6 && s > h) break;  // ran into another lumen
      prev_s = s;
      prev_g = gv;
    }
  }
  std::array<ThicknessStats, 7> out{};
  for (int l = 1; l <= 6; ++l) {
    auto& x = samples[static_cast<size_t>(l)];
    if (x.empty()) continue;
    std::sort(x.begin(), x.end());
    double sum = 0;
    for (double y : x) sum += y;
    out[static_cast<size_t>(l)] = {sum / static_cast<double>(x.size()), x[x.size() * 5 / 100],
                                   x[std::min(x.size() - 1, x.size() * 95 / 100)], static_cast<int64_t>(x.size())};
  }
  return out;
}

}  // namespace heartmesh
