#include "segment/vein_stubs.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numbers>
#include <optional>
#include <queue>
#include <utility>

namespace heartmesh::segment_detail {

namespace {

Vec3 centroid(const FlowComplex& fc, size_t t) {
  const auto& q = fc.tets[t];
  return (fc.points[static_cast<size_t>(q[0])] + fc.points[static_cast<size_t>(q[1])] +
          fc.points[static_cast<size_t>(q[2])] + fc.points[static_cast<size_t>(q[3])]) /
         4.0;
}

Vec3 circumcentre(const FlowComplex& fc, size_t t) {
  const auto& q = fc.tets[t];
  return heartmesh::circumcentre(fc.points[static_cast<size_t>(q[0])], fc.points[static_cast<size_t>(q[1])],
                                 fc.points[static_cast<size_t>(q[2])], fc.points[static_cast<size_t>(q[3])]);
}

// Marks every tetrahedron reached from `stack` through face neighbours that `accept` takes and
// that are not marked yet.
template <class Accept>
void flood(const FlowComplex& fc, std::vector<int32_t> stack, std::vector<char>& mark, const Accept& accept) {
  while (!stack.empty()) {
    const auto t = static_cast<size_t>(stack.back());
    stack.pop_back();
    for (int32_t n : fc.neighbors[t]) {
      if (n < 0 || mark[static_cast<size_t>(n)] || !accept(static_cast<size_t>(n))) continue;
      mark[static_cast<size_t>(n)] = 1;
      stack.push_back(n);
    }
  }
}

// The section of tetrahedron t by the plane {x : dot(x - o, d) = s}: its area (0 when the plane
// misses t) and the mean of its corners.
struct Section {
  double area = 0;
  Vec3 centre{};
};

Section section(const FlowComplex& fc, size_t t, const Vec3& o, const Vec3& d, double s) {
  const auto& q = fc.tets[t];
  std::array<double, 4> f{};
  std::array<Vec3, 4> p{};
  for (int i = 0; i < 4; ++i) {
    p[static_cast<size_t>(i)] = fc.points[static_cast<size_t>(q[static_cast<size_t>(i)])];
    f[static_cast<size_t>(i)] = dot(p[static_cast<size_t>(i)] - o, d) - s;
  }
  const auto on_edge = [&](int i, int j) {
    const double fi = f[static_cast<size_t>(i)], fj = f[static_cast<size_t>(j)];
    return p[static_cast<size_t>(i)] + (fi / (fi - fj)) * (p[static_cast<size_t>(j)] - p[static_cast<size_t>(i)]);
  };
  std::array<int, 4> below{}, above{};
  int nb = 0, na = 0;
  for (int i = 0; i < 4; ++i)
    (f[static_cast<size_t>(i)] < 0 ? below[static_cast<size_t>(nb++)] : above[static_cast<size_t>(na++)]) = i;
  if (nb == 0 || na == 0) return {};
  const auto tri = [](const Vec3& a, const Vec3& b, const Vec3& c) { return 0.5 * norm(cross(b - a, c - a)); };
  if (nb == 1 || na == 1) {  // one vertex apart: a triangle
    const int v = nb == 1 ? below[0] : above[0];
    std::array<Vec3, 3> x{};
    int n = 0;
    for (int i = 0; i < 4; ++i)
      if (i != v) x[static_cast<size_t>(n++)] = on_edge(v, i);
    return {tri(x[0], x[1], x[2]), (x[0] + x[1] + x[2]) / 3.0};
  }
  // Two and two: a quadrilateral through the edges b0-a0, b0-a1, b1-a1, b1-a0, in this order.
  const Vec3 x0 = on_edge(below[0], above[0]), x1 = on_edge(below[0], above[1]), x2 = on_edge(below[1], above[1]),
             x3 = on_edge(below[1], above[0]);
  return {tri(x0, x1, x2) + tri(x0, x2, x3), (x0 + x1 + x2 + x3) / 4.0};
}

// The tetrahedra of a list that a plane {x : dot(x - o, d) = s} can cut, found by s: each
// tetrahedron is filed in the 1 mm slabs its projection onto d spans. candidates(s) gives, in the
// list's order, the positions of those whose projection holds s (a superset of those section()
// cuts), so a section costs the tetrahedra near its plane rather than the whole list.
class Slabs {
 public:
  Slabs(const FlowComplex& fc, const std::vector<int32_t>& tets, const Vec3& o, const Vec3& d) {
    lo_.resize(tets.size());
    hi_.resize(tets.size());
    double all_lo = std::numeric_limits<double>::infinity(), all_hi = -all_lo;
    for (size_t i = 0; i < tets.size(); ++i) {
      double a = std::numeric_limits<double>::infinity(), b = -a;
      for (int32_t v : fc.tets[static_cast<size_t>(tets[i])]) {
        const double f = dot(fc.points[static_cast<size_t>(v)] - o, d);
        a = std::min(a, f);
        b = std::max(b, f);
      }
      lo_[i] = a - kSlack, hi_[i] = b + kSlack;
      all_lo = std::min(all_lo, lo_[i]), all_hi = std::max(all_hi, hi_[i]);
    }
    if (tets.empty()) return;
    origin_ = all_lo;
    slabs_.resize(static_cast<size_t>((all_hi - all_lo) / kWidth) + 1);
    for (size_t i = 0; i < tets.size(); ++i)
      for (size_t k = slab(lo_[i]); k <= slab(hi_[i]); ++k) slabs_[k].push_back(static_cast<int32_t>(i));
  }
  void candidates(double s, std::vector<int32_t>& out) const {
    out.clear();
    if (slabs_.empty() || s < origin_ || slab(s) >= slabs_.size()) return;
    for (int32_t i : slabs_[slab(s)])
      if (lo_[static_cast<size_t>(i)] <= s && s <= hi_[static_cast<size_t>(i)]) out.push_back(i);
  }

 private:
  static constexpr double kWidth = 1.0;   // mm
  static constexpr double kSlack = 1e-9;  // mm: rounding of the projections
  size_t slab(double s) const { return static_cast<size_t>(std::max(0.0, (s - origin_) / kWidth)); }
  std::vector<double> lo_, hi_;
  std::vector<std::vector<int32_t>> slabs_;
  double origin_ = 0;
};

}  // namespace

std::vector<int32_t> vein_stubs(const FlowComplex& fc, const std::vector<int16_t>& tet_label,
                                const std::vector<char>& cut_tet, int16_t atrium) {
  const size_t T = fc.tets.size();
  // Only an atrium that touches a cut vessel has stubs.
  bool touches = false;
  double hmax = 0;
  for (size_t t = 0; t < T; ++t) {
    if (tet_label[t] != atrium) continue;
    hmax = std::max(hmax, fc.maxima[static_cast<size_t>(fc.manifold[t])].h);
    for (int32_t n : fc.neighbors[t]) touches = touches || (n >= 0 && cut_tet[static_cast<size_t>(n)]);
  }
  if (!touches) return {};
  const double r_body = kAtrialBodyFraction * hmax;
  // Which tetrahedra the body covers: best-first propagation of the body's balls over the
  // atrium's tetrahedra, each tetrahedron carrying the ball that contains its centroid with the
  // widest margin (radius less the distance from the ball's centre), starting from the balls'
  // own tetrahedra. A neighbour inside the carried ball is covered.
  std::vector<Vec3> cen(T), cc(T);
  std::vector<double> margin(T, -1);
  std::vector<int32_t> ball(T, -1);
  using Entry = std::pair<double, int32_t>;
  std::priority_queue<Entry> pq;
  for (size_t t = 0; t < T; ++t) {
    if (tet_label[t] != atrium) continue;
    cen[t] = centroid(fc, t);
    if (fc.circumradius[t] < r_body) continue;
    cc[t] = circumcentre(fc, t);
    ball[t] = static_cast<int32_t>(t);
    margin[t] = std::max(0.0, fc.circumradius[t] - norm(cen[t] - cc[t]));
    pq.push({margin[t], static_cast<int32_t>(t)});
  }
  while (!pq.empty()) {
    const auto [m, t] = pq.top();
    pq.pop();
    if (m < margin[static_cast<size_t>(t)]) continue;
    const auto b = static_cast<size_t>(ball[static_cast<size_t>(t)]);
    for (int32_t n : fc.neighbors[static_cast<size_t>(t)]) {
      if (n < 0 || tet_label[static_cast<size_t>(n)] != atrium) continue;
      const double mn = fc.circumradius[b] - norm(cen[static_cast<size_t>(n)] - cc[b]);
      if (mn >= 0 && mn > margin[static_cast<size_t>(n)]) {
        margin[static_cast<size_t>(n)] = mn;
        ball[static_cast<size_t>(n)] = static_cast<int32_t>(b);
        pq.push({mn, n});
      }
    }
  }
  // The stubs: uncovered atrium tetrahedra reached from a cut vessel through uncovered ones.
  std::vector<char> stub(T, 0);
  std::vector<int32_t> cut;
  for (size_t t = 0; t < T; ++t)
    if (cut_tet[t]) cut.push_back(static_cast<int32_t>(t));
  flood(fc, std::move(cut), stub, [&](size_t k) { return tet_label[k] == atrium && ball[k] < 0; });
  std::vector<int32_t> out;
  for (size_t t = 0; t < T; ++t)
    if (stub[t]) out.push_back(static_cast<int32_t>(t));
  return out;
}

namespace {

/// The cut vessels' connected parts (face-adjacent cut tetrahedra), in order of their lowest tet.
std::vector<std::vector<int32_t>> cut_parts(const FlowComplex& fc, const std::vector<char>& cut_tet) {
  const size_t T = fc.tets.size();
  std::vector<char> in_part(T, 0);
  std::vector<std::vector<int32_t>> part_tets;
  for (size_t t0 = 0; t0 < T; ++t0) {
    if (!cut_tet[t0] || in_part[t0]) continue;
    in_part[t0] = 1;
    std::vector<int32_t>& own = part_tets.emplace_back(1, static_cast<int32_t>(t0));
    for (size_t i = 0; i < own.size(); ++i)
      for (int32_t n : fc.neighbors[static_cast<size_t>(own[i])])
        if (n >= 0 && cut_tet[static_cast<size_t>(n)] && !in_part[static_cast<size_t>(n)]) {
          in_part[static_cast<size_t>(n)] = 1;
          own.push_back(n);
        }
    std::sort(own.begin(), own.end());
  }
  return part_tets;
}

/// Where a cut part meets the atrium: the faces between them, their area, area-weighted centroid
/// c0 and summed normal (part to atrium).
struct Junction {
  double area = 0;
  Vec3 c0{}, nsum{};
};

Junction junction_of(const FlowComplex& fc, const std::vector<int32_t>& own, const std::vector<int16_t>& tet_label,
                     int16_t atrium) {
  Junction j;
  double& area = j.area;
  Vec3 &c0 = j.c0, &nsum = j.nsum;
  for (int32_t tt : own) {
    const auto t = static_cast<size_t>(tt);
    for (int i = 0; i < 4; ++i) {
      const int32_t n = fc.neighbors[t][static_cast<size_t>(i)];
      if (n < 0 || tet_label[static_cast<size_t>(n)] != atrium) continue;
      const auto p = [&](int k) {
        return fc.points[static_cast<size_t>(fc.tets[t][static_cast<size_t>(kTetFace[i][k])])];
      };
      Vec3 nrm = 0.5 * cross(p(1) - p(0), p(2) - p(0));
      if (dot(nrm, centroid(fc, static_cast<size_t>(n)) - centroid(fc, t)) < 0) nrm = -1.0 * nrm;
      const double a = norm(nrm);
      area += a;
      c0 = c0 + a * (p(0) + p(1) + p(2)) / 3.0;
      nsum = nsum + nrm;
    }
  }
  if (area > 0) c0 = c0 / area;
  return j;
}

/// The lumen's cross-section at s along the axis c0 + s d: the connected piece (through faces the
/// plane crosses) of `members` that comes nearest the axis point, within `reach`. The scratch
/// arrays are kept clear between calls.
class CrossSections {
 public:
  explicit CrossSections(const FlowComplex& fc) : fc_(fc), sec_(fc.tets.size()), seen_(fc.tets.size(), 0) {}

  double area(const std::vector<int32_t>& members, const Slabs& slabs, const Vec3& c0, const Vec3& d, double s,
              double reach) {
    const Vec3 axis = c0 + s * d;
    int32_t start = -1;
    double best = reach;
    slabs.candidates(s, near_);
    for (int32_t i : near_) {
      const int32_t t = members[static_cast<size_t>(i)];
      sec_[static_cast<size_t>(t)] = section(fc_, static_cast<size_t>(t), c0, d, s);
      if (sec_[static_cast<size_t>(t)].area <= 0) continue;
      const double r = norm(sec_[static_cast<size_t>(t)].centre - axis);
      if (r < best) best = r, start = t;
    }
    double a = 0;
    if (start >= 0) {
      std::vector<int32_t> stack{start};
      seen_[static_cast<size_t>(start)] = 1;
      while (!stack.empty()) {
        const auto t = static_cast<size_t>(stack.back());
        stack.pop_back();
        a += sec_[t].area;
        for (int i = 0; i < 4; ++i) {
          const int32_t n = fc_.neighbors[t][static_cast<size_t>(i)];
          if (n < 0 || seen_[static_cast<size_t>(n)] || sec_[static_cast<size_t>(n)].area <= 0) continue;
          int below = 0;  // the shared face must be crossed too, or the two sections do not touch
          for (int k = 0; k < 3; ++k)
            below += dot(fc_.points[static_cast<size_t>(fc_.tets[t][static_cast<size_t>(kTetFace[i][k])])] - c0, d) < s;
          if (below == 0 || below == 3) continue;
          seen_[static_cast<size_t>(n)] = 1;
          stack.push_back(n);
        }
      }
    }
    for (int32_t i : near_) {
      const auto t = static_cast<size_t>(members[static_cast<size_t>(i)]);
      sec_[t] = {}, seen_[t] = 0;
    }
    return a;
  }

 private:
  const FlowComplex& fc_;
  std::vector<Section> sec_;
  std::vector<char> seen_;
  std::vector<int32_t> near_;  // the candidates of one plane
};

/// The axis of the vein: first the junction's normal, then from the centroid of the part's
/// tetrahedra within two radii r_j of the junction.
Vec3 vein_axis(const FlowComplex& fc, const std::vector<int32_t>& own, const Junction& j, double r_j) {
  const Vec3& c0 = j.c0;
  const Vec3& nsum = j.nsum;
  Vec3 d = normalized(nsum);
  Vec3 cv{};
  double vol = 0;
  for (int32_t t : own) {
    const Vec3 c = centroid(fc, static_cast<size_t>(t));
    if (norm(c - c0) > 2 * r_j) continue;
    cv = cv + fc.volume[static_cast<size_t>(t)] * c;
    vol += fc.volume[static_cast<size_t>(t)];
  }
  if (vol > 0 && norm(c0 - cv / vol) > 0) d = normalized(c0 - cv / vol);
  return d;
}

/// One cut part's tube inside the atrium, marked in `tube`: the vein's own section, its opening
/// into the atrium and the ostium before it, as in vein_tubes().
void cut_tube(const FlowComplex& fc, const std::vector<int16_t>& tet_label, int16_t atrium,
              const std::vector<int32_t>& atrium_tets, const std::vector<int32_t>& own, CrossSections& xs,
              std::vector<char>& tube) {
  constexpr int kSteps = 8;  // sections per vein radius
  constexpr double kHuge = 1e300;
  const Junction j = junction_of(fc, own, tet_label, atrium);
  if (j.area <= 0 || norm(j.nsum) <= 0) return;
  const Vec3& c0 = j.c0;
  std::vector<int32_t> members = atrium_tets;
  members.insert(members.end(), own.begin(), own.end());
  // The scale: the radius of a disc of the junction's area (at least the vein's: the junction
  // can be oblique, an atom ending where its flow does).
  const double r_j = std::sqrt(j.area / std::numbers::pi), step = r_j / kSteps;
  const Vec3 d = vein_axis(fc, own, j, r_j);
  const Slabs own_slabs(fc, own, c0, d), member_slabs(fc, members, c0, d);
  const auto cross_section = [&](const std::vector<int32_t>& m, const Slabs& slabs, const Vec3& dir, double s,
                                 double reach) { return xs.area(m, slabs, c0, dir, s, reach); };
  // The vein's own section: back from the junction, the first plane whose section holds none of
  // the atrium (vein and atrium together are the vein alone); then over one vein radius behind
  // it, the median and the largest.
  std::optional<double> s_vein;
  for (int k = 0; k <= kTubeReach * kSteps && !s_vein; ++k) {
    const double own_a = cross_section(own, own_slabs, d, -k * step, kHuge);
    if (own_a > 0 && cross_section(members, member_slabs, d, -k * step, kHuge) <= own_a * (1 + 1e-9))
      s_vein = -k * step;
  }
  if (!s_vein) return;
  const double r_first = std::sqrt(cross_section(own, own_slabs, d, *s_vein, kHuge) / std::numbers::pi);
  std::vector<double> own_sections;
  for (int k = 0; k <= kSteps; ++k)
    own_sections.push_back(cross_section(own, own_slabs, d, *s_vein - k * r_first / kSteps, kHuge));
  std::sort(own_sections.begin(), own_sections.end());
  const double a_vein = own_sections[kSteps / 2], a_vein_max = own_sections.back();
  if (a_vein <= 0) return;
  const double r_vein = std::sqrt(a_vein / std::numbers::pi);
  // The opening: the first section of vein and atrium together, from the vein's own section to
  // kTubeReach vein radii beyond the junction, more than kOstiumAreaRatio times the vein's.
  // None (the lumen stays a tube, or the axis leaves it first): this is no vein opening into a
  // chamber, and nothing is cut. The ostium: the last section before the opening that is no
  // wider than the vein was over its radius behind (where the lumen leaves the vein's own
  // range for good).
  std::optional<double> s_ostium;
  double last_in_range = *s_vein;
  for (double s = *s_vein; s <= kTubeReach * r_vein && !s_ostium; s += r_vein / kSteps) {
    const double a = cross_section(members, member_slabs, d, s, r_vein);
    if (a <= 0) break;
    if (a <= a_vein_max) last_in_range = s;
    if (a > kOstiumAreaRatio * a_vein) s_ostium = last_in_range;
  }
  if (!s_ostium) return;
  // The tube: atrium tetrahedra before the ostium, within two vein radii of the axis, connected
  // to the part through such tetrahedra.
  const auto in_tube = [&](size_t t) {
    const Vec3 c = centroid(fc, t) - c0;
    const double s = dot(c, d);
    return tet_label[t] == atrium && s < *s_ostium && norm(c - s * d) <= 2 * r_vein;
  };
  flood(fc, own, tube, in_tube);
}

}  // namespace

std::vector<int32_t> vein_tubes(const FlowComplex& fc, const std::vector<int16_t>& tet_label,
                                const std::vector<char>& cut_tet, int16_t atrium) {
  const size_t T = fc.tets.size();
  std::vector<int32_t> atrium_tets;
  for (size_t t = 0; t < T; ++t)
    if (tet_label[t] == atrium) atrium_tets.push_back(static_cast<int32_t>(t));
  std::vector<char> tube(T, 0);
  CrossSections xs(fc);
  for (const std::vector<int32_t>& own : cut_parts(fc, cut_tet))
    cut_tube(fc, tet_label, atrium, atrium_tets, own, xs, tube);
  std::vector<int32_t> out;
  for (size_t t = 0; t < T; ++t)
    if (tube[t]) out.push_back(static_cast<int32_t>(t));
  return out;
}

}  // namespace heartmesh::segment_detail
