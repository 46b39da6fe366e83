#include "heartmesh/caps.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include "core/union_find.h"
#include "heartmesh/labels.h"
#include "heartmesh/mesh_io.h"

namespace heartmesh {

std::vector<Cap> blood_caps(const TetMesh& blood, const Grid& scan, const LabelMap* cut, double voxel_mm) {
  const double min_area_mm2 = 4 * voxel_mm * voxel_mm;
  // Each boundary triangle's kind: 0 none, 1 a vessel cut off, 2 the scan's border.
  const size_t nf = blood.boundary.size();
  std::vector<int8_t> kind(nf, 0);
  std::vector<Vec3> area_normal(nf), centre(nf);
  for (size_t f = 0; f < nf; ++f) {
    const auto& q = blood.boundary[f];
    const Vec3 &a = blood.vertices[static_cast<size_t>(q[0])], &b = blood.vertices[static_cast<size_t>(q[1])],
               &c = blood.vertices[static_cast<size_t>(q[2])];
    area_normal[f] = 0.5 * cross(b - a, c - a);
    centre[f] = (a + b + c) / 3.0;
    const int16_t tag = blood.boundary_tags.empty() ? int16_t{0} : blood.boundary_tags[f];
    // Vessels open into the atria (veins) and leave the great arteries; a ventricle has none (its
    // outflow is through a valve, inside the blood pool), so a cut vessel against a ventricle's
    // wall is a side contact, not a cap.
    const int16_t compartment = static_cast<int16_t>(tag - kEndocardiumTag);
    if (compartment < kLA || compartment > kPA) continue;
    const Vec3 n = normalized(area_normal[f]);
    // -1 outside the scan, else the cut vessels' value (0 without them).
    const auto probe = [&](double at) -> int16_t {
      const Vec3 p = centre[f] + at * voxel_mm * n;
      if (!scan.contains(scan.nearest_voxel(p))) return -1;
      return cut ? cut->at_point_or(p, 0) : int16_t{0};
    };
    const int16_t near = probe(0.75), far = probe(1.5);
    if (near < 0 || far < 0)
      kind[f] = 2;
    else if (near > 0 && far > 0)
      kind[f] = 1;
  }
  // Groups: candidate triangles sharing an edge, of one compartment and kind.
  std::vector<std::array<int64_t, 2>> edges;  // (edge key, face)
  for (size_t f = 0; f < nf; ++f)
    if (kind[f] > 0)
      for (int k = 0; k < 3; ++k) {
        const int64_t u = blood.boundary[f][static_cast<size_t>(k)],
                      v = blood.boundary[f][static_cast<size_t>((k + 1) % 3)];
        edges.push_back({std::min(u, v) << 32 | std::max(u, v), static_cast<int64_t>(f)});
      }
  std::sort(edges.begin(), edges.end());
  UnionFind uf(nf);
  for (size_t i = 0; i + 1 < edges.size(); ++i) {
    if (edges[i][0] != edges[i + 1][0]) continue;
    const auto f = static_cast<size_t>(edges[i][1]), g = static_cast<size_t>(edges[i + 1][1]);
    if (kind[f] == kind[g] && blood.boundary_tags[f] == blood.boundary_tags[g])
      uf.unite(static_cast<int32_t>(f), static_cast<int32_t>(g));
  }
  std::vector<int32_t> cap_of(nf, -1);
  std::vector<Cap> caps;
  for (size_t f = 0; f < nf; ++f) {
    if (kind[f] == 0) continue;
    const auto r = static_cast<size_t>(uf.find(static_cast<int32_t>(f)));
    if (cap_of[r] < 0) {
      cap_of[r] = static_cast<int32_t>(caps.size());
      Cap c;
      c.compartment = static_cast<int16_t>(blood.boundary_tags[f] - kEndocardiumTag);
      c.border = kind[f] == 2;
      caps.push_back(c);
    }
    caps[static_cast<size_t>(cap_of[r])].faces.push_back(f);
  }
  std::vector<Cap> kept;
  for (Cap& c : caps) {
    Vec3 vector_area{}, moment{};
    for (size_t f : c.faces) {
      const double a = norm(area_normal[f]);
      c.area_mm2 += a;
      vector_area += area_normal[f];
      moment += a * centre[f];
    }
    c.disc_area_mm2 = norm(vector_area);
    c.centroid = moment / c.area_mm2;
    c.normal = normalized(vector_area);
    if (c.area_mm2 >= min_area_mm2) kept.push_back(std::move(c));
  }
  // Largest first; ties by the first face (a total order: the same caps whatever the threads).
  std::sort(kept.begin(), kept.end(), [](const Cap& a, const Cap& b) {
    return a.area_mm2 != b.area_mm2 ? a.area_mm2 > b.area_mm2 : a.faces.front() < b.faces.front();
  });
  return kept;
}

namespace {

/// The blood's volume centroid per label (tetrahedra's centroids weighted by volume).
std::array<Vec3, 7> blood_centroids(const TetMesh& blood) {
  std::array<Vec3, 7> sum{};
  std::array<double, 7> vol{};
  for (size_t t = 0; t < blood.tets.size(); ++t) {
    const int16_t l = blood.tet_labels[t];
    if (l < kLV || l > kPA) continue;
    const auto& q = blood.tets[t];
    const Vec3 &a = blood.vertices[static_cast<size_t>(q[0])], &b = blood.vertices[static_cast<size_t>(q[1])],
               &c = blood.vertices[static_cast<size_t>(q[2])], &d = blood.vertices[static_cast<size_t>(q[3])];
    const double v = std::abs(dot(b - a, cross(c - a, d - a))) / 6.0;
    sum[static_cast<size_t>(l)] += v * (a + b + c + d) / 4.0;
    vol[static_cast<size_t>(l)] += v;
  }
  for (size_t l = 0; l < sum.size(); ++l)
    if (vol[l] > 0) sum[l] = sum[l] / vol[l];
  return sum;
}

/// Names the caps `ids` of one side (sorted from the top down): "superior" / "inferior",
/// "superior" / "middle" / "inferior", or numbered from the top beyond three.
void name_from_the_top(std::vector<Cap>& caps, std::vector<size_t> ids, const std::string& what) {
  std::sort(ids.begin(), ids.end(), [&](size_t a, size_t b) { return caps[a].centroid.z > caps[b].centroid.z; });
  static const std::vector<std::vector<const char*>> kOrder = {
      {""}, {"superior", "inferior"}, {"superior", "middle", "inferior"}};
  for (size_t k = 0; k < ids.size(); ++k) {
    std::string n = what;
    if (ids.size() <= kOrder.size()) {
      const std::string pos = kOrder[ids.size() - 1][k];
      if (!pos.empty()) n += " (" + pos + ")";
    } else {
      n.append(" ").append(std::to_string(k + 1)).append(" of ").append(std::to_string(ids.size()));
      n.append(" from the top");
    }
    caps[ids[k]].anatomy = n;
  }
}

double diameter(const Cap& c) { return 2.0 * std::sqrt(c.disc_area_mm2 / std::numbers::pi); }

/// The largest cap of `ids` facing up (`sign` 1: outward normal z > 0.5) or down (-1: z < -0.5);
/// -1 when none.
int64_t largest_facing(const std::vector<Cap>& caps, const std::vector<size_t>& ids, double sign) {
  int64_t best = -1;
  for (size_t i : ids)
    if (sign * caps[i].normal.z > 0.5 && (best < 0 || caps[i].area_mm2 > caps[static_cast<size_t>(best)].area_mm2))
      best = static_cast<int64_t>(i);
  return best;
}

void name_aortic_caps(std::vector<Cap>& caps, const std::vector<size_t>& ids, double root_mm) {
  const int64_t descending = largest_facing(caps, ids, -1);
  if (descending >= 0) caps[static_cast<size_t>(descending)].anatomy = "descending aorta";
  if (!(root_mm > 0))
    for (size_t i : ids) root_mm = std::max(root_mm, diameter(caps[i]));
  // Facing up at the scan's top: the aorta's limbs where the field of view cuts below the arch
  // (at least 3/4 as wide as the root; the arch's widest branch, the brachiocephalic trunk, is
  // about half as wide), else branches.
  std::vector<size_t> limbs, branches;
  for (size_t i : ids)
    if (caps[i].normal.z > 0.5 && static_cast<int64_t>(i) != descending)
      (caps[i].border && diameter(caps[i]) >= 0.75 * root_mm ? limbs : branches).push_back(i);
  std::sort(limbs.begin(), limbs.end(), [&](size_t a, size_t b) { return caps[a].centroid.y < caps[b].centroid.y; });
  if (limbs.size() == 1) caps[limbs.front()].anatomy = "aorta";
  if (limbs.size() > 1) {
    caps[limbs.front()].anatomy = "ascending aorta";
    caps[limbs.back()].anatomy = descending >= 0 ? "descending aorta (upper)" : "descending aorta";
    for (size_t k = 1; k + 1 < limbs.size(); ++k) branches.push_back(limbs[k]);
  }
  std::sort(branches.begin(), branches.end(),
            [&](size_t a, size_t b) { return caps[a].centroid.x < caps[b].centroid.x; });
  for (size_t k = 0; k < branches.size(); ++k)
    caps[branches[k]].anatomy = "arch branch " + std::to_string(k + 1) + " (right to left)";
  for (size_t i : ids)
    if (caps[i].anatomy.empty()) caps[i].anatomy = "aortic branch";
}

}  // namespace

void name_caps(std::vector<Cap>& caps, const TetMesh& blood, double aortic_root_mm) {
  const std::array<Vec3, 7> centre = blood_centroids(blood);
  std::array<std::vector<size_t>, 7> of{};
  for (size_t i = 0; i < caps.size(); ++i)
    if (caps[i].compartment >= kLV && caps[i].compartment <= kPA)
      of[static_cast<size_t>(caps[i].compartment)].push_back(i);
  for (const int16_t l : {kLA, kPA}) {
    std::vector<size_t> left, right;
    for (size_t i : of[static_cast<size_t>(l)])
      (caps[i].centroid.x > centre[static_cast<size_t>(l)].x ? left : right).push_back(i);
    for (const bool on_left : {true, false}) {
      std::vector<size_t>& side = on_left ? left : right;
      const std::string what = std::string(on_left ? "left" : "right") + " pulmonary ";
      if (l == kLA) {
        name_from_the_top(caps, side, what + "vein");
      } else if (side.size() == 1) {
        caps[side.front()].anatomy = what + "artery";
      } else {  // the branches of the left or right pulmonary artery, largest first
        for (size_t k = 0; k < side.size(); ++k)
          caps[side[k]].anatomy = what + "artery branch " + std::to_string(k + 1);
      }
    }
  }
  const std::vector<size_t>& ra = of[static_cast<size_t>(kRA)];
  if (const int64_t svc = largest_facing(caps, ra, 1); svc >= 0)
    caps[static_cast<size_t>(svc)].anatomy = "superior vena cava";
  if (const int64_t ivc = largest_facing(caps, ra, -1); ivc >= 0)
    caps[static_cast<size_t>(ivc)].anatomy = "inferior vena cava";
  for (size_t i : ra)
    if (caps[i].anatomy.empty()) caps[i].anatomy = "a vein into the RA";
  name_aortic_caps(caps, of[static_cast<size_t>(kAO)], aortic_root_mm);
  for (Cap& c : caps) {
    if (c.anatomy.empty()) c.anatomy = std::string(label_name(c.compartment));
    if (c.border) c.anatomy += " (scan border)";
  }
}

}  // namespace heartmesh
