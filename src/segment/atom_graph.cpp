// The atom graph's walks shared by the segmentation's steps (atom_graph.h).
#include "segment/atom_graph.h"
#include "core/union_find.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <tuple>

#include "heartmesh/curate.h"

namespace heartmesh::segment_detail {

std::vector<Passage> passages_widest_first(const AtomGraph& g) {
  std::vector<Passage> edges;
  for (size_t a = 0; a < g.atoms.size(); ++a)
    for (const auto& [b, w] : g.adj[a])
      if (static_cast<int32_t>(a) < b) edges.push_back({std::sqrt(w), static_cast<int32_t>(a), b});
  std::sort(edges.begin(), edges.end(), [](const Passage& x, const Passage& y) {
    return x.h != y.h ? x.h > y.h : std::tie(x.a, x.b) < std::tie(y.a, y.b);
  });
  return edges;
}

namespace {

// watershed() with each group of atoms starting as one cluster, holding the group's index.
std::vector<int32_t> watershed_groups(const AtomGraph& g, const std::vector<std::vector<int32_t>>& groups) {
  const size_t n = g.atoms.size();
  UnionFind uf(n);
  std::vector<int32_t> label(n, -1);
  std::vector<double> hmax(g.h);
  const auto find = [&](int32_t x) { return uf.find(x); };
  // Each group starts as one cluster (its smallest atom is the root) holding its label.
  for (size_t s = 0; s < groups.size(); ++s) {
    if (groups[s].empty()) continue;
    const int32_t root = *std::min_element(groups[s].begin(), groups[s].end());
    for (int32_t a : groups[s]) {
      uf.link(a, root);
      hmax[static_cast<size_t>(root)] = std::max(hmax[static_cast<size_t>(root)], g.h[static_cast<size_t>(a)]);
    }
    label[static_cast<size_t>(root)] = static_cast<int32_t>(s);
  }
  // rho rises geometrically from 1 (no merge) in steps of 2 %, finer than any two passages the
  // seeds' regions compete for, up to 50, past the seed's 20 for re-merging and curation's 40.
  constexpr double kRhoStep = 1.02, kRhoEnd = 50.0;
  const std::vector<Passage> edges = passages_widest_first(g);
  for (double rho = 1.0; rho < kRhoEnd; rho *= kRhoStep) {
    bool any = false;
    for (const Passage& e : edges) {
      const int32_t ra = find(e.a), rb = find(e.b);
      if (ra == rb || !should_merge(hmax[static_cast<size_t>(ra)], hmax[static_cast<size_t>(rb)], e.h, rho)) continue;
      const int32_t la = label[static_cast<size_t>(ra)], lb = label[static_cast<size_t>(rb)];
      if (la >= 0 && lb >= 0 && la != lb) continue;
      const int32_t root = std::min(ra, rb), child = std::max(ra, rb);
      uf.link(child, root);
      label[static_cast<size_t>(root)] = std::max(la, lb);
      hmax[static_cast<size_t>(root)] = std::max(hmax[static_cast<size_t>(root)], hmax[static_cast<size_t>(child)]);
      any = true;
    }
    (void)any;
  }
  std::vector<int32_t> out(n);
  for (size_t a = 0; a < n; ++a) out[a] = label[static_cast<size_t>(find(static_cast<int32_t>(a)))];
  return out;
}

}  // namespace

std::vector<int32_t> watershed(const AtomGraph& g, const std::vector<int32_t>& seeds) {
  std::vector<std::vector<int32_t>> groups;
  groups.reserve(seeds.size());
  for (int32_t s : seeds) groups.push_back({s});
  return watershed_groups(g, groups);
}

std::vector<double> bottleneck_to(const AtomGraph& g, const std::vector<int32_t>& seeds) {
  const size_t n = g.atoms.size();
  UnionFind uf(n);
  std::vector<char> seeded(n, 0);
  std::vector<std::vector<int32_t>> members(n);
  for (size_t a = 0; a < n; ++a) members[a] = {static_cast<int32_t>(a)};
  std::vector<double> out(n, 0.0);
  for (int32_t s : seeds) {
    seeded[static_cast<size_t>(s)] = 1;
    out[static_cast<size_t>(s)] = std::numeric_limits<double>::infinity();
  }
  const auto find = [&](int32_t x) { return uf.find(x); };
  for (const Passage& e : passages_widest_first(g)) {
    int32_t ra = find(e.a), rb = find(e.b);
    if (ra == rb) continue;
    const bool sa = seeded[static_cast<size_t>(ra)], sb = seeded[static_cast<size_t>(rb)];
    if (sa != sb)
      for (int32_t x : members[static_cast<size_t>(sa ? rb : ra)]) out[static_cast<size_t>(x)] = e.h;
    if (members[static_cast<size_t>(ra)].size() < members[static_cast<size_t>(rb)].size()) std::swap(ra, rb);
    uf.link(rb, ra);
    members[static_cast<size_t>(ra)].insert(members[static_cast<size_t>(ra)].end(),
                                            members[static_cast<size_t>(rb)].begin(),
                                            members[static_cast<size_t>(rb)].end());
    members[static_cast<size_t>(rb)].clear();
    seeded[static_cast<size_t>(ra)] = sa || sb;
  }
  return out;
}

double boundary_width(const AtomGraph& g, const std::vector<int32_t>& region, int32_t i, int32_t j) {
  double best = 0;
  for (size_t a = 0; a < g.atoms.size(); ++a)
    for (const auto& [b, w] : g.adj[a])
      if ((region[a] == i && region[static_cast<size_t>(b)] == j) ||
          (region[a] == j && region[static_cast<size_t>(b)] == i))
        best = std::max(best, std::sqrt(w));
  return best;
}

std::vector<std::vector<int32_t>> connected_parts(const AtomGraph& g, const std::vector<char>& in) {
  std::vector<std::vector<int32_t>> parts;
  std::vector<char> seen(g.atoms.size(), 0);
  for (size_t x0 = 0; x0 < g.atoms.size(); ++x0) {
    if (!in[x0] || seen[x0]) continue;
    std::vector<int32_t> members{static_cast<int32_t>(x0)};
    seen[x0] = 1;
    for (size_t i = 0; i < members.size(); ++i)
      for (const auto& [y, w2] : g.adj[static_cast<size_t>(members[i])])
        if (in[static_cast<size_t>(y)] && !seen[static_cast<size_t>(y)]) {
          seen[static_cast<size_t>(y)] = 1;
          members.push_back(y);
        }
    std::sort(members.begin(), members.end());
    parts.push_back(std::move(members));
  }
  return parts;
}

AtomGraph subgraph(const AtomGraph& g, const std::vector<char>& keep, std::vector<int32_t>& back) {
  AtomGraph s;
  std::vector<int32_t> local(g.atoms.size(), -1);
  back.clear();
  for (size_t a = 0; a < g.atoms.size(); ++a)
    if (keep[a]) {
      local[a] = static_cast<int32_t>(back.size());
      back.push_back(static_cast<int32_t>(a));
      s.atoms.push_back(g.atoms[a]);
      s.volume.push_back(g.volume[a]);
      s.centre.push_back(g.centre[a]);
      s.moment.push_back(g.moment[a]);
      s.h.push_back(g.h[a]);
    }
  s.adj.resize(back.size());
  s.at.resize(back.size());
  for (size_t i = 0; i < back.size(); ++i) {
    const auto a = static_cast<size_t>(back[i]);
    for (size_t k = 0; k < g.adj[a].size(); ++k) {
      const int32_t b = local[static_cast<size_t>(g.adj[a][k].first)];
      if (b < 0) continue;
      s.adj[i].push_back({b, g.adj[a][k].second});
      s.at[i].push_back(g.at[a][k]);
    }
  }
  return s;
}

}  // namespace heartmesh::segment_detail
