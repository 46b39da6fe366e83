#include "segment/vein_stubs.h"

#include <algorithm>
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
  std::vector<int32_t> stack;
  for (size_t t = 0; t < T; ++t)
    if (cut_tet[t]) stack.push_back(static_cast<int32_t>(t));
  while (!stack.empty()) {
    const auto t = static_cast<size_t>(stack.back());
    stack.pop_back();
    for (int32_t n : fc.neighbors[t]) {
      const auto k = static_cast<size_t>(n);
      if (n < 0 || stub[k] || tet_label[k] != atrium || ball[k] >= 0) continue;
      stub[k] = 1;
      stack.push_back(n);
    }
  }
  std::vector<int32_t> out;
  for (size_t t = 0; t < T; ++t)
    if (stub[t]) out.push_back(static_cast<int32_t>(t));
  return out;
}

}  // namespace heartmesh::segment_detail
