#include "heartmesh/segment.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <functional>
#include <map>
#include <optional>

#include "heartmesh/error.h"
#include "segment/atom_graph.h"
#include "segment/vein_stubs.h"
#include "segment/wall_probe.h"

namespace heartmesh {
using namespace segment_detail;
namespace {

AtomGraph side_graph(const FlowComplex& fc, const std::vector<char>& in_side, const WallProbes* walls = nullptr) {
  AtomGraph g;
  std::vector<int32_t> local(fc.maxima.size(), -1);
  for (size_t m = 0; m < fc.maxima.size(); ++m)
    if (in_side[m]) {
      local[m] = static_cast<int32_t>(g.atoms.size());
      g.atoms.push_back(static_cast<int32_t>(m));
      g.volume.push_back(fc.maxima[m].volume);
      g.centre.push_back(fc.maxima[m].centroid);
      g.moment.push_back(fc.maxima[m].moment);
      g.h.push_back(fc.maxima[m].h);
      if (walls) {
        g.wall_outer.push_back(walls->outer[m]);
        g.wall_fat.push_back(walls->fat[m]);
      }
    }
  g.adj.resize(g.atoms.size());
  g.at.resize(g.atoms.size());
  for (const auto& s : fc.saddles) {
    const int32_t a = local[static_cast<size_t>(s.a)], b = local[static_cast<size_t>(s.b)];
    if (a < 0 || b < 0) continue;
    g.adj[static_cast<size_t>(a)].push_back({b, s.h * s.h});
    g.adj[static_cast<size_t>(b)].push_back({a, s.h * s.h});
    g.at[static_cast<size_t>(a)].push_back(s.at);
    g.at[static_cast<size_t>(b)].push_back(s.at);
  }
  return g;
}

/// The atrioventricular plane: through the valve between an atrium and its ventricle, normal
/// from the atrium's volume centroid to the ventricle's (towards the apex).
struct AvPlane {
  Vec3 point, normal;
  /// Signed distance of p beyond the plane (> 0: the ventricles' side).
  double beyond(const Vec3& p) const { return dot(p - point, normal); }
};

/// The plane of one labelled side: through the passages between its atrium's and ventricle's
/// atoms (their saddles' positions, weighted by width squared), normal from the atrium's
/// centroid to the ventricle's. None when they do not touch.
std::optional<AvPlane> av_plane(const AtomGraph& g, const std::vector<int8_t>& role) {
  Vec3 ca{}, cv{}, p{};
  double va = 0, vv = 0, w = 0;
  for (size_t a = 0; a < g.atoms.size(); ++a) {
    if (role[a] == kAtriumRole) ca += g.centre[a] * g.volume[a], va += g.volume[a];
    if (role[a] == kVentricleRole) cv += g.centre[a] * g.volume[a], vv += g.volume[a];
    if (role[a] != kAtriumRole) continue;
    for (size_t k = 0; k < g.adj[a].size(); ++k)
      if (role[static_cast<size_t>(g.adj[a][k].first)] == kVentricleRole) {
        p += g.at[a][k] * g.adj[a][k].second;
        w += g.adj[a][k].second;
      }
  }
  if (!(va > 0) || !(vv > 0) || !(w > 0)) return std::nullopt;
  const Vec3 d = cv / vv - ca / va;
  if (!(norm(d) > 0)) return std::nullopt;
  return AvPlane{p / w, d / norm(d)};
}

/// One side of the heart as the segmentation steps label it, in order (the list in segment.h).
struct SideLabelling {
  const AtomGraph& g;
  bool left;                            ///< the left side (LV, LA, AO), or the right (RV, RA, PA)
  const std::optional<AvPlane>& plane;  ///< the left heart's atrioventricular plane (right side only)
  std::vector<std::string>& warnings;
  bool vessel = true;  ///< the side has a great artery (three seeds), or not (two: SegmentParams::no_artery)
  /// Steps 1-2: the seeds (ventricle, atrium and, with `vessel`, the vessel), named once `named`.
  std::vector<int32_t> seeds;
  bool named = false;
  std::vector<int32_t> regions;  ///< step 3: each atom's seed (0-2), or -1 where no seed reaches it
  std::vector<int8_t> role;      ///< steps 3-8: each atom's Role
  double by_walls_ml = 0;        ///< step 7: the ventricle's volume given to the artery
  bool failed = false;           ///< no three separated lumens: the remaining steps are skipped
};
using SideStep = void (*)(SideLabelling&);

// A seed set is accepted when every seeded region holds at least 8 % of the side (a chamber or a
// great vessel, not a branch or an appendage: chambers and great vessels hold 10-45 % of a side).
constexpr double kMinRegion = 0.08;
// A seed is a lumen core: at least half as wide as the side's widest atom (narrower atoms are
// vessels' branches or recesses, whatever their prominence).
constexpr double kCoreWidth = 0.5;

/// The widest atom that may be a seed (AtomGraph::seedable).
int32_t widest_atom(const AtomGraph& g) {
  int32_t widest = -1;
  for (size_t a = 0; a < g.atoms.size(); ++a)
    if (g.seedable(a) && (widest < 0 || g.h[a] > g.h[static_cast<size_t>(widest)])) widest = static_cast<int32_t>(a);
  return std::max(widest, 0);
}

/// Lumen cores by decreasing prominence h / b relative to `so_far` (b: the narrowest passage on
/// the widest path to them), the first eight, restricted to `allowed` when given.
std::vector<int32_t> by_prominence(const AtomGraph& g, const std::vector<int32_t>& so_far,
                                   const std::function<bool(int32_t)>& allowed = nullptr) {
  const double core = kCoreWidth * g.h[static_cast<size_t>(widest_atom(g))];
  const std::vector<double> b = bottleneck_to(g, so_far);
  std::vector<std::pair<double, int32_t>> r;
  for (size_t a = 0; a < g.atoms.size(); ++a)
    if (g.seedable(a) && g.h[a] >= core && b[a] > 0 && std::isfinite(b[a]) &&
        (!allowed || allowed(static_cast<int32_t>(a))))
      r.push_back({-g.h[a] / b[a], static_cast<int32_t>(a)});
  std::sort(r.begin(), r.end());
  std::vector<int32_t> out;
  for (size_t i = 0; i < r.size() && i < 8; ++i) out.push_back(r[i].second);
  return out;
}

/// Whether every region of a clustering with `seeds` seeds (two or three) holds kMinRegion of
/// the side.
bool regions_large(const AtomGraph& g, const std::vector<int32_t>& r, size_t seeds = 3) {
  double vol[3] = {0, 0, 0}, side_volume = 0;
  for (size_t a = 0; a < g.atoms.size(); ++a) {
    side_volume += g.volume[a];
    if (r[a] >= 0) vol[r[a]] += g.volume[a];
  }
  return *std::min_element(vol, vol + seeds) >= kMinRegion * side_volume;
}

/// Prominences within this factor of each other are ties: the resolution of the merge rule's
/// sweeps (curation's rho grid steps by 5 %).
constexpr double kProminenceTie = 1.05;

/// Step 1's third seed by prominence relative to {s1, s2}: the most prominent lumen core whose
/// three-seed regions all hold kMinRegion of the side, or, among the cores as prominent as it
/// within kProminenceTie whose regions do, the one whose smallest region is largest: a chamber
/// is a large lumen, and where the valves are as wide open as the chambers (a label map's scan
/// has no leaflets) the LV is no more prominent than the aortic root beside it. -1: none.
int32_t third_seed(const AtomGraph& g, int32_t s1, int32_t s2) {
  const std::vector<double> b = bottleneck_to(g, {s1, s2});
  const auto prominence = [&](int32_t a) { return g.h[static_cast<size_t>(a)] / b[static_cast<size_t>(a)]; };
  int32_t best = -1;
  double first = 0, best_min = -1;
  for (int32_t x : by_prominence(g, {s1, s2})) {
    if (best >= 0 && prominence(x) * kProminenceTie < first) break;
    const std::vector<int32_t> r = watershed(g, {s1, s2, x});
    if (!regions_large(g, r)) continue;
    double vol[3] = {0, 0, 0};
    for (size_t a = 0; a < r.size(); ++a)
      if (r[a] >= 0) vol[r[a]] += g.volume[a];
    const double smallest = std::min({vol[0], vol[1], vol[2]});
    if (best < 0) first = prominence(x);
    if (smallest > best_min) best_min = smallest, best = x;
  }
  return best;
}

/// Step 1 by the left heart's atrioventricular plane (the right side): the ventricle is the
/// widest lumen core beyond it (towards the apex), the atrium the widest before it, the vessel
/// the most prominent lumen core (relative to those two) before it, left of the atrium (the
/// pulmonary trunk runs left, the venae cavae lie right) and given to the ventricle by the
/// two-seed clustering (the artery leaves the ventricle). Empty when no such set passes.
std::vector<int32_t> seeds_by_plane(const AtomGraph& g, const AvPlane& plane, bool vessel) {
  const double core = kCoreWidth * g.h[static_cast<size_t>(widest_atom(g))];
  const auto c = [&](int32_t a) { return g.centre[static_cast<size_t>(a)]; };
  int32_t seed_v = -1, seed_a = -1;
  for (size_t a = 0; a < g.atoms.size(); ++a) {
    if (g.h[a] < core || !g.seedable(a)) continue;
    int32_t& best = plane.beyond(c(static_cast<int32_t>(a))) > 0 ? seed_v : seed_a;
    if (best < 0 || g.h[a] > g.h[static_cast<size_t>(best)]) best = static_cast<int32_t>(a);
  }
  if (seed_v < 0 || seed_a < 0) return {};
  const std::vector<int32_t> two = watershed(g, {seed_v, seed_a});
  if (!vessel) return regions_large(g, two, 2) ? std::vector<int32_t>{seed_v, seed_a} : std::vector<int32_t>{};
  const auto candidate = [&](int32_t a) {
    return two[static_cast<size_t>(a)] == 0 && plane.beyond(c(a)) < 0 && c(a).x > c(seed_a).x;
  };
  for (int32_t s3 : by_prominence(g, {seed_v, seed_a}, candidate))
    if (regions_large(g, watershed(g, {seed_v, seed_a, s3}))) return {seed_v, seed_a, s3};
  return {};
}

/// Step 1, seeds: with the left heart's atrioventricular plane (the right side), by the plane
/// (named as they are found); otherwise, or when the plane finds no set, by prominence: the
/// side's widest atom, then twice the most prominent lumen core relative to the seeds so far
/// (the lumen most separated from those found: a chamber behind a valve, however wide the
/// valve), the first set whose regions all hold kMinRegion of the side. A side without its
/// artery takes two seeds (the ventricle and the atrium) by the same rules.
void find_seeds(SideLabelling& s) {
  if (s.plane) {
    s.seeds = seeds_by_plane(s.g, *s.plane, s.vessel);
    s.named = !s.seeds.empty();
    if (s.named) return;
  }
  const int32_t widest = widest_atom(s.g);
  for (int32_t s2 : by_prominence(s.g, {widest})) {
    if (!s.vessel) {
      if (!regions_large(s.g, watershed(s.g, {widest, s2}), 2)) continue;
      s.seeds = {widest, s2};
      return;
    }
    const int32_t s3 = third_seed(s.g, widest, s2);
    if (s3 >= 0) {
      s.seeds = {widest, s2, s3};
      return;
    }
  }
  s.warnings.push_back(
      std::string("the ") + (s.left ? "left" : "right") + " heart does not show " +
      (s.vessel ? "three separated lumens (ventricle, atrium, vessel)" : "two separated lumens (ventricle, atrium)"));
  s.failed = true;
}

/// Step 2, names by patient orientation (LPS): the vessel is the most superior-anterior seed
/// (max z - y), the ventricle the more inferior-anterior (min z + y) of the other two.
void name_seeds(SideLabelling& s) {
  if (s.named) return;
  const auto c = [&](int32_t a) { return s.g.centre[static_cast<size_t>(a)]; };
  std::vector<int32_t> q = s.seeds;
  if (s.vessel) std::sort(q.begin(), q.end(), [&](int32_t x, int32_t y) { return c(x).z - c(x).y > c(y).z - c(y).y; });
  const size_t i = s.vessel ? 1 : 0;  // the ventricle and the atrium are q[i], q[i + 1]
  const bool first_is_v = c(q[i]).z + c(q[i]).y <= c(q[i + 1]).z + c(q[i + 1]).y;
  s.seeds = {first_is_v ? q[i] : q[i + 1], first_is_v ? q[i + 1] : q[i]};
  if (s.vessel) s.seeds.push_back(q[0]);
  s.named = true;
}

/// Step 3, regions: seeded clustering with the merge rule; atoms no seed reaches take their
/// nearest seed's role.
void cluster_regions(SideLabelling& s) {
  const size_t n = s.g.atoms.size();
  const auto c = [&](int32_t a) { return s.g.centre[static_cast<size_t>(a)]; };
  s.regions = watershed(s.g, s.seeds);
  for (size_t a = 0; a < n; ++a) {
    int32_t r = s.regions[a];
    if (r < 0) {
      double best = 1e300;
      for (int k = 0; k < static_cast<int>(s.seeds.size()); ++k) {
        const double d = norm(c(static_cast<int32_t>(a)) - c(s.seeds[static_cast<size_t>(k)]));
        if (d < best) {
          best = d;
          r = k;
        }
      }
    }
    s.role[a] = static_cast<int8_t>(r == 0 ? kVentricleRole : (r == 1 ? kAtriumRole : kVesselRole));
  }
}

/// Step 4 (with the plane): the atrium also takes the ventricle's atoms that lie before the
/// plane and connect to the atrium through such atoms (a tricuspid opening as wide as both
/// chambers lets the clustering give the ventricle part of the atrium).
void atrium_before_plane(SideLabelling& s) {
  if (!s.plane) return;
  std::vector<int32_t> queue;
  for (size_t a = 0; a < s.g.atoms.size(); ++a)
    if (s.role[a] == kAtriumRole) queue.push_back(static_cast<int32_t>(a));
  for (size_t i = 0; i < queue.size(); ++i)
    for (const auto& [b, w] : s.g.adj[static_cast<size_t>(queue[i])])
      if (s.role[static_cast<size_t>(b)] == kVentricleRole && s.plane->beyond(s.g.centre[static_cast<size_t>(b)]) < 0) {
        s.role[static_cast<size_t>(b)] = kAtriumRole;
        queue.push_back(b);
      }
}

/// Step 5: a vein inside the vessel's region is cut off (split_vein).
void cut_vessel_veins(SideLabelling& s) { split_vein(s.g, s.role); }

/// Step 6: lumens hanging off the atrium's body are cut off as veins (split_atrial_vein).
void cut_atrial_veins(SideLabelling& s) { split_atrial_vein(s.g, s.role); }

/// Step 7: the artery's root by the walls (artery_beyond_muscle).
void artery_root_by_walls(SideLabelling& s) {
  if (!s.vessel) return;
  s.by_walls_ml = artery_beyond_muscle(s.g, s.role, s.seeds[2], /*free_standing=*/!s.left) / 1000.0;
}

/// Step 8 (the left side): the aorta's branches are cut off (split_artery_branches).
void cut_aortic_branches(SideLabelling& s) {
  if (s.left) split_artery_branches(s.g, s.role);
}

/// Steps 1-8 in execution order; steps 9 and 10 run on tetrahedra (cut_vein_ends).
constexpr SideStep kSideSteps[] = {find_seeds,       name_seeds,       cluster_regions,      atrium_before_plane,
                                   cut_vessel_veins, cut_atrial_veins, artery_root_by_walls, cut_aortic_branches};

/// Labels one side (steps 1-8). Confidence: how narrow the separating passages are relative to
/// the smaller seed's radius (1 = a thin neck, 0 = no neck).
std::vector<int8_t> label_side(const AtomGraph& g, double& confidence, double& by_walls_ml,
                               std::vector<std::string>& warnings, bool left, const std::optional<AvPlane>& plane,
                               bool vessel) {
  SideLabelling s{g, left, plane, warnings, vessel, {}, false, {}, std::vector<int8_t>(g.atoms.size(), kVentricleRole)};
  for (const SideStep step : kSideSteps) {
    step(s);
    if (s.failed) {
      confidence = 0;
      return s.role;
    }
  }
  by_walls_ml = s.by_walls_ml;
  const auto h_of = [&](size_t k) { return g.h[static_cast<size_t>(s.seeds[k])]; };
  const double va = boundary_width(g, s.regions, 0, 1) / std::min(h_of(0), h_of(1));
  const double vg = vessel ? boundary_width(g, s.regions, 0, 2) / std::min(h_of(0), h_of(2)) : 0.0;
  confidence = std::clamp(1.0 - std::max(va, vg), 0.0, 1.0);
  return s.role;
}

/// Elongation of a set of atoms: sqrt(lambda1 / lambda2) of the covariance of its volume
/// (from the atoms' second moments); about 1 for a ball, large for a tube.
double elongation(const AtomGraph& g, const std::vector<int32_t>& atoms) {
  double vol = 0;
  Vec3 c{};
  for (int32_t a : atoms) {
    vol += g.volume[static_cast<size_t>(a)];
    c += g.centre[static_cast<size_t>(a)] * g.volume[static_cast<size_t>(a)];
  }
  if (vol <= 0) return 1;
  c = c / vol;
  double A[3][3] = {};
  for (int32_t a : atoms)
    for (int r = 0; r < 3; ++r)
      for (int q = 0; q < 3; ++q) A[r][q] += g.moment[static_cast<size_t>(a)](r, q) / vol;
  for (int r = 0; r < 3; ++r)
    for (int q = 0; q < 3; ++q) A[r][q] -= c[r] * c[q];
  for (int sweep = 0; sweep < 20; ++sweep)  // Jacobi eigenvalues of the symmetric 3x3
    for (int p = 0; p < 3; ++p)
      for (int q = p + 1; q < 3; ++q) {
        if (std::abs(A[p][q]) < 1e-12) continue;
        const double th = 0.5 * std::atan2(2 * A[p][q], A[q][q] - A[p][p]);
        const double cs = std::cos(th), sn = std::sin(th);
        for (int k = 0; k < 3; ++k) {
          const double akp = A[k][p], akq = A[k][q];
          A[k][p] = cs * akp - sn * akq;
          A[k][q] = sn * akp + cs * akq;
        }
        for (int k = 0; k < 3; ++k) {
          const double apk = A[p][k], aqk = A[q][k];
          A[p][k] = cs * apk - sn * aqk;
          A[q][k] = sn * apk + cs * aqk;
        }
      }
  double ev[3] = {A[0][0], A[1][1], A[2][2]};
  std::sort(ev, ev + 3, std::greater<>());
  return std::sqrt(std::max(ev[0], 1e-9) / std::max(ev[1], 1e-9));
}

/// The whole-heart mode's seeds: from the widest atom, the most prominent lumen (at least 0.35 as
/// wide) whose region keeps every region at 4 % of the heart, up to six. Fills `region`.
std::vector<int32_t> whole_heart_seeds(const AtomGraph& g, int32_t widest, double total, std::vector<int32_t>& region) {
  const size_t n = g.atoms.size();
  std::vector<int32_t> seeds{widest};
  while (seeds.size() < 6) {
    const std::vector<double> b = bottleneck_to(g, seeds);
    std::vector<std::pair<double, int32_t>> r;
    for (size_t a = 0; a < n; ++a)
      if (g.h[a] >= 0.35 * g.h[static_cast<size_t>(widest)] && b[a] > 0 && std::isfinite(b[a]))
        r.push_back({-g.h[a] / b[a], static_cast<int32_t>(a)});
    std::sort(r.begin(), r.end());
    bool added = false;
    for (size_t i = 0; i < r.size() && i < 12 && !added; ++i) {
      std::vector<int32_t> trial = seeds;
      trial.push_back(r[i].second);
      const std::vector<int32_t> reg = watershed(g, trial);
      std::vector<double> vol(trial.size(), 0.0);
      for (size_t a = 0; a < n; ++a)
        if (reg[a] >= 0) vol[static_cast<size_t>(reg[a])] += g.volume[a];
      if (*std::min_element(vol.begin(), vol.end()) >= 0.04 * total) {
        seeds = trial;
        region = reg;
        added = true;
      }
    }
    if (!added) break;
  }
  return seeds;
}

// The whole-heart score's weights, set by hand for this experimental mode (off by default, not
// validated beyond the phantom): a chamber pair's contact share c scores log(1 + kContactGain c),
// no contact kNoContact; contact outside the two chains costs kStrayContact per unit share; each
// axis relation scores up to 1 for centroids kAxisScaleMm apart.
constexpr double kContactGain = 20, kNoContact = -4, kStrayContact = 6, kAxisScaleMm = 20;

/// Whole-heart labelling: six seeds by prominence over all kept atoms (each seeded region at
/// least 4 % of the heart), seeded clustering, then the assignment of the six names to the six
/// regions that best fits the heart's blood connections and orientation (exhaustive over 720):
/// the chains LA-LV-AO and RA-RV-PA carry the contacts; other pairs should not touch; the left
/// chain lies left and posterior of the right one; atria lie above their ventricle, and the
/// aorta behind the pulmonary trunk. Returns a label per atom and writes a confidence.
std::vector<int16_t> label_whole(const AtomGraph& g, double& confidence, std::vector<std::string>& warnings) {
  const size_t n = g.atoms.size();
  std::vector<int16_t> out(n, 0);
  double total = 0;
  for (double v : g.volume) total += v;
  int32_t widest = 0;
  for (size_t a = 1; a < n; ++a)
    if (g.h[a] > g.h[static_cast<size_t>(widest)]) widest = static_cast<int32_t>(a);
  std::vector<int32_t> region;
  const std::vector<int32_t> seeds = whole_heart_seeds(g, widest, total, region);
  if (seeds.size() < 6) {
    warnings.push_back("the heart does not show six separated lumens");
    confidence = 0;
    return out;
  }
  // Region statistics and contacts.
  std::array<double, 6> vol{};
  std::array<Vec3, 6> cen{};
  std::array<std::array<double, 6>, 6> contact{};
  for (size_t a = 0; a < n; ++a) {
    const int32_t r = region[a];
    if (r < 0) continue;
    vol[static_cast<size_t>(r)] += g.volume[a];
    cen[static_cast<size_t>(r)] += g.centre[a] * g.volume[a];
    for (const auto& [b, w] : g.adj[a]) {
      const int32_t q = region[static_cast<size_t>(b)];
      if (q >= 0 && q != r) contact[static_cast<size_t>(r)][static_cast<size_t>(q)] += w;
    }
  }
  double csum = 0;
  for (int i = 0; i < 6; ++i) {
    cen[static_cast<size_t>(i)] = cen[static_cast<size_t>(i)] / std::max(vol[static_cast<size_t>(i)], 1e-9);
    for (int j = 0; j < 6; ++j) csum += contact[static_cast<size_t>(i)][static_cast<size_t>(j)];
  }
  csum = std::max(csum / 2, 1e-9);
  std::array<double, 6> elong{};
  {
    std::vector<std::vector<int32_t>> members(6);
    for (size_t a = 0; a < n; ++a)
      if (region[a] >= 0) members[static_cast<size_t>(region[a])].push_back(static_cast<int32_t>(a));
    for (int i = 0; i < 6; ++i)
      elong[static_cast<size_t>(i)] = std::log(elongation(g, members[static_cast<size_t>(i)]));
  }
  // perm[label index] = region; label order LV RV LA RA AO PA.
  std::array<int, 6> perm{0, 1, 2, 3, 4, 5}, best_perm = perm;
  double best = -1e300, second = -1e300;
  do {
    const auto C = [&](int l1, int l2) {
      return contact[static_cast<size_t>(perm[static_cast<size_t>(l1)])]
                    [static_cast<size_t>(perm[static_cast<size_t>(l2)])] /
             csum;
    };
    const auto P = [&](int l) { return cen[static_cast<size_t>(perm[static_cast<size_t>(l)])]; };
    enum { LV, RV, LA, RA, AO, PA };
    double sc = 0;
    double chain = 0;
    for (auto [x, y] : {std::pair{LV, LA}, std::pair{LV, AO}, std::pair{RV, RA}, std::pair{RV, PA}}) {
      const double c = C(x, y);
      sc += c > 0 ? std::log(1 + kContactGain * c) : kNoContact;
      chain += c;
    }
    sc -= kStrayContact * (1.0 - chain);  // contact outside the two chains
    const auto clamp1 = [](double v) { return std::clamp(v, -1.0, 1.0); };
    sc += clamp1((P(LV).x - P(RV).x) / kAxisScaleMm) +
          clamp1((P(LV).y - P(RV).y) / kAxisScaleMm);  // LV left, posterior of RV
    sc += clamp1((P(LA).y - P(RA).y) / kAxisScaleMm) +
          clamp1((P(LA).x - P(RA).x) / kAxisScaleMm);  // LA posterior, left of RA
    sc += clamp1((P(LA).z - P(LV).z) / kAxisScaleMm) +
          clamp1((P(RA).z - P(RV).z) / kAxisScaleMm);  // atria above ventricles
    sc += clamp1((P(AO).y - P(PA).y) / kAxisScaleMm);  // pulmonary trunk anterior
    const auto E = [&](int l) { return elong[static_cast<size_t>(perm[static_cast<size_t>(l)])]; };
    sc += (E(AO) + E(PA)) - 0.5 * (E(LA) + E(RA) + E(LV) + E(RV));  // great vessels are the tubes
    if (sc > best) {
      second = best;
      best = sc;
      best_perm = perm;
    } else if (sc > second) {
      second = sc;
    }
  } while (std::next_permutation(perm.begin(), perm.end()));
  confidence = std::clamp((best - second) / 2.0, 0.0, 1.0);
  const int16_t names[6] = {kLV, kRV, kLA, kRA, kAO, kPA};
  std::array<int16_t, 6> label_of_region{};
  for (int l = 0; l < 6; ++l) label_of_region[static_cast<size_t>(best_perm[static_cast<size_t>(l)])] = names[l];
  for (size_t a = 0; a < n; ++a) {
    int32_t r = region[a];
    if (r < 0) {  // unreached: nearest seed
      double bd = 1e300;
      for (int s2 = 0; s2 < 6; ++s2) {
        const double d = norm(g.centre[a] - g.centre[static_cast<size_t>(seeds[static_cast<size_t>(s2)])]);
        if (d < bd) {
          bd = d;
          r = s2;
        }
      }
    }
    out[a] = label_of_region[static_cast<size_t>(r)];
  }
  return out;
}

}  // namespace

std::vector<int16_t> Segmentation::label_of_tet(const FlowComplex& fc) const {
  std::vector<int16_t> out(fc.tets.size(), 0);
  for (size_t t = 0; t < fc.tets.size(); ++t) {
    const int32_t m = fc.manifold[t];
    if (m >= 0 && fc.maxima[static_cast<size_t>(m)].in) out[t] = label_of_maximum[static_cast<size_t>(m)];
  }
  for (int32_t t : vein_stub_tets) out[static_cast<size_t>(t)] = 0;
  return out;
}

namespace {

/// Names from a recipe: every kept atom takes the label of the assignment key nearest its
/// centre; atoms left unmatched take the label of their widest matched neighbour.
void names_from_recipe(const FlowComplex& fc, const std::vector<char>& kept, const std::vector<PieceAssignment>& A,
                       Segmentation& seg) {
  // Match every kept atom to the assignment key nearest its centre (within 0.05 mm: the same
  // scan read back through a file may move centres by float rounding). Atoms left unmatched
  // take the label of their widest matched neighbour; more than 2 % of the kept volume
  // unmatched means the recipe belongs to another scan.
  constexpr double kTol = 0.05;
  std::map<std::array<int64_t, 3>, std::vector<size_t>> cells;
  const auto cell = [&](const Vec3& p) {
    return std::array<int64_t, 3>{static_cast<int64_t>(std::floor(p.x / kTol)),
                                  static_cast<int64_t>(std::floor(p.y / kTol)),
                                  static_cast<int64_t>(std::floor(p.z / kTol))};
  };
  for (size_t i = 0; i < A.size(); ++i) {
    if (A[i].label != 0 && !is_compartment(A[i].label))
      throw InvalidInput("recipe assigns an atom to an invalid compartment");
    cells[cell(A[i].key)].push_back(i);
  }
  std::vector<char> used(A.size(), 0), matched(fc.maxima.size(), 0);
  double kept_vol = 0, unmatched_vol = 0;
  for (size_t m = 0; m < fc.maxima.size(); ++m) {
    if (!kept[m]) continue;
    kept_vol += fc.maxima[m].volume;
    const auto c0 = cell(fc.maxima[m].center);
    double best = kTol;
    int64_t hit = -1;
    for (int dx = -1; dx <= 1; ++dx)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dz = -1; dz <= 1; ++dz) {
          const auto it = cells.find({c0[0] + dx, c0[1] + dy, c0[2] + dz});
          if (it == cells.end()) continue;
          for (size_t i : it->second) {
            const double d = norm(A[i].key - fc.maxima[m].center);
            if (d <= best) {
              best = d;
              hit = static_cast<int64_t>(i);
            }
          }
        }
    if (hit >= 0) {
      seg.label_of_maximum[m] = A[static_cast<size_t>(hit)].label;
      used[static_cast<size_t>(hit)] = 1;
      matched[m] = 1;
    } else {
      unmatched_vol += fc.maxima[m].volume;
    }
  }
  size_t unused = 0;
  for (char u : used) unused += !u;
  if (unmatched_vol > 0.02 * kept_vol || unused > A.size() / 50 + 1)
    throw InvalidInput("recipe does not match this scan: " +
                       std::to_string(static_cast<int>(100 * unmatched_vol / std::max(kept_vol, 1e-9))) +
                       " % of the kept heart has no assignment and " + std::to_string(unused) +
                       " assignments match no atom");
  for (bool changed = true; changed;) {
    changed = false;
    for (const auto& sd : fc.saddles)
      for (auto [x, y] : {std::pair{sd.a, sd.b}, std::pair{sd.b, sd.a}})
        if (kept[static_cast<size_t>(x)] && !matched[static_cast<size_t>(x)] && matched[static_cast<size_t>(y)] &&
            seg.label_of_maximum[static_cast<size_t>(y)] > 0) {
          seg.label_of_maximum[static_cast<size_t>(x)] = seg.label_of_maximum[static_cast<size_t>(y)];
          matched[static_cast<size_t>(x)] = 1;
          changed = true;
        }
  }
}

/// Each kept atom's side: curation's part, and for the atoms in neither part (at rho_split the
/// great vessels are often clusters of their own) the side they have the wider blood passage to,
/// the narrowest passage on the widest path to each side (bottleneck_to). The merge rule is not
/// used here: it weighs the passage against the side's largest lumen (the left atrium), which
/// says nothing about how this atom is connected.
std::vector<int8_t> sides(const FlowComplex& fc, const Curation& cur, const std::vector<char>& kept) {
  std::vector<int8_t> side(cur.part.begin(), cur.part.end());
  const AtomGraph all = side_graph(fc, kept);
  std::vector<int32_t> left, right;
  for (size_t a = 0; a < all.atoms.size(); ++a) {
    const int8_t p = cur.part[static_cast<size_t>(all.atoms[a])];
    if (p == kLeftPart) left.push_back(static_cast<int32_t>(a));
    if (p == kRightPart) right.push_back(static_cast<int32_t>(a));
  }
  const std::vector<double> to_left = bottleneck_to(all, left), to_right = bottleneck_to(all, right);
  for (size_t a = 0; a < all.atoms.size(); ++a) {
    int8_t& sd = side[static_cast<size_t>(all.atoms[a])];
    if (sd != kNeitherPart || (to_left[a] <= 0 && to_right[a] <= 0)) continue;
    sd = to_left[a] >= to_right[a] ? kLeftPart : kRightPart;
  }
  // A great vessel kept beyond rho_clean continues the lumen it opens into (curate.h).
  for (size_t m = 0; m < cur.opens_into.size(); ++m)
    if (cur.opens_into[m] >= 0 && kept[m]) side[m] = side[static_cast<size_t>(cur.opens_into[m])];
  return side;
}

/// Automatic names: side by side (or the whole heart at once), from the seeds, the regions and
/// the patient axes (the steps in segment.h).
void name_automatically(const FlowComplex& fc, const Curation& cur, const std::vector<char>& kept,
                        const SegmentParams& params, Segmentation& seg) {
  const std::vector<int8_t> side = sides(fc, cur, kept);
  if (params.whole_heart) {
    const AtomGraph g = side_graph(fc, kept);
    double conf = 0;
    const auto labels = label_whole(g, conf, seg.warnings);
    for (size_t a = 0; a < g.atoms.size(); ++a) seg.label_of_maximum[static_cast<size_t>(g.atoms[a])] = labels[a];
    for (int l = kLV; l <= kPA; ++l) seg.compartments[static_cast<size_t>(l)].confidence = conf;
  }
  std::optional<WallProbes> walls;
  if (params.ct) walls = probe_walls(fc, kept, *params.ct, params.isovalue);
  std::optional<AvPlane> left_plane;  // the left heart's atrioventricular plane (step 1)
  for (const int s : {kLeftPart, kRightPart}) {
    if (params.whole_heart) break;
    const bool left = s == kLeftPart;
    std::vector<char> in_side(fc.maxima.size(), 0);
    for (size_t m = 0; m < fc.maxima.size(); ++m) in_side[m] = side[m] == s;
    AtomGraph g = side_graph(fc, in_side, walls ? &*walls : nullptr);
    if (g.atoms.empty()) continue;
    if (!cur.opens_into.empty()) {
      g.appended.resize(g.atoms.size());
      for (size_t a = 0; a < g.atoms.size(); ++a) g.appended[a] = cur.opens_into[static_cast<size_t>(g.atoms[a])] >= 0;
    }
    double conf = 0, by_walls = 0;
    const auto roles = label_side(g, conf, by_walls, seg.warnings, left, left ? std::nullopt : left_plane,
                                  !params.no_artery[left ? 0 : 1]);
    if (left) left_plane = av_plane(g, roles);
    seg.artery_by_walls_ml[left ? 0 : 1] = by_walls;
    const int16_t names[3] = {static_cast<int16_t>(left ? kLV : kRV), static_cast<int16_t>(left ? kLA : kRA),
                              static_cast<int16_t>(left ? kAO : kPA)};
    for (size_t a = 0; a < g.atoms.size(); ++a)
      seg.label_of_maximum[static_cast<size_t>(g.atoms[a])] = roles[a] == kCutRole ? int16_t(0) : names[roles[a]];
    for (int16_t l : names) seg.compartments[static_cast<size_t>(l)].confidence = conf;
  }
}

/// The tetrahedra as steps 9 and 10 cut the veins' ends off the atria, from the atoms' names.
struct TetLabelling {
  const FlowComplex& fc;
  const Curation& cur;
  Segmentation& seg;
  std::vector<int16_t> tl;    ///< each tetrahedron's compartment (0: none)
  std::vector<char> cut_tet;  ///< inside, kept, and in no compartment: the cut vessels

  /// The cut vessels that are veins of `atrium`. A vein opens into the atrium of its own side:
  /// only the cut vessels of the curation's part (left or right) that holds the atrium's widest
  /// atom, or of neither part. A vessel of the other side only touches the atrium's wall; joined
  /// to the atrium's own veins it would make one wide "vein" of them all, whose tube would cut
  /// into the atrium.
  std::vector<char> veins_of(int16_t atrium) const {
    int8_t side = 0;
    double hmax = 0;
    for (size_t m = 0; m < fc.maxima.size(); ++m)
      if (seg.label_of_maximum[m] == atrium && fc.maxima[m].h > hmax) hmax = fc.maxima[m].h, side = cur.part[m];
    std::vector<char> own = cut_tet;
    for (size_t t = 0; t < fc.tets.size(); ++t) {
      if (!own[t]) continue;  // a tetrahedron outside the blood has no manifold (-1)
      const int8_t part = cur.part[static_cast<size_t>(fc.manifold[t])];
      if (part != side && part != kNeitherPart) own[t] = 0;
    }
    return own;
  }
  /// Cuts `tets` off their atrium.
  void cut(const std::vector<int32_t>& tets) {
    for (int32_t t : tets) tl[static_cast<size_t>(t)] = 0, cut_tet[static_cast<size_t>(t)] = 1;
    seg.vein_stub_tets.insert(seg.vein_stub_tets.end(), tets.begin(), tets.end());
  }
};
using TetStep = void (*)(TetLabelling&);

/// Step 9: the cut veins' stubs inside the left atrium's atoms.
void cut_vein_stubs(TetLabelling& s) { s.cut(vein_stubs(s.fc, s.tl, s.veins_of(kLA), kLA)); }

/// Step 10: the veins' ends as tubes inside either atrium (the superior vena cava is as wide as
/// the RA's body balls, so step 9 cannot see its stub), cut at the ostium.
void cut_vein_tubes(TetLabelling& s) {
  for (int16_t atrium : {kLA, kRA}) s.cut(vein_tubes(s.fc, s.tl, s.veins_of(atrium), atrium));
}

constexpr TetStep kTetSteps[] = {cut_vein_stubs, cut_vein_tubes};

/// Steps 9 and 10, derived from the names (so replaying or editing a recipe recomputes them).
/// Returns each tetrahedron's compartment with the veins' ends cut.
std::vector<int16_t> cut_vein_ends(const FlowComplex& fc, const Curation& cur, const std::vector<char>& kept,
                                   Segmentation& seg) {
  TetLabelling s{fc, cur, seg, seg.label_of_tet(fc), {}};  // by atom: no stubs yet
  s.cut_tet.assign(fc.tets.size(), 0);
  for (size_t t = 0; t < fc.tets.size(); ++t)
    s.cut_tet[t] = fc.tet_in(static_cast<int32_t>(t)) && kept[static_cast<size_t>(fc.manifold[t])] && s.tl[t] == 0;
  for (const TetStep step : kTetSteps) step(s);
  std::sort(seg.vein_stub_tets.begin(), seg.vein_stub_tets.end());  // tl = seg.label_of_tet(fc)
  return std::move(s.tl);
}

/// Volumes, atoms, inner-wall areas and warnings per compartment; the volume cut off.
void summarise(const FlowComplex& fc, const std::vector<char>& kept, const std::vector<int16_t>& tl,
               Segmentation& seg) {
  for (size_t m = 0; m < fc.maxima.size(); ++m) {
    const int16_t l = seg.label_of_maximum[m];
    if (l <= 0) continue;
    seg.compartments[static_cast<size_t>(l)].label = l;
    seg.compartments[static_cast<size_t>(l)].volume_ml += fc.maxima[m].volume / 1000.0;
    ++seg.compartments[static_cast<size_t>(l)].pieces;
  }
  for (int32_t t : seg.vein_stub_tets) {
    const double ml = fc.volume[static_cast<size_t>(t)] / 1000.0;
    seg.compartments[static_cast<size_t>(
                         seg.label_of_maximum[static_cast<size_t>(fc.manifold[static_cast<size_t>(t)])])]
        .volume_ml -= ml;
    seg.vein_stubs_ml += ml;
  }
  seg.cut_vessels_ml += seg.vein_stubs_ml;
  // Areas of the compartment surfaces (compartment_surfaces: faces against another value),
  // face by face in the same order, without building the mesh.
  for (size_t t = 0; t < fc.tets.size(); ++t) {
    const int16_t l = tl[t];
    if (l <= 0) continue;
    for (int i = 0; i < 4; ++i) {
      const int32_t nb = fc.neighbors[t][static_cast<size_t>(i)];
      if (nb >= 0 && tl[static_cast<size_t>(nb)] == l) continue;
      const auto p = [&](int k) {
        return fc.points[static_cast<size_t>(fc.tets[t][static_cast<size_t>(kTetFace[i][k])])];
      };
      seg.compartments[static_cast<size_t>(l)].area_mm2 += 0.5 * norm(cross(p(1) - p(0), p(2) - p(0)));
    }
  }
  for (size_t m = 0; m < fc.maxima.size(); ++m)
    if (kept[m] && seg.label_of_maximum[m] == 0) seg.cut_vessels_ml += fc.maxima[m].volume / 1000.0;
  for (int l = kLV; l <= kPA; ++l) seg.compartments[static_cast<size_t>(l)].label = static_cast<int16_t>(l);
}

}  // namespace

Segmentation segment(const FlowComplex& fc, const Curation& cur, const SegmentParams& params) {
  Segmentation seg;
  seg.label_of_maximum.assign(fc.maxima.size(), 0);
  std::vector<char> kept(fc.maxima.size(), 0);
  for (size_t m = 0; m < fc.maxima.size(); ++m) kept[m] = cur.part[m] > 0;
  seg.from_recipe = params.assignments.has_value();
  if (params.assignments)
    names_from_recipe(fc, kept, *params.assignments, seg);
  else
    name_automatically(fc, cur, kept, params, seg);
  // Assignments for the recipe: every kept atom by its key (grouped by label when written; kept
  // atoms in no compartment, the veins, under "none").
  for (size_t m = 0; m < fc.maxima.size(); ++m)
    if (kept[m]) seg.assignments.push_back({fc.maxima[m].center, seg.label_of_maximum[m]});
  const std::vector<int16_t> tl = cut_vein_ends(fc, cur, kept, seg);
  summarise(fc, kept, tl, seg);
  return seg;
}

SurfaceMesh compartment_surfaces(const FlowComplex& fc, const std::vector<int16_t>& tl) {
  return labelled_faces(fc, tl, FaceRule::DifferentValue);
}

nlohmann::json label_table_json(bool ts) {
  nlohmann::json j;
  j["numbering"] = ts ? "TotalSegmentator heartchambers_highres" : "heartmesh";
  nlohmann::json labels = nlohmann::json::object();
  labels["0"] = "background";
  for (int l = kLV; l <= kMyocardium; ++l)
    labels[std::to_string(ts ? to_totalsegmentator(l) : l)] = std::string(label_name(l));
  j["labels"] = labels;
  return j;
}

LabelMap to_totalsegmentator(const LabelMap& m) {
  LabelMap out = m;
  for (auto& v : out.data) v = to_totalsegmentator(v);
  return out;
}

}  // namespace heartmesh
