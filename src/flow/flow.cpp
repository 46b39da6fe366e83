// The flow complex: CGAL's Delaunay triangulation of the samples, made canonical (sorted plain
// arrays) so the rest of heartmesh never sees CGAL, then the flow relation by exact predicates,
// maxima, in/out marks, stable manifolds and the saddle graph.
#include "heartmesh/flow.h"

#include <atomic>

#include <CGAL/Delaunay_triangulation_3.h>
#include <CGAL/Delaunay_triangulation_cell_base_3.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Triangulation_cell_base_with_info_3.h>
#include <CGAL/Triangulation_vertex_base_with_info_3.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <numeric>

#include "core/parallel_sort.h"
#include "heartmesh/error.h"
#include "heartmesh/parallel.h"

namespace heartmesh {
namespace {

using K = CGAL::Exact_predicates_inexact_constructions_kernel;
using Point = K::Point_3;
using Vb = CGAL::Triangulation_vertex_base_with_info_3<int32_t, K>;
using Cb = CGAL::Triangulation_cell_base_with_info_3<int32_t, K, CGAL::Delaunay_triangulation_cell_base_3<K>>;
using TdsPar = CGAL::Triangulation_data_structure_3<Vb, Cb, CGAL::Parallel_tag>;
using DtPar = CGAL::Delaunay_triangulation_3<K, TdsPar>;
using TdsSeq = CGAL::Triangulation_data_structure_3<Vb, Cb, CGAL::Sequential_tag>;
using DtSeq = CGAL::Delaunay_triangulation_3<K, TdsSeq>;

Point P(const Vec3& v) { return {v.x, v.y, v.z}; }

/// Distinct samples with averaged normals, in lexicographic order of position.
void distinct_samples(const SurfaceMesh& s, std::vector<Vec3>& pts, std::vector<Vec3>& nrm) {
  // Sorted by value (position, then index: a total order, so the parallel sort, and the order in
  // which equal samples' normals are summed, do not depend on the threads).
  struct Keyed {
    Vec3 p;
    int32_t i;
    bool operator<(const Keyed& o) const { return std::tie(p.x, p.y, p.z, i) < std::tie(o.p.x, o.p.y, o.p.z, o.i); }
  };
  std::vector<Keyed> order(s.vertices.size());
  parallel_for(static_cast<long>(order.size()), 1 << 14, [&](long b, long e) {
    for (long i = b; i < e; ++i)
      order[static_cast<size_t>(i)] = {s.vertices[static_cast<size_t>(i)], static_cast<int32_t>(i)};
  });
  sort_in_parallel(order.begin(), order.end());
  pts.reserve(order.size());
  nrm.reserve(order.size());
  for (size_t i = 0; i < order.size();) {
    size_t j = i;
    Vec3 n{};
    const Vec3& p = order[i].p;
    while (j < order.size() && order[j].p.x == p.x && order[j].p.y == p.y && order[j].p.z == p.z) {
      n += s.normals[static_cast<size_t>(order[j].i)];
      ++j;
    }
    pts.push_back(p);
    nrm.push_back(normalized(n));
    i = j;
  }
}

/// Spreads the low 21 bits of x to every third bit (for a 63-bit Morton key).
uint64_t spread_bits(uint64_t x) {
  x &= 0x1fffff;
  x = (x | x << 32) & 0x1f00000000ffffULL;
  x = (x | x << 16) & 0x1f0000ff0000ffULL;
  x = (x | x << 8) & 0x100f00f00f00f00fULL;
  x = (x | x << 4) & 0x10c30c30c30c30c3ULL;
  x = (x | x << 2) & 0x1249249249249249ULL;
  return x;
}

/// Renumbers the samples along a Z-order (Morton) curve of their positions, so that the
/// tetrahedra, sorted by their smallest vertex, are numbered coherently in space and every pass
/// over them (flow relation, stable manifolds, saddles) finds its neighbours in cache. Samples
/// with equal keys (within one cell of the 2^21 grid) keep their lexicographic order.
void morton_order(std::vector<Vec3>& pts, std::vector<Vec3>& nrm) {
  Vec3 lo = pts[0], hi = pts[0];
  for (const Vec3& p : pts) {
    lo = {std::min(lo.x, p.x), std::min(lo.y, p.y), std::min(lo.z, p.z)};
    hi = {std::max(hi.x, p.x), std::max(hi.y, p.y), std::max(hi.z, p.z)};
  }
  const double extent = std::max({hi.x - lo.x, hi.y - lo.y, hi.z - lo.z, 1e-300});
  const double scale = double((1 << 21) - 1) / extent;
  std::vector<std::pair<uint64_t, int32_t>> key(pts.size());
  parallel_for(static_cast<long>(pts.size()), 1 << 14, [&](long b, long e) {
    for (long i = b; i < e; ++i) {
      const Vec3 q = (pts[static_cast<size_t>(i)] - lo) * scale;
      key[static_cast<size_t>(i)] = {spread_bits(static_cast<uint64_t>(q.x)) |
                                         spread_bits(static_cast<uint64_t>(q.y)) << 1 |
                                         spread_bits(static_cast<uint64_t>(q.z)) << 2,
                                     static_cast<int32_t>(i)};
    }
  });
  sort_in_parallel(key.begin(), key.end());
  std::vector<Vec3> p2(pts.size()), n2(pts.size());
  for (size_t i = 0; i < key.size(); ++i) {
    p2[i] = pts[static_cast<size_t>(key[i].second)];
    n2[i] = nrm[static_cast<size_t>(key[i].second)];
  }
  pts.swap(p2);
  nrm.swap(n2);
}

/// The rank of each key in the lexicographic order of distinct keys (sorted vertex ids: key[0] is
/// the smallest): a counting sort by the smallest vertex, then each bucket (a few tetrahedra) by
/// the rest. The unique sorted order whatever the input order and the threads; on 2.5 M
/// tetrahedra about twice as fast as a parallel comparison sort of the keys.
std::vector<int32_t> lexicographic_rank(const std::vector<std::array<int32_t, 4>>& key, size_t vertex_count) {
  std::vector<int32_t> start(vertex_count + 1, 0);
  parallel_for(static_cast<long>(key.size()), 1 << 16, [&](long b, long e) {
    for (long t = b; t < e; ++t)
      std::atomic_ref<int32_t>(start[static_cast<size_t>(key[static_cast<size_t>(t)][0]) + 1])
          .fetch_add(1, std::memory_order_relaxed);
  });
  std::partial_sum(start.begin(), start.end(), start.begin());
  std::vector<int32_t> cursor(start.begin(), start.end() - 1), member(key.size()), rank(key.size());
  parallel_for(static_cast<long>(key.size()), 1 << 16, [&](long b, long e) {
    for (long t = b; t < e; ++t)
      member[static_cast<size_t>(std::atomic_ref<int32_t>(cursor[static_cast<size_t>(key[static_cast<size_t>(t)][0])])
                                     .fetch_add(1, std::memory_order_relaxed))] = static_cast<int32_t>(t);
  });
  parallel_for(static_cast<long>(vertex_count), 1 << 12, [&](long b, long e) {
    for (long v = b; v < e; ++v) {
      const auto lo = member.begin() + start[static_cast<size_t>(v)],
                 hi = member.begin() + start[static_cast<size_t>(v) + 1];
      std::sort(lo, hi,
                [&](int32_t x, int32_t y) { return key[static_cast<size_t>(x)] < key[static_cast<size_t>(y)]; });
      for (auto it = lo; it != hi; ++it) rank[static_cast<size_t>(*it)] = static_cast<int32_t>(it - member.begin());
    }
  });
  return rank;
}

template <class Dt>
void extract_tets(Dt& dt, FlowComplex& fc) {
  const size_t nv = fc.points.size();
  std::vector<typename Dt::Cell_handle> cells;
  cells.reserve(dt.number_of_finite_cells());
  for (auto c = dt.finite_cells_begin(); c != dt.finite_cells_end(); ++c) cells.push_back(c);
  // Canonical vertex order in each tetrahedron: smallest id first, positive orientation. Keys
  // are unique (distinct tetrahedra), so their sorted order does not depend on threads.
  std::vector<std::array<int32_t, 4>> key(cells.size());
  std::vector<std::array<int8_t, 4>> local(cells.size());  // canonical slot -> CGAL index
  parallel_for(static_cast<long>(cells.size()), 4096, [&](long b, long e) {
    for (long t = b; t < e; ++t) {
      std::array<std::pair<int32_t, int8_t>, 4> v;
      for (int i = 0; i < 4; ++i)
        v[static_cast<size_t>(i)] = {cells[static_cast<size_t>(t)]->vertex(i)->info(), static_cast<int8_t>(i)};
      std::sort(v.begin(), v.end());
      // Sorting permutes CGAL's positively oriented order; an odd permutation flips orientation:
      // then swap the last two to restore it.
      int inversions = 0;
      for (int i = 0; i < 4; ++i)
        for (int j = i + 1; j < 4; ++j)
          inversions += v[static_cast<size_t>(i)].second > v[static_cast<size_t>(j)].second;
      if (inversions & 1) std::swap(v[2], v[3]);
      for (int i = 0; i < 4; ++i) {
        key[static_cast<size_t>(t)][static_cast<size_t>(i)] = v[static_cast<size_t>(i)].first;
        local[static_cast<size_t>(t)][static_cast<size_t>(i)] = v[static_cast<size_t>(i)].second;
      }
    }
  });
  // Canonical index into every finite cell, -1 into the infinite ones (so a neighbour is one
  // load, no is_infinite test); then each cell, in CGAL's memory order, writes its row.
  const std::vector<int32_t> rank = lexicographic_rank(key, nv);
  fc.tets.resize(cells.size());
  parallel_for(static_cast<long>(cells.size()), 1 << 14, [&](long b, long e) {
    for (long c = b; c < e; ++c) {
      cells[static_cast<size_t>(c)]->info() = rank[static_cast<size_t>(c)];
      fc.tets[static_cast<size_t>(rank[static_cast<size_t>(c)])] = key[static_cast<size_t>(c)];
    }
  });
  std::vector<std::array<int32_t, 4>>().swap(key);
  {
    std::vector<typename Dt::Cell_handle> hull;
    dt.incident_cells(dt.infinite_vertex(), std::back_inserter(hull));
    for (auto h : hull) h->info() = -1;
  }
  fc.neighbors.resize(cells.size());
  parallel_for(static_cast<long>(cells.size()), 4096, [&](long b, long e) {
    for (long c = b; c < e; ++c) {
      const auto& cell = cells[static_cast<size_t>(c)];
      auto& row = fc.neighbors[static_cast<size_t>(rank[static_cast<size_t>(c)])];
      for (int i = 0; i < 4; ++i)
        row[static_cast<size_t>(i)] = cell->neighbor(local[static_cast<size_t>(c)][static_cast<size_t>(i)])->info();
    }
  });
}

}  // namespace

bool flows_across(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& v) {
  // A floating-point filter first (Epick has no static filter for this predicate, so every call
  // paid for interval arithmetic). With p = a - c, q = b - c, n = p x q, d = v - c, the centre of
  // the diametral ball of abc is c + (|p|^2 (q x n) + |q|^2 (n x p)) / (2 |n|^2), and v lies
  // inside it iff E = |d|^2 |n|^2 - d . (|p|^2 (q x n) + |q|^2 (n x p)) < 0. E is a polynomial
  // of degree 6 in the differences; evaluated in double, its error is below k u Eabs, where
  // Eabs evaluates the same expression with every term's absolute value (k about 20, u = 2^-53).
  // Only a sign certain by a factor of 50 over that bound is taken; the rest (near-cospherical
  // or degenerate samples, common on grid-aligned surfaces) goes to CGAL's exact predicate.
  const Vec3 p = a - c, q = b - c, d = v - c;
  const Vec3 n = cross(p, q);
  const Vec3 N{std::abs(p.y * q.z) + std::abs(p.z * q.y), std::abs(p.z * q.x) + std::abs(p.x * q.z),
               std::abs(p.x * q.y) + std::abs(p.y * q.x)};
  const double p2 = norm2(p), q2 = norm2(q), d2 = norm2(d);
  const Vec3 qn = cross(q, n), np = cross(n, p);
  const Vec3 QN{std::abs(q.y) * N.z + std::abs(q.z) * N.y, std::abs(q.z) * N.x + std::abs(q.x) * N.z,
                std::abs(q.x) * N.y + std::abs(q.y) * N.x};
  const Vec3 NP{N.y * std::abs(p.z) + N.z * std::abs(p.y), N.z * std::abs(p.x) + N.x * std::abs(p.z),
                N.x * std::abs(p.y) + N.y * std::abs(p.x)};
  const Vec3 S = p2 * qn + q2 * np, SA = p2 * QN + q2 * NP;
  const double E = d2 * norm2(n) - dot(d, S);
  const double Eabs = d2 * norm2(N) + std::abs(d.x) * SA.x + std::abs(d.y) * SA.y + std::abs(d.z) * SA.z;
  if (std::abs(E) > 1e-13 * Eabs) return E < 0;
  static const K::Side_of_bounded_sphere_3 side = K().side_of_bounded_sphere_3_object();
  return side(P(a), P(b), P(c), P(v)) == CGAL::ON_BOUNDED_SIDE;
}

SurfaceMesh labelled_faces(const FlowComplex& fc, const std::vector<int16_t>& value, FaceRule rule,
                           std::vector<int32_t>* face_tet) {
  SurfaceMesh m;
  if (face_tet) face_tet->clear();
  std::vector<int32_t> remap(fc.points.size(), -1);
  for (size_t t = 0; t < fc.tets.size(); ++t) {
    const int16_t v = value[t];
    if (v <= 0) continue;
    for (int i = 0; i < 4; ++i) {
      const int32_t s = fc.neighbors[t][static_cast<size_t>(i)];
      const int16_t other = s >= 0 ? value[static_cast<size_t>(s)] : int16_t(0);
      if (rule == FaceRule::DifferentValue ? other == v : other > 0) continue;
      std::array<int32_t, 3> tri{};
      for (int k = 0; k < 3; ++k) {
        const int32_t pv = fc.tets[t][static_cast<size_t>(kTetFace[i][k])];
        auto& r = remap[static_cast<size_t>(pv)];
        if (r < 0) {
          r = static_cast<int32_t>(m.vertices.size());
          m.vertices.push_back(fc.points[static_cast<size_t>(pv)]);
        }
        tri[static_cast<size_t>(k)] = r;
      }
      m.triangles.push_back(tri);
      m.labels.push_back(v);
      if (face_tet) face_tet->push_back(static_cast<int32_t>(t));
    }
  }
  m.normals = vertex_normals(m);
  return m;
}

double smallest_enclosing_radius(const Vec3& a, const Vec3& b, const Vec3& c) {
  const double ab = norm2(b - a), bc = norm2(c - b), ca = norm2(a - c);
  const double longest = std::max({ab, bc, ca});
  if (2 * longest >= ab + bc + ca) return 0.5 * std::sqrt(longest);  // right or obtuse
  const double area2 = norm(cross(b - a, c - a));                    // twice the area
  return std::sqrt(ab * bc * ca) / (2.0 * area2);
}

namespace {

/// The Delaunay tetrahedra of fc.points (in parallel when there are threads); throws InvalidInput
/// when the samples span no volume.
void delaunay_tetrahedra(FlowComplex& fc, const FlowParams& params) {
  std::vector<std::pair<Point, int32_t>> input(fc.points.size());
  for (size_t i = 0; i < input.size(); ++i) input[i] = {P(fc.points[i]), static_cast<int32_t>(i)};
  int dim = 0;
#ifdef HEARTMESH_TSAN
  // CGAL's parallel insertion runs on TBB's scheduler, invisible to ThreadSanitizer (parallel.cpp).
  constexpr bool kCgalParallel = false;
#else
  constexpr bool kCgalParallel = true;
#endif
  if (kCgalParallel && params.parallel && thread_count() > 1) {
    CGAL::Bbox_3 box;
    for (const auto& p : input) box += p.first.bbox();
    DtPar::Lock_data_structure locks(box, 50);
    DtPar dt(input.begin(), input.end(), &locks);
    dim = dt.dimension();
    if (dim == 3) extract_tets(dt, fc);
  } else {
    DtSeq dt(input.begin(), input.end());
    dim = dt.dimension();
    if (dim == 3) extract_tets(dt, fc);
  }
  if (dim < 3) throw InvalidInput("all surface samples are coplanar (or collinear): no tetrahedra");
}

/// Per tetrahedron, what the flow needs besides the complex: its circumcentre and which
/// neighbours flow into it.
struct FlowRelation {
  std::vector<Vec3> centers;
  std::vector<uint8_t> incoming;
};

// Flow relation, circumradius and volume per tetrahedron.
FlowRelation flow_relation(FlowComplex& fc) {
  FlowRelation fr;
  const size_t nt = fc.tets.size();
  fc.flows.assign(nt, 0);
  fc.circumradius.resize(nt);
  fc.volume.resize(nt);
  std::vector<Vec3>& centers = fr.centers;
  centers.resize(nt);
  // Per tetrahedron, which neighbours flow into it (bit i: neighbour i), set by the neighbour
  // that flows (an atomic OR: the result does not depend on the order), so the serial collection
  // of stable manifolds below reads one byte instead of searching each neighbour's faces.
  std::vector<uint8_t>& incoming = fr.incoming;
  incoming.assign(nt, 0);
  parallel_for(static_cast<long>(nt), 4096, [&](long b, long e) {
    for (long t = b; t < e; ++t) {
      const auto& T = fc.tets[static_cast<size_t>(t)];
      const Vec3* p[4];
      for (int i = 0; i < 4; ++i) p[i] = &fc.points[static_cast<size_t>(T[static_cast<size_t>(i)])];
      uint8_t f = 0;
      for (int i = 0; i < 4; ++i)
        if (flows_across(*p[(i + 1) % 4], *p[(i + 2) % 4], *p[(i + 3) % 4], *p[i])) f |= static_cast<uint8_t>(1 << i);
      fc.flows[static_cast<size_t>(t)] = f;
      for (int i = 0; i < 4; ++i) {
        const int32_t s = fc.neighbors[static_cast<size_t>(t)][static_cast<size_t>(i)];
        if (!(f >> i & 1) || s < 0) continue;
        const auto& nb = fc.neighbors[static_cast<size_t>(s)];
        for (int j = 0; j < 4; ++j)
          if (nb[static_cast<size_t>(j)] == t) {
            std::atomic_ref<uint8_t>(incoming[static_cast<size_t>(s)])
                .fetch_or(static_cast<uint8_t>(1 << j), std::memory_order_relaxed);
            break;
          }
      }
      centers[static_cast<size_t>(t)] = circumcentre(*p[0], *p[1], *p[2], *p[3]);
      fc.circumradius[static_cast<size_t>(t)] = norm(centers[static_cast<size_t>(t)] - *p[0]);
      fc.volume[static_cast<size_t>(t)] = dot(*p[1] - *p[0], cross(*p[2] - *p[0], *p[3] - *p[0])) / 6.0;
    }
  });

  return fr;
}

// Maxima, by h descending.
void find_maxima(FlowComplex& fc, const std::vector<Vec3>& centers) {
  const size_t nt = fc.tets.size();
  for (size_t t = 0; t < nt; ++t)
    if (fc.flows[t] == 0) {
      FlowComplex::Maximum m;
      m.tet = static_cast<int32_t>(t);
      m.h = fc.circumradius[t];
      m.center = centers[t];
      m.in = true;
      for (int i = 0; i < 4; ++i) {
        const auto v = static_cast<size_t>(fc.tets[t][static_cast<size_t>(i)]);
        if (dot(fc.normals[v], fc.points[v] - m.center) < 0) m.in = false;
      }
      fc.maxima.push_back(m);
    }
  std::sort(fc.maxima.begin(), fc.maxima.end(),
            [](const auto& a, const auto& b) { return a.h != b.h ? a.h > b.h : a.tet < b.tet; });
}

// Stable manifolds: collect backwards along the flow, higher maxima first (serial: the first
// maximum to reach a tetrahedron takes it). The walk only records each manifold's tetrahedra,
// contiguously in visiting order; their sums are then taken per manifold in parallel, in that
// same order (so the figures do not depend on the threads).
void stable_manifolds(FlowComplex& fc, const std::vector<uint8_t>& incoming) {
  const size_t nt = fc.tets.size();
  fc.manifold.assign(nt, -1);
  std::vector<int32_t> stack, order;
  order.reserve(nt);
  std::vector<size_t> first(fc.maxima.size() + 1, 0);
  for (size_t m = 0; m < fc.maxima.size(); ++m) {
    first[m] = order.size();
    const int32_t top = fc.maxima[m].tet;
    fc.manifold[static_cast<size_t>(top)] = static_cast<int32_t>(m);
    stack.assign(1, top);
    while (!stack.empty()) {
      const int32_t tau = stack.back();
      stack.pop_back();
      order.push_back(tau);
      const uint8_t in = incoming[static_cast<size_t>(tau)];
      for (int i = 0; i < 4; ++i) {
        if (!(in >> i & 1)) continue;
        const int32_t s = fc.neighbors[static_cast<size_t>(tau)][static_cast<size_t>(i)];
        if (fc.manifold[static_cast<size_t>(s)] >= 0) continue;
        fc.manifold[static_cast<size_t>(s)] = static_cast<int32_t>(m);
        stack.push_back(s);
      }
    }
  }
  first[fc.maxima.size()] = order.size();
  parallel_for(static_cast<long>(fc.maxima.size()), 64, [&](long b, long e) {
    for (long m = b; m < e; ++m) {
      auto& M = fc.maxima[static_cast<size_t>(m)];
      Vec3 wsum{};
      for (size_t k = first[static_cast<size_t>(m)]; k < first[static_cast<size_t>(m) + 1]; ++k) {
        const auto tau = static_cast<size_t>(order[k]);
        const double vol = fc.volume[tau];
        M.volume += vol;
        ++M.tet_count;
        const auto& T = fc.tets[tau];
        const Vec3 tc = (fc.points[static_cast<size_t>(T[0])] + fc.points[static_cast<size_t>(T[1])] +
                         fc.points[static_cast<size_t>(T[2])] + fc.points[static_cast<size_t>(T[3])]) *
                        0.25;
        wsum += tc * vol;
        for (int r = 0; r < 3; ++r)
          for (int c = 0; c < 3; ++c) M.moment(r, c) += vol * tc[r] * tc[c];
      }
      M.centroid = M.volume > 0 ? wsum / M.volume : M.center;
    }
  });
}

// Saddle graph between in-manifolds: each chunk of tetrahedra lists its faces between two
// in-manifolds, and the lists are joined in chunk order (the serial order).
void saddle_graph(FlowComplex& fc) {
  const size_t nt = fc.tets.size();
  constexpr long kChunk = 1 << 15;
  const long chunks = (static_cast<long>(nt) + kChunk - 1) / kChunk;
  std::vector<std::vector<FlowComplex::Saddle>> found(static_cast<size_t>(chunks));
  parallel_for(chunks, 1, [&](long cb, long ce) {
    for (long ch = cb; ch < ce; ++ch) {
      auto& out = found[static_cast<size_t>(ch)];
      const size_t end = std::min(nt, static_cast<size_t>((ch + 1) * kChunk));
      for (size_t t = static_cast<size_t>(ch * kChunk); t < end; ++t) {
        const int32_t a = fc.manifold[t];
        if (a < 0 || !fc.maxima[static_cast<size_t>(a)].in) continue;
        for (int i = 0; i < 4; ++i) {
          const int32_t s = fc.neighbors[t][static_cast<size_t>(i)];
          if (s < static_cast<int32_t>(t)) continue;  // each interior face once (and skip the hull)
          const int32_t b = fc.manifold[static_cast<size_t>(s)];
          if (b < 0 || b == a || !fc.maxima[static_cast<size_t>(b)].in) continue;
          const auto& T = fc.tets[t];
          const Vec3& p0 = fc.points[static_cast<size_t>(T[static_cast<size_t>((i + 1) % 4)])];
          const Vec3& p1 = fc.points[static_cast<size_t>(T[static_cast<size_t>((i + 2) % 4)])];
          const Vec3& p2 = fc.points[static_cast<size_t>(T[static_cast<size_t>((i + 3) % 4)])];
          out.push_back({std::min(a, b), std::max(a, b), smallest_enclosing_radius(p0, p1, p2), (p0 + p1 + p2) / 3.0});
        }
      }
    }
  });
  std::vector<FlowComplex::Saddle> pairs;
  {
    size_t total = 0;
    for (const auto& f : found) total += f.size();
    pairs.reserve(total);
    for (const auto& f : found) pairs.insert(pairs.end(), f.begin(), f.end());
  }
  std::sort(pairs.begin(), pairs.end(),
            [](const auto& x, const auto& y) { return std::tie(x.a, x.b, y.h) < std::tie(y.a, y.b, x.h); });
  for (size_t i = 0; i < pairs.size(); ++i)
    if (i == 0 || pairs[i].a != pairs[i - 1].a || pairs[i].b != pairs[i - 1].b) fc.saddles.push_back(pairs[i]);
  std::sort(fc.saddles.begin(), fc.saddles.end(), [](const auto& x, const auto& y) {
    return x.h != y.h ? x.h > y.h : std::tie(x.a, x.b) < std::tie(y.a, y.b);
  });
}

}  // namespace

FlowComplex build_flow(const SurfaceMesh& surface, const FlowParams& params, FlowTimings* timings) {
  if (surface.vertices.empty()) throw InvalidInput("empty surface: no samples for the Delaunay triangulation");
  if (surface.normals.size() != surface.vertices.size())
    throw InvalidInput("surface samples have no normals (the in/out test needs outward normals)");
  FlowComplex fc;
  distinct_samples(surface, fc.points, fc.normals);
  if (fc.points.size() < 8)
    throw InvalidInput("surface too small: " + std::to_string(fc.points.size()) +
                       " distinct samples (need at least 8)");
  morton_order(fc.points, fc.normals);
  const auto t0 = std::chrono::steady_clock::now();
  delaunay_tetrahedra(fc, params);
  const auto t1 = std::chrono::steady_clock::now();
  const FlowRelation fr = flow_relation(fc);
  find_maxima(fc, fr.centers);
  const auto t2 = std::chrono::steady_clock::now();
  stable_manifolds(fc, fr.incoming);
  saddle_graph(fc);
  const auto t3 = std::chrono::steady_clock::now();
  if (timings) {
    timings->delaunay = std::chrono::duration<double>(t1 - t0).count();
    timings->flow = std::chrono::duration<double>(t2 - t1).count();
    timings->manifolds = std::chrono::duration<double>(t3 - t2).count();
  }
  return fc;
}

}  // namespace heartmesh
