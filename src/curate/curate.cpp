#include "heartmesh/curate.h"
#include "core/union_find.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>
#include <map>
#include <numeric>

#include "heartmesh/error.h"
#include "heartmesh/parallel.h"

namespace heartmesh {

bool should_merge(double hmax_a, double hmax_b, double saddle_h, double rho) {
  return std::max(hmax_a, hmax_b) <= rho * saddle_h;
}

ManifoldHierarchy::ManifoldHierarchy(const FlowComplex& fc, std::vector<char> subset)
    : fc_(fc), subset_(std::move(subset)) {
  if (subset_.empty()) {
    subset_.resize(fc.maxima.size());
    for (size_t m = 0; m < fc.maxima.size(); ++m) subset_[m] = fc.maxima[m].in;
  }
  for (const auto& s : fc.saddles)  // already sorted by h descending
    if (subset_[static_cast<size_t>(s.a)] && subset_[static_cast<size_t>(s.b)]) saddles_.push_back(s);
}

Clustering ManifoldHierarchy::cluster(double rho) const {
  const size_t n = fc_.maxima.size();
  UnionFind uf(n);
  std::vector<double> hmax(n);
  for (size_t m = 0; m < n; ++m) hmax[m] = fc_.maxima[m].h;
  const auto find = [&](int32_t x) { return uf.find(x); };
  // Pairs by decreasing saddle value; each cluster keeps its largest maximum.
  for (const auto& s : saddles_) {
    const int32_t a = find(s.a), b = find(s.b);
    if (a == b || !should_merge(hmax[static_cast<size_t>(a)], hmax[static_cast<size_t>(b)], s.h, rho)) continue;
    const int32_t root = std::min(a, b), child = std::max(a, b);
    uf.link(child, root);
    hmax[static_cast<size_t>(root)] = std::max(hmax[static_cast<size_t>(root)], hmax[static_cast<size_t>(child)]);
  }
  Clustering c;
  c.rho = rho;
  c.cluster_of.assign(n, -1);
  std::map<int32_t, Clustering::Cluster> by_root;
  for (size_t m = 0; m < n; ++m) {
    if (!subset_[m]) continue;
    auto& cl = by_root[find(static_cast<int32_t>(m))];
    const auto& M = fc_.maxima[m];
    cl.members.push_back(static_cast<int32_t>(m));
    cl.centroid += M.centroid * M.volume;
    cl.volume += M.volume;
    cl.tet_count += M.tet_count;
    cl.hmax = std::max(cl.hmax, M.h);
  }
  for (auto& [root, cl] : by_root) {
    if (cl.volume > 0) cl.centroid = cl.centroid / cl.volume;
    c.clusters.push_back(std::move(cl));
  }
  std::sort(c.clusters.begin(), c.clusters.end(), [](const auto& x, const auto& y) {
    return x.volume != y.volume ? x.volume > y.volume : x.members.front() < y.members.front();
  });
  for (size_t k = 0; k < c.clusters.size(); ++k)
    for (int32_t m : c.clusters[k].members) c.cluster_of[static_cast<size_t>(m)] = static_cast<int32_t>(k);
  return c;
}

namespace {

/// rho on a log grid from 1 to 40, 5 % steps.
std::vector<double> rho_grid() {
  std::vector<double> r;
  for (double x = 1.0; x <= 40.0; x *= 1.05) r.push_back(x);
  return r;
}

std::vector<RhoSample> sweep(const ManifoldHierarchy& h, double total_mm3) {
  std::vector<RhoSample> out;
  for (double rho : rho_grid()) {
    const Clustering c = h.cluster(rho);
    RhoSample s{rho, 0, 0, 0};
    for (const auto& cl : c.clusters) s.clusters += cl.volume >= 0.01 * total_mm3;
    if (!c.clusters.empty()) s.largest_ml = c.clusters[0].volume / 1000.0;
    if (c.clusters.size() > 1) s.second_ml = c.clusters[1].volume / 1000.0;
    out.push_back(s);
  }
  return out;
}

}  // namespace

namespace {

/// How many clusters at rho_clean are the heart: the largest, and the second where it is a
/// separate pool of the heart. Where the septa are resolved (fine voxels) the left and right
/// pools are separate components that never merge; the second is a heart half when it holds at
/// least 20 % of the two together (the split's balance rule) and its widest lumen is at least half
/// the first's (a lumen core, as in segmentation step 1: a heart half holds chambers as wide as
/// the other's; clutter and vessels are narrower).
int separate_pools(const Clustering& c) {
  return c.clusters.size() >= 2 && could_be_heart_half(c.clusters[0], c.clusters[1]) ? 2 : 1;
}

/// Great vessels beyond rho_clean: the merge rule compares a passage with the wider of the two
/// clusters' lumens, so a vessel leaving the heart through an opening narrower than the heart's
/// widest chamber / rho_clean stays apart at rho_clean however broadly it opens for its own width
/// (a pulmonary artery's branch past a long trunk). A cluster at rho_clean is kept with the heart
/// when it is a great vessel (its widest lumen at least a quarter of the heart's widest: the
/// pulmonary branches and the aorta are 10-15 mm across against chambers of 40-60) and opens
/// into a kept atom directly through a passage at least half its own widest lumen (a tube's
/// continuation; a neighbour touching the heart through partial volume is joined by a bridge far
/// narrower than itself), and `admitted` does not refuse it (bone). It takes the side of the
/// atom it opens into: it continues that lumen.
void keep_great_vessels(const FlowComplex& fc, Curation& cur, std::vector<char>& kept, const ClusterFilter& admitted) {
  constexpr double kGreatVessel = 0.25, kOpening = 0.5;
  double heart_hmax = 0;
  for (size_t m = 0; m < kept.size(); ++m)
    if (kept[m]) heart_hmax = std::max(heart_hmax, fc.maxima[m].h);
  const Clustering& c = cur.clean;
  // Per cluster not kept: its widest direct opening into a kept atom (saddles run widest first).
  std::vector<int32_t> opens_into(c.clusters.size(), -1);
  for (const auto& s : fc.saddles) {
    const size_t a = static_cast<size_t>(s.a), b = static_cast<size_t>(s.b);
    if (kept[a] == kept[b]) continue;
    const size_t out = kept[a] ? b : a;
    const int32_t k = c.cluster_of[out];
    if (k < 0 || opens_into[static_cast<size_t>(k)] >= 0) continue;
    const auto& cl = c.clusters[static_cast<size_t>(k)];
    if (cl.hmax >= kGreatVessel * heart_hmax && s.h >= kOpening * cl.hmax)
      opens_into[static_cast<size_t>(k)] = kept[a] ? s.a : s.b;
    else
      opens_into[static_cast<size_t>(k)] = -2;  // its widest opening is too narrow
  }
  cur.opens_into.assign(fc.maxima.size(), -1);
  for (size_t k = 0; k < c.clusters.size(); ++k) {
    const int32_t into = opens_into[k];
    if (into < 0 || (admitted && !admitted(c.clusters[k].members))) continue;
    for (int32_t m : c.clusters[k].members) {
      kept[static_cast<size_t>(m)] = 1;
      cur.part[static_cast<size_t>(m)] = cur.part[static_cast<size_t>(into)];
      cur.opens_into[static_cast<size_t>(m)] = into;
    }
    cur.great_vessels_ml += c.clusters[k].volume / 1000.0;
  }
}

}  // namespace

bool could_be_heart_half(const Clustering::Cluster& a, const Clustering::Cluster& b) {
  constexpr double kCoreWidth = 0.5;
  return b.volume >= kSeparatePoolShare * (a.volume + b.volume) && b.hmax >= kCoreWidth * a.hmax;
}

Curation curate(const FlowComplex& fc, const CurateParams& params, const std::vector<char>& excluded,
                const ClusterFilter& vessel_admitted) {
  Curation cur;
  std::vector<char> subset(fc.maxima.size());
  double in_volume = 0;
  for (size_t m = 0; m < fc.maxima.size(); ++m) {
    subset[m] = fc.maxima[m].in && (excluded.empty() || !excluded[m]);
    if (subset[m]) in_volume += fc.maxima[m].volume;
  }
  if (in_volume <= 0) throw EmptyResult("no inside stable manifold: the surface encloses no blood pool");
  const ManifoldHierarchy all(fc, subset);
  cur.swept = subset;
  cur.clean_sweep = sweep(all, in_volume);
  // rho_clean: the start of the final plateau of the largest cluster — the smallest rho from which
  // the largest cluster grows by less than 5 % up to rho = 40 (twice the seed's 20). Below it the
  // heart is still falling apart (chambers, left and right halves joined by thin bridges); above it
  // nothing of weight joins any more.
  if (params.rho_clean) {
    cur.rho_clean = *params.rho_clean;
  } else {
    const auto& S = cur.clean_sweep;
    const double final_ml = S.back().largest_ml;
    cur.rho_clean = S.back().rho;
    for (size_t i = S.size(); i-- > 0;) {
      if (S[i].largest_ml * 1.05 < final_ml) break;
      cur.rho_clean = S[i].rho;
    }
  }
  if (!(cur.rho_clean >= 1.0)) throw InvalidParameter("rho_clean must be >= 1");
  cur.clean = all.cluster(cur.rho_clean);
  cur.kept_clusters = params.keep_clusters ? std::max(1, *params.keep_clusters) : separate_pools(cur.clean);
  const int keep = cur.kept_clusters;
  std::vector<char> kept(fc.maxima.size(), 0);
  for (int k = 0; k < keep && k < static_cast<int>(cur.clean.clusters.size()); ++k)
    for (int32_t m : cur.clean.clusters[static_cast<size_t>(k)].members) kept[static_cast<size_t>(m)] = 1;
  double kept_mm3 = 0;
  for (size_t m = 0; m < kept.size(); ++m)
    if (kept[m]) kept_mm3 += fc.maxima[m].volume;
  const ManifoldHierarchy heart(fc, kept);
  cur.split_sweep = sweep(heart, kept_mm3);
  // rho_split: the most balanced two-part split, i.e. the rho <= rho_clean where the second
  // largest cluster is largest (the larger rho among equals): the step before left and right
  // merge, when each half has gathered its pieces. It must hold at least 20 % of the kept heart.
  // Not "the largest rho with a second part of 20 %": after left and right merge, the LV alone
  // can stay a part of about 20 %, and resampling or noise tips it over the bound, which splits
  // the LV from the rest of the heart (docs/flow-and-curation.md).
  if (params.rho_split) {
    cur.rho_split = *params.rho_split;
  } else {
    cur.rho_split = 0;
    double best = -1;
    for (const auto& s : cur.split_sweep)
      if (s.rho <= cur.rho_clean && s.second_ml >= best) {
        best = s.second_ml;
        cur.rho_split = s.rho;
      }
    if (cur.rho_split == 0 || best * 1000.0 < 0.2 * kept_mm3)
      throw EmptyResult("cannot split the heart into left and right: no rho gives two parts of 20 % each");
  }
  const Clustering split = heart.cluster(cur.rho_split);
  if (split.clusters.size() < 2) throw EmptyResult("the kept heart does not split into two parts at rho_split");
  // Left = further towards patient left and posterior (+x +y in LPS).
  const auto score = [](const Vec3& c) { return c.x + c.y; };
  const bool first_is_left = score(split.clusters[0].centroid) >= score(split.clusters[1].centroid);
  cur.part.assign(fc.maxima.size(), 0);
  for (size_t m = 0; m < kept.size(); ++m) {
    if (!kept[m]) continue;
    const int32_t c = split.cluster_of[m];
    cur.part[m] = c == 0   ? (first_is_left ? kLeftPart : kRightPart)
                  : c == 1 ? (first_is_left ? kRightPart : kLeftPart)
                           : kNeitherPart;
  }
  keep_great_vessels(fc, cur, kept, vessel_admitted);
  for (size_t m = 0; m < kept.size(); ++m) {
    if (!kept[m]) {
      if (fc.maxima[m].in) cur.discarded_ml += fc.maxima[m].volume / 1000.0;
      if (fc.maxima[m].in && !subset[m]) cur.bone_ml += fc.maxima[m].volume / 1000.0;
      continue;
    }
    cur.kept_ml += fc.maxima[m].volume / 1000.0;
    if (cur.part[m] == kLeftPart) cur.left_ml += fc.maxima[m].volume / 1000.0;
    if (cur.part[m] == kRightPart) cur.right_ml += fc.maxima[m].volume / 1000.0;
  }
  return cur;
}

std::vector<SurfaceComponent> surface_components(const SurfaceMesh& s, const Grid& grid,
                                                 std::vector<int32_t>& of_triangle) {
  int32_t count = 0;
  of_triangle = triangle_components(s, &count);
  std::vector<SurfaceComponent> c(static_cast<size_t>(count));
  for (auto& x : c) {
    x.lo = {1e300, 1e300, 1e300};
    x.hi = {-1e300, -1e300, -1e300};
  }
  // Index coordinates: the border planes are q_a = 0 and q_a = size_a - 1 (marching cubes runs
  // between voxel centres), and where a component leaves the scan its open edges lie on them.
  const Mat3 M = grid.index_to_physical();
  const Mat3 Minv = inverse(M);
  std::vector<Vec3> q(s.vertices.size());
  parallel_for(static_cast<long>(q.size()), 1 << 14, [&](long b, long e) {
    for (long i = b; i < e; ++i) q[static_cast<size_t>(i)] = Minv * (s.vertices[static_cast<size_t>(i)] - grid.origin);
  });
  std::vector<std::array<char, 6>> touches(c.size(), {0, 0, 0, 0, 0, 0});  // axis a: 2a low, 2a + 1 high
  std::vector<std::array<double, 6>> flux(c.size(), {0, 0, 0, 0, 0, 0});   // volume by the field (q_a - plane) e_a
  for (size_t t = 0; t < s.triangles.size(); ++t) {
    auto& x = c[static_cast<size_t>(of_triangle[t])];
    ++x.triangles;
    const Vec3* v[3];
    for (int k = 0; k < 3; ++k) {
      const auto i = static_cast<size_t>(s.triangles[t][static_cast<size_t>(k)]);
      v[k] = &q[i];
      for (int a = 0; a < 3; ++a) {
        x.lo[a] = std::min(x.lo[a], s.vertices[i][a]);
        x.hi[a] = std::max(x.hi[a], s.vertices[i][a]);
        const double top = static_cast<double>(grid.size[static_cast<size_t>(a)] - 1);
        if ((*v[k])[a] <= 1e-6) touches[static_cast<size_t>(of_triangle[t])][static_cast<size_t>(2 * a)] = 1;
        if ((*v[k])[a] >= top - 1e-6) touches[static_cast<size_t>(of_triangle[t])][static_cast<size_t>(2 * a + 1)] = 1;
      }
    }
    // Divergence theorem with F = (q_a - p) e_a (divergence 1): the triangle contributes
    // (centroid_a - p) times the a-component of its area vector. Missing patches on the border
    // planes of other axes, or on the plane q_a = p itself, contribute nothing.
    const Vec3 area = cross(*v[1] - *v[0], *v[2] - *v[0]) * 0.5;
    for (int a = 0; a < 3; ++a) {
      const double centroid = ((*v[0])[a] + (*v[1])[a] + (*v[2])[a]) / 3.0;
      const double top = static_cast<double>(grid.size[static_cast<size_t>(a)] - 1);
      flux[static_cast<size_t>(of_triangle[t])][static_cast<size_t>(2 * a)] += centroid * area[a];
      flux[static_cast<size_t>(of_triangle[t])][static_cast<size_t>(2 * a + 1)] += (centroid - top) * area[a];
    }
  }
  const double det = dot(M.column(0), cross(M.column(1), M.column(2)));
  for (size_t k = 0; k < c.size(); ++k) {
    const auto& T = touches[k];
    double v = std::numeric_limits<double>::infinity();
    for (int a = 0; a < 3 && std::isinf(v); ++a)  // an axis whose border planes it does not reach
      if (!T[static_cast<size_t>(2 * a)] && !T[static_cast<size_t>(2 * a + 1)]) v = flux[k][static_cast<size_t>(2 * a)];
    for (int a = 0; a < 3 && std::isinf(v); ++a)  // else one it leaves on one side only
      if (T[static_cast<size_t>(2 * a)] != T[static_cast<size_t>(2 * a + 1)])
        v = flux[k][static_cast<size_t>(T[static_cast<size_t>(2 * a)] ? 2 * a : 2 * a + 1)];
    c[k].volume_mm3 = std::isinf(v) ? v : v * det;
  }
  return c;
}

namespace {
bool inside_box(const SurfaceComponent& in, const SurfaceComponent& out) {
  for (int a = 0; a < 3; ++a)
    if (in.lo[a] < out.lo[a] || in.hi[a] > out.hi[a]) return false;
  return true;
}
/// Chooses the components inside the boxes of chosen ones (repeatedly: islands in cavities).
void add_contained(const std::vector<SurfaceComponent>& c, std::vector<char>& chosen) {
  for (bool grew = true; grew;) {
    grew = false;
    for (size_t k = 0; k < c.size(); ++k) {
      if (chosen[k]) continue;
      for (size_t j = 0; j < c.size() && !chosen[k]; ++j)
        if (chosen[j] && inside_box(c[k], c[j])) chosen[k] = grew = true;
    }
  }
}
}  // namespace

std::vector<char> first_components(const std::vector<SurfaceComponent>& c) {
  std::vector<char> chosen(c.size(), 0);
  if (c.empty()) return chosen;
  size_t best = 0;
  for (size_t k = 1; k < c.size(); ++k)
    if (c[k].volume_mm3 > c[best].volume_mm3) best = k;
  chosen[best] = 1;
  for (size_t k = 0; k < c.size(); ++k)
    if (std::isinf(c[k].volume_mm3)) chosen[k] = 1;
  add_contained(c, chosen);
  return chosen;
}

bool widen_components(const std::vector<SurfaceComponent>& c, double kept_mm3, std::vector<char>& chosen) {
  bool grew = false;
  for (size_t k = 0; k < c.size(); ++k)
    if (!chosen[k] && c[k].volume_mm3 * 1.05 >= kept_mm3) chosen[k] = grew = true;
  if (grew) add_contained(c, chosen);
  return grew;
}

namespace {

SurfaceMesh boundary_faces(const FlowComplex& fc, const std::vector<int16_t>& value) {
  return labelled_faces(fc, value, FaceRule::DifferentValue);
}

}  // namespace

SurfaceMesh kept_surface(const FlowComplex& fc, const std::vector<int8_t>& part) {
  std::vector<int16_t> value(fc.tets.size(), 0);
  for (size_t t = 0; t < fc.tets.size(); ++t) {
    const int32_t m = fc.manifold[t];
    if (m >= 0 && fc.maxima[static_cast<size_t>(m)].in) value[t] = part[static_cast<size_t>(m)];
  }
  return boundary_faces(fc, value);
}

SurfaceMesh discarded_surface(const FlowComplex& fc, const std::vector<int8_t>& part) {
  std::vector<int16_t> value(fc.tets.size(), 0);
  for (size_t t = 0; t < fc.tets.size(); ++t) {
    const int32_t m = fc.manifold[t];
    if (m >= 0 && fc.maxima[static_cast<size_t>(m)].in && part[static_cast<size_t>(m)] == kDiscardedPart) value[t] = 1;
  }
  SurfaceMesh s = boundary_faces(fc, value);
  std::fill(s.labels.begin(), s.labels.end(), 0);
  return s;
}

LabelMap rasterize_tets(const FlowComplex& fc, const Grid& grid, const std::vector<int16_t>& value) {
  LabelMap out(grid);
  const Mat3 Minv = inverse(grid.index_to_physical());
  // Scan-convert each tetrahedron row by row: its barycentric coordinates are affine in the
  // voxel index, so on each row (fixed j, k) the voxel centres inside form one interval, found
  // from the four coordinates' signs. Tetrahedra are disjoint; a voxel centre on (or within
  // rounding of) a shared face is claimed by both neighbours and keeps the larger value, so the
  // result does not depend on the order of the writes or the thread count, and no centre on a
  // face is lost to rounding.
  constexpr double kTol = 1e-9;  // barycentric units: claim centres this close to a face
  parallel_for(static_cast<long>(fc.tets.size()), 2048, [&](long b, long e) {
    for (long t = b; t < e; ++t) {
      const int16_t v = value[static_cast<size_t>(t)];
      if (v == 0) continue;
      Vec3 q[4];
      for (int i = 0; i < 4; ++i)
        q[i] = Minv *
               (fc.points[static_cast<size_t>(fc.tets[static_cast<size_t>(t)][static_cast<size_t>(i)])] - grid.origin);
      int64_t lo[3], hi[3];
      for (int a = 0; a < 3; ++a) {
        const double mn = std::min({q[0][a], q[1][a], q[2][a], q[3][a]}),
                     mx = std::max({q[0][a], q[1][a], q[2][a], q[3][a]});
        lo[a] = std::max<int64_t>(0, static_cast<int64_t>(std::ceil(mn - 1e-6)));
        hi[a] = std::min<int64_t>(grid.size[static_cast<size_t>(a)] - 1, static_cast<int64_t>(std::floor(mx + 1e-6)));
      }
      if (lo[0] > hi[0] || lo[1] > hi[1] || lo[2] > hi[2]) continue;
      Mat3 T;
      for (int c = 0; c < 3; ++c) {
        const Vec3 d = q[c + 1] - q[0];
        T(0, c) = d.x;
        T(1, c) = d.y;
        T(2, c) = d.z;
      }
      // A flat tetrahedron (a millionth of a millionth of a voxel, or its corners coplanar after
      // rounding into index units) holds no centre, and its inverse would be rounding noise.
      if (std::abs(T.determinant()) < 1e-12) continue;
      // lambda_{1..3}(p) = rows of T^-1 applied to p - q0; lambda_0 = 1 - their sum.
      const Mat3 Ti = inverse(T);
      Vec3 g[4];
      double h[4];
      for (int i = 1; i < 4; ++i) {
        g[i] = {Ti(i - 1, 0), Ti(i - 1, 1), Ti(i - 1, 2)};
        h[i] = -dot(g[i], q[0]);
      }
      g[0] = Vec3{0, 0, 0} - (g[1] + g[2] + g[3]);
      h[0] = 1.0 - h[1] - h[2] - h[3];
      for (int64_t k = lo[2]; k <= hi[2]; ++k)
        for (int64_t j = lo[1]; j <= hi[1]; ++j) {
          double xl = static_cast<double>(lo[0]), xh = static_cast<double>(hi[0]);
          bool empty = false;
          for (int i = 0; i < 4 && !empty; ++i) {
            const double A = g[i].x,
                         B = g[i].y * static_cast<double>(j) + g[i].z * static_cast<double>(k) + h[i] + kTol;
            if (A > 0)
              xl = std::max(xl, -B / A);
            else if (A < 0)
              xh = std::min(xh, -B / A);
            else
              empty = B < 0;
          }
          // A coordinate almost constant along the row (A near 0) bounds the row at +-1e300: the
          // interval must be empty then, never an index cast from a huge value.
          if (empty || !(xl <= xh)) continue;
          for (int64_t i = static_cast<int64_t>(std::ceil(xl)); i <= static_cast<int64_t>(std::floor(xh)); ++i) {
            std::atomic_ref<int16_t> o(out.data[static_cast<size_t>(grid.index(i, j, k))]);
            int16_t cur = o.load(std::memory_order_relaxed);
            while (cur < v && !o.compare_exchange_weak(cur, v, std::memory_order_relaxed)) {
            }
          }
        }
    }
  });
  return out;
}

}  // namespace heartmesh
