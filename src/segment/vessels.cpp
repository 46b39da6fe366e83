// The segmentation's steps on roles (segment.h steps 5-8): veins in the vessel's and the atrium's
// regions, the aorta's branches, the artery's root by the walls (atom_graph.h).
#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <numeric>
#include <set>

#include "core/union_find.h"
#include "heartmesh/curate.h"
#include "segment/atom_graph.h"

namespace heartmesh {
using namespace segment_detail;

/// A vein inside the vessel region. Veins open into the atrium, the great artery leaves the
/// ventricle; when the vessel region opens into both (a vena cava that enters the atrium and
/// touches the pulmonary artery more widely than it opens into the atrium joins the artery's
/// region), it is split by seeded clustering between its atom with the widest passage
/// into the atrium and its atom with the widest passage into the ventricle. The atrium's part is
/// a vein (role kCutRole: no compartment) when it opens into the atrium through a real ostium (at
/// least half its own widest lumen) and more widely than into the ventricle.
/// What is cut may be only the vein's mouth: a pass of the distance function can lie between the
/// ostium and the vein's body, and the body then joins the artery it touches. So the split repeats with the
/// cut vein in the atrium's place, seeded from the vessel atom with the widest passage into what
/// was just cut, as long as that atom is at least as wide as it: a vein's body is no narrower than
/// its mouth, while an artery brushing past a vein's side is narrower than the vein (the right
/// pulmonary artery beside the superior vena cava).
void segment_detail::split_vein(const AtomGraph& g, std::vector<int8_t>& role) {
  const size_t n = g.atoms.size();
  int32_t to_v = -1;
  double wv = 0;
  for (size_t x = 0; x < n; ++x) {
    if (role[x] != kVesselRole) continue;
    for (const auto& [y, w2] : g.adj[x])
      if (role[static_cast<size_t>(y)] == kVentricleRole && std::sqrt(w2) > wv)
        wv = std::sqrt(w2), to_v = static_cast<int32_t>(x);
  }
  if (to_v < 0) return;
  // opens_into[y]: y is what the vein opens into (the atrium first, then the part just cut).
  std::vector<char> opens_into(n);
  for (size_t x = 0; x < n; ++x) opens_into[x] = role[x] == kAtriumRole;
  double min_h = 0;  // the seed must be at least this wide (the part just cut's widest)
  for (;;) {
    int32_t to_a = -1;
    double wa = 0;
    for (size_t x = 0; x < n; ++x) {
      if (role[x] != kVesselRole || g.h[x] < min_h) continue;
      for (const auto& [y, w2] : g.adj[x])
        if (opens_into[static_cast<size_t>(y)] && std::sqrt(w2) > wa)
          wa = std::sqrt(w2), to_a = static_cast<int32_t>(x);
    }
    if (to_a < 0 || to_a == to_v) return;
    std::vector<char> in_vessel(n);
    for (size_t x = 0; x < n; ++x) in_vessel[x] = role[x] == kVesselRole;
    std::vector<int32_t> back;
    const AtomGraph vg = subgraph(g, in_vessel, back);
    int32_t sa = -1, sv = -1;
    for (size_t i = 0; i < back.size(); ++i) {
      if (back[i] == to_a) sa = static_cast<int32_t>(i);
      if (back[i] == to_v) sv = static_cast<int32_t>(i);
    }
    const std::vector<int32_t> part = watershed(vg, {sv, sa});
    double hmax = 0, into_a = 0, into_v = 0;
    for (size_t i = 0; i < back.size(); ++i) {
      if (part[i] != 1) continue;
      const auto x = static_cast<size_t>(back[i]);
      hmax = std::max(hmax, g.h[x]);
      for (const auto& [y, w2] : g.adj[x]) {
        if (opens_into[static_cast<size_t>(y)]) into_a = std::max(into_a, std::sqrt(w2));
        if (role[static_cast<size_t>(y)] == kVentricleRole) into_v = std::max(into_v, std::sqrt(w2));
      }
    }
    if (into_a < 0.5 * hmax || into_a <= into_v) return;
    std::fill(opens_into.begin(), opens_into.end(), 0);
    for (size_t i = 0; i < back.size(); ++i)
      if (part[i] == 1) role[static_cast<size_t>(back[i])] = kCutRole, opens_into[static_cast<size_t>(back[i])] = 1;
    min_h = hmax;
  }
}

/// Veins hanging off the atrium (pulmonary veins, venae cavae): within the atrium's region, the
/// clusters of the merge rule at rho = 3 (the low end of the seed's 3-5 for re-merging
/// compartments) that do not hold its widest lumen: lumens joined to the atrium's body only
/// through passages narrower than a third of its widest lumen.
void segment_detail::split_atrial_vein(const AtomGraph& g, std::vector<int8_t>& role) {
  constexpr double kVeinRho = 3.0;
  const size_t n = g.atoms.size();
  std::vector<char> in_a(n);
  for (size_t x = 0; x < n; ++x) in_a[x] = role[x] == kAtriumRole;
  std::vector<int32_t> back;
  const AtomGraph ag = subgraph(g, in_a, back);
  const size_t m = back.size();
  if (m == 0) return;
  UnionFind uf(m);
  std::vector<double> hmax(ag.h);
  const auto find = [&](int32_t x) { return uf.find(x); };
  for (const Passage& e : passages_widest_first(ag)) {
    const int32_t ra = find(e.a), rb = find(e.b);
    if (ra == rb || !should_merge(hmax[static_cast<size_t>(ra)], hmax[static_cast<size_t>(rb)], e.h, kVeinRho))
      continue;
    uf.link(std::max(ra, rb), std::min(ra, rb));
    hmax[static_cast<size_t>(std::min(ra, rb))] =
        std::max(hmax[static_cast<size_t>(ra)], hmax[static_cast<size_t>(rb)]);
  }
  int32_t widest = 0;
  for (size_t i = 1; i < m; ++i)
    if (ag.h[i] > ag.h[static_cast<size_t>(widest)]) widest = static_cast<int32_t>(i);
  const int32_t main = find(widest);
  for (size_t i = 0; i < m; ++i)
    if (find(static_cast<int32_t>(i)) != main) role[static_cast<size_t>(back[i])] = kCutRole;
}

/// Branches of the aorta. The aorta is one tube from its root to the far end of the descending
/// aorta; what leaves it (arch vessels, coronary arteries) is not the aorta. Width cannot tell a
/// branch from the trunk (a dissection can compress the true lumen to the arch vessels' width),
/// but reach can: a branch runs away from the trunk, a bulge of the wall or a
/// second lumen beside it does not. Path lengths run through the atoms' centroids and the
/// saddles between them.
void segment_detail::split_artery_branches(const AtomGraph& g, std::vector<int8_t>& role,
                                           std::vector<int32_t>* trunk_out) {
  const size_t n = g.atoms.size();
  std::vector<char> vessel(n);
  for (size_t x = 0; x < n; ++x) vessel[x] = role[x] == kVesselRole;
  // The trunk lies in the vessel's most voluminous connected part; its root is that part's atom
  // with the widest passage into the ventricle.
  const std::vector<std::vector<int32_t>> parts = connected_parts(g, vessel);
  const std::vector<int32_t>* main = nullptr;
  double main_vol = 0;
  for (const auto& p : parts) {
    double vol = 0;
    for (int32_t x : p) vol += g.volume[static_cast<size_t>(x)];
    if (vol > main_vol) main_vol = vol, main = &p;
  }
  if (!main) return;
  int32_t root = -1;
  double wroot = 0;
  for (int32_t x : *main)
    for (const auto& [y, w2] : g.adj[static_cast<size_t>(x)])
      if (role[static_cast<size_t>(y)] == kVentricleRole && std::sqrt(w2) > wroot) wroot = std::sqrt(w2), root = x;
  if (root < 0) return;
  // Shortest paths over the vessel's atoms from the root (Dijkstra; ties by atom id).
  std::vector<double> dist(n, std::numeric_limits<double>::infinity());
  std::vector<int32_t> from(n, -1);
  {
    std::set<std::pair<double, int32_t>> open;
    dist[static_cast<size_t>(root)] = 0;
    open.insert({0.0, root});
    while (!open.empty()) {
      const auto [d, x] = *open.begin();
      open.erase(open.begin());
      for (size_t k = 0; k < g.adj[static_cast<size_t>(x)].size(); ++k) {
        const int32_t y = g.adj[static_cast<size_t>(x)][k].first;
        if (!vessel[static_cast<size_t>(y)]) continue;
        const Vec3& s = g.at[static_cast<size_t>(x)][k];
        const double nd = d + norm(s - g.centre[static_cast<size_t>(x)]) + norm(g.centre[static_cast<size_t>(y)] - s);
        if (nd < dist[static_cast<size_t>(y)]) {
          open.erase({dist[static_cast<size_t>(y)], y});
          dist[static_cast<size_t>(y)] = nd;
          from[static_cast<size_t>(y)] = x;
          open.insert({nd, y});
        }
      }
    }
  }
  // The far end: the descending aorta runs down beside the spine past the heart, so the farthest
  // atom below the root (LPS z is superior) when it is at least half as far as the farthest atom
  // of all; arch vessels that the scan shows for longer than the descending aorta then cannot
  // become the trunk. Else (a scan, or a lumen, that ends above the root: only the root's own
  // neighbours lie below it) the farthest atom.
  int32_t far = -1, far_below = -1;
  for (size_t x = 0; x < n; ++x) {
    if (!vessel[x] || !std::isfinite(dist[x])) continue;
    if (far < 0 || dist[x] > dist[static_cast<size_t>(far)]) far = static_cast<int32_t>(x);
    if (g.centre[x].z < g.centre[static_cast<size_t>(root)].z &&
        (far_below < 0 || dist[x] > dist[static_cast<size_t>(far_below)]))
      far_below = static_cast<int32_t>(x);
  }
  if (far_below >= 0 && dist[static_cast<size_t>(far_below)] >= 0.5 * dist[static_cast<size_t>(far)]) far = far_below;
  std::vector<char> on_trunk(n, 0);
  std::vector<int32_t> trunk;
  for (int32_t x = far; x >= 0; x = from[static_cast<size_t>(x)]) {
    on_trunk[static_cast<size_t>(x)] = 1;
    trunk.push_back(x);
  }
  std::reverse(trunk.begin(), trunk.end());
  if (trunk_out) *trunk_out = trunk;
  // Off the trunk, in connected parts: how far each part reaches beyond the trunk's wall (the
  // distance of its atoms' centroids from the nearest trunk atom's centroid, less that atom's h).
  // Straight-line distance, not along the part: a second lumen running beside the trunk (a
  // dissection's lumens) stays near it however long it is; a branch runs away from it.
  std::vector<char> off(n);
  for (size_t x = 0; x < n; ++x) off[x] = vessel[x] && !on_trunk[x];
  for (const auto& members : connected_parts(g, off)) {
    bool touches_trunk = false;
    double longest = 0, widest = 0;
    for (int32_t xi : members) {
      const auto x = static_cast<size_t>(xi);
      double beyond = std::numeric_limits<double>::infinity();
      for (int32_t t : trunk)
        beyond = std::min(beyond, norm(g.centre[x] - g.centre[static_cast<size_t>(t)]) - g.h[static_cast<size_t>(t)]);
      longest = std::max(longest, beyond);
      widest = std::max(widest, g.h[x]);
      for (const auto& [y, w2] : g.adj[x]) touches_trunk = touches_trunk || on_trunk[static_cast<size_t>(y)];
    }
    // A part that does not touch the trunk lies in another connected part of the vessel's region:
    // joined to the aorta only through other compartments' atoms, it is no part of the tube (a
    // coronary artery in its groove in front of the RA, small vessels beside the arch).
    if (!touches_trunk || longest > kBranchLength * widest)
      for (int32_t x : members) role[static_cast<size_t>(x)] = kCutRole;
  }
}

namespace {

/// Breadth first from the atoms of role `from` into atoms of role `to` that `walled` accepts:
/// they take role `from`. Then every unprobed atom of role `to` (no outer wall: inside the lumen)
/// whose widest passage leads into role `from` follows. `keep` never moves. Returns the volume
/// moved (mm³).
double move_by_walls(const AtomGraph& g, std::vector<int8_t>& role, int8_t from, int8_t to,
                     const std::function<bool(size_t)>& walled, int32_t keep) {
  const size_t n = g.atoms.size();
  double moved = 0;
  std::vector<int32_t> queue;
  for (size_t a = 0; a < n; ++a)
    if (role[a] == from) queue.push_back(static_cast<int32_t>(a));
  for (size_t i = 0; i < queue.size(); ++i)
    for (const auto& [b, w] : g.adj[static_cast<size_t>(queue[i])]) {
      const auto x = static_cast<size_t>(b);
      if (role[x] == to && b != keep && walled(x)) {
        role[x] = from;
        moved += g.volume[x];
        queue.push_back(b);
      }
    }
  for (bool changed = true; changed;) {
    changed = false;
    for (size_t a = 0; a < n; ++a) {
      if (role[a] != to || g.wall_outer[a] > 0 || static_cast<int32_t>(a) == keep) continue;
      double best = -1;
      int32_t into = -1;
      for (const auto& [b, w] : g.adj[a])
        if (w > best || (w == best && b < into)) best = w, into = b;
      if (into >= 0 && role[static_cast<size_t>(into)] == from) {
        role[a] = from;
        moved += g.volume[a];
        changed = true;
      }
    }
  }
  return moved;
}

}  // namespace

double segment_detail::artery_beyond_muscle(const AtomGraph& g, std::vector<int8_t>& role, int32_t artery_seed,
                                            bool free_standing) {
  const size_t n = g.atoms.size();
  if (g.wall_outer.size() != n || n == 0) return 0;
  double outer[3] = {0, 0, 0}, fat[3] = {0, 0, 0};
  for (size_t a = 0; a < n; ++a)
    if (role[a] == kVentricleRole || role[a] == kVesselRole) {
      outer[role[a]] += g.wall_outer[a];
      fat[role[a]] += g.wall_fat[a];
    }
  if (!(outer[kVentricleRole] > 0) || !(outer[kVesselRole] > 0)) return 0;
  const double f_v = fat[kVentricleRole] / outer[kVentricleRole], f_g = fat[kVesselRole] / outer[kVesselRole];
  if (!(f_g > f_v)) return 0;
  const double cut = 0.5 * (f_v + f_g);
  const auto share = [&](size_t a) { return g.wall_fat[a] / g.wall_outer[a]; };
  const auto artery_walled = [&](size_t a) { return g.wall_outer[a] > 0 && share(a) > cut; };
  // The outflow tract is the ventricle's funnel into the artery: wider than the artery's lumen.
  const double artery_h = artery_seed >= 0 ? g.h[static_cast<size_t>(artery_seed)] : 0;
  const auto muscle_walled = [&](size_t a) { return g.wall_outer[a] > 0 && share(a) < cut && g.h[a] > artery_h; };
  // A free-standing artery's root: its atoms walled by muscle are the ventricle's outflow tract.
  const double back =
      free_standing ? move_by_walls(g, role, kVentricleRole, kVesselRole, muscle_walled, artery_seed) : 0;
  return move_by_walls(g, role, kVesselRole, kVentricleRole, artery_walled, -1) - back;
}

}  // namespace heartmesh
