// Diagnostic (an experiment kept for the record, docs/DESIGN.md "Flow and curation"): trimming
// thin vessels at their ostia by an opening with Delaunay balls. A kept tetrahedron stays when its
// centroid lies in the Delaunay ball of a kept in-tetrahedron of radius >= r (found by a best-
// first propagation of the covering balls); the rest is removed. Prints, per r, the curation
// purity and coverage of issue 3 and the Dice figures of issue 4 on the real CT.
//   build/bench/inspect_trim CT REF_HEART REF_AORTA REF_PA r1 r2 ...
//   (TRIM_OUT=DIR also writes the trimmed label maps and an inside/outside-the-heart map)
// TRIM_VEINS=1: the experiment behind segmentation step 6 (vein stubs): each r is a fraction of
// the atrium's widest h; only atrium tetrahedra are trimmed, and only the uncovered ones that
// connect to a cut vessel. With it: TRIM_ONLY_LA=1 trims the LA alone (step 6 as built),
// TRIM_REACH=k stops k vein h from the vein, TRIM_VEIN_FRAC=f passes only tetrahedra whose local
// radius (the widest Delaunay ball covering them) is at most f vein h.
#include <cmath>
#include <cstdio>
#include <queue>
#include <string>

#include "../tests/reference_metrics.h"
#include "heartmesh/curate.h"
#include "heartmesh/flow.h"
#include "heartmesh/labels.h"
#include "heartmesh/preprocess.h"
#include "heartmesh/segment.h"
#include "heartmesh/surface.h"
#include "heartmesh/volume.h"

using namespace heartmesh;

int main(int argc, char** argv) {
  const Volume in = read_volume(argv[1]);
  const LabelMap heart = read_label_map(argv[2]), aorta = read_label_map(argv[3]), pa = read_label_map(argv[4]);
  const double smax = std::max({in.grid.spacing.x, in.grid.spacing.y, in.grid.spacing.z});
  const Volume ct = gaussian_smooth(in, 0.5 * smax);
  const double iso = auto_isovalue(ct).isovalue;
  const SurfaceMesh s = extract_surface(ct, iso);
  const FlowComplex fc = build_flow(s);
  const Curation cur = curate(fc, {});
  const Segmentation seg = segment(fc, cur, {});
  Segmentation by_atom = seg;  // the atoms' names, without step 6's stubs
  by_atom.vein_stub_tets.clear();
  const std::vector<int16_t> lab0 = by_atom.label_of_tet(fc);
  const size_t T = fc.tets.size();
  std::vector<Vec3> cen(T), cc(T);
  for (size_t t = 0; t < T; ++t) {
    const auto& q = fc.tets[t];
    const Vec3 &a = fc.points[q[0]], &b = fc.points[q[1]], &c = fc.points[q[2]], &d = fc.points[q[3]];
    cen[t] = (a + b + c + d) / 4.0;
    cc[t] = circumcentre(a, b, c, d);
  }
  // reference union dilated by 3 mm on the CT grid
  const Grid& g = in.grid;
  const LabelMap ref = test::union_on_grid(g, {&heart, &aorta, &pa});
  const std::vector<double> to_ref = test::distance_to_mask(ref);
  const std::vector<double> dh = test::distance_to_mask(heart);
  const auto w_ao = test::within_of(aorta.grid, heart, dh, 60.0);
  const auto w_pa = test::within_of(pa.grid, heart, dh, 60.0);
  const bool vein_mode = std::getenv("TRIM_VEINS") != nullptr;
  double hmax[8] = {0, 0, 0, 0, 0, 0, 0, 0};
  for (size_t m = 0; m < fc.maxima.size(); ++m)
    hmax[seg.label_of_maximum[m]] = std::max(hmax[seg.label_of_maximum[m]], fc.maxima[m].h);
  std::vector<char> cutv(T, 0);
  for (size_t t = 0; t < T; ++t) {
    const int32_t m = fc.manifold[t];
    cutv[t] = m >= 0 && fc.maxima[size_t(m)].in && cur.part[size_t(m)] > 0 && seg.label_of_maximum[size_t(m)] == 0;
  }
  const bool only_la = std::getenv("TRIM_ONLY_LA") != nullptr;
  const auto atrium = [&](int16_t l) { return l == kLA || (!only_la && l == kRA); };
  // local radius: the largest Delaunay ball (of a blood tet) covering each tet's centroid, by
  // best-first propagation of the covering balls (largest first)
  std::vector<double> rho(T, 0);
  {
    std::vector<int32_t> by(T, -1);
    using E = std::pair<double, int32_t>;
    std::priority_queue<E> pq;
    for (size_t t = 0; t < T; ++t)
      if (lab0[t] > 0 || cutv[t]) {
        by[t] = int32_t(t);
        rho[t] = fc.circumradius[t];
        pq.push({rho[t], int32_t(t)});
      }
    while (!pq.empty()) {
      auto [R, t] = pq.top();
      pq.pop();
      if (R < rho[size_t(t)]) continue;
      const int32_t b = by[size_t(t)];
      for (int32_t n : fc.neighbors[size_t(t)]) {
        if (n < 0 || !(lab0[size_t(n)] > 0 || cutv[size_t(n)])) continue;
        if (R > rho[size_t(n)] && norm(cen[size_t(n)] - cc[size_t(b)]) <= fc.circumradius[size_t(b)]) {
          rho[size_t(n)] = R;
          by[size_t(n)] = b;
          pq.push({R, n});
        }
      }
    }
  }
  const double vein_frac = std::getenv("TRIM_VEIN_FRAC") ? std::atof(std::getenv("TRIM_VEIN_FRAC")) : 1e9;
  // TRIM_VEIN_MIN=f: passes only tetrahedra whose local radius is at least f vein h (a stub is as
  // wide as its vein; the crevices between an atrium's pectinate muscles are narrow).
  const double vein_min = std::getenv("TRIM_VEIN_MIN") ? std::atof(std::getenv("TRIM_VEIN_MIN")) : 0.0;
  for (int a = 5; a < argc; ++a) {
    const double r = std::atof(argv[a]);
    std::vector<double> margin(T, -1e30);
    std::vector<int32_t> ball(T, -1);
    using E = std::pair<double, int32_t>;
    std::priority_queue<E> pq;
    for (size_t t = 0; t < T; ++t)
      if (vein_mode ? (atrium(lab0[t]) && fc.circumradius[t] >= r * hmax[lab0[t]])
                    : (lab0[t] > 0 && fc.circumradius[t] >= r)) {
        ball[t] = int32_t(t);
        margin[t] = fc.circumradius[t] - norm(cen[t] - cc[t]);
        pq.push({margin[t], int32_t(t)});
      }
    while (!pq.empty()) {
      auto [m, t] = pq.top();
      pq.pop();
      if (m < margin[t]) continue;
      const int32_t b = ball[t];
      for (int32_t n : fc.neighbors[t]) {
        if (n < 0 || lab0[n] <= 0 || (vein_mode && lab0[n] != lab0[t])) continue;
        const double mn = fc.circumradius[b] - norm(cen[n] - cc[b]);
        if (mn >= 0 && mn > margin[n]) {
          margin[n] = mn;
          ball[n] = b;
          pq.push({mn, n});
        }
      }
    }
    std::vector<int16_t> lab = lab0;
    double removed = 0;
    if (vein_mode) {
      // uncovered atrium tets connected (through uncovered tets of the same atrium) to a cut vessel
      std::vector<char> cut_here(T, 0);
      // TRIM_ADJACENT=1: only atrium atoms that share a saddle with a cut atom
      std::vector<char> adj_atom(fc.maxima.size(), !std::getenv("TRIM_ADJACENT"));
      for (const auto& sd : fc.saddles) {
        const bool ca = cur.part[size_t(sd.a)] > 0 && seg.label_of_maximum[size_t(sd.a)] == 0;
        const bool cb = cur.part[size_t(sd.b)] > 0 && seg.label_of_maximum[size_t(sd.b)] == 0;
        if (ca) adj_atom[size_t(sd.b)] = 1;
        if (cb) adj_atom[size_t(sd.a)] = 1;
      }
      const double reach = std::getenv("TRIM_REACH") ? std::atof(std::getenv("TRIM_REACH")) : 1e9;
      std::vector<double> dist(T, 1e300), limit(T, 0);
      using Q = std::pair<double, int32_t>;
      std::priority_queue<Q, std::vector<Q>, std::greater<Q>> q;
      for (size_t t = 0; t < T; ++t)
        if (cutv[t]) {
          dist[t] = 0;
          limit[t] = reach * fc.maxima[size_t(fc.manifold[t])].h;
          q.push({0.0, int32_t(t)});
        }
      while (!q.empty()) {
        const auto [d, t] = q.top();
        q.pop();
        if (d > dist[size_t(t)]) continue;
        if (!cutv[size_t(t)]) cut_here[size_t(t)] = 1;
        for (int32_t n : fc.neighbors[size_t(t)])
          if (n >= 0 && !cutv[size_t(n)] && atrium(lab0[size_t(n)]) && ball[size_t(n)] < 0 &&
              adj_atom[size_t(fc.manifold[size_t(n)])] &&
              rho[size_t(n)] <= vein_frac * limit[size_t(t)] / std::max(reach, 1e-9) &&
              rho[size_t(n)] >= vein_min * limit[size_t(t)] / std::max(reach, 1e-9) &&
              (cutv[size_t(t)] || lab0[size_t(n)] == lab0[size_t(t)])) {
            const double nd = d + norm(cen[size_t(n)] - cen[size_t(t)]);
            if (nd < dist[size_t(n)] && nd <= limit[size_t(t)]) {
              dist[size_t(n)] = nd;
              limit[size_t(n)] = limit[size_t(t)];
              q.push({nd, n});
            }
          }
      }
      for (size_t t = 0; t < T; ++t) ball[t] = (atrium(lab0[t]) && cut_here[t]) ? -1 : 0;
    }
    for (size_t t = 0; t < T; ++t)
      if (lab[t] > 0 && ball[t] < 0) {
        lab[t] = 0;
        removed += fc.volume[t];
      }
    const LabelMap L = rasterize_tets(fc, g, lab);
    int64_t n = 0, inside = 0;
    for (size_t i = 0; i < L.data.size(); ++i) {
      n += L.data[i] > 0;
      inside += L.data[i] > 0 && to_ref[i] <= 3.0 + 1e-9;
    }
    const double coverage = test::bright_coverage(in, L, heart, 200);
    std::printf(
        "r %.1f: removed %.1f mL, kept %.1f mL, inside %.1f %%, coverage %.1f %%, AO %.3f PA %.3f chambers-in-heart "
        "%.1f %%\n",
        r, removed / 1000, double(n) * g.voxel_volume() / 1000, 100.0 * double(inside) / double(n), 100.0 * coverage,
        test::dice_on_reference_grid(L, kAO, aorta, w_ao), test::dice_on_reference_grid(L, kPA, pa, w_pa),
        100.0 * test::share_inside(L, kLV, kRA, heart));
    for (int l = kLV; l <= kPA; ++l)
      std::printf("   %s in heart %.3f", std::string(label_name(l)).c_str(), test::share_inside(L, l, l, heart));
    std::printf("\n");
    if (const char* dir = std::getenv("TRIM_OUT")) {
      write_label_map(L, std::string(dir) + "/trim_" + argv[a] + ".nii.gz");
      // 10+l: compartment l inside ref_heart, 20+l: outside it, 1: ref_heart without a label
      LabelMap d(g);
      for (int64_t k = 0; k < g.size[2]; ++k)
        for (int64_t j = 0; j < g.size[1]; ++j)
          for (int64_t i = 0; i < g.size[0]; ++i) {
            const bool h = test::sample_nearest(heart, g.to_physical({double(i), double(j), double(k)})) != 0;
            const int16_t l = L.at(i, j, k);
            d.at(i, j, k) = static_cast<int16_t>(l > 0 ? (h ? 10 + l : 20 + l) : (h ? 1 : 0));
          }
      write_label_map(d, std::string(dir) + "/inheart_" + argv[a] + ".nii.gz");
    }
  }
}
