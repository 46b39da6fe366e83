// Diagnostic: the atoms (in-manifolds) of a real CT's kept heart next to reference masks.
//
//   build/bench/inspect_atoms CT REF_HEART REF_AORTA REF_PA [--min-ml ML] [--rho-split R]
//       [--resample MM] [--noise HU] [--pipeline DIR [--baseline LABELS]] [--whole-heart]
//       [--no-walls] [--path A B [--shell-hu]] [--tubes [--tubes-out LABELS]]
//
// Prints, for every kept atom of at least --min-ml (default 1 mL): h, volume, centroid (LPS),
// curation part, segmentation label and the share of its volume inside each reference mask
// (sampled at its tetrahedra's centroids); then the saddles between those atoms. Used to see
// why a rule fails on real anatomy. --resample / --noise modify the scan first; --pipeline runs
// the pipeline to its segmentation instead and prints its figures (and, with --baseline, each
// compartment's agreement with another run's label map); --path prints the widest path between
// two atoms (with --shell-hu, the CT around them); --tubes the atria's pieces narrower than half
// their widest lumen (volume, share in ref_heart, junction to the cores and reach), --tubes-out
// writes them as labels (1 = cores, 2.. = the pieces).
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <functional>
#include <map>
#include <string>

#include <CLI/CLI.hpp>

#include "../src/core/union_find.h"
#include "../src/phantom/noise.h"
#include "../src/segment/wall_probe.h"
#include "../tests/reference_metrics.h"
#include "heartmesh/curate.h"
#include "heartmesh/flow.h"
#include "heartmesh/labels.h"
#include "heartmesh/pipeline.h"
#include "heartmesh/preprocess.h"
#include "heartmesh/segment.h"
#include "heartmesh/surface.h"
#include "heartmesh/volume.h"

using namespace heartmesh;

namespace {
int16_t sample(const LabelMap& m, const Vec3& p) { return m.at_point_or(p, int16_t{0}); }
}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"The atoms of a CT's kept heart next to reference masks"};
  std::string ct_path, heart_path, aorta_path, pa_path, pipeline_dir, baseline, tubes_out;
  double min_ml = 1.0;
  std::optional<double> rho_split, resample_mm, noise_hu;
  bool whole = false, no_walls = false, shell_hu = false, tubes = false;
  std::vector<int32_t> path;
  app.add_option("ct", ct_path)->required();
  app.add_option("ref_heart", heart_path)->required();
  app.add_option("ref_aorta", aorta_path)->required();
  app.add_option("ref_pa", pa_path)->required();
  app.add_option("--min-ml", min_ml, "smallest atom shown (mL)");
  app.add_option("--rho-split", rho_split, "curation's rho_split instead of the automatic one");
  app.add_option("--resample", resample_mm, "resample the scan to this isotropic spacing (mm) first");
  app.add_option("--noise", noise_hu, "add Gaussian noise of this sigma (HU) first");
  app.add_option("--pipeline", pipeline_dir, "run the pipeline to its segmentation into DIR and print its figures");
  app.add_option("--baseline", baseline, "with --pipeline: agreement with this label map");
  app.add_flag("--whole-heart", whole, "the experimental whole-heart labelling");
  app.add_flag("--no-walls", no_walls, "segment without the wall probes (step 7)");
  app.add_option("--path", path, "the widest path between two atoms")->expected(2);
  app.add_flag("--shell-hu", shell_hu, "with --path: the CT around the path's atoms");
  app.add_flag("--tubes", tubes, "the atria's narrow pieces");
  app.add_option("--tubes-out", tubes_out, "with --tubes: write the pieces as a label map");
  CLI11_PARSE(app, argc, argv);
  Volume in = read_volume(ct_path);
  if (resample_mm) in = resample(in, *resample_mm);
  if (noise_hu) phantom::blur_and_noise(in, 0.0, *noise_hu, 7);
  const LabelMap heart = read_label_map(heart_path), aorta = read_label_map(aorta_path), pa = read_label_map(pa_path);
  // --pipeline: the pipeline itself to its segmentation on the (modified) scan, and the figures of
  // its label map only.
  if (!pipeline_dir.empty()) {
    run_pipeline(in, Recipe{}, pipeline_dir, "segment");
    const LabelMap lab = read_label_map(pipeline_dir + "/labels.nii.gz");
    const std::vector<double> dh = test::distances_to(heart);
    std::printf("pipeline: Dice AO %.3f PA %.3f (within 60 mm of the heart); chambers inside ref_heart %.1f %%\n",
                test::dice_on_reference_grid(lab, kAO, aorta, test::within_of(aorta.grid, heart, dh, 60.0)),
                test::dice_on_reference_grid(lab, kPA, pa, test::within_of(pa.grid, heart, dh, 60.0)),
                100.0 * test::share_inside(lab, kLV, kRA, heart));
    // --baseline: each compartment's agreement (Dice) with another run's label map, voxel by
    // voxel on this run's grid (the baseline sampled at the nearest voxel).
    if (!baseline.empty()) {
      const LabelMap b = read_label_map(baseline);
      std::printf("agreement with %s:", baseline.c_str());
      for (int16_t l = kLV; l <= kPA; ++l)
        std::printf(" %s %.3f", std::string(label_name(l)).c_str(), test::agreement(lab, b, l));
      std::printf("\n");
    }
    return 0;
  }
  const double smax = std::max({in.grid.spacing.x, in.grid.spacing.y, in.grid.spacing.z});
  const Volume ct = gaussian_smooth(in, 0.5 * smax);
  const double iso = auto_isovalue(ct).isovalue;
  const SurfaceMesh s = extract_surface(ct, iso);
  const FlowComplex fc = build_flow(s);
  CurateParams cp;
  if (rho_split) cp.rho_split = *rho_split;
  const Curation cur = curate(fc, cp);
  SegmentParams sgp;
  sgp.whole_heart = whole;
  if (!no_walls) {
    sgp.ct = &ct;
    sgp.isovalue = iso;
  }
  const Segmentation seg = segment(fc, cur, sgp);
  std::printf("isovalue %.1f rho_clean %.2f rho_split %.2f kept %.1f mL left %.1f right %.1f\n", iso, cur.rho_clean,
              cur.rho_split, cur.kept_ml, cur.left_ml, cur.right_ml);
  const size_t M = fc.maxima.size();
  std::vector<double> in_h(M), in_a(M), in_p(M);
  for (size_t t = 0; t < fc.tets.size(); ++t) {
    const int32_t m = fc.manifold[t];
    if (m < 0 || !cur.part[static_cast<size_t>(m)]) continue;
    Vec3 c{};
    for (int32_t v : fc.tets[t]) c += fc.points[static_cast<size_t>(v)];
    c = c / 4.0;
    const double vol = fc.volume[t];
    in_h[static_cast<size_t>(m)] += sample(heart, c) ? vol : 0;
    in_a[static_cast<size_t>(m)] += sample(aorta, c) ? vol : 0;
    in_p[static_cast<size_t>(m)] += sample(pa, c) ? vol : 0;
  }
  std::vector<char> kept_atom(M, 0);
  for (size_t m = 0; m < M; ++m) kept_atom[m] = cur.part[m] > 0;
  const segment_detail::WallProbes wp = segment_detail::probe_walls(fc, kept_atom, ct, iso);
  const auto fat_share = [&](size_t m) { return wp.outer[m] > 0 ? wp.fat[m] / wp.outer[m] : -1.0; };
  std::map<int32_t, int> shown;
  std::printf("%5s %6s %7s %22s %4s %3s %5s %5s %5s\n", "atom", "h", "mL", "centroid", "part", "lab", "heart", "aorta",
              "pa");
  for (size_t m = 0; m < M; ++m) {
    const auto& x = fc.maxima[m];
    if (!cur.part[m] || x.volume < min_ml * 1000) continue;
    shown[static_cast<int32_t>(m)] = 1;
    std::printf("%5zu %6.2f %7.2f (%6.1f %6.1f %6.1f) %4d %3s %5.2f %5.2f %5.2f\n", m, x.h, x.volume / 1000,
                x.centroid.x, x.centroid.y, x.centroid.z, cur.part[m],
                seg.label_of_maximum[m] ? std::string(label_name(seg.label_of_maximum[m])).c_str() : "-",
                in_h[m] / x.volume, in_a[m] / x.volume, in_p[m] / x.volume);
  }
  std::printf("saddles between shown atoms (h >= 3 mm):\n");
  for (const auto& sd : fc.saddles)
    if (shown.count(sd.a) && shown.count(sd.b) && sd.h >= 3.0)
      std::printf("  %5d - %5d  h %.2f at (%.1f %.1f %.1f)\n", sd.a, sd.b, sd.h, sd.at.x, sd.at.y, sd.at.z);
  // --path A B: the widest path between two atoms (maximum spanning tree of the kept atoms'
  // saddle graph), atom by atom with the passage widths.
  if (path.size() == 2) {
    const int32_t src = path[0], dst = path[1];
    UnionFind parent(M);
    std::vector<std::vector<std::pair<int32_t, double>>> tree(M);
    for (const auto& sd : fc.saddles) {  // sorted by h descending: Kruskal
      if (!cur.part[static_cast<size_t>(sd.a)] || !cur.part[static_cast<size_t>(sd.b)]) continue;
      const int32_t ra = parent.find(sd.a), rb = parent.find(sd.b);
      if (ra == rb) continue;
      parent.link(ra, rb);
      tree[static_cast<size_t>(sd.a)].push_back({sd.b, sd.h});
      tree[static_cast<size_t>(sd.b)].push_back({sd.a, sd.h});
    }
    std::vector<int32_t> prev(M, -2);
    std::vector<double> w(M, 0);
    std::vector<int32_t> stack{src};
    prev[static_cast<size_t>(src)] = -1;
    while (!stack.empty()) {
      const int32_t x = stack.back();
      stack.pop_back();
      for (auto [y, h] : tree[static_cast<size_t>(x)])
        if (prev[static_cast<size_t>(y)] == -2) {
          prev[static_cast<size_t>(y)] = x;
          w[static_cast<size_t>(y)] = h;
          stack.push_back(y);
        }
    }
    if (prev[static_cast<size_t>(dst)] == -2) std::printf("no path %d - %d\n", src, dst);
    // --shell-hu: the CT around each atom of the path, in layers of voxels outside the kept pool
    // (each outside voxel takes the atom of the pool voxel it was reached from, breadth first).
    std::vector<std::array<std::vector<float>, 4>> shell(M);
    if (shell_hu) {
      std::vector<int16_t> tv(fc.tets.size(), 0);
      for (size_t t = 0; t < fc.tets.size(); ++t) {
        const int32_t m = fc.manifold[t];
        if (m >= 0 && cur.part[static_cast<size_t>(m)]) tv[t] = static_cast<int16_t>(m + 1);
      }
      const LabelMap am = rasterize_tets(fc, in.grid, tv);
      const int64_t nx = am.grid.size[0], ny = am.grid.size[1], nz = am.grid.size[2];
      std::vector<int32_t> owner(static_cast<size_t>(nx * ny * nz), 0);
      std::vector<int64_t> front;
      for (int64_t v = 0; v < nx * ny * nz; ++v)
        if (am.data[static_cast<size_t>(v)])
          owner[static_cast<size_t>(v)] = am.data[static_cast<size_t>(v)], front.push_back(v);
      for (int layer = 0; layer < 4; ++layer) {
        std::vector<int64_t> next;
        for (int64_t v : front) {
          const int64_t i = v % nx, j = (v / nx) % ny, k = v / (nx * ny);
          const int64_t nb[6][3] = {{i - 1, j, k}, {i + 1, j, k}, {i, j - 1, k},
                                    {i, j + 1, k}, {i, j, k - 1}, {i, j, k + 1}};
          for (const auto& q : nb) {
            if (q[0] < 0 || q[1] < 0 || q[2] < 0 || q[0] >= nx || q[1] >= ny || q[2] >= nz) continue;
            const int64_t u = q[0] + nx * (q[1] + ny * q[2]);
            if (owner[static_cast<size_t>(u)]) continue;
            owner[static_cast<size_t>(u)] = owner[static_cast<size_t>(v)];
            next.push_back(u);
            shell[static_cast<size_t>(owner[static_cast<size_t>(v)] - 1)][static_cast<size_t>(layer)].push_back(
                in.at(q[0], q[1], q[2]));
          }
        }
        front = std::move(next);
      }
      for (auto& a : shell)
        for (auto& l : a) std::sort(l.begin(), l.end());
    }
    auto shell_text = [&](int32_t x) {
      std::string t;
      char buf[64];
      for (const auto& l : shell[static_cast<size_t>(x)]) {
        if (l.empty()) continue;
        const double fat =
            double(std::count_if(l.begin(), l.end(), [](float v) { return v < -30; })) / double(l.size());
        std::snprintf(buf, sizeof buf, " [%zu med %.0f fat %.2f]", l.size(), double(l[l.size() / 2]), fat);
        t += buf;
      }
      return t;
    };
    for (int32_t x = dst; x >= 0; x = prev[static_cast<size_t>(x)]) {
      const auto& mx = fc.maxima[static_cast<size_t>(x)];
      std::printf(
          "  path %5d h %5.2f %6.2f mL (%6.1f %6.1f %6.1f) lab %d heart %.2f aorta %.2f pa %.2f  <- width %.2f\n", x,
          mx.h, mx.volume / 1000, mx.centroid.x, mx.centroid.y, mx.centroid.z,
          seg.label_of_maximum[static_cast<size_t>(x)], in_h[static_cast<size_t>(x)] / mx.volume,
          in_a[static_cast<size_t>(x)] / mx.volume, in_p[static_cast<size_t>(x)] / mx.volume,
          w[static_cast<size_t>(x)]);
      std::printf("        wall fat %.2f of %.0f mm2\n", fat_share(static_cast<size_t>(x)),
                  wp.outer[static_cast<size_t>(x)]);
      if (!shell[static_cast<size_t>(x)][0].empty()) std::printf("        shell%s\n", shell_text(x).c_str());
    }
  }
  // --tubes: the atria's non-core atoms (h < half the atrium's widest) grouped into connected
  // pieces through saddles, with each piece's junction to the cores and its reach beyond it.
  if (tubes) {
    double wide[8] = {};
    for (size_t m = 0; m < M; ++m)
      wide[seg.label_of_maximum[m]] = std::max(wide[seg.label_of_maximum[m]], fc.maxima[m].h);
    UnionFind par(M);
    const auto fnd = [&](int32_t x) { return par.find(x); };
    auto core = [&](int32_t m) {
      return fc.maxima[static_cast<size_t>(m)].h >= 0.5 * wide[seg.label_of_maximum[static_cast<size_t>(m)]];
    };
    for (const auto& sd : fc.saddles) {
      const int la = seg.label_of_maximum[static_cast<size_t>(sd.a)],
                lb = seg.label_of_maximum[static_cast<size_t>(sd.b)];
      if (la != lb || (la != kLA && la != kRA) || core(sd.a) || core(sd.b)) continue;
      par.link(fnd(sd.a), fnd(sd.b));
    }
    struct P {
      double vol = 0, inh = 0, hmax = 0, w = 0;
      Vec3 at{}, c{};
      int n = 0, lab = 0;
      std::vector<int32_t> atoms;
    };
    std::map<int32_t, P> pieces;
    for (size_t m = 0; m < M; ++m) {
      const int l = seg.label_of_maximum[m];
      if ((l != kLA && l != kRA) || core(static_cast<int32_t>(m))) continue;
      P& p = pieces[fnd(static_cast<int32_t>(m))];
      p.vol += fc.maxima[m].volume, p.inh += in_h[m], p.hmax = std::max(p.hmax, fc.maxima[m].h), ++p.n, p.lab = l;
      p.c += fc.maxima[m].centroid * fc.maxima[m].volume;
      p.atoms.push_back(static_cast<int32_t>(m));
    }
    for (const auto& sd : fc.saddles) {
      const int la = seg.label_of_maximum[static_cast<size_t>(sd.a)],
                lb = seg.label_of_maximum[static_cast<size_t>(sd.b)];
      if (la != lb || (la != kLA && la != kRA) || core(sd.a) == core(sd.b)) continue;
      const int32_t nc = core(sd.a) ? sd.b : sd.a;
      P& p = pieces[fnd(nc)];
      if (sd.h > p.w) p.w = sd.h, p.at = sd.at;
    }
    std::map<int32_t, int16_t> rank;
    for (auto& [r, p] : pieces)
      if (p.vol >= 300) rank[r] = static_cast<int16_t>(rank.size() + 2);
    if (!tubes_out.empty()) {  // 1 = the atria's cores, 2.. = the pieces in the order printed
      std::vector<int16_t> tv(fc.tets.size(), 0);
      for (size_t t = 0; t < fc.tets.size(); ++t) {
        const int32_t m = fc.manifold[t];
        if (m < 0 || !cur.part[static_cast<size_t>(m)]) continue;
        const int l = seg.label_of_maximum[static_cast<size_t>(m)];
        if (l != kLA && l != kRA) continue;
        if (core(m))
          tv[t] = 1;
        else if (rank.count(fnd(m)))
          tv[t] = rank[fnd(m)];
      }
      write_label_map(rasterize_tets(fc, in.grid, tv), tubes_out);
    }
    for (auto& [r, p] : pieces) {
      if (p.vol < 300) continue;
      double reach = 0;
      for (int32_t m : p.atoms)
        reach = std::max(reach,
                         norm(fc.maxima[static_cast<size_t>(m)].centroid - p.at) + fc.maxima[static_cast<size_t>(m)].h);
      const Vec3 c = p.c / p.vol;
      std::printf(
          "piece %s root %d atoms %d %.2f mL heart %.2f hmax %.2f junction %.2f (neck %.2f of hmax) at (%.1f %.1f "
          "%.1f) reach %.1f (%.1f h) centroid (%.1f %.1f %.1f)\n",
          std::string(label_name(p.lab)).c_str(), r, p.n, p.vol / 1000, p.inh / p.vol, p.hmax, p.w, p.w / p.hmax,
          p.at.x, p.at.y, p.at.z, reach, reach / p.hmax, c.x, c.y, c.z);
    }
  }
  // Totals per label against the references.
  double vol_l[8] = {}, in_heart_l[8] = {}, in_ao_l[8] = {}, in_pa_l[8] = {}, fat_l[8] = {}, outer_l[8] = {};
  for (size_t m = 0; m < M; ++m)
    if (seg.label_of_maximum[m] > 0)
      fat_l[seg.label_of_maximum[m]] += wp.fat[m], outer_l[seg.label_of_maximum[m]] += wp.outer[m];
  for (int l = kLV; l <= kPA; ++l)
    std::printf("%s wall fat %.3f of %.0f mm2\n", std::string(label_name(l)).c_str(),
                fat_l[l] / std::max(outer_l[l], 1e-9), outer_l[l]);
  for (size_t m = 0; m < M; ++m) {
    const int l = seg.label_of_maximum[m];
    if (l <= 0) continue;
    vol_l[l] += fc.maxima[m].volume;
    in_heart_l[l] += in_h[m];
    in_ao_l[l] += in_a[m];
    in_pa_l[l] += in_p[m];
  }
  for (int l = kLV; l <= kPA; ++l)
    std::printf("%s %.1f mL: heart %.2f aorta %.2f pa %.2f\n", std::string(label_name(l)).c_str(), vol_l[l] / 1000,
                in_heart_l[l] / std::max(vol_l[l], 1e-9), in_ao_l[l] / std::max(vol_l[l], 1e-9),
                in_pa_l[l] / std::max(vol_l[l], 1e-9));
  {
    const LabelMap lab = rasterize_tets(fc, in.grid, seg.label_of_tet(fc));
    const std::vector<double> dh = test::distances_to(heart);
    const double dao = test::dice_on_reference_grid(lab, kAO, aorta, test::within_of(aorta.grid, heart, dh, 60.0));
    const double dpa = test::dice_on_reference_grid(lab, kPA, pa, test::within_of(pa.grid, heart, dh, 60.0));
    std::printf("Dice AO %.3f PA %.3f (within 60 mm of the heart); chambers inside ref_heart %.1f %%\n", dao, dpa,
                100.0 * test::share_inside(lab, kLV, kRA, heart));
  }
  for (const std::string& w : seg.warnings) std::printf("warning: %s\n", w.c_str());
  return 0;
}
